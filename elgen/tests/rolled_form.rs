//! The rolled form's algorithms (`elgen_runtime::tree`) on the tables elgen emits for
//! it (`elgen::emit::tree::tables`), without compiling generated code:
//!
//! - every robot of the public corpus (`tests/fixtures/corpus/`, the `example-robot-data`
//!   URDFs) that loads: `M`, `C`, `G`, `τ` and `C q̇ + G` against Pinocchio 4.1.0 at the
//!   stored states (1e-9 relative, as `pinocchio_corpus.rs`), and against elgen's numeric
//!   reference (`elgen::derive::numeric`) at random states to 1e-10 relative, with the
//!   mimic joints independent (Pinocchio's reading) and coupled (elgen's default);
//! - the straight-line form's expressions (the symbolic graph, evaluated) for the bundled
//!   UR5 and Panda: the rolled form agrees with them to 1e-10;
//! - chains of 32 and 100 joints: `M` symmetric positive definite, `Ṁ − 2C`
//!   skew-symmetric (`Ṁ` by central differences), `C q̇ + G = τ(q̈ = 0)` and `C q̇` from
//!   the matrix equal to the RNEA's.
//!
//! The generated code itself (tables and `Dynamics` impl) is compiled and compared with
//! the straight-line code in `robots/tests/rolled_form.rs`.

use elgen::derive::numeric::Numeric;
use elgen::model::options::{MimicMode, ModelOptions};
use elgen::model::{Drive, Model};
use elgen_runtime::tree;
use serde_json::Value as Json;
use std::path::{Path, PathBuf};

#[path = "../benches/common/mod.rs"]
mod common;

/// The model's tables as the runtime's types (what the generated constants hold).
struct Tables {
    bodies: Vec<tree::Body>,
    inertia: Vec<tree::Inertia>,
    armature: Vec<f64>,
    gravity: [f64; 3],
    dof: usize,
}

impl Tables {
    fn new(model: &Model) -> Tables {
        let (bodies, inertia, armature, _frames) = elgen::emit::tree::tables(model);
        Tables {
            bodies: bodies
                .into_iter()
                .map(
                    |(parent, revolute, axis, rotation, translation, drive)| tree::Body {
                        parent,
                        joint: if revolute {
                            tree::Joint::Revolute
                        } else {
                            tree::Joint::Prismatic
                        },
                        axis,
                        rotation,
                        translation,
                        drive: match drive {
                            Drive::Coordinate(i) => tree::Drive::Coordinate(i),
                            Drive::Mimic {
                                coordinate,
                                multiplier,
                                offset,
                            } => tree::Drive::Mimic {
                                coordinate,
                                multiplier,
                                offset,
                            },
                            Drive::Locked(v) => tree::Drive::Locked(v),
                        },
                    },
                )
                .collect(),
            inertia: inertia
                .into_iter()
                .map(|(mass, h, i)| tree::Inertia { mass, h, i })
                .collect(),
            armature,
            gravity: model.gravity,
            dof: model.dof(),
        }
    }

    fn tree(&self) -> tree::Tree<'_> {
        tree::Tree {
            bodies: &self.bodies,
            inertia: &self.inertia,
            armature: &self.armature,
            gravity: self.gravity,
        }
    }

    fn joints(&self, q: &[f64], qd: Option<&[f64]>, qdd: Option<&[f64]>) -> Vec<tree::Joints> {
        let mut js = vec![tree::Joints::ZERO; self.bodies.len()];
        tree::joints_into(&self.tree(), q, qd, qdd, &mut js);
        js
    }

    /// `M`, row-major.
    fn mass_matrix(&self, q: &[f64]) -> Vec<f64> {
        let js = self.joints(q, None, None);
        let mut comp = vec![tree::Inertia::ZERO; self.bodies.len()];
        let mut m = vec![0.0; self.dof * self.dof];
        tree::mass_matrix_into(&self.tree(), &js, &mut comp, &mut m);
        transpose(&m, self.dof)
    }

    /// `C`, row-major.
    fn coriolis_matrix(&self, q: &[f64], qd: &[f64]) -> Vec<f64> {
        let js = self.joints(q, Some(qd), None);
        let mut work = vec![tree::CoriolisWork::ZERO; self.bodies.len()];
        let mut c = vec![0.0; self.dof * self.dof];
        tree::coriolis_matrix_into(&self.tree(), &js, &mut work, &mut c);
        transpose(&c, self.dof)
    }

    fn rnea(&self, q: &[f64], qd: Option<&[f64]>, qdd: Option<&[f64]>, gravity: bool) -> Vec<f64> {
        let js = self.joints(q, qd, qdd);
        let mut work = vec![tree::RneaWork::ZERO; self.bodies.len()];
        let mut tau = vec![0.0; self.dof];
        tree::rnea_into(&self.tree(), &js, gravity, &mut work, &mut tau);
        tau
    }
}

fn transpose(m: &[f64], n: usize) -> Vec<f64> {
    (0..n * n).map(|k| m[(k % n) * n + k / n]).collect()
}

fn max_abs(v: impl IntoIterator<Item = f64>) -> f64 {
    v.into_iter().fold(0.0, |a, x| a.max(x.abs()))
}

/// Worst difference relative to the largest entry of `want` (floored at `floor`).
fn rel(got: &[f64], want: &[f64], floor: f64) -> f64 {
    assert_eq!(got.len(), want.len());
    let scale = max_abs(want.iter().copied()).max(floor);
    let err = max_abs(got.iter().zip(want).map(|(a, b)| a - b));
    if err.is_nan() {
        f64::INFINITY
    } else {
        err / scale
    }
}

/// A small deterministic generator (splitmix64).
struct Rng(u64);
impl Rng {
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        lo + (hi - lo) * (((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64)
    }
    fn vec(&mut self, n: usize, r: f64) -> Vec<f64> {
        (0..n).map(|_| self.uniform(-r, r)).collect()
    }
}

/// The rolled form against the numeric reference at random states: worst relative error
/// of `[M, C, G, τ, C q̇ + G]`.
fn against_numeric(model: &Model, states: usize, seed: u64) -> [f64; 5] {
    let t = Tables::new(model);
    let num = Numeric::new(model);
    let n = model.dof();
    let mut rng = Rng(seed);
    let mut worst = [0.0f64; 5];
    for _ in 0..states {
        let (q, qd, qdd) = (rng.vec(n, 3.0), rng.vec(n, 2.0), rng.vec(n, 2.0));
        let errs = [
            rel(&t.mass_matrix(&q), num.mass_matrix(&q).entries(), 1e-9),
            rel(
                &t.coriolis_matrix(&q, &qd),
                num.coriolis_matrix_recursive(&q, &qd).entries(),
                1e-9,
            ),
            rel(&t.rnea(&q, None, None, true), &num.gravity(&q), 1e-9),
            rel(
                &t.rnea(&q, Some(&qd), Some(&qdd), true),
                &num.inverse_dynamics(&q, &qd, &qdd),
                1e-9,
            ),
            rel(
                &t.rnea(&q, Some(&qd), None, true),
                &num.inverse_dynamics(&q, &qd, &vec![0.0; n]),
                1e-9,
            ),
        ];
        for (w, e) in worst.iter_mut().zip(errs) {
            *w = w.max(e);
        }
    }
    worst
}

fn corpus_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/fixtures/corpus")
}

fn read_json(path: &Path) -> Json {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

fn json_vec(v: &Json) -> Vec<f64> {
    v.as_array()
        .expect("array")
        .iter()
        .map(|x| x.as_f64().expect("number"))
        .collect()
}

/// The rolled form against Pinocchio's fixture of one robot (loaded as Pinocchio loads
/// it: mimic joints independent, no snapping): worst relative error of `[M, C, G, τ,
/// nle]`, or `None` when the coordinates are not Pinocchio's.
fn against_pinocchio(model: &Model, fixture: &Json) -> Option<[f64; 5]> {
    let names: Vec<&str> = fixture["joint_names"]
        .as_array()?
        .iter()
        .map(|v| v.as_str().expect("joint name"))
        .collect();
    let n = model.dof();
    let perm: Vec<usize> = model
        .coordinates
        .iter()
        .map(|c| names.iter().position(|m| *m == c.name))
        .collect::<Option<_>>()?;
    if names.len() != n || json_vec(&fixture["gravity"]) != model.gravity {
        return None;
    }
    let t = Tables::new(model);
    let mut worst = [0.0f64; 5];
    for s in fixture["states"].as_array()? {
        let pv = |v: &Json| -> Vec<f64> {
            let v = json_vec(v);
            perm.iter().map(|&p| v[p]).collect()
        };
        let pm = |v: &Json| -> Vec<f64> {
            let rows: Vec<Vec<f64>> = v.as_array().expect("rows").iter().map(json_vec).collect();
            perm.iter()
                .flat_map(|&pi| perm.iter().map(move |&pj| (pi, pj)))
                .map(|(pi, pj)| rows[pi][pj])
                .collect()
        };
        let (q, qd, qdd) = (pv(&s["q_angle"]), pv(&s["qd"]), pv(&s["qdd"]));
        let errs = [
            rel(&t.mass_matrix(&q), &pm(&s["M"]), 1e-6),
            rel(&t.coriolis_matrix(&q, &qd), &pm(&s["C"]), 1e-6),
            rel(&t.rnea(&q, None, None, true), &pv(&s["G"]), 1e-6),
            rel(
                &t.rnea(&q, Some(&qd), Some(&qdd), true),
                &pv(&s["tau"]),
                1e-6,
            ),
            rel(&t.rnea(&q, Some(&qd), None, true), &pv(&s["nle"]), 1e-6),
        ];
        for (w, e) in worst.iter_mut().zip(errs) {
            *w = w.max(e);
        }
    }
    Some(worst)
}

#[test]
fn corpus_robots_in_the_rolled_form() {
    let dir = corpus_dir();
    let manifest = read_json(&dir.join("manifest.json"));
    let mut robots: Vec<String> = manifest["robots"]
        .as_array()
        .expect("manifest robots")
        .iter()
        .filter(|r| r["has_fixture"].as_bool() == Some(true))
        .map(|r| r["name"].as_str().expect("name").to_string())
        .collect();
    robots.sort();
    assert!(robots.len() >= 40, "{} robots", robots.len());
    let mut failures = Vec::new();
    let mut compared = 0;
    for (k, name) in robots.iter().enumerate() {
        let urdf = dir.join(format!("urdf/{name}.urdf"));
        let independent = ModelOptions::default().with_mimic(MimicMode::Independent);
        let Ok((model, _)) =
            elgen::load_model(&urdf, &independent.clone().with_snap_tolerance(None))
        else {
            continue; // pinocchio_corpus.rs reports robots that do not load
        };
        if model.dof() == 0 {
            continue;
        }
        compared += 1;
        let fixture = read_json(&dir.join(format!("ref/{name}.json")));
        let check = |failures: &mut Vec<String>, what: &str, worst: [f64; 5], tol: f64| {
            if worst.iter().any(|&e| e.is_nan() || e > tol) {
                let w: Vec<String> = worst.iter().map(|e| format!("{e:.1e}")).collect();
                failures.push(format!(
                    "{name} ({what}): [M, C, G, τ, nle] [{}]",
                    w.join(", ")
                ));
            }
        };
        match against_pinocchio(&model, &fixture) {
            Some(w) => check(&mut failures, "against Pinocchio", w, 1e-9),
            None => failures.push(format!("{name}: coordinates differ from Pinocchio's")),
        }
        check(
            &mut failures,
            "against the numeric reference",
            against_numeric(&model, 3, k as u64),
            1e-10,
        );
        // elgen's defaults: mimic joints coupled, constants snapped
        if let Ok((coupled, _)) = elgen::load_model(&urdf, &ModelOptions::default()) {
            if coupled.dof() > 0 {
                check(
                    &mut failures,
                    "mimic coupled, against the numeric reference",
                    against_numeric(&coupled, 2, 1000 + k as u64),
                    1e-10,
                );
            }
        }
    }
    assert!(compared >= 40, "only {compared} robots compared");
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// The straight-line form's expressions — the symbolic graph the unrolled emitter
/// writes, evaluated — against the rolled form's algorithms.
#[test]
fn bundled_robots_agree_with_the_unrolled_expressions() {
    let robots = Path::new(env!("CARGO_MANIFEST_DIR")).join("../robots");
    for (file, opts) in [
        ("ur5_robot.urdf", ModelOptions::default()),
        ("panda.urdf", ModelOptions::default()),
        (
            "panda.urdf",
            ModelOptions::default().with_locked("panda_finger_joint1", 0.02),
        ),
    ] {
        let (model, _) = elgen::load_model(&robots.join(file), &opts).unwrap();
        let sd = elgen::derive::derive_all(&model).unwrap();
        let t = Tables::new(&model);
        let n = model.dof();
        let mut rng = Rng(7);
        for _ in 0..3 {
            let (q, qd, qdd) = (rng.vec(n, 3.0), rng.vec(n, 2.0), rng.vec(n, 2.0));
            let params = model.default_parameters();
            let env = elgen::sym::Env::new(&q, &qd, &qdd, &params);
            let eval = |roots: &[elgen::sym::Id]| sd.graph.eval(roots, &env);
            let pairs = [
                ("M", t.mass_matrix(&q), eval(&sd.mass_matrix)),
                ("C", t.coriolis_matrix(&q, &qd), eval(&sd.coriolis_matrix)),
                ("G", t.rnea(&q, None, None, true), eval(&sd.gravity)),
                (
                    "τ",
                    t.rnea(&q, Some(&qd), Some(&qdd), true),
                    eval(&sd.inverse_dynamics),
                ),
                (
                    "C q̇",
                    t.rnea(&q, Some(&qd), None, false),
                    eval(&sd.coriolis_times_qd),
                ),
            ];
            for (what, got, want) in pairs {
                let e = rel(&got, &want, 1e-9);
                assert!(e <= 1e-10, "{file} {what}: {e:e}");
            }
        }
    }
}

/// `M` symmetric positive definite, `Ṁ − 2C` skew, `C q̇ = ` the RNEA's `C q̇`, and
/// `C q̇ + G = τ(q̈ = 0)` on a chain of `n` joints.
fn chain_identities(n: usize) {
    let xml = common::chain_urdf_axes(n, &["0 0 1", "0 1 0", "1 0 0"]);
    let model = elgen::model::urdf::from_str(&xml, "chain.urdf", &ModelOptions::default()).unwrap();
    assert_eq!(model.dof(), n);
    let t = Tables::new(&model);
    let mut rng = Rng(n as u64);
    for _ in 0..2 {
        let (q, qd) = (rng.vec(n, 3.0), rng.vec(n, 1.0));
        let m = t.mass_matrix(&q);
        let scale = max_abs(m.iter().copied());
        for i in 0..n {
            for j in 0..n {
                assert!((m[i * n + j] - m[j * n + i]).abs() <= 1e-13 * scale);
            }
        }
        let dm = elgen_runtime::nalgebra::DMatrix::from_row_slice(n, n, &m);
        assert!(
            dm.clone().cholesky().is_some(),
            "n = {n}: M not positive definite"
        );
        let eig = dm.symmetric_eigenvalues();
        assert!(
            eig.min() > 0.0,
            "n = {n}: smallest eigenvalue {}",
            eig.min()
        );
        // Ṁ = dM/dt along q̇, central differences (error h² |d³M| ≈ 1e-8 relative)
        let h = 1e-5;
        let shifted = |s: f64| -> Vec<f64> {
            let qs: Vec<f64> = q.iter().zip(&qd).map(|(a, b)| a + s * b).collect();
            t.mass_matrix(&qs)
        };
        let (mp, mm) = (shifted(h), shifted(-h));
        let c = t.coriolis_matrix(&q, &qd);
        let cscale = max_abs(c.iter().copied()).max(scale * max_abs(qd.iter().copied()));
        for i in 0..n {
            for j in 0..n {
                let s = |a: usize, b: usize| {
                    (mp[a * n + b] - mm[a * n + b]) / (2.0 * h) - 2.0 * c[a * n + b]
                };
                let e = (s(i, j) + s(j, i)).abs();
                assert!(
                    e <= 1e-6 * cscale,
                    "n = {n}: (Ṁ − 2C) not skew at ({i}, {j}): {e:e}"
                );
            }
        }
        let cqd: Vec<f64> = (0..n)
            .map(|i| (0..n).map(|j| c[i * n + j] * qd[j]).sum())
            .collect();
        let rnea_cqd = t.rnea(&q, Some(&qd), None, false);
        assert!(rel(&cqd, &rnea_cqd, 1e-9) <= 1e-10, "n = {n}: C q̇");
        let g = t.rnea(&q, None, None, true);
        let nle: Vec<f64> = cqd.iter().zip(&g).map(|(a, b)| a + b).collect();
        let tau0 = t.rnea(&q, Some(&qd), Some(&vec![0.0; n]), true);
        assert!(
            rel(&nle, &tau0, 1e-9) <= 1e-10,
            "n = {n}: C q̇ + G = τ(q̈ = 0)"
        );
    }
}

#[test]
fn chain_of_32_joints() {
    chain_identities(32);
}

#[test]
fn chain_of_100_joints() {
    chain_identities(100);
}

/// Automatic choice: the bundled robots stay unrolled, a chain of `ROLLED_MIN_DOF`
/// joints is rolled; `Form::Rolled` and `Form::Unrolled` force the form; the generated
/// file names the form; generation is deterministic.
#[test]
fn form_choice_and_its_report() {
    use elgen::emit::tree::{Form, ROLLED_MIN_DOF};
    use elgen::pipeline::{run, Request};
    let dir = std::env::temp_dir().join(format!("elgen-rolled-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let big = dir.join("chain_big.urdf");
    std::fs::write(&big, common::chain_urdf(ROLLED_MIN_DOF)).unwrap();
    let small = dir.join("chain_small.urdf");
    std::fs::write(&small, common::chain_urdf(ROLLED_MIN_DOF - 1)).unwrap();
    let g = run(&Request::file(&big)).unwrap();
    assert!(g.rolled);
    let code = g.code();
    assert!(
        code.lines()
            .nth(1)
            .unwrap()
            .starts_with("// elgen: rolled form"),
        "{}",
        &code[..300]
    );
    assert!(code.contains("::elgen_runtime::tree::mass_matrix::<17, 17>"));
    assert!(!code.contains("unsafe"));
    assert_eq!(
        code,
        run(&Request::file(&big)).unwrap().code(),
        "deterministic"
    );
    assert!(g.form_note.starts_with(&format!(
        "rolled form ({ROLLED_MIN_DOF} coordinates, at least {ROLLED_MIN_DOF})"
    )));
    let g_small = run(&Request::file(&small)).unwrap();
    assert!(!g_small.rolled);
    assert!(
        g_small.form_note.starts_with(&format!(
            "unrolled form ({} coordinates, fewer than {ROLLED_MIN_DOF})",
            ROLLED_MIN_DOF - 1
        )),
        "{}",
        g_small.form_note
    );
    let forced = |path: &Path, form: Form| {
        run(&Request {
            form,
            ..Request::file(path)
        })
        .unwrap()
    };
    assert!(!forced(&big, Form::Unrolled).rolled);
    assert!(forced(&small, Form::Rolled).rolled);
    let ur5 = Path::new(env!("CARGO_MANIFEST_DIR")).join("../robots/ur5_robot.urdf");
    assert!(!run(&Request::file(&ur5)).unwrap().rolled);
    // a system given by its Lagrangian keeps its form
    let pendulum = Path::new(env!("CARGO_MANIFEST_DIR")).join("../robots/pendulum.elgen.toml");
    assert!(!forced(&pendulum, Form::Rolled).rolled);
    std::fs::remove_dir_all(&dir).unwrap();
}
