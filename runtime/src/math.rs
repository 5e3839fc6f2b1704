//! Elementary functions used by generated code (sine and cosine, also four or two at
//! once in SIMD lanes; fused multiply-add) and the runtime's small dense eigenvalue
//! routines (the smallest eigenvalue of a mass matrix, for `‖M0⁻¹‖₂`).

use crate::batch::{Splats, LANES};
use crate::dynamics::{Matrix, Vector};
use crate::isa::{Arith, Portable};

/// `(sin x, cos x)` with one shared argument reduction (musl's `sincos`, through the
/// `libm` crate): correctly rounded to within 1 ulp, and about 1.5× faster than
/// `f64::sin_cos`, which evaluates the two functions separately. The lanes of
/// [`sin_cos_lanes`] fall back to it beyond [`SIN_COS4_LIMIT`]; the rolled form calls it
/// per joint.
///
/// ```
/// let (s, c) = elgen_runtime::math::sin_cos(0.5);
/// assert!((s - 0.5f64.sin()).abs() <= f64::EPSILON && (c - 0.5f64.cos()).abs() <= f64::EPSILON);
/// ```
#[inline]
pub fn sin_cos(x: f64) -> (f64, f64) {
    libm::sincos(x)
}

/// Largest |x| that [`sin_cos_lanes`] reduces in its lanes; beyond it (and for non-finite
/// lanes) it falls back to [`sin_cos`]. The vector reduction is tested to 1 ulp absolute up
/// to 10⁷; no joint angle comes near.
pub const SIN_COS4_LIMIT: f64 = 1e6;

/// Sines and cosines of four angles at once, in SIMD lanes: [`sin_cos_lanes`] (a
/// three-part Cody–Waite reduction by π/2 and minimax polynomials, within one ulp,
/// absolute, of `f64::sin`/`f64::cos`), which LLVM vectorizes with the build's registers.
///
/// Generated dynamics call it (through [`sin_cos4_with`]) for groups of three or four
/// joint angles (four angles: 27 ns against 44 ns for four [`sin_cos`] with
/// `target-cpu=native`; with default flags the generated functions 3–32 % faster than
/// with [`sin_cos`] calls, docs/performance.md).
///
/// ```
/// let ([s0, s1, s2, s3], [c0, c1, c2, c3]) = elgen_runtime::math::sin_cos4([0.5, -2.0, 3.0, 1e300]);
/// for (x, s, c) in [(0.5f64, s0, c0), (-2.0, s1, c1), (3.0, s2, c2), (1e300, s3, c3)] {
///     assert!((s - x.sin()).abs() <= f64::EPSILON && (c - x.cos()).abs() <= f64::EPSILON);
/// }
/// ```
#[inline(always)]
pub fn sin_cos4(x: [f64; 4]) -> ([f64; 4], [f64; 4]) {
    sin_cos4_with::<Portable>(x)
}

/// One [`sin_cos`] call per angle: the fallback of the lanes for arguments they do not
/// reduce (out of line: never taken for joint angles).
#[cold]
#[inline(never)]
fn sin_cos_each<const N: usize>(x: [f64; N]) -> ([f64; N], [f64; N]) {
    let (mut s, mut c) = ([0.0; N], [0.0; N]);
    for i in 0..N {
        (s[i], c[i]) = sin_cos(x[i]);
    }
    (s, c)
}

/// [`sin_cos4`] for two angles.
///
/// ```
/// let ([s0, s1], [c0, c1]) = elgen_runtime::math::sin_cos2([0.5, f64::NAN]);
/// assert!((s0 - 0.5f64.sin()).abs() <= f64::EPSILON && (c0 - 0.5f64.cos()).abs() <= f64::EPSILON);
/// assert!(s1.is_nan() && c1.is_nan());
/// ```
#[inline(always)]
pub fn sin_cos2(x: [f64; 2]) -> ([f64; 2], [f64; 2]) {
    sin_cos2_with::<Portable>(x)
}

/// [`sin_cos4`] computed with the arithmetic `A` of a generated function
/// ([`crate::isa`]): [`sin_cos_lanes_with`], so with [`Portable`] exactly [`sin_cos4`],
/// with [`crate::isa::Fused`] one rounding per step of the reduction and the polynomials
/// (the same one-ulp bound, tested), which the AVX2 + FMA variant of a generated function
/// runs as FMA instructions. Every sine and cosine of a generated straight-line function
/// is this one polynomial — groups of four or two, a lone angle ([`sin_cos_with`]), the
/// lanes of a batched function — so a batched function's lane agrees with the
/// single-state call bit for bit (measured: not calling `libm` for a lone angle made the
/// UR5's `C` faster in the fused variant, and the batched functions faster in every
/// build, docs/performance.md).
///
/// ```
/// use elgen_runtime::isa::Portable;
/// let x = [0.5, -2.0, 3.0, 1e300];
/// assert_eq!(elgen_runtime::math::sin_cos4_with::<Portable>(x), elgen_runtime::math::sin_cos4(x));
/// ```
#[inline(always)]
pub fn sin_cos4_with<A: Arith>(x: [f64; 4]) -> ([f64; 4], [f64; 4]) {
    #[cfg(all(
        target_arch = "x86_64",
        target_feature = "avx2",
        target_feature = "fma"
    ))]
    {
        use safe_arch::m256d;
        let (s, c) = avx2::sin_cos4(m256d::from_array(x));
        (s.to_array(), c.to_array())
    }
    #[cfg(not(all(
        target_arch = "x86_64",
        target_feature = "avx2",
        target_feature = "fma"
    )))]
    {
        sin_cos_lanes_with::<A, 4>(x)
    }
}

/// [`sin_cos4_with`] for one angle: the polynomial in one lane, inlined (a call of
/// `libm`, compiled for the x86-64 baseline, costs the AVX2 + FMA variant twice what it
/// costs a build for the CPU, and the values live across it are spilled).
#[inline(always)]
pub fn sin_cos_with<A: Arith>(x: f64) -> (f64, f64) {
    let ([s], [c]) = sin_cos_lanes_with::<A, 1>([x]);
    (s, c)
}

/// [`sin_cos4_with`] for two angles (in a build for AVX2 and FMA the four lanes with each
/// angle twice).
#[inline(always)]
pub fn sin_cos2_with<A: Arith>(x: [f64; 2]) -> ([f64; 2], [f64; 2]) {
    #[cfg(all(
        target_arch = "x86_64",
        target_feature = "avx2",
        target_feature = "fma"
    ))]
    {
        let ([s0, s1, _, _], [c0, c1, _, _]) = sin_cos4_with::<A>([x[0], x[1], x[0], x[1]]);
        ([s0, s1], [c0, c1])
    }
    #[cfg(not(all(
        target_arch = "x86_64",
        target_feature = "avx2",
        target_feature = "fma"
    )))]
    {
        sin_cos_lanes_with::<A, 2>(x)
    }
}

// positions in `SIN_COS_CONSTANTS`
const I_TWO_OVER_PI: usize = 0;
const I_MAGIC: usize = 1;
const I_DP1: usize = 2;
const I_DP2: usize = 3;
const I_DP3: usize = 4;
const I_HALF: usize = 5;
const I_ONE: usize = 6;
/// The sine's polynomial, six coefficients from here.
const I_SIN: usize = 7;
/// The cosine's polynomial, six coefficients from here.
const I_COS: usize = 13;
const SIGN: u64 = 1 << 63;

/// The constants of the sine and cosine lanes, at the `I_` positions: 2/π; 1.5 · 2⁵²
/// (`x + 1.5 · 2⁵²` rounds x to an integer); the three parts of π/2; −½ and 1; the sine's and
/// the cosine's coefficients; with the digits they are published with (Cephes, via Agner
/// Fog's vector class library), which round to the same `f64`s as their shortest forms.
#[allow(clippy::excessive_precision)]
const SIN_COS_CONSTANTS: [f64; 19] = [
    core::f64::consts::FRAC_2_PI,
    6755399441055744.0,
    7.853981554508209228515625E-1 * 2.0,
    7.94662735614792836714E-9 * 2.0,
    3.06161699786838294307E-17 * 2.0,
    -0.5,
    1.0,
    -1.66666666666666307295E-1,
    8.33333333332211858878E-3,
    -1.98412698295895385996E-4,
    2.75573136213857245213E-6,
    -2.50507477628578072866E-8,
    1.58962301576546568060E-10,
    4.16666666666665929218E-2,
    -1.38888888888730564116E-3,
    2.48015872888517045348E-5,
    -2.75573141792967388112E-7,
    2.08757008419747316778E-9,
    -1.13585365213876817300E-11,
];

/// [`SIN_COS_CONSTANTS`] splat over four lanes, for lanes in AVX registers: read through
/// [`Splats::opaque`] (or `black_box`), LLVM takes each as the memory operand of its
/// instruction instead of broadcasting it into a register first (AVX2 has no broadcast
/// operands). SSE2 lanes take the constants themselves: a static of this crate is opaque
/// to the generated code's crate anyway, and its loads, not known to be aligned, cannot
/// be SSE2 memory operands (the UR5's `G` in a default build 37 → 48 ns with the table).
static SIN_COS_TABLE: Splats<19> = Splats::new(SIN_COS_CONSTANTS);

/// Sines and cosines in `N` lanes, in plain `f64`/`u64` arithmetic per lane that LLVM
/// vectorizes (the algorithm of Cephes' `sin`/`cos` after Agner Fog's vector class
/// library, without its vector integer conversions): `x·2/π` is rounded by adding 1.5·2⁵²,
/// whose low mantissa bits are then the quadrant; the swap of sine and cosine and the
/// signs are bit masks, so there is no branch but the range check. Within one ulp
/// (absolute) of `f64::sin`/`f64::cos`; a group with a lane of |x| ≥ [`SIN_COS4_LIMIT`]
/// or not finite goes to [`sin_cos`] lane by lane.
///
/// ```
/// let ([s0, s1, s2], [c0, c1, c2]) = elgen_runtime::math::sin_cos_lanes([0.5, -2.0, 7e6]);
/// for (x, s, c) in [(0.5f64, s0, c0), (-2.0, s1, c1), (7e6, s2, c2)] {
///     assert!((s - x.sin()).abs() <= f64::EPSILON && (c - x.cos()).abs() <= f64::EPSILON);
/// }
/// ```
#[inline(always)]
pub fn sin_cos_lanes<const N: usize>(x: [f64; N]) -> ([f64; N], [f64; N]) {
    sin_cos_lanes_with::<Portable, N>(x)
}

/// [`sin_cos_lanes`] with the products-plus-sums of its reduction and polynomials as
/// `A::fma` ([`crate::isa::Arith`]): [`Portable`] gives [`sin_cos_lanes`],
/// [`crate::isa::Fused`] one rounding per step.
#[allow(clippy::excessive_precision)]
#[inline(always)]
pub fn sin_cos_lanes_with<A: Arith, const N: usize>(x: [f64; N]) -> ([f64; N], [f64; N]) {
    let fma = A::fma;
    if !x.iter().fold(true, |ok, v| ok & (v.abs() < SIN_COS4_LIMIT)) {
        return sin_cos_each(x);
    }
    // the table where the lanes are AVX registers: a build for AVX, or the fused variant,
    // which LLVM vectorizes in AVX registers inside a default build's AVX2 + FMA function
    let table =
        (A::FUSED || cfg!(target_feature = "avx")).then(|| core::hint::black_box(&SIN_COS_TABLE));
    let (mut s, mut c) = ([0.0; N], [0.0; N]);
    for i in 0..N {
        let k = |j: usize| match table {
            Some(t) => t.lanes(j)[i % LANES],
            None => SIN_COS_CONSTANTS[j],
        };
        let xa = x[i].abs();
        let ym = fma(xa, k(I_TWO_OVER_PI), k(I_MAGIC));
        let q = ym.to_bits();
        let y = ym - k(I_MAGIC);
        let r = fma(-y, k(I_DP3), fma(-y, k(I_DP2), fma(-y, k(I_DP1), xa)));
        let r2 = r * r;
        let horner = |at: usize| {
            let mut acc = k(at + 5);
            for m in (0..5).rev() {
                acc = fma(acc, r2, k(at + m));
            }
            acc
        };
        let ps = fma(r * r2, horner(I_SIN), r);
        let pc = fma(r2 * r2, horner(I_COS), fma(k(I_HALF), r2, k(I_ONE)));
        let swap = 0u64.wrapping_sub(q & 1);
        let (psb, pcb) = (ps.to_bits(), pc.to_bits());
        let sin1 = (pcb & swap) | (psb & !swap);
        let cos1 = (psb & swap) | (pcb & !swap);
        let sign_sin = ((q << 62) ^ x[i].to_bits()) & SIGN;
        let sign_cos = ((q.wrapping_add(1) & 2) << 62) & SIGN;
        s[i] = f64::from_bits(sin1 ^ sign_sin);
        c[i] = f64::from_bits(cos1 ^ sign_cos);
    }
    // the fused variant runs in a default build's AVX2 + FMA function, where this plain
    // code is what LLVM vectorizes: where a generated function uses only some of the
    // results, it split the lanes into a pair and single ones; results that must be in
    // memory are used whole (the Panda's `M` and `τ` 7–13 % faster, the UR5's `M` 4 %
    // slower, docs/performance.md)
    if A::FUSED && N > 1 {
        return core::hint::black_box((s, c));
    }
    (s, c)
}

/// [`sin_cos_lanes_with`] in four lanes of an AVX2 register, written with the vector
/// operations themselves, for builds that target AVX2 and FMA (where both arithmetics
/// are the FMA instruction): the same IEEE operations in the same order, so the same bits
/// as the plain lanes. The plain lanes are not enough there: where a generated function
/// leaves some of the sines or cosines of a group unused, LLVM's vectorizer splits the
/// group into a pair and single lanes (the Panda's `M` 7 % slower than with four lanes).
/// The quadrant's bits, moved into the sign bit by a shift, drive the blends and the
/// signs.
#[cfg(all(
    target_arch = "x86_64",
    target_feature = "avx2",
    target_feature = "fma"
))]
pub(crate) mod avx2 {
    use super::*;
    use safe_arch::*;

    /// Sines and cosines of the four lanes of `v`.
    #[inline(always)]
    pub(crate) fn sin_cos4(v: m256d) -> (m256d, m256d) {
        let ([s], [c]) = sin_cos4_n([v]);
        (s, c)
    }

    /// [`sin_cos4`] of `K` registers: one range check and one read of the constants'
    /// address for all (a register with a lane out of range falls back on its own, as a
    /// call of [`sin_cos4`] would).
    #[inline(always)]
    pub(crate) fn sin_cos4_n<const K: usize>(v: [m256d; K]) -> ([m256d; K], [m256d; K]) {
        let sign = set_splat_m256d(-0.0);
        let limit = set_splat_m256d(SIN_COS4_LIMIT);
        // `!(|x| < LIMIT)` also catches NaN
        let in_range = |x: m256d| {
            let xa = bitandnot_m256d(sign, x);
            move_mask_m256d(cmp_op_mask_m256d::<{ cmp_op!(LessThanOrdered) }>(xa, limit)) == 0b1111
        };
        if !v.iter().fold(true, |ok, &x| ok & in_range(x)) {
            return fallback(v);
        }
        let t = SIN_COS_TABLE.opaque();
        let k = |j: usize| load_unaligned_m256d(t.lanes(j));
        let (mut s, mut c) = ([sign; K], [sign; K]);
        for i in 0..K {
            let xa = bitandnot_m256d(sign, v[i]);
            let ym = fused_mul_add_m256d(xa, k(I_TWO_OVER_PI), k(I_MAGIC));
            let y = sub_m256d(ym, k(I_MAGIC));
            let r = fused_mul_neg_add_m256d(y, k(I_DP1), xa);
            let r = fused_mul_neg_add_m256d(y, k(I_DP2), r);
            let r = fused_mul_neg_add_m256d(y, k(I_DP3), r);
            let r2 = mul_m256d(r, r);
            let horner = |at: usize| {
                let mut acc = k(at + 5);
                for m in (0..5).rev() {
                    acc = fused_mul_add_m256d(acc, r2, k(at + m));
                }
                acc
            };
            let ps = fused_mul_add_m256d(mul_m256d(r, r2), horner(I_SIN), r);
            let pc = fused_mul_add_m256d(
                mul_m256d(r2, r2),
                horner(I_COS),
                fused_mul_add_m256d(k(I_HALF), r2, k(I_ONE)),
            );
            let q = cast_to_m256i_from_m256d(ym);
            let bits = |i: m256i| cast_to_m256d_from_m256i(i);
            // the quadrant's bit 0 in the sign bit: sine and cosine swapped
            let odd = bits(shl_imm_u64_m256i::<63>(q));
            let (sin1, cos1) = (
                blend_varying_m256d(ps, pc, odd),
                blend_varying_m256d(pc, ps, odd),
            );
            // bit 1 of the quadrant (of the quadrant + 1 for the cosine) in the sign bit
            let sign_sin = bitand_m256d(bitxor_m256d(bits(shl_imm_u64_m256i::<62>(q)), v[i]), sign);
            let q1 = add_i64_m256i(q, set_splat_i64_m256i(1));
            let sign_cos = bitand_m256d(bits(shl_imm_u64_m256i::<62>(q1)), sign);
            s[i] = bitxor_m256d(sin1, sign_sin);
            c[i] = bitxor_m256d(cos1, sign_cos);
        }
        (s, c)
    }

    /// [`sin_cos4_n`] where some lane is out of range: register by register, the
    /// polynomial, or [`sin_cos`](super::sin_cos) per lane for a register with a lane out of range.
    #[cold]
    #[inline(never)]
    fn fallback<const K: usize>(v: [m256d; K]) -> ([m256d; K], [m256d; K]) {
        let (mut s, mut c) = ([m256d::default(); K], [m256d::default(); K]);
        for i in 0..K {
            let x = v[i].to_array();
            (s[i], c[i]) = if x.iter().all(|a| a.abs() < SIN_COS4_LIMIT) {
                let ([si], [ci]) = sin_cos4_n([v[i]]);
                (si, ci)
            } else {
                let (si, ci) = sin_cos_each(x);
                (m256d::from_array(si), m256d::from_array(ci))
            };
        }
        (s, c)
    }
}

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

/// The previous tick's estimate of the eigenvector of `λ_min(M0)`, the warm start of
/// [`min_eigenvalue_certified`]. [`Default`] (zero) means "none": the routine then starts
/// from a fixed vector.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MinEigenWarmStart<const N: usize> {
    v: Vector<N>,
    steps: usize,
    fallbacks: usize,
}

impl<const N: usize> Default for MinEigenWarmStart<N> {
    fn default() -> Self {
        Self {
            v: Vector::zeros(),
            steps: 0,
            fallbacks: 0,
        }
    }
}

impl<const N: usize> MinEigenWarmStart<N> {
    /// The stored unit vector (zero before the first call).
    pub fn vector(&self) -> &Vector<N> {
        &self.v
    }

    /// Inverse iterations of the last call.
    pub fn last_steps(&self) -> usize {
        self.steps
    }

    /// Calls so far that ended in the Newton fallback (no certificate from the inverse
    /// iteration).
    pub fn fallbacks(&self) -> usize {
        self.fallbacks
    }
}

/// Inverse iterations [`min_eigenvalue_certified`] runs before it falls back to
/// [`min_eigenvalue_lower_bound`].
pub const MIN_EIG_MAX_INVERSE_ITERATIONS: usize = 16;

/// The rounding margin `δ = 2 (N + 2) ε tr(M)` of a Cholesky certificate: when the
/// factorization of `M − σI` (diagonal shifted first, as `cholesky_shifted` does)
/// completes in floating point, `λ_min(M) ≥ σ − δ`. Higham, *Accuracy and Stability of
/// Numerical Algorithms*, Thm. 10.3: the computed factor satisfies
/// `RᵀR = fl(M − σI) + ΔA` with `|ΔA| ≤ γ_{N+1} |Rᵀ||R|`, so
/// `‖ΔA‖₂ ≤ γ_{N+1} ‖R‖²_F = γ_{N+1} tr(RᵀR) ≤ γ_{N+1} tr(M) / (1 − γ_{N+1})`, and
/// forming the shifted diagonal adds at most `ε max|m_jj − σ| ≤ ε tr(M)`; together less
/// than `(N + 2) ε tr(M)` for `N ε ≪ 1`, doubled to cover the rounding of `δ`, `tr` and
/// the final subtraction.
pub fn cholesky_certificate_margin<const N: usize>(m: &Matrix<N>) -> f64 {
    let tr: f64 = (0..N).map(|i| m[(i, i)].abs()).sum();
    2.0 * (N as f64 + 2.0) * f64::EPSILON * tr
}

/// A certified lower bound on `λ_min(M)` for a symmetric positive definite `M`, given the
/// lower triangle of its Cholesky factor `L` (only that triangle is read), by inverse
/// iteration warm-started from `warm` (updated to the new eigenvector estimate).
///
/// Each step solves `M y = x` with `L` (two triangular solves, `N²` multiplications), sets
/// `x = y/‖y‖` and `θ = xᵀ_old y / yᵀy`, the Rayleigh quotient of `M` at `y` (no product
/// with `M`: `M y = x_old`). `θ ≥ λ_min` and `θ → λ_min` linearly with ratio
/// `(λ_1/λ_2)²`. Once `θ` changes by at most `MIN_EIG_RTOL θ` between steps the
/// candidate `σ = θ (1 − MIN_EIG_RTOL)` is **certified** by a Cholesky factorization of
/// `M − σI`: if it completes, `λ_min ≥ σ − δ` with the rounding margin
/// `δ =` [`cholesky_certificate_margin`], and `σ − δ` is returned; otherwise the
/// iteration goes on. Whatever the iterates (a warm start far off, a cluster or a double
/// smallest eigenvalue, rounding), the returned value is a lower bound: after
/// [`MIN_EIG_MAX_INVERSE_ITERATIONS`] steps without a certificate, or for a non-finite
/// iterate, the routine returns [`min_eigenvalue_lower_bound`] `− δ` (Newton from below,
/// certified by the same Cholesky argument).
///
/// Accuracy: `λ_min (1 − MIN_EIG_RTOL) − 2δ ≤ x ≤ λ_min` (the lower side: `θ` is a
/// Rayleigh quotient of a solve with backward error below `δ`; the fallback has the same
/// bound). On the Panda (`λ_2/λ_1 ≈ 5`) at 1 kHz: 2–4 steps and one factorization from
/// the previous tick's vector, against 4–6 Newton steps of one factorization and one
/// triangular inverse each.
pub fn min_eigenvalue_certified<const N: usize>(
    m: &Matrix<N>,
    l: &Matrix<N>,
    warm: &mut MinEigenWarmStart<N>,
) -> f64 {
    let delta = cholesky_certificate_margin(m);
    let mut x = warm.v;
    let xn = x.norm();
    if xn > 0.0 && xn.is_finite() {
        x /= xn;
    } else {
        // cold start: a fixed vector with a component along every axis
        x = Vector::from_fn(|i, _| 1.0 + i as f64 / N as f64);
        x /= x.norm();
    }
    let mut inv_diag = [0.0f64; N];
    for i in 0..N {
        inv_diag[i] = 1.0 / l[(i, i)];
    }
    let mut theta_prev = f64::INFINITY;
    for step in 1..=MIN_EIG_MAX_INVERSE_ITERATIONS {
        warm.steps = step;
        let y = cholesky_solve_lower(l, &inv_diag, &x);
        let yy = y.norm_squared();
        let theta = x.dot(&y) / yy;
        if !(theta > 0.0 && theta.is_finite() && yy.is_finite()) {
            break;
        }
        x = y / yy.sqrt();
        if (theta_prev - theta).abs() <= MIN_EIG_RTOL * theta {
            let sigma = theta * (1.0 - MIN_EIG_RTOL);
            if cholesky_shifted_exists(m, sigma) {
                warm.v = x;
                return sigma - delta;
            }
        }
        theta_prev = theta;
    }
    warm.v = if x.iter().all(|v| v.is_finite()) {
        x
    } else {
        Vector::zeros()
    };
    warm.fallbacks += 1;
    min_eigenvalue_lower_bound(m, l) - delta
}

/// `M⁻¹ x = L⁻ᵀ L⁻¹ x` for the lower triangle of `l` with the reciprocals of its diagonal.
#[inline]
fn cholesky_solve_lower<const N: usize>(
    l: &Matrix<N>,
    inv_diag: &[f64; N],
    x: &Vector<N>,
) -> Vector<N> {
    let mut z = *x;
    for i in 0..N {
        let mut s = z[i];
        for k in 0..i {
            s -= l[(i, k)] * z[k];
        }
        z[i] = s * inv_diag[i];
    }
    for i in (0..N).rev() {
        let mut s = z[i];
        for k in i + 1..N {
            s -= l[(k, i)] * z[k];
        }
        z[i] = s * inv_diag[i];
    }
    z
}

/// Relative accuracy of [`min_eigenvalue_lower_bound`]: it stops once `λ_min` is known to
/// lie in `[x, x (1 + MIN_EIG_RTOL)]`.
pub const MIN_EIG_RTOL: f64 = 1e-10;

/// A certified lower bound `x ≤ λ_min(M)` within [`MIN_EIG_RTOL`] relative, for a
/// symmetric positive definite `M` given the lower triangle of its Cholesky factor (only
/// the lower triangle of `l` is read).
///
/// Newton's method on `p(λ) = det(M − λI)` from `λ = 0`: the step is
/// `−p/p' = 1 / tr((M − λI)⁻¹) = 1 / ‖L_λ⁻¹‖²_F` with `L_λ` the Cholesky factor of
/// `M − λI`. For a polynomial with only real roots, Newton started left of the smallest
/// root increases monotonically towards it and never passes it
/// (`Σ_i 1/(λ_i − x) ≥ 1/(λ_1 − x)`, so the step is at most `λ_1 − x`), and, since
/// `Σ_i 1/(λ_i − x) ≤ N/(λ_1 − x)`, `λ_1 − x ≤ N · step`: the iteration stops when
/// `N · step ≤ MIN_EIG_RTOL · x`. Each iterate is accepted only if `M − xI` has a
/// Cholesky factor (positive definite, so `x < λ_1` up to rounding of order
/// `ε‖M‖`); the next step needs that factor anyway. Convergence is quadratic for a
/// simple smallest eigenvalue (4–6 steps on the Panda, whose smallest eigenvalue is
/// 5× below the next), linear with ratio `1 − 1/k` for a cluster of `k` (then at most
/// 60 steps, still a lower bound). Cost per step: one `N × N` Cholesky and one
/// triangular inverse, `N³/3` multiplications.
pub fn min_eigenvalue_lower_bound<const N: usize>(m: &Matrix<N>, l: &Matrix<N>) -> f64 {
    let mut x = 0.0f64;
    let mut l = *l;
    for _ in 0..60 {
        let t = inverse_frobenius_sq(&l);
        if !(t > 0.0 && t.is_finite()) {
            break;
        }
        let mut step = 1.0 / t;
        // In exact arithmetic `x + step ≤ λ_1`; near convergence the computed trace of
        // the nearly singular `(M − xI)⁻¹` can be off by rounding, so a refused step is
        // halved (the bound `λ_1 − x ≤ N · step` still holds for the full step).
        let full = step;
        let mut accepted = false;
        for _ in 0..4 {
            if let Some(lc) = cholesky_shifted(m, x + step) {
                x += step;
                l = lc;
                accepted = true;
                break;
            }
            step *= 0.5;
        }
        if !accepted || N as f64 * full <= MIN_EIG_RTOL * x {
            break;
        }
    }
    x
}

/// `‖L⁻¹‖²_F` for a lower-triangular `L` with positive diagonal (column by column of
/// `L⁻¹` by forward substitution).
fn inverse_frobenius_sq<const N: usize>(l: &Matrix<N>) -> f64 {
    let mut sum = 0.0;
    let mut col = [0.0f64; N];
    for j in 0..N {
        // L y = e_j: y_i = 0 for i < j.
        for i in j..N {
            let mut s = if i == j { 1.0 } else { 0.0 };
            for k in j..i {
                s -= l[(i, k)] * col[k];
            }
            col[i] = s / l[(i, i)];
            sum += col[i] * col[i];
        }
    }
    sum
}

/// `M⁻¹ b` for a symmetric positive definite `M`: the Cholesky factorization `M = L Lᵀ`
/// in place (the lower triangle of `m` is read and overwritten by `L`), then the two
/// triangular solves. `None` when a pivot is not positive (or is NaN).
///
/// The loop form of what generated `forward_dynamics` unrolls for small systems, with the
/// same operations in the same order (`l_jj = √(m_jj − Σ_k l_jk²)`, `l_ij = (m_ij −
/// Σ_k l_ik l_jk) · (1 / l_jj)`, sums in increasing `k`); generated code calls it above
/// the size where the unrolled factorization, O(N³) statements, costs more to compile
/// than it saves at run time (`elgen::emit`, `UNROLL_MAX_DOF`).
///
/// ```
/// use elgen_runtime::{Matrix, Vector};
/// let mut m = Matrix::<2>::new(4.0, 2.0, 2.0, 3.0);
/// let x = elgen_runtime::math::cholesky_solve(&mut m, Vector::<2>::new(2.0, 1.0)).unwrap();
/// assert!((x[0] - 0.5).abs() < 1e-15 && x[1].abs() < 1e-15);
/// assert!(elgen_runtime::math::cholesky_solve(&mut Matrix::<2>::zeros(), Vector::<2>::zeros()).is_none());
/// ```
pub fn cholesky_solve<const N: usize>(m: &mut Matrix<N>, b: Vector<N>) -> Option<Vector<N>> {
    let mut inv = [0.0f64; N];
    for j in 0..N {
        let mut d = m[(j, j)];
        for k in 0..j {
            d -= m[(j, k)] * m[(j, k)];
        }
        if !(d > 0.0) {
            return None;
        }
        let d = d.sqrt();
        m[(j, j)] = d;
        inv[j] = 1.0 / d;
        for i in j + 1..N {
            let mut s = m[(i, j)];
            for k in 0..j {
                s -= m[(i, k)] * m[(j, k)];
            }
            m[(i, j)] = s * inv[j];
        }
    }
    // L y = b, then Lᵀ x = y (in place)
    let mut x = b;
    for i in 0..N {
        let mut s = x[i];
        for k in 0..i {
            s -= m[(i, k)] * x[k];
        }
        x[i] = s * inv[i];
    }
    for i in (0..N).rev() {
        let mut s = x[i];
        for k in i + 1..N {
            s -= m[(k, i)] * x[k];
        }
        x[i] = s * inv[i];
    }
    Some(x)
}

/// Whether `M − σI` has a Cholesky factor (lower triangle of `M` read; every pivot positive
/// and finite): the operations of [`cholesky_shifted`] in the same order, so the same
/// answer, with the factor kept row by row on the stack and not returned.
#[allow(clippy::needless_range_loop)] // the order of the operations is the point
fn cholesky_shifted_exists<const N: usize>(m: &Matrix<N>, sigma: f64) -> bool {
    let mut l = [[0.0f64; N]; N];
    for j in 0..N {
        let mut d = m[(j, j)] - sigma;
        for k in 0..j {
            d -= l[j][k] * l[j][k];
        }
        if !(d > 0.0 && d.is_finite()) {
            return false;
        }
        let d = d.sqrt();
        for i in j + 1..N {
            let mut s = m[(i, j)];
            for k in 0..j {
                s -= l[i][k] * l[j][k];
            }
            l[i][j] = s / d;
        }
    }
    true
}

/// The Cholesky factor of `m` exactly as nalgebra's `Cholesky::new` computes it (0.34: for
/// each column `j`, `col_j[j..] += (−l_jk) col_k[j..]` for `k < j`, then the square root of
/// the pivot and a division of the column below it), so the same bits, without its
/// generic views; the upper triangle keeps `m`'s entries, as nalgebra leaves it (pack it
/// with `Cholesky::pack_dirty`). `None` when a pivot is not positive (or NaN), as
/// nalgebra.
#[inline]
pub(crate) fn cholesky_factor<const N: usize>(m: &Matrix<N>) -> Option<Matrix<N>> {
    let mut l = *m;
    for j in 0..N {
        for k in 0..j {
            let factor = -l[(j, k)];
            for i in j..N {
                l[(i, j)] += factor * l[(i, k)];
            }
        }
        let d = l[(j, j)];
        if !(d > 0.0) {
            return None;
        }
        let d = d.sqrt();
        l[(j, j)] = d;
        for i in j + 1..N {
            l[(i, j)] /= d;
        }
    }
    Some(l)
}

/// `M⁻¹ b` for the Cholesky factor `l` of `M` (lower triangle read) exactly as nalgebra's
/// `Cholesky::solve` computes it (0.34): forward substitution by columns (`x_i = b_i / l_ii`,
/// then `b_r −= x_i l_ri` below), back substitution by dot products accumulated from `0`
/// (eight partial sums per eight entries, as nalgebra's `dot`, the rest in order), so the
/// same bits without the generic views.
#[inline]
pub(crate) fn cholesky_solve_factor<const N: usize>(l: &Matrix<N>, b: &Vector<N>) -> Vector<N> {
    let mut x = *b;
    for i in 0..N {
        let c = x[i] / l[(i, i)];
        x[i] = c;
        let a = -c;
        for r in i + 1..N {
            x[r] += a * l[(r, i)];
        }
    }
    for i in (0..N).rev() {
        let mut p = i + 1;
        // nalgebra starts from `0` and adds its eight partial sums (`0` for fewer than
        // eight entries) before the rest
        let mut res = 0.0f64;
        if N - p >= 8 {
            let mut acc = [0.0f64; 8];
            while N - p >= 8 {
                for (t, a) in acc.iter_mut().enumerate() {
                    *a += l[(p + t, i)] * x[p + t];
                }
                p += 8;
            }
            res += acc[0] + acc[4];
            res += acc[1] + acc[5];
            res += acc[2] + acc[6];
            res += acc[3] + acc[7];
        }
        for k in p..N {
            res += l[(k, i)] * x[k];
        }
        x[i] = (x[i] - res) / l[(i, i)];
    }
    x
}

/// Lower Cholesky factor of `M − σI` (lower triangle of `M` read), `None` unless every
/// pivot is positive and finite.
fn cholesky_shifted<const N: usize>(m: &Matrix<N>, sigma: f64) -> Option<Matrix<N>> {
    let mut l = Matrix::<N>::zeros();
    for j in 0..N {
        let mut d = m[(j, j)] - sigma;
        for k in 0..j {
            d -= l[(j, k)] * l[(j, k)];
        }
        if !(d > 0.0 && d.is_finite()) {
            return None;
        }
        let d = d.sqrt();
        l[(j, j)] = d;
        for i in j + 1..N {
            let mut s = m[(i, j)];
            for k in 0..j {
                s -= l[(i, k)] * l[(j, k)];
            }
            l[(i, j)] = s / d;
        }
    }
    Some(l)
}

/// Smallest eigenvalue of a symmetric positive definite matrix: closed form for `N ≤ 2`;
/// otherwise [`min_eigenvalue_lower_bound`] (a certified lower bound within
/// [`MIN_EIG_RTOL`]), or Jacobi rotations when `M` has no Cholesky factor.
pub fn min_eigenvalue_spd<const N: usize>(m: &Matrix<N>) -> f64 {
    match N {
        0 => f64::INFINITY,
        1 => m[(0, 0)],
        2 => {
            let (a, b, c) = (m[(0, 0)], 0.5 * (m[(0, 1)] + m[(1, 0)]), m[(1, 1)]);
            let mean = 0.5 * (a + c);
            let half = 0.5 * (a - c);
            let r = (half * half + b * b).sqrt();
            // λ_min = mean − r, written as det / λ_max to avoid cancellation.
            let lmax = mean + r;
            if lmax > 0.0 {
                (a * c - b * b) / lmax
            } else {
                mean - r
            }
        }
        _ => match cholesky_shifted(m, 0.0) {
            Some(l) => min_eigenvalue_lower_bound(m, &l),
            None => jacobi_eigenvalues(m).min(),
        },
    }
}

/// Eigenvalues of a symmetric matrix by cyclic Jacobi rotations (allocation-free; meant
/// for the small matrices of robot models).
pub fn jacobi_eigenvalues<const N: usize>(m: &Matrix<N>) -> Vector<N> {
    let mut a = (m + m.transpose()) * 0.5;
    let scale = a.norm_squared();
    for _sweep in 0..64 {
        let mut off = 0.0;
        for p in 0..N {
            for q in p + 1..N {
                off += a[(p, q)] * a[(p, q)];
            }
        }
        if off <= 1e-32 * scale || off == 0.0 {
            break;
        }
        for p in 0..N {
            for q in p + 1..N {
                let apq = a[(p, q)];
                if apq == 0.0 {
                    continue;
                }
                let theta = (a[(q, q)] - a[(p, p)]) / (2.0 * apq);
                let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
                let t = if theta == 0.0 { 1.0 } else { t };
                let c = 1.0 / (t * t + 1.0).sqrt();
                let s = t * c;
                for k in 0..N {
                    let (akp, akq) = (a[(k, p)], a[(k, q)]);
                    a[(k, p)] = c * akp - s * akq;
                    a[(k, q)] = s * akp + c * akq;
                }
                for k in 0..N {
                    let (apk, aqk) = (a[(p, k)], a[(q, k)]);
                    a[(p, k)] = c * apk - s * aqk;
                    a[(q, k)] = s * apk + c * aqk;
                }
            }
        }
    }
    Vector::from_fn(|i, _| a[(i, i)])
}

#[cfg(test)]
mod tests {
    use super::{
        cholesky_certificate_margin, jacobi_eigenvalues, min_eigenvalue_certified,
        min_eigenvalue_lower_bound, min_eigenvalue_spd, MinEigenWarmStart, MIN_EIG_RTOL,
    };
    use crate::dynamics::{Matrix, Vector};
    use crate::isa::Portable;

    /// `cholesky_factor` and `cholesky_solve_factor` give nalgebra's bits (sizes on both
    /// sides of its eight-way dot product), and refuse what nalgebra refuses.
    #[test]
    fn cholesky_is_nalgebras_bit_for_bit() {
        fn check<const N: usize>(seed: &mut u64) {
            let mut rnd = || {
                *seed ^= *seed << 13;
                *seed ^= *seed >> 7;
                *seed ^= *seed << 17;
                (*seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
            };
            for case in 0..200 {
                let a = Matrix::<N>::from_fn(|_, _| rnd());
                let mut m = a * a.transpose();
                if case % 4 == 0 {
                    // indefinite: both refuse
                    m[(N - 1, N - 1)] = -1.0;
                    assert!(super::cholesky_factor(&m).is_none());
                    assert!(m.cholesky().is_none());
                    continue;
                }
                for i in 0..N {
                    m[(i, i)] += 1e-3 * (1.0 + case as f64);
                }
                let b = Vector::<N>::from_fn(|_, _| rnd() * 10.0);
                let c = m.cholesky().expect("SPD");
                let l = super::cholesky_factor(&m).expect("SPD");
                let same =
                    |x: &[f64], y: &[f64]| x.iter().zip(y).all(|(p, q)| p.to_bits() == q.to_bits());
                assert!(
                    same(l.as_slice(), c.l_dirty().as_slice()),
                    "factor, N = {N}"
                );
                let x = super::cholesky_solve_factor(&l, &b);
                assert!(same(x.as_slice(), c.solve(&b).as_slice()), "solve, N = {N}");
            }
        }
        let mut seed = 0x9E37_79B9_7F4A_7C15u64;
        check::<1>(&mut seed);
        check::<2>(&mut seed);
        check::<3>(&mut seed);
        check::<7>(&mut seed);
        check::<8>(&mut seed);
        check::<9>(&mut seed);
        check::<12>(&mut seed);
        check::<17>(&mut seed);
    }

    #[test]
    fn agrees_with_std_to_an_ulp() {
        for i in -20_000..=20_000 {
            let x = i as f64 * 1e-3 * 1.7;
            let (s, c) = super::sin_cos(x);
            assert!((s - x.sin()).abs() <= f64::EPSILON, "sin {x}");
            assert!((c - x.cos()).abs() <= f64::EPSILON, "cos {x}");
        }
        let (s, c) = super::sin_cos(f64::NAN);
        assert!(s.is_nan() && c.is_nan());
    }

    /// Lane `i` of `(s, c)` is within one ulp (absolute) of `(sin, cos)(xs[i])`, or NaN
    /// where `xs[i]` is not finite.
    fn assert_within_an_ulp<const N: usize>(xs: [f64; N], s: [f64; N], c: [f64; N]) {
        for i in 0..N {
            let x = xs[i];
            if x.is_finite() {
                assert!((s[i] - x.sin()).abs() <= f64::EPSILON, "sin {x}: {}", s[i]);
                assert!((c[i] - x.cos()).abs() <= f64::EPSILON, "cos {x}: {}", c[i]);
            } else {
                assert!(s[i].is_nan() && c[i].is_nan(), "{x}");
            }
        }
    }

    /// The lanes of `sin_cos4` (portable arithmetic) and of `sin_cos4_with::<Fused>` agree
    /// with `f64::sin`/`f64::cos` to one ulp (absolute), and a lone angle or a pair by the
    /// same arithmetic is the same polynomial bit for bit: a dense grid over ±3 400 rad
    /// (every joint angle and far beyond), random angles up to 10⁷, and the lanes that
    /// fall back (beyond the limit, ±∞, NaN) in every lane position.
    #[test]
    fn sin_cos4_agrees_with_std_to_an_ulp() {
        let bits = |v: ([f64; 4], [f64; 4])| (v.0.map(f64::to_bits), v.1.map(f64::to_bits));
        let check = |xs: [f64; 4]| {
            let ours = super::sin_cos4(xs);
            assert_eq!(bits(ours), bits(super::sin_cos_lanes(xs)));
            let fused = super::sin_cos4_with::<crate::isa::Fused>(xs);
            assert_eq!(
                bits(fused),
                bits(super::sin_cos_lanes_with::<crate::isa::Fused, 4>(xs))
            );
            for (s, c) in [ours, fused] {
                assert_within_an_ulp(xs, s, c);
            }
            // a group with a lane beyond the limit falls back as a whole
            if xs.iter().all(|x| x.abs() < super::SIN_COS4_LIMIT) {
                let one = xs.map(super::sin_cos_with::<Portable>);
                assert_eq!(bits(ours), bits((one.map(|v| v.0), one.map(|v| v.1))));
                let one = xs.map(super::sin_cos_with::<crate::isa::Fused>);
                assert_eq!(bits(fused), bits((one.map(|v| v.0), one.map(|v| v.1))));
            }
        };
        for i in (-2_000_000..=2_000_000).step_by(4) {
            let x = |k: i64| (i + k) as f64 * 1.7e-3;
            check([x(0), x(1), x(2), x(3)]);
        }
        let mut state = 0x2545_f491_4f6c_dd1du64;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            ((state >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0) * 1e7
        };
        for _ in 0..250_000 {
            check([next(), next(), next(), next()]);
        }
        for odd in [
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
            3e6,
            -1e300,
            0.0,
            -0.0,
        ] {
            for lane in 0..4 {
                let mut xs = [0.1, -1.2, 2.3, -3.4];
                xs[lane] = odd;
                check(xs);
            }
        }
    }

    /// The same for the two-lane `sin_cos2`.
    #[test]
    fn sin_cos2_agrees_with_std_to_an_ulp() {
        let check = |xs: [f64; 2]| {
            let fused = super::sin_cos2_with::<crate::isa::Fused>(xs);
            for (s, c) in [super::sin_cos2(xs), fused] {
                assert_within_an_ulp(xs, s, c);
            }
            // lane by lane the same polynomial (a group with a lane beyond the limit
            // falls back as a whole)
            let one = xs.map(super::sin_cos_with::<crate::isa::Fused>);
            let in_range = xs.iter().all(|x| x.abs() < super::SIN_COS4_LIMIT);
            assert!(
                !in_range
                    || ((one.map(|v| v.0.to_bits()), one.map(|v| v.1.to_bits()))
                        == (fused.0.map(f64::to_bits), fused.1.map(f64::to_bits)))
            );
        };
        for i in (-2_000_000..=2_000_000).step_by(2) {
            check([i as f64 * 1.7e-3, (i + 1) as f64 * 1.7e-3]);
        }
        for odd in [f64::INFINITY, f64::NAN, 3e6, -1e300] {
            check([odd, 0.7]);
            check([-0.7, odd]);
        }
    }

    /// The Newton bound is below the smallest eigenvalue (to rounding) and within its
    /// tolerance of it, on random SPD matrices with spread, clustered and double smallest
    /// eigenvalues (`Q diag(λ) Qᵀ` with a random orthogonal `Q`).
    #[test]
    fn min_eigenvalue_lower_bound_is_certified_and_tight() {
        let mut seed = 3u64;
        let mut rnd = move || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        for case in 0..300 {
            let a = Matrix::<7>::from_fn(|_, _| rnd() - 0.5);
            let q = a.qr().q();
            let mut lam: Vec<f64> = (0..7).map(|_| 10f64.powf(-3.0 + 3.5 * rnd())).collect();
            lam.sort_by(|a, b| a.total_cmp(b));
            match case % 3 {
                1 => lam[1] = lam[0] * (1.0 + 1e-3), // cluster
                2 => lam[1] = lam[0],                // double
                _ => {}
            }
            let m =
                q * Matrix::from_diagonal(&Vector::<7>::from_column_slice(&lam)) * q.transpose();
            let m = (m + m.transpose()) * 0.5;
            let exact = m.symmetric_eigenvalues().min();
            let l = m.cholesky().unwrap().l();
            let x = min_eigenvalue_lower_bound(&m, &l);
            let tol = 1e-14 * m.norm();
            assert!(x <= exact + tol, "case {case}: {x} > {exact}");
            assert!(
                x >= exact * (1.0 - 2.0 * MIN_EIG_RTOL) - tol,
                "case {case}: {x} ≪ {exact}"
            );
            assert!((min_eigenvalue_spd(&m) - x).abs() <= tol);
        }
    }

    /// `Q diag(λ) Qᵀ` with a random orthogonal `Q`, the `λ` spread over 3.5 decades and,
    /// by `case % 4`, a cluster, a double smallest eigenvalue, or a 5× gap (the Panda's).
    fn random_spd(rnd: &mut impl FnMut() -> f64, case: usize) -> Matrix<7> {
        let a = Matrix::<7>::from_fn(|_, _| rnd() - 0.5);
        let q = a.qr().q();
        let mut lam: Vec<f64> = (0..7).map(|_| 10f64.powf(-3.0 + 3.5 * rnd())).collect();
        lam.sort_by(|a, b| a.total_cmp(b));
        match case % 4 {
            1 => lam[1] = lam[0] * (1.0 + 1e-3),
            2 => lam[1] = lam[0],
            3 => {
                let floor = 5.0 * lam[0];
                for l in lam.iter_mut().skip(1) {
                    *l = l.max(floor);
                }
            }
            _ => {}
        }
        let m = q * Matrix::from_diagonal(&Vector::<7>::from_column_slice(&lam)) * q.transpose();
        (m + m.transpose()) * 0.5
    }

    /// The inverse-iteration bound against the Jacobi reference (and nalgebra's QR
    /// eigenvalues): never above `λ_min` beyond the reference's own rounding, never below
    /// `λ_min (1 − MIN_EIG_RTOL) − 2δ`; from a cold start, from the exact eigenvector, from
    /// the previous matrix's vector along a slowly changing family `M(t)` (a control
    /// loop's warm start), and from a vector orthogonal to the eigenvector (the iteration
    /// then first meets `λ_2`: the certificate must refuse it).
    #[test]
    fn certified_min_eigenvalue_against_jacobi() {
        let mut seed = 11u64;
        let mut rnd = move || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        let check = |m: &Matrix<7>, x: f64, what: &str| {
            let jac = jacobi_eigenvalues(m).min();
            let qr = m.symmetric_eigenvalues().min();
            // the references' own rounding: backward stable, ≤ a few ε‖M‖
            let reference_err = 64.0 * f64::EPSILON * m.norm();
            let delta = cholesky_certificate_margin(m);
            assert!((jac - qr).abs() <= reference_err, "{what}: {jac} vs {qr}");
            assert!(
                x <= jac + reference_err,
                "{what}: bound {x} above λ_min {jac}"
            );
            let low = jac * (1.0 - MIN_EIG_RTOL) - 2.0 * delta - reference_err;
            assert!(x >= low, "{what}: bound {x} far below λ_min {jac}");
        };
        for case in 0..400 {
            let m = random_spd(&mut rnd, case);
            let l = m.cholesky().unwrap().l();
            let mut cold = MinEigenWarmStart::default();
            check(&m, min_eigenvalue_certified(&m, &l, &mut cold), "cold");
            let mut again = cold;
            check(
                &m,
                min_eigenvalue_certified(&m, &l, &mut again),
                "warm, same matrix",
            );
            // orthogonal to the computed eigenvector
            let v = *cold.vector();
            let mut w = Vector::<7>::from_fn(|i, _| (i as f64 + 0.5).sin());
            w -= v * v.dot(&w);
            let mut orth = MinEigenWarmStart {
                v: w,
                ..Default::default()
            };
            check(
                &m,
                min_eigenvalue_certified(&m, &l, &mut orth),
                "orthogonal",
            );
            // a slowly changing family: M(t) = M + t S, 200 steps
            let s = Matrix::<7>::from_fn(|_, _| rnd() - 0.5);
            let s = (s + s.transpose()) * (0.5e-3 * m.symmetric_eigenvalues().min());
            let mut warm = MinEigenWarmStart::default();
            for k in 0..200 {
                let mk = m + s * (k as f64 / 200.0);
                let Some(c) = mk.cholesky() else { break };
                let x = min_eigenvalue_certified(&mk, &c.l(), &mut warm);
                check(&mk, x, "family");
                if case % 4 == 3 && k > 0 {
                    // a 5× gap and a vector from the previous step: a few steps suffice
                    assert!(warm.last_steps() <= 6, "{} steps", warm.last_steps());
                }
            }
        }
    }
}
