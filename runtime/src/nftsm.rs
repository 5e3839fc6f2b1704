//! Nonsingular fast terminal sliding-mode control (paper eq. 15, 17, 23, Assumption 1).
//!
//! With `ε1 = q − q_d`, `ε2 = q̇ − q̇_d` and `sig^γ(x) = |x|^γ sign(x)` elementwise:
//!
//! ```text
//! s = ε1 + Λ1 sig^Γ1(ε1) + Λ2 sig^Γ2(ε2)                                   (eq. 15)
//! τ = −M0 [ M2 s + (ρ + M1) s/(‖s‖ + δ) + F_e
//!           + Λ2⁻¹ Γ2⁻¹ (I + Λ1 Γ1 diag(|ε1|^(Γ1−I))) sig^(2I−Γ2)(ε2) ]    (eq. 17, 23)
//! F_e = −M0⁻¹ (C0 q̇ + G0) − q̈_d
//! ρ   = ‖M0⁻¹‖₂ (b0 + b1‖q‖ + b2‖q̇‖)                                       (eq. 4)
//! ```
//!
//! The product `M0 F_e` is evaluated as `−(C0 q̇ + G0) − M0 q̈_d`, so the law needs no
//! `M0⁻¹` at all except in `‖M0⁻¹‖₂ = 1/λ_min(M0)`. Every exponent is positive
//! (`γ1 − 1 > 0`, `2 − γ2 > 0`), and `sig` returns exactly 0 at 0, so the law is finite
//! at `ε1 = 0` and `ε2 = 0` (nonsingular).
//!
//! `M1`, `M2` are diagonal gains here (the paper's scalars are the uniform case).

use crate::control::{
    check_nonnegative, check_positive, check_positive_scalar, sig, sig_pair, GainError,
    NominalState,
};
use crate::dynamics::{Dynamics, Vector};
use crate::sliding_mode::{SlidingMode, SlidingModeLaw};

/// The NFTSM tracking controller over a nominal model `D` (`M0, C0, G0`): the shared
/// [`SlidingMode`] torque law with [`NftsmLaw`].
///
/// ```
/// use elgen_runtime::{Nftsm, NftsmGains, ReferenceSample, TrackingController, Vector};
/// use elgen_runtime::reference::two_link::TwoLink;
///
/// let ctrl = Nftsm::new(TwoLink::paper_nominal(), NftsmGains::paper()).unwrap();
/// let q = Vector::<2>::new(1.0, 0.0);
/// let out = ctrl
///     .step(&q, &Vector::zeros(), &ReferenceSample::at_rest(Vector::zeros()))
///     .unwrap();
/// assert!(out.tau.iter().all(|t| t.is_finite()) && out.rho > 0.0);
/// ```
pub type Nftsm<D, const N: usize> = SlidingMode<NftsmLaw<N>, D, N>;

/// Gains of [`Nftsm`]. Validate with [`NftsmGains::validate`] (done by [`Nftsm::new`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NftsmGains<const N: usize> {
    /// Diagonal of `Λ1` (> 0).
    pub lambda1: Vector<N>,
    /// Diagonal of `Λ2` (> 0).
    pub lambda2: Vector<N>,
    /// Diagonal of `Γ1` (`γ1i > γ2i`).
    pub gamma1: Vector<N>,
    /// Diagonal of `Γ2` (`1 < γ2i < 2`).
    pub gamma2: Vector<N>,
    /// Diagonal of `M1` (> 0), the constant part of the switching gain.
    pub m1: Vector<N>,
    /// Diagonal of `M2` (> 0), the linear reaching gain.
    pub m2: Vector<N>,
    /// Boundary-layer width `δ` of `s/(‖s‖ + δ)` (eq. 23, > 0).
    pub delta: f64,
    /// Assumption 1's `b0, b1, b2` (≥ 0).
    pub b: [f64; 3],
}

impl<const N: usize> NftsmGains<N> {
    /// The same value on every joint.
    #[allow(clippy::too_many_arguments)]
    pub fn uniform(
        lambda1: f64,
        lambda2: f64,
        gamma1: f64,
        gamma2: f64,
        m1: f64,
        m2: f64,
        delta: f64,
        b: [f64; 3],
    ) -> Self {
        Self {
            lambda1: Vector::repeat(lambda1),
            lambda2: Vector::repeat(lambda2),
            gamma1: Vector::repeat(gamma1),
            gamma2: Vector::repeat(gamma2),
            m1: Vector::repeat(m1),
            m2: Vector::repeat(m2),
            delta,
            b,
        }
    }

    /// Table 1 of the paper: Λ1 = 2, Λ2 = 1, Γ1 = 2, Γ2 = 5/3, M1 = 1, M2 = 2,
    /// δ = 3.5e-3, and section 4's b = (12, 2.2, 2.8).
    pub fn paper() -> Self {
        Self::uniform(2.0, 1.0, 2.0, 5.0 / 3.0, 1.0, 2.0, 3.5e-3, [12.0, 2.2, 2.8])
    }

    /// Checks `λ1i, λ2i > 0`, `1 < γ2i < 2`, `γ1i > γ2i`, `M1, M2, δ > 0`, `b ≥ 0`.
    ///
    /// # Errors
    /// The first violated condition as a [`GainError`].
    pub fn validate(&self) -> Result<(), GainError> {
        check_positive("lambda1", &self.lambda1)?;
        check_positive("lambda2", &self.lambda2)?;
        check_positive("gamma1", &self.gamma1)?;
        check_positive("gamma2", &self.gamma2)?;
        for i in 0..N {
            let (g1, g2) = (self.gamma1[i], self.gamma2[i]);
            if !(g2 > 1.0 && g2 < 2.0) {
                return Err(GainError::Gamma2OutOfRange {
                    index: i,
                    value: g2,
                });
            }
            if !(g1 > g2) {
                return Err(GainError::Gamma1NotAboveGamma2 {
                    index: i,
                    gamma1: g1,
                    gamma2: g2,
                });
            }
        }
        check_positive("m1", &self.m1)?;
        check_positive("m2", &self.m2)?;
        check_positive_scalar("delta", self.delta)?;
        check_nonnegative("b", &self.b)
    }
}

impl<D: Dynamics<N>, const N: usize> Nftsm<D, N> {
    /// The sliding variable `s` of eq. 15 for errors `ε1`, `ε2`.
    pub fn surface(&self, e1: &Vector<N>, e2: &Vector<N>) -> Vector<N> {
        let g = self.gains();
        e1 + g.lambda1.component_mul(&sig(e1, &g.gamma1))
            + g.lambda2.component_mul(&sig(e2, &g.gamma2))
    }
}

/// The NFTSM law (eq. 15, 17, 23) of validated gains, with the per-joint products it
/// uses precomputed.
#[derive(Debug, Clone)]
pub struct NftsmLaw<const N: usize> {
    gains: NftsmGains<N>,
    /// `1 / (λ2i γ2i)`.
    inv_l2g2: Vector<N>,
    /// `λ1i γ1i`.
    l1g1: Vector<N>,
    /// `γ1i − 1`.
    g1m1: Vector<N>,
}

impl<const N: usize> SlidingModeLaw<N> for NftsmLaw<N> {
    type Gains = NftsmGains<N>;

    /// # Errors
    /// Invalid gains ([`NftsmGains::validate`]).
    fn from_gains(gains: NftsmGains<N>) -> Result<Self, GainError> {
        gains.validate()?;
        Ok(Self {
            inv_l2g2: gains.lambda2.component_mul(&gains.gamma2).map(|x| 1.0 / x),
            l1g1: gains.lambda1.component_mul(&gains.gamma1),
            g1m1: gains.gamma1.map(|g| g - 1.0),
            gains,
        })
    }

    fn gains(&self) -> &NftsmGains<N> {
        &self.gains
    }

    /// `s_i = ε1 + λ1 sig^γ1(ε1) + λ2 sig^γ2(ε2)` and
    /// `Λ2⁻¹ Γ2⁻¹ (1 + λ1 γ1 |ε1|^(γ1−1)) sig^(2−γ2)(ε2)`, with one `powf` for `ε1`
    /// (`|ε1|^γ1 = |ε1|^(γ1−1) |ε1|`) and one for `ε2`.
    fn surface_term(&self, i: usize, e1: f64, e2: f64) -> (f64, f64) {
        let g = &self.gains;
        let a1 = e1.abs();
        // `γ1 = 2` (the paper's) makes the power `|ε1|¹`: `x` itself, without the call (the
        // exact result, which glibc's `pow` returns too: the same bits, checked on 2·10⁷
        // random doubles and every power of two ± 2 ulps)
        let p1 = if a1 == 0.0 {
            0.0
        } else if self.g1m1[i] == 1.0 {
            a1
        } else {
            a1.powf(self.g1m1[i])
        };
        let (sig2, sig2m) = sig_pair(e2, g.gamma2[i]);
        let s = e1 + g.lambda1[i] * p1 * e1 + g.lambda2[i] * sig2;
        (s, self.inv_l2g2[i] * (1.0 + self.l1g1[i] * p1) * sig2m)
    }

    /// Assumption 1's `ρ = ‖M0⁻¹‖₂ (b0 + b1‖q‖ + b2‖q̇‖)`.
    fn switching_gain(&self, nominal: &NominalState<N>, q: &Vector<N>, qd: &Vector<N>) -> f64 {
        nominal.disturbance_bound(self.gains.b, q, qd)
    }

    /// `M2 s + (ρ + M1) s/(‖s‖ + δ) + e`.
    fn acceleration(&self, s: &Vector<N>, e: &Vector<N>, rho: f64) -> Vector<N> {
        let g = &self.gains;
        let scale = 1.0 / (s.norm() + g.delta);
        Vector::from_fn(|i, _| g.m2[i] * s[i] + (rho + g.m1[i]) * s[i] * scale + e[i])
    }
}
