//! elgen: from the description of an Euler–Lagrange system (a URDF, a parameter
//! description, an annotated struct) to specialized Rust code for its dynamics
//! `M(q) q̈ + C(q, q̇) q̇ + G(q) = τ` and for the Lie derivatives of its safety barriers.
//!
//! One [`pipeline`] (load → model → derive → emit → render) behind three faces: the
//! `elgen` command line, [`Config`] for build scripts, and `#[derive(EulerLagrange)]`
//! (crate `elgen-macros`, through [`macro_support`]).
//!
//! Layers, each using only those below it:
//! - [`sym`]: hash-consed expression graph with simplification, differentiation,
//!   evaluation and operation counts; [`scalar`]: the numbers the algorithms run on.
//! - [`expr`]: the expression language of descriptions and barriers.
//! - [`model`]: the multibody tree (from URDF) or a system given by its Lagrangian;
//!   [`description`]: the TOML format (sidecars and Lagrangians); [`input`]: what files
//!   are read.
//! - [`derive`](mod@derive): rigid-body algorithms written once over [`scalar::Scalar`]
//!   (numbers, exact derivatives, expression graphs) and the Lagrangian path;
//!   [`barrier`]: safety barriers.
//! - [`emit`]: Rust code; [`naming`] and [`text`]: every name and every input-derived
//!   string that reaches a generated file.
//! - [`pipeline`], and the faces [`config`] and [`macro_support`].
#![forbid(unsafe_code)]
#![warn(missing_docs)]
// Matrix and tree algorithms index several arrays with one row/column/body index; the
// iterator forms clippy suggests obscure them.
#![allow(clippy::needless_range_loop)]

pub mod barrier;
pub mod config;
pub mod derive;
pub mod description;
pub mod emit;
pub mod expr;
pub mod gains;
pub mod identify;
pub mod input;
#[doc(hidden)]
pub mod macro_support;
pub mod model;
pub mod naming;
pub mod pipeline;
mod rng;
pub mod scalar;
pub mod sym;
pub mod text;

pub use config::{Config, Error};
pub use pipeline::{load_model, Generated};
