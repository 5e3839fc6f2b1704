//! Exact dense solver for the safety filter's QP: the Euclidean projection
//!
//! ```text
//! u* = argmin ½‖u − τ‖²   s.t.   a_i · u + b_i ≥ 0  (i < m),   lower ≤ u ≤ upper,
//! ```
//!
//! by the dual active-set method of Goldfarb and Idnani (Math. Programming 27, 1983) with
//! the Hessian `H = I`, so `J = L⁻ᵀ Q = Q` is orthogonal and the method needs no
//! factorization of `H`.
//!
//! Starting from the unconstrained minimum `u = τ` with no active constraint, each outer
//! step picks the most violated constraint (violation over `‖normal‖`) and moves primal
//! and dual variables together until it is satisfied, dropping active constraints whose
//! multipliers would become negative on the way. Every iterate is the exact minimum over
//! the constraints in its active set, so the method ends at the exact QP solution (up to
//! rounding) in finitely many steps, or proves the problem infeasible (a violated
//! constraint whose normal lies in the span of active ones with no multiplier left to
//! decrease). The active normals are kept as `J₁ R` (`J` orthogonal, `R` upper triangular),
//! updated by Givens rotations when a constraint is added or dropped: `O(N²)` work per
//! change, no allocation (`J`, `R` live on the stack).
//!
//! Torque-limit rows are handled as constraints with normals `±e_j` without storing them.

use crate::dynamics::{Matrix, Vector};

/// Why [`project`] returned no solution.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ActiveSetError {
    /// The constraints admit no `u` (certified by the dual step: a violated constraint
    /// whose normal lies in the span of active ones, with no multiplier to decrease).
    Infeasible,
    /// More steps than the iteration limit (does not happen for well-posed data; a guard
    /// against cycling in degenerate, rounding-dominated cases).
    IterationLimit,
    /// A non-finite value appeared.
    NonFinite,
}

/// The solution of [`project`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Solution<const N: usize> {
    /// The minimizer.
    pub u: Vector<N>,
    /// Number of active constraints at it.
    pub active: usize,
    /// Constraints added or dropped on the way (0: the start was optimal).
    pub changes: usize,
}

/// The active set of the previous solve, tried first by the next one (a warm start).
///
/// The dual method may add any violated constraint at each step; with a warm start it
/// adds the previous tick's active constraints first (in their order, each only if it is
/// violated at the current iterate), so that a tick whose active set did not change costs
/// those additions and one scan of all constraints, instead of one scan per addition.
/// The result is the same exact solution either way (the method's termination and
/// optimality do not depend on the order of additions). Constraint ids: barrier rows
/// `0..m`, then the lower limits `m..m+N`, the upper limits `m+N..m+2N`; a caller whose
/// row set changes should [`WarmStart::clear`] it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct WarmStart<const N: usize> {
    ids: [usize; N],
    len: usize,
}

impl<const N: usize> Default for WarmStart<N> {
    fn default() -> Self {
        Self {
            ids: [usize::MAX; N],
            len: 0,
        }
    }
}

impl<const N: usize> WarmStart<N> {
    /// The stored active set (constraint ids).
    pub fn ids(&self) -> &[usize] {
        &self.ids[..self.len]
    }

    /// Forgets the stored active set.
    pub fn clear(&mut self) {
        self.len = 0;
    }
}

/// Relative feasibility tolerance: a constraint counts as violated when
/// `c·u − d < −FEAS_TOL (1 + |d| + ‖c‖ ‖u‖)` (a few hundred ulps of the terms of the
/// product; the filter's caller tightens the conditions by more than this, see
/// `SafetyFilter`).
pub const FEAS_TOL: f64 = 1e-13;

/// Normals whose component outside the span of the active normals is below this fraction
/// of their length count as linearly dependent on them.
const DEP_TOL: f64 = 1e-12;

/// Constraint `k` of the problem: `c_k · u ≥ d_k`. `k < m`: general rows `c = a_k`,
/// `d = −b_k + shift_k`; `m + j`: `u_j ≥ lower_j`; `m + N + j`: `−u_j ≥ −upper_j`.
struct Problem<'a, const N: usize> {
    rows: &'a [(Vector<N>, f64)],
    shift: &'a [f64],
    limits: Option<(&'a Vector<N>, &'a Vector<N>)>,
}

impl<const N: usize> Problem<'_, N> {
    fn count(&self) -> usize {
        self.rows.len() + if self.limits.is_some() { 2 * N } else { 0 }
    }

    fn normal(&self, k: usize) -> Vector<N> {
        let m = self.rows.len();
        if k < m {
            self.rows[k].0
        } else {
            let j = (k - m) % N;
            let mut v = Vector::zeros();
            v[j] = if k - m < N { 1.0 } else { -1.0 };
            v
        }
    }

    fn normal_norm(&self, k: usize) -> f64 {
        if k < self.rows.len() {
            self.rows[k].0.norm()
        } else {
            1.0
        }
    }

    fn rhs(&self, k: usize) -> f64 {
        let m = self.rows.len();
        if k < m {
            -self.rows[k].1 + self.shift.get(k).copied().unwrap_or(0.0)
        } else {
            let (lower, upper) = self.limits.expect("box rows only with limits");
            let j = (k - m) % N;
            if k - m < N {
                lower[j]
            } else {
                -upper[j]
            }
        }
    }

    /// `c_k · u − d_k` and `d_k`.
    #[inline]
    fn slack(&self, k: usize, u: &Vector<N>) -> (f64, f64) {
        let m = self.rows.len();
        let d = self.rhs(k);
        let cu = if k < m {
            self.rows[k].0.dot(u)
        } else {
            let j = (k - m) % N;
            if k - m < N {
                u[j]
            } else {
                -u[j]
            }
        };
        (cu - d, d)
    }

    /// The scaled violation `(c_k·u − d_k)/‖c_k‖` of constraint `k` at `u` (`xn = ‖u‖`)
    /// when it is violated beyond [`FEAS_TOL`], else `None`; `Err` for a non-finite slack
    /// or a violated constraint with a zero normal (nothing can satisfy it).
    #[inline]
    fn violation(&self, k: usize, u: &Vector<N>, xn: f64) -> Result<Option<f64>, ActiveSetError> {
        let (s, d) = self.slack(k, u);
        if !s.is_finite() {
            return Err(ActiveSetError::NonFinite);
        }
        // necessary for a violation (the tolerance is at least this): most constraints
        // are decided without the normal's length
        if s >= -FEAS_TOL * (1.0 + d.abs()) {
            return Ok(None);
        }
        let cn = self.normal_norm(k);
        let tol = FEAS_TOL * (1.0 + d.abs() + cn * xn);
        if s >= -tol {
            Ok(None)
        } else if cn > 0.0 {
            Ok(Some(s / cn))
        } else {
            Err(ActiveSetError::Infeasible)
        }
    }
}

/// Solves `min ½‖u − τ‖²` s.t. `a_i·u + b_i ≥ shift_i` for the `rows = (a_i, b_i)` and,
/// with `limits = Some((lower, upper))`, `lower ≤ u ≤ upper`; `shift` has one entry per
/// row or is empty (no tightening). With `warm`, the previous active set is tried first
/// and the new one stored (see [`WarmStart`]).
///
/// `shift_i ≥ 0` tightens row `i` (the filter uses a tiny shift so that the returned
/// torque satisfies `a·u + b ≥ 0` in floating point, not only up to rounding).
///
/// No allocation: the factorization lives on the stack (`2 N²` numbers).
///
/// # Errors
/// [`ActiveSetError`]: infeasible constraints, the iteration guard, non-finite values.
pub fn project<const N: usize>(
    tau: &Vector<N>,
    rows: &[(Vector<N>, f64)],
    shift: &[f64],
    limits: Option<(&Vector<N>, &Vector<N>)>,
    mut warm: Option<&mut WarmStart<N>>,
) -> Result<Solution<N>, ActiveSetError> {
    debug_assert!(shift.is_empty() || shift.len() == rows.len());
    let p = Problem {
        rows,
        shift,
        limits,
    };
    let total = p.count();
    let max_iter = 8 * total + 4 * N + 16;
    let mut x = *tau;
    // Active set: constraint ids and multipliers, in the order of R's columns.
    let mut active = [usize::MAX; N];
    let mut mult = [0.0f64; N];
    let mut q = 0usize;
    let mut j = Matrix::<N>::identity();
    let mut r = Matrix::<N>::zeros();
    let mut iter = 0usize;
    let mut changes = 0usize;
    // the warm start's candidates, tried in order before the first scan
    let (warm_ids, warm_len) = match &warm {
        Some(w) => (w.ids, w.len),
        None => ([usize::MAX; N], 0),
    };
    let mut next_warm = 0usize;
    let is_active = |active: &[usize; N], q: usize, k: usize| active[..q].contains(&k);
    loop {
        // Step 1: a violated constraint — the next of the warm start's that is violated,
        // else the most violated one (scaled by its normal's length).
        let xn = x.norm();
        let mut chosen = None;
        while chosen.is_none() && next_warm < warm_len {
            let k = warm_ids[next_warm];
            next_warm += 1;
            if k < total && !is_active(&active, q, k) && p.violation(k, &x, xn)?.is_some() {
                chosen = Some(k);
            }
        }
        if chosen.is_none() {
            let mut worst = 0.0;
            for k in 0..total {
                if is_active(&active, q, k) {
                    continue;
                }
                if let Some(scaled) = p.violation(k, &x, xn)? {
                    if scaled < worst {
                        worst = scaled;
                        chosen = Some(k);
                    }
                }
            }
        }
        let Some(kp) = chosen else {
            if let Some(w) = warm.as_deref_mut() {
                w.ids = active;
                w.len = q;
            }
            return Ok(Solution {
                u: x,
                active: q,
                changes,
            });
        };
        let np = p.normal(kp);
        let np_norm = np.norm();
        let mut up = 0.0; // multiplier of the constraint being added
                          // Step 2: move until kp is satisfied (full step) or a multiplier hits 0 (drop).
        loop {
            iter += 1;
            if iter > max_iter {
                return Err(ActiveSetError::IterationLimit);
            }
            let d = j.tr_mul(&np);
            // z = J₂ J₂ᵀ n_p: primal direction; rv = R⁻¹ J₁ᵀ n_p: dual direction.
            let mut z = Vector::<N>::zeros();
            for c in q..N {
                z += j.column(c) * d[c];
            }
            let mut rv = [0.0f64; N];
            for i in (0..q).rev() {
                let mut s = d[i];
                for k in i + 1..q {
                    s -= r[(i, k)] * rv[k];
                }
                rv[i] = s / r[(i, i)];
            }
            let mut t1 = f64::INFINITY;
            let mut drop = usize::MAX;
            for i in 0..q {
                if rv[i] > 0.0 {
                    let ratio = mult[i] / rv[i];
                    if ratio < t1 {
                        t1 = ratio;
                        drop = i;
                    }
                }
            }
            let zz = z.norm_squared();
            let dependent = !(zz.sqrt() > DEP_TOL * np_norm);
            let t2 = if dependent {
                f64::INFINITY
            } else {
                -p.slack(kp, &x).0 / zz
            };
            let t = t1.min(t2);
            if !t.is_finite() {
                return if t.is_nan() {
                    Err(ActiveSetError::NonFinite)
                } else {
                    Err(ActiveSetError::Infeasible)
                };
            }
            for i in 0..q {
                mult[i] -= t * rv[i];
            }
            up += t;
            if !dependent {
                x += z * t;
            }
            changes += 1;
            if t2 <= t1 {
                // Full step: kp joins the active set.
                add_column(&mut j, &mut r, q, d);
                active[q] = kp;
                mult[q] = up;
                q += 1;
                break;
            }
            // Partial step: the constraint at `drop` leaves.
            drop_column(&mut j, &mut r, q, drop);
            for i in drop..q - 1 {
                active[i] = active[i + 1];
                mult[i] = mult[i + 1];
            }
            q -= 1;
            active[q] = usize::MAX;
            mult[q] = 0.0;
        }
        if !crate::control::all_finite(&x) {
            return Err(ActiveSetError::NonFinite);
        }
    }
}

/// Appends the normal with `d = Jᵀ n` as column `q` of `R`: rotations in the planes
/// `(c − 1, c)`, `c = N − 1 … q + 1`, zero `d[q + 1..]` and are applied to `J`'s columns.
fn add_column<const N: usize>(j: &mut Matrix<N>, r: &mut Matrix<N>, q: usize, mut d: Vector<N>) {
    for c in (q + 1..N).rev() {
        let (a, b) = (d[c - 1], d[c]);
        if b == 0.0 {
            continue;
        }
        let h = a.hypot(b);
        let (cs, sn) = (a / h, b / h);
        d[c - 1] = h;
        d[c] = 0.0;
        for i in 0..N {
            let (x, y) = (j[(i, c - 1)], j[(i, c)]);
            j[(i, c - 1)] = cs * x + sn * y;
            j[(i, c)] = -sn * x + cs * y;
        }
    }
    for i in 0..=q {
        r[(i, q)] = d[i];
    }
    for i in q + 1..N {
        r[(i, q)] = 0.0;
    }
}

/// Removes column `l` of the `q` active columns of `R`, restoring the triangle with
/// rotations in the row planes `(c, c + 1)`, applied to `J`'s columns as well.
fn drop_column<const N: usize>(j: &mut Matrix<N>, r: &mut Matrix<N>, q: usize, l: usize) {
    for c in l..q - 1 {
        for i in 0..N {
            r[(i, c)] = r[(i, c + 1)];
        }
    }
    for i in 0..N {
        r[(i, q - 1)] = 0.0;
    }
    for c in l..q.saturating_sub(1) {
        let (a, b) = (r[(c, c)], r[(c + 1, c)]);
        if b == 0.0 {
            continue;
        }
        let h = a.hypot(b);
        let (cs, sn) = (a / h, b / h);
        for k in c..q - 1 {
            let (x, y) = (r[(c, k)], r[(c + 1, k)]);
            r[(c, k)] = cs * x + sn * y;
            r[(c + 1, k)] = -sn * x + cs * y;
        }
        r[(c + 1, c)] = 0.0;
        for i in 0..N {
            let (x, y) = (j[(i, c)], j[(i, c + 1)]);
            j[(i, c)] = cs * x + sn * y;
            j[(i, c + 1)] = -sn * x + cs * y;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn projection_onto_box_is_clamping() {
        let tau = Vector::<3>::new(5.0, -7.0, 0.5);
        let (lo, hi) = (Vector::repeat(-1.0), Vector::repeat(1.0));
        let Solution { u, active: q, .. } =
            project(&tau, &[], &[], Some((&lo, &hi)), None).unwrap();
        assert_eq!(q, 2);
        assert!((u - Vector::<3>::new(1.0, -1.0, 0.5)).norm() < 1e-15);
    }

    #[test]
    fn half_space_projection() {
        // u1 + u2 ≥ 2 from the origin: (1, 1).
        let rows = [(Vector::<2>::new(1.0, 1.0), -2.0)];
        let Solution { u, active: q, .. } =
            project(&Vector::zeros(), &rows, &[], None, None).unwrap();
        assert_eq!(q, 1);
        assert!((u - Vector::<2>::new(1.0, 1.0)).norm() < 1e-15);
    }

    #[test]
    fn drop_happens_and_solution_is_exact() {
        // u1 ≥ 1, u1 + u2 ≥ 3, from τ = (0, 0): first u1 ≥ 1 is violated "more" after
        // scaling? (−1 vs −3/√2 = −2.12): the sum first → (1.5, 1.5), satisfies u1 ≥ 1.
        let rows = [
            (Vector::<2>::new(1.0, 0.0), -1.0),
            (Vector::<2>::new(1.0, 1.0), -3.0),
        ];
        let u = project(&Vector::zeros(), &rows, &[], None, None).unwrap().u;
        assert!((u - Vector::<2>::new(1.5, 1.5)).norm() < 1e-14, "{u}");
        // With u1 ≥ 2 the first is active too: (2, 1).
        let rows = [
            (Vector::<2>::new(1.0, 0.0), -2.0),
            (Vector::<2>::new(1.0, 1.0), -3.0),
        ];
        let Solution { u, active: q, .. } =
            project(&Vector::zeros(), &rows, &[], None, None).unwrap();
        assert_eq!(q, 2);
        assert!((u - Vector::<2>::new(2.0, 1.0)).norm() < 1e-14, "{u}");
        // u1 ≤ 0 with u1 ≥ 1: infeasible.
        let rows = [
            (Vector::<2>::new(-1.0, 0.0), 0.0),
            (Vector::<2>::new(1.0, 0.0), -1.0),
        ];
        assert_eq!(
            project(&Vector::zeros(), &rows, &[], None, None).map(|s| s.u),
            Err(ActiveSetError::Infeasible)
        );
    }
}
