//! Pieces the closed-loop set-ups share (`panda_scenario.rs`, `identification.rs`, and the
//! workspace tests `default_gains.rs` and `panda_barriers.rs`, by `#[path]`): the
//! minimum-jerk reaches of their references and NFTSM gains from elgen's settings.

#![allow(dead_code)]

use elgen_runtime::{NftsmGains, ReferenceSample, Vector};

/// Quintic (minimum-jerk) blend from 0 to 1 over `[0, t1]`: value, rate, acceleration.
pub fn blend(t: f64, t1: f64) -> (f64, f64, f64) {
    if t >= t1 {
        return (1.0, 0.0, 0.0);
    }
    let s = (t / t1).max(0.0);
    let p = s * s * s * (10.0 - 15.0 * s + 6.0 * s * s);
    let v = 30.0 * s * s * (1.0 - s) * (1.0 - s) / t1;
    let a = 60.0 * s * (1.0 - s) * (1.0 - 2.0 * s) / (t1 * t1);
    (p, v, a)
}

/// The reference at `t` of reaches from `start` through `targets` (pose, duration of the
/// move to it, of the hold after it [s]): a blend from the previous target to the next,
/// then a hold; at rest on the last target after the last hold.
pub fn reaches<const N: usize>(
    start: [f64; N],
    targets: &[([f64; N], f64, f64)],
    t: f64,
) -> ReferenceSample<N> {
    let mut from = Vector::<N>::from(start);
    let mut begin = 0.0;
    for &(to, move_time, hold) in targets {
        let to = Vector::<N>::from(to);
        if t < begin + move_time + hold {
            let (p, v, a) = blend(t - begin, move_time);
            return ReferenceSample {
                q: from + (to - from) * p,
                qd: (to - from) * v,
                qdd: (to - from) * a,
            };
        }
        from = to;
        begin += move_time + hold;
    }
    ReferenceSample::at_rest(from)
}

/// The runtime's NFTSM gains from elgen's settings (`elgen::gains::nftsm_settings`, what
/// the generated controller crate uses).
pub fn nftsm_gains<const N: usize>(s: &elgen::gains::NftsmSettings) -> NftsmGains<N> {
    let v = |x: &[f64]| Vector::<N>::from_column_slice(x);
    NftsmGains {
        lambda1: v(&s.lambda1),
        lambda2: v(&s.lambda2),
        gamma1: v(&s.gamma1),
        gamma2: v(&s.gamma2),
        m1: v(&s.m1),
        m2: v(&s.m2),
        delta: s.delta,
        b: s.b,
    }
}
