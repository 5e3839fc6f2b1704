//! The paper's section 4 claims, asserted quantitatively on the reproduction runs
//! (10 s, RK4 at dt = 1e-4, control held for each step, i.e. 10 kHz zero-order hold;
//! nominal masses 0.4/1.2, plant 0.5/1.5, the paper's disturbance on unless stated).
//!
//! Figures in brackets are those of an independent prototype of the same runs; ours are
//! printed by each test (`cargo test -- --nocapture`).

use elgen_runtime::metrics::*;
use elgen_runtime::reference::two_link::{PrintedWall, TipWall, TwoLink};
use elgen_runtime::scenarios::*;
use elgen_runtime::Integrator;

fn models() -> (TwoLink, TwoLink) {
    (TwoLink::paper_true(), TwoLink::paper_nominal())
}

/// 4.1: "the sliding surfaces converged to zero within 0.5 s" and the tracking error
/// converges to zero.
#[test]
fn tracking_nftsm_reaches_and_converges() {
    let (plant, nominal) = models();
    let log = tracking(
        &plant,
        &nominal,
        ControllerKind::Nftsm,
        &RunOptions::default(),
    )
    .unwrap();
    assert!(!has_non_finite(&log), "NaN/inf in the NFTSM run");
    // Bound 0.5 s: the paper's claim (fig. 7). ‖s‖ < 0.05 is "zero" at the scale of the
    // initial ‖s‖ ≈ 3 (prototype: 0.405 s).
    let reach = surface_reaching_time(&log, 0.05).expect("‖s‖ never settles below 0.05");
    // Bound 2.5 s: convergence of ‖ε1‖ below 1 cm for good after reaching at 0.4 s, i.e.
    // within about 2 s of sliding (prototype: 2.22 s).
    let settle = tracking_settle_time(&log, 0.01).expect("‖ε1‖ never settles below 0.01");
    // Bound 1e-3 rad: on the surface the residual error is set by the boundary layer δ of
    // eq. 23 (prototype: about 5e-4, proportional to δ = 3.5e-3).
    let err = max_abs_error(&log, 5.0, 10.0);
    eprintln!(
        "NFTSM: reach {reach:.4} s, settle {settle:.4} s, max |ε1| on [5,10] s {err:.3e} rad"
    );
    assert!(reach < 0.5, "surfaces reached at {reach} s");
    assert!(settle < 2.5, "error settled at {settle} s");
    assert!(err < 1e-3, "max error {err}");
}

/// 4.1, the comparison controller: same metrics reported beside NFTSM. The paper says its
/// ANTSM keeps fluctuating; our NTSM (see `ntsm` module docs for why it is not the
/// paper's ANTSM) is only asserted to be finite and to converge at all.
#[test]
fn tracking_ntsm_metrics_reported() {
    let (plant, nominal) = models();
    let log = tracking(
        &plant,
        &nominal,
        ControllerKind::Ntsm,
        &RunOptions::default(),
    )
    .unwrap();
    assert!(!has_non_finite(&log), "NaN/inf in the NTSM run");
    let reach = surface_reaching_time(&log, 0.05);
    let settle = tracking_settle_time(&log, 0.01);
    let err = max_abs_error(&log, 5.0, 10.0);
    eprintln!("NTSM: reach {reach:?} s, settle {settle:?} s, max |ε1| on [5,10] s {err:.3e} rad");
    assert!(err < 1e-2);
}

/// The 0.5 sin(200πt) disturbance and δ = 3.5e-3 need a fast loop: with the control held
/// for 1 ms the torque chatters by tens of N m for about 0.5 s after reaching; at 0.1 ms it
/// does not. This is why the examples run the controller at 10 kHz.
#[test]
fn sampling_rate_matters() {
    let (plant, nominal) = models();
    let slow = RunOptions {
        control_period: 1e-3,
        duration: 1.2,
        ..RunOptions::default()
    };
    let fast = RunOptions {
        duration: 1.2,
        ..RunOptions::default()
    };
    let l1 = tracking(&plant, &nominal, ControllerKind::Nftsm, &slow).unwrap();
    let l10 = tracking(&plant, &nominal, ControllerKind::Nftsm, &fast).unwrap();
    let r1 = torque_ripple(&l1, 0.45, 1.0, 0.005);
    let r10 = torque_ripple(&l10, 0.45, 1.0, 0.005);
    eprintln!("torque ripple on [0.45, 1] s: 1 kHz {r1:.2} N m, 10 kHz {r10:.2} N m");
    // "Tens of N m" at 1 kHz, an order of magnitude less at 10 kHz.
    assert!(r1 > 10.0, "1 kHz ripple {r1}");
    assert!(r10 < r1 / 5.0, "10 kHz ripple {r10}");
}

/// 4.2: "h ≥ 0 always" under the joint box of eq. 36.
#[test]
fn joint_box_stays_inside() {
    let (plant, nominal) = models();
    let o = RunOptions::default();
    let paper = joint_box(&plant, &nominal, FilterMode::Paper, &o).unwrap();
    let robust = joint_box(&plant, &nominal, FilterMode::Robust, &o).unwrap();
    let (hp, hr) = (min_h(&paper, 0), min_h(&robust, 0));
    eprintln!("joint box: min h paper filter {hp:.3e}, robust filter {hr:.3e}");
    assert!(!has_non_finite(&paper) && !has_non_finite(&robust));
    // The paper's filter uses the nominal model only; ḧ then contains ∇h·d it does not
    // account for, so it can dip below 0 by the model mismatch (prototype: −1.2e-3).
    // Bound −2e-3: that dip with margin; a filter bug gives O(1) violations (−6 without).
    assert!(hp >= -2e-3, "paper filter min h {hp}");
    // The robust variant tightens by ‖∇h‖ρ ≥ |∇h·d| (Assumption 1), so only the
    // discretization remains: bound −1e-6. (h(0) = 0 exactly: q(0) = [1, 0] is on the
    // boundary.)
    assert!(hr >= -1e-6, "robust filter min h {hr}");
}

/// 4.2 with the true model as nominal and no disturbance: the paper's filter is then
/// exact in continuous time, and what is left is the zero-order hold: the condition is
/// enforced at the tick and the state moves during the held step, an O(dt) effect.
/// Ours: −7.1e-7 at dt = 1e-4, halving with dt (the prototype reported −1e-14; we could
/// not reproduce that figure with a held control). Bound −1e-6, plus the O(dt) scaling.
#[test]
fn joint_box_exact_model_only_discretization_error() {
    let plant = TwoLink::paper_true();
    let o = RunOptions {
        disturbance: false,
        duration: 3.0,
        ..RunOptions::default()
    };
    let a = joint_box(&plant, &plant, FilterMode::Paper, &o).unwrap();
    let o2 = RunOptions {
        control_period: 5e-5,
        integrator: Integrator::Rk4 { dt: 5e-5 },
        ..o
    };
    let b = joint_box(&plant, &plant, FilterMode::Paper, &o2).unwrap();
    let (ha, hb) = (min_h(&a, 0), min_h(&b, 0));
    eprintln!("exact model: min h {ha:.3e} at dt = 1e-4, {hb:.3e} at dt = 5e-5");
    assert!(ha >= -1e-6, "min h {ha}");
    let ratio = hb / ha;
    assert!(ratio > 0.35 && ratio < 0.65, "not O(dt): ratio {ratio}");
}

/// 4.3: reaches q_d = [π, π] in about 3 s without touching the (printed) wall; NFTSM alone
/// hits it.
#[test]
fn wall_is_avoided_with_the_filter_and_hit_without() {
    let (plant, nominal) = models();
    let o = RunOptions::default();
    let filtered = wall(
        &plant,
        &nominal,
        PrintedWall::paper(),
        TipWall::paper(),
        FilterMode::Paper,
        &o,
    )
    .unwrap();
    let alone = wall(
        &plant,
        &nominal,
        PrintedWall::paper(),
        TipWall::paper(),
        FilterMode::Off,
        &o,
    )
    .unwrap();
    let hf = min_h(&filtered, 0);
    let settle = tracking_settle_time(&filtered, 0.01).expect("never settles");
    let ha = min_h(&alone, 0);
    eprintln!(
        "wall: filtered min h {hf:.3e} (tip clearance {:.3}), settles {settle:.3} s; alone min h {ha:.3} (tip {:.3})",
        min_h(&filtered, 1),
        min_h(&alone, 1)
    );
    assert!(!has_non_finite(&filtered) && !has_non_finite(&alone));
    // Bound −1e-6: only discretization may remain (prototype: +3.8e-4, the mismatch
    // happens to act away from the wall here).
    assert!(hf >= -1e-6, "filtered min h {hf}");
    // Bound 3.5 s: "about 3 s" (prototype: 2.83 s).
    assert!(settle < 3.5, "settled at {settle}");
    // Bound −0.1: NFTSM alone goes clearly through (prototype: −0.30).
    assert!(ha < -0.1, "NFTSM alone min h {ha}");
}

/// Beyond the paper: the printed barrier is not the tip height. Filtering on it lets the
/// real tip cross the wall; the forward-kinematics barrier keeps it below.
#[test]
fn printed_wall_is_not_the_tip_height() {
    let (plant, nominal) = models();
    let o = RunOptions {
        duration: 4.0,
        ..RunOptions::default()
    };
    let printed = wall(
        &plant,
        &nominal,
        PrintedWall::paper(),
        TipWall::paper(),
        FilterMode::Paper,
        &o,
    )
    .unwrap();
    let tip = wall(
        &plant,
        &nominal,
        TipWall::paper(),
        PrintedWall::paper(),
        FilterMode::Paper,
        &o,
    )
    .unwrap();
    let (cp, ct) = (min_h(&printed, 1), min_h(&tip, 0));
    eprintln!("tip clearance: printed filter {cp:.3} m, tip filter {ct:.3} m");
    assert!(
        cp < -0.1,
        "printed-barrier filter should let the tip cross: {cp}"
    );
    assert!(ct > 0.0, "tip filter clearance {ct}");
}
