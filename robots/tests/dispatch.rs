//! The two variants of dispatched generated functions (`elgen_runtime::isa`): the
//! portable code and the AVX2 + FMA code agree to rounding on every bundled robot's
//! regressor. Its own test binary: it switches the process-wide mode.

use elgen_robots::{Panda, Panda7, Panda9, TwoLink, Ur5};
use elgen_runtime::isa::{self, Mode};
use elgen_runtime::{Regressor, Vector};

mod common;
use common::Rng;

/// A fused multiply-add rounds once where the product and the sum round twice: each
/// differs from the exact value by at most half an ulp of the product per operation, so
/// an entry built from `k` such operations differs by about `k ε` of the largest
/// intermediate term. The regressors here chain at most a few hundred operations per
/// entry with terms bounded by the entries' scale times the joint speeds (≤ 3), so
/// `1e-12` (≈ 4 500 ε) of the scale bounds it.
const TOL: f64 = 1e-12;

/// Largest difference between the variants over random states, relative to the scale
/// of `Y`, and whether the fused variant ran.
fn compare<const N: usize, const P: usize, D: Regressor<N, P>>(model: &D) -> (f64, bool) {
    let mut rng = Rng(11);
    let mut worst: f64 = 0.0;
    let mut fused = false;
    for _ in 0..50 {
        let q = Vector::<N>::from_fn(|_, _| rng.uniform(-3.0, 3.0));
        let qd = Vector::<N>::from_fn(|_, _| rng.uniform(-3.0, 3.0));
        let qdd = Vector::<N>::from_fn(|_, _| rng.uniform(-3.0, 3.0));
        let mut yp = [[f64::NAN; P]; N];
        let mut yf = [[f64::NAN; P]; N];
        assert_eq!(isa::set_mode(Mode::Portable), Mode::Portable);
        model.regressor(&q, &qd, &qdd, &mut yp);
        fused = isa::set_mode(Mode::Fused) == Mode::Fused;
        model.regressor(&q, &qd, &qdd, &mut yf);
        let scale = yp.iter().flatten().fold(1.0f64, |m, x| m.max(x.abs()));
        for (a, b) in yp.iter().flatten().zip(yf.iter().flatten()) {
            assert!(a.is_finite() && b.is_finite());
            worst = worst.max((a - b).abs() / scale);
        }
    }
    (worst, fused)
}

#[test]
fn portable_and_fused_regressors_agree_to_rounding() {
    let results = [
        ("two_link", compare(&TwoLink::default())),
        ("ur5", compare(&Ur5::default())),
        ("panda", compare(&Panda::default())),
        ("panda9", compare(&Panda9::default())),
        ("panda7", compare(&Panda7::default())),
    ];
    for (name, (worst, fused)) in results {
        eprintln!(
            "{name}: fused variant {}, largest difference {worst:.2e} of the scale",
            if fused { "ran" } else { "not available" }
        );
        assert!(worst <= TOL, "{name}: {worst:e}");
        // where the CPU has AVX2 and FMA and the build does not target them, the fused
        // variant is what ran
        #[cfg(target_arch = "x86_64")]
        if std::is_x86_feature_detected!("avx2")
            && std::is_x86_feature_detected!("fma")
            && !cfg!(all(target_feature = "avx2", target_feature = "fma"))
        {
            assert!(fused, "{name}: the fused variant should run on this CPU");
        }
    }
}
