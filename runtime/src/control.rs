//! Shared pieces of the tracking controllers: reference samples, the nominal model
//! evaluated at one state, the controller trait and the elementwise power functions.

use nalgebra::{Cholesky, Const};

use crate::dynamics::{Dynamics, Terms, Vector};

// The eigenvalue routines behind `NominalState::inv_mass_norm` (defined in `crate::math`).
#[doc(no_inline)]
pub use crate::math::{
    cholesky_certificate_margin, jacobi_eigenvalues, min_eigenvalue_certified,
    min_eigenvalue_lower_bound, min_eigenvalue_spd, MinEigenWarmStart, MIN_EIG_RTOL,
};

/// Desired motion at one instant: `q_d`, `q̇_d` and `q̈_d`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReferenceSample<const N: usize> {
    /// Desired position `q_d`.
    pub q: Vector<N>,
    /// Desired velocity `q̇_d`.
    pub qd: Vector<N>,
    /// Desired acceleration `q̈_d`.
    pub qdd: Vector<N>,
}

impl<const N: usize> ReferenceSample<N> {
    /// A reference at rest at `q` (zero velocity and acceleration).
    pub fn at_rest(q: Vector<N>) -> Self {
        Self {
            q,
            qd: Vector::zeros(),
            qdd: Vector::zeros(),
        }
    }
}

/// Error of one control evaluation.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ControlError {
    /// The nominal mass matrix `M0(q)` failed its Cholesky factorization.
    #[error("nominal mass matrix is not positive definite at q = {q:?}")]
    NotPositiveDefinite {
        /// The configuration.
        q: Vec<f64>,
    },
    /// An input (state, reference) or the nominal model's output was not finite.
    #[error("non-finite value in {what}")]
    NonFinite {
        /// Which quantity.
        what: &'static str,
    },
}

/// The nominal model `M0, C0 q̇, G0` evaluated at one state, with what the controllers and
/// the safety filter derive from it. Computed once per control tick and shared.
#[derive(Debug, Clone)]
pub struct NominalState<const N: usize> {
    /// `M0(q)`, `C0(q, q̇) q̇` and `G0(q)`.
    pub terms: Terms<N>,
    /// Cholesky factor of `M0(q)`; every `M0⁻¹ v` in the runtime is a solve with it.
    pub cholesky: Cholesky<f64, Const<N>>,
    /// Drift acceleration `F = −M0⁻¹ (C0 q̇ + G0)` (paper eq. 3).
    pub drift: Vector<N>,
    /// Induced 2-norm `‖M0⁻¹‖₂ = 1 / λ_min(M0)`, as `1/x` with `x` a certified lower bound
    /// on `λ_min(M0)`, so Assumption 1's `ρ` is never underestimated: for `N ≤ 2` the
    /// closed form minus the rounding margin `δ` ([`cholesky_certificate_margin`]), for
    /// `N ≥ 3` [`min_eigenvalue_certified`] (inverse iteration with the Cholesky factor,
    /// certified by a factorization of `M0 − σI`), within `1e-10` relative plus `2δ`.
    pub inv_mass_norm: f64,
}

impl<const N: usize> NominalState<N> {
    /// Evaluates `model` at `(q, q̇)`; `λ_min(M0)` from a cold start (see
    /// [`NominalState::evaluate_warm`] for a control loop).
    ///
    /// # Errors
    /// [`ControlError::NonFinite`] for a non-finite state or model output,
    /// [`ControlError::NotPositiveDefinite`] when `M0(q)` has no Cholesky factor.
    pub fn evaluate<D: Dynamics<N> + ?Sized>(
        model: &D,
        q: &Vector<N>,
        qd: &Vector<N>,
    ) -> Result<Self, ControlError> {
        Self::evaluate_warm(model, q, qd, &mut MinEigenWarmStart::default())
    }

    /// [`NominalState::evaluate`] with the inverse iteration for `λ_min(M0)` started from
    /// the previous tick's eigenvector `warm` (and `warm` updated): the same certified
    /// lower bound, in fewer steps when the state moved little.
    ///
    /// # Errors
    /// As [`NominalState::evaluate`].
    #[inline]
    pub fn evaluate_warm<D: Dynamics<N> + ?Sized>(
        model: &D,
        q: &Vector<N>,
        qd: &Vector<N>,
        warm: &mut MinEigenWarmStart<N>,
    ) -> Result<Self, ControlError> {
        if !all_finite(q) || !all_finite(qd) {
            return Err(ControlError::NonFinite {
                what: "state (q, q̇)",
            });
        }
        let terms = model.terms(q, qd);
        if !crate::math::all_finite_slice(terms.mass_matrix.as_slice())
            || !all_finite(&terms.coriolis_times_qd)
            || !all_finite(&terms.gravity)
        {
            return Err(ControlError::NonFinite {
                what: "nominal model terms",
            });
        }
        // nalgebra's factorization and solve, the same bits, without its generic views
        let Some(l) = crate::math::cholesky_factor(&terms.mass_matrix) else {
            return Err(ControlError::NotPositiveDefinite {
                q: q.iter().copied().collect(),
            });
        };
        let drift =
            -crate::math::cholesky_solve_factor(&l, &(terms.coriolis_times_qd + terms.gravity));
        let cholesky = Cholesky::pack_dirty(l);
        let m = &terms.mass_matrix;
        let lmin = if N <= 2 {
            min_eigenvalue_spd(m) - cholesky_certificate_margin(m)
        } else {
            min_eigenvalue_certified(m, cholesky.l_dirty(), warm)
        };
        if !(lmin > 0.0) || !all_finite(&drift) {
            return Err(ControlError::NotPositiveDefinite {
                q: q.iter().copied().collect(),
            });
        }
        Ok(Self {
            terms,
            cholesky,
            drift,
            inv_mass_norm: 1.0 / lmin,
        })
    }

    /// `M0⁻¹ v` through the Cholesky factor (the bits of `self.cholesky.solve(v)`).
    #[inline]
    pub fn solve(&self, v: &Vector<N>) -> Vector<N> {
        crate::math::cholesky_solve_factor(self.cholesky.l_dirty(), v)
    }

    /// Assumption 1's bound `ρ = ‖M0⁻¹‖₂ (b0 + b1‖q‖ + b2‖q̇‖)` on `‖d(t, x)‖`.
    pub fn disturbance_bound(&self, b: [f64; 3], q: &Vector<N>, qd: &Vector<N>) -> f64 {
        self.inv_mass_norm * (b[0] + b[1] * q.norm() + b[2] * qd.norm())
    }
}

/// `sig^γ(x) = |x|^γ sign(x)` elementwise; exactly `0` at `x = 0` for every `γ > 0`.
pub fn sig<const N: usize>(x: &Vector<N>, gamma: &Vector<N>) -> Vector<N> {
    x.zip_map(gamma, sig_scalar)
}

/// Scalar `|x|^γ sign(x)`, exactly `0` at `x = 0`.
#[inline]
pub fn sig_scalar(x: f64, gamma: f64) -> f64 {
    if x == 0.0 {
        0.0
    } else {
        x.abs().powf(gamma).copysign(x)
    }
}

/// `(|x|^γ sign x, |x|^(2−γ) sign x)` for `0 < γ < 2` with one `powf` where that is exact
/// enough (`|x|^(2−γ) = x² / |x|^γ` for `|x| > 1e-100`), both exactly `0` at `x = 0`.
#[inline]
pub fn sig_pair(x: f64, gamma: f64) -> (f64, f64) {
    let a = x.abs();
    if a == 0.0 {
        return (0.0, 0.0);
    }
    let p = a.powf(gamma);
    let q = if a > 1e-100 && a < 1e100 {
        a * a / p
    } else {
        a.powf(2.0 - gamma)
    };
    (p.copysign(x), q.copysign(x))
}

/// Elementwise saturation `sat(x) = clamp(x, −1, 1)`.
#[inline]
pub fn sat(x: f64) -> f64 {
    x.clamp(-1.0, 1.0)
}

#[inline]
pub(crate) fn all_finite<const N: usize>(v: &Vector<N>) -> bool {
    crate::math::all_finite_slice(v.as_slice())
}

/// Output of one evaluation of a tracking controller.
#[must_use]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ControlOutput<const N: usize> {
    /// Joint torque `τ`.
    pub tau: Vector<N>,
    /// Sliding variable `s`.
    pub s: Vector<N>,
    /// Gain of the switching term: for NFTSM Assumption 1's `ρ`, for NTSM
    /// `a0 + a1‖q‖ + a2‖q̇‖²`.
    pub rho: f64,
}

/// A tracking controller built on a nominal model.
pub trait TrackingController<const N: usize> {
    /// Evaluates the controller's nominal model at `(q, q̇)`.
    ///
    /// # Errors
    /// See [`NominalState::evaluate`].
    fn nominal(&self, q: &Vector<N>, qd: &Vector<N>) -> Result<NominalState<N>, ControlError>;

    /// [`TrackingController::nominal`] with the previous tick's eigenvector estimate for
    /// `λ_min(M0)` (see [`NominalState::evaluate_warm`]); the default ignores `warm`.
    ///
    /// # Errors
    /// See [`NominalState::evaluate`].
    fn nominal_warm(
        &self,
        q: &Vector<N>,
        qd: &Vector<N>,
        warm: &mut MinEigenWarmStart<N>,
    ) -> Result<NominalState<N>, ControlError> {
        let _ = warm;
        self.nominal(q, qd)
    }

    /// The control law at `(q, q̇)` tracking `reference`, given the nominal model at that state.
    fn control(
        &self,
        nominal: &NominalState<N>,
        q: &Vector<N>,
        qd: &Vector<N>,
        reference: &ReferenceSample<N>,
    ) -> ControlOutput<N>;

    /// [`TrackingController::nominal`] followed by [`TrackingController::control`].
    ///
    /// # Errors
    /// See [`NominalState::evaluate`]; also [`ControlError::NonFinite`] for a non-finite
    /// reference.
    fn step(
        &self,
        q: &Vector<N>,
        qd: &Vector<N>,
        reference: &ReferenceSample<N>,
    ) -> Result<ControlOutput<N>, ControlError> {
        if !all_finite(&reference.q) || !all_finite(&reference.qd) || !all_finite(&reference.qdd) {
            return Err(ControlError::NonFinite { what: "reference" });
        }
        let nominal = self.nominal(q, qd)?;
        Ok(self.control(&nominal, q, qd, reference))
    }
}

/// Error in controller or filter settings, reported on construction.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GainError {
    /// A gain is NaN or infinite.
    #[error("gain {name} is not finite")]
    NotFinite {
        /// Gain name.
        name: &'static str,
    },
    /// A gain that must be strictly positive is not.
    #[error("gain {name}[{index}] = {value} must be > 0")]
    NotPositive {
        /// Gain name.
        name: &'static str,
        /// Component (0 for scalars).
        index: usize,
        /// The value given.
        value: f64,
    },
    /// A gain that must be non-negative is negative.
    #[error("gain {name}[{index}] = {value} must be >= 0")]
    Negative {
        /// Gain name.
        name: &'static str,
        /// Component (0 for scalars).
        index: usize,
        /// The value given.
        value: f64,
    },
    /// NFTSM needs `1 < γ2i < 2`.
    #[error("gamma2[{index}] = {value} must lie in (1, 2)")]
    Gamma2OutOfRange {
        /// Component.
        index: usize,
        /// The value given.
        value: f64,
    },
    /// NFTSM needs `γ1i > γ2i`.
    #[error("gamma1[{index}] = {gamma1} must exceed gamma2[{index}] = {gamma2}")]
    Gamma1NotAboveGamma2 {
        /// Component.
        index: usize,
        /// `γ1i`.
        gamma1: f64,
        /// `γ2i`.
        gamma2: f64,
    },
    /// NTSM needs `1 < α/β < 2`.
    #[error("alpha/beta = {ratio} must lie in (1, 2)")]
    ExponentRatioOutOfRange {
        /// `α/β`.
        ratio: f64,
    },
    /// ECBF gains whose characteristic polynomial `λ² + k1 λ + k0` does not have
    /// negative real roots (the paper's Lemma 2 condition).
    #[error("ECBF gains k0 = {k0}, k1 = {k1}: the roots of λ² + k1 λ + k0 must be negative real (k0 > 0, k1 > 0, k1² ≥ 4 k0)")]
    EcbfRoots {
        /// `k0`.
        k0: f64,
        /// `k1`.
        k1: f64,
    },
}

pub(crate) fn check_positive<const N: usize>(
    name: &'static str,
    v: &Vector<N>,
) -> Result<(), GainError> {
    for (index, &value) in v.iter().enumerate() {
        if !value.is_finite() {
            return Err(GainError::NotFinite { name });
        }
        if !(value > 0.0) {
            return Err(GainError::NotPositive { name, index, value });
        }
    }
    Ok(())
}

pub(crate) fn check_positive_scalar(name: &'static str, value: f64) -> Result<(), GainError> {
    check_positive::<1>(name, &Vector::<1>::new(value))
}

pub(crate) fn check_nonnegative(name: &'static str, v: &[f64]) -> Result<(), GainError> {
    for (index, &value) in v.iter().enumerate() {
        if !value.is_finite() {
            return Err(GainError::NotFinite { name });
        }
        if value < 0.0 {
            return Err(GainError::Negative { name, index, value });
        }
    }
    Ok(())
}
