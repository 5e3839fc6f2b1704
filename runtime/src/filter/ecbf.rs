//! ECBF gains and the condition `a · u + b ≥ 0` they make of one barrier's terms (paper
//! eq. 34, with the robust tightening; see the [module docs](super)).

use crate::barrier::{BarrierTerms, RelativeDegree};
use crate::control::{GainError, NominalState};
use crate::dynamics::Vector;

/// ECBF gains of one barrier, validated (Lemma 2: roots of the characteristic polynomial
/// negative real).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EcbfGains {
    k0: f64,
    k1: Option<f64>,
}

impl EcbfGains {
    /// Gains `K = [k0, k1]` for a relative-degree-2 barrier: `ḧ + k1 ḣ + k0 h ≥ 0`.
    ///
    /// # Errors
    /// [`GainError::EcbfRoots`] unless `λ² + k1 λ + k0` has negative real roots
    /// (`k0 > 0`, `k1 > 0`, `k1² ≥ 4 k0`).
    pub fn second_order(k0: f64, k1: f64) -> Result<Self, GainError> {
        if k0.is_finite() && k1.is_finite() && k0 > 0.0 && k1 > 0.0 && k1 * k1 >= 4.0 * k0 {
            Ok(Self { k0, k1: Some(k1) })
        } else {
            Err(GainError::EcbfRoots { k0, k1 })
        }
    }

    /// Gain `k0` for a relative-degree-1 barrier: `ḣ + k0 h ≥ 0` (root `−k0`, so `k0 > 0`).
    ///
    /// # Errors
    /// [`GainError::NotPositive`] or [`GainError::NotFinite`].
    pub fn first_order(k0: f64) -> Result<Self, GainError> {
        if !k0.is_finite() {
            return Err(GainError::NotFinite { name: "k0" });
        }
        if !(k0 > 0.0) {
            return Err(GainError::NotPositive {
                name: "k0",
                index: 0,
                value: k0,
            });
        }
        Ok(Self { k0, k1: None })
    }

    /// The paper's Table 1: `k0 = 600`, `k1 = 50` (roots −20 and −30).
    pub fn paper() -> Self {
        Self {
            k0: 600.0,
            k1: Some(50.0),
        }
    }

    /// `k0`.
    pub fn k0(&self) -> f64 {
        self.k0
    }

    /// `k1` (`None` for first-order gains).
    pub fn k1(&self) -> Option<f64> {
        self.k1
    }

    /// The relative degree these gains are for.
    pub fn relative_degree(&self) -> RelativeDegree {
        if self.k1.is_some() {
            RelativeDegree::Two
        } else {
            RelativeDegree::One
        }
    }
}

/// The condition `a · u + b ≥ 0` that `gains` make of one barrier's `terms` at velocity
/// `qd`, tightened by `‖∇h‖ rho` (pass `rho = 0` for the paper's filter), as
/// `(g, b, h, L_f h)` with `a = M0⁻¹ g` (`g = ∇h`, or `∂h/∂q̇` for relative degree 1)
/// left to the caller: the margin at a torque `τ` is `g · (M0⁻¹ τ) + b`, one solve for all
/// conditions, and `a` is needed only when the filter solves. `None` when the terms'
/// relative degree is not the gains'.
#[inline(always)]
pub(super) fn condition<const N: usize>(
    terms: &BarrierTerms<N>,
    gains: &EcbfGains,
    nominal: &NominalState<N>,
    qd: &Vector<N>,
    rho: f64,
) -> Option<(Vector<N>, f64, f64, f64)> {
    match (terms, gains.k1) {
        (
            BarrierTerms::Position {
                h,
                gradient,
                curvature,
            },
            Some(k1),
        ) => {
            let lf_h = gradient.dot(qd);
            let lf2_h = curvature + gradient.dot(&nominal.drift);
            let b = lf2_h + gains.k0 * h + k1 * lf_h - tightening(gradient, rho);
            Some((*gradient, b, *h, lf_h))
        }
        (BarrierTerms::Velocity { h, dh_dq, dh_dqd }, None) => {
            let lf_h = dh_dq.dot(qd) + dh_dqd.dot(&nominal.drift);
            let b = lf_h + gains.k0 * h - tightening(dh_dqd, rho);
            Some((*dh_dqd, b, *h, lf_h))
        }
        _ => None,
    }
}

/// The robust tightening `‖g‖ rho`, exactly `0` without a bound (`rho = 0`, no norm).
#[inline(always)]
fn tightening<const N: usize>(g: &Vector<N>, rho: f64) -> f64 {
    if rho == 0.0 {
        0.0
    } else {
        g.norm() * rho
    }
}
