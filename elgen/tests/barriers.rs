//! Barriers from the expression language: h, ∇h and the curvature term from the graph
//! against independent closed forms / numeric forward kinematics and central finite
//! differences; relative-degree detection and errors; emitted code parsed by syn and
//! compiled and run in a scratch crate.

use std::path::{Path, PathBuf};
use std::process::Command;

use elgen::barrier::{
    derive_barriers, BarrierError, BarrierRoots, BarrierSpec, RelativeDegree, SymbolicBarriers,
};
use elgen::derive::frame_poses;
use elgen::emit::barrier::{barrier_tokens, barrier_type_name, emit_barriers};
use elgen::emit::EmitOptions;
use elgen::model::options::ModelOptions;
use elgen::model::Model;
use elgen::sym::Env;

fn robots() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../robots")
}

fn load(name: &str) -> Model {
    elgen::load_model(&robots().join(name), &ModelOptions::default())
        .unwrap()
        .0
}

/// Deterministic pseudo-random states in [-lim, lim].
fn states(n: usize, count: usize, lim: f64, seed: u64) -> Vec<Vec<f64>> {
    let mut s = seed;
    let mut next = move || {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((s >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    };
    (0..count)
        .map(|_| (0..n).map(|_| lim * next()).collect())
        .collect()
}

/// Graph values of one position barrier: (h, ∇h, q̇ᵀ∇²h q̇).
fn position_terms(
    sb: &SymbolicBarriers,
    k: usize,
    q: &[f64],
    qd: &[f64],
    p: &[f64],
) -> (f64, Vec<f64>, f64) {
    let b = &sb.barriers[k];
    let BarrierRoots::Position {
        h,
        gradient,
        curvature,
    } = &b.roots
    else {
        panic!("{} is not a position barrier", b.spec.name)
    };
    let env = Env {
        q,
        qd,
        params: p,
        ..Env::default()
    };
    let mut roots = vec![*h, *curvature];
    roots.extend(gradient);
    let v = sb.graph.eval(&roots, &env);
    (v[0], v[2..].to_vec(), v[1])
}

/// Check a position barrier against an independent `h_ref`:
/// - h to 1e-12 (both are a few dozen flops of O(1) values);
/// - ∇h against central differences of `h_ref` with step ε = 1e-6: truncation
///   ε²/6 |h'''| ≈ 2e-13, round-off ≈ 1e-16/ε = 1e-10, so tolerance 1e-8;
/// - q̇ᵀ∇²h q̇ against the second difference of `h_ref` along q̇,
///   (h(q + εq̇) − 2h(q) + h(q − εq̇))/ε² with ε = 1e-4: truncation ε²/12 |h''''| |q̇|⁴
///   ≈ 1e-9, round-off ≈ 4·1e-16/ε² = 4e-8, so tolerance 1e-6 · max(1, |q̇|²).
fn check_position(
    model: &Model,
    sb: &SymbolicBarriers,
    k: usize,
    h_ref: &dyn Fn(&[f64]) -> f64,
    lim: f64,
) {
    let n = model.dof();
    let p = model.default_parameters();
    assert_eq!(sb.barriers[k].relative_degree, RelativeDegree::Two);
    for (q, qd) in
        states(n, 25, lim, 1 + k as u64)
            .into_iter()
            .zip(states(n, 25, 2.0, 99 + k as u64))
    {
        let (h, grad, curv) = position_terms(sb, k, &q, &qd, &p);
        let name = &sb.barriers[k].spec.name;
        assert!((h - h_ref(&q)).abs() < 1e-12, "{name}: h at {q:?}");
        let eps = 1e-6;
        for i in 0..n {
            let (mut a, mut b) = (q.clone(), q.clone());
            a[i] += eps;
            b[i] -= eps;
            let fd = (h_ref(&a) - h_ref(&b)) / (2.0 * eps);
            assert!(
                (grad[i] - fd).abs() < 1e-8,
                "{name}: ∂h/∂q{} = {} vs fd {fd} at {q:?}",
                i + 1,
                grad[i]
            );
        }
        let eps = 1e-4;
        let along = |t: f64| -> Vec<f64> { q.iter().zip(&qd).map(|(x, v)| x + t * v).collect() };
        let fd2 = (h_ref(&along(eps)) - 2.0 * h_ref(&q) + h_ref(&along(-eps))) / (eps * eps);
        let qd2: f64 = qd.iter().map(|v| v * v).sum();
        assert!(
            (curv - fd2).abs() < 1e-6 * qd2.max(1.0),
            "{name}: curvature {curv} vs fd {fd2} at q = {q:?}, qd = {qd:?}"
        );
    }
}

fn paper_specs() -> Vec<BarrierSpec> {
    vec![
        BarrierSpec::new("joint_box", "1 - (q1/1)^4 - (q2/2)^4"),
        BarrierSpec::new("printed_wall", "1.5 - 1.0*sin(q1) - 0.8*sin(q2)"),
        BarrierSpec::new("wall", "1.5 - z(tip)"),
    ]
}

#[test]
fn two_link_paper_barriers_against_closed_forms_and_finite_differences() {
    let model = load("two_link.urdf");
    let sb = derive_barriers(&model, &paper_specs()).unwrap();
    assert!(sb.barriers.iter().all(|b| b.warnings.is_empty()));
    let joint_box = |q: &[f64]| 1.0 - q[0].powi(4) - (q[1] / 2.0).powi(4);
    let printed = |q: &[f64]| 1.5 - q[0].sin() - 0.8 * q[1].sin();
    // tip height r1 sin q1 + r2 sin(q1 + q2) (axes along −y: positive angles lift)
    let tip = |q: &[f64]| 1.5 - (q[0].sin() + 0.8 * (q[0] + q[1]).sin());
    check_position(&model, &sb, 0, &joint_box, 1.5);
    check_position(&model, &sb, 1, &printed, 3.0);
    check_position(&model, &sb, 2, &tip, 3.0);

    // The joint box equals the runtime's hand-written JointBox formulas exactly in form:
    // ∇h_i = −4 u³/p, curvature = −Σ 12 u²/p² q̇_i².
    let (q, qd) = ([0.4, -1.1], [0.7, -1.3]);
    let (_, grad, curv) = position_terms(&sb, 0, &q, &qd, &model.default_parameters());
    let hw = [1.0, 2.0];
    for i in 0..2 {
        let u: f64 = q[i] / hw[i];
        assert!((grad[i] + 4.0 * u.powi(3) / hw[i]).abs() < 1e-14);
    }
    let c: f64 = (0..2)
        .map(|i| -12.0 * (q[i] / hw[i]).powi(2) / (hw[i] * hw[i]) * qd[i] * qd[i])
        .sum();
    assert!((curv - c).abs() < 1e-13);

    // The printed wall is not the tip height: at q = (π/2, −π/2) (upper arm vertical,
    // forearm horizontal) it says 1.3 m of clearance, the tip has 0.5 m.
    let qs = [std::f64::consts::FRAC_PI_2, -std::f64::consts::FRAC_PI_2];
    assert!((printed(&qs) - tip(&qs)).abs() > 0.5);
}

#[test]
fn panda_fk_barriers_against_numeric_forward_kinematics() {
    let model = load("panda.urdf");
    let hand = model.frame_index("panda_hand").expect("panda_hand frame");
    let specs = [
        BarrierSpec::new("table", "z(panda_hand) - 0.1"),
        BarrierSpec::new(
            "sphere",
            "0.85^2 - (x(panda_hand)^2 + y(panda_hand)^2 + z(panda_hand)^2)",
        ),
        BarrierSpec::new("reach", "0.85 - dist(panda_hand, panda_link0)"),
    ];
    let sb = derive_barriers(&model, &specs).unwrap();
    let origin = |q: &[f64]| frame_poses::<f64>(&model, q)[hand].1 .0;
    let table = |q: &[f64]| origin(q)[2] - 0.1;
    let sphere = |q: &[f64]| {
        let p = origin(q);
        0.85 * 0.85 - (p[0] * p[0] + p[1] * p[1] + p[2] * p[2])
    };
    let base = model.frame_index("panda_link0").unwrap();
    let reach = |q: &[f64]| {
        let (a, b) = (origin(q), frame_poses::<f64>(&model, q)[base].1 .0);
        0.85 - ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
    };
    check_position(&model, &sb, 0, &table, 1.5);
    check_position(&model, &sb, 1, &sphere, 1.5);
    check_position(&model, &sb, 2, &reach, 1.5);
    // dist is flagged: not differentiable where the origins coincide
    assert!(sb.barriers[0].warnings.is_empty() && sb.barriers[1].warnings.is_empty());
    let w = &sb.barriers[2].warnings;
    assert_eq!(w.len(), 1);
    assert!(w[0].message.contains("not differentiable"), "{}", w[0]);
    assert_eq!(w[0].column, 8);
}

#[test]
fn velocity_barriers_have_relative_degree_one() {
    let model = load("two_link.urdf");
    let spec = BarrierSpec::new("brake", "1 - q1^2 - 0.1*qd1^2 - q2*qdot2");
    let sb = derive_barriers(&model, &[spec]).unwrap();
    let b = &sb.barriers[0];
    assert_eq!(b.relative_degree, RelativeDegree::One);
    let BarrierRoots::Velocity { h, dh_dq, dh_dqd } = &b.roots else {
        panic!("velocity roots")
    };
    let f = |q: &[f64], v: &[f64]| 1.0 - q[0] * q[0] - 0.1 * v[0] * v[0] - q[1] * v[1];
    let p = model.default_parameters();
    let eps = 1e-6;
    for (q, qd) in states(2, 10, 2.0, 5).into_iter().zip(states(2, 10, 2.0, 6)) {
        let env = Env {
            q: &q,
            qd: &qd,
            params: &p,
            ..Env::default()
        };
        let mut roots = vec![*h];
        roots.extend(dh_dq);
        roots.extend(dh_dqd);
        let v = sb.graph.eval(&roots, &env);
        assert!((v[0] - f(&q, &qd)).abs() < 1e-13);
        for i in 0..2 {
            let (mut a, mut c) = (q.clone(), q.clone());
            a[i] += eps;
            c[i] -= eps;
            let fd = (f(&a, &qd) - f(&c, &qd)) / (2.0 * eps);
            assert!((v[1 + i] - fd).abs() < 1e-8, "∂h/∂q{}", i + 1);
            let (mut a, mut c) = (qd.clone(), qd.clone());
            a[i] += eps;
            c[i] -= eps;
            let fd = (f(&q, &a) - f(&q, &c)) / (2.0 * eps);
            assert!((v[3 + i] - fd).abs() < 1e-8, "∂h/∂q̇{}", i + 1);
        }
    }
}

#[test]
fn relative_degree_and_spec_errors() {
    let model = load("two_link.urdf");
    let one = |expr: &str| derive_barriers(&model, &[BarrierSpec::new("b", expr)]);
    // position only, even through joint names and FK
    assert_eq!(
        one("joint1 + z(tip)").unwrap().barriers[0].relative_degree,
        RelativeDegree::Two
    );
    // velocity terms that cancel leave relative degree 2
    assert_eq!(
        one("1 - q1 + qd1 - qd1").unwrap().barriers[0].relative_degree,
        RelativeDegree::Two
    );
    assert!(matches!(
        one("1 - q1 - qdd2"),
        Err(BarrierError::Acceleration { ref leaf, .. }) if leaf == "qdd2"
    ));
    assert!(matches!(one("2 * pi"), Err(BarrierError::Constant { .. })));
    // parameters are not state
    assert!(matches!(
        one("link1_mass - 1"),
        Err(BarrierError::Constant { .. })
    ));
    // unknown names list the valid ones, and the error draws a caret
    let e = one("1.5 - z(tip) - q3").unwrap_err();
    let msg = e.to_string();
    assert!(
        msg.contains("unknown name `q3`; valid names: q1..q2, qd1..qd2 (or qdot1..qdot2, NAME_dot), qdd1..qdd2 (or NAME_ddot), joint1, joint2"),
        "{msg}"
    );
    let caret = format!("1.5 - z(tip) - q3\n{}^ unknown name `q3`", " ".repeat(15));
    assert!(msg.contains(&caret), "{msg}");
    let e = one("1.5 - tip").unwrap_err().to_string();
    assert!(
        e.contains("`tip` is a frame: use x(tip), y(tip), z(tip) or dist(tip, …)"),
        "{e}"
    );
    let e = one("1.5 - sin").unwrap_err().to_string();
    assert!(
        e.contains("`sin` is a function: call it as `sin(…)`"),
        "{e}"
    );
    let e = one("1.5 - q1(tip)").unwrap_err().to_string();
    assert!(e.contains("`q1` is a name, not a function"), "{e}");
    let e = one("1.5 - zz(tip)").unwrap_err().to_string();
    assert!(
        e.contains(
            "unknown function `zz`; valid functions: sin, cos, tan, exp, ln, sqrt, x, y, z, dist"
        ),
        "{e}"
    );
    let e = one("1.5 - z(tip, tip) + dist(tip)")
        .unwrap_err()
        .to_string();
    assert!(e.contains("column 7: `z` takes 1 argument, found 2"), "{e}");
    let e = one("1.5 - z(2 * tip)").unwrap_err().to_string();
    assert!(
        e.contains("column 9: argument 1 of `z` must be a frame name, found `2 * tip`"),
        "{e}"
    );
    let e = one("1.5 - z(tp)").unwrap_err().to_string();
    assert!(
        e.contains("unknown frame `tp`; valid frames: base_link, link1, link2, tip"),
        "{e}"
    );

    // gains: the roots of λ² + k1 λ + k0 must be negative real
    let gains = |k0: f64, k1: f64| {
        derive_barriers(
            &model,
            &[BarrierSpec::new("b", "1 - q1^2").with_gains(k0, k1)],
        )
    };
    assert!(gains(600.0, 50.0).is_ok());
    assert!(gains(100.0, 20.0).is_ok()); // double root −10
    for (k0, k1) in [
        (600.0, 40.0),
        (-1.0, 50.0),
        (600.0, -50.0),
        (0.0, 50.0),
        (f64::NAN, 50.0),
    ] {
        let e = gains(k0, k1).unwrap_err();
        assert!(matches!(e, BarrierError::Gains { .. }), "{k0} {k1}");
        assert!(e.to_string().contains("negative real"), "{e}");
    }
    // relative degree 1 uses k0 only
    let v = derive_barriers(
        &model,
        &[BarrierSpec::new("v", "1 - qd1^2").with_gains(5.0, 0.0)],
    );
    assert!(v.is_ok());

    // names
    let two = [
        BarrierSpec::new("wall", "1 - q1"),
        BarrierSpec::new("Wall", "1 - q2"),
    ];
    assert!(matches!(
        derive_barriers(&model, &two),
        Err(BarrierError::Duplicate(_))
    ));
    assert!(matches!(
        derive_barriers(&model, &[BarrierSpec::new("1st", "1 - q1")]),
        Err(BarrierError::BadName(_))
    ));
}

#[test]
fn warnings_for_undefined_or_non_smooth_uses() {
    let model = load("two_link.urdf");
    let warn = |expr: &str| {
        derive_barriers(&model, &[BarrierSpec::new("b", expr)])
            .unwrap()
            .barriers[0]
            .warnings
            .iter()
            .map(|w| w.message.clone())
            .collect::<Vec<_>>()
    };
    assert!(warn("1 - (q1/2)^4 + sqrt(2) + ln(3)").is_empty());
    // provably positive arguments draw no warning
    assert!(
        warn("2 - sqrt(1 + q1^2) + ln(exp(q2) + q1^2) - 1/(pi + q2^4) - (1 + q1*q1)^-1.5")
            .is_empty()
    );
    assert_eq!(
        warn("2 - sqrt(q1^2 + q2^2)"),
        ["sqrt(q1^2 + q2^2) is not differentiable where its argument is zero"]
    );
    assert!(warn("2 - sqrt(q1)")[0].contains("undefined where its argument is negative"));
    assert!(warn("ln(2 + q1)")[0].contains("not positive"));
    assert!(warn("1 / (1 + q1)")[0].contains("division"));
    assert!(warn("1 - q1^-2")[0].contains("negative power"));
    assert!(warn("1 - q1^1.5")[0].contains("fractional power"));
    assert!(warn("1 - q1^0.3")[0].contains("exp("));
    assert!(warn("tan(q1)")[0].contains("π/2"));
    assert!(warn("1 - dist(tip, base_link)")[0].contains("origins coincide"));
    // constant non-finite subexpressions are errors, at their column
    let e = derive_barriers(&model, &[BarrierSpec::new("b", "q1 + 1/0")]).unwrap_err();
    let BarrierError::Expr { source, .. } = &e else {
        panic!("{e}")
    };
    assert_eq!(source.column, 7);
}

fn two_link_barrier_code() -> (Model, SymbolicBarriers, String) {
    let model = load("two_link.urdf");
    let mut specs = paper_specs();
    specs.push(BarrierSpec::new(
        "brake",
        "1 - q1^2 - 0.1*qd1^2 + link2_mass - 1.5",
    ));
    let sb = derive_barriers(&model, &specs).unwrap();
    let code = emit_barriers(&model, &sb, &EmitOptions::default());
    (model, sb, code)
}

#[test]
fn emitted_barrier_code_parses_and_is_deterministic() {
    let (model, sb, code) = two_link_barrier_code();
    assert!(code.starts_with("// @generated by elgen"));
    let file: syn::File = syn::parse_str(&code).unwrap();
    let structs: Vec<String> = file
        .items
        .iter()
        .filter_map(|i| match i {
            // the public types (the private ones are run-time dispatch's kernels)
            syn::Item::Struct(s) if matches!(s.vis, syn::Visibility::Public(_)) => {
                Some(s.ident.to_string())
            }
            _ => None,
        })
        .collect();
    assert_eq!(
        structs,
        [
            "JointBoxBarrier",
            "PrintedWallBarrier",
            "WallBarrier",
            "BrakeBarrier",
            "TwoLinkBarriers"
        ]
    );
    assert_eq!(barrier_type_name("tip_wall"), "TipWallBarrier");
    assert!(code.contains("pub model: TwoLink"));
    assert!(code.contains("self.model.link2_mass"));
    assert!(code.contains("RelativeDegree::One"));
    // the two-link arm's sin/cos once per joint in the FK wall
    assert_eq!(
        barrier_tokens(&model, &sb, &EmitOptions::default()).to_string(),
        barrier_tokens(&model, &sb, &EmitOptions::default()).to_string()
    );
    let (_, _, again) = two_link_barrier_code();
    assert_eq!(code, again);
}

/// The generated dynamics and barriers of two_link compile (with `-D warnings`) in a
/// scratch crate against elgen-runtime, and `terms` agrees with `Graph::eval` to 1e-12
/// (relative): both compute the same expressions in the same order, except that the
/// generated code takes sin/cos from `elgen_runtime::math::sin_cos`. The four barriers
/// then go into the runtime's `SafetyFilter` with their generated `gains()`.
#[test]
fn emitted_barrier_code_compiles_and_matches_the_graph() {
    let (model, sb, barriers) = two_link_barrier_code();
    let sd = elgen::derive::derive_all(&model).expect("the model derives");
    let dynamics = elgen::emit::emit_dynamics(&model, &sd, &EmitOptions::default());
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("barrier_crate");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(dir.join("src")).unwrap();
    let runtime = Path::new(env!("CARGO_MANIFEST_DIR")).join("../runtime");
    std::fs::write(
        dir.join("Cargo.toml"),
        format!(
            "[package]\nname = \"barrier_check\"\nversion = \"0.0.0\"\nedition = \"2021\"\n\
             publish = false\n\n[dependencies]\nelgen-runtime = {{ path = {:?}, default-features = false }}\n\n\
             [workspace]\n",
            runtime.canonicalize().unwrap()
        ),
    )
    .unwrap();
    std::fs::write(dir.join("src/model.rs"), format!("{dynamics}\n{barriers}")).unwrap();
    std::fs::write(
        dir.join("src/lib.rs"),
        "//! Generated two_link code.\npub mod model;\n",
    )
    .unwrap();
    let states: Vec<(Vec<f64>, Vec<f64>)> = states(2, 5, 2.0, 11)
        .into_iter()
        .zip(states(2, 5, 2.0, 12))
        .collect();
    let mut main = String::from(
        "use barrier_check::model::*;\nuse elgen_runtime::{Barrier, BarrierTerms, Vector};\n\
         fn show(t: BarrierTerms<2>) {\n    match t {\n\
         BarrierTerms::Position { h, gradient, curvature } => println!(\"{h:?} {:?} {:?} {curvature:?}\", gradient[0], gradient[1]),\n\
         BarrierTerms::Velocity { h, dh_dq, dh_dqd } => println!(\"{h:?} {:?} {:?} {:?} {:?}\", dh_dq[0], dh_dq[1], dh_dqd[0], dh_dqd[1]),\n\
         }\n}\nfn main() {\n    let m = TwoLink::default();\n\
         let bs: [&dyn Barrier<2>; 4] = [&JointBoxBarrier::new(m), &PrintedWallBarrier::new(m), &WallBarrier::new(m), &BrakeBarrier { model: m }];\n",
    );
    for (q, qd) in &states {
        main.push_str(&format!(
            "    let (q, qd) = (Vector::<2>::new({:?}, {:?}), Vector::<2>::new({:?}, {:?}));\n\
             for b in bs {{ show(b.terms(&q, &qd)); }}\n",
            q[0], q[1], qd[0], qd[1]
        ));
    }
    main.push_str(
        "    assert_eq!(WallBarrier::NAME, \"wall\");\n    assert_eq!(WallBarrier::K0, 600.0);\n\
         // all four in the runtime's safety filter
         let mut filter = elgen_runtime::SafetyFilter::new(elgen_runtime::FilterSettings::default()).unwrap()\n\
             .with_barrier(JointBoxBarrier::new(m), JointBoxBarrier::gains().unwrap()).unwrap()\n\
             .with_barrier(PrintedWallBarrier::new(m), PrintedWallBarrier::gains().unwrap()).unwrap()\n\
             .with_barrier(WallBarrier::new(m), WallBarrier::gains().unwrap()).unwrap()\n\
             .with_barrier(BrakeBarrier::new(m), BrakeBarrier::gains().unwrap()).unwrap();\n\
         let (q, qd) = (Vector::<2>::new(0.9, 0.3), Vector::<2>::new(1.0, 0.5));\n\
         let nominal = elgen_runtime::NominalState::evaluate(&m, &q, &qd).unwrap();\n\
         let out = filter.filter(&nominal, &q, &qd, &Vector::<2>::new(80.0, 20.0), 0.0);\n\
         assert!(out.tau.iter().all(|x| x.is_finite()));\n\
         assert_eq!(filter.barrier_names(), [\"joint_box\", \"printed_wall\", \"wall\", \"brake\"]);\n}\n",
    );
    std::fs::write(dir.join("src/main.rs"), main).unwrap();

    let target = Path::new(env!("CARGO_TARGET_TMPDIR")).join("controller-target");
    let out = Command::new(env!("CARGO"))
        .args(["run", "--quiet"])
        .current_dir(&dir)
        .env("CARGO_TARGET_DIR", &target)
        .env("RUSTFLAGS", "-D warnings")
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "generated barrier crate failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stdout = String::from_utf8(out.stdout).unwrap();
    let mut lines = stdout.lines();
    let p = model.default_parameters();
    for (q, qd) in &states {
        for b in &sb.barriers {
            let got: Vec<f64> = lines
                .next()
                .expect("one line per barrier and state")
                .split(' ')
                .map(|x| x.parse().unwrap())
                .collect();
            let env = Env {
                q,
                qd,
                params: &p,
                ..Env::default()
            };
            let want = sb.graph.eval(&b.roots.all(), &env);
            assert_eq!(got.len(), want.len());
            for (g, w) in got.iter().zip(&want) {
                assert!(
                    (g - w).abs() <= 1e-12 * w.abs().max(1.0),
                    "{}: {got:?} vs {want:?}",
                    b.spec.name
                );
            }
        }
    }
}

#[test]
fn barriers_from_the_two_link_sidecar() {
    use elgen::description::Description;
    let d = Description::load(&robots().join("two_link.elgen.toml")).unwrap();
    let model = load("two_link.urdf");
    let specs = elgen::barrier::specs(&d, &model).unwrap();
    assert_eq!(specs, paper_specs());
    let sb = derive_barriers(&model, &specs).unwrap();
    assert!(sb
        .barriers
        .iter()
        .all(|b| b.relative_degree == RelativeDegree::Two && b.warnings.is_empty()));

    // gains given in the file; a misspelt key names the file, line and key
    let d = Description::from_str(
        "[[barrier]]\nname = \"w\"\nh = \"1 - q1\"\nk0 = 100.0\nk1 = 20.0\n",
        Path::new("x.elgen.toml"),
    )
    .unwrap();
    assert_eq!(
        elgen::barrier::specs(&d, &model).unwrap(),
        [BarrierSpec::new("w", "1 - q1").with_gains(100.0, 20.0)]
    );
    let e = Description::from_str(
        "[[barrier]]\nname = \"w\"\nhh = \"1 - q1\"\n",
        Path::new("x.elgen.toml"),
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("x.elgen.toml:3:") && e.contains("key `barrier.hh`"),
        "{e}"
    );
}

/// `joint_limits = "urdf"` and `velocity_limits = "urdf"`: one barrier per bound, with
/// the URDF's values, relative degree 2 and 1, and derivatives that are those of a
/// linear function (∇h = ±eᵢ, curvature 0; ∂h/∂q̇ = ∓eᵢ), checked at random states.
#[test]
fn joint_and_velocity_limit_barriers_from_the_urdf() {
    use elgen::description::Description;
    let model = load("ur5_robot.urdf");
    let d = Description::from_str(
        "[controller]\njoint_limits = \"urdf\"\nvelocity_limits = \"urdf\"\n",
        Path::new("ur5.elgen.toml"),
    )
    .unwrap();
    let specs = elgen::barrier::specs(&d, &model).unwrap();
    let n = model.dof();
    let limited: Vec<usize> = (0..n)
        .filter(|&i| model.coordinates[i].limits.lower.is_some())
        .collect();
    let with_velocity: Vec<usize> = (0..n)
        .filter(|&i| model.coordinates[i].limits.velocity.is_some())
        .collect();
    assert_eq!(specs.len(), 2 * limited.len() + 2 * with_velocity.len());
    assert!(!limited.is_empty() && !with_velocity.is_empty());
    let sb = derive_barriers(&model, &specs).unwrap();
    let p = model.default_parameters();
    for (k, state) in states(2 * n, 20, 2.0, 7).iter().enumerate() {
        let (q, qd) = state.split_at(n);
        let env = Env {
            q,
            qd,
            params: &p,
            ..Env::default()
        };
        let ev = |id| sb.graph.eval(&[id], &env)[0];
        for b in &sb.barriers {
            let name = &b.spec.name;
            let upper = name.ends_with("_upper");
            let velocity = name.starts_with("qd");
            let i: usize = name.trim_start_matches("qd").trim_start_matches('q')[..name
                .trim_start_matches("qd")
                .trim_start_matches('q')
                .find('_')
                .unwrap()]
                .parse::<usize>()
                .unwrap()
                - 1;
            let l = model.coordinates[i].limits;
            let sign = if upper { -1.0 } else { 1.0 };
            match &b.roots {
                BarrierRoots::Position {
                    h,
                    gradient,
                    curvature,
                } => {
                    assert!(!velocity && b.relative_degree == RelativeDegree::Two);
                    let want = if upper {
                        l.upper.unwrap() - q[i]
                    } else {
                        q[i] - l.lower.unwrap()
                    };
                    assert!(
                        (ev(*h) - want).abs() <= 1e-12 * (1.0 + want.abs()),
                        "{name} at {k}"
                    );
                    for (j, g) in gradient.iter().enumerate() {
                        assert_eq!(ev(*g), if j == i { sign } else { 0.0 }, "{name}");
                    }
                    assert_eq!(ev(*curvature), 0.0, "{name}");
                }
                BarrierRoots::Velocity { h, dh_dq, dh_dqd } => {
                    assert!(velocity && b.relative_degree == RelativeDegree::One);
                    let v = l.velocity.unwrap();
                    let want = if upper { v - qd[i] } else { qd[i] + v };
                    assert!(
                        (ev(*h) - want).abs() <= 1e-12 * (1.0 + want.abs()),
                        "{name} at {k}"
                    );
                    for (j, g) in dh_dqd.iter().enumerate() {
                        assert_eq!(ev(*g), if j == i { sign } else { 0.0 }, "{name}");
                    }
                    assert!(dh_dq.iter().all(|g| ev(*g) == 0.0), "{name}");
                }
            }
        }
    }
    // a source other than "urdf" is an error at its key
    let d = Description::from_str(
        "[controller]\njoint_limits = \"yes\"\n",
        Path::new("ur5.elgen.toml"),
    )
    .unwrap();
    let e = elgen::barrier::specs(&d, &model).unwrap_err().to_string();
    assert!(
        e.contains("ur5.elgen.toml:2: key `controller.joint_limits`: expected \"urdf\""),
        "{e}"
    );
}

/// Along a simulated trajectory of two_link (RK4, dt = 1 ms, gravity compensation plus a
/// smooth torque), ḣ = ∇h·q̇ (the filter's L_f h for a position barrier) and
/// ḧ = q̇ᵀ∇²h q̇ + ∇h·q̈ (its L_f²h + L_gL_f h·τ, q̈ from the numeric forward dynamics) match
/// central differences in time of the sampled h. The differences' truncation is
/// dt²/6·|h'''| and dt²/12·|h''''| (a few 1e-6 here, |q̇| ≤ 1.5 rad/s; observed worst
/// 2.7e-6 and 1.8e-6 relative), RK4's local error ~1e-15; tolerances 1e-5 for ḣ and 1e-4
/// for ḧ, relative to max(1, |value|).
#[test]
fn time_derivatives_along_a_trajectory() {
    use elgen::derive::numeric::Numeric;
    let model = load("two_link.urdf");
    let num = Numeric::new(&model);
    let sb = derive_barriers(&model, &paper_specs()).unwrap();
    let p = model.default_parameters();
    // gravity compensation plus the paper's smooth disturbance shape
    let tau = |t: f64, q: &[f64]| {
        let g = num.gravity(q);
        [g[0] + 2.0 * (1.3 * t).sin(), g[1] + (2.0 * t).cos()]
    };
    let accel = |t: f64, x: &[f64; 4]| -> [f64; 4] {
        let a = num
            .forward_dynamics(&x[..2], &x[2..], &tau(t, &x[..2]))
            .expect("M positive definite");
        [x[2], x[3], a[0], a[1]]
    };
    let dt = 1e-3;
    let mut x = [0.3, -0.5, 1.0, -0.5];
    let mut traj = vec![x];
    for k in 0..3000 {
        let t = k as f64 * dt;
        let add = |a: &[f64; 4], b: &[f64; 4], s: f64| std::array::from_fn(|i| a[i] + s * b[i]);
        let k1 = accel(t, &x);
        let k2 = accel(t + dt / 2.0, &add(&x, &k1, dt / 2.0));
        let k3 = accel(t + dt / 2.0, &add(&x, &k2, dt / 2.0));
        let k4 = accel(t + dt, &add(&x, &k3, dt));
        x = std::array::from_fn(|i| x[i] + dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]));
        traj.push(x);
    }
    let mut worst = [0.0f64; 2];
    let qdmax = traj
        .iter()
        .map(|x| x[2].abs().max(x[3].abs()))
        .fold(0.0, f64::max);
    assert!(
        qdmax > 0.3 && qdmax < 3.0,
        "a moving, slow trajectory: |q̇| ≤ {qdmax}"
    );
    for k in 0..sb.barriers.len() {
        let h: Vec<f64> = traj
            .iter()
            .map(|x| position_terms(&sb, k, &x[..2], &x[2..], &p).0)
            .collect();
        for i in (1..traj.len() - 1).step_by(50) {
            let x = &traj[i];
            let (_, grad, curv) = position_terms(&sb, k, &x[..2], &x[2..], &p);
            let qdd = num
                .forward_dynamics(&x[..2], &x[2..], &tau(i as f64 * dt, &x[..2]))
                .unwrap();
            let lf = grad[0] * x[2] + grad[1] * x[3];
            let hdd = curv + grad[0] * qdd[0] + grad[1] * qdd[1];
            let d1 = (h[i + 1] - h[i - 1]) / (2.0 * dt);
            let d2 = (h[i + 1] - 2.0 * h[i] + h[i - 1]) / (dt * dt);
            let name = &sb.barriers[k].spec.name;
            worst[0] = f64::max(worst[0], (lf - d1).abs() / lf.abs().max(1.0));
            worst[1] = f64::max(worst[1], (hdd - d2).abs() / hdd.abs().max(1.0));
            assert!(
                (lf - d1).abs() < 1e-5 * lf.abs().max(1.0),
                "{name} step {i}: ḣ {lf} vs {d1}"
            );
            assert!(
                (hdd - d2).abs() < 1e-4 * hdd.abs().max(1.0),
                "{name} step {i}: ḧ {hdd} vs {d2}"
            );
        }
    }
    eprintln!(
        "worst relative errors: ḣ {:e}, ḧ {:e}; max |q̇| {qdmax}",
        worst[0], worst[1]
    );
}
