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
//! limits `lower ≤ u ≤ upper` (or, with [`Metric::Acceleration`], `argmin ½‖D⁻¹(u −
//! τ_nom)‖²`, `D = diag M0`: the same problem in `D⁻¹u`). The bracketed term is the **robust** variant: `ḧ` (or `ḣ`)
//! contains `∇h · d` with `‖d‖ ≤ ρ` (Assumption 1), so subtracting `‖∇h‖ ρ` makes the
//! condition hold for every admissible model error and disturbance, where the paper's
//! filter (nominal model only) can dip below `h = 0` by the mismatch.
//!
//! # Solution paths
//! - The nominal torque satisfies everything: returned unchanged
//!   ([`FilterStatus::Unconstrained`], no QP). With more than two rows the margins are
//!   `g_i · (M0⁻¹ τ) + b_i` (`g_i = ∇h`, or `∂h/∂q̇`), one Cholesky solve per tick, and
//!   the rows `a_i = M0⁻¹ g_i` are formed only on ticks that solve (from the explicit
//!   `M0⁻¹` for more than `N` rows).
//! - One or two barriers, no torque limits: the closed-form projection onto a half-space
//!   (two: enumeration of the active sets, the exact QP solution; clarabel only when the
//!   two constraints are parallel or jointly infeasible),
//!   `u = τ + max(0, −(a·τ + b)) a / ‖a‖²`.
//! - Otherwise ([`Backend::Auto`], up to [`ACTIVE_SET_MAX_ROWS`] barrier rows): the exact
//!   dense dual active-set solver of [`crate::qp`] (Goldfarb–Idnani with `H = I`; barrier
//!   rows and torque-limit rows), warm-started from the last solve's active set, nothing
//!   allocated.
//! - clarabel: with [`Backend::Clarabel`]; under `Auto` for the relaxed problem when the
//!   active-set solver certifies the hard problem infeasible (the hard clarabel solve is
//!   skipped then), and for the whole problem when the active-set solver gives up (the
//!   iteration guard, rounding that defeats both tightening margins, or a problem
//!   infeasible only after the tightening) or there are more rows.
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

mod active_set;
mod clarabel_qp;
mod closed_form;
mod ecbf;
mod settings;

pub use active_set::ACTIVE_SET_MAX_ROWS;
pub use ecbf::EcbfGains;
pub use settings::{Backend, FilterError, FilterSettings, Metric, TorqueLimits};

use crate::barrier::{Barrier, BarrierGroup, BarrierTerms};
use crate::control::{all_finite, NominalState};
use crate::dynamics::Vector;
use crate::qp::{ActiveSetError, WarmStart};
use clarabel_qp::ClarabelQp;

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
    /// The hard problem is infeasible (certified by the active-set solver under
    /// [`Backend::Auto`], reported by clarabel otherwise); clarabel solved the relaxed one.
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

/// Where rows come from: a single barrier (evaluated straight into its row), or a group
/// (its rows written to the scratch `terms` first).
enum Source<const N: usize> {
    One(Box<dyn Barrier<N> + Send + Sync>),
    Group {
        group: Box<dyn BarrierGroup<N> + Send + Sync>,
        rows: usize,
    },
}

impl<const N: usize> Source<N> {
    fn rows(&self) -> usize {
        match self {
            Self::One(_) => 1,
            Self::Group { rows, .. } => *rows,
        }
    }

    fn row_name(&self, i: usize) -> &str {
        match self {
            Self::One(b) => b.name(),
            Self::Group { group, .. } => group.row_name(i),
        }
    }
}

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
    /// The single barriers and barrier groups, in row order.
    sources: Vec<Source<N>>,
    /// The gains of each row.
    gains: Vec<EcbfGains>,
    /// Each row's terms on this tick (scratch).
    terms: Vec<BarrierTerms<N>>,
    settings: FilterSettings<N>,
    /// The conditions `(a_i, b_i)`; `a_i` is filled in by [`SafetyFilter::solve_rows`]
    /// (only on ticks that need it) from `grads`.
    rows: Vec<(Vector<N>, f64)>,
    /// `g_i` with `a_i = M0⁻¹ g_i` (scratch, one entry per row).
    grads: Vec<Vector<N>>,
    /// Whether `rows` holds this tick's `a_i`.
    rows_solved: bool,
    /// The active-set solver's tightening of each row (scratch, one entry per row).
    shift: Vec<f64>,
    /// The active-set solver's warm start: the last solve's active set.
    warm: WarmStart<N>,
    report: Vec<ConstraintReport>,
    qp: Option<Box<ClarabelQp<N>>>,
    qp_setups: usize,
}

/// What every row's condition on one tick depends on besides its own terms.
struct RowContext<'a, const N: usize> {
    nominal: &'a NominalState<N>,
    qd: &'a Vector<N>,
    tau: &'a Vector<N>,
    /// `M0⁻¹ τ` (unused when `eager`).
    x: &'a Vector<N>,
    rho: f64,
    /// Whether `a_i = M0⁻¹ g_i` is solved at once (one or two rows).
    eager: bool,
}

impl<const N: usize> RowContext<'_, N> {
    /// One row's condition from its `terms` and `gains`: `g_i` into `grad`, `b_i` (and with
    /// `eager` `a_i`) into `row`, the report's `h`, `L_f h` and margin into `report`.
    /// Returns (all values finite and the terms' degree the gains', margin ≥ 0). Terms
    /// that are not finite or of the wrong degree leave a zero row and the report as it
    /// was. Non-finite terms need no check of their own: any non-finite entry makes `b`
    /// non-finite (`b` sums `k0 h`, the curvature, `g · F` and `g · q̇`, or `∂h/∂q · q̇`,
    /// `∂h/∂q̇ · F` and `k0 h`, with `F`, `q̇` finite and `k0 > 0`, and a product or sum
    /// with an infinity or NaN is never finite), so they are looked at only when `b` is.
    #[inline(always)]
    fn assemble(
        &self,
        terms: &BarrierTerms<N>,
        gains: &EcbfGains,
        row: &mut (Vector<N>, f64),
        grad: &mut Vector<N>,
        report: &mut ConstraintReport,
    ) -> (bool, bool) {
        let Some((g, b, h, lf_h)) = ecbf::condition(terms, gains, self.nominal, self.qd, self.rho)
        else {
            *grad = Vector::zeros();
            *row = (Vector::zeros(), 0.0);
            return (false, true);
        };
        let mut ok = true;
        if !b.is_finite() {
            ok = false;
            if !terms.is_finite() {
                *grad = Vector::zeros();
                *row = (Vector::zeros(), 0.0);
                return (false, true);
            }
        }
        let margin = if self.eager {
            let a = self.nominal.solve(&g);
            if !all_finite(&a) {
                ok = false;
            }
            row.0 = a;
            a.dot(self.tau) + b
        } else {
            g.dot(self.x) + b
        };
        *grad = g;
        row.1 = b;
        *report = ConstraintReport {
            h,
            lf_h,
            nominal_margin: margin,
            active: false,
            slack: 0.0,
        };
        (ok, margin >= 0.0)
    }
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
        settings.check()?;
        Ok(Self {
            sources: Vec::new(),
            gains: Vec::new(),
            terms: Vec::new(),
            settings,
            rows: Vec::new(),
            grads: Vec::new(),
            rows_solved: false,
            shift: Vec::new(),
            warm: WarmStart::default(),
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
        self.sources.push(Source::One(Box::new(barrier)));
        self.push_rows(&[gains]);
        Ok(self)
    }

    /// Adds a group of barrier rows evaluated together (one call per tick for all its
    /// rows), with the gains of each row.
    ///
    /// # Errors
    /// [`FilterError::GainCount`] unless there are as many gains as rows,
    /// [`FilterError::DegreeMismatch`] when a row's gains' order differs from its
    /// relative degree.
    pub fn with_barrier_group(
        mut self,
        group: impl BarrierGroup<N> + Send + Sync + 'static,
        gains: &[EcbfGains],
    ) -> Result<Self, FilterError> {
        let n = group.rows();
        if gains.len() != n {
            return Err(FilterError::GainCount {
                name: if n > 0 {
                    group.row_name(0).to_string()
                } else {
                    String::new()
                },
                rows: n,
                gains: gains.len(),
            });
        }
        for (i, g) in gains.iter().enumerate() {
            if group.row_relative_degree(i) != g.relative_degree() {
                return Err(FilterError::DegreeMismatch {
                    name: group.row_name(i).to_string(),
                    barrier: group.row_relative_degree(i),
                    gains: g.relative_degree(),
                });
            }
        }
        self.sources.push(Source::Group {
            group: Box::new(group),
            rows: n,
        });
        self.push_rows(gains);
        Ok(self)
    }

    /// Storage for the rows of a barrier or group just added with `gains`.
    fn push_rows(&mut self, gains: &[EcbfGains]) {
        let placeholder = BarrierTerms::Position {
            h: 0.0,
            gradient: Vector::zeros(),
            curvature: 0.0,
        };
        for g in gains {
            self.gains.push(*g);
            self.terms.push(placeholder);
            self.rows.push((Vector::zeros(), 0.0));
            self.grads.push(Vector::zeros());
            self.shift.push(0.0);
            self.report.push(ConstraintReport::default());
        }
        self.warm.clear();
        self.qp = None;
    }

    /// Names of the barrier rows, in order.
    pub fn barrier_names(&self) -> Vec<String> {
        self.sources
            .iter()
            .flat_map(|s| (0..s.rows()).map(move |i| s.row_name(i).to_string()))
            .collect()
    }

    /// Number of barrier rows.
    pub fn len(&self) -> usize {
        self.gains.len()
    }

    /// True without barriers.
    pub fn is_empty(&self) -> bool {
        self.gains.is_empty()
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
            this.solve_rows(nominal);
            this.fallback(tau_nominal, limits)
        };
        // Checked after the barriers are evaluated, so that the report is current.
        let bad_input = !all_finite(tau_nominal) || !rho.is_finite();
        let rho = if self.settings.robust {
            rho.max(0.0)
        } else {
            0.0
        };
        // Assemble g_i, b_i and the margins `a_i · τ + b_i = g_i · (M0⁻¹ τ) + b_i` (one
        // solve); `a_i = M0⁻¹ g_i` only once a solve is needed. With one or two rows
        // (needed whenever the filter acts, and a saving of one solve at most) `a_i` is
        // solved at once and the margin is `a_i · τ + b_i`.
        let eager = self.gains.len() <= 2;
        self.rows_solved = eager;
        let x = if eager {
            Vector::zeros()
        } else {
            nominal.solve(tau_nominal)
        };
        let ctx = RowContext {
            nominal,
            qd,
            tau: tau_nominal,
            x: &x,
            rho,
            eager,
        };
        let mut all_ok = true;
        let mut feasible_nominal = true;
        let mut first = 0;
        for source in &self.sources {
            let n = source.rows();
            let end = first + n;
            let rows = self.rows[first..end]
                .iter_mut()
                .zip(&mut self.grads[first..end])
                .zip(&mut self.report[first..end])
                .zip(&self.gains[first..end]);
            match source {
                Source::One(barrier) => {
                    let terms = barrier.terms(q, qd);
                    for (((r, g), rep), gains) in rows {
                        let (ok, feasible) = ctx.assemble(&terms, gains, r, g, rep);
                        all_ok &= ok;
                        feasible_nominal &= feasible;
                    }
                }
                Source::Group { group, .. } => {
                    let terms = &mut self.terms[first..end];
                    group.terms_into(q, qd, terms);
                    for ((((r, g), rep), gains), t) in rows.zip(terms.iter()) {
                        let (ok, feasible) = ctx.assemble(t, gains, r, g, rep);
                        all_ok &= ok;
                        feasible_nominal &= feasible;
                    }
                }
            }
            first = end;
        }
        if !all_ok || bad_input {
            return fallback(self);
        }
        let within_limits = limits.is_none() || clamp(tau_nominal) == *tau_nominal;
        if feasible_nominal && within_limits {
            // Every margin is `≥ 0`: no slack; active flags from the margins.
            let tol = self.settings.active_tolerance;
            for (r, (_, b)) in self.report.iter_mut().zip(&self.rows) {
                r.active = r.nominal_margin <= tol * (1.0 + b.abs());
            }
            let (status, qp) = (FilterStatus::Unconstrained, QpStatus::NotRun);
            return self.output_finished(*tau_nominal, status, qp, false, 0.0);
        }
        if !self.solve_rows(nominal) {
            return fallback(self);
        }
        match self.settings.metric {
            Metric::Torque => self.solve(tau_nominal, limits),
            Metric::Acceleration => {
                // the paper's problem in `u = D⁻¹ τ`: rows `(D a_i) · u + b_i` (the same
                // margins), limits `D⁻¹ τ_lim`, then `τ = D u`
                let m = &nominal.terms.mass_matrix;
                let d = Vector::<N>::from_fn(|i, _| m[(i, i)]);
                if !d.iter().all(|x| x.is_finite() && *x > 0.0) {
                    return fallback(self);
                }
                for (a, _) in &mut self.rows {
                    a.component_mul_assign(&d);
                }
                let scaled = limits.map(|l| TorqueLimits {
                    lower: l.lower.component_div(&d),
                    upper: l.upper.component_div(&d),
                });
                let mut out = self.solve(&tau_nominal.component_div(&d), scaled);
                for (a, _) in &mut self.rows {
                    a.component_div_assign(&d);
                }
                out.tau.component_mul_assign(&d);
                if let Some(l) = limits {
                    // `D (D⁻¹ τ_lim)` is `τ_lim` up to rounding: the limits hold exactly
                    out.tau = l.clamp(&out.tau);
                }
                out
            }
        }
    }

    /// The solve once the nominal torque needs correcting and the `a_i` are known:
    /// closed forms, the active set, clarabel, in this order of preference.
    fn solve(
        &mut self,
        tau_nominal: &Vector<N>,
        limits: Option<TorqueLimits<N>>,
    ) -> FilterOutput<N> {
        let clamp = |u: &Vector<N>| limits.map_or(*u, |l| l.clamp(u));
        let fallback = |this: &mut Self| this.fallback(tau_nominal, limits);
        let (projected, closed) = (FilterStatus::Projected, QpStatus::ClosedForm);
        if self.gains.is_empty() {
            // Torque limits alone: clamping is the exact projection onto the box.
            return self.output(clamp(tau_nominal), projected, closed, false);
        }
        let closed_form = self.settings.backend == Backend::Auto && limits.is_none();
        if closed_form && self.gains.len() == 1 {
            let Some(u) = closed_form::one_constraint(self.rows[0], tau_nominal) else {
                // `a = 0`: no input acts on the violated condition.
                return self.output(*tau_nominal, FilterStatus::Relaxed, closed, false);
            };
            let mut out = self.output(u, projected, closed, false);
            // `u` lies on the condition, active whatever the rounding of its margin.
            self.report[0].active = true;
            out.active = 1;
            return out;
        }
        if closed_form && self.gains.len() == 2 {
            let rows = [self.rows[0], self.rows[1]];
            let tolerance = self.settings.active_tolerance;
            if let Some(u) = closed_form::two_constraints(rows, tau_nominal, tolerance) {
                return self.output(u, projected, closed, true);
            }
        }
        if self.settings.backend == Backend::Auto && self.gains.len() <= ACTIVE_SET_MAX_ROWS {
            match self.solve_active_set(tau_nominal, limits) {
                Ok(out) => return out,
                Err(ActiveSetError::Infeasible) => {
                    // certified infeasible without tightening too: the relaxed problem
                    if let Some(out) = self.solve_relaxed(tau_nominal, limits) {
                        return out;
                    }
                    return fallback(self);
                }
                Err(_) => {}
            }
        }
        self.solve_qp(tau_nominal, limits)
            .unwrap_or_else(|| fallback(self))
    }

    /// The documented fallback: the nominal torque clamped to `limits` (zero if it is not
    /// finite), status `Fallback`.
    fn fallback(
        &mut self,
        tau_nominal: &Vector<N>,
        limits: Option<TorqueLimits<N>>,
    ) -> FilterOutput<N> {
        let tau = limits.map_or(*tau_nominal, |l| l.clamp(tau_nominal));
        let tau = if tau.iter().all(|x| x.is_finite()) {
            tau
        } else {
            Vector::zeros()
        };
        self.output(tau, FilterStatus::Fallback, QpStatus::Failed, false)
    }

    /// Fills in `a_i = M0⁻¹ g_i` of this tick's rows unless done: by one Cholesky solve
    /// per row for up to `N` rows, else from the explicit `M0⁻¹` (computed once, `N`
    /// solves), multiplying only the nonzero entries of `g_i` (a joint-limit row's `a_i`
    /// is a column of `M0⁻¹`). False when an `a_i` is not finite.
    fn solve_rows(&mut self, nominal: &NominalState<N>) -> bool {
        if self.rows_solved {
            return true;
        }
        self.rows_solved = true;
        let rows = self.rows.iter_mut().zip(&self.grads);
        if self.gains.len() > N {
            let inv = nominal.cholesky.inverse();
            for ((a, _), g) in rows {
                *a = Vector::zeros();
                for (j, &gj) in g.iter().enumerate() {
                    if gj != 0.0 {
                        a.axpy(gj, &inv.column(j), 1.0);
                    }
                }
            }
        } else {
            for ((a, _), g) in rows {
                *a = nominal.solve(g);
            }
        }
        self.rows.iter().all(|(a, _)| all_finite(a))
    }

    /// The active-set path: the conditions tightened by the rounding margin
    /// ([`active_set::ACTIVE_SET_SHIFT`], ×1000 once if the first solution still misses a
    /// condition by rounding), warm-started from the last solve. The output once the
    /// returned torque satisfies every condition in floating point.
    ///
    /// # Errors
    /// [`ActiveSetError::Infeasible`] only when the untightened problem is certified
    /// infeasible too (a problem infeasible only after the tightening goes to clarabel);
    /// otherwise the solver's error, or [`ActiveSetError::IterationLimit`] when rounding
    /// defeats both margins.
    fn solve_active_set(
        &mut self,
        tau: &Vector<N>,
        limits: Option<TorqueLimits<N>>,
    ) -> Result<FilterOutput<N>, ActiveSetError> {
        for factor in [1.0, 1e3] {
            active_set::fill_shift(&self.rows, tau, factor, &mut self.shift);
            let u = match active_set::solve(&self.rows, &self.shift, tau, limits, &mut self.warm) {
                Err(ActiveSetError::Infeasible) => {
                    let mut cold = WarmStart::default();
                    return match active_set::solve(&self.rows, &[], tau, limits, &mut cold) {
                        Err(ActiveSetError::Infeasible) => Err(ActiveSetError::Infeasible),
                        _ => Err(ActiveSetError::IterationLimit),
                    };
                }
                r => r?,
            };
            let max_slack = self.finish(&u);
            if max_slack == 0.0 {
                let (status, qp) = (FilterStatus::Projected, QpStatus::ActiveSet);
                return Ok(self.output_finished(u, status, qp, true, max_slack));
            }
        }
        Err(ActiveSetError::IterationLimit)
    }

    /// The relaxed problem alone (the hard one is known infeasible), by clarabel.
    fn solve_relaxed(
        &mut self,
        tau: &Vector<N>,
        limits: Option<TorqueLimits<N>>,
    ) -> Option<FilterOutput<N>> {
        self.set_up_clarabel()?;
        let qp = self.qp.as_deref_mut()?;
        let u = qp.solve_relaxed(&self.rows, limits, tau)?;
        Some(self.output(u, FilterStatus::Relaxed, QpStatus::Infeasible, true))
    }

    /// Sets the clarabel solver pair up unless it is (`None` if clarabel refuses).
    fn set_up_clarabel(&mut self) -> Option<()> {
        if self.qp.is_none() {
            let qp = ClarabelQp::new(self.gains.len(), &self.settings).ok()?;
            self.qp = Some(Box::new(qp));
            self.qp_setups += 1;
        }
        Some(())
    }

    /// The clarabel path: sets the solvers up on the first call, then updates them.
    fn solve_qp(
        &mut self,
        tau: &Vector<N>,
        limits: Option<TorqueLimits<N>>,
    ) -> Option<FilterOutput<N>> {
        self.set_up_clarabel()?;
        let qp = self.qp.as_deref_mut()?;
        let (u, qp, status) = qp.solve(&self.rows, limits, tau)?;
        Some(self.output(u, status, qp, true))
    }

    /// The output for the torque `u`, with the report's slacks and active flags filled in;
    /// `count_active`: the output's count of active conditions is the report's (else 0).
    fn output(
        &mut self,
        u: Vector<N>,
        status: FilterStatus,
        qp: QpStatus,
        count_active: bool,
    ) -> FilterOutput<N> {
        let max_slack = self.finish(&u);
        self.output_finished(u, status, qp, count_active, max_slack)
    }

    /// [`SafetyFilter::output`] after [`SafetyFilter::finish`] for `u` (which returned
    /// `max_slack`).
    fn output_finished(
        &self,
        u: Vector<N>,
        status: FilterStatus,
        qp: QpStatus,
        count_active: bool,
        max_slack: f64,
    ) -> FilterOutput<N> {
        let active = if count_active {
            self.report.iter().filter(|r| r.active).count()
        } else {
            0
        };
        FilterOutput {
            tau: u,
            status,
            qp,
            active,
            max_slack,
        }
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
}
