//! Runtime for elgen-generated Euler–Lagrange models.
//!
//! - [`Dynamics`]: the contract generated models implement.
//! - [`Nftsm`] (the paper's nonsingular fast terminal sliding-mode controller) and [`Ntsm`]
//!   (the conventional nonsingular TSM it is compared with), both generic over the nominal
//!   model: one [`SlidingMode`] [`TrackingController`] with their own [`SlidingModeLaw`].
//! - [`Barrier`]: the contract barrier code (generated or hand-written) implements;
//!   [`SafetyFilter`]: the ECBF-QP filter (paper eq. 34; closed form for one constraint,
//!   clarabel otherwise) with a robust variant.
//! - [`sim`]: RK4 / Dormand–Prince closed-loop simulation with zero-order-hold control,
//!   logs and CSV; [`plot`]: SVG figures; [`scenarios`]: the paper's section 4.
//! - [`mod@reference`] (feature `reference-models`): the hand-written two-link arm and its
//!   barriers, the test oracle of the runtime's own tests (the model generated from
//!   `robots/two_link.urdf` runs the same scenarios in `elgen-tests`).
//! - [`DynamicsBatch`]: `M`, `τ`, `C q̇ + G` and forward dynamics at four states per call
//!   in `f64`, or eight in `f32` ([`batch`]; SIMD lanes in generated code).
//! - [`isa`]: generated functions run compiled for AVX2 and FMA where the CPU has them.
//!
//! No `unsafe` outside [`isa`] (`deny(unsafe_code)`; [`isa`] holds the blocks, each a call
//! of code compiled for AVX2 and FMA where the build or the CPU check allows it).
#![deny(unsafe_code)]
#![warn(missing_docs)]
// `!(x > 0.0)` is deliberate throughout: it rejects NaN, which `x <= 0.0` would let through.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod barrier;
pub mod batch;
pub mod control;
pub mod dynamics;
pub mod filter;
pub mod isa;
pub mod math;
pub mod metrics;
pub mod nftsm;
pub mod ntsm;
#[cfg(feature = "plots")]
pub mod plot;
pub mod qp;
#[cfg(feature = "reference-models")]
pub mod reference;
pub mod scenarios;
pub mod sim;
pub mod sliding_mode;
pub mod tree;

pub use barrier::{Barrier, BarrierGroup, BarrierTerms, JointBox, RelativeDegree};
pub use batch::DynamicsBatch;
pub use control::{
    ControlError, ControlOutput, GainError, NominalState, ReferenceSample, TrackingController,
};
pub use dynamics::{Dynamics, DynamicsError, Matrix, Regressor, Terms, Vector};
pub use filter::{
    Backend, ConstraintReport, EcbfGains, FilterError, FilterOutput, FilterSettings, FilterStatus,
    Metric, QpStatus, SafetyFilter, TorqueLimits,
};
pub use nalgebra;
pub use nftsm::{Nftsm, NftsmGains, NftsmLaw};
pub use ntsm::{Ntsm, NtsmGains, NtsmLaw};
pub use sim::{
    simulate, ControlLoop, ControlRecord, Filtered, Integrator, Log, SimConfig, SimError,
    Trajectory,
};
pub use sliding_mode::{SlidingMode, SlidingModeLaw};
