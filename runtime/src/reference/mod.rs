//! Hand-written models and barriers used as **test oracles** (feature `reference-models`,
//! on by default).
//!
//! They are not generated code: they exist so the controllers, the filter and the paper
//! reproduction can be developed and tested independently of the code generator. The
//! reproduction is written against the [`crate::Dynamics`] and [`crate::Barrier`] traits, so
//! the generated model of `robots/two_link.urdf` plugs in in place of [`two_link::TwoLink`].

pub mod two_link;
