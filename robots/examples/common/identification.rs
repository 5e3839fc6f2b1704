//! Identifying a simulated Panda and tracking on the identified model (issue 18), shared
//! by `examples/identify_panda.rs` (the workflow and its table) and
//! `tests/identification.rs` (the assertions), included by `#[path]`.
//!
//! - **The robot**: `elgen_robots::Panda7True`, the 7-joint Panda (fingers locked) on
//!   the parameters of `identification/panda7_truth.toml` — every body's inertia
//!   scaled by 0.8 … 1.25 and a 1 kg payload in the hand. Nothing below reads that file:
//!   it is the simulated robot's secret, as a real arm's parameters are.
//! - **The experiment**: the robot follows an exciting trajectory (a finite Fourier
//!   series per joint, 5 harmonics of 0.1 Hz, within the joint limits) and logs `q`,
//!   `q̇`, `q̈` and its joint torques with Gaussian noise ([`NOISE`]) at 100 Hz for
//!   [`LOG_DURATION`] s.
//! - **The identification**: what `elgen identify panda.urdf --lock
//!   panda_finger_joint1=0.02 --log LOG --consistent` does, in process (the same
//!   library calls): weighted least squares of the 43 base parameters, then the
//!   physically consistent fit. Its output is committed as
//!   `identification/panda7_identified.toml`, from which `build.rs` generates
//!   `elgen_robots::Panda7Identified` (`Config::params`).
//! - **The tracking**: NFTSM with elgen's gains for the Panda, on three models —
//!   the URDF's (`Panda7`), the identified one and the true one — drives the true robot
//!   along a reference it was not identified on (quintic reaches), 1 kHz control, RK4.

#![allow(dead_code)]

#[path = "motion.rs"]
mod motion;

use std::f64::consts::PI;
use std::path::Path;

use elgen::model::options::ModelOptions;
use elgen_robots::{Panda7, Panda7Identified, Panda7True};
use elgen_runtime::{
    simulate, Dynamics, Filtered, Integrator, Log, Nftsm, NftsmGains, ReferenceSample, SimConfig,
    Vector,
};
use motion::{nftsm_gains, reaches};

/// Torque noise of the log, standard deviation per joint [N m] (about 1 % of the
/// Panda's rated torques, 87 N m on joints 1–4 and 12 N m on 5–7).
pub const NOISE: [f64; 7] = [0.5, 0.5, 0.5, 0.5, 0.1, 0.1, 0.1];
/// Length of the identification experiment [s].
pub const LOG_DURATION: f64 = 20.0;
/// Sampling rate of the log [Hz].
pub const LOG_RATE: f64 = 100.0;
/// Seed of the noise.
pub const SEED: u64 = 0x5eed_0018;

/// The model options of `Panda7`: the fingers locked half open.
pub fn options() -> ModelOptions {
    ModelOptions::default().with_locked("panda_finger_joint1", 0.02)
}

/// The joint limits of the Panda arm [rad] (from `panda.urdf`).
const LOWER: [f64; 7] = [
    -2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175, -2.8973,
];
const UPPER: [f64; 7] = [2.8973, 1.7628, 2.8973, -0.0698, 2.8973, 3.7525, 2.8973];

/// Harmonics of the exciting trajectory and its fundamental frequency [rad/s].
const HARMONICS: usize = 5;
const OMEGA: f64 = 2.0 * PI * 0.1;

/// The exciting trajectory at `t`: per joint `q_i = c_i + a_i Σ_k sin(k ω t + φ_ik) / k`
/// (phases from a fixed table), centred in the joint's range, its amplitude 70 % of the
/// half-range over the bound `Σ 1/k` of the sum and at most 1.2 rad; `q̇`, `q̈` exact.
pub fn exciting(t: f64) -> ReferenceSample<7> {
    let mut q = Vector::<7>::zeros();
    let mut qd = Vector::<7>::zeros();
    let mut qdd = Vector::<7>::zeros();
    let bound: f64 = (1..=HARMONICS).map(|k| 1.0 / k as f64).sum();
    for i in 0..7 {
        let c = 0.5 * (LOWER[i] + UPPER[i]);
        let a = (0.7 * 0.5 * (UPPER[i] - LOWER[i])).min(1.2) / bound;
        q[i] = c;
        for k in 1..=HARMONICS {
            let kf = k as f64;
            // golden-ratio phases: different for every joint and harmonic
            let phi = 2.0 * PI * ((7 * k + i) as f64 * 0.618_033_988_749_895).fract();
            let w = kf * OMEGA;
            let arg = w * t + phi;
            q[i] += a * arg.sin() / kf;
            qd[i] += a * w * arg.cos() / kf;
            qdd[i] -= a * w * w * arg.sin() / kf;
        }
    }
    ReferenceSample { q, qd, qdd }
}

/// xorshift64* and Box–Muller: standard normal samples from a seed.
struct Gaussian(u64);

impl Gaussian {
    fn uniform(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        let x = self.0.wrapping_mul(0x2545_f491_4f6c_dd1d);
        ((x >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }
    fn sample(&mut self) -> f64 {
        let (u, v) = (self.uniform(), self.uniform());
        (-2.0 * u.ln()).sqrt() * (2.0 * PI * v).cos()
    }
}

/// The robot's log of the exciting trajectory: a CSV with `t`, `q1…`, `qd1…`, `qdd1…`,
/// `tau1…` (the true robot's torques plus [`NOISE`]).
pub fn robot_log() -> String {
    let robot = Panda7True::default();
    let mut noise = Gaussian(SEED);
    let mut s = String::from("t");
    for p in ["q", "qd", "qdd", "tau"] {
        for i in 1..=7 {
            s.push_str(&format!(",{p}{i}"));
        }
    }
    s.push('\n');
    let samples = (LOG_DURATION * LOG_RATE) as usize;
    for k in 0..samples {
        let t = k as f64 / LOG_RATE;
        let r = exciting(t);
        let tau = robot.inverse_dynamics(&r.q, &r.qd, &r.qdd);
        s.push_str(&format!("{t}"));
        for v in r.q.iter().chain(r.qd.iter()).chain(r.qdd.iter()) {
            s.push_str(&format!(",{v:e}"));
        }
        for i in 0..7 {
            s.push_str(&format!(",{:e}", tau[i] + NOISE[i] * noise.sample()));
        }
        s.push('\n');
    }
    s
}

/// [`robot_log`] as a robot without velocity or acceleration sensing logs it: `t`,
/// `q1…` (quantized to an encoder's 2⁻¹⁹ rad, about 1.2e-5 rad) and `tau1…` only, for
/// `elgen identify` to differentiate.
pub fn robot_position_log() -> String {
    let quantum = 2.0 * PI / f64::from(1u32 << 19);
    let mut s = String::from("t");
    for p in ["q", "tau"] {
        for i in 1..=7 {
            s.push_str(&format!(",{p}{i}"));
        }
    }
    s.push('\n');
    for line in robot_log().lines().skip(1) {
        let fields: Vec<&str> = line.split(',').collect();
        s.push_str(fields[0]);
        for f in &fields[1..8] {
            let q: f64 = f.parse().expect("a number");
            s.push_str(&format!(",{:e}", (q / quantum).round() * quantum));
        }
        for f in &fields[22..29] {
            s.push_str(&format!(",{f}"));
        }
        s.push('\n');
    }
    s
}

/// The identification `elgen identify … --consistent` runs, on the log `text` (named
/// `file` in messages and in the output): the TOML it writes.
pub fn identify(file: &Path, text: &str) -> String {
    let (model, _) =
        elgen::load_model(&elgen_robots::path("panda.urdf"), &options()).expect("panda loads");
    let fit = elgen::identify::identify_log(&model, file, text, false, true, &mut |_| {})
        .expect("the log identifies");
    fit.identified.to_toml(&model.name, "panda7_log.csv")
}

/// Control period [s] and RK4 step [s] of the tracking runs.
pub const CONTROL_PERIOD: f64 = 1e-3;
pub const RK4_STEP: f64 = 5e-4;

/// The Panda's "ready" pose.
pub const READY: [f64; 7] = [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785];

/// Reach targets of the tracking reference (pose, move time, hold time [s]).
const TARGETS: [([f64; 7], f64, f64); 3] = [
    ([0.9, 0.3, -0.4, -1.6, 0.5, 2.2, 0.0], 1.2, 0.5),
    ([-0.8, -0.4, 0.6, -2.6, -0.7, 1.2, 1.8], 1.2, 0.5),
    (READY, 1.2, 0.5),
];

/// Duration of a tracking run [s].
pub fn tracking_duration() -> f64 {
    TARGETS.iter().map(|(_, m, h)| m + h).sum()
}

/// The tracking reference at `t`: minimum-jerk moves between the targets, each held.
pub fn reference(t: f64) -> ReferenceSample<7> {
    reaches(READY, &TARGETS, t)
}

/// NFTSM gains as the generated controller crate chooses them (`elgen::gains`, from the
/// URDF model: the same gains on every model, so the runs differ only in the model).
pub fn gains() -> NftsmGains<7> {
    let (model, _) =
        elgen::load_model(&elgen_robots::path("panda.urdf"), &options()).expect("panda loads");
    nftsm_gains(&elgen::gains::nftsm_settings(&model, None).expect("default gains"))
}

/// Which model the controller uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Which {
    /// The URDF's parameters (`Panda7`).
    Urdf,
    /// The identified parameters (`Panda7Identified`).
    Identified,
    /// The true parameters (`Panda7True`): the best a model can do.
    True,
}

impl Which {
    /// All, in table order.
    pub const ALL: [Which; 3] = [Which::Urdf, Which::Identified, Which::True];

    /// Label for the table.
    pub fn label(self) -> &'static str {
        match self {
            Which::Urdf => "URDF parameters",
            Which::Identified => "identified",
            Which::True => "true parameters",
        }
    }
}

/// The tracking run of NFTSM on `model`, the true robot as the plant.
fn track_with<D: Dynamics<7>>(model: D) -> Log<7> {
    let nftsm = Nftsm::new(model, gains()).expect("valid gains");
    let mut control = Filtered::unfiltered(nftsm);
    let config = SimConfig {
        duration: tracking_duration(),
        control_period: CONTROL_PERIOD,
        integrator: Integrator::Rk4 { dt: RK4_STEP },
        q0: Vector::from(READY),
        qd0: Vector::zeros(),
    };
    simulate(
        &Panda7True::default(),
        &reference,
        &mut control,
        |_, _, _| Vector::zeros(),
        &config,
    )
    .expect("the tracking run simulates")
}

/// The tracking run of NFTSM on `which` model.
pub fn track(which: Which) -> Log<7> {
    match which {
        Which::Urdf => track_with(Panda7::default()),
        Which::Identified => track_with(Panda7Identified::default()),
        Which::True => track_with(Panda7True::default()),
    }
}

/// A model's torque error against the true robot along the tracking reference: the RMS
/// over time of `‖τ_model − τ_true‖` for the reference's `q`, `q̇`, `q̈` [N m].
pub fn model_error(which: Which) -> f64 {
    let truth = Panda7True::default();
    let steps = (tracking_duration() / CONTROL_PERIOD) as usize;
    let mut sum = 0.0;
    for k in 0..steps {
        let r = reference(k as f64 * CONTROL_PERIOD);
        let tau = match which {
            Which::Urdf => Panda7::default().inverse_dynamics(&r.q, &r.qd, &r.qdd),
            Which::Identified => Panda7Identified::default().inverse_dynamics(&r.q, &r.qd, &r.qdd),
            Which::True => truth.inverse_dynamics(&r.q, &r.qd, &r.qdd),
        };
        sum += (tau - truth.inverse_dynamics(&r.q, &r.qd, &r.qdd)).norm_squared();
    }
    (sum / steps as f64).sqrt()
}

/// RMS over time of the tracking error's norm, and its largest norm [rad].
pub fn tracking_error(log: &Log<7>) -> (f64, f64) {
    let e = log.error();
    let rms = (e.iter().map(|x| x.norm_squared()).sum::<f64>() / e.len() as f64).sqrt();
    let max = e.iter().map(|x| x.norm()).fold(0.0_f64, f64::max);
    (rms, max)
}
