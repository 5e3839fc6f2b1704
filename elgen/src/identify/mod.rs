//! Least-squares identification of a model's base parameters from a log of `q, q̇, q̈, τ`
//! (`elgen identify`, `docs/identification.md`).
//!
//! The base regressor `Y_base(q, q̇, q̈)` ([`crate::derive::base_parameters`]) is stacked
//! over the log's samples and `Y_base β = τ` solved in the least-squares sense, twice:
//! unweighted, then with each joint's equations weighted by the inverse of its residual
//! standard deviation from the first pass (Gautier's weighted least squares, so that a
//! noisy joint does not dominate). The stack is never held whole: blocks of rows are
//! folded into the triangular factor `R_i` of each joint's `[Y_base,i | τ_i]` (faer's QR
//! of `[R_i; block]`), in one pass over the log; a joint's residual for any `β` is
//! `‖R_i [β; −1]‖` and the weighted stack's factor is that of `[w_1 R_1; …; w_n R_n]`, so
//! memory does not grow with the log and the regressor is evaluated once per sample; chunks of
//! the log are factored on all cores and merged in a fixed order. Reported: `β`, each one's standard deviation
//! `σ̂ √((RᵀR)⁻¹)_ii`, the condition number of the column-normalized stack, and the
//! residuals per joint.

use std::path::{Path, PathBuf};

use crate::derive::base_parameters::BaseParameters;
use crate::derive::regressor::{regressor_numeric, Column};
use crate::model::Model;

pub mod consistent;
pub mod excite;
mod log;

pub use log::{read_log, Samples, DIFFERENTIATION_WINDOW, SAMPLING_JITTER};

/// Rows folded into the triangular factor at a time.
const BLOCK_ROWS: usize = 4096;

/// Smallest `σ_min/σ_max` of the column-normalized stack accepted: below, some base
/// parameter is not excited by the log.
pub const MIN_INVERSE_CONDITION: f64 = 1e-10;

/// Error of an identification.
#[derive(Debug, thiserror::Error)]
pub enum IdentifyError {
    /// The log cannot be read or parsed.
    #[error("{}{}: {message}", file.display(), line.map(|l| format!(":{l}")).unwrap_or_default())]
    Log {
        /// The log file.
        file: PathBuf,
        /// Its 1-based line, where the error is.
        line: Option<usize>,
        /// What is wrong.
        message: String,
    },
    /// The log holds too few equations for the base parameters.
    #[error("{}: {samples} samples give {equations} equations, fewer than the {parameters} base parameters (and one more for the residual)", file.display())]
    TooFewSamples {
        /// The log file.
        file: PathBuf,
        /// Samples read.
        samples: usize,
        /// Equations (samples × coordinates).
        equations: usize,
        /// Base parameters.
        parameters: usize,
    },
    /// Some base parameter is not excited by the logged motion.
    #[error("{}: the logged motion does not excite base parameter {index} ({name}): the normalized regressor stack has condition number {condition:.3e} (at most {:.0e} is accepted); log a richer trajectory (more joints moving, varied velocities and accelerations)", file.display(), 1.0 / MIN_INVERSE_CONDITION)]
    NotExcited {
        /// The log file.
        file: PathBuf,
        /// Index of the least excited base parameter.
        index: usize,
        /// Its expression.
        name: String,
        /// The condition number.
        condition: f64,
    },
    /// The model has no regressor (no kinematic tree) or no base parameters.
    #[error(transparent)]
    Regressor(#[from] crate::derive::regressor::RegressorError),
}

/// The result of an identification.
#[derive(Debug, Clone, PartialEq)]
pub struct Identified {
    /// The base parameters written out with the regressor's column names.
    pub names: Vec<String>,
    /// Their identified values.
    pub beta: Vec<f64>,
    /// Their standard deviations.
    pub std: Vec<f64>,
    /// Condition number of the column-normalized, weighted regressor stack.
    pub condition: f64,
    /// Root-mean-square residual of each joint's torque, unweighted fit [N m or N].
    pub residual_rms: Vec<f64>,
    /// The weight of each joint's equations (the inverse of its first-pass residual
    /// standard deviation).
    pub weights: Vec<f64>,
    /// Samples used.
    pub samples: usize,
    /// The same base parameters of the model as loaded (its own inertial values).
    pub nominal: Vec<f64>,
    /// The regressor's column names.
    pub columns: Vec<String>,
    /// A full parameter vector with the identified base parameters: the model's own
    /// values for the dependent columns, the independent ones absorbing the rest
    /// ([`BaseParameters::complete`]); what `--params` reads back.
    pub parameters: Vec<f64>,
    /// The triangular factor `[R | r]` (`B + 1` square, row-major) of the weighted stack
    /// `[Y_base | τ]`: the weighted residual sum of squares of any `β` is
    /// `‖R β − r‖² + ρ²`, `ρ = factor[B][B]` the least-squares residual.
    pub factor: Vec<Vec<f64>>,
    /// The physically consistent fit, when asked for ([`consistent::fit`]).
    pub consistent: Option<consistent::Fit>,
}

/// The triangular factor of a stack `[A | b]` (`B + 1` columns), folded in block by block.
struct Triangle {
    r: faer::Mat<f64>,
    /// Rows not folded yet, row-major.
    block: Vec<f64>,
    cols: usize,
}

impl Triangle {
    fn new(cols: usize) -> Self {
        Self {
            r: faer::Mat::zeros(0, cols),
            block: Vec::new(),
            cols,
        }
    }

    fn push(&mut self, row: &[f64]) {
        debug_assert_eq!(row.len(), self.cols);
        self.block.extend_from_slice(row);
        if self.block.len() == BLOCK_ROWS * self.cols {
            self.fold();
        }
    }

    /// Pushes every row of another factor.
    fn push_factor(&mut self, r: &faer::Mat<f64>, weight: f64) {
        let mut row = vec![0.0; self.cols];
        for i in 0..r.nrows() {
            for (j, x) in row.iter_mut().enumerate() {
                *x = weight * r[(i, j)];
            }
            self.push(&row);
        }
    }

    fn fold(&mut self) {
        if self.block.is_empty() {
            return;
        }
        let (top, cols) = (self.r.nrows(), self.cols);
        let rows = self.block.len() / cols;
        let stack = faer::Mat::<f64>::from_fn(top + rows, cols, |i, j| {
            if i < top {
                self.r[(i, j)]
            } else {
                self.block[(i - top) * cols + j]
            }
        });
        let qr = stack.qr();
        self.r = qr.thin_R().to_owned();
        self.block.clear();
    }

    /// The final factor (at most `cols` rows).
    fn finish(mut self) -> faer::Mat<f64> {
        self.fold();
        self.r
    }
}

/// Samples per chunk of the log: chunks are factored independently (in parallel) and
/// their factors merged in chunk order, so the result does not depend on the number of
/// threads.
const CHUNK_SAMPLES: usize = 8 * BLOCK_ROWS;

/// Each joint's triangular factor of `[Y_base,i | τ_i]` over the samples `range`.
fn factor_chunk(
    model: &Model,
    columns: &[Column],
    base: &BaseParameters,
    samples: &Samples,
    range: std::ops::Range<usize>,
) -> Vec<faer::Mat<f64>> {
    let n = model.dof();
    let b = base.len();
    let mut joints: Vec<Triangle> = (0..n).map(|_| Triangle::new(b + 1)).collect();
    let mut row = vec![0.0; b + 1];
    for k in range {
        let y = regressor_numeric(
            model,
            columns,
            &samples.q[k],
            &samples.qd[k],
            &samples.qdd[k],
        );
        for (i, yi) in y.iter().enumerate() {
            for (x, &c) in row.iter_mut().zip(&base.independent) {
                *x = yi[c];
            }
            row[b] = samples.tau[k][i];
            joints[i].push(&row);
        }
    }
    joints.into_iter().map(Triangle::finish).collect()
}

/// Each joint's triangular factor over the whole log: [`CHUNK_SAMPLES`]-sample chunks
/// on as many threads as the machine has (at most one per chunk), merged in order.
fn factor_joints(
    model: &Model,
    columns: &[Column],
    base: &BaseParameters,
    samples: &Samples,
) -> Vec<faer::Mat<f64>> {
    factor_joints_in_chunks(model, columns, base, samples, CHUNK_SAMPLES)
}

/// [`factor_joints`] with chunks of `chunk` samples.
fn factor_joints_in_chunks(
    model: &Model,
    columns: &[Column],
    base: &BaseParameters,
    samples: &Samples,
    chunk: usize,
) -> Vec<faer::Mat<f64>> {
    let chunks: Vec<std::ops::Range<usize>> = (0..samples.len())
        .step_by(chunk)
        .map(|s| s..(s + chunk).min(samples.len()))
        .collect();
    if chunks.len() <= 1 {
        return factor_chunk(model, columns, base, samples, 0..samples.len());
    }
    let threads = std::thread::available_parallelism()
        .map_or(1, |t| t.get())
        .min(chunks.len());
    let mut parts: Vec<(usize, Vec<faer::Mat<f64>>)> = std::thread::scope(|scope| {
        let handles: Vec<_> = (0..threads)
            .map(|t| {
                let chunks = &chunks;
                scope.spawn(move || {
                    (t..chunks.len())
                        .step_by(threads)
                        .map(|c| {
                            (
                                c,
                                factor_chunk(model, columns, base, samples, chunks[c].clone()),
                            )
                        })
                        .collect::<Vec<_>>()
                })
            })
            .collect();
        handles
            .into_iter()
            .flat_map(|h| h.join().unwrap_or_else(|e| std::panic::resume_unwind(e)))
            .collect()
    });
    parts.sort_by_key(|(c, _)| *c);
    let b = base.len();
    (0..model.dof())
        .map(|i| {
            let mut t = Triangle::new(b + 1);
            for (_, part) in &parts {
                t.push_factor(&part[i], 1.0);
            }
            t.finish()
        })
        .collect()
}

/// Back substitution `R x = c` for the leading `b × b` block of `r` and its column `b`.
fn back_substitute(r: &faer::Mat<f64>, b: usize) -> Vec<f64> {
    let mut x = vec![0.0; b];
    for i in (0..b).rev() {
        let s: f64 = ((i + 1)..b).map(|j| r[(i, j)] * x[j]).sum();
        x[i] = (r[(i, b)] - s) / r[(i, i)];
    }
    x
}

/// Identifies the base parameters `base` of `model` (regressor `columns`) from `samples`
/// read from `file`.
///
/// # Errors
/// [`IdentifyError::TooFewSamples`], [`IdentifyError::NotExcited`].
pub fn identify(
    model: &Model,
    columns: &[Column],
    base: &BaseParameters,
    samples: &Samples,
    file: &Path,
) -> Result<Identified, IdentifyError> {
    let n = model.dof();
    let b = base.len();
    let equations = samples.len() * n;
    if equations < b + 1 {
        return Err(IdentifyError::TooFewSamples {
            file: file.to_path_buf(),
            samples: samples.len(),
            equations,
            parameters: b,
        });
    }
    let names = base.expressions(columns);
    // one pass over the log: the triangular factor of each joint's equations
    // `[Y_base,i | τ_i]`; the residuals of any β and every weighting follow from them
    let joints = factor_joints(model, columns, base, samples);
    // the factor of the stack with joint i's equations weighted by w_i
    let combine = |weights: &[f64]| -> faer::Mat<f64> {
        let mut t = Triangle::new(b + 1);
        for (ri, &w) in joints.iter().zip(weights) {
            t.push_factor(ri, w);
        }
        t.finish()
    };
    // pass 1, unweighted; the residual of joint i is ‖R_i [β; −1]‖
    let r0 = combine(&vec![1.0; n]);
    check_excitation(&r0, b, &names, file)?;
    let beta0 = back_substitute(&r0, b);
    let residual_rms: Vec<f64> = joints
        .iter()
        .map(|ri| {
            let sq: f64 = (0..ri.nrows())
                .map(|r| {
                    let e: f64 = (0..b).map(|c| ri[(r, c)] * beta0[c]).sum::<f64>() - ri[(r, b)];
                    e * e
                })
                .sum();
            (sq / samples.len() as f64).sqrt()
        })
        .collect();
    // pass 2: each joint weighted by 1/σ_i (a joint without residual gets the largest
    // weight the others allow, so no division by zero)
    let floor = residual_rms.iter().copied().fold(0.0, f64::max) * 1e-6;
    let weights: Vec<f64> = residual_rms
        .iter()
        .map(|&s| {
            if s > floor && s > 0.0 {
                1.0 / s
            } else if floor > 0.0 {
                1.0 / floor
            } else {
                1.0
            }
        })
        .collect();
    let r = combine(&weights);
    let condition = check_excitation(&r, b, &names, file)?;
    let beta = back_substitute(&r, b);
    // σ̂² of the weighted equations, (RᵀR)⁻¹ from R⁻¹
    let dof = (equations - b) as f64;
    let sigma2 = r[(b, b)] * r[(b, b)] / dof;
    let mut rinv = vec![vec![0.0; b]; b];
    for col in 0..b {
        for i in (0..=col).rev() {
            let rhs = if i == col { 1.0 } else { 0.0 };
            let s: f64 = ((i + 1)..=col).map(|j| r[(i, j)] * rinv[j][col]).sum();
            rinv[i][col] = (rhs - s) / r[(i, i)];
        }
    }
    let std: Vec<f64> = (0..b)
        .map(|i| (sigma2 * rinv[i].iter().map(|x| x * x).sum::<f64>()).sqrt())
        .collect();
    let pi0 =
        crate::derive::regressor::parameters::<f64>(model, &model.default_parameters(), columns);
    Ok(Identified {
        names,
        parameters: base.complete(&beta, &pi0),
        nominal: base.map(&pi0),
        columns: columns.iter().map(|c| c.name.clone()).collect(),
        factor: (0..=b)
            .map(|i| {
                (0..=b)
                    .map(|j| if i < r.nrows() { r[(i, j)] } else { 0.0 })
                    .collect()
            })
            .collect(),
        consistent: None,
        beta,
        std,
        condition,
        residual_rms,
        weights,
        samples: samples.len(),
    })
}

/// `id` with the physically consistent fit ([`consistent::fit`]): its
/// [`Identified::parameters`] become the consistent ones (what `--params` reads back);
/// `beta` and `std` stay the least-squares estimate's, the consistent base parameters
/// are in [`Identified::consistent`].
pub fn with_consistent_fit(
    mut id: Identified,
    model: &Model,
    columns: &[Column],
    base: &BaseParameters,
) -> Identified {
    let pi0 =
        crate::derive::regressor::parameters::<f64>(model, &model.default_parameters(), columns);
    let fit = consistent::fit(&id.factor, base, columns, &pi0, &|b| {
        model.bodies()[b].name.clone()
    });
    id.parameters.clone_from(&fit.parameters);
    id.consistent = Some(fit);
    id
}

/// An identification from a log, as `elgen identify` runs it ([`identify_log`]).
#[derive(Debug, Clone, PartialEq)]
pub struct LogIdentification {
    /// The result.
    pub identified: Identified,
    /// The regressor's columns the parameters belong to.
    pub columns: Vec<Column>,
    /// Columns of the log that were not used.
    pub ignored_columns: Vec<String>,
    /// For a positions-only log, the Savitzky–Golay window it was differentiated with.
    pub differentiated: Option<usize>,
}

/// `elgen identify MODEL --log FILE [--friction] [--consistent]`, in process: reads the
/// log `text` ([`read_log`]; `file` names it in messages), finds the base parameters of
/// the regressor (with friction columns when `friction`), identifies them ([`identify`])
/// and, when `consistent`, fits physically consistent parameters
/// ([`with_consistent_fit`]). `stage` is told each stage as it starts.
///
/// # Errors
/// A model without a kinematic tree, a log that does not read, too few samples or an
/// unexcited base parameter.
pub fn identify_log(
    model: &Model,
    file: &Path,
    text: &str,
    friction: bool,
    consistent: bool,
    stage: &mut dyn FnMut(&str),
) -> Result<LogIdentification, IdentifyError> {
    use crate::derive::regressor::RegressorError;
    if model.bodies().is_empty() {
        return Err(RegressorError::NotATree(crate::text::comment_text(&model.name)).into());
    }
    stage("reading the log");
    let samples = read_log(file, text, model.dof())?;
    stage("base parameters");
    let columns = crate::derive::regressor::columns(model, friction);
    let base = crate::derive::base_parameters::base_parameters(model, &columns)
        .map_err(RegressorError::from)?;
    stage("least squares");
    let mut identified = identify(model, &columns, &base, &samples, file)?;
    if consistent {
        stage("physically consistent fit");
        identified = with_consistent_fit(identified, model, &columns, &base);
    }
    Ok(LogIdentification {
        identified,
        columns,
        ignored_columns: samples.ignored_columns,
        differentiated: samples.differentiated,
    })
}

/// The bodies whose parameters in `id.parameters` are not physically consistent (a
/// pseudo-inertia with a negative eigenvalue beyond rounding).
pub fn inconsistent_bodies<'m>(
    id: &Identified,
    model: &'m Model,
    columns: &[Column],
) -> Vec<&'m str> {
    let mut out = Vec::new();
    for (b, body) in model.bodies().iter().enumerate() {
        let cols: Vec<usize> = columns
            .iter()
            .enumerate()
            .filter(|(_, c)| matches!(c.kind, crate::derive::regressor::ColumnKind::Inertial { body, .. } if body == b))
            .map(|(j, _)| j)
            .collect();
        if cols.len() != 10 {
            continue;
        }
        let p: [f64; 10] = std::array::from_fn(|k| id.parameters[cols[k]]);
        let scale = p.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        if consistent::pseudo_inertia_min_eigenvalue(&p) < -1e-12 * scale.max(1e-300) {
            out.push(body.name.as_str());
        }
    }
    out
}

/// The condition number of the column-normalized factor `R` (its columns' norms are the
/// stack's), or [`IdentifyError::NotExcited`] naming the least excited parameter.
fn check_excitation(
    r: &faer::Mat<f64>,
    b: usize,
    names: &[String],
    file: &Path,
) -> Result<f64, IdentifyError> {
    let norms: Vec<f64> = (0..b)
        .map(|j| (0..=j).map(|i| r[(i, j)] * r[(i, j)]).sum::<f64>().sqrt())
        .collect();
    let scaled = faer::Mat::<f64>::from_fn(b, b, |i, j| {
        if i <= j && norms[j] > 0.0 {
            r[(i, j)] / norms[j]
        } else {
            0.0
        }
    });
    let sv = scaled.singular_values().unwrap_or_default();
    let (max, min) = (
        sv.iter().copied().fold(0.0, f64::max),
        sv.iter().copied().fold(f64::INFINITY, f64::min),
    );
    let condition = if min > 0.0 { max / min } else { f64::INFINITY };
    if min.is_nan() || min <= MIN_INVERSE_CONDITION * max {
        // the least excited: the smallest normalized diagonal of R
        let index = (0..b)
            .min_by(|&i, &j| {
                let d = |k: usize| {
                    if norms[k] > 0.0 {
                        r[(k, k)].abs() / norms[k]
                    } else {
                        0.0
                    }
                };
                d(i).total_cmp(&d(j))
            })
            .unwrap_or(0);
        return Err(IdentifyError::NotExcited {
            file: file.to_path_buf(),
            index,
            name: names.get(index).cloned().unwrap_or_default(),
            condition,
        });
    }
    Ok(condition)
}

impl Identified {
    /// The result as TOML: the condition number, the residuals and weights, the same
    /// base parameters of the model as loaded (`nominal`), one `[[base_parameter]]` table
    /// each (expression, value, standard deviation), and one `[[parameter]]` table per
    /// regressor column with the full parameters ([`Identified::parameters`]), which
    /// `--params` reads back ([`crate::model::params`]).
    pub fn to_toml(&self, model: &str, log: &str) -> String {
        let mut s = format!(
            "# Base parameters identified by `elgen identify` (least squares, weighted per joint).\n\
             model = {}\nlog = {}\nsamples = {}\ncondition_number = {:e}\n\
             residual_rms = {:?}\nweights = {:?}\n\
             # the same base parameters of the model as loaded (its own inertial values)\n\
             nominal = {:?}\n",
            toml::Value::String(model.to_string()),
            toml::Value::String(log.to_string()),
            self.samples,
            self.condition,
            self.residual_rms,
            self.weights,
            self.nominal,
        );
        if let Some(fit) = &self.consistent {
            s.push_str(&format!(
                "# the physically consistent fit (--consistent): weighted residual sums of squares\n\
                 # of it and of least squares, Newton steps, convergence, smallest eigenvalue of\n\
                 # each body's pseudo-inertia (consistent fit, least-squares completion)\n\
                 consistent_rss = {:e}\nleast_squares_rss = {:e}\nconsistent_iterations = {}\nconsistent_converged = {}\n",
                fit.rss.0, fit.rss.1, fit.iterations, fit.converged
            ));
            for (name, a, b) in &fit.min_eigenvalues {
                s.push_str(&format!(
                    "# {name}: {a:.3e} / {b:.3e}\n",
                    name = crate::text::comment_text(name)
                ));
            }
        }
        for (i, name) in self.names.iter().enumerate() {
            let rel = if self.beta[i] != 0.0 {
                100.0 * self.std[i] / self.beta[i].abs()
            } else {
                f64::INFINITY
            };
            s.push_str(&format!(
                "\n[[base_parameter]]\nindex = {i}\nexpression = {}\nvalue = {:e}\nstd = {:e}\nrelative_std_percent = {}\n",
                toml::Value::String(name.to_string()),
                self.beta[i],
                self.std[i],
                if rel.is_finite() { format!("{rel:.3}") } else { "inf".into() }
            ));
            if let Some(fit) = &self.consistent {
                s.push_str(&format!("consistent_value = {:e}\n", fit.beta[i]));
            }
        }
        s.push_str(if self.consistent.is_some() {
            "\n# The physically consistent full parameters: `elgen MODEL --params THIS_FILE` reads them.\n"
        } else {
            "\n# A full parameter set with these base parameters (the model's own values for the\n\
             # columns that only act in combinations): `elgen MODEL --params THIS_FILE` reads it.\n"
        });
        for (c, v) in self.columns.iter().zip(&self.parameters) {
            s.push_str(&format!(
                "\n[[parameter]]\ncolumn = {}\nvalue = {v:e}\n",
                toml::Value::String(c.to_string()),
            ));
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Chunked, parallel factoring gives the factor of the whole stack: `RᵀR` (the normal
    /// matrix, invariant under the factor's row signs) equal to one pass's to rounding.
    #[test]
    fn chunked_factors_equal_one_pass() {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../robots/ur5_robot.urdf");
        let (model, _) =
            crate::load_model(&path, &crate::model::options::ModelOptions::default()).unwrap();
        let columns = crate::derive::regressor::columns(&model, false);
        let base = crate::derive::base_parameters::base_parameters(&model, &columns).unwrap();
        let n = model.dof();
        let mut samples = Samples::default();
        let mut x = 0.37_f64;
        let mut next = || {
            x = (x * 3.9 * (1.0 - x)).clamp(1e-6, 1.0 - 1e-6);
            2.0 * x - 1.0
        };
        for _ in 0..150 {
            samples.q.push((0..n).map(|_| 3.0 * next()).collect());
            samples.qd.push((0..n).map(|_| next()).collect());
            samples.qdd.push((0..n).map(|_| next()).collect());
            samples.tau.push((0..n).map(|_| 10.0 * next()).collect());
        }
        let one = factor_chunk(&model, &columns, &base, &samples, 0..samples.len());
        let chunked = factor_joints_in_chunks(&model, &columns, &base, &samples, 17);
        let normal = |r: &faer::Mat<f64>| r.transpose() * r;
        for (a, b) in one.iter().zip(&chunked) {
            let (a, b) = (normal(a), normal(b));
            let scale = (0..a.nrows()).map(|i| a[(i, i)]).fold(0.0, f64::max);
            for i in 0..a.nrows() {
                for j in 0..a.ncols() {
                    assert!(
                        (a[(i, j)] - b[(i, j)]).abs() <= 1e-12 * scale,
                        "({i}, {j}): {} vs {}",
                        a[(i, j)],
                        b[(i, j)]
                    );
                }
            }
        }
    }
}
