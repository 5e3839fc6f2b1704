//! Sines and cosines for generated code: [`sin_cos`] (`libm`) and the branch-free
//! polynomial lanes every generated angle goes through ([`sin_cos_lanes_with`]).

use crate::batch::{Splats, LANES};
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
    let ([s], [c]) = sin_cos4_n::<A, 1>([x]);
    (s, c)
}

/// The sines and the cosines of `K` groups of four lanes.
pub(crate) type SinCos4<const K: usize> = ([[f64; 4]; K], [[f64; 4]; K]);

/// [`sin_cos4_with`] of each of `x`: in AVX2 registers ([`avx2::sin_cos4_n`]) where
/// [`crate::isa::sin_cos_avx2`] may run them (a build for AVX2 and FMA; the fused
/// variant on a CPU with both), the plain lanes otherwise.
#[inline(always)]
pub(crate) fn sin_cos4_n<A: Arith, const K: usize>(
    x: [[f64; 4]; K],
) -> ([[f64; 4]; K], [[f64; 4]; K]) {
    if let Some(sc) = crate::isa::sin_cos_avx2::<A, K>(x) {
        return sc;
    }
    if A::FUSED {
        // the fused arithmetic outside the AVX2 + FMA variant (tests; other targets)
        return plain_n_cold::<A, K>(x);
    }
    plain_n::<A, K>(x)
}

/// [`sin_cos_lanes_with`] of each of `x`.
#[inline(always)]
fn plain_n<A: Arith, const K: usize>(x: [[f64; 4]; K]) -> ([[f64; 4]; K], [[f64; 4]; K]) {
    let (mut s, mut c) = ([[0.0; 4]; K], [[0.0; 4]; K]);
    for i in 0..K {
        (s[i], c[i]) = sin_cos_lanes_with::<A, 4>(x[i]);
    }
    (s, c)
}

/// [`plain_n`] out of line.
#[cold]
#[inline(never)]
fn plain_n_cold<A: Arith, const K: usize>(x: [[f64; 4]; K]) -> ([[f64; 4]; K], [[f64; 4]; K]) {
    plain_n::<A, K>(x)
}

/// [`sin_cos4_with`] for one angle: the polynomial in one lane, inlined (a call of
/// `libm`, compiled for the x86-64 baseline, costs the AVX2 + FMA variant twice what it
/// costs a build for the CPU, and the values live across it are spilled).
#[inline(always)]
pub fn sin_cos_with<A: Arith>(x: f64) -> (f64, f64) {
    let ([s], [c]) = sin_cos_lanes_with::<A, 1>([x]);
    (s, c)
}

/// [`sin_cos4_with`] for two angles (where the AVX2 registers run, the four lanes with
/// each angle twice).
#[inline(always)]
pub fn sin_cos2_with<A: Arith>(x: [f64; 2]) -> ([f64; 2], [f64; 2]) {
    if let Some(([[s0, s1, _, _]], [[c0, c1, _, _]])) =
        crate::isa::sin_cos_avx2::<A, 1>([[x[0], x[1], x[0], x[1]]])
    {
        return ([s0, s1], [c0, c1]);
    }
    sin_cos_lanes_with::<A, 2>(x)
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
    // the table where the lanes may be AVX registers: a build for AVX, or the fused
    // arithmetic (compiled inside a default build's AVX2 + FMA function), whose groups
    // otherwise go to `avx2::sin_cos4_n` and which comes here for a lone angle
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
    (s, c)
}

/// [`sin_cos_lanes_with`] in four lanes of an AVX2 register, written with the vector
/// operations themselves, for code that may run AVX2 and FMA: a build that targets them,
/// and the fused variant of a default build's dispatched functions ([`crate::isa`] calls
/// it, after its check). The same IEEE operations in the same order as the plain lanes
/// with fused multiply-adds, so the same bits. The plain lanes are not enough there:
/// where a generated function leaves some of the sines or cosines of a group unused,
/// LLVM's vectorizer splits the group into a pair and single lanes (the Panda's `M` 7 %
/// slower than with four lanes), and in a default build it does not keep them in one
/// register. The quadrant's bits, moved into the sign bit by a shift, drive the blends
/// and the signs.
#[cfg(target_arch = "x86_64")]
pub(crate) mod avx2 {
    use super::*;
    use core::arch::x86_64::*;
    use safe_arch::m256d;

    /// The four lanes of a register (a bit copy).
    #[inline(always)]
    fn lanes(v: __m256d) -> [f64; 4] {
        m256d(v).to_array()
    }

    /// Sines and cosines of the four lanes of each of `x`: one range check and one read
    /// of the constants' address for all (a register with a lane out of range falls back
    /// on its own, as a call for it alone would).
    #[target_feature(enable = "avx2,fma")]
    #[inline]
    pub(crate) fn sin_cos4_n<const K: usize>(x: [[f64; 4]; K]) -> ([[f64; 4]; K], [[f64; 4]; K]) {
        // lane by lane, not a copy of the array: its lanes are often separate stores
        // just before (a group of angles gathered from the coordinates), which a 32-byte
        // load could not take from the store buffer (the UR5's `G` 18 → 35 ns)
        let v = x.map(|a| _mm256_set_pd(a[3], a[2], a[1], a[0]));
        let sign = _mm256_set1_pd(-0.0);
        let limit = _mm256_set1_pd(SIN_COS4_LIMIT);
        // `!(|x| < LIMIT)` also catches NaN
        let mut in_range = true;
        for &x in &v {
            let xa = _mm256_andnot_pd(sign, x);
            in_range &= _mm256_movemask_pd(_mm256_cmp_pd::<_CMP_LT_OQ>(xa, limit)) == 0b1111;
        }
        if !in_range {
            return fallback(v);
        }
        // read through `black_box`, each constant is the memory operand of its instruction
        // (AVX2 has no broadcast operands)
        let t = core::hint::black_box(&SIN_COS_TABLE);
        let k = |j: usize| m256d::from_array(*t.lanes(j)).0;
        let (mut s, mut c) = ([[0.0; 4]; K], [[0.0; 4]; K]);
        for i in 0..K {
            let xa = _mm256_andnot_pd(sign, v[i]);
            let ym = _mm256_fmadd_pd(xa, k(I_TWO_OVER_PI), k(I_MAGIC));
            let y = _mm256_sub_pd(ym, k(I_MAGIC));
            let r = _mm256_fnmadd_pd(y, k(I_DP1), xa);
            let r = _mm256_fnmadd_pd(y, k(I_DP2), r);
            let r = _mm256_fnmadd_pd(y, k(I_DP3), r);
            let r2 = _mm256_mul_pd(r, r);
            let mut hs = k(I_SIN + 5);
            let mut hc = k(I_COS + 5);
            for m in (0..5).rev() {
                hs = _mm256_fmadd_pd(hs, r2, k(I_SIN + m));
                hc = _mm256_fmadd_pd(hc, r2, k(I_COS + m));
            }
            let ps = _mm256_fmadd_pd(_mm256_mul_pd(r, r2), hs, r);
            let pc = _mm256_fmadd_pd(
                _mm256_mul_pd(r2, r2),
                hc,
                _mm256_fmadd_pd(k(I_HALF), r2, k(I_ONE)),
            );
            let q = _mm256_castpd_si256(ym);
            // the quadrant's bit 0 in the sign bit: sine and cosine swapped
            let odd = _mm256_castsi256_pd(_mm256_slli_epi64::<63>(q));
            let (sin1, cos1) = (_mm256_blendv_pd(ps, pc, odd), _mm256_blendv_pd(pc, ps, odd));
            // bit 1 of the quadrant (of the quadrant + 1 for the cosine) in the sign bit
            let sign_sin = _mm256_and_pd(
                _mm256_xor_pd(_mm256_castsi256_pd(_mm256_slli_epi64::<62>(q)), v[i]),
                sign,
            );
            let q1 = _mm256_add_epi64(q, _mm256_set1_epi64x(1));
            let sign_cos = _mm256_and_pd(_mm256_castsi256_pd(_mm256_slli_epi64::<62>(q1)), sign);
            s[i] = lanes(_mm256_xor_pd(sin1, sign_sin));
            c[i] = lanes(_mm256_xor_pd(cos1, sign_cos));
        }
        (s, c)
    }

    /// [`sin_cos4_n`] where some lane is out of range: register by register, the
    /// polynomial, or [`sin_cos`](super::sin_cos) per lane for a register with a lane
    /// out of range.
    #[cold]
    #[inline(never)]
    #[target_feature(enable = "avx2,fma")]
    fn fallback<const K: usize>(v: [__m256d; K]) -> ([[f64; 4]; K], [[f64; 4]; K]) {
        let (mut s, mut c) = ([[0.0; 4]; K], [[0.0; 4]; K]);
        for i in 0..K {
            let x = lanes(v[i]);
            (s[i], c[i]) = if x.iter().all(|a| a.abs() < SIN_COS4_LIMIT) {
                let ([si], [ci]) = sin_cos4_n([x]);
                (si, ci)
            } else {
                sin_cos_each(x)
            };
        }
        (s, c)
    }
}

#[cfg(test)]
mod tests {
    use crate::isa::Portable;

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
    /// with `f64::sin`/`f64::cos` to one ulp (absolute), the fused arithmetic's AVX2
    /// registers and its plain lanes bit for bit, and a lone angle or a pair by the same
    /// arithmetic is the same polynomial bit for bit: a dense grid over ±3 400 rad
    /// (every joint angle and far beyond), random angles up to 10⁷, and the lanes that
    /// fall back (beyond the limit, ±∞, NaN) in every lane position.
    #[test]
    fn sin_cos4_agrees_with_std_to_an_ulp() {
        // the fused arithmetic in AVX2 registers where the CPU has them (`isa::sin_cos_avx2`)
        crate::isa::set_mode(crate::isa::Mode::Fused);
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
        crate::isa::set_mode(crate::isa::Mode::Fused);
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
}
