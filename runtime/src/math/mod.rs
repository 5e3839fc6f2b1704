//! Elementary functions used by generated code (sine and cosine, also four or two at
//! once in SIMD lanes, [`sin_cos`] and friends; fused multiply-add) and the runtime's
//! small dense eigenvalue routines (the smallest eigenvalue of a mass matrix, for
//! `‖M0⁻¹‖₂`, [`min_eigenvalue_certified`] and friends).

mod eigen;
mod sin_cos;

pub use eigen::{
    cholesky_certificate_margin, cholesky_solve, jacobi_eigenvalues, min_eigenvalue_certified,
    min_eigenvalue_lower_bound, min_eigenvalue_spd, MinEigenWarmStart,
    MIN_EIG_MAX_INVERSE_ITERATIONS, MIN_EIG_RTOL,
};
pub(crate) use eigen::{cholesky_factor, cholesky_solve_factor};
#[cfg(target_arch = "x86_64")]
pub(crate) use sin_cos::avx2;
pub use sin_cos::{
    sin_cos, sin_cos2, sin_cos2_with, sin_cos4, sin_cos4_with, sin_cos_lanes, sin_cos_lanes_with,
    sin_cos_with, SIN_COS4_LIMIT,
};
pub(crate) use sin_cos::{sin_cos4_n, SinCos4};

/// `a·b + c`: one fused multiply-add (a single rounding) when the build targets a CPU
/// with FMA (`-C target-cpu=native` on such a machine, or `-C target-feature=+fma`),
/// otherwise the product and the sum (two roundings), the same as `a * b + c`. Generated
/// code calls it for every product that is used once, by a sum.
///
/// ```
/// assert_eq!(elgen_runtime::math::fma(2.0, 3.0, 1.0), 7.0);
/// ```
#[inline(always)]
pub fn fma(a: f64, b: f64, c: f64) -> f64 {
    #[cfg(target_feature = "fma")]
    {
        a.mul_add(b, c)
    }
    #[cfg(not(target_feature = "fma"))]
    {
        a * b + c
    }
}

/// True when every entry of `v` is finite, as `v.iter().all(|x| x.is_finite())` but over
/// the slice without an exit per entry (a reduction LLVM vectorizes; nalgebra's matrix
/// iterator costs several times more per entry).
#[inline]
pub(crate) fn all_finite_slice(v: &[f64]) -> bool {
    !v.iter().fold(false, |bad, x| bad | !x.is_finite())
}
