//! Procedural macros for elgen. `#[derive(EulerLagrange)]` arrives with the description
//! issue; this crate is a workspace member so that its build stays checked.
#![forbid(unsafe_code)]
