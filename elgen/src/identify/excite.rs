//! Exciting trajectories for identification (`elgen excite`, `docs/identification.md`).
//!
//! Each coordinate follows a finite Fourier series (Swevers, Ganseman, Tükel, De Schutter
//! and Van Brussel 1997, "Optimal robot excitation and identification"),
//!
//! ```text
//! q_i(t) = q_i0 + Σ_{k=1..K} a_ik/(ω_f k) sin(k ω_f t) − b_ik/(ω_f k) cos(k ω_f t)
//! ```
//!
//! periodic with period `T = 2π/ω_f`, `ω_f = 2π f`, so that `q̇` and `q̈` are exact
//! derivatives and a log of whole periods can be averaged. The coefficients minimise the
//! condition number of the stacked base regressor `W = [Y_base(q(t_j), q̇(t_j), q̈(t_j))]`
//! at [`ExciteSpec::points`] instants `t_j = j T / N` of one period, with each column of
//! `W` scaled to unit norm: the condition number that `elgen identify` checks and reports
//! (scaling a column is choosing the unit of its parameter, which a trajectory cannot
//! change); `Y_base` is the regressor's independent columns
//! ([`crate::derive::base_parameters`]), its singular values faer's.
//!
//! **Limits, by construction.** With `P_i = Σ_k (|a_ik| + |b_ik|)/(ω_f k)`,
//! `V_i = Σ_k |a_ik| + |b_ik|` and `A_i = Σ_k (|a_ik| + |b_ik|) k ω_f`, `|q_i − q_i0| ≤ P_i`,
//! `|q̇_i| ≤ V_i` and `|q̈_i| ≤ A_i` at every instant. Each joint's coefficients are
//! scaled by `s_i = min(1, h_i/P_i, v_i/V_i, α/A_i)` (times `1 − 1e-9`, room for rounding),
//! `h_i` the half-width of its range less the margin, `v_i` its velocity limit, `α` the
//! optional acceleration limit, and its offset `q_i0` placed within the slack
//! `h_i − s_i P_i` around the middle of the range: every candidate is feasible at every
//! instant, not only at samples, and the optimiser needs no penalty. The output samples
//! are checked against the limits once more ([`ExciteError::LimitViolated`] would be an
//! error of this module). Position limits are the URDF `<limit lower upper>` of each
//! coordinate; a coordinate without both (a continuous joint) gets ±π rad around zero, a
//! prismatic one ±0.5 m (the ranges the base parameters are sampled in). Velocity limits
//! are the URDF `velocity` where it is positive and finite (a missing or zero `velocity`
//! is no limit). The coordinates are what is parameterised: a locked joint does not move,
//! and the limits of a mimic joint's follower are not checked.
//!
//! **Optimiser.** A (1+1) evolution strategy with the one-fifth success rule (Rechenberg;
//! Kern, Müller, Hansen et al. 2004): derivative-free, which the objective needs (the
//! scaling to the limits has kinks, and the Coulomb columns are discontinuous), and
//! deterministic given the seed (splitmix64). The variables are dimensionless: `a_ik` and
//! `b_ik` in units of `h_i ω_f` and the offset's place in the slack in `[−1, 1]`
//! (clamped). The start is a uniform random point (the coefficients scaled onto the
//! limits); each step adds a Gaussian step of size `σ` (initially 0.3) to every variable,
//! keeps it when the condition number decreases, and multiplies `σ` by `e^{0.8/d}` on a
//! success and `e^{−0.2/d}` on a failure (`d = 1 + m/2` for `m` variables: constant when
//! one step in five succeeds). When `σ` falls below 1e-6 the run has converged and the
//! strategy restarts from a new random point with `σ = 0.3`; after
//! [`ExciteSpec::iterations`] evaluations the best point of all runs is the result.

use crate::derive::base_parameters::{base_parameters, BaseParameters};
use crate::derive::regressor::{columns, regressor_numeric, Column, RegressorError};
use crate::model::{JointKind, Model};
use crate::rng::Rng;

/// Most output samples [`Excitation::to_csv`] writes (one period at the rate).
pub const MAX_SAMPLES: usize = 10_000_000;

/// Most evaluation points of the condition number.
pub const MAX_POINTS: usize = 100_000;

/// What `s_i` keeps below the bound, so that rounding cannot cross a limit.
const ROOM: f64 = 1.0 - 1e-9;

/// Initial step size of the evolution strategy (dimensionless variables).
const SIGMA0: f64 = 0.3;

/// The evolution strategy restarts when its step size is below this.
const SIGMA_MIN: f64 = 1e-6;

/// What trajectory to look for.
#[derive(Debug, Clone, PartialEq)]
pub struct ExciteSpec {
    /// Harmonics `K` of each joint's Fourier series.
    pub harmonics: usize,
    /// Fundamental frequency `f`, in Hz; the period is `1/f`.
    pub frequency: f64,
    /// Sample rate of the output, in Hz; it must exceed `2 K f` (Nyquist: more than two
    /// samples per period of the highest harmonic).
    pub rate: f64,
    /// Instants of one period at which the condition number is evaluated; at least
    /// `2K + 1`, and enough for as many equations as base parameters.
    pub points: usize,
    /// Margin kept from each end of each joint's range, as a fraction of the range
    /// (`0 ≤ margin < 0.5`).
    pub margin: f64,
    /// Acceleration limit applied to every coordinate [rad/s² or m/s²] (URDF has none).
    pub acceleration: Option<f64>,
    /// Seed of the random start and of the steps.
    pub seed: u64,
    /// Evaluations of the condition number allowed (the start included).
    pub iterations: usize,
    /// Include armature, viscous and Coulomb friction columns in the regressor.
    pub friction: bool,
}

impl Default for ExciteSpec {
    /// 5 harmonics at 0.1 Hz (a 10 s period), output at 100 Hz, 100 evaluation points,
    /// a 5 % margin, no acceleration limit, seed 1, 2000 evaluations, no friction.
    fn default() -> Self {
        Self {
            harmonics: 5,
            frequency: 0.1,
            rate: 100.0,
            points: 100,
            margin: 0.05,
            acceleration: None,
            seed: 1,
            iterations: 2000,
            friction: false,
        }
    }
}

/// Error of [`optimize`].
#[derive(Debug, thiserror::Error)]
pub enum ExciteError {
    /// `K = 0`.
    #[error("--harmonics: 0 harmonics give a trajectory that does not move; at least 1 is needed")]
    NoHarmonics,
    /// The fundamental frequency is not a positive finite number.
    #[error("--frequency: {0} Hz: the fundamental frequency must be positive and finite")]
    Frequency(f64),
    /// The sample rate is not a positive finite number.
    #[error("--rate: {0} Hz: the sample rate must be positive and finite")]
    Rate(f64),
    /// The sample rate does not resolve the highest harmonic.
    #[error("--rate: {rate} Hz is too low for {harmonics} harmonics of {frequency} Hz: the highest harmonic, {} Hz, needs a rate above twice its frequency (more than {} Hz)", *harmonics as f64 * frequency, 2.0 * *harmonics as f64 * frequency)]
    RateTooLow {
        /// The rate asked for.
        rate: f64,
        /// Harmonics.
        harmonics: usize,
        /// Fundamental frequency.
        frequency: f64,
    },
    /// One period at the rate would be too many samples.
    #[error("--rate {rate} Hz over a period of {period} s gives more than {MAX_SAMPLES} samples")]
    TooManySamples {
        /// The rate.
        rate: f64,
        /// The period.
        period: f64,
    },
    /// Too few or too many evaluation points.
    #[error("{points} evaluation points: between {min} and {MAX_POINTS} are needed ({harmonics} harmonics need at least 2K + 1 = {}, {parameters} base parameters of {dof} coordinates at least {} points)", harmonics.saturating_mul(2).saturating_add(1), parameters.div_ceil((*dof).max(1)))]
    Points {
        /// Points asked for.
        points: usize,
        /// The least accepted.
        min: usize,
        /// Harmonics.
        harmonics: usize,
        /// Base parameters.
        parameters: usize,
        /// Coordinates.
        dof: usize,
    },
    /// The margin is not in `[0, 0.5)`.
    #[error("margin {0}: the margin is a fraction of each joint's range kept free at each end, 0 ≤ margin < 0.5")]
    Margin(f64),
    /// The acceleration limit is not positive and finite.
    #[error("acceleration limit {0}: must be positive and finite")]
    Acceleration(f64),
    /// The model has no kinematic tree, or no coordinates.
    #[error("model `{0}`: an exciting trajectory needs a kinematic tree (a URDF) with at least one moving joint")]
    NoTree(String),
    /// A joint's range leaves nothing once the margin is taken.
    #[error("joint `{joint}`: its range [{lower}, {upper}] leaves no room for motion with a margin of {margin} of the range at each end")]
    RangeTooSmall {
        /// The coordinate.
        joint: String,
        /// Its lower limit.
        lower: f64,
        /// Its upper limit.
        upper: f64,
        /// The margin.
        margin: f64,
    },
    /// The base parameters could not be determined.
    #[error(transparent)]
    Regressor(#[from] RegressorError),
    /// A sample of the result is not finite: `f64` overflows for the frequency and
    /// harmonics asked for.
    #[error("joint `{joint}`: the trajectory is not finite at t = {t} s (its accelerations grow as (K·2πf)² times the range: lower --frequency or --harmonics)")]
    NotFinite {
        /// The coordinate.
        joint: String,
        /// The instant.
        t: f64,
    },
    /// A sample of the result breaks a limit (an error of this module: the limits hold by
    /// construction).
    #[error(
        "internal error: joint `{joint}` breaks its {what} limit at t = {t} s ({value} vs {limit})"
    )]
    LimitViolated {
        /// The coordinate.
        joint: String,
        /// Which limit.
        what: &'static str,
        /// The instant.
        t: f64,
        /// The value there.
        value: f64,
        /// The limit.
        limit: f64,
    },
}

/// The limits one coordinate's trajectory respects.
#[derive(Debug, Clone, PartialEq)]
pub struct JointLimits {
    /// The coordinate's name.
    pub name: String,
    /// Lower position limit (the URDF's, or the default range's for a continuous joint).
    pub lower: f64,
    /// Upper position limit.
    pub upper: f64,
    /// Whether `lower`, `upper` come from the model (not the default range).
    pub from_model: bool,
    /// Velocity limit, where the model has one.
    pub velocity: Option<f64>,
    /// Acceleration limit, where the spec sets one.
    pub acceleration: Option<f64>,
    /// The margin: positions stay in `[lower + margin, upper − margin]`.
    pub margin: f64,
}

impl JointLimits {
    fn center(&self) -> f64 {
        0.5 * (self.lower + self.upper)
    }

    /// Half-width of the range less the margin.
    fn half_width(&self) -> f64 {
        0.5 * (self.upper - self.lower) - self.margin
    }
}

/// How much of each limit a trajectory uses (largest over the output samples).
#[derive(Debug, Clone, PartialEq)]
pub struct LimitUse {
    /// `max |q − centre| / (half range)`: at most `1 − 2·margin`.
    pub position: f64,
    /// `max |q̇| / velocity limit`, where there is one.
    pub velocity: Option<f64>,
    /// `max |q̈| / acceleration limit`, where there is one.
    pub acceleration: Option<f64>,
}

/// An optimised exciting trajectory.
#[derive(Debug, Clone, PartialEq)]
pub struct Excitation {
    /// The model's name.
    pub model: String,
    /// The spec it was optimised for.
    pub spec: ExciteSpec,
    /// `ω_f = 2π f` [rad/s].
    pub omega: f64,
    /// Offsets `q_i0`.
    pub offsets: Vec<f64>,
    /// `a[i][k-1] = a_ik` [rad/s or m/s].
    pub a: Vec<Vec<f64>>,
    /// `b[i][k-1] = b_ik`.
    pub b: Vec<Vec<f64>>,
    /// Each coordinate's limits.
    pub limits: Vec<JointLimits>,
    /// Condition number of the column-normalized base regressor at the random start.
    pub initial_condition: f64,
    /// And at the result.
    pub condition: f64,
    /// Evaluations of the condition number.
    pub evaluations: usize,
    /// Restarts of the evolution strategy (each after its step size fell below 1e-6).
    pub restarts: usize,
    /// Base parameters of the regressor.
    pub parameters: usize,
}

/// Output samples of one period at `rate`: `t_j = j / rate` for `t_j < 1/f`.
fn sample_count(frequency: f64, rate: f64) -> usize {
    // rate/f samples per period, rounded up unless within rounding of an integer
    let x = rate / frequency;
    let r = x.round();
    if (x - r).abs() <= 1e-9 * x {
        r as usize
    } else {
        x.ceil() as usize
    }
}

/// Checks the spec's numbers that do not depend on the model.
fn check_spec(spec: &ExciteSpec) -> Result<(), ExciteError> {
    if spec.harmonics == 0 {
        return Err(ExciteError::NoHarmonics);
    }
    if !(spec.frequency.is_finite() && spec.frequency > 0.0) {
        return Err(ExciteError::Frequency(spec.frequency));
    }
    if !(spec.rate.is_finite() && spec.rate > 0.0) {
        return Err(ExciteError::Rate(spec.rate));
    }
    let highest = spec.harmonics as f64 * spec.frequency;
    // both finite and positive here
    if spec.rate <= 2.0 * highest {
        return Err(ExciteError::RateTooLow {
            rate: spec.rate,
            harmonics: spec.harmonics,
            frequency: spec.frequency,
        });
    }
    let x = spec.rate / spec.frequency;
    if !(x.is_finite() && x <= MAX_SAMPLES as f64) {
        return Err(ExciteError::TooManySamples {
            rate: spec.rate,
            period: 1.0 / spec.frequency,
        });
    }
    if !(spec.margin.is_finite() && (0.0..0.5).contains(&spec.margin)) {
        return Err(ExciteError::Margin(spec.margin));
    }
    if let Some(a) = spec.acceleration {
        if !(a.is_finite() && a > 0.0) {
            return Err(ExciteError::Acceleration(a));
        }
    }
    Ok(())
}

/// Each coordinate's limits (see the module docs for the defaults).
///
/// # Errors
/// [`ExciteError::RangeTooSmall`] for a range without room once the margin is taken.
pub fn joint_limits(model: &Model, spec: &ExciteSpec) -> Result<Vec<JointLimits>, ExciteError> {
    model
        .coordinates
        .iter()
        .map(|c| {
            let prismatic = c
                .body
                .is_some_and(|b| model.bodies()[b].kind == JointKind::Prismatic);
            let default = if prismatic { 0.5 } else { std::f64::consts::PI };
            let (lower, upper, from_model) = match (c.limits.lower, c.limits.upper) {
                (Some(lo), Some(hi)) if lo.is_finite() && hi.is_finite() => (lo, hi, true),
                _ => (-default, default, false),
            };
            let margin = spec.margin * (upper - lower);
            let l = JointLimits {
                name: c.name.clone(),
                lower,
                upper,
                from_model,
                velocity: c.limits.velocity.filter(|v| v.is_finite() && *v > 0.0),
                acceleration: spec.acceleration,
                margin,
            };
            let h = l.half_width();
            if !(h > 0.0 && h.is_finite()) {
                return Err(ExciteError::RangeTooSmall {
                    joint: crate::text::comment_text(&c.name),
                    lower,
                    upper,
                    margin: spec.margin,
                });
            }
            Ok(l)
        })
        .collect()
}

/// The problem: the model's base regressor and its limits.
struct Problem<'a> {
    model: &'a Model,
    columns: Vec<Column>,
    base: BaseParameters,
    limits: Vec<JointLimits>,
    harmonics: usize,
    omega: f64,
    /// Evaluation instants.
    times: Vec<f64>,
}

/// The coefficients of one trajectory.
struct Coefficients {
    offsets: Vec<f64>,
    a: Vec<Vec<f64>>,
    b: Vec<Vec<f64>>,
}

impl Problem<'_> {
    /// Variables per coordinate: `2K` coefficients and the offset's place.
    fn per_joint(&self) -> usize {
        2 * self.harmonics + 1
    }

    /// The feasible coefficients of the dimensionless variables `x`.
    fn coefficients(&self, x: &[f64]) -> Coefficients {
        let k = self.harmonics;
        let w = self.omega;
        let mut c = Coefficients {
            offsets: Vec::with_capacity(self.limits.len()),
            a: Vec::with_capacity(self.limits.len()),
            b: Vec::with_capacity(self.limits.len()),
        };
        for (i, l) in self.limits.iter().enumerate() {
            let v = &x[i * self.per_joint()..(i + 1) * self.per_joint()];
            let h = l.half_width();
            let unit = h * w;
            let mut a: Vec<f64> = (0..k).map(|j| v[j] * unit).collect();
            let mut b: Vec<f64> = (0..k).map(|j| v[k + j] * unit).collect();
            let (p, vel, acc) = bounds(&a, &b, w);
            let mut s: f64 = 1.0;
            if p > 0.0 {
                s = s.min(h / p);
            }
            if let (Some(vmax), true) = (l.velocity, vel > 0.0) {
                s = s.min(vmax / vel);
            }
            if let (Some(amax), true) = (l.acceleration, acc > 0.0) {
                s = s.min(amax / acc);
            }
            s *= ROOM;
            for x in a.iter_mut().chain(b.iter_mut()) {
                *x *= s;
            }
            let slack = (h - s * p).max(0.0) * ROOM;
            c.offsets
                .push(l.center() + v[2 * k].clamp(-1.0, 1.0) * slack);
            c.a.push(a);
            c.b.push(b);
        }
        c
    }

    /// The condition number of the column-normalized base regressor along `c` (infinite
    /// for a rank-deficient or non-finite one, never NaN).
    fn condition(&self, c: &Coefficients) -> f64 {
        let n = self.limits.len();
        let nb = self.base.len();
        let rows = self.times.len() * n;
        let mut w = faer::Mat::<f64>::zeros(rows, nb);
        for (j, &t) in self.times.iter().enumerate() {
            let (q, qd, qdd) = evaluate(c, self.omega, t);
            let y = regressor_numeric(self.model, &self.columns, &q, &qd, &qdd);
            for (i, yi) in y.iter().enumerate() {
                for (col, &ci) in self.base.independent.iter().enumerate() {
                    w[(j * n + i, col)] = yi[ci];
                }
            }
        }
        for col in 0..nb {
            let norm = (0..rows)
                .map(|r| w[(r, col)] * w[(r, col)])
                .sum::<f64>()
                .sqrt();
            if !(norm.is_finite() && norm > 0.0) {
                return f64::INFINITY;
            }
            for r in 0..rows {
                w[(r, col)] /= norm;
            }
        }
        let Ok(sv) = w.singular_values() else {
            return f64::INFINITY;
        };
        let max = sv.iter().copied().fold(0.0, f64::max);
        let min = sv.iter().copied().fold(f64::INFINITY, f64::min);
        let cond = max / min;
        if cond.is_finite() && min > 0.0 {
            cond
        } else {
            f64::INFINITY
        }
    }
}

/// `(P, V, A)`: bounds of `|q − q0|`, `|q̇|`, `|q̈|` of one coordinate's series.
fn bounds(a: &[f64], b: &[f64], omega: f64) -> (f64, f64, f64) {
    let (mut p, mut v, mut acc) = (0.0, 0.0, 0.0);
    for (j, (x, y)) in a.iter().zip(b).enumerate() {
        let k = (j + 1) as f64 * omega;
        let m = x.abs() + y.abs();
        p += m / k;
        v += m;
        acc += m * k;
    }
    (p, v, acc)
}

/// `(q, q̇, q̈)` of the series `c` at `t`.
fn evaluate(c: &Coefficients, omega: f64, t: f64) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let n = c.offsets.len();
    let (mut q, mut qd, mut qdd) = (c.offsets.clone(), vec![0.0; n], vec![0.0; n]);
    for i in 0..n {
        for (j, (&a, &b)) in c.a[i].iter().zip(&c.b[i]).enumerate() {
            let wk = (j + 1) as f64 * omega;
            let (s, co) = (wk * t).sin_cos();
            q[i] += (a * s - b * co) / wk;
            qd[i] += a * co + b * s;
            qdd[i] += wk * (b * co - a * s);
        }
    }
    (q, qd, qdd)
}

/// The exciting trajectory of `model` for `spec`: the Fourier coefficients minimising the
/// condition number of the base regressor within the limits (see the module docs).
/// `stage` is told each stage as it starts.
///
/// # Errors
/// A spec out of range (no harmonics, a non-positive frequency or rate, a rate at or below
/// `2 K f`, too few evaluation points), a model without a kinematic tree or coordinates, a
/// joint range with no room for the margin, base parameters that cannot be determined, or
/// a trajectory that overflows `f64` (an extreme frequency).
pub fn optimize_with_progress(
    model: &Model,
    spec: &ExciteSpec,
    stage: &mut dyn FnMut(&str),
) -> Result<Excitation, ExciteError> {
    check_spec(spec)?;
    if model.bodies().is_empty()
        || model.dof() == 0
        || !matches!(model.system, crate::model::System::Tree(_))
    {
        return Err(ExciteError::NoTree(crate::text::comment_text(&model.name)));
    }
    let limits = joint_limits(model, spec)?;
    stage("base parameters");
    let columns = columns(model, spec.friction);
    let base = base_parameters(model, &columns).map_err(RegressorError::from)?;
    let n = model.dof();
    let min_points =
        (spec.harmonics.saturating_mul(2).saturating_add(1)).max(base.len().div_ceil(n));
    if spec.points < min_points || spec.points > MAX_POINTS {
        return Err(ExciteError::Points {
            points: spec.points,
            min: min_points,
            harmonics: spec.harmonics,
            parameters: base.len(),
            dof: n,
        });
    }
    let omega = 2.0 * std::f64::consts::PI * spec.frequency;
    let period = 1.0 / spec.frequency;
    let problem = Problem {
        model,
        columns,
        base,
        limits,
        harmonics: spec.harmonics,
        omega,
        times: (0..spec.points)
            .map(|j| j as f64 * period / spec.points as f64)
            .collect(),
    };
    stage("optimising the trajectory");
    let m = n * problem.per_joint();
    let mut rng = Rng(spec.seed);
    let mut x: Vec<f64> = (0..m).map(|_| rng.uniform(-1.0, 1.0)).collect();
    let budget = spec.iterations.max(1);
    let mut fx = problem.condition(&problem.coefficients(&x));
    let initial = fx;
    let mut evaluations = 1;
    let d = 1.0 + m as f64 / 2.0;
    let (up, down) = ((0.8 / d).exp(), (-0.2 / d).exp());
    let mut sigma = SIGMA0;
    let mut y = vec![0.0; m];
    // the best point of the runs that have ended (restarts)
    let mut best: Option<(Vec<f64>, f64)> = None;
    let mut restarts = 0;
    while evaluations < budget {
        if sigma < SIGMA_MIN {
            // converged: restart from a new random point, keeping the best so far
            if best.as_ref().is_none_or(|(_, fb)| fx < *fb) {
                best = Some((x.clone(), fx));
            }
            x = (0..m).map(|_| rng.uniform(-1.0, 1.0)).collect();
            fx = problem.condition(&problem.coefficients(&x));
            evaluations += 1;
            sigma = SIGMA0;
            restarts += 1;
            continue;
        }
        for (yi, xi) in y.iter_mut().zip(&x) {
            *yi = xi + sigma * rng.normal();
        }
        let fy = problem.condition(&problem.coefficients(&y));
        evaluations += 1;
        if fy < fx {
            std::mem::swap(&mut x, &mut y);
            fx = fy;
            sigma *= up;
        } else {
            sigma *= down;
        }
    }
    if let Some((xb, fb)) = best {
        if fb <= fx {
            (x, fx) = (xb, fb);
        }
    }
    let c = problem.coefficients(&x);
    let ex = Excitation {
        model: model.name.clone(),
        spec: spec.clone(),
        omega,
        offsets: c.offsets,
        a: c.a,
        b: c.b,
        limits: problem.limits,
        initial_condition: initial,
        condition: fx,
        evaluations,
        restarts,
        parameters: problem.base.len(),
    };
    ex.check_limits()?;
    Ok(ex)
}

/// [`optimize_with_progress`] without progress reports.
///
/// # Errors
/// As [`optimize_with_progress`].
pub fn optimize(model: &Model, spec: &ExciteSpec) -> Result<Excitation, ExciteError> {
    optimize_with_progress(model, spec, &mut |_| {})
}

impl Excitation {
    fn coefficients(&self) -> Coefficients {
        Coefficients {
            offsets: self.offsets.clone(),
            a: self.a.clone(),
            b: self.b.clone(),
        }
    }

    /// The period `1/f`, in seconds.
    pub fn period(&self) -> f64 {
        1.0 / self.spec.frequency
    }

    /// `(q, q̇, q̈)` at `t` (exact derivatives of the series).
    pub fn sample(&self, t: f64) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
        evaluate(&self.coefficients(), self.omega, t)
    }

    /// The output instants: one period at the spec's rate, `t_j = j / rate`.
    pub fn times(&self) -> Vec<f64> {
        (0..sample_count(self.spec.frequency, self.spec.rate))
            .map(|j| j as f64 / self.spec.rate)
            .collect()
    }

    /// How much of each limit the output samples use.
    pub fn limit_use(&self) -> Vec<LimitUse> {
        let c = self.coefficients();
        let mut u: Vec<LimitUse> = self
            .limits
            .iter()
            .map(|l| LimitUse {
                position: 0.0,
                velocity: l.velocity.map(|_| 0.0),
                acceleration: l.acceleration.map(|_| 0.0),
            })
            .collect();
        for t in self.times() {
            let (q, qd, qdd) = evaluate(&c, self.omega, t);
            for (i, (l, u)) in self.limits.iter().zip(&mut u).enumerate() {
                let half = 0.5 * (l.upper - l.lower);
                u.position = u.position.max((q[i] - l.center()).abs() / half);
                if let (Some(v), Some(x)) = (l.velocity, u.velocity.as_mut()) {
                    *x = x.max(qd[i].abs() / v);
                }
                if let (Some(a), Some(x)) = (l.acceleration, u.acceleration.as_mut()) {
                    *x = x.max(qdd[i].abs() / a);
                }
            }
        }
        u
    }

    /// Every output sample within the limits (positions with the margin).
    fn check_limits(&self) -> Result<(), ExciteError> {
        let c = self.coefficients();
        for t in self.times() {
            let (q, qd, qdd) = evaluate(&c, self.omega, t);
            for (i, l) in self.limits.iter().enumerate() {
                let violation = |what, value: f64, limit| ExciteError::LimitViolated {
                    joint: crate::text::comment_text(&l.name),
                    what,
                    t,
                    value,
                    limit,
                };
                if !(q[i].is_finite() && qd[i].is_finite() && qdd[i].is_finite()) {
                    return Err(ExciteError::NotFinite {
                        joint: crate::text::comment_text(&l.name),
                        t,
                    });
                }
                let (lo, hi) = (l.lower + l.margin, l.upper - l.margin);
                if q[i] < lo {
                    return Err(violation("lower position", q[i], lo));
                }
                if q[i] > hi {
                    return Err(violation("upper position", q[i], hi));
                }
                if let Some(v) = l.velocity {
                    if qd[i].abs() > v {
                        return Err(violation("velocity", qd[i], v));
                    }
                }
                if let Some(a) = l.acceleration {
                    if qdd[i].abs() > a {
                        return Err(violation("acceleration", qdd[i], a));
                    }
                }
            }
        }
        Ok(())
    }

    /// The trajectory as CSV: `# ` comment lines (model, harmonics, frequency, condition
    /// number, elgen version), the header `t,q1…qn,qd1…qdn,qdd1…qddn` (the columns
    /// `elgen identify` reads, [`crate::identify::read_log`]; the torques `tau1…taun` are
    /// the log's to add), then one period at the spec's rate, numbers in Rust's shortest
    /// round-trip form.
    pub fn to_csv(&self) -> String {
        let n = self.offsets.len();
        let mut s = format!(
            "# exciting trajectory by elgen {} (elgen excite)\n\
             # model: {}\n\
             # harmonics: {}, fundamental frequency: {:?} Hz (period {:?} s), rate: {:?} Hz\n\
             # condition number of the column-normalized base regressor ({} base parameters{}, {} points): {:.6e} (random start {:.6e}, {} evaluations, seed {})\n",
            env!("CARGO_PKG_VERSION"),
            crate::text::comment_text(&self.model),
            self.spec.harmonics,
            self.spec.frequency,
            self.period(),
            self.spec.rate,
            self.parameters,
            if self.spec.friction { " with friction" } else { "" },
            self.spec.points,
            self.condition,
            self.initial_condition,
            self.evaluations,
            self.spec.seed,
        );
        s.push('t');
        for p in ["q", "qd", "qdd"] {
            for i in 1..=n {
                s.push_str(&format!(",{p}{i}"));
            }
        }
        s.push('\n');
        let c = self.coefficients();
        for t in self.times() {
            let (q, qd, qdd) = evaluate(&c, self.omega, t);
            s.push_str(&format!("{t:?}"));
            for v in q.iter().chain(&qd).chain(&qdd) {
                s.push_str(&format!(",{v:?}"));
            }
            s.push('\n');
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The bounds `P, V, A` hold for the series (at a fine grid of one period).
    #[test]
    fn bounds_hold() {
        let c = Coefficients {
            offsets: vec![0.3],
            a: vec![vec![0.5, -0.2, 0.1]],
            b: vec![vec![-0.4, 0.3, 0.05]],
        };
        let w = 2.0 * std::f64::consts::PI * 0.2;
        let (p, v, a) = bounds(&c.a[0], &c.b[0], w);
        for j in 0..10_000 {
            let t = j as f64 * 5.0 / 10_000.0;
            let (q, qd, qdd) = evaluate(&c, w, t);
            assert!((q[0] - 0.3).abs() <= p * (1.0 + 1e-12));
            assert!(qd[0].abs() <= v * (1.0 + 1e-12));
            assert!(qdd[0].abs() <= a * (1.0 + 1e-12));
        }
    }

    #[test]
    fn sample_count_covers_one_period() {
        assert_eq!(sample_count(0.1, 100.0), 1000);
        assert_eq!(sample_count(0.3, 1.0), 4);
    }
}
