//! Robot descriptions bundled with elgen, and the path to them.
#![forbid(unsafe_code)]

/// Directory holding the bundled URDFs and descriptions.
pub const ROBOTS_DIR: &str = env!("CARGO_MANIFEST_DIR");

/// Absolute path of a bundled file, e.g. `path("two_link.urdf")`.
pub fn path(file: &str) -> std::path::PathBuf {
    std::path::Path::new(ROBOTS_DIR).join(file)
}
