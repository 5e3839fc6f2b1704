//! The paper's two-link arm written as a struct whose fields are its masses (and lengths
//! and rotor inertias), checked against the same arm generated from
//! `robots/two_link.urdf` — here through the macro's URDF mode, whose fields pick the
//! symbolic parameters. M, C q̇ and G agree to rounding at random states.
//!
//! `cargo run -p elgen-macros --example two_link_struct`
use elgen_macros::EulerLagrange;
use elgen_runtime::{Dynamics, Vector};

/// Point masses at the link ends, joint angles from the horizontal in the vertical x-z
/// plane, rotor inertias as ½ J q̇² (the paper's J1 = J2 = 5).
#[derive(EulerLagrange, Debug, Clone, Copy, PartialEq)]
#[elgen(
    coordinates = ["joint1", "joint2"],
    body(name = "elbow", mass = "m1", position = ["r1*cos(joint1)", "0", "r1*sin(joint1)"]),
    body(
        name = "tip",
        mass = "m2",
        position = [
            "r1*cos(joint1) + r2*cos(joint1 + joint2)",
            "0",
            "r1*sin(joint1) + r2*sin(joint1 + joint2)",
        ],
    ),
    T = "0.5*j1*joint1_dot^2 + 0.5*j2*joint2_dot^2",
    barrier(name = "wall", h = "1.5 - z(tip)"),
)]
pub struct TwoLinkArm {
    /// mass at the end of link 1 [kg]
    #[elgen(default = 0.5)]
    pub m1: f64,
    /// mass at the end of link 2 [kg]
    #[elgen(default = 1.5)]
    pub m2: f64,
    /// link 1 length [m]
    #[elgen(default = 1.0)]
    pub r1: f64,
    /// link 2 length [m]
    #[elgen(default = 0.8)]
    pub r2: f64,
    /// rotor inertia of joint 1 [kg m²]
    #[elgen(default = 5.0)]
    pub j1: f64,
    /// rotor inertia of joint 2 [kg m²]
    #[elgen(default = 5.0)]
    pub j2: f64,
}

/// The same arm from the URDF (and its sidecar's armature); the fields make the two
/// masses runtime parameters.
#[derive(EulerLagrange, Debug, Clone, Copy, PartialEq)]
#[elgen(urdf = "../robots/two_link.urdf")]
pub struct TwoLinkUrdf {
    /// mass of link1 [kg]
    pub link1_mass: f64,
    /// mass of link2 [kg]
    pub link2_mass: f64,
}

fn main() {
    let (a, b) = (TwoLinkArm::default(), TwoLinkUrdf::default());
    let mut worst = 0.0f64;
    let mut seed = 1u64;
    let mut rand = || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((seed >> 11) as f64 / (1u64 << 53) as f64) * 6.0 - 3.0
    };
    for _ in 0..1000 {
        let q = Vector::<2>::new(rand(), rand());
        let qd = Vector::<2>::new(rand(), rand());
        let (ta, tb) = (a.terms(&q, &qd), b.terms(&q, &qd));
        let scale = tb.mass_matrix.amax() + tb.coriolis_times_qd.amax() + tb.gravity.amax();
        let d = (ta.mass_matrix - tb.mass_matrix).amax()
            + (ta.coriolis_times_qd - tb.coriolis_times_qd).amax()
            + (ta.gravity - tb.gravity).amax();
        worst = worst.max(d / scale);
    }
    println!(
        "struct vs URDF, 1000 random states: max relative difference of M, C q̇, G = {worst:.1e}"
    );
    println!(
        "struct parameters {:?}; URDF-mode parameters {:?}",
        TwoLinkArm::PARAMETERS,
        TwoLinkUrdf::PARAMETERS
    );
    assert!(worst < 1e-12, "the two models differ");
}
