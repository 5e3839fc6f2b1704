//! The SIMD batched functions (`elgen_runtime::DynamicsBatch`, `Config::batch`): lane `k`
//! of every batched function equals the single-state function at state `k` bit for bit,
//! in both arithmetic modes (`elgen_runtime::isa`), including failing lanes of forward
//! dynamics; the `*_many` methods cover slices of any length; models generated without
//! `batch` (and the rolled form) take the provided per-state loop. Its own test binary:
//! it switches the process-wide mode (under one lock).

use elgen_robots::rolled::Ur5Rolled;
use elgen_robots::{
    CartPole, Panda, Panda7, Panda9, Pendulum, TwoLink, TwoLinkExplicit, TwoLinkLagrangian, Ur5,
};
use elgen_runtime::batch::LANES;
use elgen_runtime::isa::Mode;
use elgen_runtime::{Dynamics, DynamicsBatch, DynamicsError, Matrix, Vector};

mod common;
use common::{in_each_mode, Rng};

fn same_vector<const N: usize>(a: &Vector<N>, b: &Vector<N>) -> bool {
    a.iter()
        .zip(b.iter())
        .all(|(x, y)| x.to_bits() == y.to_bits())
}

fn same_matrix<const N: usize>(a: &Matrix<N>, b: &Matrix<N>) -> bool {
    a.iter()
        .zip(b.iter())
        .all(|(x, y)| x.to_bits() == y.to_bits())
}

fn same_result<const N: usize>(
    a: &Result<Vector<N>, DynamicsError>,
    b: &Result<Vector<N>, DynamicsError>,
) -> bool {
    match (a, b) {
        (Ok(x), Ok(y)) => same_vector(x, y),
        (Err(x), Err(y)) => x == y,
        _ => false,
    }
}

/// The batched results at one state (`m`, `tau`, `nle`, and `fd` solved from `tau`)
/// against the single-state calls, bit for bit.
fn matches_single_state<const N: usize, D: DynamicsBatch<N>>(
    model: &D,
    at: &str,
    (q, qd, qdd): (&Vector<N>, &Vector<N>, &Vector<N>),
    m: &Matrix<N>,
    tau: &Vector<N>,
    nle: &Vector<N>,
    fd: &Result<Vector<N>, DynamicsError>,
) {
    assert!(same_matrix(m, &model.mass_matrix(q)), "M: {at}");
    assert!(
        same_vector(tau, &model.inverse_dynamics(q, qd, qdd)),
        "τ: {at}"
    );
    assert!(
        same_vector(nle, &model.nonlinear_effects(q, qd)),
        "C q̇ + G: {at}"
    );
    let single = model.forward_dynamics(q, qd, tau);
    assert!(same_result(fd, &single), "q̈: {at}");
}

/// Four states: q uniform in [−π, π), q̇ and q̈ in [−2, 2).
fn states<const N: usize>(rng: &mut Rng) -> [[Vector<N>; LANES]; 3] {
    [
        core::array::from_fn(|_| rng.vector(std::f64::consts::PI)),
        core::array::from_fn(|_| rng.vector(2.0)),
        core::array::from_fn(|_| rng.vector(2.0)),
    ]
}

/// Every batched function against the single-state function, lane by lane, bit for bit,
/// over `rounds` random batches in each mode.
fn bit_identical<const N: usize, D: DynamicsBatch<N>>(name: &str, model: &D, rounds: usize) {
    let modes = in_each_mode(|mode| {
        let mut rng = Rng(20261224);
        for round in 0..rounds {
            let [q, qd, qdd] = states::<N>(&mut rng);
            let m = model.mass_matrix_batch(&q);
            let tau = model.inverse_dynamics_batch(&q, &qd, &qdd);
            let nle = model.nonlinear_effects_batch(&q, &qd);
            let qdd_back = model.forward_dynamics_batch(&q, &qd, &tau);
            for k in 0..LANES {
                let at = format!("{name}, {mode:?}, batch {round}, lane {k}");
                let state = (&q[k], &qd[k], &qdd[k]);
                matches_single_state(model, &at, state, &m[k], &tau[k], &nle[k], &qdd_back[k]);
                // and the batch solves what it was given: q̈ back to rounding
                let back = qdd_back[k].as_ref().expect("M is positive definite");
                let err = (back - qdd[k]).amax() / qdd[k].amax().max(1.0);
                assert!(err < 1e-8, "q̈ round trip {err:e}: {at}");
            }
        }
    });
    eprintln!("{name}: bit-identical in {modes:?}");
    assert!(modes.contains(&Mode::Portable));
}

#[test]
fn generated_batches_equal_single_states_bit_for_bit() {
    const { assert!(TwoLink::SIMD && Ur5::SIMD && Panda::SIMD && Panda7::SIMD) };
    bit_identical("two_link", &TwoLink::default(), 50);
    bit_identical("ur5", &Ur5::default(), 50);
    bit_identical("panda", &Panda::default(), 50);
    bit_identical("panda7", &Panda7::default(), 50);
}

#[test]
fn lagrangian_models_batch_too() {
    const { assert!(Pendulum::SIMD && CartPole::SIMD && TwoLinkLagrangian::SIMD) };
    const { assert!(TwoLinkExplicit::SIMD) };
    bit_identical("pendulum", &Pendulum::default(), 50);
    bit_identical("cart_pole", &CartPole::default(), 50);
    bit_identical("two_link_lagrangian", &TwoLinkLagrangian::default(), 50);
    bit_identical("two_link_explicit", &TwoLinkExplicit::default(), 50);
}

/// Models generated without `batch`, and the rolled form, run the provided loop: the same
/// values as the single-state calls.
#[test]
fn models_without_simd_batches_loop_over_states() {
    const { assert!(!Panda9::SIMD && !Ur5Rolled::SIMD) };
    bit_identical("panda9", &Panda9::default(), 5);
    bit_identical("ur5_rolled", &Ur5Rolled::default(), 5);
}

/// A lane whose mass matrix is not positive definite, or whose state is not finite, fails
/// alone, with the single-state call's error; the other lanes are unaffected.
#[test]
fn failing_lanes_fail_alone() {
    // M₀₀ = m₁ + 1.64 m₂ + 1.6 m₂ cos q₂ + 5 (the bundled armature); with m₂ = 1 and
    // m₁ = −6.64 it is 1.6 cos q₂: positive for |q₂| < π/2, negative beyond
    let model = TwoLink {
        link1_mass: -6.64,
        link2_mass: 1.0,
    };
    let q = [
        Vector::<2>::new(0.3, 0.2),
        Vector::<2>::new(0.3, 3.0),
        Vector::<2>::new(f64::NAN, 0.1),
        Vector::<2>::new(-1.0, -0.4),
    ];
    let qd = [Vector::<2>::new(0.5, -0.5); LANES];
    let mut tau = [Vector::<2>::new(1.0, 2.0); LANES];
    tau[3][1] = f64::INFINITY;
    in_each_mode(|mode| {
        let out = model.forward_dynamics_batch(&q, &qd, &tau);
        for k in 0..LANES {
            let single = model.forward_dynamics(&q[k], &qd[k], &tau[k]);
            assert!(
                same_result(&out[k], &single),
                "{mode:?}, lane {k}: {:?}",
                out[k]
            );
        }
        assert!(out[0].is_ok(), "{mode:?}: {:?}", out[0]);
        assert!(
            matches!(out[1], Err(DynamicsError::NotPositiveDefinite { ref q }) if q == &[0.3, 3.0]),
            "{mode:?}: {:?}",
            out[1]
        );
        assert!(out[2].is_err() && out[3].is_err(), "{mode:?}: {out:?}");
    });
}

/// The slice methods over lengths that are and are not multiples of four.
#[test]
fn many_covers_any_length() {
    let model = Ur5::default();
    in_each_mode(|mode| {
        let mut rng = Rng(7);
        for len in [0, 1, 3, 4, 7, 8, 13] {
            let q: Vec<Vector<6>> = (0..len).map(|_| rng.vector(3.0)).collect();
            let qd: Vec<Vector<6>> = (0..len).map(|_| rng.vector(2.0)).collect();
            let qdd: Vec<Vector<6>> = (0..len).map(|_| rng.vector(2.0)).collect();
            let mut m = vec![Matrix::<6>::from_element(f64::NAN); len];
            let mut tau = vec![Vector::<6>::from_element(f64::NAN); len];
            let mut nle = vec![Vector::<6>::from_element(f64::NAN); len];
            let mut fd = vec![Ok(Vector::<6>::from_element(f64::NAN)); len];
            model.mass_matrix_many(&q, &mut m);
            model.inverse_dynamics_many(&q, &qd, &qdd, &mut tau);
            model.nonlinear_effects_many(&q, &qd, &mut nle);
            model.forward_dynamics_many(&q, &qd, &tau, &mut fd);
            for i in 0..len {
                let at = format!("{mode:?}, len {len}, {i}");
                let state = (&q[i], &qd[i], &qdd[i]);
                matches_single_state(&model, &at, state, &m[i], &tau[i], &nle[i], &fd[i]);
            }
        }
    });
}
