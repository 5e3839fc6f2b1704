//! The closed-form solutions of the filter's QP `min ½‖u − τ‖²` s.t. `a_i·u + b_i ≥ 0`
//! without torque limits, for one and for two conditions.

use crate::dynamics::Vector;

/// The projection of `tau` onto the half-space `a·u + b ≥ 0`,
/// `u = τ + max(0, −(a·τ + b)) a / ‖a‖²`, for a `tau` that violates it. `None` when
/// `a = 0` (no input can act) or the result is not finite.
pub(super) fn one_constraint<const N: usize>(
    (a, b): (Vector<N>, f64),
    tau: &Vector<N>,
) -> Option<Vector<N>> {
    let aa = a.norm_squared();
    let violation = -(a.dot(tau) + b);
    let u = tau + a * (violation / aa);
    (aa > 0.0 && crate::control::all_finite(&u)).then_some(u)
}

/// The exact solution for two conditions, by enumerating the active sets (KKT conditions
/// of the convex QP): project onto one condition when that satisfies the other (to
/// `tolerance · (1 + |b|)`), else onto both (the 2×2 Gram system) when both multipliers
/// are non-negative. `None` when neither applies (parallel or infeasible conditions): the
/// caller then solves with clarabel, which also handles the relaxed fallback.
pub(super) fn two_constraints<const N: usize>(
    [(a1, b1), (a2, b2)]: [(Vector<N>, f64); 2],
    tau: &Vector<N>,
    tolerance: f64,
) -> Option<Vector<N>> {
    let (v1, v2) = (-(a1.dot(tau) + b1), -(a2.dot(tau) + b2));
    let (g11, g12, g22) = (a1.norm_squared(), a1.dot(&a2), a2.norm_squared());
    let tol = |b: f64| tolerance * (1.0 + b.abs());
    let ok = |u: &Vector<N>| crate::control::all_finite(u);
    // one constraint active
    if v1 > 0.0 && g11 > 0.0 {
        let u = tau + a1 * (v1 / g11);
        if a2.dot(&u) + b2 >= -tol(b2) && ok(&u) {
            return Some(u);
        }
    }
    if v2 > 0.0 && g22 > 0.0 {
        let u = tau + a2 * (v2 / g22);
        if a1.dot(&u) + b1 >= -tol(b1) && ok(&u) {
            return Some(u);
        }
    }
    // both active: [g11 g12; g12 g22] λ = v, λ ≥ 0
    let det = g11 * g22 - g12 * g12;
    if !(det > 1e-12 * g11 * g22) {
        return None;
    }
    let l1 = (g22 * v1 - g12 * v2) / det;
    let l2 = (g11 * v2 - g12 * v1) / det;
    if l1 >= 0.0 && l2 >= 0.0 {
        let u = tau + a1 * l1 + a2 * l2;
        if ok(&u) {
            return Some(u);
        }
    }
    None
}
