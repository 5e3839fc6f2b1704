//! URDF reader.
