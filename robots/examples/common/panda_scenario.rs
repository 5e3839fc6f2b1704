//! The closed-loop Panda scenario of `docs/barriers.md` (issue 17), shared by
//! `examples/panda_scenario.rs` (metrics table and plots) and `tests/panda_scenario.rs`
//! (the assertions), included by `#[path]`.
//!
//! - **Arm**: `elgen_robots::PandaScenario`, generated from `panda_scenario.elgen.toml`
//!   (the Panda, fingers locked half open, link masses symbolic) with its 35 barriers: the
//!   table, three obstacle balls, the joint position and velocity limits of the URDF.
//! - **True vs nominal**: the nominal model (controller and filter) has the URDF's masses;
//!   the plant's links are 10 % heavier and its hand carries an unmodelled 0.5 kg payload.
//! - **Disturbance**: the paper's shape (`2 sin t + 0.5 sin 200πt`, `cos 2t + 0.5 sin
//!   200πt`, alternating over the joints) scaled by [`DISTURBANCE_SCALE`] (peaks 0.25 and
//!   0.15 N m).
//! - **Reference**: quintic blends between reach targets, each held (0.5 s, the last
//!   1.5 s): one whose straight joint-space path takes the hand through ball A, one past
//!   joint 7's upper limit, one below the table beside ball B reached too fast for joint
//!   1's velocity limit, then back to the ready pose.
//! - **Controller**: NFTSM with the gains elgen derives from the model
//!   (`elgen::gains::nftsm_settings`, as the generated controller crate does), the filter
//!   over every barrier (one generated `BarrierGroup`) and the URDF's effort limits.
//! - **Rates**: control at 1 kHz with zero-order hold, RK4 at 0.5 ms.

#![allow(dead_code)]

#[path = "motion.rs"]
mod motion;

use std::f64::consts::PI;

use elgen::model::options::ModelOptions;
use elgen_robots::panda_scenario::{PandaScenario, PandaScenarioBarriers};
use elgen_runtime::Metric;
use elgen_runtime::{
    simulate, ControlError, ControlLoop, ControlRecord, FilterSettings, Filtered, Integrator, Log,
    Nftsm, NftsmGains, ReferenceSample, SafetyFilter, SimConfig, TorqueLimits, Vector,
};
use motion::{nftsm_gains, reaches};

/// Control period [s] (zero-order hold).
pub const CONTROL_PERIOD: f64 = 1e-3;
/// RK4 step of the plant [s].
pub const RK4_STEP: f64 = 5e-4;

/// The Panda's "ready" pose.
pub const READY: [f64; 7] = [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785];

/// The reach targets in order: the pose, the duration of the move to it and of the hold
/// after it [s].
pub const TARGETS: [([f64; 7], f64, f64); 4] = [
    // forward left, low: the hand's straight path crosses ball A
    ([0.8, 0.45, 0.0, -1.9, 0.0, 2.35, 0.785], 1.5, 0.5),
    // the wrist turned past joint 7's upper limit (2.8973 rad)
    ([0.8, 0.45, 0.0, -1.9, 0.0, 2.35, 3.0], 2.0, 0.5),
    // forward right, 8 cm below the table beside ball B, too fast for joint 1's 2.175 rad/s
    ([-0.7, 0.9, 0.0, -1.95, 0.0, 2.85, 2.8], 1.2, 0.5),
    // back to the ready pose, held 1.5 s
    (READY, 2.0, 1.5),
];

/// Duration of the whole run [s].
pub fn duration() -> f64 {
    TARGETS.iter().map(|(_, m, h)| m + h).sum()
}

/// The time each hold ends [s].
pub fn hold_ends() -> Vec<f64> {
    let mut t = 0.0;
    TARGETS
        .iter()
        .map(|(_, m, h)| {
            t += m + h;
            t
        })
        .collect()
}

/// The reference at `t`: a blend from the previous target to the next, then a hold.
pub fn reference(t: f64) -> ReferenceSample<7> {
    reaches(READY, &TARGETS, t)
}

/// Scale of the paper's disturbance shape on every joint.
pub const DISTURBANCE_SCALE: f64 = 0.1;

/// The paper's disturbance shape on the Panda's joints [N m].
pub fn disturbance(t: f64) -> Vector<7> {
    let hf = 0.5 * (200.0 * PI * t).sin();
    Vector::<7>::from_fn(|i, _| {
        let shape = if i.is_multiple_of(2) {
            2.0 * t.sin() + hf
        } else {
            (2.0 * t).cos() + hf
        };
        DISTURBANCE_SCALE * shape
    })
}

/// A bound of `‖τ_d(t)‖` over all `t` [N m]: the shapes peak at 2.5 (odd joints) and 1.5
/// (even joints).
pub fn disturbance_bound() -> f64 {
    let peaks = (0..7usize).map(|i| if i.is_multiple_of(2) { 2.5 } else { 1.5 });
    DISTURBANCE_SCALE * peaks.map(|p: f64| p * p).sum::<f64>().sqrt()
}

/// The nominal model: the URDF's masses.
pub fn nominal() -> PandaScenario {
    PandaScenario::default()
}

/// The true plant: every link 10 % heavier, and a 0.5 kg payload in the hand (at the
/// hand's centre of mass).
pub fn plant() -> PandaScenario {
    let mut p = PandaScenario::default();
    p.scale_parameters(1.1);
    p.panda_hand_mass += 0.5;
    p
}

fn model() -> elgen::model::Model {
    let (model, _) = elgen::load_model(
        &elgen_robots::path("panda_scenario.elgen.toml"),
        &ModelOptions::default(),
    )
    .expect("panda_scenario.elgen.toml loads");
    model
}

/// NFTSM gains as the generated controller crate chooses them — elgen's defaults derived
/// from the model (`elgen::gains`: `b` for a 50 % model error) — with the disturbance's
/// bound added to `b0` (Assumption 1 bounds model error and disturbance together; a user
/// who knows a bound of the disturbance adds it so).
pub fn gains() -> NftsmGains<7> {
    let mut s = elgen::gains::nftsm_settings(&model(), None).expect("default gains");
    s.b[0] += disturbance_bound();
    nftsm_gains(&s)
}

/// The URDF's `<limit effort>` of each coordinate [N m].
pub fn effort_limits() -> Vector<7> {
    Vector::<7>::from_iterator(model().coordinates.iter().map(|c| {
        c.limits
            .effort
            .expect("every arm joint has an effort limit")
    }))
}

/// Which controller runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Variant {
    /// NFTSM alone (the barriers monitored only).
    Unfiltered,
    /// NFTSM + the paper's ECBF-QP filter.
    Paper,
    /// NFTSM + the robust filter (each row tightened by ‖∇h‖ρ).
    Robust,
    /// The robust filter, its correction minimal in the joint accelerations
    /// (`Metric::Acceleration`) instead of the torques.
    RobustAcceleration,
}

impl Variant {
    /// All variants, in table order.
    pub const ALL: [Variant; 4] = [
        Variant::Unfiltered,
        Variant::Paper,
        Variant::Robust,
        Variant::RobustAcceleration,
    ];

    /// Label for tables and plots.
    pub fn label(self) -> &'static str {
        match self {
            Variant::Unfiltered => "NFTSM alone",
            Variant::Paper => "paper's filter",
            Variant::Robust => "robust filter",
            Variant::RobustAcceleration => "robust filter, acceleration metric",
        }
    }
}

/// CPU time of this thread [ns] (`CLOCK_THREAD_CPUTIME_ID`).
fn thread_cpu_ns() -> f64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `ts` is a valid, writable timespec; the clock id is a constant Linux knows.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    assert_eq!(rc, 0, "clock_gettime(CLOCK_THREAD_CPUTIME_ID)");
    ts.tv_sec as f64 * 1e9 + ts.tv_nsec as f64
}

/// A run's log and the CPU time of each control tick [ns].
pub struct Outcome {
    /// The simulation log (barrier columns: every row of the filter, in the generated
    /// group's order).
    pub log: Log<7>,
    /// CPU time of each tick (nominal model, NFTSM, filter) [ns].
    pub tick_ns: Vec<f64>,
}

/// The filter over every barrier of the scenario and the effort limits.
pub fn filter(robust: bool, metric: Metric) -> SafetyFilter<7> {
    let settings = FilterSettings {
        robust,
        metric,
        torque_limits: Some(TorqueLimits::symmetric(effort_limits())),
        ..FilterSettings::default()
    };
    SafetyFilter::new(settings)
        .expect("valid settings")
        .with_barrier_group(
            PandaScenarioBarriers::new(nominal()),
            &PandaScenarioBarriers::gains().expect("gains checked at generation"),
        )
        .expect("gains match the rows")
}

/// Runs `variant` for the whole scenario.
pub fn run(variant: Variant) -> Outcome {
    let nftsm = Nftsm::new(nominal(), gains()).expect("valid gains");
    let mut control = match variant {
        Variant::Unfiltered => MonitorAll::new(Filtered::unfiltered(nftsm)),
        Variant::Paper => {
            MonitorAll::filtered(Filtered::with_filter(nftsm, filter(false, Metric::Torque)))
        }
        Variant::Robust => {
            MonitorAll::filtered(Filtered::with_filter(nftsm, filter(true, Metric::Torque)))
        }
        Variant::RobustAcceleration => MonitorAll::filtered(Filtered::with_filter(
            nftsm,
            filter(true, Metric::Acceleration),
        )),
    };
    let config = SimConfig {
        duration: duration(),
        control_period: CONTROL_PERIOD,
        integrator: Integrator::Rk4 { dt: RK4_STEP },
        q0: Vector::from(READY),
        qd0: Vector::zeros(),
    };
    let log = simulate(
        &plant(),
        &reference,
        &mut control,
        |t, _, _| disturbance(t),
        &config,
    )
    .expect("the scenario simulates");
    Outcome {
        log,
        tick_ns: control.ns,
    }
}

/// A loop that measures the thread CPU time of each controller tick and reports every
/// barrier row of the scenario: through its filter's report, or (without a filter) by
/// evaluating the barrier group after the tick, outside the timed part.
struct MonitorAll {
    inner: Filtered<Nftsm<PandaScenario, 7>, 7>,
    group: Option<PandaScenarioBarriers>,
    scratch: Vec<elgen_runtime::BarrierTerms<7>>,
    ns: Vec<f64>,
}

impl MonitorAll {
    fn new(inner: Filtered<Nftsm<PandaScenario, 7>, 7>) -> Self {
        Self {
            inner,
            group: Some(PandaScenarioBarriers::new(nominal())),
            scratch: vec![
                elgen_runtime::BarrierTerms::Position {
                    h: 0.0,
                    gradient: Vector::zeros(),
                    curvature: 0.0,
                };
                PandaScenarioBarriers::ROWS
            ],
            ns: Vec::new(),
        }
    }

    fn filtered(inner: Filtered<Nftsm<PandaScenario, 7>, 7>) -> Self {
        Self {
            inner,
            group: None,
            scratch: Vec::new(),
            ns: Vec::new(),
        }
    }
}

impl ControlLoop<7> for MonitorAll {
    fn barrier_names(&self) -> Vec<String> {
        match self.group {
            Some(_) => PandaScenarioBarriers::NAMES
                .iter()
                .map(|s| s.to_string())
                .collect(),
            None => self.inner.barrier_names(),
        }
    }

    fn tick(
        &mut self,
        t: f64,
        q: &Vector<7>,
        qd: &Vector<7>,
        reference: &ReferenceSample<7>,
        out: &mut ControlRecord<7>,
    ) -> Result<(), ControlError> {
        let start = thread_cpu_ns();
        let r = self.inner.tick(t, q, qd, reference, out);
        self.ns.push(thread_cpu_ns() - start);
        r?;
        if let Some(g) = &self.group {
            use elgen_runtime::BarrierGroup;
            g.terms_into(q, qd, &mut self.scratch);
            for (h, terms) in out.h.iter_mut().zip(&self.scratch) {
                *h = terms.h();
            }
        }
        Ok(())
    }
}
