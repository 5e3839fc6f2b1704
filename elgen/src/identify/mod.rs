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
}

/// The samples of a log.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Samples {
    /// Positions, one vector per sample.
    pub q: Vec<Vec<f64>>,
    /// Velocities.
    pub qd: Vec<Vec<f64>>,
    /// Accelerations.
    pub qdd: Vec<Vec<f64>>,
    /// Measured torques.
    pub tau: Vec<Vec<f64>>,
    /// Columns of the log that were not used (reported).
    pub ignored_columns: Vec<String>,
    /// For a positions-only log, the Savitzky–Golay window its velocities and
    /// accelerations were differentiated with.
    pub differentiated: Option<usize>,
}

impl Samples {
    /// Number of samples.
    pub fn len(&self) -> usize {
        self.q.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.q.is_empty()
    }
}

/// Reads a CSV log of `n` coordinates: a header naming the columns `q1 … qn`,
/// `qd1 … qdn`, `qdd1 … qddn`, `tau1 … taun` (in any order; other columns, e.g. `t`, are
/// ignored and listed), then one sample a line; empty lines and lines starting with `#`
/// are skipped. A log of positions only (`t`, `q1 … qn`, `tau1 … taun`, no `qd` or
/// `qdd` column) is differentiated (Savitzky–Golay, [`DIFFERENTIATION_WINDOW`]).
///
/// # Errors
/// [`IdentifyError::Log`] naming the line: a missing or repeated column, a line with
/// another number of fields than the header, a field that is not a finite number; for
/// positions only, fewer samples than the window or non-uniform sampling.
pub fn read_log(file: &Path, text: &str, n: usize) -> Result<Samples, IdentifyError> {
    let err = |line: Option<usize>, message: String| IdentifyError::Log {
        file: file.to_path_buf(),
        line,
        message,
    };
    let mut lines = text
        .lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.trim()))
        .filter(|(_, l)| !l.is_empty() && !l.starts_with('#'));
    let (header_line, header) = lines
        .next()
        .ok_or_else(|| err(None, "the log is empty (expected a header line)".into()))?;
    let names: Vec<&str> = header.split(',').map(str::trim).collect();
    let groups = ["q", "qd", "qdd", "tau"];
    let time = names.iter().position(|name| *name == "t");
    // index[g][i]: the field of quantity g, coordinate i
    let mut index = vec![vec![usize::MAX; n]; groups.len()];
    let mut ignored = Vec::new();
    for (field, name) in names.iter().enumerate() {
        let slot = groups.iter().enumerate().find_map(|(g, prefix)| {
            let rest = name.strip_prefix(prefix)?;
            let k: usize = rest.parse().ok()?;
            (rest.chars().all(|c| c.is_ascii_digit()) && (1..=n).contains(&k)).then_some((g, k - 1))
        });
        match slot {
            Some((g, i)) => {
                if index[g][i] != usize::MAX {
                    return Err(err(
                        Some(header_line),
                        format!("column `{name}` appears twice in the header"),
                    ));
                }
                index[g][i] = field;
            }
            None => ignored.push((*name).to_string()),
        }
    }
    // positions only: no velocity or acceleration column at all, and a time column
    let positions_only = time.is_some()
        && index[1..3]
            .iter()
            .all(|g| g.iter().all(|&f| f == usize::MAX));
    let missing: Vec<String> = groups
        .iter()
        .enumerate()
        .filter(|(g, _)| !(positions_only && (1..3).contains(g)))
        .flat_map(|(g, prefix)| {
            let index = &index;
            (0..n)
                .filter(move |&i| index[g][i] == usize::MAX)
                .map(move |i| format!("{prefix}{}", i + 1))
        })
        .collect();
    if !missing.is_empty() {
        return Err(err(
            Some(header_line),
            format!(
                "the header lacks the column{} {} (a log of this {n}-coordinate model needs q1…q{n}, qd1…qd{n}, qdd1…qdd{n}, tau1…tau{n}, or t, q1…q{n}, tau1…tau{n} to differentiate the positions)",
                if missing.len() == 1 { "" } else { "s" },
                missing.join(", ")
            ),
        ));
    }
    if positions_only {
        ignored.retain(|c| c != "t");
    }
    let mut s = Samples {
        ignored_columns: ignored,
        ..Samples::default()
    };
    // positions only: (line, t) of each sample
    let mut times: Vec<(usize, f64)> = Vec::new();
    for (line, text) in lines {
        let fields: Vec<&str> = text.split(',').map(str::trim).collect();
        if fields.len() != names.len() {
            return Err(err(
                Some(line),
                format!("{} fields, the header has {}", fields.len(), names.len()),
            ));
        }
        let get = |g: usize| -> Result<Vec<f64>, IdentifyError> {
            (0..n)
                .map(|i| {
                    let field = index[g][i];
                    let v: f64 = fields[field].parse().map_err(|_| {
                        err(
                            Some(line),
                            format!(
                                "column `{}`: `{}` is not a number",
                                names[field], fields[field]
                            ),
                        )
                    })?;
                    if v.is_finite() {
                        Ok(v)
                    } else {
                        Err(err(
                            Some(line),
                            format!("column `{}`: {v} is not finite", names[field]),
                        ))
                    }
                })
                .collect()
        };
        s.q.push(get(0)?);
        if positions_only {
            let field = time.expect("positions-only logs have a time column");
            let t: f64 = fields[field]
                .parse()
                .ok()
                .filter(|t: &f64| t.is_finite())
                .ok_or_else(|| {
                    err(
                        Some(line),
                        format!("column `t`: `{}` is not a finite number", fields[field]),
                    )
                })?;
            times.push((line, t));
        } else {
            s.qd.push(get(1)?);
            s.qdd.push(get(2)?);
        }
        s.tau.push(get(3)?);
    }
    if positions_only {
        differentiate(&mut s, &times, DIFFERENTIATION_WINDOW)
            .map_err(|(line, message)| err(line, message))?;
    }
    Ok(s)
}

/// Samples in the Savitzky–Golay window of a positions-only log (odd).
pub const DIFFERENTIATION_WINDOW: usize = 21;

/// Degree of the Savitzky–Golay polynomial (4: its second derivative is exact for
/// quintics, as degree 5's would be).
const DIFFERENTIATION_DEGREE: usize = 4;

/// Largest relative deviation of a sampling interval from the mean one.
pub const SAMPLING_JITTER: f64 = 0.01;

/// Velocities and accelerations of a positions-only log by Savitzky–Golay
/// differentiation ([`DIFFERENTIATION_WINDOW`] samples, degree
/// [`DIFFERENTIATION_DEGREE`]): the local least-squares polynomial of each coordinate's
/// positions gives `q`, `q̇`, `q̈` at the window's centre, and the torques are smoothed by
/// the same window's polynomial (both sides of `Y β = τ` filtered alike). The first and
/// last `window / 2` samples are dropped. Needs uniform sampling.
fn differentiate(
    s: &mut Samples,
    times: &[(usize, f64)],
    window: usize,
) -> Result<(), (Option<usize>, String)> {
    let half = window / 2;
    if times.len() < window {
        return Err((
            None,
            format!(
                "{} samples: differentiating positions needs at least {window} (the Savitzky–Golay window)",
                times.len()
            ),
        ));
    }
    let span = times[times.len() - 1].1 - times[0].1;
    let dt = span / (times.len() - 1) as f64;
    for w in times.windows(2) {
        let step = w[1].1 - w[0].1;
        if !(dt > 0.0 && (step - dt).abs() <= SAMPLING_JITTER * dt) {
            return Err((
                Some(w[1].0),
                format!(
                    "t = {}: the step from the previous sample, {step:e} s, is not the log's mean step {dt:e} s within {} % (differentiating positions needs uniform sampling in increasing time)",
                    w[1].1,
                    100.0 * SAMPLING_JITTER
                ),
            ));
        }
    }
    let weights = savitzky_golay(half, DIFFERENTIATION_DEGREE);
    let apply = |c: &[f64], series: &[Vec<f64>], k: usize, i: usize| -> f64 {
        c.iter()
            .enumerate()
            .map(|(j, w)| w * series[k + j - half][i])
            .sum()
    };
    let n = s.q.first().map_or(0, Vec::len);
    let centres = half..times.len() - half;
    let mut out = Samples {
        ignored_columns: std::mem::take(&mut s.ignored_columns),
        ..Samples::default()
    };
    for k in centres {
        out.q
            .push((0..n).map(|i| apply(&weights[0], &s.q, k, i)).collect());
        out.qd.push(
            (0..n)
                .map(|i| apply(&weights[1], &s.q, k, i) / dt)
                .collect(),
        );
        out.qdd.push(
            (0..n)
                .map(|i| 2.0 * apply(&weights[2], &s.q, k, i) / (dt * dt))
                .collect(),
        );
        out.tau
            .push((0..n).map(|i| apply(&weights[0], &s.tau, k, i)).collect());
    }
    out.differentiated = Some(window);
    *s = out;
    Ok(())
}

/// Savitzky–Golay weights on the stencil `−half … half`: rows 0, 1, 2 give the
/// coefficients of `1`, `x`, `x²` of the least-squares polynomial of `degree` (in units
/// of the sampling step), so the value, the first derivative and half the second.
fn savitzky_golay(half: usize, degree: usize) -> [Vec<f64>; 3] {
    let m = 2 * half + 1;
    let x = |j: usize| j as f64 - half as f64;
    let v = faer::Mat::<f64>::from_fn(m, degree + 1, |j, p| x(j).powi(p as i32));
    use faer::prelude::SolveLstsq;
    // (VᵀV)⁻¹ Vᵀ by QR: V = QR, so the coefficients are R⁻¹ Qᵀ y
    let qr = v.qr();
    let pinv = qr.solve_lstsq(faer::Mat::<f64>::identity(m, m));
    [0, 1, 2].map(|p| (0..m).map(|j| pinv[(p, j)]).collect())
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

    fn log_of(times: &[f64], q: impl Fn(f64) -> f64) -> String {
        let mut s = String::from("t,q1,tau1\n");
        for &t in times {
            s.push_str(&format!("{t:e},{:e},{:e}\n", q(t), 2.0 * q(t)));
        }
        s
    }

    /// A quintic's velocity and acceleration from its positions alone: exact to
    /// rounding (the degree-4 Savitzky–Golay second derivative is exact for quintics, the
    /// first derivative and the value for quartics), the torques smoothed alike.
    #[test]
    fn positions_only_logs_are_differentiated() {
        let dt = 0.004;
        let times: Vec<f64> = (0..200).map(|k| 0.3 + k as f64 * dt).collect();
        let q = |t: f64| 0.5 - t + 2.0 * t * t - 0.7 * t.powi(3) + 0.2 * t.powi(4);
        let qd = |t: f64| -1.0 + 4.0 * t - 2.1 * t * t + 0.8 * t.powi(3);
        let qdd = |t: f64| 4.0 - 4.2 * t + 2.4 * t * t;
        let s = read_log(Path::new("q.csv"), &log_of(&times, q), 1).unwrap();
        let half = DIFFERENTIATION_WINDOW / 2;
        assert_eq!(s.len(), times.len() - 2 * half);
        assert!(s.ignored_columns.is_empty(), "{:?}", s.ignored_columns);
        for (k, t) in times[half..times.len() - half].iter().enumerate() {
            assert!((s.q[k][0] - q(*t)).abs() < 1e-12, "q at {t}");
            assert!((s.qd[k][0] - qd(*t)).abs() < 1e-9, "qd at {t}");
            assert!((s.qdd[k][0] - qdd(*t)).abs() < 1e-6, "qdd at {t}");
            assert!((s.tau[k][0] - 2.0 * q(*t)).abs() < 1e-12, "tau at {t}");
        }
        // a quintic term: the acceleration stays exact, the velocity does not
        let q5 = |t: f64| t.powi(5);
        let s = read_log(Path::new("q.csv"), &log_of(&times, q5), 1).unwrap();
        for (k, t) in times[half..times.len() - half].iter().enumerate() {
            assert!((s.qdd[k][0] - 20.0 * t.powi(3)).abs() < 1e-6, "qdd at {t}");
        }
    }

    #[test]
    fn positions_only_logs_need_uniform_sampling_and_a_window() {
        let mut times: Vec<f64> = (0..50).map(|k| k as f64 * 0.01).collect();
        times[30] += 0.002;
        let e = read_log(Path::new("q.csv"), &log_of(&times, f64::sin), 1).unwrap_err();
        let text = e.to_string();
        assert!(text.starts_with("q.csv:32: t = "), "{text}");
        assert!(text.contains("uniform sampling"), "{text}");
        let short: Vec<f64> = (0..DIFFERENTIATION_WINDOW - 1).map(|k| k as f64).collect();
        let e = read_log(Path::new("q.csv"), &log_of(&short, f64::sin), 1).unwrap_err();
        assert!(e.to_string().contains("at least 21"), "{e}");
        // velocities without accelerations: not positions-only, the missing ones named
        let e = read_log(Path::new("q.csv"), "t,q1,qd1,tau1\n0,0,0,0\n", 1).unwrap_err();
        assert!(e.to_string().contains("lacks the column qdd1"), "{e}");
        // positions without a time column
        let e = read_log(Path::new("q.csv"), "q1,tau1\n0,0\n", 1).unwrap_err();
        assert!(e.to_string().contains("qd1, qdd1"), "{e}");
    }
}
