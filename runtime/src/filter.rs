//! ECBF-QP safety filter (paper eq. 34), with a robust variant.
//!
//! For each barrier `h_i` with gains `K = [k0, k1]` the filter keeps the torque `u` in
//!
//! ```text
//! a_i · u + b_i ≥ 0,
//!   relative degree 2:  a_i = M0⁻¹ ∇h,     b_i = L_f²h + k0 h + k1 L_f h  [− ‖∇h‖ ρ]
//!   relative degree 1:  a_i = M0⁻¹ ∂h/∂q̇,  b_i = L_f h + k0 h             [− ‖∂h/∂q̇‖ ρ]
//! ```
//!
//! and solves `u* = argmin ½‖u − τ_nom‖²` over those constraints and optional torque
//! limits `lower ≤ u ≤ upper`. The bracketed term is the **robust** variant: `ḧ` (or `ḣ`)
//! contains `∇h · d` with `‖d‖ ≤ ρ` (Assumption 1), so subtracting `‖∇h‖ ρ` makes the
//! condition hold for every admissible model error and disturbance, where the paper's
//! filter (nominal model only) can dip below `h = 0` by the mismatch.
//!
//! # Solution paths
//! - The nominal torque satisfies everything: returned unchanged
//!   ([`FilterStatus::Unconstrained`], no solve).
//! - One or two barriers, no torque limits: the closed-form projection onto a half-space
//!   (two: enumeration of the active sets, the exact QP solution; clarabel only when the
//!   two constraints are parallel or jointly infeasible),
//!   `u = τ + max(0, −(a·τ + b)) a / ‖a‖²`.
//! - Otherwise ([`Backend::Auto`]): the exact dense dual active-set solver of
//!   [`crate::qp`] (Goldfarb–Idnani with `H = I`; barrier rows and torque-limit rows),
//!   about a microsecond for the Panda's 2 + 14 rows.
//! - clarabel: with [`Backend::Clarabel`], and under `Auto` when the active-set solver
//!   finds the hard problem infeasible (clarabel then solves the relaxed problem below).
//!   Its solver is set up once (on the first tick that needs it) and updated in place
//!   (`update_q`, `update_A`, `update_b`) on every later tick. Iterative refinement of its
//!   KKT solves is off (a quarter of its time on these problems; the termination tests,
//!   1e-8 on the true residuals, are unchanged); a solve that neither converges nor
//!   certifies infeasibility is repeated with refinement on.
//!
//! # Infeasibility fallback (documented behaviour)
//! When the hard problem is infeasible (torque limits too tight for the barrier
//! conditions, or `a = 0` with a violated condition), the filter solves the **relaxed**
//! problem `min ½‖u − τ‖² + ½ W ‖σ‖²` s.t. `a_i·u + b_i + σ_i ≥ 0`, `σ ≥ 0`, torque limits
//! (a second clarabel solver, also set up once), i.e. the input closest to violating the
//! conditions least; `W` is [`FilterSettings::slack_weight`]. The status is
//! [`FilterStatus::Relaxed`] and the slacks are reported. In the single-constraint closed
//! form with `a = 0` no input can act, so `τ_nom` is returned as `Relaxed` with the
//! violation as slack. If a solver itself fails, or any value is not finite, the nominal
//! torque clamped to the limits is returned as [`FilterStatus::Fallback`]. No path returns
//! NaN for finite inputs.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSolver, IPSolver, SolverStatus, SupportedConeT::NonnegativeConeT,
};

use crate::barrier::{Barrier, BarrierTerms, RelativeDegree};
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

/// Box limits on the filtered torque.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TorqueLimits<const N: usize> {
    /// Lower limits.
    pub lower: Vector<N>,
    /// Upper limits.
    pub upper: Vector<N>,
}

impl<const N: usize> TorqueLimits<N> {
    /// Symmetric limits `−max ≤ u ≤ max`.
    pub fn symmetric(max: Vector<N>) -> Self {
        Self {
            lower: -max,
            upper: max,
        }
    }

    fn clamp(&self, u: &Vector<N>) -> Vector<N> {
        let mut v = *u;
        for i in 0..N {
            v[i] = v[i].clamp(self.lower[i], self.upper[i]);
        }
        v
    }
}

/// Which solver handles a tick whose nominal torque violates a condition or a limit.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Backend {
    /// Closed form for one or two barriers without limits, the exact dense active-set
    /// solver ([`crate::qp`]) otherwise (up to [`ACTIVE_SET_MAX_ROWS`] barriers); clarabel
    /// only when those report the problem infeasible (then also for the relaxed problem)
    /// or fail.
    #[default]
    Auto,
    /// Always clarabel (for comparisons and benchmarks).
    Clarabel,
}

/// Largest number of barrier conditions the dense active-set solver takes (torque limits
/// come on top); more go to clarabel.
pub const ACTIVE_SET_MAX_ROWS: usize = 32;

/// Tightening of each condition handed to the active-set solver, relative to the size of
/// its terms: `a·u + b ≥ ACTIVE_SET_SHIFT (1 + |b| + ‖a‖ ‖τ‖)`, so that the exact solution,
/// which lies on the active conditions, satisfies `a·u + b ≥ 0` after rounding (and after
/// clamping to the limits). Far below clarabel's own accuracy (1e-8).
const ACTIVE_SET_SHIFT: f64 = 1e-12;

/// Settings of a [`SafetyFilter`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FilterSettings<const N: usize> {
    /// Tighten each condition by `‖∇h‖ ρ` (Assumption 1), see the module docs.
    pub robust: bool,
    /// Optional torque limits.
    pub torque_limits: Option<TorqueLimits<N>>,
    /// Solver choice.
    pub backend: Backend,
    /// Weight `W` of the slack penalty in the relaxed fallback problem.
    pub slack_weight: f64,
    /// A constraint counts as active when `a·u + b ≤ tolerance · (1 + |b|)`.
    pub active_tolerance: f64,
}

impl<const N: usize> Default for FilterSettings<N> {
    fn default() -> Self {
        Self {
            robust: false,
            torque_limits: None,
            backend: Backend::Auto,
            slack_weight: 1e6,
            active_tolerance: 1e-7,
        }
    }
}

/// Error building a [`SafetyFilter`].
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FilterError {
    /// The gains' order does not match the barrier's relative degree.
    #[error("barrier {name:?} has relative degree {barrier:?} but gains for {gains:?}")]
    DegreeMismatch {
        /// Barrier name.
        name: String,
        /// The barrier's degree.
        barrier: RelativeDegree,
        /// The gains' degree.
        gains: RelativeDegree,
    },
    /// Torque limits with `lower > upper` or non-finite entries.
    #[error("torque limits must be finite with lower <= upper")]
    BadTorqueLimits,
    /// Non-positive or non-finite slack weight or tolerance.
    #[error("slack_weight and active_tolerance must be finite and > 0")]
    BadSettings,
    /// clarabel refused the problem setup.
    #[error("QP setup failed: {0}")]
    Solver(String),
}

/// What the filter did on one tick.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FilterStatus {
    /// The nominal torque satisfied every condition; returned unchanged.
    Unconstrained,
    /// The torque was corrected; every condition holds.
    Projected,
    /// The hard problem was infeasible; the relaxed (slack) solution was used.
    Relaxed,
    /// A solver failed or a value was not finite; nominal torque clamped to the limits.
    Fallback,
}

impl FilterStatus {
    /// Small integer code for logs: 0 unconstrained, 1 projected, 2 relaxed, 3 fallback.
    pub fn code(self) -> u8 {
        match self {
            Self::Unconstrained => 0,
            Self::Projected => 1,
            Self::Relaxed => 2,
            Self::Fallback => 3,
        }
    }
}

/// Which solver produced the torque.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum QpStatus {
    /// No solve needed.
    NotRun,
    /// Closed-form projection.
    ClosedForm,
    /// The exact dense active-set solver ([`crate::qp::project`]).
    ActiveSet,
    /// clarabel solved the problem (to full or reduced accuracy).
    Solved,
    /// clarabel reported the hard problem infeasible (the relaxed one was solved).
    Infeasible,
    /// clarabel failed (iteration limit, numerical error…).
    Failed,
}

/// Result of one filter evaluation.
#[must_use]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FilterOutput<const N: usize> {
    /// The safe torque.
    pub tau: Vector<N>,
    /// What the filter did.
    pub status: FilterStatus,
    /// Solver outcome.
    pub qp: QpStatus,
    /// Number of active barrier conditions.
    pub active: usize,
    /// Largest slack (violation of a barrier condition by the returned torque), 0 when
    /// every condition holds.
    pub max_slack: f64,
}

/// Per-barrier detail of the last tick, see [`SafetyFilter::report`].
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ConstraintReport {
    /// `h`.
    pub h: f64,
    /// `L_f h` (relative degree 2) or `ḣ` without the input term (degree 1).
    pub lf_h: f64,
    /// `a · τ_nom + b`: the condition's margin at the nominal torque.
    pub nominal_margin: f64,
    /// Whether the condition is active at the returned torque.
    pub active: bool,
    /// Violation of the condition by the returned torque (≥ 0).
    pub slack: f64,
}

struct Qp<const N: usize> {
    hard: DefaultSolver<f64>,
    soft: DefaultSolver<f64>,
    a_hard: Vec<f64>,
    b_hard: Vec<f64>,
    a_soft: Vec<f64>,
    b_soft: Vec<f64>,
    q_hard: Vec<f64>,
    q_soft: Vec<f64>,
}

type BoxedBarrier<const N: usize> = Box<dyn Barrier<N> + Send + Sync>;

/// The ECBF-QP safety filter over a set of barriers.
///
/// ```
/// use elgen_runtime::{EcbfGains, FilterSettings, JointBox, NominalState, SafetyFilter, Vector};
/// use elgen_runtime::reference::two_link::TwoLink;
///
/// let mut filter = SafetyFilter::new(FilterSettings::default())
///     .unwrap()
///     .with_barrier(JointBox::new(Vector::zeros(), Vector::<2>::new(1.0, 2.0)), EcbfGains::paper())
///     .unwrap();
/// let (q, qd) = (Vector::<2>::new(0.99, 0.0), Vector::<2>::new(1.0, 0.0));
/// let nominal = NominalState::evaluate(&TwoLink::paper_nominal(), &q, &qd).unwrap();
/// let out = filter.filter(&nominal, &q, &qd, &Vector::<2>::new(50.0, 0.0), 0.0);
/// assert!(out.tau[0] < 50.0); // pushing towards the boundary is cut back
/// ```
pub struct SafetyFilter<const N: usize> {
    barriers: Vec<(BoxedBarrier<N>, EcbfGains)>,
    settings: FilterSettings<N>,
    rows: Vec<(Vector<N>, f64)>,
    report: Vec<ConstraintReport>,
    qp: Option<Box<Qp<N>>>,
    qp_setups: usize,
}

impl<const N: usize> std::fmt::Debug for SafetyFilter<N> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SafetyFilter")
            .field("barriers", &self.barrier_names())
            .field("settings", &self.settings)
            .field("report", &self.report)
            .finish()
    }
}

impl<const N: usize> SafetyFilter<N> {
    /// A filter without barriers (add them with [`SafetyFilter::with_barrier`]).
    ///
    /// # Errors
    /// [`FilterError::BadTorqueLimits`], [`FilterError::BadSettings`].
    pub fn new(settings: FilterSettings<N>) -> Result<Self, FilterError> {
        if let Some(l) = &settings.torque_limits {
            for i in 0..N {
                if !(l.lower[i].is_finite() && l.upper[i].is_finite() && l.lower[i] <= l.upper[i]) {
                    return Err(FilterError::BadTorqueLimits);
                }
            }
        }
        let ok = |x: f64| x.is_finite() && x > 0.0;
        if !ok(settings.slack_weight) || !ok(settings.active_tolerance) {
            return Err(FilterError::BadSettings);
        }
        Ok(Self {
            barriers: Vec::new(),
            settings,
            rows: Vec::new(),
            report: Vec::new(),
            qp: None,
            qp_setups: 0,
        })
    }

    /// Adds a barrier with its gains.
    ///
    /// # Errors
    /// [`FilterError::DegreeMismatch`] when the gains' order differs from the barrier's
    /// relative degree.
    pub fn with_barrier(
        mut self,
        barrier: impl Barrier<N> + Send + Sync + 'static,
        gains: EcbfGains,
    ) -> Result<Self, FilterError> {
        if barrier.relative_degree() != gains.relative_degree() {
            return Err(FilterError::DegreeMismatch {
                name: barrier.name().to_string(),
                barrier: barrier.relative_degree(),
                gains: gains.relative_degree(),
            });
        }
        self.barriers.push((Box::new(barrier), gains));
        self.rows.push((Vector::zeros(), 0.0));
        self.report.push(ConstraintReport::default());
        self.qp = None;
        Ok(self)
    }

    /// Names of the barriers, in order.
    pub fn barrier_names(&self) -> Vec<String> {
        self.barriers
            .iter()
            .map(|(b, _)| b.name().to_string())
            .collect()
    }

    /// Number of barriers.
    pub fn len(&self) -> usize {
        self.barriers.len()
    }

    /// True without barriers.
    pub fn is_empty(&self) -> bool {
        self.barriers.is_empty()
    }

    /// The settings.
    pub fn settings(&self) -> &FilterSettings<N> {
        &self.settings
    }

    /// How many times a clarabel solver pair was set up (1 after the first QP tick, and it
    /// stays 1: later ticks update the data in place).
    pub fn qp_setups(&self) -> usize {
        self.qp_setups
    }

    /// Per-barrier detail of the last [`SafetyFilter::filter`] call.
    pub fn report(&self) -> &[ConstraintReport] {
        &self.report
    }

    /// Filters `tau_nominal` at `(q, q̇)` given the nominal model there and the disturbance
    /// bound `rho` (used by the robust variant only; NFTSM's
    /// [`crate::ControlOutput::rho`] is Assumption 1's bound).
    pub fn filter(
        &mut self,
        nominal: &NominalState<N>,
        q: &Vector<N>,
        qd: &Vector<N>,
        tau_nominal: &Vector<N>,
        rho: f64,
    ) -> FilterOutput<N> {
        let limits = self.settings.torque_limits;
        let clamp = |u: &Vector<N>| limits.map_or(*u, |l| l.clamp(u));
        let fallback = |this: &mut Self| {
            let tau = clamp(tau_nominal);
            let tau = if tau.iter().all(|x| x.is_finite()) {
                tau
            } else {
                Vector::zeros()
            };
            let max_slack = this.finish(&tau);
            FilterOutput {
                tau,
                status: FilterStatus::Fallback,
                qp: QpStatus::Failed,
                active: 0,
                max_slack,
            }
        };
        // Checked after the barriers are evaluated, so that the report is current.
        let bad_input = !tau_nominal.iter().all(|x| x.is_finite()) || !rho.is_finite();
        let rho = if self.settings.robust {
            rho.max(0.0)
        } else {
            0.0
        };
        // Assemble a_i, b_i.
        let mut all_ok = true;
        let mut feasible_nominal = true;
        for (i, (barrier, gains)) in self.barriers.iter().enumerate() {
            let terms = barrier.terms(q, qd);
            if !terms.is_finite() || terms.relative_degree() != gains.relative_degree() {
                all_ok = false;
                self.rows[i] = (Vector::zeros(), 0.0);
                continue;
            }
            let (a, b, h, lf_h) = match terms {
                BarrierTerms::Position {
                    h,
                    gradient,
                    curvature,
                } => {
                    let lf_h = gradient.dot(qd);
                    let lf2_h = curvature + gradient.dot(&nominal.drift);
                    let a = nominal.solve(&gradient);
                    let k1 = gains.k1.unwrap_or(0.0);
                    let b = lf2_h + gains.k0 * h + k1 * lf_h - gradient.norm() * rho;
                    (a, b, h, lf_h)
                }
                BarrierTerms::Velocity { h, dh_dq, dh_dqd } => {
                    let lf_h = dh_dq.dot(qd) + dh_dqd.dot(&nominal.drift);
                    let a = nominal.solve(&dh_dqd);
                    let b = lf_h + gains.k0 * h - dh_dqd.norm() * rho;
                    (a, b, h, lf_h)
                }
            };
            if !(b.is_finite() && a.iter().all(|x| x.is_finite())) {
                all_ok = false;
            }
            let margin = a.dot(tau_nominal) + b;
            feasible_nominal &= margin >= 0.0;
            self.rows[i] = (a, b);
            self.report[i] = ConstraintReport {
                h,
                lf_h,
                nominal_margin: margin,
                active: false,
                slack: 0.0,
            };
        }
        if !all_ok || bad_input {
            return fallback(self);
        }
        let within_limits = limits.is_none() || clamp(tau_nominal) == *tau_nominal;
        if feasible_nominal && within_limits {
            let max_slack = self.finish(tau_nominal);
            return FilterOutput {
                tau: *tau_nominal,
                status: FilterStatus::Unconstrained,
                qp: QpStatus::NotRun,
                active: 0,
                max_slack,
            };
        }
        let closed_form = self.settings.backend == Backend::Auto && limits.is_none();
        if self.barriers.is_empty() {
            // Torque limits alone: clamping is the exact projection onto the box.
            let tau = clamp(tau_nominal);
            return FilterOutput {
                tau,
                status: FilterStatus::Projected,
                qp: QpStatus::ClosedForm,
                active: 0,
                max_slack: 0.0,
            };
        }
        if closed_form && self.barriers.len() == 1 {
            let (a, b) = self.rows[0];
            let aa = a.norm_squared();
            let violation = -(a.dot(tau_nominal) + b);
            let u = tau_nominal + a * (violation / aa);
            if aa > 0.0 && u.iter().all(|x| x.is_finite()) {
                let max_slack = self.finish(&u);
                self.report[0].active = true;
                let active = 1;
                return FilterOutput {
                    tau: u,
                    status: FilterStatus::Projected,
                    qp: QpStatus::ClosedForm,
                    active,
                    max_slack,
                };
            }
            let max_slack = self.finish(tau_nominal);
            return FilterOutput {
                tau: *tau_nominal,
                status: FilterStatus::Relaxed,
                qp: QpStatus::ClosedForm,
                active: 0,
                max_slack,
            };
        }
        if closed_form && self.barriers.len() == 2 {
            if let Some(u) = self.two_constraint_projection(tau_nominal) {
                let max_slack = self.finish(&u);
                let active = self.report.iter().filter(|r| r.active).count();
                return FilterOutput {
                    tau: u,
                    status: FilterStatus::Projected,
                    qp: QpStatus::ClosedForm,
                    active,
                    max_slack,
                };
            }
        }
        if self.settings.backend == Backend::Auto && self.barriers.len() <= ACTIVE_SET_MAX_ROWS {
            if let Some(u) = self.active_set(tau_nominal) {
                let max_slack = self.finish(&u);
                let active = self.report.iter().filter(|r| r.active).count();
                return FilterOutput {
                    tau: u,
                    status: FilterStatus::Projected,
                    qp: QpStatus::ActiveSet,
                    active,
                    max_slack,
                };
            }
        }
        self.solve_qp(tau_nominal).unwrap_or_else(|| fallback(self))
    }

    /// The exact solution of `min ½‖u − τ‖²` s.t. `a_i·u + b_i ≥ 0` for two constraints,
    /// by enumerating the active sets (KKT conditions of the convex QP): project onto one
    /// constraint when that satisfies the other, else onto both (the 2×2 Gram system) when
    /// both multipliers are non-negative. `None` when neither applies (parallel or
    /// infeasible constraints): the caller then solves with clarabel, which also handles
    /// the relaxed fallback.
    fn two_constraint_projection(&self, tau: &Vector<N>) -> Option<Vector<N>> {
        let ((a1, b1), (a2, b2)) = (self.rows[0], self.rows[1]);
        let (v1, v2) = (-(a1.dot(tau) + b1), -(a2.dot(tau) + b2));
        let (g11, g12, g22) = (a1.norm_squared(), a1.dot(&a2), a2.norm_squared());
        let tol = |b: f64| self.settings.active_tolerance * (1.0 + b.abs());
        let ok = |u: &Vector<N>| u.iter().all(|x| x.is_finite());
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

    /// The exact QP solution by the dense active-set solver, clamped to the limits, when
    /// it satisfies every condition in floating point; conditions are tightened by a
    /// rounding margin ([`ACTIVE_SET_SHIFT`], raised ×1000 once if the first solution
    /// still misses one by rounding). `None` when the problem is infeasible (or the solver
    /// gave up): the caller then solves with clarabel, which also does the relaxed problem.
    fn active_set(&self, tau: &Vector<N>) -> Option<Vector<N>> {
        let limits = self.settings.torque_limits;
        let lim = limits.as_ref().map(|l| (&l.lower, &l.upper));
        let tn = tau.norm();
        for factor in [1.0, 1e3] {
            let rows = &self.rows;
            let shift = |i: usize| {
                factor * ACTIVE_SET_SHIFT * (1.0 + rows[i].1.abs() + rows[i].0.norm() * tn)
            };
            let (u, _) = crate::qp::project(tau, rows, shift, lim).ok()?;
            let u = limits.map_or(u, |l| l.clamp(&u));
            if !u.iter().all(|x| x.is_finite()) {
                return None;
            }
            if rows.iter().all(|(a, b)| a.dot(&u) + b >= 0.0) {
                return Some(u);
            }
        }
        None
    }

    /// Fills slacks and active flags for the returned torque; returns the largest slack.
    fn finish(&mut self, u: &Vector<N>) -> f64 {
        let tol = self.settings.active_tolerance;
        let mut max_slack: f64 = 0.0;
        for (i, (a, b)) in self.rows.iter().enumerate() {
            let m = a.dot(u) + b;
            let r = &mut self.report[i];
            r.slack = (-m).max(0.0);
            r.active = m <= tol * (1.0 + b.abs());
            max_slack = max_slack.max(r.slack);
        }
        max_slack
    }

    fn solve_qp(&mut self, tau: &Vector<N>) -> Option<FilterOutput<N>> {
        if self.qp.is_none() {
            self.qp = Some(Box::new(self.setup_qp().ok()?));
            self.qp_setups += 1;
        }
        let m = self.barriers.len();
        let limits = self.settings.torque_limits;
        let qp = self.qp.as_mut()?;
        // Hard problem data: A columns u_j: rows 0..m = −a_i[j], then box rows (1, −1).
        fill_values(&self.rows, limits.is_some(), &mut qp.a_hard, 0);
        for i in 0..m {
            qp.b_hard[i] = self.rows[i].1;
        }
        if let Some(l) = limits {
            for j in 0..N {
                qp.b_hard[m + j] = l.upper[j];
                qp.b_hard[m + N + j] = -l.lower[j];
            }
        }
        for j in 0..N {
            qp.q_hard[j] = -tau[j];
        }
        qp.hard.update_q(&qp.q_hard).ok()?;
        qp.hard.update_A(&qp.a_hard).ok()?;
        qp.hard.update_b(&qp.b_hard).ok()?;
        let status = solve_refining_on_failure(&mut qp.hard)?;
        let solved = matches!(status, SolverStatus::Solved | SolverStatus::AlmostSolved);
        let (u, qp_status, status_out) = if solved {
            (
                vec_from(&qp.hard.solution.x),
                QpStatus::Solved,
                FilterStatus::Projected,
            )
        } else {
            // Relaxed problem: variables [u, σ]; rows: m conditions, m σ ≥ 0, box.
            fill_values(&self.rows, limits.is_some(), &mut qp.a_soft, m);
            for i in 0..m {
                qp.b_soft[i] = self.rows[i].1;
                qp.b_soft[m + i] = 0.0;
            }
            if let Some(l) = limits {
                for j in 0..N {
                    qp.b_soft[2 * m + j] = l.upper[j];
                    qp.b_soft[2 * m + N + j] = -l.lower[j];
                }
            }
            for j in 0..N {
                qp.q_soft[j] = -tau[j];
            }
            qp.soft.update_q(&qp.q_soft).ok()?;
            qp.soft.update_A(&qp.a_soft).ok()?;
            qp.soft.update_b(&qp.b_soft).ok()?;
            if !matches!(
                solve_refining_on_failure(&mut qp.soft)?,
                SolverStatus::Solved | SolverStatus::AlmostSolved
            ) {
                return None;
            }
            let qs = if status.is_infeasible_like() {
                QpStatus::Infeasible
            } else {
                QpStatus::Failed
            };
            (vec_from(&qp.soft.solution.x), qs, FilterStatus::Relaxed)
        };
        let u = limits.map_or(u, |l| l.clamp(&u));
        if !u.iter().all(|x| x.is_finite()) {
            return None;
        }
        let max_slack = self.finish(&u);
        let active = self.report.iter().filter(|r| r.active).count();
        Some(FilterOutput {
            tau: u,
            status: status_out,
            qp: qp_status,
            active,
            max_slack,
        })
    }

    fn setup_qp(&self) -> Result<Qp<N>, FilterError> {
        let m = self.barriers.len();
        let nbox = if self.settings.torque_limits.is_some() {
            2 * N
        } else {
            0
        };
        // Data updates need presolve off and structural zeros kept; equilibration is off
        // so that the scaling does not depend on the placeholder data of the set-up.
        // Iterative refinement of the KKT solves is off for the hard problem: on the
        // filter's problems it is a quarter of the solve time and changes neither the
        // iteration count nor the termination tests (tol_gap/tol_feas 1e-8 on the true
        // residuals); a hard solve that fails without it is retried with it
        // (`solve_refining_on_failure`).
        let settings = DefaultSettings::<f64> {
            verbose: false,
            presolve_enable: false,
            input_sparse_dropzeros: false,
            equilibrate_enable: false,
            iterative_refinement_enable: false,
            max_iter: 100,
            ..Default::default()
        };
        let err = |e: String| FilterError::Solver(e);
        // Hard: n = N.
        let p_hard = diag_upper(&vec![1.0; N]);
        let (colptr, rowval) = pattern(N, m, nbox, 0);
        let a_hard = vec![1.0; rowval.len()];
        let a = CscMatrix::new(m + nbox, N, colptr, rowval, a_hard.clone());
        let b_hard = vec![1.0; m + nbox];
        let q_hard = vec![0.0; N];
        let hard = DefaultSolver::new(
            &p_hard,
            &q_hard,
            &a,
            &b_hard,
            &[NonnegativeConeT(m + nbox)],
            settings.clone(),
        )
        .map_err(|e| err(e.to_string()))?;
        // Soft: n = N + m.
        let mut pdiag = vec![1.0; N];
        pdiag.extend(std::iter::repeat_n(self.settings.slack_weight, m));
        let p_soft = diag_upper(&pdiag);
        let (colptr, rowval) = pattern(N, m, nbox, m);
        let a_soft = vec![1.0; rowval.len()];
        let a = CscMatrix::new(2 * m + nbox, N + m, colptr, rowval, a_soft.clone());
        let b_soft = vec![1.0; 2 * m + nbox];
        let q_soft = vec![0.0; N + m];
        // The relaxed problem (slack weight up to 1e6, only on infeasible ticks) keeps
        // iterative refinement: robustness over speed there.
        let soft_settings = DefaultSettings {
            iterative_refinement_enable: true,
            ..settings
        };
        let soft = DefaultSolver::new(
            &p_soft,
            &q_soft,
            &a,
            &b_soft,
            &[NonnegativeConeT(2 * m + nbox)],
            soft_settings,
        )
        .map_err(|e| err(e.to_string()))?;
        Ok(Qp {
            hard,
            soft,
            a_hard,
            b_hard,
            a_soft,
            b_soft,
            q_hard,
            q_soft,
        })
    }
}

/// Solves (iterative refinement off, see `setup_qp`); a solve that neither converges nor
/// certifies infeasibility is repeated with refinement on. `None` if the settings update
/// is refused.
fn solve_refining_on_failure(solver: &mut DefaultSolver<f64>) -> Option<SolverStatus> {
    solver.solve();
    let status = solver.solution.status;
    if matches!(status, SolverStatus::Solved | SolverStatus::AlmostSolved)
        || status.is_infeasible_like()
    {
        return Some(status);
    }
    let fast = solver.settings().clone();
    let refined = DefaultSettings {
        iterative_refinement_enable: true,
        ..fast.clone()
    };
    solver.update_settings(refined).ok()?;
    solver.solve();
    let status = solver.solution.status;
    solver.update_settings(fast).ok()?;
    Some(status)
}

trait InfeasibleLike {
    fn is_infeasible_like(&self) -> bool;
}

impl InfeasibleLike for SolverStatus {
    fn is_infeasible_like(&self) -> bool {
        matches!(
            self,
            SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible
        )
    }
}

fn vec_from<const N: usize>(x: &[f64]) -> Vector<N> {
    Vector::from_fn(|i, _| x[i])
}

fn diag_upper(d: &[f64]) -> CscMatrix<f64> {
    let n = d.len();
    CscMatrix::new(n, n, (0..=n).collect(), (0..n).collect(), d.to_vec())
}

/// CSC pattern of the constraint matrix. Columns `u_j` (j < n): rows `0..m` (conditions),
/// then box rows. With `slack = m > 0` (relaxed problem), σ-rows `m..2m` sit between
/// conditions and box rows, and columns `σ_i` have entries in rows `i` and `m + i`.
fn pattern(n: usize, m: usize, nbox: usize, slack: usize) -> (Vec<usize>, Vec<usize>) {
    let box0 = m + slack;
    let mut colptr = vec![0];
    let mut rowval = Vec::new();
    for j in 0..n {
        rowval.extend(0..m);
        if nbox > 0 {
            rowval.push(box0 + j);
            rowval.push(box0 + n + j);
        }
        colptr.push(rowval.len());
    }
    for i in 0..slack {
        rowval.push(i);
        rowval.push(m + i);
        colptr.push(rowval.len());
    }
    (colptr, rowval)
}

/// Nonzero values in the order of [`pattern`]: condition `a·u + b ≥ 0` is the row
/// `−a·u ≤ b` (and `−a·u − σ ≤ b` relaxed), `σ ≥ 0` is `−σ ≤ 0`.
fn fill_values<const N: usize>(
    rows: &[(Vector<N>, f64)],
    limits: bool,
    out: &mut [f64],
    slack: usize,
) {
    let mut k = 0;
    for j in 0..N {
        for (a, _) in rows {
            out[k] = -a[j];
            k += 1;
        }
        if limits {
            out[k] = 1.0;
            out[k + 1] = -1.0;
            k += 2;
        }
    }
    for _ in 0..slack {
        out[k] = -1.0;
        out[k + 1] = -1.0;
        k += 2;
    }
}
