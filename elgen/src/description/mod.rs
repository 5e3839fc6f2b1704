//! The elgen description format (TOML): what a URDF cannot say.
