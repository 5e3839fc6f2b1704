//! Sines and cosines in `f32` lanes, for [`super::F32x8`] values: Cephes' `sinf`/`cosf`
//! polynomials in the structure of [`crate::math::sin_cos_lanes_with`] (branch-free
//! quadrant, signs by bit masks), in plain lanes and, in builds for AVX2 and FMA, in the
//! vector instructions themselves.

use super::f32x8::fma32;
#[cfg(all(
    target_arch = "x86_64",
    target_feature = "avx2",
    target_feature = "fma"
))]
use super::f32x8::Splats32;
use crate::isa::Arith;

/// Beyond this |x| (or for a NaN) [`sin_cos_lanes`] computes a group in `f64`: below it
/// the quadrant `y` is under 2¹², where the products of `y` with the first two parts of
/// π/2 (8 and 11 significant bits) are exact, so the reduction loses nothing without FMA
/// either.
pub const SIN_COS_F32_LIMIT: f32 = 6000.0;

const TWO_OVER_PI: f32 = core::f32::consts::FRAC_2_PI;
/// `x + 1.5 · 2²³` rounds `x` (below 2²²) to an integer, the low mantissa bits.
const MAGIC: f32 = 12582912.0;
/// π/2 in three parts (Cephes' `sinf`, doubled): the first two with few enough bits that
/// their products with the quadrant are exact.
const P1: f32 = 1.5703125;
#[allow(clippy::excessive_precision)]
const P2: f32 = 4.837512969970703125e-4;
#[allow(clippy::excessive_precision)]
const P3: f32 = 7.54978995489188216e-8;
/// Cephes' `sinf` and `cosf` coefficients on [−π/4, π/4].
#[allow(clippy::excessive_precision)]
const SIN: [f32; 3] = [-1.6666654611e-1, 8.3321608736e-3, -1.9515295891e-4];
#[allow(clippy::excessive_precision)]
const COS: [f32; 3] = [
    4.166664568298827e-2,
    -1.388731625493765e-3,
    2.443315711809948e-5,
];

/// Sines and cosines of `N` `f32` lanes with the arithmetic `A` (the structure of
/// [`crate::math::sin_cos_lanes_with`], with Cephes' `sinf`/`cosf` polynomials): within
/// 2 ulp of `f32` of the exact sine and cosine of each lane. A group with a lane of
/// |x| ≥ [`SIN_COS_F32_LIMIT`] or not finite is computed in `f64` and rounded.
#[inline(always)]
pub fn sin_cos_lanes<A: Arith, const N: usize>(x: [f32; N]) -> ([f32; N], [f32; N]) {
    if !x
        .iter()
        .fold(true, |ok, v| ok & (v.abs() < SIN_COS_F32_LIMIT))
    {
        return sin_cos_wide(x);
    }
    const SIGN: u32 = 0x8000_0000;
    let fma = fma32::<A>;
    let (mut s, mut c) = ([0.0; N], [0.0; N]);
    for i in 0..N {
        let xa = x[i].abs();
        let ym = fma(xa, TWO_OVER_PI, MAGIC);
        let q = ym.to_bits();
        let y = ym - MAGIC;
        let r = fma(-y, P3, fma(-y, P2, fma(-y, P1, xa)));
        let r2 = r * r;
        let ps = fma(r * r2, fma(fma(SIN[2], r2, SIN[1]), r2, SIN[0]), r);
        let pc = fma(
            r2 * r2,
            fma(fma(COS[2], r2, COS[1]), r2, COS[0]),
            fma(-0.5, r2, 1.0),
        );
        let swap = 0u32.wrapping_sub(q & 1);
        let (psb, pcb) = (ps.to_bits(), pc.to_bits());
        let sin1 = (pcb & swap) | (psb & !swap);
        let cos1 = (psb & swap) | (pcb & !swap);
        let sign_sin = ((q << 30) ^ x[i].to_bits()) & SIGN;
        let sign_cos = ((q.wrapping_add(1) & 2) << 30) & SIGN;
        s[i] = f32::from_bits(sin1 ^ sign_sin);
        c[i] = f32::from_bits(cos1 ^ sign_cos);
    }
    (s, c)
}

/// [`sin_cos_lanes`] with the AVX2 and FMA instructions: the same operations in the same
/// order (so the same bits), the quadrant's bits moved into the sign bit by shifts to
/// drive the blends and the signs, the constants memory operands from an opaque table.
#[cfg(all(
    target_arch = "x86_64",
    target_feature = "avx2",
    target_feature = "fma"
))]
pub(super) mod avx2 {
    use super::*;
    use safe_arch::*;

    /// The constants at the `I_` positions.
    static TABLE: Splats32<13> = Splats32::new([
        TWO_OVER_PI as f64,
        MAGIC as f64,
        P1 as f64,
        P2 as f64,
        P3 as f64,
        -0.5,
        1.0,
        SIN[0] as f64,
        SIN[1] as f64,
        SIN[2] as f64,
        COS[0] as f64,
        COS[1] as f64,
        COS[2] as f64,
    ]);
    const I_SIN: usize = 7;
    const I_COS: usize = 10;

    /// The sines and cosines of the lanes of `v`, `None` where a lane is out of range.
    #[inline(always)]
    pub(in crate::batch) fn sin_cos_n<const K: usize>(
        v: [m256; K],
    ) -> Option<([m256; K], [m256; K])> {
        let sign = set_splat_m256(-0.0);
        let limit = set_splat_m256(SIN_COS_F32_LIMIT);
        let in_range = |x: m256| {
            let xa = bitandnot_m256(sign, x);
            move_mask_m256(cmp_op_mask_m256::<{ cmp_op!(LessThanOrdered) }>(xa, limit)) == 0xff
        };
        if !v.iter().fold(true, |ok, &x| ok & in_range(x)) {
            return None;
        }
        let t = TABLE.opaque();
        let k = |j: usize| load_unaligned_m256(t.lanes(j));
        let fma = fused_mul_add_m256;
        let (mut s, mut c) = ([sign; K], [sign; K]);
        for i in 0..K {
            let xa = bitandnot_m256(sign, v[i]);
            let ym = fma(xa, k(0), k(1));
            let y = sub_m256(ym, k(1));
            let r = fused_mul_neg_add_m256(y, k(2), xa);
            let r = fused_mul_neg_add_m256(y, k(3), r);
            let r = fused_mul_neg_add_m256(y, k(4), r);
            let r2 = mul_m256(r, r);
            let ps_poly = fma(fma(k(I_SIN + 2), r2, k(I_SIN + 1)), r2, k(I_SIN));
            let ps = fma(mul_m256(r, r2), ps_poly, r);
            let pc_poly = fma(fma(k(I_COS + 2), r2, k(I_COS + 1)), r2, k(I_COS));
            let pc = fma(mul_m256(r2, r2), pc_poly, fma(k(5), r2, k(6)));
            let q = cast_to_m256i_from_m256(ym);
            let bits = cast_to_m256_from_m256i;
            let odd = bits(shl_imm_u32_m256i::<31>(q));
            let (sin1, cos1) = (
                blend_varying_m256(ps, pc, odd),
                blend_varying_m256(pc, ps, odd),
            );
            let sign_sin = bitand_m256(bitxor_m256(bits(shl_imm_u32_m256i::<30>(q)), v[i]), sign);
            let q1 = add_i32_m256i(q, set_splat_i32_m256i(1));
            let sign_cos = bitand_m256(bits(shl_imm_u32_m256i::<30>(q1)), sign);
            s[i] = bitxor_m256(sin1, sign_sin);
            c[i] = bitxor_m256(cos1, sign_cos);
        }
        Some((s, c))
    }
}

/// [`sin_cos_lanes`] in `f64`, rounded (a group with a lane out of range).
#[cold]
#[inline(never)]
fn sin_cos_wide<const N: usize>(x: [f32; N]) -> ([f32; N], [f32; N]) {
    let (mut s, mut c) = ([0.0; N], [0.0; N]);
    for i in 0..N {
        let (si, ci) = f64::from(x[i]).sin_cos();
        (s[i], c[i]) = (si as f32, ci as f32);
    }
    (s, c)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::batch::F32x8;
    use crate::isa::{Fused, Portable};

    #[test]
    fn sines_and_cosines_within_two_ulp() {
        // the f32 angle's exact sine and cosine, from f64 (whose error is far below)
        let mut worst: f64 = 0.0;
        let mut x: f32 = -100.0;
        let mut group = [0.0f32; 8];
        let mut n = 0;
        while x < 100.0 {
            group[n % 8] = x;
            n += 1;
            if n % 8 == 0 {
                for (s, c) in [
                    sin_cos_lanes::<Portable, 8>(group),
                    sin_cos_lanes::<Fused, 8>(group),
                ] {
                    for k in 0..8 {
                        let (es, ec) = f64::from(group[k]).sin_cos();
                        // error in ulp of f32 at the result (at least 2⁻³²: near a zero
                        // the reduction's absolute error, below 2⁻⁴⁰, is what is left)
                        let ulp =
                            |e: f64| (e.abs().log2().floor() - 23.0).exp2().max(2f64.powi(-32));
                        let err = |got: f32, e: f64| (f64::from(got) - e).abs() / ulp(e);
                        worst = worst.max(err(s[k], es)).max(err(c[k], ec));
                    }
                }
            }
            x += 0.000_731;
        }
        eprintln!("worst {worst} ulp");
        assert!(worst <= 2.0, "worst {worst} ulp");
        // several registers at once (the AVX2 instructions in such builds) are the plain
        // lanes, bit for bit, also where one register falls back
        let regs = [
            F32x8::new([0.1, -2.0, 3.0, 1e-3, 6.0, -100.0, 0.7, 1.5]),
            F32x8::new([5e3, -0.0, 2.5, -3.3, 1e4, 0.2, 0.3, 0.4]),
        ];
        let bits = |v: F32x8| v.to_array().map(f32::to_bits);
        for x in [regs, [regs[0], regs[0]]] {
            let (s, c) = F32x8::sin_cos_n::<Fused, 2>(x);
            for i in 0..2 {
                let (ps, pc) = sin_cos_lanes::<Fused, 8>(x[i].to_array());
                assert_eq!(
                    (bits(s[i]), bits(c[i])),
                    (ps.map(f32::to_bits), pc.map(f32::to_bits))
                );
            }
        }
        // out of range and NaN lanes: computed in f64
        let (s, c) = sin_cos_lanes::<Portable, 2>([1e5, f32::NAN]);
        assert_eq!((s[0], c[0]), ((1e5f64).sin() as f32, (1e5f64).cos() as f32));
        assert!(s[1].is_nan() && c[1].is_nan());
    }
}
