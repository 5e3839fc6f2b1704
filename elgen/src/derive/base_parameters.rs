//! Base parameters: the minimal set of identifiable combinations of the regressor's
//! parameters, found numerically.
//!
//! The regressor `Y` ([`super::regressor`]) is evaluated at random states (joint limits
//! respected) and stacked into `W` (about three times as many rows as columns), each
//! column scaled to unit norm. Then:
//!
//! * **Which columns.** In column order, a column is *independent* when the part of it
//!   orthogonal to the independent columns before it has a norm above [`RANK_TOL`]
//!   (classical Gram–Schmidt, reorthogonalized once; the columns are unit vectors, so
//!   the test is the sine of the angle to their span). The first columns win: a child
//!   link's parameters are regrouped into its parent's, as in the classical rules
//!   (Gautier & Khalil 1990; Khalil & Dombre 2002, §12.5), and the choice does not
//!   depend on rounding.
//! * **How many.** The numerical rank of the scaled `W` by faer's column-pivoted QR,
//!   `|R_kk| > RANK_TOL · |R_00|`, must equal the number of independent columns (the
//!   derivation fails otherwise).
//! * **The combinations.** `W_dep = W_indep K` solved in the least-squares sense by
//!   faer's QR of `W_indep` (`K = R11⁻¹ R12` of the QR of `[W_indep W_dep]`), so that
//!   `Y π = Y_base β` with `β = π_indep + K π_dep`. Coefficients are rounded to 12
//!   significant digits (the emitted literals stay the same whatever SIMD the
//!   factorization used), those below 1e-10 of a column's scale dropped.
//!
//! `RANK_TOL` = 1e-7: a dependent column's residual is rounding (about 1e-14 on the
//! bundled and corpus robots, measured), an independent one's is at least 1e-4 there; the
//! tolerance sits between with several orders of magnitude either side, and
//! [`BaseParameters::gap`] reports both for the model at hand.

use super::regressor::{regressor_numeric, Column};
use crate::model::{JointKind, Model};
use crate::rng::Rng;

/// Rank tolerance of the unit-norm scaled stacked regressor (see the module docs).
pub const RANK_TOL: f64 = 1e-7;

/// Coefficients of `K` below this, relative to the column scales, are dropped as rounding.
const DROP_TOL: f64 = 1e-10;

/// Significant digits the coefficients are rounded to.
const DIGITS: i32 = 12;

/// Seed of the sample states.
const SEED: u64 = 0x656c_6765_6e5f_6270; // "elgen_bp"

/// The base parameters of a regressor.
#[derive(Debug, Clone, PartialEq)]
pub struct BaseParameters {
    /// Indices (into the regressor's columns) of the independent columns: `Y_base`.
    pub independent: Vec<usize>,
    /// `β_i = π[independent[i]] + Σ_(d, k) k · π[d]`: the dependent columns' coefficients
    /// of each base parameter (column index, coefficient), in column order.
    pub combinations: Vec<Vec<(usize, f64)>>,
    /// Columns that are zero at every sample state (parameters with no effect at all).
    pub zero: Vec<usize>,
    /// The largest residual (sine) of a dependent column and the smallest of an
    /// independent one: how clearly [`RANK_TOL`] separates them.
    pub gap: (f64, f64),
    /// Sample states used, and rows of the stacked regressor.
    pub samples: (usize, usize),
}

impl BaseParameters {
    /// Number of base parameters.
    pub fn len(&self) -> usize {
        self.independent.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.independent.is_empty()
    }

    /// `β` from the full parameter vector `π`.
    pub fn map(&self, pi: &[f64]) -> Vec<f64> {
        self.independent
            .iter()
            .zip(&self.combinations)
            .map(|(&i, comb)| comb.iter().fold(pi[i], |acc, &(d, k)| acc + k * pi[d]))
            .collect()
    }

    /// A full parameter vector with base parameters `beta`: `pi0` with each independent
    /// column's entry set so that [`Self::map`] gives `beta` (the dependent and the
    /// no-effect columns keep `pi0`'s values). Every such vector has the same dynamics.
    pub fn complete(&self, beta: &[f64], pi0: &[f64]) -> Vec<f64> {
        let mut pi = pi0.to_vec();
        for ((&i, comb), &b) in self.independent.iter().zip(&self.combinations).zip(beta) {
            pi[i] = comb.iter().fold(b, |acc, &(d, k)| acc - k * pi0[d]);
        }
        pi
    }

    /// Each base parameter written out with the column names, e.g.
    /// `link2.Izz + 0.09·link3.m + 0.3·link3.mcx` (coefficients to 6 significant digits).
    pub fn expressions(&self, columns: &[Column]) -> Vec<String> {
        self.independent
            .iter()
            .zip(&self.combinations)
            .map(|(&i, comb)| {
                let mut s = columns[i].name.clone();
                for &(d, k) in comb {
                    let (sign, k) = if k < 0.0 { ("−", -k) } else { ("+", k) };
                    if k == 1.0 {
                        s.push_str(&format!(" {sign} {}", columns[d].name));
                    } else {
                        s.push_str(&format!(" {sign} {}·{}", short(k), columns[d].name));
                    }
                }
                s
            })
            .collect()
    }
}

/// `k` to 6 significant digits, without trailing zeros.
fn short(k: f64) -> String {
    let s = format!("{:.*e}", 5, k);
    let (mant, exp) = s.split_once('e').expect("exponent");
    let exp: i32 = exp.parse().expect("exponent");
    if (-4..6).contains(&exp) {
        let v: f64 = s.parse().expect("number");
        let digits = (5 - exp).max(0) as usize;
        let t = format!("{v:.digits$}");
        let t = if t.contains('.') {
            t.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            t
        };
        t
    } else {
        let m = mant.trim_end_matches('0').trim_end_matches('.');
        format!("{m}e{exp}")
    }
}

/// `x` rounded to [`DIGITS`] significant digits.
fn round_sig(x: f64) -> f64 {
    if x == 0.0 || !x.is_finite() {
        return x;
    }
    format!("{:.*e}", (DIGITS - 1) as usize, x)
        .parse()
        .expect("a formatted float parses")
}

/// A random state: positions within the joint limits (revolute joints without them in
/// `[−π, π]`, prismatic ones in `[−0.5, 0.5]` m), velocities and accelerations in
/// `[−2, 2]`.
fn sample_state(model: &Model, rng: &mut Rng) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let q = model
        .coordinates
        .iter()
        .map(|c| {
            let revolute = c
                .body
                .is_none_or(|b| model.bodies()[b].kind == JointKind::Revolute);
            let (dlo, dhi) = if revolute {
                (-std::f64::consts::PI, std::f64::consts::PI)
            } else {
                (-0.5, 0.5)
            };
            match (c.limits.lower, c.limits.upper) {
                (Some(lo), Some(hi)) if lo < hi && hi - lo <= 2.0 * (dhi - dlo) => {
                    rng.uniform(lo, hi)
                }
                _ => rng.uniform(dlo, dhi),
            }
        })
        .collect();
    let n = model.dof();
    let qd = (0..n).map(|_| rng.uniform(-2.0, 2.0)).collect();
    let qdd = (0..n).map(|_| rng.uniform(-2.0, 2.0)).collect();
    (q, qd, qdd)
}

/// Error of [`base_parameters`].
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum BaseError {
    /// The column selection and the pivoted QR disagree on the rank: the tolerance does
    /// not separate the dependent columns from the independent ones for this model.
    #[error(
        "base parameters: the numerical rank is ambiguous ({selected} columns selected, \
         pivoted QR rank {qr_rank}, tolerance {tol:e}); the parameters are too badly scaled"
    )]
    AmbiguousRank {
        /// Columns the selection kept.
        selected: usize,
        /// Rank from faer's column-pivoted QR.
        qr_rank: usize,
        /// The tolerance.
        tol: f64,
    },
}

/// The base parameters of `model`'s regressor with columns `columns`.
///
/// # Errors
/// [`BaseError::AmbiguousRank`] when the two rank decisions disagree.
pub fn base_parameters(model: &Model, columns: &[Column]) -> Result<BaseParameters, BaseError> {
    let p = columns.len();
    let n = model.dof().max(1);
    let states = (3 * p).div_ceil(n).max(4);
    let rows = states * model.dof();
    let mut rng = Rng(SEED);
    // W column-major: w[j][r]
    let mut w: Vec<Vec<f64>> = vec![Vec::with_capacity(rows); p];
    for _ in 0..states {
        let (q, qd, qdd) = sample_state(model, &mut rng);
        let y = regressor_numeric(model, columns, &q, &qd, &qdd);
        for row in &y {
            for (j, v) in row.iter().enumerate() {
                w[j].push(*v);
            }
        }
    }
    let norm = |v: &[f64]| v.iter().map(|x| x * x).sum::<f64>().sqrt();
    let scale: Vec<f64> = w.iter().map(|c| norm(c)).collect();
    let max_scale = scale.iter().copied().fold(0.0, f64::max);
    // exactly (or to rounding) zero columns
    let zero: Vec<usize> = (0..p)
        .filter(|&j| scale[j] <= max_scale * f64::EPSILON * rows as f64)
        .collect();
    let unit: Vec<Vec<f64>> = (0..p)
        .map(|j| {
            if zero.contains(&j) {
                vec![0.0; rows]
            } else {
                w[j].iter().map(|x| x / scale[j]).collect()
            }
        })
        .collect();
    // greedy selection in column order, CGS2
    let mut basis: Vec<Vec<f64>> = Vec::new();
    let mut independent = Vec::new();
    let (mut dep_max, mut indep_min) = (0.0f64, f64::INFINITY);
    for j in 0..p {
        if zero.contains(&j) {
            continue;
        }
        let mut r = unit[j].clone();
        for _ in 0..2 {
            for b in &basis {
                let d: f64 = b.iter().zip(&r).map(|(x, y)| x * y).sum();
                for (ri, bi) in r.iter_mut().zip(b) {
                    *ri -= d * bi;
                }
            }
        }
        let rn = norm(&r);
        if rn > RANK_TOL {
            indep_min = indep_min.min(rn);
            r.iter_mut().for_each(|x| *x /= rn);
            basis.push(r);
            independent.push(j);
        } else {
            dep_max = dep_max.max(rn);
        }
    }
    // the rank by faer's column-pivoted QR
    let wm = faer::Mat::<f64>::from_fn(rows, p, |r, c| unit[c][r]);
    let qr = wm.col_piv_qr();
    let rmat = qr.R();
    let diag: Vec<f64> = (0..rows.min(p)).map(|k| rmat[(k, k)].abs()).collect();
    let r00 = diag.first().copied().unwrap_or(0.0);
    let qr_rank = diag.iter().filter(|&&d| d > RANK_TOL * r00).count();
    if qr_rank != independent.len() {
        return Err(BaseError::AmbiguousRank {
            selected: independent.len(),
            qr_rank,
            tol: RANK_TOL,
        });
    }
    // K: W_indep K = W_dep (least squares, faer's QR of W_indep), on unscaled columns
    let dependent: Vec<usize> = (0..p)
        .filter(|j| !independent.contains(j) && !zero.contains(j))
        .collect();
    let mut combinations: Vec<Vec<(usize, f64)>> = vec![Vec::new(); independent.len()];
    if !dependent.is_empty() && !independent.is_empty() {
        use faer::prelude::SolveLstsq;
        let a = faer::Mat::<f64>::from_fn(rows, independent.len(), |r, c| unit[independent[c]][r]);
        let b = faer::Mat::<f64>::from_fn(rows, dependent.len(), |r, c| unit[dependent[c]][r]);
        let k = a.qr().solve_lstsq(&b);
        for (i, &ci) in independent.iter().enumerate() {
            for (d, &cd) in dependent.iter().enumerate() {
                let ks = k[(i, d)];
                if ks.abs() > DROP_TOL {
                    // unscaled: W_d = Σ_i W_i ks · scale_d / scale_i
                    combinations[i].push((cd, round_sig(ks * scale[cd] / scale[ci])));
                }
            }
        }
    }
    Ok(BaseParameters {
        independent,
        combinations,
        zero,
        gap: (dep_max, indep_min),
        samples: (states, rows),
    })
}

#[cfg(test)]
mod tests {
    use super::short;

    #[test]
    fn short_numbers() {
        assert_eq!(short(0.09), "0.09");
        assert_eq!(short(1.5), "1.5");
        assert_eq!(short(0.425), "0.425");
        assert_eq!(short(1.0 / 3.0), "0.333333");
        assert_eq!(short(1.23456789e-7), "1.23457e-7");
        assert_eq!(short(1234567.0), "1.23457e6");
    }
}
