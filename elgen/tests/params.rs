//! Identified parameters read back (`--params`, `ModelOptions::with_params`,
//! `Config::params`): a model on the parameters `elgen identify` writes has the dynamics
//! of the system the log came from, on public arms the tests did not write; the values a
//! file sets are the model's regressor parameters exactly; bad parameter files are refused
//! with file, line, column and reason.

mod common;
use common::Succeeds;

use std::path::{Path, PathBuf};

use elgen::derive::base_parameters::base_parameters;
use elgen::derive::numeric::Numeric;
use elgen::derive::regressor::{columns, parameters, BODY_PARAMETERS};
use elgen::identify::{identify, inconsistent_bodies, read_log, with_consistent_fit};
use elgen::model::options::ModelOptions;
use elgen::model::Model;

use common::Rng;

fn corpus(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("../tests/fixtures/corpus/urdf/{name}.urdf"))
}

fn load(path: &Path, options: &ModelOptions) -> Model {
    elgen::load_model(path, options).unwrap().0
}

/// A parameter file setting every column of `model` to `pi`.
fn params_toml(model: &Model, pi: &[f64]) -> String {
    let mut s = String::from("# test parameters\n");
    for (c, v) in columns(model, false).iter().zip(pi) {
        s.push_str(&format!(
            "[[parameter]]\ncolumn = \"{}\"\nvalue = {v:e}\n",
            c.name
        ));
    }
    s
}

/// The "true" system: every body's ten parameters scaled (1.3 for even bodies, 0.8 for
/// odd ones: still physically consistent) and a 1.5 kg point payload added to the last
/// body at (0.05, 0, 0.1) m of its frame.
fn true_parameters(model: &Model) -> Vec<f64> {
    let cols = columns(model, false);
    let mut pi = parameters::<f64>(model, &model.default_parameters(), &cols);
    let bodies = model.bodies().len();
    for b in 0..bodies {
        for v in &mut pi[10 * b..10 * b + 10] {
            *v *= if b % 2 == 0 { 1.3 } else { 0.8 };
        }
    }
    let (m, c) = (1.5, [0.05, 0.0, 0.1]);
    let last = &mut pi[10 * (bodies - 1)..10 * bodies];
    last[0] += m;
    for k in 0..3 {
        last[1 + k] += m * c[k];
    }
    // inertia of the point about the origin: m (cᵀc 1 − c cᵀ), order Ixx Ixy Iyy Ixz Iyz Izz
    let cc: f64 = c.iter().map(|x| x * x).sum();
    let i = |r: usize, s: usize| m * (if r == s { cc } else { 0.0 } - c[r] * c[s]);
    for (k, (r, s)) in [(0, 0), (0, 1), (1, 1), (0, 2), (1, 2), (2, 2)]
        .into_iter()
        .enumerate()
    {
        last[4 + k] += i(r, s);
    }
    pi
}

/// A noise-free CSV log of `true_model` at random states within the joint limits.
fn log(true_model: &Model, samples: usize, seed: u64) -> String {
    noisy_log(true_model, samples, seed, 0.0)
}

/// [`log`] with Gaussian torque noise of standard deviation `noise` [N m].
fn noisy_log(true_model: &Model, samples: usize, seed: u64, noise: f64) -> String {
    let n = true_model.dof();
    let num = Numeric::new(true_model);
    let mut rng = Rng(seed);
    let mut s = String::new();
    for p in ["q", "qd", "qdd", "tau"] {
        for i in 1..=n {
            s.push_str(&format!("{}{p}{i}", if s.is_empty() { "" } else { "," }));
        }
    }
    s.push('\n');
    for _ in 0..samples {
        let q: Vec<f64> = true_model
            .coordinates
            .iter()
            .map(|c| {
                rng.uniform(
                    c.limits.lower.unwrap_or(-3.0),
                    c.limits.upper.unwrap_or(3.0),
                )
            })
            .collect();
        let qd: Vec<f64> = (0..n).map(|_| rng.uniform(-2.0, 2.0)).collect();
        let qdd: Vec<f64> = (0..n).map(|_| rng.uniform(-5.0, 5.0)).collect();
        let mut tau = num.inverse_dynamics(&q, &qd, &qdd);
        for t in &mut tau {
            *t += noise * rng.normal();
        }
        let row: Vec<String> = q
            .iter()
            .chain(&qd)
            .chain(&qdd)
            .chain(&tau)
            .map(|v| format!("{v:?}"))
            .collect();
        s.push_str(&row.join(","));
        s.push('\n');
    }
    s
}

/// Identify `urdf` (options `opts`) from a log of its "true" variant, read the result
/// back with `--params`, and compare the dynamics with the true system's.
fn identified_model_has_the_true_dynamics(urdf: &Path, opts: &ModelOptions, dir: &Path) {
    let nominal = load(urdf, opts);
    let truth_file = dir.join("truth.toml");
    std::fs::write(
        &truth_file,
        params_toml(&nominal, &true_parameters(&nominal)),
    )
    .unwrap();
    let truth = load(urdf, &opts.clone().with_params(&truth_file));

    let cols = columns(&nominal, false);
    let base = base_parameters(&nominal, &cols).unwrap();
    let log_file = dir.join("log.csv");
    let samples = read_log(&log_file, &log(&truth, 60, 7), nominal.dof()).unwrap();
    let id = identify(&nominal, &cols, &base, &samples, &log_file).unwrap();
    let id_file = dir.join("identified.toml");
    std::fs::write(&id_file, id.to_toml(&nominal.name, "log.csv")).unwrap();
    let identified = load(urdf, &opts.clone().with_params(&id_file));
    assert!(
        identified
            .notes
            .iter()
            .any(|n| n.contains("identified.toml")),
        "{:?}",
        identified.notes
    );

    // the values the file sets are the model's parameters
    let pi = parameters::<f64>(&identified, &identified.default_parameters(), &cols);
    for ((c, a), b) in cols.iter().zip(&pi).zip(&id.parameters) {
        assert!(
            (a - b).abs() <= 1e-12 * (1.0 + b.abs()),
            "{}: {a} vs {b}",
            c.name
        );
    }

    // the identified model's dynamics are the true system's (its π differs: only the
    // base parameters are identifiable)
    let (t, i) = (Numeric::new(&truth), Numeric::new(&identified));
    let n = nominal.dof();
    let mut rng = Rng(99);
    let mut worst: f64 = 0.0;
    for _ in 0..20 {
        let q: Vec<f64> = (0..n).map(|_| rng.uniform(-3.0, 3.0)).collect();
        let qd: Vec<f64> = (0..n).map(|_| rng.uniform(-2.0, 2.0)).collect();
        let qdd: Vec<f64> = (0..n).map(|_| rng.uniform(-5.0, 5.0)).collect();
        let (a, b) = (
            t.inverse_dynamics(&q, &qd, &qdd),
            i.inverse_dynamics(&q, &qd, &qdd),
        );
        let scale = a.iter().fold(1.0_f64, |m, x| m.max(x.abs()));
        for (x, y) in a.iter().zip(&b) {
            worst = worst.max((x - y).abs() / scale);
        }
        let (ma, mb) = (t.mass_matrix(&q), i.mass_matrix(&q));
        for r in 0..n {
            for s in 0..n {
                worst =
                    worst.max((ma.get(r, s) - mb.get(r, s)).abs() / ma.get(r, r).abs().max(1e-3));
            }
        }
    }
    // noise-free data: the error is the stack's conditioning times rounding
    let bound = 1e-13 * id.condition.max(1.0);
    assert!(
        worst <= bound,
        "{}: identified vs true dynamics: {worst:e} (bound {bound:e}, condition {:e})",
        urdf.display(),
        id.condition
    );
}

#[test]
fn identified_parameters_reproduce_the_true_dynamics_on_public_arms() {
    let dir = common::scratch("params_roundtrip");
    for (name, opts) in [
        ("ur10", ModelOptions::default()),
        ("xarm7", ModelOptions::default()),
        ("z1", ModelOptions::default()),
        (
            "panda",
            ModelOptions::default()
                .with_locked("panda_finger_joint1", 0.02)
                .with_locked("panda_finger_joint2", 0.02),
        ),
    ] {
        let sub = dir.join(name);
        std::fs::create_dir_all(&sub).unwrap();
        identified_model_has_the_true_dynamics(&corpus(name), &opts, &sub);
    }
}

fn params_error(model: &Path, text: &str, opts: ModelOptions) -> String {
    let dir = common::scratch("params_errors");
    let file = dir.join("p.toml");
    std::fs::write(&file, text).unwrap();
    match elgen::load_model(model, &opts.with_params(&file)) {
        Err(e) => e.to_string(),
        Ok(_) => panic!("accepted:\n{text}"),
    }
}

#[test]
fn bad_parameter_files_are_refused_with_file_line_and_reason() {
    let two = common::robots().join("two_link.urdf");
    let body = |link: &str, skip: usize| -> String {
        BODY_PARAMETERS
            .iter()
            .enumerate()
            .filter(|&(k, _)| k != skip)
            .map(|(_, p)| format!("[[parameter]]\ncolumn = \"{link}.{p}\"\nvalue = 0.1\n"))
            .collect()
    };
    let none = ModelOptions::default();
    let e = params_error(&two, "model = \"x\"\n", none.clone());
    assert!(
        e.contains("p.toml") && e.contains("no [[parameter]] tables"),
        "{e}"
    );
    let e = params_error(&two, "[[parameter]]\ncolumn = \"link2.m\"\n", none.clone());
    assert!(e.contains("p.toml:1") && e.contains("value"), "{e}");
    let e = params_error(
        &two,
        "[[parameter]]\ncolumn = \"link2.m\"\nvalue = \"heavy\"\n",
        none.clone(),
    );
    assert!(
        e.contains("p.toml:3:9") && e.contains("not a number"),
        "{e}"
    );
    let e = params_error(
        &two,
        "[[parameter]]\ncolumn = \"link2.m\"\nvalue = nan\n",
        none.clone(),
    );
    assert!(e.contains("p.toml:3:9") && e.contains("not finite"), "{e}");
    let e = params_error(
        &two,
        "[[parameter]]\ncolumn = \"link9.m\"\nvalue = 1\n",
        none.clone(),
    );
    assert!(
        e.contains("p.toml:2:10")
            && e.contains("no moving body `link9`")
            && e.contains("link1, link2"),
        "{e}"
    );
    let e = params_error(
        &two,
        "[[parameter]]\ncolumn = \"link2.volume\"\nvalue = 1\n",
        none.clone(),
    );
    assert!(
        e.contains("p.toml:2") && e.contains("unknown quantity `volume`"),
        "{e}"
    );
    let e = params_error(
        &two,
        "[[parameter]]\ncolumn = \"mass\"\nvalue = 1\n",
        none.clone(),
    );
    assert!(e.contains("p.toml:2") && e.contains("NAME.QUANTITY"), "{e}");
    let e = params_error(
        &two,
        "[[parameter]]\ncolumn = \"joint7.armature\"\nvalue = 1\n",
        none.clone(),
    );
    assert!(e.contains("no moving joint `joint7`"), "{e}");
    let e = params_error(
        &two,
        &format!("{}{}", body("link2", 99), body("link2", 3)),
        none.clone(),
    );
    assert!(
        e.contains("p.toml:32") && e.contains("given twice (first at line 2)"),
        "{e}"
    );
    let e = params_error(&two, &body("link2", 4), none.clone());
    assert!(
        e.contains("p.toml:2") && e.contains("`link2.Ixx` missing"),
        "{e}"
    );
    // a symbolic mass stays a runtime parameter, its default the file's value
    let dir = common::scratch("params_symbolic");
    std::fs::write(dir.join("p.toml"), body("link2", 99)).unwrap();
    let m = load(
        &two,
        &none
            .clone()
            .with_symbolic("link2.mass")
            .with_params(dir.join("p.toml")),
    );
    let p = m
        .parameters
        .iter()
        .find(|p| p.name == "link2_mass")
        .expect("link2_mass");
    assert_eq!(p.default, 0.1);
    let extra = "[[parameter]]\ncolumn = \"link2.m\"\nvalue = 1\nunit = \"kg\"\n";
    let e = params_error(&two, extra, none.clone());
    assert!(e.contains("p.toml:4") && e.contains("unit"), "{e}");
    // a system given by its Lagrangian has no inertial parameters
    let cart = common::robots().join("cart_pole.elgen.toml");
    let e = params_error(&cart, &body("link2", 99), none.clone());
    assert!(e.contains("--params"), "{e}");
}

#[test]
fn inconsistent_parameters_warn_and_strict_refuses() {
    let two = common::robots().join("two_link.urdf");
    let dir = common::scratch("params_inconsistent");
    let model = load(&two, &ModelOptions::default());
    let mut pi = parameters::<f64>(&model, &model.default_parameters(), &columns(&model, false));
    pi[10] = -pi[10].abs(); // link2's mass negative
    pi[14] = -1.0; // link2's Ixx about its origin
    let file = dir.join("bad.toml");
    std::fs::write(&file, params_toml(&model, &pi)).unwrap();
    let m = load(&two, &ModelOptions::default().with_params(&file));
    let w: Vec<String> = m.warnings.iter().map(|w| w.to_string()).collect();
    assert!(
        w.iter().any(|w| w.contains("bad.toml:")
            && w.contains("link2")
            && w.contains("not physically consistent")
            && w.contains("negative mass")),
        "{w:?}"
    );
    let strict = elgen::pipeline::check(
        &two,
        &ModelOptions::default().with_params(&file).with_strict(true),
    );
    assert!(strict.is_err(), "strict accepted inconsistent parameters");
}

#[test]
fn generated_code_names_its_parameter_file_and_reruns_on_it() {
    let two = common::robots().join("two_link.urdf");
    let dir = common::scratch("params_config");
    let model = load(&two, &ModelOptions::default());
    let mut pi = parameters::<f64>(&model, &model.default_parameters(), &columns(&model, false));
    for v in &mut pi[10..20] {
        *v *= 2.0;
    }
    let file = dir.join("id.toml");
    std::fs::write(&file, params_toml(&model, &pi)).unwrap();
    let plain = elgen::Config::new()
        .model(&two)
        .cargo_metadata(false)
        .generate_sources()
        .unwrap();
    let with = elgen::Config::new()
        .model(&two)
        .params(&file)
        .cargo_metadata(false)
        .generate_sources()
        .unwrap();
    let code = with[0].code();
    assert!(
        code.lines().next().unwrap().contains("with parameters"),
        "{}",
        code.lines().next().unwrap()
    );
    assert_ne!(code, plain[0].code());
    assert!(
        with[0].inputs.iter().any(|p| p == &file),
        "{:?}",
        with[0].inputs
    );
    let directives = elgen::config::cargo_directives(&with).unwrap();
    assert!(
        directives.iter().any(|d| d.contains("id.toml")),
        "{directives:?}"
    );
    // the same through the command line
    let out = dir.join("crate");
    common::elgen()
        .arg(&two)
        .arg("--params")
        .arg(&file)
        .arg("--out")
        .arg(&out)
        .succeeds();
    let dynamics = std::fs::read_to_string(out.join("src/dynamics.rs")).unwrap();
    assert!(dynamics
        .lines()
        .next()
        .unwrap()
        .contains("with parameters id.toml"));
}

/// The weighted residual sum of squares of full parameters `pi` under an identification's
/// factor.
fn rss(
    id: &elgen::identify::Identified,
    base: &elgen::derive::base_parameters::BaseParameters,
    pi: &[f64],
) -> f64 {
    let beta = base.map(pi);
    let b = beta.len();
    let f = &id.factor;
    let mut s = f[b][b] * f[b][b];
    for (i, row) in f.iter().enumerate().take(b) {
        let r: f64 = (i..b).map(|j| row[j] * beta[j]).sum::<f64>() - row[b];
        s += r * r;
    }
    s
}

#[test]
fn consistent_fit_is_physical_and_no_worse_than_the_truth() {
    let dir = common::scratch("params_consistent");
    for (name, opts, noise, samples) in [
        // noise-free: the data fix β exactly; the fit must keep them
        ("ur10", ModelOptions::default(), 0.0, 60),
        // noisy and short: least squares gives unphysical bodies
        (
            "panda",
            ModelOptions::default()
                .with_locked("panda_finger_joint1", 0.02)
                .with_locked("panda_finger_joint2", 0.02),
            0.5,
            40,
        ),
        ("z1", ModelOptions::default(), 0.3, 40),
    ] {
        let urdf = corpus(name);
        let nominal = load(&urdf, &opts);
        let truth_pi = true_parameters(&nominal);
        let truth_file = dir.join(format!("{name}_truth.toml"));
        std::fs::write(&truth_file, params_toml(&nominal, &truth_pi)).unwrap();
        let truth = load(&urdf, &opts.clone().with_params(&truth_file));
        assert!(truth.warnings.is_empty(), "{:?}", truth.warnings);
        let cols = columns(&nominal, false);
        let base = base_parameters(&nominal, &cols).unwrap();
        let log_file = dir.join(format!("{name}.csv"));
        let samples = read_log(
            &log_file,
            &noisy_log(&truth, samples, 11, noise),
            nominal.dof(),
        )
        .unwrap();
        let ls = identify(&nominal, &cols, &base, &samples, &log_file).unwrap();
        let ls_bad = inconsistent_bodies(&ls, &nominal, &cols).len();
        // the noisy short logs are chosen so that least squares is unphysical: the
        // constraints are active
        assert!(
            noise == 0.0 || ls_bad > 0,
            "{name}: least squares is already consistent"
        );
        let id = with_consistent_fit(ls.clone(), &nominal, &cols, &base);
        let fit = id.consistent.as_ref().unwrap();
        assert!(
            fit.converged,
            "{name}: {} iterations, gap {:e}",
            fit.iterations, fit.gap
        );
        // every body physical
        assert!(
            inconsistent_bodies(&id, &nominal, &cols).is_empty(),
            "{name}: {:?}",
            fit.min_eigenvalues
        );
        for (body, e, _) in &fit.min_eigenvalues {
            assert!(*e >= -1e-12, "{name}: {body}: {e:e}");
        }
        // optimality against feasible points: no better than least squares, no worse than
        // the true parameters (feasible), to the solver's tolerance
        let (r_fit, r_ls) = fit.rss;
        let r_true = rss(&ls, &base, &truth_pi);
        let scale = r_true.max(1e-20 * (1.0 + ls.factor[0][0].powi(2)));
        if noise > 0.0 {
            // the weights are the inverse noise: RSS differences are in units of σ²
            assert!(
                r_fit >= r_ls * (1.0 - 1e-9),
                "{name}: {r_fit:e} < LS {r_ls:e}"
            );
            assert!(
                r_fit <= r_true + 1e-6 * scale,
                "{name}: fit RSS {r_fit:e} > true parameters' {r_true:e}"
            );
        } else {
            // exact data: the consistent base parameters are the least-squares ones
            let m = ls.beta.iter().fold(0.0_f64, |a, x| a.max(x.abs()));
            for (i, (a, b)) in fit.beta.iter().zip(&ls.beta).enumerate() {
                assert!((a - b).abs() <= 1e-6 * m, "{name}: β{i} {a} vs {b}");
            }
        }
        // the consistent parameters load without a warning
        let f = dir.join(format!("{name}_identified.toml"));
        std::fs::write(&f, id.to_toml(&nominal.name, "log.csv")).unwrap();
        let m = load(&urdf, &opts.clone().with_params(&f));
        assert!(m.warnings.is_empty(), "{name}: {:?}", m.warnings);
        eprintln!(
            "{name}: noise {noise}, {} samples: least squares {ls_bad} inconsistent bodies, RSS {r_ls:.4e}; consistent RSS {r_fit:.4e} (truth {r_true:.4e}), {} iterations",
            samples.len(),
            fit.iterations
        );
    }
}
