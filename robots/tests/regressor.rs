//! The generated regressors of the bundled robots (`Config::regressor`, `Config::friction`
//! in build.rs), compiled: `Y π = τ` against the generated inverse dynamics at random
//! states, `Y_base β = τ`, the generated code against elgen's numeric regressor, and the
//! Coulomb columns.

use elgen_robots::{Panda, Panda7, Panda9, TwoLink, Ur5};
use elgen_runtime::{Dynamics, Regressor, Vector};

mod common;
use common::Rng;

/// Rounding of two sums of the same products in different orders, relative to the
/// terms' size (see elgen/tests/regressor.rs); the base parameters' coefficients are
/// rounded to 12 significant digits, hence the looser bound for `Y_base β`.
const TOL: f64 = 1e-12;
const TOL_BASE: f64 = 1e-11;

fn dot_abs(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x * y).abs()).sum()
}

/// Checks at `states` random states; the regressor comes through the trait and the base
/// one through the inherent functions (passed in, since `B` is the model's own).
fn check<const N: usize, const P: usize, const B: usize, D>(
    model: &D,
    base: fn(&Vector<N>, &Vector<N>, &Vector<N>, &mut [[f64; B]; N]),
    base_parameters: fn(&[f64; P]) -> [f64; B],
    name: &str,
) where
    D: Dynamics<N> + Regressor<N, P>,
{
    let mut rng = Rng(3);
    let pi = model.parameters();
    let beta = base_parameters(&pi);
    assert_eq!(model.regressor_columns().len(), P);
    for _ in 0..20 {
        let q = Vector::<N>::from_fn(|_, _| rng.uniform(-3.0, 3.0));
        let qd = Vector::<N>::from_fn(|_, _| rng.uniform(-2.0, 2.0));
        let qdd = Vector::<N>::from_fn(|_, _| rng.uniform(-2.0, 2.0));
        let tau = model.inverse_dynamics(&q, &qd, &qdd);
        let mut y = [[f64::NAN; P]; N];
        model.regressor(&q, &qd, &qdd, &mut y);
        let mut yb = [[f64::NAN; B]; N];
        base(&q, &qd, &qdd, &mut yb);
        let ypi = model.regressor_times(&q, &qd, &qdd, &pi);
        for i in 0..N {
            assert!(
                y[i].iter().all(|x| x.is_finite()),
                "{name}: every entry written"
            );
            let scale = dot_abs(&y[i], &pi).max(1e-6);
            assert!(
                (ypi[i] - tau[i]).abs() <= TOL * scale,
                "{name}: (Y π)[{i}] = {}, τ = {}",
                ypi[i],
                tau[i]
            );
            let yb_beta: f64 = yb[i].iter().zip(&beta).map(|(a, b)| a * b).sum();
            let scale = scale.max(dot_abs(&yb[i], &beta));
            assert!(
                (yb_beta - tau[i]).abs() <= TOL_BASE * scale,
                "{name}: (Y_base β)[{i}] = {yb_beta}, τ = {}",
                tau[i]
            );
        }
    }
}

#[test]
fn generated_regressors_reproduce_tau() {
    check(
        &TwoLink::default(),
        TwoLink::regressor_base,
        TwoLink::base_parameters,
        "TwoLink",
    );
    check(
        &Ur5::default(),
        Ur5::regressor_base,
        Ur5::base_parameters,
        "Ur5",
    );
    check(
        &Panda::default(),
        Panda::regressor_base,
        Panda::base_parameters,
        "Panda",
    );
    check(
        &Panda9::default(),
        Panda9::regressor_base,
        Panda9::base_parameters,
        "Panda9",
    );
    check(
        &Panda7::default(),
        Panda7::regressor_base,
        Panda7::base_parameters,
        "Panda7",
    );
}

#[test]
fn columns_and_counts() {
    // the UR5: ten per body, no armature (none in the URDF), 36 base parameters
    assert_eq!(Ur5::REGRESSOR_COLUMNS.len(), 60);
    assert_eq!(Ur5::REGRESSOR_COLUMNS[0], "shoulder_link.m");
    assert_eq!(Ur5::REGRESSOR_COLUMNS[9], "shoulder_link.Izz");
    assert_eq!(Ur5::BASE_PARAMETERS.len(), 36);
    // the two-link arm has an armature (its sidecar): two armature columns; its masses
    // are runtime parameters, and `parameters()` follows them
    assert_eq!(TwoLink::REGRESSOR_COLUMNS.len(), 22);
    assert_eq!(TwoLink::REGRESSOR_COLUMNS[20], "joint1.armature");
    let mut arm = TwoLink::default();
    let p0 = arm.parameters();
    arm.scale_parameters(2.0);
    let p1 = arm.parameters();
    assert_eq!(p1[0], 2.0 * p0[0]);
    assert_eq!(p1[20], p0[20], "the armature is not a parameter");
    // the 7-joint Panda with friction: 9 bodies (the locked fingers are bodies), 7
    // armature, viscous and Coulomb columns
    assert_eq!(Panda7::REGRESSOR_COLUMNS.len(), 90 + 21);
    assert!(Panda7::REGRESSOR_COLUMNS[90].ends_with(".armature"));
    assert!(Panda7::REGRESSOR_COLUMNS[97].ends_with(".viscous"));
    assert!(Panda7::REGRESSOR_COLUMNS[104].ends_with(".coulomb"));
}

#[test]
fn friction_columns() {
    let arm = Panda7::default();
    let q = Vector::<7>::from_fn(|i, _| 0.1 * i as f64);
    let qd = Vector::<7>::from_fn(|i, _| [0.5, -0.25, 0.0, 1.0, -1.0, 2.0, -0.1][i]);
    let qdd = Vector::<7>::from_fn(|i, _| 0.3 - 0.1 * i as f64);
    let mut y = [[0.0; 111]; 7];
    arm.regressor(&q, &qd, &qdd, &mut y);
    for i in 0..7 {
        for j in 0..7 {
            let (v, c) = (y[i][97 + j], y[i][104 + j]);
            if i == j {
                assert_eq!(v, qd[i], "viscous column = q̇_i");
                let sign = if qd[i] > 0.0 {
                    1.0
                } else if qd[i] < 0.0 {
                    -1.0
                } else {
                    0.0
                };
                assert_eq!(c, sign, "Coulomb column = sign q̇_i");
                assert_eq!(y[i][90 + j], qdd[i], "armature column = q̈_i");
            } else {
                assert_eq!((v, c, y[i][90 + j]), (0.0, 0.0, 0.0));
            }
        }
    }
}

/// The generated code equals elgen's numeric regressor (the same algorithm in f64).
#[test]
fn generated_matches_numeric() {
    use elgen::derive::regressor::{columns, regressor_numeric};
    let (model, _) = elgen::load_model(
        &elgen_robots::path("panda.urdf"),
        &elgen::model::options::ModelOptions::default(),
    )
    .unwrap();
    let cols = columns(&model, false);
    let names: Vec<&str> = cols.iter().map(|c| c.name.as_str()).collect();
    assert_eq!(names, Panda::REGRESSOR_COLUMNS);
    let mut rng = Rng(5);
    for _ in 0..5 {
        let q = Vector::<8>::from_fn(|_, _| rng.uniform(-3.0, 3.0));
        let qd = Vector::<8>::from_fn(|_, _| rng.uniform(-2.0, 2.0));
        let qdd = Vector::<8>::from_fn(|_, _| rng.uniform(-2.0, 2.0));
        let mut y = [[0.0; 90]; 8];
        Panda::default().regressor(&q, &qd, &qdd, &mut y);
        let r = regressor_numeric(&model, &cols, q.as_slice(), qd.as_slice(), qdd.as_slice());
        let scale = r.iter().flatten().fold(1e-6f64, |a, x| a.max(x.abs()));
        for i in 0..8 {
            for j in 0..90 {
                assert!((y[i][j] - r[i][j]).abs() <= 1e-13 * scale, "Y[{i}][{j}]");
            }
        }
    }
}
