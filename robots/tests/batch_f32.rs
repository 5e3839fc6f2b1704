//! The `f32` batched functions (`DynamicsBatch::*_batch_f32`, eight states in `F32x8`
//! lanes) against the `f64` single-state functions, within the error of `f32` arithmetic:
//! each output within `TOL` of its scale, the magnitude of the terms it sums (below);
//! forward dynamics within the perturbation bound of a linear solve, `TOL` times
//! `κ(M) |q̈| + (|τ| + |C q̇ + G|) / λ_min(M)`. Failing lanes fail alone, as in `f64`.
//! In each arithmetic mode; its own test binary (it switches the process-wide mode).

use elgen_robots::{
    CartPole, Panda, Panda7, Panda9, Pendulum, TwoLink, TwoLinkExplicit, TwoLinkLagrangian, Ur5,
};
use elgen_runtime::batch::LANES_F32;
use elgen_runtime::isa::Mode;
use elgen_runtime::{Dynamics, DynamicsBatch, DynamicsError, Vector};

mod common;
use common::{in_each_mode, Rng, MODE_LOCK};

/// 2⁻¹⁶ ≈ 1.5·10⁻⁵: 256 units of `f32` roundoff (2⁻²⁴), for outputs computed by a few
/// hundred operations each rounding once, from `f32`-rounded arguments and constants.
const TOL: f64 = 1.0 / 65536.0;

/// The largest error relative to its bound over `rounds` random batches (q uniform in
/// [−π, π), q̇ and q̈ in [−2, 2)), per output: M, τ, C q̇ + G, q̈.
fn worst<const N: usize, D: DynamicsBatch<N>>(model: &D, rounds: usize) -> [f64; 4] {
    let mut rng = Rng(20261225);
    let mut worst = [0.0f64; 4];
    for _ in 0..rounds {
        let q: [Vector<N>; LANES_F32] = core::array::from_fn(|_| rng.vector(std::f64::consts::PI));
        let qd: [Vector<N>; LANES_F32] = core::array::from_fn(|_| rng.vector(2.0));
        let qdd: [Vector<N>; LANES_F32] = core::array::from_fn(|_| rng.vector(2.0));
        let tau: [Vector<N>; LANES_F32] =
            core::array::from_fn(|k| model.inverse_dynamics(&q[k], &qd[k], &qdd[k]));
        let m32 = model.mass_matrix_batch_f32(&q);
        let tau32 = model.inverse_dynamics_batch_f32(&q, &qd, &qdd);
        let nle32 = model.nonlinear_effects_batch_f32(&q, &qd);
        let fd32 = model.forward_dynamics_batch_f32(&q, &qd, &tau);
        for k in 0..LANES_F32 {
            let m = model.mass_matrix(&q[k]);
            let g = model.gravity(&q[k]);
            let nle = model.nonlinear_effects(&q[k], &qd[k]);
            // the terms' magnitudes: |M|; |M| |q̈| + |C q̇ + G|; |G| + |M| |q̇|² (the
            // Christoffel symbols are derivatives of M)
            let scale_m = m.amax();
            let scale_nle = g.amax() + scale_m * qd[k].amax().powi(2);
            let scale_tau = scale_m * qdd[k].amax() + scale_nle;
            let ratio = |err: f64, scale: f64| err / (TOL * scale);
            worst[0] = worst[0].max(ratio((m32[k] - m).amax(), scale_m));
            worst[1] = worst[1].max(ratio((tau32[k] - tau[k]).amax(), scale_tau));
            worst[2] = worst[2].max(ratio((nle32[k] - nle).amax(), scale_nle));
            let eig = elgen_runtime::nalgebra::DMatrix::from_column_slice(N, N, m.as_slice())
                .symmetric_eigen()
                .eigenvalues;
            let (lo, hi) = (eig.min(), eig.max());
            let bound = (hi / lo) * qdd[k].norm() + (tau[k].norm() + nle.norm()) / lo;
            let back = fd32[k].as_ref().expect("M is positive definite");
            worst[3] = worst[3].max(ratio((back - qdd[k]).norm(), bound));
        }
    }
    worst
}

fn within_f32_rounding<const N: usize, D: DynamicsBatch<N>>(name: &str, model: &D) {
    let modes = in_each_mode(|mode| {
        let w = worst(model, 40);
        eprintln!("{name} {mode:?}: error / bound, M τ nle q̈: {w:.3?}");
        for (what, w) in ["M", "τ", "C q̇ + G", "q̈"].iter().zip(w) {
            assert!(w <= 1.0, "{name} {mode:?} {what}: {w} of the bound");
        }
    });
    assert!(modes.contains(&Mode::Portable));
}

#[test]
fn generated_f32_batches_agree_with_f64_to_f32_rounding() {
    const { assert!(TwoLink::SIMD_F32 && Ur5::SIMD_F32 && Panda::SIMD_F32) };
    const { assert!(Pendulum::SIMD_F32 && CartPole::SIMD_F32 && TwoLinkLagrangian::SIMD_F32) };
    const { assert!(TwoLinkExplicit::SIMD_F32) };
    within_f32_rounding("two_link", &TwoLink::default());
    within_f32_rounding("ur5", &Ur5::default());
    within_f32_rounding("panda", &Panda::default());
    within_f32_rounding("pendulum", &Pendulum::default());
    within_f32_rounding("cart_pole", &CartPole::default());
    within_f32_rounding("two_link_lagrangian", &TwoLinkLagrangian::default());
    within_f32_rounding("two_link_explicit", &TwoLinkExplicit::default());
}

/// Models without `f32` SIMD batches (Panda7: `f64` batches only; Panda9: none) run the
/// provided loop: the `f64` single-state values.
#[test]
fn models_without_simd_take_the_f64_loop() {
    const { assert!(Panda7::SIMD && !Panda7::SIMD_F32 && !Panda9::SIMD_F32) };
    fn check<const N: usize>(model: &impl DynamicsBatch<N>) {
        let mut rng = Rng(3);
        let q: [Vector<N>; LANES_F32] = core::array::from_fn(|_| rng.vector(3.0));
        let m = model.mass_matrix_batch_f32(&q);
        for k in 0..LANES_F32 {
            assert_eq!(m[k], model.mass_matrix(&q[k]));
        }
    }
    check(&Panda7::default());
    check(&Panda9::default());
}

/// A lane whose mass matrix is not positive definite, or whose state is not finite,
/// fails alone; the others are solved.
#[test]
fn failing_f32_lanes_fail_alone() {
    // M₀₀ = 1.6 cos q₂ with these masses (robots/tests/batch.rs)
    let model = TwoLink {
        link1_mass: -6.64,
        link2_mass: 1.0,
    };
    let mut q = [Vector::<2>::new(0.3, 0.2); LANES_F32];
    q[1] = Vector::<2>::new(0.3, 3.0);
    q[2] = Vector::<2>::new(f64::NAN, 0.1);
    q[6] = Vector::<2>::new(-1.0, 2.5);
    let qd = [Vector::<2>::new(0.5, -0.5); LANES_F32];
    let mut tau = [Vector::<2>::new(1.0, 2.0); LANES_F32];
    tau[3][1] = f64::INFINITY;
    in_each_mode(|mode| {
        let out = model.forward_dynamics_batch_f32(&q, &qd, &tau);
        for k in [0, 4, 5, 7] {
            let single = model.forward_dynamics(&q[k], &qd[k], &tau[k]).unwrap();
            let got = out[k]
                .as_ref()
                .unwrap_or_else(|e| panic!("{mode:?} lane {k}: {e}"));
            assert!(
                (got - single).amax() <= 1e-4 * single.amax(),
                "{mode:?} lane {k}"
            );
        }
        for k in [1, 6] {
            assert!(
                matches!(out[k], Err(DynamicsError::NotPositiveDefinite { .. })),
                "{mode:?} lane {k}: {:?}",
                out[k]
            );
        }
        assert!(out[2].is_err() && out[3].is_err(), "{mode:?}: {out:?}");
    });
}

/// The `f32` slice methods over lengths that are and are not multiples of eight: each
/// entry is the batch's lane for that state.
#[test]
fn many_f32_covers_any_length() {
    let model = Ur5::default();
    let _guard = MODE_LOCK.lock().unwrap_or_else(|e| e.into_inner());
    let mut rng = Rng(11);
    for len in [0, 1, 7, 8, 9, 17] {
        let q: Vec<Vector<6>> = (0..len).map(|_| rng.vector(3.0)).collect();
        let qd: Vec<Vector<6>> = (0..len).map(|_| rng.vector(2.0)).collect();
        let qdd: Vec<Vector<6>> = (0..len).map(|_| rng.vector(2.0)).collect();
        let tau: Vec<Vector<6>> = (0..len)
            .map(|i| model.inverse_dynamics(&q[i], &qd[i], &qdd[i]))
            .collect();
        let mut m = vec![elgen_runtime::Matrix::<6>::from_element(f64::NAN); len];
        let mut t = vec![Vector::<6>::from_element(f64::NAN); len];
        let mut nle = vec![Vector::<6>::from_element(f64::NAN); len];
        let mut fd = vec![Ok(Vector::<6>::from_element(f64::NAN)); len];
        model.mass_matrix_many_f32(&q, &mut m);
        model.inverse_dynamics_many_f32(&q, &qd, &qdd, &mut t);
        model.nonlinear_effects_many_f32(&q, &qd, &mut nle);
        model.forward_dynamics_many_f32(&q, &qd, &tau, &mut fd);
        for i in 0..len {
            // the batch with state i in lane 0 (a lane's value does not depend on the
            // others)
            let one = |v: &Vec<Vector<6>>| [v[i]; LANES_F32];
            assert_eq!(
                m[i],
                model.mass_matrix_batch_f32(&one(&q))[0],
                "M, len {len}, {i}"
            );
            let b = model.inverse_dynamics_batch_f32(&one(&q), &one(&qd), &one(&qdd));
            assert_eq!(t[i], b[0], "τ, len {len}, {i}");
            let b = model.nonlinear_effects_batch_f32(&one(&q), &one(&qd));
            assert_eq!(nle[i], b[0], "C q̇ + G, len {len}, {i}");
            let b = model.forward_dynamics_batch_f32(&one(&q), &one(&qd), &one(&tau));
            assert_eq!(fd[i], b[0], "q̈, len {len}, {i}");
        }
    }
}
