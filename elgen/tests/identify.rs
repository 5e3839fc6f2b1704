//! `elgen identify`: the base parameters of the UR5 recovered from a synthetic log (exactly
//! without noise, within their reported standard deviations with noise), and bad logs
//! refused with the file, the line and what is wrong.

mod common;
use common::Succeeds;

use std::path::Path;

use elgen::derive::base_parameters::base_parameters;
use elgen::derive::numeric::Numeric;
use elgen::derive::regressor::{columns, parameters};
use elgen::identify::{identify, read_log, IdentifyError};
use elgen::model::options::ModelOptions;
use elgen::model::Model;

use common::Rng;

fn ur5() -> Model {
    elgen::load_model(
        &common::robots().join("ur5_robot.urdf"),
        &ModelOptions::default(),
    )
    .unwrap()
    .0
}

/// A CSV log of `samples` random states of `model`, torques from its inverse dynamics plus
/// Gaussian noise of standard deviation `noise[i]` on joint `i`; with a time column the
/// identification must ignore.
fn log(model: &Model, samples: usize, noise: &[f64], seed: u64) -> String {
    let n = model.dof();
    let num = Numeric::new(model);
    let mut rng = Rng(seed);
    let mut s = String::from("t");
    for p in ["q", "qd", "qdd", "tau"] {
        for i in 1..=n {
            s.push_str(&format!(",{p}{i}"));
        }
    }
    s.push('\n');
    for k in 0..samples {
        let q: Vec<f64> = (0..n).map(|_| rng.uniform(-3.0, 3.0)).collect();
        let qd: Vec<f64> = (0..n).map(|_| rng.uniform(-2.0, 2.0)).collect();
        let qdd: Vec<f64> = (0..n).map(|_| rng.uniform(-5.0, 5.0)).collect();
        let mut tau = num.inverse_dynamics(&q, &qd, &qdd);
        for (t, sd) in tau.iter_mut().zip(noise) {
            *t += sd * rng.normal();
        }
        s.push_str(&format!("{}", k as f64 * 1e-3));
        for v in q.iter().chain(&qd).chain(&qdd).chain(&tau) {
            s.push_str(&format!(",{v:?}"));
        }
        s.push('\n');
    }
    s
}

#[test]
fn ur5_base_parameters_are_recovered() {
    let model = ur5();
    let cols = columns(&model, false);
    let base = base_parameters(&model, &cols).unwrap();
    assert_eq!(base.len(), 36);
    let truth = base.map(&parameters::<f64>(
        &model,
        &model.default_parameters(),
        &cols,
    ));
    let file = Path::new("ur5.csv");

    // without noise: exact to the conditioning of the stack
    let samples = read_log(file, &log(&model, 400, &[0.0; 6], 1), 6).unwrap();
    assert_eq!(samples.ignored_columns, ["t"]);
    let id = identify(&model, &cols, &base, &samples, file).unwrap();
    let scale = truth.iter().fold(0.0_f64, |a, x| a.max(x.abs()));
    for (i, (b, t)) in id.beta.iter().zip(&truth).enumerate() {
        assert!(
            (b - t).abs() <= 1e-12 * id.condition * scale,
            "β{i} = {b} vs {t} (condition {:e})",
            id.condition
        );
    }

    // with noise (larger on the shoulder): within 5 standard deviations, and the
    // reported residuals are the noise's
    let noise = [0.2, 0.2, 0.1, 0.02, 0.02, 0.02];
    let samples = read_log(file, &log(&model, 4000, &noise, 2), 6).unwrap();
    let id = identify(&model, &cols, &base, &samples, file).unwrap();
    for (i, ((b, t), sd)) in id.beta.iter().zip(&truth).zip(&id.std).enumerate() {
        assert!(sd.is_finite() && *sd > 0.0, "std of β{i}: {sd}");
        assert!((b - t).abs() <= 5.0 * sd, "β{i} = {b} ± {sd} vs {t}");
    }
    for (r, sd) in id.residual_rms.iter().zip(&noise) {
        assert!(
            (r / sd - 1.0).abs() < 0.1,
            "residual RMS {r} for noise {sd}"
        );
    }
    assert!(id.condition > 1.0 && id.condition.is_finite());
    let toml: toml::Table = id.to_toml("ur5", "ur5.csv").parse().unwrap();
    assert_eq!(toml["base_parameter"].as_array().unwrap().len(), 36);
}

fn log_error(text: &str) -> String {
    match read_log(Path::new("log.csv"), text, 2) {
        Err(e) => e.to_string(),
        Ok(_) => panic!("accepted:\n{text}"),
    }
}

#[test]
fn bad_logs_are_refused_with_file_line_and_reason() {
    let head = "q1,q2,qd1,qd2,qdd1,qdd2,tau1,tau2";
    let e = log_error("q1,q2,qd1,qd2,qdd1,qdd2,tau1\n");
    assert!(e.contains("log.csv:1:") && e.contains("tau2"), "{e}");
    let e = log_error(&format!("{head},q1\n"));
    assert!(
        e.contains("log.csv:1:") && e.contains("`q1` appears twice"),
        "{e}"
    );
    let e = log_error(&format!("# a comment\n{head}\n1,2,3,4,5,6,7,8\n1,2,3\n"));
    assert!(
        e.contains("log.csv:4:") && e.contains("3 fields, the header has 8"),
        "{e}"
    );
    let e = log_error(&format!("{head}\n1,2,3,4,5,NaN,7,8\n"));
    assert!(
        e.contains("log.csv:2:") && e.contains("`qdd2`") && e.contains("not finite"),
        "{e}"
    );
    let e = log_error(&format!("{head}\n1,2,3,4,5,x,7,8\n"));
    assert!(
        e.contains("log.csv:2:") && e.contains("`x` is not a number"),
        "{e}"
    );
    let e = log_error("");
    assert!(e.contains("empty"), "{e}");

    // too few samples, and a log that does not move (no excitation)
    let model = ur5();
    let cols = columns(&model, false);
    let base = base_parameters(&model, &cols).unwrap();
    let file = Path::new("ur5.csv");
    let few = read_log(file, &log(&model, 3, &[0.0; 6], 3), 6).unwrap();
    let e = identify(&model, &cols, &base, &few, file).unwrap_err();
    assert!(matches!(e, IdentifyError::TooFewSamples { .. }), "{e}");
    assert!(
        e.to_string().contains("18 equations") && e.to_string().contains("36 base"),
        "{e}"
    );
    let one_state = log(&model, 1, &[0.0; 6], 4);
    let row = one_state.lines().nth(1).unwrap();
    let still = format!(
        "{}\n{}",
        one_state.lines().next().unwrap(),
        std::iter::repeat_n(format!("{row}\n"), 50).collect::<String>()
    );
    let still = read_log(file, &still, 6).unwrap();
    let e = identify(&model, &cols, &base, &still, file).unwrap_err();
    assert!(matches!(e, IdentifyError::NotExcited { .. }), "{e}");
    assert!(
        e.to_string().contains("does not excite base parameter"),
        "{e}"
    );
}

#[test]
fn cli_identifies_and_never_overwrites_an_input() {
    let dir = common::scratch("identify_cli");
    let model = ur5();
    let csv = dir.join("ur5.csv");
    std::fs::write(&csv, log(&model, 300, &[0.01; 6], 5)).unwrap();
    let urdf = common::robots().join("ur5_robot.urdf");
    let out = dir.join("identified.toml");
    let run = common::elgen()
        .arg("identify")
        .arg(&urdf)
        .arg("--log")
        .arg(&csv)
        .arg("--out")
        .arg(&out)
        .succeeds();
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(stderr.contains("columns not used: t"), "{stderr}");
    let toml: toml::Table = std::fs::read_to_string(&out).unwrap().parse().unwrap();
    assert_eq!(toml["base_parameter"].as_array().unwrap().len(), 36);
    assert_eq!(toml["nominal"].as_array().unwrap().len(), 36);
    assert!(!toml.contains_key("consistent_rss"));

    // --consistent: the fit's statistics, a consistent value per base parameter, and
    // full parameters that load back without an inertia warning
    let consistent = dir.join("consistent.toml");
    let run = common::elgen()
        .arg("identify")
        .arg(&urdf)
        .arg("--log")
        .arg(&csv)
        .arg("--consistent")
        .arg("--out")
        .arg(&consistent)
        .succeeds();
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(
        stderr.contains("physically consistent fit: weighted RSS"),
        "{stderr}"
    );
    let toml: toml::Table = std::fs::read_to_string(&consistent)
        .unwrap()
        .parse()
        .unwrap();
    assert_eq!(toml["consistent_converged"].as_bool(), Some(true));
    let (rss, ls) = (
        toml["consistent_rss"].as_float().unwrap(),
        toml["least_squares_rss"].as_float().unwrap(),
    );
    assert!(rss >= ls * (1.0 - 1e-9), "{rss} < {ls}");
    for b in toml["base_parameter"].as_array().unwrap() {
        assert!(b["consistent_value"].as_float().unwrap().is_finite());
    }
    common::elgen()
        .arg("info")
        .arg(&urdf)
        .arg("--params")
        .arg(&consistent)
        .arg("--strict")
        .succeeds();

    let before = std::fs::read_to_string(&csv).unwrap();
    let run = common::elgen()
        .arg("identify")
        .arg(&urdf)
        .arg("--log")
        .arg(&csv)
        .arg("--out")
        .arg(&csv)
        .output()
        .unwrap();
    assert!(!run.status.success());
    assert!(String::from_utf8_lossy(&run.stderr).contains("that is an input of this run"));
    assert_eq!(std::fs::read_to_string(&csv).unwrap(), before);

    // a system given by its Lagrangian has no inertial parameters to identify
    let run = common::elgen()
        .arg("identify")
        .arg(common::robots().join("pendulum.elgen.toml"))
        .arg("--log")
        .arg(&csv)
        .output()
        .unwrap();
    assert!(!run.status.success());
    assert!(
        String::from_utf8_lossy(&run.stderr).contains("needs a kinematic tree"),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
}
