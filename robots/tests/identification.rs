//! The identification example (`examples/identify_panda.rs`, set-up in
//! `examples/common/identification.rs`): the committed identified parameters are what the
//! identification of the simulated robot's log gives, the identified model predicts the
//! true robot's torques better than one noisy measurement does, and NFTSM tracks on it
//! where it does not on the URDF's parameters.

#[path = "../examples/common/identification.rs"]
mod identification;

use elgen_robots::{Panda7Identified, Panda7True};
use elgen_runtime::{Dynamics, Vector};
use identification::{
    identify, model_error, options, reference, robot_log, robot_position_log, track,
    tracking_duration, tracking_error, Which, CONTROL_PERIOD, NOISE,
};

/// The committed `identification/panda7_identified.toml` (from which `Panda7Identified`
/// is generated) is the output of the identification of `robot_log()`: a fresh run's
/// parameters, loaded by elgen (`ModelOptions::with_params`), have the dynamics of
/// `Panda7Identified` along the tracking reference.
///
/// Tolerance: the consistent fit stops when its duality-gap bound is below 1e-7 of the
/// least-squares RSS (docs/identification.md), so each run's weighted residuals are within
/// `2 · 1e-7 · RSS` of the optimum's; over the log's 2 000 samples (RSS ≈ 1.4e4, largest σ
/// 0.5 N m) that is an RMS torque difference of at most `0.5 · √(2e-7 · 1.4e4 / 2000)`
/// ≈ 6e-4 N m per run from the optimum, 1.2e-3 N m between two runs.
#[test]
fn committed_parameters_are_the_identifications_output() {
    let dir = std::env::temp_dir().join(format!("elgen_identification_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let log = robot_log();
    let toml = identify(std::path::Path::new("panda7_log.csv"), &log);
    let file = dir.join("panda7_identified.toml");
    std::fs::write(&file, &toml).unwrap();
    let (fresh, _) = elgen::load_model(
        &elgen_robots::path("panda.urdf"),
        &options().with_params(&file),
    )
    .expect("the fresh parameters load");
    let fresh = elgen::derive::numeric::Numeric::new(&fresh);
    let committed = Panda7Identified::default();
    let steps = (tracking_duration() / CONTROL_PERIOD) as usize;
    let mut sum = 0.0;
    for k in 0..steps {
        let r = reference(k as f64 * CONTROL_PERIOD);
        let tau = fresh.inverse_dynamics(r.q.as_slice(), r.qd.as_slice(), r.qdd.as_slice());
        let want = committed.inverse_dynamics(&r.q, &r.qd, &r.qdd);
        sum += (Vector::<7>::from_column_slice(&tau) - want).norm_squared();
    }
    let rms = (sum / steps as f64).sqrt();
    std::fs::remove_dir_all(&dir).ok();
    assert!(
        rms <= 1.2e-3,
        "the committed identified parameters differ from a fresh identification by {rms:.3e} N m RMS: rerun `cargo run --release -p elgen-robots --example identify_panda -- --write`"
    );
}

/// The identified model's torques along a reference it was not identified on are closer
/// to the true robot's than one noisy measurement is (`‖σ‖`, the noise of one logged
/// sample), while the URDF's parameters are not: the truth differs from the URDF.
#[test]
fn identified_model_predicts_the_true_torques() {
    let sigma = Vector::<7>::from(NOISE).norm();
    let identified = model_error(Which::Identified);
    let urdf = model_error(Which::Urdf);
    assert!(
        identified < sigma,
        "identified model's torque error {identified:.3e} N m RMS ≥ ‖σ‖ = {sigma:.3e}"
    );
    assert!(
        urdf > 3.0 * sigma,
        "the URDF's error {urdf:.3e} N m is not above 3‖σ‖: the example shows nothing"
    );
    // the generated Panda7True is the truth the log came from
    let truth = Panda7True::default();
    let r = reference(0.7);
    assert_eq!(
        model_error(Which::True),
        0.0,
        "{:?}",
        truth.inverse_dynamics(&r.q, &r.qd, &r.qdd)
    );
}

/// NFTSM with elgen's default gains on the identified model tracks the true robot with an
/// RMS error a hundredth of the URDF model's or less (whose error exceeds what the
/// default robust gain covers on the wrist, with the payload) — the true model's is the
/// floor.
#[test]
fn nftsm_tracks_on_the_identified_model() {
    let (urdf, _) = tracking_error(&track(Which::Urdf));
    let (identified, _) = tracking_error(&track(Which::Identified));
    let (truth, _) = tracking_error(&track(Which::True));
    assert!(
        identified.is_finite() && identified * 100.0 <= urdf,
        "tracking RMS: identified {identified:.3e} rad, URDF {urdf:.3e} rad"
    );
    assert!(
        truth <= identified,
        "true {truth:.3e} > identified {identified:.3e}"
    );
}

/// A positions-only log (`t`, quantized `q`, `τ`): `elgen identify` differentiates the
/// positions (Savitzky–Golay) and the identified model still predicts the true torques
/// along the tracking reference better than one noisy measurement.
#[test]
fn positions_only_log_identifies() {
    let dir = std::env::temp_dir().join(format!("elgen_identification_q_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let toml = identify(
        std::path::Path::new("panda7_q_log.csv"),
        &robot_position_log(),
    );
    let file = dir.join("identified.toml");
    std::fs::write(&file, &toml).unwrap();
    let (model, _) = elgen::load_model(
        &elgen_robots::path("panda.urdf"),
        &options().with_params(&file),
    )
    .expect("the parameters load");
    std::fs::remove_dir_all(&dir).ok();
    let numeric = elgen::derive::numeric::Numeric::new(&model);
    let truth = Panda7True::default();
    let steps = (tracking_duration() / CONTROL_PERIOD) as usize;
    let mut sum = 0.0;
    for k in 0..steps {
        let r = reference(k as f64 * CONTROL_PERIOD);
        let tau = numeric.inverse_dynamics(r.q.as_slice(), r.qd.as_slice(), r.qdd.as_slice());
        sum += (Vector::<7>::from_column_slice(&tau) - truth.inverse_dynamics(&r.q, &r.qd, &r.qdd))
            .norm_squared();
    }
    let rms = (sum / steps as f64).sqrt();
    let sigma = Vector::<7>::from(NOISE).norm();
    assert!(
        rms < sigma,
        "positions-only identification: torque error {rms:.3e} N m RMS ≥ ‖σ‖ = {sigma:.3e}"
    );
    eprintln!("positions-only identification: torque error {rms:.3e} N m RMS");
}
