//! The NFTSM gains of a generated controller crate: those of the description's
//! `[controller.nftsm]`, the rest by default, with Assumption 1's disturbance bound `b`
//! derived from the model.
//!
//! ```toml
//! [controller.nftsm]
//! lambda1 = 2.0             # Λ1 > 0: a scalar, or one value per coordinate
//! lambda2 = 1.0             # Λ2 > 0
//! gamma1 = 2.0              # Γ1 > Γ2
//! gamma2 = 1.6667           # 1 < Γ2 < 2
//! m1 = 1.0                  # M1 > 0 (constant part of the switching gain)
//! m2 = 2.0                  # M2 > 0 (linear reaching gain)
//! delta = 3.5e-3            # δ > 0 (boundary layer)
//! b = [12.0, 2.2, 2.8]      # b0, b1, b2 ≥ 0 (Assumption 1); default: from the model
//! model_error = 0.2         # the relative model error the default b covers (0 < e ≤ 1)
//! ```
//!
//! # The default disturbance bound
//!
//! The controller's switching gain is Assumption 1's `ρ = ‖M0⁻¹‖₂ (b0 + b1‖q‖ + b2‖q̇‖)`
//! (an acceleration). The paper's `b = (12, 2.2, 2.8)` is a torque bound for its two-link
//! arm; on a 7-joint arm, whose smallest mass-matrix eigenvalue (the wrist's inertia) is
//! ~10⁻³ kg m², the same `b` gives `ρ ≈ 10⁵ rad/s²`, which a sampled controller cannot
//! apply without blowing up, while the arm's real model errors are far smaller in
//! acceleration terms. The default `b` covers instead a relative model error `e`
//! (`model_error`, default 20 %: masses and inertias known to ±20 %) of the gravity and
//! Coriolis torques, and of an acceleration of 1 rad/s², over the states of the joint
//! limits:
//!
//! ```text
//! b0 = e · max_q λ_min(M(q)) (‖M(q)⁻¹ G(q)‖ + 1 rad/s²)
//! b1 = 0
//! b2 = e · max_q,v λ_min(M(q)) ‖M(q)⁻¹ C(q, v) v‖ / ‖v‖   (per unit speed ‖v‖ = 1 rad/s)
//! ```
//!
//! so that `ρ(q) ≥ e ‖M⁻¹ G‖ + …` at every sampled state: the acceleration error of a model
//! that is `e` off, not more. `q` runs over [`SAMPLE_STATES`] deterministic states inside
//! the limits (`[−π, π]` for unlimited joints) and `v` over as many unit velocities.
//! `λ_min` is estimated by the Lanczos method on `M⁻¹` (through the Cholesky factor of
//! `M`); the reciprocal of the largest Ritz value it returns is never below `λ_min`, so
//! the estimate errs towards a larger `b`.
//! The other gains default to the paper's Table 1 (they act on the tracking errors, in
//! units that do not depend on the model).

use crate::derive::numeric::{Cholesky, Numeric};
use crate::derive::Mat;
use crate::description::{Description, GainEntry};
use crate::model::error::ModelError;
use crate::model::{Model, System};

/// The relative model error the default disturbance bound covers.
pub const DEFAULT_MODEL_ERROR: f64 = 0.5;

/// Number of states (and velocities) the default disturbance bound is taken over.
pub const SAMPLE_STATES: usize = 64;

/// The paper's Table 1 gains, and its `b` (section 4).
pub const PAPER: NftsmScalars = NftsmScalars {
    lambda1: 2.0,
    lambda2: 1.0,
    gamma1: 2.0,
    gamma2: 5.0 / 3.0,
    m1: 1.0,
    m2: 2.0,
    delta: 3.5e-3,
    b: [12.0, 2.2, 2.8],
};

/// Gains with one value for every joint.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NftsmScalars {
    /// Λ1.
    pub lambda1: f64,
    /// Λ2.
    pub lambda2: f64,
    /// Γ1.
    pub gamma1: f64,
    /// Γ2.
    pub gamma2: f64,
    /// M1.
    pub m1: f64,
    /// M2.
    pub m2: f64,
    /// δ.
    pub delta: f64,
    /// b0, b1, b2.
    pub b: [f64; 3],
}

/// The NFTSM gains of a controller, per coordinate, and how they were chosen.
#[derive(Debug, Clone, PartialEq)]
pub struct NftsmSettings {
    /// Diagonal of Λ1.
    pub lambda1: Vec<f64>,
    /// Diagonal of Λ2.
    pub lambda2: Vec<f64>,
    /// Diagonal of Γ1.
    pub gamma1: Vec<f64>,
    /// Diagonal of Γ2.
    pub gamma2: Vec<f64>,
    /// Diagonal of M1.
    pub m1: Vec<f64>,
    /// Diagonal of M2.
    pub m2: Vec<f64>,
    /// δ.
    pub delta: f64,
    /// Assumption 1's b0, b1, b2.
    pub b: [f64; 3],
    /// One sentence per choice: which gains came from the description, which are the
    /// paper's, how `b` was derived.
    pub provenance: Vec<String>,
}

/// The gains of `model`'s controller: `[controller.nftsm]` of `description` where given,
/// the paper's Table 1 otherwise, and `b` derived from the model unless given.
///
/// # Errors
/// [`ModelError::Description`] at key `controller.nftsm.<gain>` for a list of the wrong
/// length or a value that violates the paper's conditions (`Λ1, Λ2, M1, M2, δ > 0`,
/// `1 < Γ2 < 2`, `Γ1 > Γ2`, `b ≥ 0`, `0 < model_error ≤ 1`, all finite); an error of the
/// model's evaluation for a Lagrangian system.
pub fn nftsm_settings(
    model: &Model,
    description: Option<&Description>,
) -> Result<NftsmSettings, ModelError> {
    let n = model.dof();
    let section = description.and_then(|d| d.controller.nftsm.as_ref());
    let err = |key: &str, message: String| match description {
        Some(d) => d.error(&format!("controller.nftsm.{key}"), message),
        None => ModelError::BadOption {
            file: String::new(),
            option: key.into(),
            reason: message,
        },
    };
    let mut provenance = Vec::new();
    let mut given = Vec::new();
    let mut per_joint = |key: &str, entry: Option<&GainEntry>, paper: f64| {
        let values = match entry {
            None => vec![paper; n],
            Some(GainEntry::Scalar(v)) => {
                given.push(key.to_string());
                vec![*v; n]
            }
            Some(GainEntry::PerJoint(v)) => {
                given.push(key.to_string());
                if v.len() != n {
                    return Err(err(
                        key,
                        format!("{} values given, the model has {n} coordinates", v.len()),
                    ));
                }
                v.clone()
            }
        };
        if let Some(x) = values.iter().find(|x| !x.is_finite()) {
            return Err(err(key, format!("{x} is not finite")));
        }
        Ok(values)
    };
    let s = section.cloned().unwrap_or_default();
    let lambda1 = per_joint("lambda1", s.lambda1.as_ref(), PAPER.lambda1)?;
    let lambda2 = per_joint("lambda2", s.lambda2.as_ref(), PAPER.lambda2)?;
    let gamma1 = per_joint("gamma1", s.gamma1.as_ref(), PAPER.gamma1)?;
    let gamma2 = per_joint("gamma2", s.gamma2.as_ref(), PAPER.gamma2)?;
    let m1 = per_joint("m1", s.m1.as_ref(), PAPER.m1)?;
    let m2 = per_joint("m2", s.m2.as_ref(), PAPER.m2)?;
    for (key, v) in [
        ("lambda1", &lambda1),
        ("lambda2", &lambda2),
        ("m1", &m1),
        ("m2", &m2),
    ] {
        if let Some((i, x)) = v.iter().enumerate().find(|(_, x)| **x <= 0.0) {
            return Err(err(
                key,
                format!("must be > 0, coordinate {} has {x}", i + 1),
            ));
        }
    }
    for i in 0..n {
        let (g1, g2) = (gamma1[i], gamma2[i]);
        if !(g2 > 1.0 && g2 < 2.0) {
            return Err(err(
                "gamma2",
                format!("must lie in (1, 2), coordinate {} has {g2}", i + 1),
            ));
        }
        if g1 <= g2 {
            return Err(err(
                "gamma1",
                format!(
                    "must exceed gamma2 (the paper's condition γ1 > γ2), coordinate {} has \
                     γ1 = {g1}, γ2 = {g2}",
                    i + 1
                ),
            ));
        }
    }
    let delta = s.delta.unwrap_or(PAPER.delta);
    if !(delta.is_finite() && delta > 0.0) {
        return Err(err(
            "delta",
            format!("must be finite and > 0, found {delta}"),
        ));
    }
    if s.delta.is_some() {
        given.push("delta".into());
    }
    let model_error = s.model_error.unwrap_or(DEFAULT_MODEL_ERROR);
    if !(model_error.is_finite() && model_error > 0.0 && model_error <= 1.0) {
        return Err(err(
            "model_error",
            format!("must lie in (0, 1], found {model_error}"),
        ));
    }
    if !given.is_empty() {
        provenance.push(format!(
            "{} from the description's [controller.nftsm]",
            given.join(", ")
        ));
    }
    if given.len() < 7 {
        provenance.push(format!(
            "{}: the paper's Table 1 (Λ1 = 2, Λ2 = 1, Γ1 = 2, Γ2 = 5/3, M1 = 1, M2 = 2, \
             δ = 3.5e-3)",
            if given.is_empty() {
                "Λ1, Λ2, Γ1, Γ2, M1, M2, δ"
            } else {
                "the others of Λ1, Λ2, Γ1, Γ2, M1, M2, δ"
            }
        ));
    }
    let b = match s.b {
        Some(b) => {
            if let Some(x) = b.iter().find(|x| !(x.is_finite() && **x >= 0.0)) {
                return Err(err("b", format!("must be finite and >= 0, found {x}")));
            }
            provenance.push("b from the description's [controller.nftsm]".into());
            b
        }
        None => {
            let b = default_disturbance_bound(model, model_error)?;
            provenance.push(format!(
                "b = ({:.3e}, 0, {:.3e}) derived from the model: a {:.0} % error of its \
                 gravity and Coriolis torques and of a 1 rad/s² acceleration over {} \
                 states inside the joint limits (see elgen::gains)",
                b[0],
                b[2],
                model_error * 100.0,
                SAMPLE_STATES
            ));
            b
        }
    };
    Ok(NftsmSettings {
        lambda1,
        lambda2,
        gamma1,
        gamma2,
        m1,
        m2,
        delta,
        b,
        provenance,
    })
}

/// The default `b` of the [module docs](self) for relative model error `e`.
///
/// # Errors
/// Deriving a Lagrangian system's dynamics; a mass matrix that is not positive definite
/// at a sampled state.
pub fn default_disturbance_bound(model: &Model, e: f64) -> Result<[f64; 3], ModelError> {
    let n = model.dof();
    let eval = Evaluator::new(model)?;
    let (mut b0, mut b2) = (0.0f64, 0.0f64);
    for k in 0..SAMPLE_STATES {
        let q = sample_state(model, k);
        let v = unit_velocity(n, k);
        let (m, g, cv) = eval.terms(&q, &v);
        let not_pd = || ModelError::BadOption {
            file: String::new(),
            option: "controller.nftsm.b".into(),
            reason: format!(
                "the mass matrix is not positive definite at q = {q:?}: no disturbance bound \
                 can be derived (give b in [controller.nftsm])"
            ),
        };
        let chol = Cholesky::new(&m).ok_or_else(not_pd)?;
        let lmin = min_eigenvalue(&chol).ok_or_else(not_pd)?;
        let (mg, mc) = (chol.solve(&g), chol.solve(&cv));
        b0 = b0.max(e * lmin * (norm(&mg) + 1.0));
        b2 = b2.max(e * lmin * norm(&mc));
    }
    Ok([b0, 0.0, b2])
}

/// `M(q)`, `G(q)` and `C(q, v) v` of a model.
enum Evaluator<'a> {
    Tree(Numeric<'a>),
    Graph(Box<crate::derive::symbolic::SymbolicDynamics>, Vec<f64>),
}

impl<'a> Evaluator<'a> {
    fn new(model: &'a Model) -> Result<Self, ModelError> {
        Ok(match model.system {
            System::Tree(_) => Evaluator::Tree(Numeric::new(model)),
            System::Lagrangian(_) => Evaluator::Graph(
                Box::new(crate::derive::derive_all(model)?),
                model.default_parameters(),
            ),
        })
    }

    fn terms(&self, q: &[f64], v: &[f64]) -> (Mat<f64>, Vec<f64>, Vec<f64>) {
        match self {
            Evaluator::Tree(num) => (
                num.mass_matrix(q),
                num.gravity(q),
                num.coriolis_times_qd(q, v),
            ),
            Evaluator::Graph(sd, params) => {
                let n = sd.dof;
                let env = crate::sym::Env::new(q, v, &[], params);
                let mut m = Mat::zeros(n);
                for (k, x) in sd.graph.eval(&sd.mass_matrix, &env).into_iter().enumerate() {
                    m.set(k / n, k % n, x);
                }
                (
                    m,
                    sd.graph.eval(&sd.gravity, &env),
                    sd.graph.eval(&sd.coriolis_times_qd, &env),
                )
            }
        }
    }
}

/// The `k`-th deterministic state inside the joint limits (`[−π, π]` without limits): a
/// low-discrepancy point per coordinate.
fn sample_state(model: &Model, k: usize) -> Vec<f64> {
    model
        .coordinates
        .iter()
        .enumerate()
        .map(|(i, c)| {
            let u = ((k as f64 + 0.5) * 0.754_877_666 + (i as f64 + 1.0) * 0.569_840_29).fract();
            let (lo, hi) = match (c.limits.lower, c.limits.upper) {
                (Some(a), Some(b)) if a.is_finite() && b.is_finite() && a < b => (a, b),
                _ => (-std::f64::consts::PI, std::f64::consts::PI),
            };
            lo + (hi - lo) * u
        })
        .collect()
}

/// The `k`-th deterministic unit velocity.
fn unit_velocity(n: usize, k: usize) -> Vec<f64> {
    let v: Vec<f64> = (0..n)
        .map(|i| ((k as f64 + 1.0) * 0.618_033_989 + (i as f64) * 0.414_213_562).fract() - 0.5)
        .collect();
    let l = norm(&v).max(f64::MIN_POSITIVE);
    v.into_iter().map(|x| x / l).collect()
}

fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

/// Most Lanczos steps of [`min_eigenvalue`].
const LANCZOS_STEPS: usize = 40;

/// An estimate of the smallest eigenvalue of `M`, given its Cholesky factor `chol`, never
/// below it: `1/θ` for the
/// largest Ritz value `θ` of `M⁻¹` after at most [`LANCZOS_STEPS`] Lanczos steps
/// with full reorthogonalization (`θ ≤ λ_max(M⁻¹) = 1/λ_min(M)`), stopped when `θ`
/// changes by less than 1e-12 of itself or the Krylov space is invariant (exact then,
/// to rounding: always by step `n`). The Lanczos method converges to the extreme
/// eigenvalue far faster than inverse iteration when the smallest eigenvalues are
/// close together (long chains). `None` if the estimate is not a positive number.
fn min_eigenvalue(chol: &Cholesky) -> Option<f64> {
    let n = chol.n();
    let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();
    let mut v: Vec<f64> = (0..n).map(|i| 1.0 + 0.1 * i as f64).collect();
    let l = norm(&v);
    v.iter_mut().for_each(|x| *x /= l);
    let (mut basis, mut alpha, mut beta) = (Vec::new(), Vec::new(), Vec::new());
    let mut theta = 0.0f64;
    for _ in 0..LANCZOS_STEPS.min(n) {
        let mut w = chol.solve(&v);
        alpha.push(dot(&w, &v));
        basis.push(v);
        // full reorthogonalization, twice (Gram–Schmidt "twice is enough")
        for _ in 0..2 {
            for u in &basis {
                let c = dot(&w, u);
                w.iter_mut().zip(u).for_each(|(x, y)| *x -= c * y);
            }
        }
        let k = alpha.len();
        let t = faer::Mat::<f64>::from_fn(k, k, |i, j| match i.abs_diff(j) {
            0 => alpha[i],
            1 => beta[i.min(j)],
            _ => 0.0,
        });
        let ritz = t.self_adjoint_eigenvalues(faer::Side::Lower).ok()?;
        let largest = *ritz.last()?;
        let converged = (largest - theta).abs() <= 1e-12 * largest.abs();
        theta = largest;
        let b = norm(&w);
        if converged || b <= 1e-13 * theta.abs() {
            break;
        }
        beta.push(b);
        v = w.iter().map(|x| x / b).collect();
    }
    let lmin = 1.0 / theta;
    (lmin.is_finite() && lmin > 0.0).then_some(lmin)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn min_eigenvalue_of_known_matrices() {
        let mat = |rows: &[&[f64]]| {
            let mut m = Mat::zeros(rows.len());
            for (i, r) in rows.iter().enumerate() {
                for (j, &x) in r.iter().enumerate() {
                    m.set(i, j, x);
                }
            }
            m
        };
        let m = mat(&[&[4.0, 1.0, 0.0], &[1.0, 3.0, 0.5], &[0.0, 0.5, 0.1]]);
        // det(M − λI) = −λ³ + 7.1 λ² − 11.45 λ + 0.1 (trace, principal minors, det)
        let p = |x: f64| -(x * x * x) + 7.1 * x * x - 11.45 * x + 0.1;
        let lmin = |m: &Mat<f64>| min_eigenvalue(&Cholesky::new(m)?);
        let l = lmin(&m).unwrap();
        assert!(p(l).abs() < 1e-10, "{l}: p = {}", p(l));
        assert!(l > 0.0 && l < 0.01, "{l}");
        assert_eq!(lmin(&mat(&[&[1.0, 2.0], &[2.0, 1.0]])), None);
    }
}
