//! Runtime for elgen-generated Euler–Lagrange models.
#![forbid(unsafe_code)]
#![warn(missing_docs)]

pub mod dynamics;

pub use dynamics::{Dynamics, DynamicsError, Matrix, Terms, Vector};
pub use nalgebra;
