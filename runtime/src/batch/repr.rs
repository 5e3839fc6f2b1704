//! The registers of [`super::F64x4`] for the build's target: one AVX register, two SSE2
//! registers, or four `f64`; the same operations on each.

#[cfg(all(target_arch = "x86_64", target_feature = "avx"))]
mod imp {
    use safe_arch::*;

    pub type Repr = m256d;

    #[inline(always)]
    pub fn new(x: [f64; 4]) -> Repr {
        m256d::from_array(x)
    }
    #[inline(always)]
    pub fn splat(x: f64) -> Repr {
        set_splat_m256d(x)
    }
    #[inline(always)]
    pub fn array(r: Repr) -> [f64; 4] {
        r.to_array()
    }
    #[inline(always)]
    pub fn add(a: Repr, b: Repr) -> Repr {
        add_m256d(a, b)
    }
    #[inline(always)]
    pub fn sub(a: Repr, b: Repr) -> Repr {
        sub_m256d(a, b)
    }
    #[inline(always)]
    pub fn mul(a: Repr, b: Repr) -> Repr {
        mul_m256d(a, b)
    }
    #[inline(always)]
    pub fn div(a: Repr, b: Repr) -> Repr {
        div_m256d(a, b)
    }
    #[inline(always)]
    pub fn sqrt(a: Repr) -> Repr {
        sqrt_m256d(a)
    }
    /// Sign bits flipped (what `-x` does per lane).
    #[inline(always)]
    pub fn neg(a: Repr) -> Repr {
        bitxor_m256d(a, set_splat_m256d(-0.0))
    }
    /// `a·b + c` as [`crate::math::fma`] computes it in this build.
    #[inline(always)]
    pub fn fma_build(a: Repr, b: Repr, c: Repr) -> Repr {
        #[cfg(target_feature = "fma")]
        {
            fused_mul_add_m256d(a, b, c)
        }
        #[cfg(not(target_feature = "fma"))]
        {
            add_m256d(mul_m256d(a, b), c)
        }
    }
    /// Bit `k` set where lane `k` is greater than zero (ordered: false for NaN).
    #[inline(always)]
    pub fn positive(a: Repr) -> u8 {
        let gt = cmp_op_mask_m256d::<{ cmp_op!(GreaterThanOrdered) }>(a, zeroed_m256d());
        move_mask_m256d(gt) as u8
    }
    /// Bit `k` set where lane `k` is finite.
    #[inline(always)]
    pub fn finite(a: Repr) -> u8 {
        let abs = bitandnot_m256d(set_splat_m256d(-0.0), a);
        let lt =
            cmp_op_mask_m256d::<{ cmp_op!(LessThanOrdered) }>(abs, set_splat_m256d(f64::INFINITY));
        move_mask_m256d(lt) as u8
    }
    /// The 4 × 4 transpose: lane `j` of output `k` is lane `k` of input `j`.
    #[inline(always)]
    pub fn transpose(r: [Repr; 4]) -> [Repr; 4] {
        let (t0, t1) = (unpack_lo_m256d(r[0], r[1]), unpack_hi_m256d(r[0], r[1]));
        let (t2, t3) = (unpack_lo_m256d(r[2], r[3]), unpack_hi_m256d(r[2], r[3]));
        [
            permute2z_m256d::<0x20>(t0, t2),
            permute2z_m256d::<0x20>(t1, t3),
            permute2z_m256d::<0x31>(t0, t2),
            permute2z_m256d::<0x31>(t1, t3),
        ]
    }
}

#[cfg(all(target_arch = "x86_64", not(target_feature = "avx")))]
mod imp {
    use safe_arch::*;

    pub type Repr = [m128d; 2];

    #[inline(always)]
    fn pair(f: impl Fn(m128d, m128d) -> m128d, a: Repr, b: Repr) -> Repr {
        [f(a[0], b[0]), f(a[1], b[1])]
    }
    #[inline(always)]
    pub fn new(x: [f64; 4]) -> Repr {
        [
            m128d::from_array([x[0], x[1]]),
            m128d::from_array([x[2], x[3]]),
        ]
    }
    #[inline(always)]
    pub fn splat(x: f64) -> Repr {
        [set_splat_m128d(x); 2]
    }
    #[inline(always)]
    pub fn array(r: Repr) -> [f64; 4] {
        let ([a, b], [c, d]) = (r[0].to_array(), r[1].to_array());
        [a, b, c, d]
    }
    #[inline(always)]
    pub fn add(a: Repr, b: Repr) -> Repr {
        pair(add_m128d, a, b)
    }
    #[inline(always)]
    pub fn sub(a: Repr, b: Repr) -> Repr {
        pair(sub_m128d, a, b)
    }
    #[inline(always)]
    pub fn mul(a: Repr, b: Repr) -> Repr {
        pair(mul_m128d, a, b)
    }
    #[inline(always)]
    pub fn div(a: Repr, b: Repr) -> Repr {
        pair(div_m128d, a, b)
    }
    #[inline(always)]
    pub fn sqrt(a: Repr) -> Repr {
        a.map(sqrt_m128d)
    }
    /// Sign bits flipped (what `-x` does per lane).
    #[inline(always)]
    pub fn neg(a: Repr) -> Repr {
        a.map(|x| bitxor_m128d(x, set_splat_m128d(-0.0)))
    }
    /// `a·b + c` as [`crate::math::fma`] computes it in this build (no FMA: two roundings).
    #[inline(always)]
    pub fn fma_build(a: Repr, b: Repr, c: Repr) -> Repr {
        add(mul(a, b), c)
    }
    /// Bit `k` set where lane `k` is greater than zero (ordered: false for NaN).
    #[inline(always)]
    pub fn positive(a: Repr) -> u8 {
        let gt = |x| move_mask_m128d(cmp_gt_mask_m128d(x, zeroed_m128d())) as u8;
        gt(a[0]) | gt(a[1]) << 2
    }
    /// Bit `k` set where lane `k` is finite.
    #[inline(always)]
    pub fn finite(a: Repr) -> u8 {
        let lt = |x| {
            let abs = bitandnot_m128d(set_splat_m128d(-0.0), x);
            move_mask_m128d(cmp_lt_mask_m128d(abs, set_splat_m128d(f64::INFINITY))) as u8
        };
        lt(a[0]) | lt(a[1]) << 2
    }
    /// The 4 × 4 transpose: lane `j` of output `k` is lane `k` of input `j`.
    #[inline(always)]
    pub fn transpose(r: [Repr; 4]) -> [Repr; 4] {
        let (lo, hi) = (unpack_low_m128d, unpack_high_m128d);
        [
            [lo(r[0][0], r[1][0]), lo(r[2][0], r[3][0])],
            [hi(r[0][0], r[1][0]), hi(r[2][0], r[3][0])],
            [lo(r[0][1], r[1][1]), lo(r[2][1], r[3][1])],
            [hi(r[0][1], r[1][1]), hi(r[2][1], r[3][1])],
        ]
    }
}

#[cfg(not(target_arch = "x86_64"))]
mod imp {
    pub type Repr = [f64; 4];

    #[inline(always)]
    fn zip(f: impl Fn(f64, f64) -> f64, a: Repr, b: Repr) -> Repr {
        core::array::from_fn(|k| f(a[k], b[k]))
    }
    #[inline(always)]
    pub fn new(x: [f64; 4]) -> Repr {
        x
    }
    #[inline(always)]
    pub fn splat(x: f64) -> Repr {
        [x; 4]
    }
    #[inline(always)]
    pub fn array(r: Repr) -> [f64; 4] {
        r
    }
    #[inline(always)]
    pub fn add(a: Repr, b: Repr) -> Repr {
        zip(|a, b| a + b, a, b)
    }
    #[inline(always)]
    pub fn sub(a: Repr, b: Repr) -> Repr {
        zip(|a, b| a - b, a, b)
    }
    #[inline(always)]
    pub fn mul(a: Repr, b: Repr) -> Repr {
        zip(|a, b| a * b, a, b)
    }
    #[inline(always)]
    pub fn div(a: Repr, b: Repr) -> Repr {
        zip(|a, b| a / b, a, b)
    }
    #[inline(always)]
    pub fn sqrt(a: Repr) -> Repr {
        a.map(f64::sqrt)
    }
    #[inline(always)]
    pub fn neg(a: Repr) -> Repr {
        a.map(|x| -x)
    }
    #[inline(always)]
    pub fn fma_build(a: Repr, b: Repr, c: Repr) -> Repr {
        core::array::from_fn(|k| crate::math::fma(a[k], b[k], c[k]))
    }
    #[inline(always)]
    pub fn positive(a: Repr) -> u8 {
        (0..4).fold(0, |m, k| m | ((a[k] > 0.0) as u8) << k)
    }
    #[inline(always)]
    pub fn finite(a: Repr) -> u8 {
        (0..4).fold(0, |m, k| m | (a[k].is_finite() as u8) << k)
    }
    #[inline(always)]
    pub fn transpose(r: [Repr; 4]) -> [Repr; 4] {
        core::array::from_fn(|k| [r[0][k], r[1][k], r[2][k], r[3][k]])
    }
}

pub use imp::*;
