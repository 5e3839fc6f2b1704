//! Figures of merit computed from simulation logs.

use crate::sim::Log;

/// First time after which `value(i) < threshold` holds for every later tick, or `None`
/// when the last tick is not below the threshold.
pub fn settle_time(t: &[f64], value: impl Fn(usize) -> f64, threshold: f64) -> Option<f64> {
    let n = t.len();
    if n == 0 || !(value(n - 1) < threshold) {
        return None;
    }
    let mut i = n - 1;
    while i > 0 && value(i - 1) < threshold {
        i -= 1;
    }
    Some(t[i])
}

/// Time after which `‖s‖ < threshold` for good.
pub fn surface_reaching_time<const N: usize>(log: &Log<N>, threshold: f64) -> Option<f64> {
    settle_time(&log.t, |i| log.s[i].norm(), threshold)
}

/// Time after which `‖q − q_d‖ < threshold` for good.
pub fn tracking_settle_time<const N: usize>(log: &Log<N>, threshold: f64) -> Option<f64> {
    settle_time(&log.t, |i| (log.q[i] - log.q_ref[i]).norm(), threshold)
}

/// Largest `|q_i − q_d,i|` over ticks with `t0 ≤ t ≤ t1`.
pub fn max_abs_error<const N: usize>(log: &Log<N>, t0: f64, t1: f64) -> f64 {
    window(log, t0, t1)
        .map(|i| (log.q[i] - log.q_ref[i]).amax())
        .fold(0.0, f64::max)
}

/// Smallest value of barrier column `k`.
pub fn min_h<const N: usize>(log: &Log<N>, k: usize) -> f64 {
    log.h[k].iter().copied().fold(f64::INFINITY, f64::min)
}

/// Largest `|τ_i|` over `[t0, t1]`.
pub fn max_abs_torque<const N: usize>(log: &Log<N>, t0: f64, t1: f64) -> f64 {
    window(log, t0, t1)
        .map(|i| log.tau[i].amax())
        .fold(0.0, f64::max)
}

/// Torque ripple over `[t0, t1]`: the largest `|τ_i − τ̄_i|` where `τ̄` is the centred
/// moving average over `width` seconds. Chattering shows as a large ripple.
pub fn torque_ripple<const N: usize>(log: &Log<N>, t0: f64, t1: f64, width: f64) -> f64 {
    if log.len() < 2 {
        return 0.0;
    }
    let dt = log.t[1] - log.t[0];
    let half = ((0.5 * width / dt).round() as usize).max(1);
    let n = log.len();
    // Prefix sums per joint.
    let mut prefix = vec![crate::Vector::<N>::zeros(); n + 1];
    for i in 0..n {
        prefix[i + 1] = prefix[i] + log.tau[i];
    }
    window(log, t0, t1)
        .map(|i| {
            let (a, b) = (i.saturating_sub(half), (i + half + 1).min(n));
            let mean = (prefix[b] - prefix[a]) / (b - a) as f64;
            (log.tau[i] - mean).amax()
        })
        .fold(0.0, f64::max)
}

/// Whether any value in the log is NaN or infinite.
pub fn has_non_finite<const N: usize>(log: &Log<N>) -> bool {
    let vecs = [&log.q, &log.qd, &log.tau, &log.s];
    vecs.iter()
        .any(|v| v.iter().any(|x| x.iter().any(|y| !y.is_finite())))
        || log.rho.iter().any(|x| !x.is_finite())
        || log.h.iter().any(|c| c.iter().any(|x| !x.is_finite()))
}

/// Number of ticks whose filter status code equals `code`.
pub fn status_count<const N: usize>(log: &Log<N>, code: u8) -> usize {
    log.status.iter().filter(|&&s| s == code).count()
}

fn window<const N: usize>(log: &Log<N>, t0: f64, t1: f64) -> impl Iterator<Item = usize> + '_ {
    (0..log.len()).filter(move |&i| log.t[i] >= t0 - 1e-12 && log.t[i] <= t1 + 1e-12)
}
