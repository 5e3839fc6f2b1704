//! The registers of [`super::F32x8`] for the build's target: one AVX register, two SSE
//! registers, or eight `f32`; the same operations on each, and the conversions from and
//! to the registers of [`super::F64x4`].

#[cfg(all(target_arch = "x86_64", target_feature = "avx"))]
mod imp {
    use safe_arch::*;

    pub type Repr = m256;

    #[inline(always)]
    pub fn new(x: [f32; 8]) -> Repr {
        m256::from_array(x)
    }
    #[inline(always)]
    pub fn splat(x: f32) -> Repr {
        set_splat_m256(x)
    }
    #[inline(always)]
    pub fn array(r: Repr) -> [f32; 8] {
        r.to_array()
    }
    #[inline(always)]
    pub fn add(a: Repr, b: Repr) -> Repr {
        add_m256(a, b)
    }
    #[inline(always)]
    pub fn sub(a: Repr, b: Repr) -> Repr {
        sub_m256(a, b)
    }
    #[inline(always)]
    pub fn mul(a: Repr, b: Repr) -> Repr {
        mul_m256(a, b)
    }
    #[inline(always)]
    pub fn div(a: Repr, b: Repr) -> Repr {
        div_m256(a, b)
    }
    #[inline(always)]
    pub fn sqrt(a: Repr) -> Repr {
        sqrt_m256(a)
    }
    #[inline(always)]
    pub fn neg(a: Repr) -> Repr {
        bitxor_m256(a, set_splat_m256(-0.0))
    }
    #[inline(always)]
    pub fn fma_build(a: Repr, b: Repr, c: Repr) -> Repr {
        #[cfg(target_feature = "fma")]
        {
            fused_mul_add_m256(a, b, c)
        }
        #[cfg(not(target_feature = "fma"))]
        {
            add_m256(mul_m256(a, b), c)
        }
    }
    #[inline(always)]
    pub fn positive(a: Repr) -> u8 {
        let gt = cmp_op_mask_m256::<{ cmp_op!(GreaterThanOrdered) }>(a, zeroed_m256());
        move_mask_m256(gt) as u8
    }
    #[inline(always)]
    pub fn finite(a: Repr) -> u8 {
        let abs = bitandnot_m256(set_splat_m256(-0.0), a);
        let lt =
            cmp_op_mask_m256::<{ cmp_op!(LessThanOrdered) }>(abs, set_splat_m256(f32::INFINITY));
        move_mask_m256(lt) as u8
    }
    /// Lanes 0–3 and 4–7 widened to `f64`.
    #[inline(always)]
    pub fn widen(a: Repr) -> [m256d; 2] {
        [
            convert_to_m256d_from_m128(cast_to_m128_from_m256(a)),
            convert_to_m256d_from_m128(extract_m128_from_m256::<1>(a)),
        ]
    }
    /// The lanes of `lo` and then of `hi`, rounded to `f32`.
    #[inline(always)]
    pub fn narrow(lo: m256d, hi: m256d) -> Repr {
        set_m128_m256(
            convert_to_m128_from_m256d(hi),
            convert_to_m128_from_m256d(lo),
        )
    }
}

#[cfg(all(target_arch = "x86_64", not(target_feature = "avx")))]
mod imp {
    use safe_arch::*;

    pub type Repr = [m128; 2];

    #[inline(always)]
    fn pair(f: impl Fn(m128, m128) -> m128, a: Repr, b: Repr) -> Repr {
        [f(a[0], b[0]), f(a[1], b[1])]
    }
    #[inline(always)]
    pub fn new(x: [f32; 8]) -> Repr {
        [
            m128::from_array([x[0], x[1], x[2], x[3]]),
            m128::from_array([x[4], x[5], x[6], x[7]]),
        ]
    }
    #[inline(always)]
    pub fn splat(x: f32) -> Repr {
        [set_splat_m128(x); 2]
    }
    #[inline(always)]
    pub fn array(r: Repr) -> [f32; 8] {
        let ([a, b, c, d], [e, f, g, h]) = (r[0].to_array(), r[1].to_array());
        [a, b, c, d, e, f, g, h]
    }
    #[inline(always)]
    pub fn add(a: Repr, b: Repr) -> Repr {
        pair(add_m128, a, b)
    }
    #[inline(always)]
    pub fn sub(a: Repr, b: Repr) -> Repr {
        pair(sub_m128, a, b)
    }
    #[inline(always)]
    pub fn mul(a: Repr, b: Repr) -> Repr {
        pair(mul_m128, a, b)
    }
    #[inline(always)]
    pub fn div(a: Repr, b: Repr) -> Repr {
        pair(div_m128, a, b)
    }
    #[inline(always)]
    pub fn sqrt(a: Repr) -> Repr {
        a.map(sqrt_m128)
    }
    #[inline(always)]
    pub fn neg(a: Repr) -> Repr {
        a.map(|x| bitxor_m128(x, set_splat_m128(-0.0)))
    }
    #[inline(always)]
    pub fn fma_build(a: Repr, b: Repr, c: Repr) -> Repr {
        add(mul(a, b), c)
    }
    #[inline(always)]
    pub fn positive(a: Repr) -> u8 {
        let gt = |x| move_mask_m128(cmp_gt_mask_m128(x, zeroed_m128())) as u8;
        gt(a[0]) | gt(a[1]) << 4
    }
    #[inline(always)]
    pub fn finite(a: Repr) -> u8 {
        let lt = |x| {
            let abs = bitandnot_m128(set_splat_m128(-0.0), x);
            move_mask_m128(cmp_lt_mask_m128(abs, set_splat_m128(f32::INFINITY))) as u8
        };
        lt(a[0]) | lt(a[1]) << 4
    }
    /// Lanes 0–3 and 4–7 widened to `f64`.
    #[inline(always)]
    pub fn widen(a: Repr) -> [[m128d; 2]; 2] {
        let w = |x: m128| {
            [
                convert_to_m128d_from_lower2_m128(x),
                convert_to_m128d_from_lower2_m128(move_high_low_m128(x, x)),
            ]
        };
        [w(a[0]), w(a[1])]
    }
    /// The lanes of `lo` and then of `hi`, rounded to `f32`.
    #[inline(always)]
    pub fn narrow(lo: [m128d; 2], hi: [m128d; 2]) -> Repr {
        let n = |x: [m128d; 2]| {
            move_low_high_m128(
                convert_to_m128_from_m128d(x[0]),
                convert_to_m128_from_m128d(x[1]),
            )
        };
        [n(lo), n(hi)]
    }
}

#[cfg(not(target_arch = "x86_64"))]
mod imp {
    pub type Repr = [f32; 8];

    #[inline(always)]
    fn zip(f: impl Fn(f32, f32) -> f32, a: Repr, b: Repr) -> Repr {
        core::array::from_fn(|k| f(a[k], b[k]))
    }
    #[inline(always)]
    pub fn new(x: [f32; 8]) -> Repr {
        x
    }
    #[inline(always)]
    pub fn splat(x: f32) -> Repr {
        [x; 8]
    }
    #[inline(always)]
    pub fn array(r: Repr) -> [f32; 8] {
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
        a.map(f32::sqrt)
    }
    #[inline(always)]
    pub fn neg(a: Repr) -> Repr {
        a.map(|x| -x)
    }
    #[inline(always)]
    pub fn fma_build(a: Repr, b: Repr, c: Repr) -> Repr {
        core::array::from_fn(|k| super::super::fma_build(a[k], b[k], c[k]))
    }
    #[inline(always)]
    pub fn positive(a: Repr) -> u8 {
        (0..8).fold(0, |m, k| m | ((a[k] > 0.0) as u8) << k)
    }
    #[inline(always)]
    pub fn finite(a: Repr) -> u8 {
        (0..8).fold(0, |m, k| m | (a[k].is_finite() as u8) << k)
    }
    #[inline(always)]
    pub fn widen(a: Repr) -> [[f64; 4]; 2] {
        [
            core::array::from_fn(|k| f64::from(a[k])),
            core::array::from_fn(|k| f64::from(a[4 + k])),
        ]
    }
    #[inline(always)]
    pub fn narrow(lo: [f64; 4], hi: [f64; 4]) -> Repr {
        core::array::from_fn(|k| {
            if k < 4 {
                lo[k] as f32
            } else {
                hi[k - 4] as f32
            }
        })
    }
}

pub use imp::*;
