//! Unit-level checks of the controllers, the barrier terms and the filter.

use elgen_runtime::reference::two_link::{PrintedWall, TipWall, TwoLink};
use elgen_runtime::*;

fn paper_nftsm() -> Nftsm<TwoLink, 2> {
    Nftsm::new(TwoLink::paper_nominal(), NftsmGains::paper()).unwrap()
}

#[test]
fn gains_are_validated_with_typed_errors() {
    let mut g = NftsmGains::<2>::paper();
    g.gamma2[1] = 2.0;
    assert_eq!(
        Nftsm::new(TwoLink::paper_nominal(), g).unwrap_err(),
        GainError::Gamma2OutOfRange {
            index: 1,
            value: 2.0
        }
    );
    let mut g = NftsmGains::<2>::paper();
    g.gamma1[0] = 1.5;
    assert!(matches!(
        Nftsm::new(TwoLink::paper_nominal(), g),
        Err(GainError::Gamma1NotAboveGamma2 { index: 0, .. })
    ));
    let mut g = NftsmGains::<2>::paper();
    g.delta = 0.0;
    assert!(matches!(
        Nftsm::new(TwoLink::paper_nominal(), g),
        Err(GainError::NotPositive { name: "delta", .. })
    ));
    let mut g = NftsmGains::<2>::paper();
    g.lambda1[1] = f64::NAN;
    assert!(matches!(
        Nftsm::new(TwoLink::paper_nominal(), g),
        Err(GainError::NotFinite { .. })
    ));
    let mut g = NtsmGains::<2>::paper();
    g.alpha = 7.0;
    assert!(matches!(
        Ntsm::new(TwoLink::paper_nominal(), g),
        Err(GainError::ExponentRatioOutOfRange { .. })
    ));
    assert!(EcbfGains::second_order(600.0, 50.0).is_ok());
    // λ² + 10λ + 600 has complex roots: rejected (Lemma 2).
    assert_eq!(
        EcbfGains::second_order(600.0, 10.0),
        Err(GainError::EcbfRoots {
            k0: 600.0,
            k1: 10.0
        })
    );
    assert!(EcbfGains::second_order(-1.0, 50.0).is_err());
    assert!(EcbfGains::first_order(0.0).is_err());
}

#[test]
fn nftsm_is_finite_at_exact_zero_errors() {
    let c = paper_nftsm();
    let q = Vector::<2>::new(0.3, -0.2);
    let qd = Vector::<2>::new(0.1, 0.4);
    // ε1 = ε2 = 0 exactly, then each alone.
    for (rq, rqd) in [(q, qd), (q, Vector::zeros()), (Vector::zeros(), qd)] {
        let r = ReferenceSample {
            q: rq,
            qd: rqd,
            qdd: Vector::<2>::new(1.0, -1.0),
        };
        let out = c.step(&q, &qd, &r).unwrap();
        assert!(out.tau.iter().chain(out.s.iter()).all(|x| x.is_finite()));
        assert!(out.rho.is_finite() && out.rho > 0.0);
    }
    let r = ReferenceSample {
        q,
        qd,
        qdd: Vector::zeros(),
    };
    let out = c.step(&q, &qd, &r).unwrap();
    assert_eq!(out.s, Vector::<2>::zeros());
    // On the surface with zero errors, τ is the nominal inverse dynamics at q̈_d = 0.
    let id = TwoLink::paper_nominal().inverse_dynamics(&q, &qd, &Vector::zeros());
    assert!((out.tau - id).norm() < 1e-12);
}

#[test]
fn nftsm_matches_the_written_law() {
    // Direct transcription of eq. 17/23 with M0⁻¹ products, compared at a generic state.
    let c = paper_nftsm();
    let m = TwoLink::paper_nominal();
    let g = NftsmGains::<2>::paper();
    let (q, qd) = (Vector::<2>::new(0.7, -1.1), Vector::<2>::new(-0.4, 0.9));
    let r = ReferenceSample {
        q: Vector::<2>::new(0.2, 0.3),
        qd: Vector::<2>::new(0.5, -0.1),
        qdd: Vector::<2>::new(0.3, 0.2),
    };
    let (e1, e2) = (q - r.q, qd - r.qd);
    let sig = |x: f64, p: f64| x.abs().powf(p) * x.signum();
    let s = Vector::<2>::from_fn(|i, _| {
        e1[i] + g.lambda1[i] * sig(e1[i], g.gamma1[i]) + g.lambda2[i] * sig(e2[i], g.gamma2[i])
    });
    let m0 = m.mass_matrix(&q);
    let m0inv = m0.try_inverse().unwrap();
    let lmin = m0.symmetric_eigenvalues().min();
    let rho = (12.0 + 2.2 * q.norm() + 2.8 * qd.norm()) / lmin;
    assert!((m0inv.norm() - m0inv.norm()).abs() < 1e-15);
    let fe = -m0inv * m.nonlinear_effects(&q, &qd) - r.qdd;
    let eq = Vector::<2>::from_fn(|i, _| {
        1.0 / (g.lambda2[i] * g.gamma2[i])
            * (1.0 + g.lambda1[i] * g.gamma1[i] * e1[i].abs().powf(g.gamma1[i] - 1.0))
            * sig(e2[i], 2.0 - g.gamma2[i])
    });
    let tau = -m0 * (s * 2.0 + s * ((rho + 1.0) / (s.norm() + g.delta)) + fe + eq);
    let out = c.step(&q, &qd, &r).unwrap();
    assert!((out.s - s).norm() < 1e-12);
    assert!((out.rho - rho).abs() < 1e-10 * rho);
    assert!(
        (out.tau - tau).norm() < 1e-9 * tau.norm().max(1.0),
        "{} vs {}",
        out.tau,
        tau
    );
}

#[test]
fn ntsm_matches_the_written_law_and_is_finite_at_zero() {
    let m = TwoLink::paper_nominal();
    let c = Ntsm::new(m, NtsmGains::paper()).unwrap();
    let (q, qd) = (Vector::<2>::new(0.7, -1.1), Vector::<2>::new(-0.4, 0.9));
    let r = ReferenceSample {
        q: Vector::<2>::new(0.2, 0.3),
        qd: Vector::<2>::new(0.5, -0.1),
        qdd: Vector::<2>::new(0.3, 0.2),
    };
    let (e1, e2) = (q - r.q, qd - r.qd);
    let sig = |x: f64, p: f64| x.abs().powf(p) * x.signum();
    let ca = [0.3, 0.4];
    let s = Vector::<2>::from_fn(|i, _| e1[i] + ca[i] * sig(e2[i], 5.0 / 3.0));
    let gain = 12.0 + 2.2 * q.norm() + 2.8 * qd.norm_squared();
    let m0 = m.mass_matrix(&q);
    let fe = -m0.try_inverse().unwrap() * m.nonlinear_effects(&q, &qd) - r.qdd;
    let w = Vector::<2>::from_fn(|i, _| {
        0.6 / ca[i] * sig(e2[i], 2.0 - 5.0 / 3.0)
            + gain * (s[i] / 3.5e-3).clamp(-1.0, 1.0)
            + 2.5 * s[i]
    });
    let tau = -m0 * (fe + w);
    let out = c.step(&q, &qd, &r).unwrap();
    assert!((out.s - s).norm() < 1e-12);
    assert!((out.tau - tau).norm() < 1e-9 * tau.norm());
    let out = c
        .step(
            &q,
            &qd,
            &ReferenceSample {
                q,
                qd,
                qdd: Vector::zeros(),
            },
        )
        .unwrap();
    assert!(out.tau.iter().all(|x| x.is_finite()));
}

#[test]
fn min_eigenvalue_paths_agree() {
    let m = TwoLink::paper_true().mass_matrix(&Vector::<2>::new(0.3, 1.2));
    let a = control::min_eigenvalue_spd(&m);
    let b = m.symmetric_eigenvalues().min();
    assert!((a - b).abs() < 1e-12);
    let m3 = Matrix::<3>::new(4.0, 1.0, 0.5, 1.0, 3.0, 0.2, 0.5, 0.2, 2.0);
    let e = control::jacobi_eigenvalues(&m3);
    let r = m3.symmetric_eigenvalues();
    assert!((e.min() - r.min()).abs() < 1e-12 && (e.max() - r.max()).abs() < 1e-12);
}

/// Central differences of h and ∇h reproduce the barrier's gradient and curvature term.
fn check_barrier<B: Barrier<2>>(b: &B) {
    let (q, qd) = (Vector::<2>::new(0.4, -0.7), Vector::<2>::new(0.9, -0.3));
    let BarrierTerms::Position {
        h,
        gradient,
        curvature,
    } = b.terms(&q, &qd)
    else {
        panic!()
    };
    let eps = 1e-6;
    for i in 0..2 {
        let mut dq = Vector::<2>::zeros();
        dq[i] = eps;
        let fd = (b.value(&(q + dq), &qd) - b.value(&(q - dq), &qd)) / (2.0 * eps);
        assert!((fd - gradient[i]).abs() < 1e-7, "{}", b.name());
    }
    // q̇ᵀ∇²h q̇ = d²/dt² h(q + t q̇) at t = 0.
    let e = 1e-4;
    let fd = (b.value(&(q + qd * e), &qd) - 2.0 * h + b.value(&(q - qd * e), &qd)) / (e * e);
    assert!(
        (fd - curvature).abs() < 1e-5,
        "{}: {fd} vs {curvature}",
        b.name()
    );
}

#[test]
fn barrier_terms_match_finite_differences() {
    check_barrier(&scenarios::paper_joint_box());
    check_barrier(&PrintedWall::paper());
    check_barrier(&TipWall::paper());
}

#[test]
fn two_link_model_is_consistent() {
    let m = TwoLink::paper_true();
    let (q, qd) = (Vector::<2>::new(0.4, -0.7), Vector::<2>::new(0.9, -0.3));
    // G = ∂V/∂q.
    for i in 0..2 {
        let mut dq = Vector::<2>::zeros();
        dq[i] = 1e-6;
        let fd = (m.potential_energy(&(q + dq)) - m.potential_energy(&(q - dq))) / 2e-6;
        assert!((fd - m.gravity(&q)[i]).abs() < 1e-6);
    }
    // Ṁ − 2C skew-symmetric, with Ṁ by finite differences along q̇.
    let e = 1e-6;
    let mdot = (m.mass_matrix(&(q + qd * e)) - m.mass_matrix(&(q - qd * e))) / (2.0 * e);
    let n = mdot - m.coriolis_matrix(&q, &qd) * 2.0;
    assert!((n + n.transpose()).norm() < 1e-6);
    let t = m.terms(&q, &qd);
    assert!((t.coriolis_times_qd - m.coriolis_matrix(&q, &qd) * qd).norm() < 1e-12);
    // Tip frame agrees with the closed form.
    let tip = m.frame_pose(3, &q).unwrap().translation.vector;
    let (x, z) = m.tip(&q);
    assert!((tip.x - x).abs() < 1e-12 && (tip.z - z).abs() < 1e-12 && tip.y.abs() < 1e-12);
}
