//! Robot models bundled with elgen, generated at build time from the URDFs and
//! descriptions in this folder by elgen's `build.rs` API (see `build.rs`).
//!
//! | type | source | coordinates |
//! | --- | --- | --- |
//! | [`TwoLink`] | `two_link.urdf` + `two_link.elgen.toml` (armature, symbolic masses, three barriers) | 2 |
//! | [`Ur5`] | `ur5_robot.urdf` | 6 |
//! | [`Panda`] | `panda.urdf`, finger mimic coupled | 8 |
//! | [`Panda9`] | `panda.urdf`, finger mimic independent (as Pinocchio) | 9 |
//! | [`Panda7`] | `panda.urdf`, fingers locked at 0.02 m | 7 |
//! | [`Panda7True`] | `panda.urdf`, fingers locked, the parameters of `identification/panda7_truth.toml` (the identification example's simulated robot) | 7 |
//! | [`Panda7Identified`] | `panda.urdf`, fingers locked, the parameters identified from a log of [`Panda7True`] (`identification/panda7_identified.toml`) | 7 |
//! | [`PandaScenario`] | `panda_scenario.elgen.toml`: `panda.urdf`, fingers locked, symbolic link masses, 35 barriers (table, obstacle balls, joint position and velocity limits) | 7 |
//! | [`Pendulum`] | `pendulum.elgen.toml` (a point mass, by its Lagrangian) | 1 |
//! | [`CartPole`] | `cart_pole.elgen.toml` (a point-mass cart and a rigid pole) | 2 |
//! | [`TwoLinkLagrangian`] | `two_link_lagrangian.elgen.toml` (the paper's arm as point masses + ½ J q̇²) | 2 |
//! | [`TwoLinkExplicit`] | `two_link_explicit.elgen.toml` (the paper's arm as explicit M and G) | 2 |
//!
//! ```
//! use elgen_robots::TwoLink;
//! use elgen_runtime::{Dynamics, Vector};
//!
//! let arm = TwoLink::default(); // link1_mass = 0.5, link2_mass = 1.5
//! let g = arm.gravity(&Vector::<2>::new(0.0, 0.0));
//! // horizontal arm: G1 = (m1 + m2) g r1 + m2 g r2 = 2·9.81 + 1.5·9.81·0.8
//! assert!((g[0] - (2.0 * 9.81 + 1.5 * 9.81 * 0.8)).abs() < 1e-12);
//! ```
#![forbid(unsafe_code)]
#![warn(missing_docs)]
// generated code compiles without warnings wherever it is included: an unused value or
// import in it fails this crate's build
#![deny(unused)]

/// Directory holding the bundled URDFs and descriptions.
pub const ROBOTS_DIR: &str = env!("CARGO_MANIFEST_DIR");

/// Absolute path of a bundled file, e.g. `path("two_link.urdf")`.
pub fn path(file: &str) -> std::path::PathBuf {
    std::path::Path::new(ROBOTS_DIR).join(file)
}

/// The two-link arm and the barriers of its sidecar.
pub mod two_link {
    include!(concat!(env!("OUT_DIR"), "/two_link.rs"));
}
/// The UR5.
pub mod ur5 {
    include!(concat!(env!("OUT_DIR"), "/ur5.rs"));
}
/// The Panda, finger mimic coupled (8 coordinates).
pub mod panda {
    include!(concat!(env!("OUT_DIR"), "/panda.rs"));
}
/// The Panda as Pinocchio reads it (9 coordinates).
pub mod panda9 {
    include!(concat!(env!("OUT_DIR"), "/panda9.rs"));
}
/// The Panda arm with the fingers locked (7 coordinates).
pub mod panda7 {
    include!(concat!(env!("OUT_DIR"), "/panda7.rs"));
}
/// The simulated robot of the identification example: [`Panda7`] on the parameters of
/// `identification/panda7_truth.toml`.
pub mod panda7_true {
    include!(concat!(env!("OUT_DIR"), "/panda7_true.rs"));
}
/// [`Panda7`] on the parameters `elgen identify --consistent` found from a log of
/// [`Panda7True`] (`identification/panda7_identified.toml`).
pub mod panda7_identified {
    include!(concat!(env!("OUT_DIR"), "/panda7_identified.rs"));
}
/// The Panda arm of the closed-loop scenario (`docs/barriers.md`): fingers locked, link
/// masses symbolic, the scenario's barriers.
pub mod panda_scenario {
    include!(concat!(env!("OUT_DIR"), "/panda_scenario.rs"));
}

/// A simple pendulum, defined by its Lagrangian.
pub mod pendulum {
    include!(concat!(env!("OUT_DIR"), "/pendulum.rs"));
}
/// A cart-pole, defined by its Lagrangian (a cart and a rigid pole).
pub mod cart_pole {
    include!(concat!(env!("OUT_DIR"), "/cart_pole.rs"));
}
/// The paper's two-link arm as point masses plus rotor inertias (no URDF).
pub mod two_link_lagrangian {
    include!(concat!(env!("OUT_DIR"), "/two_link_lagrangian.rs"));
}
/// The paper's two-link arm as explicit M(q) and G(q).
pub mod two_link_explicit {
    include!(concat!(env!("OUT_DIR"), "/two_link_explicit.rs"));
}

/// The two-link arm, UR5, Panda (mimic coupled) and Panda7 (fingers locked) in the
/// rolled form (`Config::form(Form::Rolled)`): constant tables and the recursive
/// algorithms of `elgen_runtime::tree`, the same API as the straight-line models.
pub mod rolled {
    /// The two-link arm (symbolic masses, armature) and its barriers.
    pub mod two_link {
        include!(concat!(env!("OUT_DIR"), "/two_link_rolled.rs"));
    }
    /// UR5.
    pub mod ur5 {
        include!(concat!(env!("OUT_DIR"), "/ur5_rolled.rs"));
    }
    /// Panda, the finger mimic coupled.
    pub mod panda {
        include!(concat!(env!("OUT_DIR"), "/panda_rolled.rs"));
    }
    /// Panda7, the fingers locked.
    pub mod panda7 {
        include!(concat!(env!("OUT_DIR"), "/panda7_rolled.rs"));
    }
    pub use panda::PandaRolled;
    pub use panda7::Panda7Rolled;
    pub use two_link::TwoLinkRolled;
    pub use ur5::Ur5Rolled;
}

pub use cart_pole::CartPole;
pub use pendulum::Pendulum;
pub use two_link_explicit::TwoLinkExplicit;
pub use two_link_lagrangian::TwoLinkLagrangian;

pub use panda::Panda;
pub use panda7::Panda7;
pub use panda7_identified::Panda7Identified;
pub use panda7_true::Panda7True;
pub use panda9::Panda9;
pub use panda_scenario::PandaScenario;
/// Barriers of `two_link.elgen.toml`: the paper's joint box (eq. 36), its wall as printed
/// (eq. 37) and the wall as forward kinematics (`1.5 - z(tip)`).
pub use two_link::{JointBoxBarrier, PrintedWallBarrier, TwoLink, WallBarrier};
pub use ur5::Ur5;
