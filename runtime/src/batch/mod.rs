//! Many states per call: [`DynamicsBatch`] evaluates `M`, `τ`, `C q̇ + G` and forward
//! dynamics at [`LANES`] states at once in `f64`, or at [`LANES_F32`] states in `f32`
//! ([`F32x8`]).
//!
//! Generated straight-line models implement it with their own code run on [`F64x4`]
//! values: every intermediate of the single-state function holds the four states' values
//! in SIMD registers, so one instruction does the work of two or four calls; likewise, if
//! generated with `batch_f32`, on [`F32x8`] values for the `*_batch_f32` methods (within
//! `f32` rounding of the `f64` functions, as [`F32x8`] states).
//! The rolled form and hand-written models take the provided methods, which call the
//! single-state methods in turn ([`DynamicsBatch::SIMD`] and
//! [`DynamicsBatch::SIMD_F32`] tell which).
//!
//! **Rounding.** Lane `k` of a batched function performs the same IEEE operations in the
//! same order as the single-state function at state `k`, with the same arithmetic
//! ([`crate::isa::Arith`]; a batched function is dispatched exactly when its single-state
//! function is): the results are bit-identical to the single-state calls run in the same
//! [`crate::isa::Mode`] (tested in `robots/tests/batch.rs`).
//!
//! **Registers.** On x86-64 an [`F64x4`] is two SSE2 registers (`__m128d`) in a build
//! with the default target features and one AVX register (`__m256d`) in a build that
//! targets AVX (`-C target-cpu=native` on such a machine); elsewhere four `f64`. The
//! operations are `core::arch` intrinsics through `safe_arch`,
//! whose safe wrappers exist exactly where the build enables the intrinsic's target
//! feature. Plain `[f64; 4]` lanes are not enough on x86-64: LLVM's
//! superword vectorizer does not find them in functions of thousands of operations whose
//! results are stored state by state (measured: the UR5 τ batch ran as scalar code, no
//! faster per state than four single-state calls). A default build does not use 256-bit
//! registers for the arithmetic even inside the AVX2 + FMA variant of
//! [`crate::isa::dispatch`]: that would take AVX intrinsics in code compiled without AVX,
//! which Rust allows only as `unsafe` calls guarded by the CPU check, in every generated
//! expression. Its sines and cosines are the exception: one call, in [`crate::isa`].
//!
//! **Constants.** A batched function reads its constants from a table of [`Splats`]
//! (one entry per use) that the compiler cannot see through: an AVX2 instruction then
//! takes the constant as its memory operand, where a known constant would first be
//! broadcast into a register (AVX2 has no broadcast operands; measured on the UR5 and
//! the Panda with `target-cpu=native`: 3–11 % fewer instructions per call).
//!
//! **Arguments and results.** A batched function gathers each argument once
//! ([`F64x4::gather_all`], 4 × 4 transposes), computes all its polynomial sines and
//! cosines in one [`F64x4::sin_cos_n`], and writes each group of four outputs into its
//! result as soon as the group is computed ([`F64x4::put4`], [`F64x4::put1`]).

use crate::isa::Arith;
use crate::{DynamicsError, Vector};

pub use dynamics::DynamicsBatch;
pub use f32x8::{F32x8, Splats32, LANES_F32};
pub use sin_cos_f32::{sin_cos_lanes as sin_cos_lanes_f32, SIN_COS_F32_LIMIT};

/// States per batched call.
pub const LANES: usize = 4;

mod dynamics;
mod repr;

/// What both lane types ([`F64x4`], [`F32x8`]) have in common, over their own `repr`
/// module (resolved where the macro is used): `Debug`, `PartialEq` (lane by lane), the
/// arithmetic operators, the lanes as an array, and the per-lane functions generated
/// code calls.
macro_rules! lane_type {
    ($ty:ident, $f:ident, $n:expr) => {
        impl core::fmt::Debug for $ty {
            fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
                f.debug_tuple(stringify!($ty)).field(&self.to_array()).finish()
            }
        }

        impl PartialEq for $ty {
            fn eq(&self, o: &Self) -> bool {
                self.to_array() == o.to_array()
            }
        }

        lane_type!(@op $ty, Add, add);
        lane_type!(@op $ty, Sub, sub);
        lane_type!(@op $ty, Mul, mul);
        lane_type!(@op $ty, Div, div);

        impl core::ops::Neg for $ty {
            type Output = $ty;
            #[inline(always)]
            fn neg(self) -> $ty {
                $ty(repr::neg(self.0))
            }
        }

        impl $ty {
            /// The lanes `x`.
            #[inline(always)]
            pub fn new(x: [$f; $n]) -> Self {
                $ty(repr::new(x))
            }

            /// The lanes as an array.
            #[inline(always)]
            pub fn to_array(self) -> [$f; $n] {
                repr::array(self.0)
            }

            /// `a·b + c` per lane with the arithmetic `A`: the build's
            /// ([`crate::math::fma`]) for [`crate::isa::Portable`], one rounding for
            /// [`crate::isa::Fused`].
            #[inline(always)]
            pub fn fma<A: Arith>(a: Self, b: Self, c: Self) -> Self {
                if A::FUSED {
                    let (a, b, c) = (a.to_array(), b.to_array(), c.to_array());
                    Self::new(core::array::from_fn(|k| a[k].mul_add(b[k], c[k])))
                } else {
                    $ty(repr::fma_build(a.0, b.0, c.0))
                }
            }

            #[inline(always)]
            fn map(self, f: impl Fn($f) -> $f) -> Self {
                Self::new(self.to_array().map(f))
            }

            /// The sine of each lane (the standard library's).
            #[inline(always)]
            pub fn sin(self) -> Self {
                self.map($f::sin)
            }

            /// The cosine of each lane (the standard library's).
            #[inline(always)]
            pub fn cos(self) -> Self {
                self.map($f::cos)
            }

            /// Tangent of each lane.
            #[inline(always)]
            pub fn tan(self) -> Self {
                self.map($f::tan)
            }

            /// `eˣ` of each lane.
            #[inline(always)]
            pub fn exp(self) -> Self {
                self.map($f::exp)
            }

            /// Natural logarithm of each lane.
            #[inline(always)]
            pub fn ln(self) -> Self {
                self.map($f::ln)
            }

            /// Square root of each lane (correctly rounded).
            #[inline(always)]
            pub fn sqrt(self) -> Self {
                $ty(repr::sqrt(self.0))
            }

            /// Each lane to the integer power `n`.
            #[inline(always)]
            pub fn powi(self, n: i32) -> Self {
                self.map(|x| x.powi(n))
            }

            /// Bit `k` set where lane `k` is greater than zero (false for NaN).
            #[inline(always)]
            pub fn positive(self) -> u8 {
                repr::positive(self.0)
            }

            /// Bit `k` set where lane `k` is finite.
            #[inline(always)]
            pub fn finite(self) -> u8 {
                repr::finite(self.0)
            }
        }
    };
    (@op $ty:ident, $tr:ident, $m:ident) => {
        impl core::ops::$tr for $ty {
            type Output = $ty;
            #[inline(always)]
            fn $m(self, o: $ty) -> $ty {
                $ty(repr::$m(self.0, o.0))
            }
        }
    };
}

/// Four `f64` lanes: one value of a generated function at [`LANES`] states (SIMD
/// registers, see the module documentation).
#[derive(Clone, Copy)]
pub struct F64x4(repr::Repr);

lane_type!(F64x4, f64, LANES);

impl F64x4 {
    /// `x` in every lane.
    #[inline(always)]
    pub fn splat(x: f64) -> Self {
        F64x4(repr::splat(x))
    }

    /// Entry `i` of each of the four vectors `v`.
    #[inline(always)]
    pub fn gather<const N: usize>(v: &[Vector<N>; LANES], i: usize) -> Self {
        Self::new([v[0][i], v[1][i], v[2][i], v[3][i]])
    }

    /// Every entry of the four vectors `v`: entry `i` of the result is
    /// [`F64x4::gather`]`(v, i)`, whole groups of four entries by a 4 × 4 transpose of
    /// four loads (what a batched function does first with each argument it reads).
    #[inline(always)]
    pub fn gather_all<const N: usize>(v: &[Vector<N>; LANES]) -> [Self; N] {
        let mut out = [Self::splat(0.0); N];
        let mut i = 0;
        while i + LANES <= N {
            let row = |k: usize| {
                let r = &v[k].as_slice()[i..i + LANES];
                repr::new([r[0], r[1], r[2], r[3]])
            };
            let t = repr::transpose([row(0), row(1), row(2), row(3)]);
            for (j, t) in t.into_iter().enumerate() {
                out[i + j] = F64x4(t);
            }
            i += LANES;
        }
        for (j, o) in out.iter_mut().enumerate().skip(i) {
            *o = Self::gather(v, j);
        }
        out
    }

    /// Sine and cosine of each lane by the polynomial of [`crate::math::sin_cos4_with`]
    /// with the arithmetic `A`, which the single-state functions use for every angle.
    #[inline(always)]
    pub fn sin_cos<A: Arith>(self) -> (Self, Self) {
        let ([s], [c]) = Self::sin_cos_n::<A, 1>([self]);
        (s, c)
    }

    /// [`F64x4::sin_cos`] of each of `x`: the lanes of [`crate::math::sin_cos_lanes_with`],
    /// in AVX2 registers where the code may run them ([`crate::math::sin_cos4_with`]) with
    /// one range check and one read of the constants' address for all.
    #[inline(always)]
    pub fn sin_cos_n<A: Arith, const K: usize>(x: [Self; K]) -> ([Self; K], [Self; K]) {
        let (s, c) = crate::math::sin_cos4_n::<A, K>(x.map(Self::to_array));
        (s.map(Self::new), c.map(Self::new))
    }
}

/// A table of constants, each splat over the lanes of a lane type and aligned for a
/// vector load ([`Splats`], [`Splats32`]); `$conv` rounds a constant to the lanes' type.
macro_rules! splats_type {
    ($(#[$doc:meta])* $name:ident, $f:ty, $n:expr, $lane:ident, $conv:path) => {
        $(#[$doc])*
        #[repr(C, align(32))]
        pub struct $name<const K: usize>([[$f; $n]; K]);

        impl<const K: usize> $name<K> {
            /// The table of `c`, each rounded to the lanes' type and splat.
            pub const fn new(c: [f64; K]) -> Self {
                let mut t = [[0.0; $n]; K];
                let mut i = 0;
                while i < K {
                    t[i] = [$conv(c[i]); $n];
                    i += 1;
                }
                $name(t)
            }

            /// The table behind [`core::hint::black_box`] where the build targets AVX
            /// (lanes in 256-bit registers, which take no broadcast operands); the table
            /// itself otherwise, where SSE2 instructions take a known constant as a 16-byte
            /// memory operand (default build, hidden against known: the Panda's batched τ
            /// 110 → 99 ns, forward dynamics 244 → 216 ns, M 70 → 76 ns).
            #[inline(always)]
            pub fn opaque(&self) -> &Self {
                #[cfg(target_feature = "avx")]
                {
                    core::hint::black_box(self)
                }
                #[cfg(not(target_feature = "avx"))]
                {
                    self
                }
            }

            /// Constant `i` in every lane.
            #[inline(always)]
            pub fn at(&self, i: usize) -> $lane {
                $lane::new(self.0[i])
            }

            /// Constant `i` in every lane, as an array.
            #[inline(always)]
            #[allow(dead_code)] // `Splats32`'s: read by the AVX2 sines and cosines only
            pub(crate) fn lanes(&self, i: usize) -> &[$f; $n] {
                &self.0[i]
            }
        }
    };
}

/// `x` itself (the conversion of [`Splats`]).
const fn same(x: f64) -> f64 {
    x
}

splats_type!(
    /// The constants of a batched function, each splat over the [`LANES`] and aligned
    /// for a vector load. Generated code reads them through [`Splats::opaque`], so the
    /// compiler does not know their values and loads each where an instruction uses it,
    /// as a memory operand; a known constant would be broadcast into a register first
    /// (AVX2 has no broadcast operands), one more instruction per use.
    Splats,
    f64,
    LANES,
    F64x4,
    same
);

// after the macros, which it uses
mod f32x8;
mod sin_cos_f32;

/// The outputs of a batched function, written entry by entry from the lanes
/// ([`F64x4::put4`], [`F64x4::put1`]): the entries of a matrix in column-major order, as
/// `nalgebra` stores them.
pub trait Entries {
    /// The entries as a slice.
    fn entries(&mut self) -> &mut [f64];
}

/// [`crate::Matrix`] and [`Vector`] alike.
impl<const R: usize, const C: usize> Entries for nalgebra::SMatrix<f64, R, C> {
    #[inline(always)]
    fn entries(&mut self) -> &mut [f64] {
        self.as_mut_slice()
    }
}

/// Writing results from lanes.
impl F64x4 {
    /// States per call.
    pub const LANES: usize = LANES;

    /// Every lane's bit of a lane mask ([`F64x4::positive`]).
    pub const ALL: u8 = 0b1111;

    /// Entries `e .. e + 4` of the four outputs: entry `e + j` of output `k` is lane `k` of
    /// `v[j]`, by one 4 × 4 transpose and four stores of four values. Generated code calls
    /// it with literal offsets, group after group, into the function's result, so that the
    /// compiler writes the result in place (a loop over the groups of an array of values
    /// builds the result in a temporary and copies it: 2 KB per call for an 8-joint `M`).
    #[inline(always)]
    pub fn put4<T: Entries>(out: &mut [T; LANES], e: usize, v: [F64x4; LANES]) {
        let t = repr::transpose([v[0].0, v[1].0, v[2].0, v[3].0]);
        for (o, t) in out.iter_mut().zip(t) {
            o.entries()[e..e + LANES].copy_from_slice(&repr::array(t));
        }
    }

    /// Entry `e` of the four outputs: lane `k` of `x` into output `k`.
    #[inline(always)]
    pub fn put1<T: Entries>(out: &mut [T; LANES], e: usize, x: F64x4) {
        for (o, x) in out.iter_mut().zip(x.to_array()) {
            o.entries()[e] = x;
        }
    }

    /// The four vectors whose entry `i` is lane `k` of `v[i]`.
    #[inline(always)]
    pub fn vectors<const N: usize>(v: [F64x4; N]) -> [Vector<N>; LANES] {
        let mut out = [Vector::<N>::zeros(); LANES];
        let groups = v.chunks_exact(LANES);
        let rest = groups.remainder();
        for (g, x) in groups.enumerate() {
            Self::put4(&mut out, LANES * g, [x[0], x[1], x[2], x[3]]);
        }
        for (r, &x) in rest.iter().enumerate() {
            Self::put1(&mut out, N - rest.len() + r, x);
        }
        out
    }

    /// The forward-dynamics results of a batched Cholesky solve: lane `k` of `qdd` where bit
    /// `k` of `positive` says every pivot was positive and the lane is finite;
    /// `NotPositiveDefinite` (at `q[k]`) where a pivot was not, `NonFinite` otherwise.
    #[inline(always)]
    pub fn solutions<const N: usize>(
        positive: u8,
        qdd: [F64x4; N],
        q: &[Vector<N>; LANES],
    ) -> [Result<Vector<N>, DynamicsError>; LANES] {
        let finite = qdd.iter().fold(0b1111, |m, x| m & x.finite());
        let [a, b, c, d] = Self::vectors(qdd);
        if positive & finite == 0b1111 {
            return [Ok(a), Ok(b), Ok(c), Ok(d)];
        }
        failures(positive, finite, [a, b, c, d], q)
    }
}

/// [`F64x4::solutions`] where a lane failed (out of line: building the errors is many times
/// the cost of the solve, and it is never taken along a simulation).
#[cold]
#[inline(never)]
fn failures<const N: usize>(
    positive: u8,
    finite: u8,
    v: [Vector<N>; LANES],
    q: &[Vector<N>; LANES],
) -> [Result<Vector<N>, DynamicsError>; LANES] {
    core::array::from_fn(|k| {
        if positive & (1 << k) == 0 {
            Err(DynamicsError::NotPositiveDefinite {
                q: q[k].iter().copied().collect(),
            })
        } else if finite & (1 << k) != 0 {
            Ok(v[k])
        } else {
            Err(DynamicsError::NonFinite {
                what: "forward dynamics q̈",
            })
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::isa::Portable;
    use crate::Matrix;

    #[test]
    fn lanes_are_the_scalar_operations() {
        let a = F64x4::new([1.5, -2.0, 0.25, 3.0]);
        let b = F64x4::new([0.5, 4.0, -8.0, 1e-3]);
        let c = F64x4::splat(0.75);
        assert_eq!((a + b).to_array(), [2.0, 2.0, -7.75, 3.001]);
        assert_eq!((a - b).to_array(), [1.0, -6.0, 8.25, 3.0 - 1e-3]);
        assert_eq!((a * b).to_array(), [0.75, -8.0, -2.0, 3.0 * 1e-3]);
        assert_eq!((a / b).to_array(), [3.0, -0.5, -0.03125, 3.0 / 1e-3]);
        assert_eq!((-a).to_array(), [-1.5, 2.0, -0.25, -3.0]);
        let fused = F64x4::fma::<crate::isa::Fused>(a, b, c).to_array();
        let portable = F64x4::fma::<Portable>(a, b, c).to_array();
        let (x, y, z) = (a.to_array(), b.to_array(), c.to_array());
        for k in 0..LANES {
            assert_eq!(fused[k], x[k].mul_add(y[k], z[k]));
            assert_eq!(portable[k], crate::math::fma(x[k], y[k], z[k]));
        }
        let (s, co) = a.sin_cos::<Portable>();
        assert_eq!(
            (s.to_array(), co.to_array()),
            crate::math::sin_cos4(a.to_array())
        );
        let (s, co) = a.sin_cos::<crate::isa::Fused>();
        assert_eq!(
            (s.to_array(), co.to_array()),
            crate::math::sin_cos4_with::<crate::isa::Fused>(a.to_array())
        );
        let (s, co) = a.sin_cos::<Portable>();
        let (sf, cf) = a.sin_cos::<crate::isa::Fused>();
        for k in 0..LANES {
            let x = a.to_array()[k];
            assert_eq!(
                (s.to_array()[k], co.to_array()[k]),
                crate::math::sin_cos_with::<Portable>(x)
            );
            assert_eq!(
                (sf.to_array()[k], cf.to_array()[k]),
                crate::math::sin_cos_with::<crate::isa::Fused>(x)
            );
            assert_eq!(a.sin().to_array()[k], x.sin());
            assert_eq!(a.cos().to_array()[k], x.cos());
            assert_eq!(a.sqrt().to_array()[k].to_bits(), x.sqrt().to_bits());
        }
        assert_eq!(F64x4::new([1.0, 0.0, -1.0, f64::NAN]).positive(), 0b0001);
        assert_eq!(F64x4::new([1.0, 2.0, 1e-300, 5.0]).positive(), 0b1111);
    }

    #[test]
    fn gathered_arguments_and_their_sines_are_the_lanes_ones() {
        // 9 entries: two groups of four by transposes and one left over
        let v: [Vector<9>; LANES] =
            core::array::from_fn(|k| Vector::from_fn(|i, _| (10 * i + k) as f64 * 0.37 - 9.0));
        let all = F64x4::gather_all(&v);
        for (i, x) in all.iter().enumerate() {
            assert_eq!(*x, F64x4::gather(&v, i));
        }
        // one call for several registers is each register's call, bit for bit, also
        // where one register falls back (a lane beyond the limit, a NaN)
        let mut x = [all[0], all[4], all[8]];
        for odd in [None, Some(2e6), Some(f64::NAN)] {
            if let Some(o) = odd {
                let mut a = x[1].to_array();
                a[2] = o;
                x[1] = F64x4::new(a);
            }
            let bits = |v: F64x4| v.to_array().map(f64::to_bits);
            let (s, c) = F64x4::sin_cos_n::<Portable, 3>(x);
            let (sf, cf) = F64x4::sin_cos_n::<crate::isa::Fused, 3>(x);
            for i in 0..3 {
                let (si, ci) = x[i].sin_cos::<Portable>();
                assert_eq!((bits(s[i]), bits(c[i])), (bits(si), bits(ci)));
                let (si, ci) = x[i].sin_cos::<crate::isa::Fused>();
                assert_eq!((bits(sf[i]), bits(cf[i])), (bits(si), bits(ci)));
            }
        }
    }

    #[test]
    fn transposed_groups_and_the_remainder_land_in_place() {
        // 9 and 6 entries: two groups of four and one left over, one group and two
        let x = |e: usize| F64x4::new(core::array::from_fn(|k| (10 * e + k) as f64));
        let mut m = [Matrix::<3>::zeros(); LANES];
        F64x4::put4(&mut m, 0, [x(0), x(1), x(2), x(3)]);
        F64x4::put4(&mut m, 4, [x(4), x(5), x(6), x(7)]);
        F64x4::put1(&mut m, 8, x(8));
        let v = F64x4::vectors::<6>(core::array::from_fn(x));
        for (k, (m, v)) in m.iter().zip(&v).enumerate() {
            for j in 0..3 {
                for i in 0..3 {
                    assert_eq!(m[(i, j)], (10 * (3 * j + i) + k) as f64);
                }
            }
            for (i, x) in v.iter().enumerate() {
                assert_eq!(*x, (10 * i + k) as f64);
            }
        }
    }

    #[test]
    fn puts_and_vectors_take_lane_k() {
        let v = [
            F64x4::new([1.0, 2.0, 3.0, 4.0]),
            F64x4::new([5.0, 6.0, 7.0, 8.0]),
        ];
        let vs = F64x4::vectors(v);
        assert_eq!(vs[2], Vector::<2>::new(3.0, 7.0));
        // column-major: entry (i, j) at 2 j + i
        let mut m = [Matrix::<2>::zeros(); LANES];
        F64x4::put4(&mut m, 0, [v[0], v[1], v[1], v[0]]);
        assert_eq!(m[1], Matrix::<2>::new(2.0, 6.0, 6.0, 2.0));
        let q = [Vector::<2>::zeros(); LANES];
        let r = F64x4::solutions(0b1011, v, &q);
        assert_eq!(r[0], Ok(Vector::<2>::new(1.0, 5.0)));
        assert!(matches!(
            r[2],
            Err(DynamicsError::NotPositiveDefinite { .. })
        ));
        let r = F64x4::solutions(0b1111, [F64x4::new([1.0, f64::NAN, 0.0, 0.0]), v[0]], &q);
        assert!(matches!(r[1], Err(DynamicsError::NonFinite { .. })));
        assert_eq!(r[0], Ok(Vector::<2>::new(1.0, 1.0)));
        let inf = [f64::INFINITY, -f64::INFINITY, f64::NAN, -0.0];
        assert_eq!(F64x4::new(inf).finite(), 0b1000);
        assert_eq!(
            F64x4::new([1e308, -2.0, 0.0, f64::MIN_POSITIVE]).finite(),
            0b1111
        );
    }
}
