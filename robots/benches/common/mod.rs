//! Shared by `benches/dynamics.rs` and `examples/bench_table.rs`: the bundled models as
//! elgen models (for the numeric reference) and seeded random states.

#![allow(dead_code)]

use elgen::model::options::{MimicMode, ModelOptions};
use elgen::model::Model;
use elgen_runtime::Vector;

/// Number of states every benchmark cycles over.
pub const STATES: usize = 20;

/// The elgen model behind a bundled type, loaded with the options of `robots/build.rs`.
pub fn model(name: &str) -> Model {
    let (file, opts) = match name {
        "two_link" => ("two_link.urdf", ModelOptions::default()),
        "ur5" => ("ur5_robot.urdf", ModelOptions::default()),
        "panda" => ("panda.urdf", ModelOptions::default()),
        "panda9" => (
            "panda.urdf",
            ModelOptions::default().with_mimic(MimicMode::Independent),
        ),
        "panda7" => (
            "panda.urdf",
            ModelOptions::default().with_locked("panda_finger_joint1", 0.02),
        ),
        _ => panic!("unknown model {name}"),
    };
    elgen::load_model(&elgen_robots::path(file), &opts)
        .expect("bundled model loads")
        .0
}

/// splitmix64, as in bench/pinocchio/harness.cpp.
pub struct SplitMix64(pub u64);

impl SplitMix64 {
    /// Next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in `[lo, hi)`.
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * ((self.next_u64() >> 11) as f64) * (1.0 / (1u64 << 53) as f64)
    }
}

/// One state, as nalgebra vectors (generated code) and as slices (numeric reference).
pub struct State<const N: usize> {
    pub q: Vector<N>,
    pub qd: Vector<N>,
    pub qdd: Vector<N>,
    pub tau: Vector<N>,
    pub qv: Vec<f64>,
    pub qdv: Vec<f64>,
    pub qddv: Vec<f64>,
    pub tauv: Vec<f64>,
}

/// `STATES` seeded states: q uniform within the joint limits (clipped to ±π), q̇ and q̈
/// uniform in [−2, 2] (the distribution of the Pinocchio harness), τ = M q̈ + C q̇ + G
/// from the numeric reference (forward dynamics' input).
pub fn states<const N: usize>(model: &Model, seed: u64) -> Vec<State<N>> {
    assert_eq!(model.dof(), N);
    let num = elgen::derive::numeric::Numeric::new(model);
    let mut rng = SplitMix64(seed);
    (0..STATES)
        .map(|_| {
            let q: Vec<f64> = model
                .coordinates
                .iter()
                .map(|c| {
                    let l = c.limits;
                    let lo = l
                        .lower
                        .unwrap_or(-std::f64::consts::PI)
                        .max(-std::f64::consts::PI);
                    let hi = l
                        .upper
                        .unwrap_or(std::f64::consts::PI)
                        .min(std::f64::consts::PI);
                    rng.uniform(lo, hi)
                })
                .collect();
            let qd: Vec<f64> = (0..N).map(|_| rng.uniform(-2.0, 2.0)).collect();
            let qdd: Vec<f64> = (0..N).map(|_| rng.uniform(-2.0, 2.0)).collect();
            let tau = num.inverse_dynamics(&q, &qd, &qdd);
            State {
                q: Vector::<N>::from_column_slice(&q),
                qd: Vector::<N>::from_column_slice(&qd),
                qdd: Vector::<N>::from_column_slice(&qdd),
                tau: Vector::<N>::from_column_slice(&tau),
                qv: q,
                qdv: qd,
                qddv: qdd,
                tauv: tau,
            }
        })
        .collect()
}
