//! The filter's QP by the exact dense active-set solver of [`crate::qp`].

use super::TorqueLimits;
use crate::dynamics::Vector;
use crate::qp::{ActiveSetError, WarmStart};

/// Largest number of barrier conditions the dense active-set solver takes (torque limits
/// come on top, so up to `ACTIVE_SET_MAX_ROWS + 2N` rows); more go to clarabel. The
/// solver's cost is one scan of all rows per constraint it adds (`O(m N)`), plus `O(N²)`
/// per change of the active set; nothing in it grows with the row count but the scan.
pub const ACTIVE_SET_MAX_ROWS: usize = 64;

/// Tightening of each condition handed to the active-set solver, relative to the size of
/// its terms: `a·u + b ≥ ACTIVE_SET_SHIFT (1 + |b| + ‖a‖ ‖τ‖)`, so that the exact solution,
/// which lies on the active conditions, satisfies `a·u + b ≥ 0` after rounding (and after
/// clamping to the limits). Far below clarabel's own accuracy (1e-8).
pub(super) const ACTIVE_SET_SHIFT: f64 = 1e-12;

/// Fills `shift` with the tightening of each of `rows` for `tau`, times `factor`.
pub(super) fn fill_shift<const N: usize>(
    rows: &[(Vector<N>, f64)],
    tau: &Vector<N>,
    factor: f64,
    shift: &mut [f64],
) {
    let tn = tau.norm();
    for ((a, b), s) in rows.iter().zip(shift.iter_mut()) {
        *s = factor * ACTIVE_SET_SHIFT * (1.0 + b.abs() + a.norm() * tn);
    }
}

/// The exact solution of `min ½‖u − τ‖²` s.t. `a·u + b ≥ shift` for `rows` and `limits`,
/// clamped to the limits, warm-started from and updating `warm`. The caller checks the
/// conditions in floating point (and retries with a larger shift if rounding still
/// misses one).
///
/// # Errors
/// The solver's [`ActiveSetError`]; [`ActiveSetError::NonFinite`] also for a non-finite
/// solution.
pub(super) fn solve<const N: usize>(
    rows: &[(Vector<N>, f64)],
    shift: &[f64],
    tau: &Vector<N>,
    limits: Option<TorqueLimits<N>>,
    warm: &mut WarmStart<N>,
) -> Result<Vector<N>, ActiveSetError> {
    let lim = limits.as_ref().map(|l| (&l.lower, &l.upper));
    let sol = crate::qp::project(tau, rows, shift, lim, Some(warm))?;
    let u = limits.map_or(sol.u, |l| l.clamp(&sol.u));
    if !crate::control::all_finite(&u) {
        return Err(ActiveSetError::NonFinite);
    }
    Ok(u)
}
