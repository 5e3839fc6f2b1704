//! The forward-kinematics barriers of `robots/panda.elgen.toml` in closed loop on the
//! 7-joint Panda (fingers locked, `elgen_robots::panda7`): NFTSM tracks a reference that
//! drives the hand through the table plane; the ECBF-QP filter (both barriers and the
//! URDF's effort limits, solved by clarabel) keeps it above.
//!
//! # Set-up
//! - Plant and nominal model: the generated `Panda7`, plus a small disturbance
//!   `τ_d,i = 0.03 sin(2t + i)` N m (‖τ_d‖ ≤ 0.08 N m).
//! - NFTSM: the paper's Table 1 gains (Λ1 = 2, Λ2 = 1, Γ1 = 2, Γ2 = 5/3, M1 = 1, M2 = 2,
//!   δ = 3.5e-3) with Assumption 1's bound `b = (0.1, 0, 0)` instead of the two-link
//!   arm's `(12, 2.2, 2.8)`, which bounds this disturbance. The Panda's `‖M0⁻¹‖₂` is about
//!   180 (the wrist's smallest mass-matrix eigenvalue is 5.5e-3 kg m²), so the paper's
//!   `b0 = 12` gives `ρ ≈ 2200 rad/s²`: at a 1 kHz control rate that switching gain
//!   chatters (34 N m torque ripple, peaks above the 87 N m effort limit), and in the
//!   robust filter it would tighten the table condition by `‖∇h‖ρ ≈ 1500 m/s²`, which no
//!   admissible torque meets.
//! - Rates: control every 1 ms (zero-order hold), RK4 at 0.5 ms. With the exact nominal
//!   model the error dynamics do not depend on the Panda's inertia; the fastest closed-loop
//!   rates are the ECBF roots (−20, −30 rad/s, i.e. 0.03 per step) and NFTSM's boundary
//!   layer with `ρ + M1 ≈ 19`, which the sampling handles (torque ripple 0.03 N m). The same
//!   runs at 0.1 ms control and RK4 step give the same minima of `h` and
//!   the same tracking error (within 3e-5 m and 1e-5 rad; see `docs/barriers.md`).
//!
//! The per-step time of controller + filter is printed for information only (debug-mode
//! tests; `[profile.test]` has opt-level 1).

use std::time::{Duration, Instant};

use elgen::model::options::ModelOptions;
use elgen_robots::panda7::{Panda7, ReachBarrier, TableBarrier};
use elgen_runtime::{metrics::*, *};

#[path = "../../robots/examples/common/motion.rs"]
mod motion;

/// The Panda's "ready" pose: hand 0.59 m above the base, pointing down.
const Q0: [f64; 7] = [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785];
/// The reference's end pose: hand pointing down, 8.6 cm below the table plane.
const Q_TARGET: [f64; 7] = [0.5, 0.9, 0.0, -1.95, 0.0, 2.85, 0.785];
/// Duration of the move from `Q0` to `Q_TARGET` (s); the target is then held.
const MOVE: f64 = 2.0;
const DURATION: f64 = 3.0;
const CONTROL_PERIOD: f64 = 1e-3;
const RK4_STEP: f64 = 5e-4;

fn gains() -> NftsmGains<7> {
    NftsmGains {
        b: [0.1, 0.0, 0.0],
        ..NftsmGains::paper()
    }
}

fn disturbance(t: f64, _q: &Vector<7>, _qd: &Vector<7>) -> Vector<7> {
    Vector::<7>::from_fn(|i, _| 0.03 * (2.0 * t + i as f64).sin())
}

/// The minimum-jerk move from `Q0` to `Q_TARGET` in `MOVE` s, then the target held.
fn reference(t: f64) -> ReferenceSample<7> {
    motion::reaches(Q0, &[(Q_TARGET, MOVE, f64::INFINITY)], t)
}

/// The URDF's `<limit effort>` of the Panda7's coordinates, read from the model elgen
/// loads (the same options as `robots/build.rs`).
fn effort_limits() -> Vector<7> {
    let path = elgen_robots::path("panda.urdf");
    let opts = ModelOptions::default().with_locked("panda_finger_joint1", 0.02);
    let (model, _) = elgen::load_model(&path, &opts).expect("panda.urdf loads");
    let names: Vec<&str> = model.coordinates.iter().map(|c| c.name.as_str()).collect();
    assert_eq!(names, Panda7::default().coordinate_names());
    Vector::<7>::from_iterator(model.coordinates.iter().map(|c| {
        c.limits
            .effort
            .expect("every arm joint has an effort limit")
    }))
}

/// A control loop that measures the wall-clock time of its ticks.
struct Timed<L> {
    inner: L,
    total: Duration,
    ticks: u32,
}

impl<L: ControlLoop<7>> ControlLoop<7> for Timed<L> {
    fn barrier_names(&self) -> Vec<String> {
        self.inner.barrier_names()
    }

    fn tick(
        &mut self,
        t: f64,
        q: &Vector<7>,
        qd: &Vector<7>,
        reference: &ReferenceSample<7>,
        out: &mut ControlRecord<7>,
    ) -> Result<(), ControlError> {
        let start = Instant::now();
        let r = self.inner.tick(t, q, qd, reference, out);
        self.total += start.elapsed();
        self.ticks += 1;
        r
    }
}

impl<L> Timed<L> {
    fn new(inner: L) -> Self {
        Self {
            inner,
            total: Duration::ZERO,
            ticks: 0,
        }
    }

    fn per_tick_us(&self) -> f64 {
        self.total.as_secs_f64() * 1e6 / f64::from(self.ticks.max(1))
    }
}

fn filter(settings: FilterSettings<7>) -> SafetyFilter<7> {
    let m = Panda7::default();
    SafetyFilter::new(settings)
        .unwrap()
        .with_barrier(TableBarrier::new(m), TableBarrier::gains().unwrap())
        .unwrap()
        .with_barrier(ReachBarrier::new(m), ReachBarrier::gains().unwrap())
        .unwrap()
}

fn config(duration: f64) -> SimConfig<7> {
    SimConfig {
        duration,
        control_period: CONTROL_PERIOD,
        integrator: Integrator::Rk4 { dt: RK4_STEP },
        q0: Vector::<7>::from(Q0),
        qd0: Vector::zeros(),
    }
}

struct Run {
    log: Log<7>,
    per_tick_us: f64,
}

/// The closed loop with `filter` (None: NFTSM alone, barriers monitored).
fn run(filter: Option<SafetyFilter<7>>) -> Run {
    let m = Panda7::default();
    let ctrl = Nftsm::new(m, gains()).unwrap();
    let l = match filter {
        Some(f) => Filtered::with_filter(ctrl, f),
        None => Filtered::unfiltered(ctrl)
            .monitor(TableBarrier::new(m))
            .monitor(ReachBarrier::new(m)),
    };
    let mut l = Timed::new(l);
    let log = simulate(&m, &reference, &mut l, disturbance, &config(DURATION)).unwrap();
    assert!(!has_non_finite(&log));
    assert_eq!(log.barrier_names, ["table", "reach"]);
    Run {
        per_tick_us: l.per_tick_us(),
        log,
    }
}

fn status_counts(log: &Log<7>) -> [usize; 4] {
    [0, 1, 2, 3].map(|c| status_count(log, c))
}

fn within_limits(log: &Log<7>, limits: &Vector<7>) -> bool {
    log.tau
        .iter()
        .all(|t| (0..7).all(|i| t[i].abs() <= limits[i] * (1.0 + 1e-6)))
}

#[test]
fn the_reference_drives_the_hand_through_the_table() {
    let m = Panda7::default();
    let table = TableBarrier::new(m);
    let h_end = table.value(&Vector::<7>::from(Q_TARGET), &Vector::zeros());
    assert!(h_end < -0.08, "target hand height below the table: {h_end}");
    let reach = ReachBarrier::new(m);
    for k in 0..=100 {
        let q = reference(MOVE * k as f64 / 100.0).q;
        assert!(
            reach.value(&q, &Vector::zeros()) > 0.1,
            "reference inside the reach sphere"
        );
    }
}

#[test]
fn fk_barriers_on_the_panda_in_closed_loop() {
    let limits = effort_limits();
    eprintln!("effort limits {:?}", limits.as_slice());

    // NFTSM alone: tracks through the table
    let free = run(None);
    let (free_table, free_reach) = (min_h(&free.log, 0), min_h(&free.log, 1));
    let err_end = max_abs_error(&free.log, DURATION - 0.5, DURATION);
    eprintln!(
        "NFTSM alone: min table h {free_table:.4} m, min reach h {free_reach:.4} m², \
         max |q - q_d| over the last 0.5 s {err_end:.2e} rad, max |τ| {:.1} N m, \
         {:.1} µs per step",
        max_abs_torque(&free.log, 0.0, DURATION),
        free.per_tick_us
    );
    assert!(
        free_table < -0.05,
        "unfiltered, the hand goes several cm through the table: {free_table}"
    );
    assert!(err_end < 5e-3, "NFTSM tracks on the Panda: {err_end}");

    // the robust filter, both barriers and the effort limits (clarabel)
    let robust = run(Some(filter(FilterSettings {
        robust: true,
        torque_limits: Some(TorqueLimits::symmetric(limits)),
        ..Default::default()
    })));
    let (rob_table, rob_reach) = (min_h(&robust.log, 0), min_h(&robust.log, 1));
    let rob_final = *robust.log.h[0].last().unwrap();
    let rob_status = status_counts(&robust.log);
    eprintln!(
        "robust filter + effort limits: min table h {rob_table:.3e} m (final {rob_final:.4}), \
         min reach h {rob_reach:.4} m², status [unconstrained, projected, relaxed, \
         fallback] {rob_status:?}, {:.1} µs per step (controller + filter)",
        robust.per_tick_us
    );
    assert!(
        rob_table >= -1e-6,
        "robust filter keeps the hand above: {rob_table}"
    );
    assert!(
        rob_reach >= -1e-6,
        "and inside the reach sphere: {rob_reach}"
    );
    assert!(rob_status[1] > 0, "the filter acted");
    assert_eq!(rob_status[2] + rob_status[3], 0, "feasible throughout");
    assert!(within_limits(&robust.log, &limits));

    // the paper's filter (nominal model only), same set-up
    let paper = run(Some(filter(FilterSettings {
        robust: false,
        torque_limits: Some(TorqueLimits::symmetric(limits)),
        ..Default::default()
    })));
    let (pap_table, pap_reach) = (min_h(&paper.log, 0), min_h(&paper.log, 1));
    let pap_final = *paper.log.h[0].last().unwrap();
    let pap_status = status_counts(&paper.log);
    eprintln!(
        "paper's filter + effort limits: min table h {pap_table:.3e} m (final {pap_final:.4}), \
         min reach h {pap_reach:.4} m², status {pap_status:?}, {:.1} µs per step",
        paper.per_tick_us
    );
    assert!(
        pap_table > -1e-3,
        "paper's filter: small dip at most: {pap_table}"
    );
    assert!(within_limits(&paper.log, &limits));
}

/// Effort limits far too small to hold the arm against gravity (joint 4 needs about 22 N m
/// in the start pose): the arm sags onto the table, the table condition then demands an
/// upward acceleration no admissible torque gives, the hard QP is infeasible and the
/// filter returns the documented fallback: the relaxed (slack) solution, status `Relaxed`,
/// within the limits, no NaN.
#[test]
fn infeasible_torque_limits_get_the_relaxed_fallback() {
    let limits = Vector::<7>::repeat(2.0);
    let m = Panda7::default();
    let ctrl = Nftsm::new(m, gains()).unwrap();
    let f = filter(FilterSettings {
        robust: true,
        torque_limits: Some(TorqueLimits::symmetric(limits)),
        ..Default::default()
    });
    let mut l = Timed::new(Filtered::with_filter(ctrl, f));
    let log = simulate(&m, &reference, &mut l, disturbance, &config(1.0)).unwrap();
    let counts = status_counts(&log);
    let max_slack = log.slack.iter().copied().fold(0.0, f64::max);
    eprintln!(
        "2 N m limits: status [unconstrained, projected, relaxed, fallback] {counts:?}, \
         min table h {:.4} m, max slack {max_slack:.3e}, {:.1} µs per step",
        min_h(&log, 0),
        l.per_tick_us()
    );
    assert!(!has_non_finite(&log), "no NaN anywhere");
    assert!(
        counts[2] > 0,
        "the relaxed fallback is reported: {counts:?}"
    );
    assert!(max_slack > 0.0, "with its slack");
    assert!(
        within_limits(&log, &limits),
        "the relaxed torque obeys the limits"
    );
}
