//! Shared helpers of the integration tests: a small deterministic random generator and
//! the bundled robots with the model options each test battery runs.
#![allow(dead_code)]

use elgen::model::Model;

/// SplitMix64: deterministic, dependency-free random numbers for test states.
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Self {
        Rng(seed)
    }
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [lo, hi).
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * ((self.next_u64() >> 11) as f64 / (1u64 << 53) as f64)
    }
    pub fn vec(&mut self, n: usize, lo: f64, hi: f64) -> Vec<f64> {
        (0..n).map(|_| self.uniform(lo, hi)).collect()
    }
}

/// A bundled robot under one set of model options.
pub struct Robot {
    pub label: &'static str,
    pub model: Model,
}

/// Every bundled robot, in each configuration the batteries cover.
pub fn bundled_robots() -> Vec<Robot> {
    use elgen::model::options::{MimicMode, ModelOptions};
    let dir = elgen_robots::ROBOTS_DIR;
    let load = |file: &str, opts: ModelOptions| {
        let path = std::path::Path::new(dir).join(file);
        elgen::load_model(&path, &opts)
            .unwrap_or_else(|e| panic!("loading {file}: {e}"))
            .0
    };
    vec![
        Robot {
            label: "two_link",
            model: load(
                "two_link.urdf",
                ModelOptions::default()
                    .with_armature("joint1", 5.0)
                    .with_armature("joint2", 5.0),
            ),
        },
        Robot {
            label: "ur5",
            model: load("ur5_robot.urdf", ModelOptions::default()),
        },
        Robot {
            label: "panda (mimic coupled)",
            model: load("panda.urdf", ModelOptions::default()),
        },
        Robot {
            label: "panda (mimic independent)",
            model: load(
                "panda.urdf",
                ModelOptions::default().with_mimic(MimicMode::Independent),
            ),
        },
        Robot {
            label: "panda (fingers locked)",
            model: load(
                "panda.urdf",
                // the second finger mimics the first, so it is locked with it
                ModelOptions::default().with_locked("panda_finger_joint1", 0.02),
            ),
        },
    ]
}

/// Largest absolute entry.
pub fn max_abs(v: impl IntoIterator<Item = f64>) -> f64 {
    v.into_iter().fold(0.0, |a, x| a.max(x.abs()))
}
