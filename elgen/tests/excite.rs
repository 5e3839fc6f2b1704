//! `elgen excite`: exciting trajectories lower the condition number of the base regressor
//! within the joint limits, their derivatives are exact, the result depends on the seed
//! only, a noise-free log along one gives back the model's own base parameters through
//! `elgen identify`, and the CLI writes the file and refuses bad specs with a message.

mod common;

use std::path::{Path, PathBuf};

use elgen::derive::numeric::Numeric;
use elgen::identify::excite::{optimize, Excitation, ExciteError, ExciteSpec};
use elgen::model::options::ModelOptions;
use elgen::model::Model;

fn corpus() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/fixtures/corpus/urdf")
}

fn load(path: &Path, options: &ModelOptions) -> Model {
    elgen::load_model(path, options).unwrap().0
}

fn ur5() -> Model {
    load(
        &common::robots().join("ur5_robot.urdf"),
        &ModelOptions::default(),
    )
}

fn panda() -> Model {
    load(
        &common::robots().join("panda.urdf"),
        &ModelOptions::default().with_locked("panda_finger_joint1", 0.02),
    )
}

/// A small budget: the tests check that the optimiser improves and the limits hold, not
/// how far it gets (docs/identification.md has the figures of the default budget).
fn spec(iterations: usize) -> ExciteSpec {
    ExciteSpec {
        iterations,
        points: 40,
        rate: 20.0,
        ..ExciteSpec::default()
    }
}

/// Every output sample within the position limits less the margin, and within the
/// velocity limits where the model has them.
fn assert_within_limits(ex: &Excitation, model: &Model, name: &str) {
    assert_eq!(ex.limits.len(), model.dof());
    let times = ex.times();
    assert_eq!(
        times.len(),
        (ex.spec.rate / ex.spec.frequency).round() as usize
    );
    for t in times {
        let (q, qd, qdd) = ex.sample(t);
        for (i, c) in model.coordinates.iter().enumerate() {
            let l = &ex.limits[i];
            let (lo, hi) = match (c.limits.lower, c.limits.upper) {
                (Some(lo), Some(hi)) => (lo, hi),
                _ => (-std::f64::consts::PI, std::f64::consts::PI),
            };
            let m = ex.spec.margin * (hi - lo);
            assert!(
                q[i] >= lo + m && q[i] <= hi - m,
                "{name}: {} = {} at t = {t} outside [{}, {}]",
                c.name,
                q[i],
                lo + m,
                hi - m
            );
            if let Some(v) = c.limits.velocity.filter(|v| *v > 0.0) {
                assert_eq!(l.velocity, Some(v));
                assert!(
                    qd[i].abs() <= v,
                    "{name}: {} velocity {} > {v}",
                    c.name,
                    qd[i]
                );
            }
            assert!(q[i].is_finite() && qd[i].is_finite() && qdd[i].is_finite());
        }
    }
}

#[test]
fn condition_number_decreases_within_the_limits() {
    let robots = [
        ("ur5", ur5()),
        ("panda", panda()),
        (
            "finger_edu",
            load(&corpus().join("finger_edu.urdf"), &ModelOptions::default()),
        ),
        (
            "so100",
            load(&corpus().join("so100.urdf"), &ModelOptions::default()),
        ),
    ];
    for (name, model) in &robots {
        let ex = optimize(model, &spec(60)).unwrap();
        eprintln!(
            "{name}: {} coordinates, {} base parameters, condition {:.3e} → {:.3e} in {} evaluations",
            model.dof(),
            ex.parameters,
            ex.initial_condition,
            ex.condition,
            ex.evaluations
        );
        assert!(ex.initial_condition.is_finite());
        assert!(
            ex.condition < ex.initial_condition,
            "{name}: {} not below {}",
            ex.condition,
            ex.initial_condition
        );
        assert_eq!(ex.evaluations, 60);
        assert_within_limits(&ex, model, name);
    }
    assert_eq!(robots[1].1.dof(), 7);
}

/// Continuous joints get ±π around zero; an acceleration limit holds at every sample too.
#[test]
fn continuous_joints_and_an_acceleration_limit() {
    let model = load(
        &corpus().join("double_pendulum_continuous.urdf"),
        &ModelOptions::default(),
    );
    let ex = optimize(&model, &spec(40)).unwrap();
    for l in &ex.limits {
        assert!(!l.from_model);
        assert_eq!(
            (l.lower, l.upper),
            (-std::f64::consts::PI, std::f64::consts::PI)
        );
    }
    assert!(ex.condition < ex.initial_condition);
    assert_within_limits(&ex, &model, "double_pendulum_continuous");

    let model = ur5();
    let s = ExciteSpec {
        acceleration: Some(0.5),
        ..spec(40)
    };
    let ex = optimize(&model, &s).unwrap();
    assert!(ex.condition < ex.initial_condition);
    assert_within_limits(&ex, &model, "ur5 (acceleration limit)");
    let mut largest = 0.0_f64;
    for t in ex.times() {
        let (_, _, qdd) = ex.sample(t);
        for a in qdd {
            assert!(a.abs() <= 0.5, "|q̈| = {} at t = {t}", a.abs());
            largest = largest.max(a.abs());
        }
    }
    let used = ex.limit_use();
    let reported = used
        .iter()
        .map(|u| u.acceleration.unwrap())
        .fold(0.0, f64::max);
    assert_eq!(reported, largest / 0.5);

    // a frequency at which the accelerations of a joint without velocity limit overflow
    let e = optimize(
        &load(
            &corpus().join("double_pendulum_continuous.urdf"),
            &ModelOptions::default(),
        ),
        &ExciteSpec {
            frequency: 1e200,
            rate: 1e202,
            ..spec(5)
        },
    )
    .unwrap_err();
    assert!(matches!(e, ExciteError::NotFinite { .. }), "{e}");
}

/// The result is the best of every point evaluated, restarts included: the same seed with
/// a larger budget never gives a worse trajectory. (One harmonic of the double pendulum:
/// each run converges within a few hundred evaluations.)
#[test]
fn restarts_keep_the_best() {
    let model = load(
        &corpus().join("double_pendulum_continuous.urdf"),
        &ModelOptions::default(),
    );
    let mut last = f64::INFINITY;
    for budget in [50, 500, 3000] {
        let ex = optimize(
            &model,
            &ExciteSpec {
                harmonics: 1,
                ..spec(budget)
            },
        )
        .unwrap();
        assert_eq!(ex.evaluations, budget);
        assert!(ex.condition <= last, "{budget}: {} > {last}", ex.condition);
        last = ex.condition;
        if budget == 3000 {
            assert!(ex.restarts > 0);
            assert_within_limits(&ex, &model, "double_pendulum_continuous");
        }
    }
}

/// `q̇` and `q̈` of `sample` against central differences of `q` and `q̇` with step `h`:
/// the truncation error of a central difference is at most `h²/6 · max|f'''|`, with
/// `max|q'''| ≤ Σ_k (|a|+|b|) (kω)²` and `max|q''''| ≤ Σ_k (|a|+|b|) (kω)³` from the
/// series, and the rounding error at most `ε · max|f| / h` (two evaluations of `f`, each
/// within `ε |f|` times a few operations: 8 ε allowed).
#[test]
fn sample_derivatives_agree_with_central_differences() {
    let model = ur5();
    let ex = optimize(&model, &spec(5)).unwrap();
    let h = 1e-4 * ex.period();
    let eps = f64::EPSILON;
    for j in 0..25 {
        let t = j as f64 * ex.period() / 25.0 + 0.123;
        let (q, qd, qdd) = ex.sample(t);
        let (qp, qdp, _) = ex.sample(t + h);
        let (qm, qdm, _) = ex.sample(t - h);
        for i in 0..model.dof() {
            let (mut d3, mut d4, mut vmax) = (0.0, 0.0, 0.0);
            for (k, (a, b)) in ex.a[i].iter().zip(&ex.b[i]).enumerate() {
                let w = (k + 1) as f64 * ex.omega;
                let m = a.abs() + b.abs();
                d3 += m * w * w;
                d4 += m * w * w * w;
                vmax += m;
            }
            let qmax = q[i].abs().max(qp[i].abs()).max(qm[i].abs());
            let tol_v = h * h / 6.0 * d3 + 8.0 * eps * qmax / h;
            let tol_a = h * h / 6.0 * d4 + 8.0 * eps * vmax / h;
            let fd_v = (qp[i] - qm[i]) / (2.0 * h);
            let fd_a = (qdp[i] - qdm[i]) / (2.0 * h);
            assert!(
                (fd_v - qd[i]).abs() <= tol_v,
                "q̇{i} at {t}: {} vs {fd_v} (tolerance {tol_v:e})",
                qd[i]
            );
            assert!(
                (fd_a - qdd[i]).abs() <= tol_a,
                "q̈{i} at {t}: {} vs {fd_a} (tolerance {tol_a:e})",
                qdd[i]
            );
        }
    }
}

#[test]
fn same_seed_same_csv() {
    let model = panda();
    let s = spec(15);
    let a = optimize(&model, &s).unwrap().to_csv();
    let b = optimize(&model, &s).unwrap().to_csv();
    assert_eq!(a, b);
    let other = optimize(
        &model,
        &ExciteSpec {
            seed: 2,
            ..s.clone()
        },
    )
    .unwrap()
    .to_csv();
    assert_ne!(a, other);
    // the header `elgen identify` reads, after the comment lines
    let header = a.lines().find(|l| !l.starts_with('#')).unwrap();
    let mut want = vec!["t".to_string()];
    for p in ["q", "qd", "qdd"] {
        want.extend((1..=7).map(|i| format!("{p}{i}")));
    }
    assert_eq!(header, want.join(","));
    assert!(a.starts_with("# exciting trajectory by elgen "));
    assert!(a.contains("# model: panda"));
    // one period at the rate: 10 s at 20 Hz
    assert_eq!(a.lines().filter(|l| !l.starts_with('#')).count(), 1 + 200);
}

/// Torques along the optimised trajectory from the model's own inverse dynamics,
/// appended as `tau1…taun`, identified by `identify_log`. The CSV's numbers round-trip
/// exactly and the torques are the exact `Y_base β₀` up to the rounding of the recursive
/// Newton–Euler sums (a few tens of ε of the largest term), so the data are consistent
/// and the least-squares error is that rounding amplified by the condition number:
/// `|β − β₀| ≤ 64 ε · cond · max|β₀|`, `cond` the one `identify` reports.
#[test]
fn identification_along_the_trajectory_recovers_the_base_parameters() {
    for (name, model) in [("ur5", ur5()), ("panda", panda())] {
        let ex = optimize(&model, &spec(30)).unwrap();
        let num = Numeric::new(&model);
        let n = model.dof();
        let mut log = String::new();
        for line in ex.to_csv().lines() {
            if line.starts_with('#') {
                log.push_str(line);
            } else if line.starts_with('t') {
                log.push_str(line);
                for i in 1..=n {
                    log.push_str(&format!(",tau{i}"));
                }
            } else {
                let x: Vec<f64> = line.split(',').map(|f| f.parse().unwrap()).collect();
                let (q, qd, qdd) = (&x[1..=n], &x[n + 1..=2 * n], &x[2 * n + 1..=3 * n]);
                log.push_str(line);
                for t in num.inverse_dynamics(q, qd, qdd) {
                    log.push_str(&format!(",{t:?}"));
                }
            }
            log.push('\n');
        }
        let fit = elgen::identify::identify_log(
            &model,
            Path::new("excite.csv"),
            &log,
            false,
            false,
            &mut |_| {},
        )
        .unwrap();
        let id = &fit.identified;
        assert_eq!(fit.ignored_columns, ["t"]);
        assert_eq!(id.samples, 200);
        let scale = id.nominal.iter().fold(0.0_f64, |a, x| a.max(x.abs()));
        let tol = 64.0 * f64::EPSILON * id.condition * scale;
        let worst = id
            .beta
            .iter()
            .zip(&id.nominal)
            .map(|(b, t)| (b - t).abs())
            .fold(0.0, f64::max);
        eprintln!(
            "{name}: identify condition {:.3e}, excite condition {:.3e}, worst |β − β₀| {worst:.3e} (tolerance {tol:.3e})",
            id.condition, ex.condition
        );
        for (i, (b, t)) in id.beta.iter().zip(&id.nominal).enumerate() {
            assert!(
                (b - t).abs() <= tol,
                "{name}: β{i} = {b} vs {t} (condition {:e})",
                id.condition
            );
        }
    }
}

#[test]
fn bad_specs_are_refused() {
    let model = ur5();
    let err = |s: ExciteSpec| optimize(&model, &s).unwrap_err();
    assert!(matches!(
        err(ExciteSpec {
            harmonics: 0,
            ..spec(5)
        }),
        ExciteError::NoHarmonics
    ));
    for f in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        assert!(matches!(
            err(ExciteSpec {
                frequency: f,
                ..spec(5)
            }),
            ExciteError::Frequency(_)
        ));
    }
    assert!(matches!(
        err(ExciteSpec {
            rate: 0.0,
            ..spec(5)
        }),
        ExciteError::Rate(_)
    ));
    // 5 harmonics of 0.1 Hz: the highest is 0.5 Hz, so 1 Hz is not enough
    let e = err(ExciteSpec {
        rate: 1.0,
        ..spec(5)
    });
    assert!(matches!(e, ExciteError::RateTooLow { .. }), "{e}");
    assert!(e.to_string().contains("more than 1 Hz"), "{e}");
    assert!(matches!(
        err(ExciteSpec {
            margin: 0.5,
            ..spec(5)
        }),
        ExciteError::Margin(_)
    ));
    assert!(matches!(
        err(ExciteSpec {
            points: 3,
            ..spec(5)
        }),
        ExciteError::Points { .. }
    ));
    // a joint whose range is a point
    let mut narrow = model.clone();
    narrow.coordinates[2].limits.lower = Some(0.1);
    narrow.coordinates[2].limits.upper = Some(0.1);
    let e = optimize(&narrow, &spec(5)).unwrap_err();
    assert!(matches!(e, ExciteError::RangeTooSmall { .. }), "{e}");
    assert!(e.to_string().contains(&model.coordinates[2].name), "{e}");
}

#[test]
fn a_system_without_bodies_is_refused() {
    let path = common::robots().join("two_link_lagrangian.elgen.toml");
    let (model, _) = elgen::load_model(&path, &ModelOptions::default()).unwrap();
    let e = optimize(&model, &spec(5)).unwrap_err();
    assert!(matches!(e, ExciteError::NoTree(_)), "{e}");
}

#[test]
fn cli_writes_the_trajectory_and_refuses_bad_specs() {
    let dir = common::scratch("excite_cli");
    let out = dir.join("traj.csv");
    let urdf = common::robots().join("ur5_robot.urdf");
    let o = common::elgen()
        .arg("excite")
        .arg(&urdf)
        .args([
            "--iterations",
            "10",
            "--points",
            "40",
            "--rate",
            "20",
            "--out",
        ])
        .arg(&out)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{stderr}");
    assert!(stderr.contains("condition number"), "{stderr}");
    assert!(stderr.contains("10 evaluations"), "{stderr}");
    assert!(stderr.contains("shoulder_pan_joint: position"), "{stderr}");
    assert!(o.stdout.is_empty());
    let csv = std::fs::read_to_string(&out).unwrap();
    assert!(csv.contains("\nt,q1,q2,q3,q4,q5,q6,qd1,"), "{csv}");
    // the same trajectory as the library's
    let ex = optimize(
        &ur5(),
        &ExciteSpec {
            iterations: 10,
            ..spec(10)
        },
    )
    .unwrap();
    assert_eq!(csv, ex.to_csv());
    // refusing to overwrite the model
    let o = common::elgen()
        .arg("excite")
        .arg(&urdf)
        .args(["--iterations", "2", "--out"])
        .arg(&urdf)
        .output()
        .unwrap();
    assert!(!o.status.success());

    for (args, want) in [
        (&["--harmonics", "0"][..], "0 harmonics"),
        (&["--rate", "0.5"][..], "too low for 5 harmonics of 0.1 Hz"),
        (&["--frequency", "0"][..], "must be positive"),
    ] {
        let o = common::elgen()
            .arg("excite")
            .arg(&urdf)
            .args(args)
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "{args:?}");
        assert!(stderr.contains("elgen: error: "), "{stderr}");
        assert!(stderr.contains(want), "{args:?}: {stderr}");
        assert!(o.stdout.is_empty());
    }
}
