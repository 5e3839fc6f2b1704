//! URDF reader: a URDF document and [`ModelOptions`] → [`Model`].
//!
//! The document is parsed twice: by [`roxmltree`] (well-formedness with line numbers,
//! presence of elements and attributes, strict number syntax) and by [`urdf_rs`] (the
//! values). urdf-rs alone silently defaults a missing `<inertial>` to zero, skips
//! unparsable tokens inside `xyz="…"` and reports no line numbers, hence the first pass.
//!
//! # What is accepted
//! - A fixed-base tree with exactly one root link; branching allowed. Several roots, a
//!   cycle, a link that is the child of two joints, a joint whose parent or child link
//!   does not exist, or duplicate link/joint names are errors.
//! - `revolute` and `continuous` joints → [`JointKind::Revolute`]; `prismatic` →
//!   [`JointKind::Prismatic`]; `fixed` joints are lumped into the moving body they hang
//!   from. `floating`, `planar` (and `spherical`) are "not supported yet" errors.
//! - Bodies are numbered depth-first from the root, children in document order of their
//!   joints; coordinates follow the body order (this matches Pinocchio's order).
//! - Axis: normalized; default `(1, 0, 0)` when absent; zero or non-finite is an error.
//! - Inertial: a missing `<inertial>` means massless. Mass must be finite and `>= 0`;
//!   the inertia tensor must be finite, positive semi-definite and satisfy the triangle
//!   inequality of its principal moments (`I1 + I2 >= I3`, …), both within the tolerance
//!   [`INERTIA_TOLERANCE`] relative to its trace (plus `1e-12` kg m² absolute).
//!   Inertias of links fixed to the base do not enter the dynamics and are dropped (they
//!   are still validated); all-zero inertials are dropped too.
//! - Every link gets a [`Frame`]: a moving body's own link has pose identity in it;
//!   links fixed to the base have `body: None`.
//! - `<mimic joint multiplier offset>` (defaults 1, 0): see [`MimicMode`]. Chains of
//!   mimics resolve; a mimic of a fixed or missing joint, or a mimic cycle, is an error.
//!   `<mimic>` on a fixed joint is ignored (as urdfdom does).
//! - Limits: `<limit>` attributes as given (`None` when absent or infinite);
//!   continuous joints have no position limits.
//! - A coordinate whose moving subtree has no mass, no rotational inertia (revolute) and
//!   no armature makes `M` singular: an error naming the joint (a structural check;
//!   also caught: a revolute leaf body whose only masses are point masses on its axis).
//!
//! # Symbolic parameters
//! See [`super::options`]. Parameters are created in a fixed order: links in frame
//! order (mass, then `ixx ixy ixz iyy iyz izz`), then joints in body order (armature).
//! Names are sanitized to Rust identifiers (`[A-Za-z0-9_]`, no leading digit) and made
//! unique with a `_2`, `_3`, … suffix.
//!
//! [`JointKind::Revolute`]: super::JointKind::Revolute
//! [`JointKind::Prismatic`]: super::JointKind::Prismatic
//! [`Frame`]: super::Frame
//! [`MimicMode`]: super::MimicMode

mod drives;
mod inertia;
mod reader;
mod scan;
mod select;
mod snap;

use std::path::Path;

use super::error::ModelError;
use super::options::ModelOptions;
use super::Model;

pub use inertia::{check_inertia, INERTIA_TOLERANCE};
pub use snap::rpy_to_matrix;

/// Reads the URDF file `path` into a [`Model`].
///
/// File names in error messages are `path` as given.
///
/// ```
/// use elgen::model::{options::ModelOptions, urdf};
/// use std::path::Path;
/// let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../robots/ur5_robot.urdf");
/// let model = urdf::load(&path, &ModelOptions::default())?;
/// assert_eq!(model.dof(), 6);
/// # Ok::<(), elgen::model::error::ModelError>(())
/// ```
pub fn load(path: &Path, opts: &ModelOptions) -> Result<Model, ModelError> {
    let xml = crate::input::read_text(path, &opts.input_policy())?;
    from_str(&xml, &path.display().to_string(), opts)
}

/// Reads URDF text into a [`Model`]; `source` is the file name used in error messages.
pub fn from_str(xml: &str, source: &str, opts: &ModelOptions) -> Result<Model, ModelError> {
    let mut model = reader::Reader::new(xml, source, opts)?.build()?;
    if let Some(path) = opts.params() {
        super::params::ParameterFile::read(path, &opts.input_policy())?.apply(&mut model)?;
    }
    Ok(model)
}
