//! Eight states per call in `f32` lanes: [`F32x8`] (its documentation states the
//! arithmetic, the accuracy and the registers), the lane type of the `*_batch_f32`
//! methods of [`super::DynamicsBatch`].

use super::sin_cos_f32::sin_cos_lanes;
use super::{F64x4, LANES};
use crate::isa::Arith;
use crate::{DynamicsError, Vector};

/// States per call of the `f32` batched functions.
pub const LANES_F32: usize = 8;

#[path = "repr32.rs"]
mod repr;

/// `a·b + c` in `f32` as the build computes [`crate::math::fma`]: one rounding where
/// the build targets FMA, two otherwise.
#[inline(always)]
fn fma_build(a: f32, b: f32, c: f32) -> f32 {
    #[cfg(target_feature = "fma")]
    {
        a.mul_add(b, c)
    }
    #[cfg(not(target_feature = "fma"))]
    {
        a * b + c
    }
}

/// `a·b + c` in `f32` with the arithmetic `A`.
#[inline(always)]
pub(super) fn fma32<A: Arith>(a: f32, b: f32, c: f32) -> f32 {
    if A::FUSED {
        a.mul_add(b, c)
    } else {
        fma_build(a, b, c)
    }
}

/// Eight `f32` lanes: one value of a generated function at [`LANES_F32`] states.
///
/// A generated function run on [`F32x8`] values is the single-state function's
/// arithmetic in `f32` at [`LANES_F32`] states: twice the states of an [`F64x4`] per
/// register, for callers that need throughput more than the last digits (sampling-based
/// MPC, reinforcement-learning rollouts, Monte-Carlo checks). Arguments and results stay
/// `f64` vectors and matrices: the arguments are rounded to `f32` once, when gathered
/// ([`F32x8::gather_all`]), and the results widened when written ([`F32x8::put4`]).
///
/// **Accuracy.** Every operation rounds to `f32` (unit roundoff `u = 2⁻²⁴ ≈ 6·10⁻⁸`), the
/// sines and cosines are within 2 ulp of `f32` of the sine and cosine of the rounded
/// angle ([`F32x8::sin_cos_n`]), and the parameters and constants are rounded to `f32`.
/// An output computed by `n` operations from terms of magnitude up to `s` is then within
/// about `n · u · s` of the `f64` function's; `robots/tests/batch_f32.rs` checks `M`, `τ`
/// and `C q̇ + G` within `2⁻¹⁶` (256 `u`) of each output's scale and forward dynamics
/// within `2⁻¹⁶` of the perturbation bound of the solve, which the condition number of
/// `M` amplifies (measured figures in docs/performance.md, "Many states per call").
///
/// **Registers.** As [`F64x4`]: one AVX register (`__m256`) in a build that targets AVX,
/// two SSE registers (`__m128`) in a default x86-64 build, eight `f32` elsewhere.
#[derive(Clone, Copy)]
pub struct F32x8(repr::Repr);

lane_type!(F32x8, f32, LANES_F32);

/// The states of one call.
type States<const N: usize> = [Vector<N>; LANES_F32];

impl F32x8 {
    /// States per call.
    pub const LANES: usize = LANES_F32;

    /// Every lane's bit of a lane mask ([`F32x8::positive`]).
    pub const ALL: u8 = 0xff;

    /// `x` rounded to `f32` in every lane (generated code splats its `f64` parameters).
    #[inline(always)]
    pub fn splat(x: f64) -> Self {
        F32x8(repr::splat(x as f32))
    }

    /// The lanes of `lo` and then of `hi`, each rounded to `f32`.
    #[inline(always)]
    pub fn narrow(lo: F64x4, hi: F64x4) -> Self {
        F32x8(repr::narrow(lo.0, hi.0))
    }

    /// Lanes 0–3 and 4–7 as `f64` (exactly).
    #[inline(always)]
    pub fn widen(self) -> [F64x4; 2] {
        let [lo, hi] = repr::widen(self.0);
        [F64x4(lo), F64x4(hi)]
    }

    /// Entry `i` of each of the eight vectors `v`, rounded to `f32`.
    #[inline(always)]
    pub fn gather<const N: usize>(v: &States<N>, i: usize) -> Self {
        let (lo, hi) = halves(v);
        Self::narrow(F64x4::gather(lo, i), F64x4::gather(hi, i))
    }

    /// Every entry of the eight vectors `v`, rounded to `f32`: entry `i` of the result is
    /// [`F32x8::gather`]`(v, i)`, by [`F64x4::gather_all`] of each half of the states.
    #[inline(always)]
    pub fn gather_all<const N: usize>(v: &States<N>) -> [Self; N] {
        let (lo, hi) = halves(v);
        let (lo, hi) = (F64x4::gather_all(lo), F64x4::gather_all(hi));
        let mut out = [Self::splat(0.0); N];
        for i in 0..N {
            out[i] = Self::narrow(lo[i], hi[i]);
        }
        out
    }

    /// Sines and cosines of each lane of each of `x` ([`super::sin_cos_lanes_f32`]; in a build for
    /// AVX2 and FMA the same operations written with the vector instructions, since LLVM
    /// kept the plain lanes of several registers in a loop through memory).
    #[inline(always)]
    pub fn sin_cos_n<A: Arith, const K: usize>(x: [Self; K]) -> ([Self; K], [Self; K]) {
        #[cfg(all(
            target_arch = "x86_64",
            target_feature = "avx2",
            target_feature = "fma"
        ))]
        if let Some((s, c)) = super::sin_cos_f32::avx2::sin_cos_n(x.map(|v| v.0)) {
            return (s.map(F32x8), c.map(F32x8));
        }
        let (mut s, mut c) = ([Self::splat(0.0); K], [Self::splat(0.0); K]);
        for i in 0..K {
            let (si, ci) = sin_cos_lanes::<A, LANES_F32>(x[i].to_array());
            (s[i], c[i]) = (Self::new(si), Self::new(ci));
        }
        (s, c)
    }

    /// Entries `e .. e + 4` of the eight outputs, widened to `f64`: entry `e + j` of
    /// output `k` is lane `k` of `v[j]` ([`F64x4::put4`] of each half of the outputs).
    #[inline(always)]
    pub fn put4<T: super::Entries>(out: &mut [T; LANES_F32], e: usize, v: [Self; 4]) {
        // (no array `map`: LLVM left its closure calls out of line)
        let [[a0, a1], [b0, b1], [c0, c1], [d0, d1]] =
            [v[0].widen(), v[1].widen(), v[2].widen(), v[3].widen()];
        let (lo, hi) = halves_mut(out);
        F64x4::put4(lo, e, [a0, b0, c0, d0]);
        F64x4::put4(hi, e, [a1, b1, c1, d1]);
    }

    /// Entry `e` of the eight outputs: lane `k` of `x` into output `k`.
    #[inline(always)]
    pub fn put1<T: super::Entries>(out: &mut [T; LANES_F32], e: usize, x: Self) {
        for (o, x) in out.iter_mut().zip(x.to_array()) {
            o.entries()[e] = f64::from(x);
        }
    }

    /// The forward-dynamics results of a batched Cholesky solve, as
    /// [`F64x4::solutions`] for each half of the lanes.
    #[inline(always)]
    pub fn solutions<const N: usize>(
        positive: u8,
        qdd: [Self; N],
        q: &States<N>,
    ) -> [Result<Vector<N>, DynamicsError>; LANES_F32] {
        let (mut wlo, mut whi) = ([F64x4::splat(0.0); N], [F64x4::splat(0.0); N]);
        for i in 0..N {
            [wlo[i], whi[i]] = qdd[i].widen();
        }
        let (lo, hi) = halves(q);
        let a = F64x4::solutions(positive & 0xf, wlo, lo);
        let b = F64x4::solutions(positive >> 4, whi, hi);
        let [a0, a1, a2, a3] = a;
        let [b0, b1, b2, b3] = b;
        [a0, a1, a2, a3, b0, b1, b2, b3]
    }
}

/// The first and the last four states.
#[inline(always)]
fn halves<T>(v: &[T; LANES_F32]) -> (&[T; LANES], &[T; LANES]) {
    let (lo, hi) = v.split_at(LANES);
    (lo.try_into().unwrap(), hi.try_into().unwrap())
}

/// The first and the last four outputs.
#[inline(always)]
fn halves_mut<T>(v: &mut [T; LANES_F32]) -> (&mut [T; LANES], &mut [T; LANES]) {
    let (lo, hi) = v.split_at_mut(LANES);
    (lo.try_into().unwrap(), hi.try_into().unwrap())
}

/// `x` rounded to `f32` (the conversion of [`Splats32`]).
const fn to_f32(x: f64) -> f32 {
    x as f32
}

splats_type!(
    /// The constants of an `f32` batched function, each rounded to `f32` and splat over
    /// the [`LANES_F32`], aligned for a vector load, read as [`super::Splats`] are.
    Splats32,
    f32,
    LANES_F32,
    F32x8,
    to_f32
);

#[cfg(test)]
mod tests {
    use super::*;
    use crate::isa::{Fused, Portable};
    use crate::Matrix;

    #[test]
    fn lanes_are_the_scalar_operations() {
        let a = F32x8::new([1.5, -2.0, 0.25, 3.0, 7.0, -0.5, 1e-3, 9.0]);
        let b = F32x8::new([0.5, 4.0, -8.0, 1e-3, 2.0, 3.0, -4.0, 0.125]);
        let (x, y) = (a.to_array(), b.to_array());
        for k in 0..LANES_F32 {
            assert_eq!((a + b).to_array()[k], x[k] + y[k]);
            assert_eq!((a - b).to_array()[k], x[k] - y[k]);
            assert_eq!((a * b).to_array()[k], x[k] * y[k]);
            assert_eq!((a / b).to_array()[k], x[k] / y[k]);
            assert_eq!((-a).to_array()[k], -x[k]);
            assert_eq!(
                F32x8::fma::<Fused>(a, b, a).to_array()[k],
                x[k].mul_add(y[k], x[k])
            );
            assert_eq!(
                F32x8::fma::<Portable>(a, b, a).to_array()[k],
                fma_build(x[k], y[k], x[k])
            );
        }
        assert_eq!(
            F32x8::new([1.0, 0.0, -1.0, f32::NAN, 2.0, 3.0, 0.0, 4.0]).positive(),
            0b1011_0001
        );
        let odd = [
            f32::INFINITY,
            1.0,
            f32::NAN,
            -0.0,
            1.0,
            -f32::INFINITY,
            3e38,
            0.0,
        ];
        assert_eq!(F32x8::new(odd).finite(), 0b1101_1010);
        // widening is exact, narrowing rounds to nearest
        let lo = F64x4::new([0.1, -2.0, 1e-40, 3.0]);
        let hi = F64x4::new([1.0 + 1e-9, 5.0, -0.3, 1e10]);
        let n = F32x8::narrow(lo, hi);
        let expect: Vec<f32> = [lo.to_array(), hi.to_array()]
            .concat()
            .iter()
            .map(|&x| x as f32)
            .collect();
        assert_eq!(n.to_array().to_vec(), expect);
        let [wl, wh] = n.widen();
        let back: Vec<f32> = [wl.to_array(), wh.to_array()]
            .concat()
            .iter()
            .map(|&x| x as f32)
            .collect();
        assert_eq!(back, expect);
        assert_eq!(F32x8::splat(0.1).to_array(), [0.1f32; 8]);
    }

    #[test]
    fn gathered_and_put_entries_are_lane_k() {
        let v: States<6> =
            core::array::from_fn(|k| Vector::from_fn(|i, _| (10 * i + k) as f64 * 0.37 - 9.0));
        let all = F32x8::gather_all(&v);
        for (i, x) in all.iter().enumerate() {
            assert_eq!(*x, F32x8::gather(&v, i));
            for (lane, v) in x.to_array().iter().zip(&v) {
                assert_eq!(*lane, v[i] as f32);
            }
        }
        let mut m = [Matrix::<3>::zeros(); LANES_F32];
        let e = |e: usize| F32x8::new(core::array::from_fn(|k| (10 * e + k) as f32));
        F32x8::put4(&mut m, 0, [e(0), e(1), e(2), e(3)]);
        F32x8::put4(&mut m, 4, [e(4), e(5), e(6), e(7)]);
        F32x8::put1(&mut m, 8, e(8));
        for (k, m) in m.iter().enumerate() {
            for j in 0..3 {
                for i in 0..3 {
                    assert_eq!(m[(i, j)], (10 * (3 * j + i) + k) as f64);
                }
            }
        }
        let q = [Vector::<2>::zeros(); LANES_F32];
        let r = F32x8::solutions(0b1111_0111, [e(1), e(2)], &q);
        assert_eq!(r[5], Ok(Vector::<2>::new(15.0, 25.0)));
        assert!(matches!(
            r[3],
            Err(DynamicsError::NotPositiveDefinite { .. })
        ));
        assert_eq!(r.iter().filter(|r| r.is_ok()).count(), 7);
    }
}
