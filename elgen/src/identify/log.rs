//! Reading a log of `q, q̇, q̈, τ` (or of `q, τ`, differentiated) for identification.

use std::path::Path;

use super::IdentifyError;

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
    let layout = Layout {
        names: &names,
        index: &index,
        time: positions_only.then_some(time).flatten(),
        n,
    };
    // the sample lines, parsed in chunks on all cores and joined in order (the first
    // error in the file is the first chunk's that has one)
    let lines: Vec<(usize, &str)> = lines.collect();
    let threads = std::thread::available_parallelism()
        .map_or(1, |t| t.get())
        .min(lines.len().div_ceil(PARSE_CHUNK_LINES))
        .max(1);
    let per = lines.len().div_ceil(threads).max(1);
    let parts: Vec<Result<Part, (usize, String)>> = if threads == 1 {
        vec![layout.parse(&lines)]
    } else {
        std::thread::scope(|scope| {
            let handles: Vec<_> = lines
                .chunks(per)
                .map(|chunk| scope.spawn(|| layout.parse(chunk)))
                .collect();
            handles
                .into_iter()
                .map(|h| h.join().unwrap_or_else(|e| std::panic::resume_unwind(e)))
                .collect()
        })
    };
    let mut s = Samples {
        ignored_columns: ignored,
        ..Samples::default()
    };
    // positions only: (line, t) of each sample
    let mut times: Vec<(usize, f64)> = Vec::new();
    for part in parts {
        let mut part = part.map_err(|(line, message)| err(Some(line), message))?;
        s.q.append(&mut part.q);
        s.qd.append(&mut part.qd);
        s.qdd.append(&mut part.qdd);
        s.tau.append(&mut part.tau);
        times.append(&mut part.times);
    }
    if positions_only {
        differentiate(&mut s, &times, DIFFERENTIATION_WINDOW)
            .map_err(|(line, message)| err(line, message))?;
    }
    Ok(s)
}

/// Fewest sample lines worth a thread of their own when parsing.
const PARSE_CHUNK_LINES: usize = 4096;

/// Where each quantity is in a log's lines.
struct Layout<'h> {
    /// The header's column names.
    names: &'h [&'h str],
    /// `index[g][i]`: the field of quantity `g` (q, qd, qdd, tau) of coordinate `i`.
    index: &'h [Vec<usize>],
    /// For a positions-only log, the field of `t`.
    time: Option<usize>,
    /// Coordinates.
    n: usize,
}

/// The samples of some consecutive lines of a log.
#[derive(Default)]
struct Part {
    q: Vec<Vec<f64>>,
    qd: Vec<Vec<f64>>,
    qdd: Vec<Vec<f64>>,
    tau: Vec<Vec<f64>>,
    times: Vec<(usize, f64)>,
}

impl Layout<'_> {
    /// Parses `lines` (1-based line number, text), or the first error as (line, message).
    fn parse(&self, lines: &[(usize, &str)]) -> Result<Part, (usize, String)> {
        let n = self.n;
        let mut p = Part {
            q: Vec::with_capacity(lines.len()),
            tau: Vec::with_capacity(lines.len()),
            ..Part::default()
        };
        if self.time.is_none() {
            p.qd.reserve(lines.len());
            p.qdd.reserve(lines.len());
        }
        let mut fields: Vec<&str> = Vec::with_capacity(self.names.len());
        for &(line, text) in lines {
            fields.clear();
            fields.extend(text.split(',').map(str::trim));
            if fields.len() != self.names.len() {
                return Err((
                    line,
                    format!(
                        "{} fields, the header has {}",
                        fields.len(),
                        self.names.len()
                    ),
                ));
            }
            let get = |g: usize| -> Result<Vec<f64>, (usize, String)> {
                (0..n)
                    .map(|i| {
                        let field = self.index[g][i];
                        let v: f64 = fields[field].parse().map_err(|_| {
                            (
                                line,
                                format!(
                                    "column `{}`: `{}` is not a number",
                                    self.names[field], fields[field]
                                ),
                            )
                        })?;
                        if v.is_finite() {
                            Ok(v)
                        } else {
                            Err((
                                line,
                                format!("column `{}`: {v} is not finite", self.names[field]),
                            ))
                        }
                    })
                    .collect()
            };
            p.q.push(get(0)?);
            match self.time {
                Some(field) => {
                    let t: f64 = fields[field]
                        .parse()
                        .ok()
                        .filter(|t: &f64| t.is_finite())
                        .ok_or_else(|| {
                            (
                                line,
                                format!("column `t`: `{}` is not a finite number", fields[field]),
                            )
                        })?;
                    p.times.push((line, t));
                }
                None => {
                    p.qd.push(get(1)?);
                    p.qdd.push(get(2)?);
                }
            }
            p.tau.push(get(3)?);
        }
        Ok(p)
    }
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

#[cfg(test)]
mod tests {
    use super::*;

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
