//! SVG plots of simulation logs (plotters, SVG backend only: text is emitted as SVG
//! `<text>`, so no system fonts are needed to produce the figures).
//!
//! Long logs are decimated for drawing with a min/max envelope per bucket, so spikes and
//! chattering stay visible in a figure of a few thousand points per line.

use std::path::Path;

use plotters::prelude::*;

use crate::sim::Log;

/// Error while drawing a figure.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("plot {path}: {message}")]
pub struct PlotError {
    /// The file.
    pub path: String,
    /// What went wrong.
    pub message: String,
}

/// One line of a panel; non-finite `y` values split it into segments.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// Legend label.
    pub label: String,
    /// Points `(x, y)`.
    pub points: Vec<(f64, f64)>,
    /// Colour index into the palette.
    pub color: usize,
    /// Dashed (used for references and limits).
    pub dashed: bool,
}

/// One set of axes.
#[derive(Debug, Clone, PartialEq)]
pub struct Panel {
    /// Caption.
    pub title: String,
    /// Y axis label.
    pub y_label: String,
    /// X axis label.
    pub x_label: String,
    /// Lines.
    pub series: Vec<Series>,
    /// Horizontal reference lines `(y, label)` (dashed black), e.g. `h = 0`.
    pub hlines: Vec<(f64, String)>,
}

const PALETTE: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(100, 100, 100),
];

/// Min/max envelope decimation to about `2 * buckets` points.
pub fn decimate(points: &[(f64, f64)], buckets: usize) -> Vec<(f64, f64)> {
    if points.len() <= 2 * buckets || buckets == 0 {
        return points.to_vec();
    }
    let size = points.len().div_ceil(buckets);
    let mut out = Vec::with_capacity(2 * buckets + 2);
    for chunk in points.chunks(size) {
        let (mut lo, mut hi) = (0, 0);
        for (i, p) in chunk.iter().enumerate() {
            if p.1 < chunk[lo].1 {
                lo = i;
            }
            if p.1 > chunk[hi].1 {
                hi = i;
            }
        }
        let (a, b) = if lo <= hi { (lo, hi) } else { (hi, lo) };
        out.push(chunk[a]);
        if b != a {
            out.push(chunk[b]);
        }
    }
    out
}

fn err(path: &Path, e: impl std::fmt::Display) -> PlotError {
    PlotError {
        path: path.display().to_string(),
        message: e.to_string(),
    }
}

/// Draws `panels` stacked vertically into an SVG file of width `width` pixels.
///
/// # Errors
/// Drawing or I/O failures.
pub fn draw_panels(
    path: &Path,
    title: &str,
    panels: &[Panel],
    width: u32,
) -> Result<(), PlotError> {
    let height = 40 + 260 * panels.len() as u32;
    let root = SVGBackend::new(path, (width, height)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(path, e))?;
    let root = root
        .titled(title, ("sans-serif", 20))
        .map_err(|e| err(path, e))?;
    let areas = root.split_evenly((panels.len().max(1), 1));
    for (panel, area) in panels.iter().zip(areas.iter()) {
        let pts = panel.series.iter().flat_map(|s| s.points.iter());
        let (mut x0, mut x1, mut y0, mut y1) = (
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
        );
        for &(x, y) in pts {
            if x.is_finite() && y.is_finite() {
                x0 = x0.min(x);
                x1 = x1.max(x);
                y0 = y0.min(y);
                y1 = y1.max(y);
            }
        }
        for (y, _) in &panel.hlines {
            y0 = y0.min(*y);
            y1 = y1.max(*y);
        }
        if !x0.is_finite() {
            (x0, x1, y0, y1) = (0.0, 1.0, -1.0, 1.0);
        }
        if x1 <= x0 {
            x1 = x0 + 1.0;
        }
        let pad = 0.05 * (y1 - y0).max(1e-12);
        let (y0, y1) = (y0 - pad, y1 + pad);
        let mut chart = ChartBuilder::on(area)
            .caption(&panel.title, ("sans-serif", 15))
            .margin(8)
            .x_label_area_size(32)
            .y_label_area_size(70)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(|e| err(path, e))?;
        chart
            .configure_mesh()
            .x_desc(panel.x_label.as_str())
            .y_desc(panel.y_label.as_str())
            .light_line_style(WHITE.mix(0.0))
            .draw()
            .map_err(|e| err(path, e))?;
        for (y, label) in &panel.hlines {
            let style = ShapeStyle::from(&BLACK).stroke_width(1);
            chart
                .draw_series(DashedLineSeries::new(vec![(x0, *y), (x1, *y)], 6, 4, style))
                .map_err(|e| err(path, e))?
                .label(label.as_str())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK));
        }
        for s in &panel.series {
            let color = PALETTE[s.color % PALETTE.len()];
            let style = ShapeStyle::from(&color).stroke_width(if s.dashed { 1 } else { 2 });
            // Non-finite y values break the line into separate segments.
            let segments: Vec<&[(f64, f64)]> = s
                .points
                .split(|p| !p.1.is_finite())
                .filter(|seg| !seg.is_empty())
                .collect();
            for (k, seg) in segments.iter().enumerate() {
                let pts = decimate(seg, 2000);
                let anno = if s.dashed {
                    chart
                        .draw_series(DashedLineSeries::new(pts, 6, 4, style))
                        .map_err(|e| err(path, e))?
                } else {
                    chart
                        .draw_series(LineSeries::new(pts, style))
                        .map_err(|e| err(path, e))?
                };
                if k == 0 {
                    anno.label(s.label.as_str())
                        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color));
                }
            }
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()
            .map_err(|e| err(path, e))?;
    }
    root.present().map_err(|e| err(path, e))
}

/// A quantity of a log to plot per joint.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Quantity {
    /// `q` (with `q_d` dashed).
    Position,
    /// `q̇` (with `q̇_d` dashed).
    Velocity,
    /// `q − q_d`.
    Error,
    /// `τ`.
    Torque,
    /// `s`.
    Surface,
}

impl Quantity {
    fn label(self) -> (&'static str, &'static str) {
        match self {
            Self::Position => ("q", "rad"),
            Self::Velocity => ("q̇", "rad/s"),
            Self::Error => ("q − q_d", "rad"),
            Self::Torque => ("τ", "N m"),
            Self::Surface => ("s", ""),
        }
    }
}

/// One panel per joint of `quantity` for each run `(label, log)`; positions and velocities
/// also show the reference of the first run, dashed.
///
/// # Errors
/// Drawing or I/O failures.
pub fn joint_figure<const N: usize>(
    path: &Path,
    title: &str,
    runs: &[(&str, &Log<N>)],
    quantity: Quantity,
) -> Result<(), PlotError> {
    let (sym, unit) = quantity.label();
    let mut panels = Vec::new();
    for j in 0..N {
        let mut series = Vec::new();
        for (c, (label, log)) in runs.iter().enumerate() {
            let y: Box<dyn Fn(usize) -> f64> = match quantity {
                Quantity::Position => Box::new(|i| log.q[i][j]),
                Quantity::Velocity => Box::new(|i| log.qd[i][j]),
                Quantity::Error => Box::new(|i| log.q[i][j] - log.q_ref[i][j]),
                Quantity::Torque => Box::new(|i| log.tau[i][j]),
                Quantity::Surface => Box::new(|i| log.s[i][j]),
            };
            series.push(Series {
                label: label.to_string(),
                points: (0..log.len()).map(|i| (log.t[i], y(i))).collect(),
                color: c,
                dashed: false,
            });
        }
        if let (Some((_, log)), true) = (
            runs.first(),
            matches!(quantity, Quantity::Position | Quantity::Velocity),
        ) {
            let r: Vec<(f64, f64)> = (0..log.len())
                .map(|i| {
                    let v = if quantity == Quantity::Position {
                        log.q_ref[i][j]
                    } else {
                        log.qd_ref[i][j]
                    };
                    (log.t[i], v)
                })
                .collect();
            series.push(Series {
                label: "reference".into(),
                points: r,
                color: 5,
                dashed: true,
            });
        }
        panels.push(Panel {
            title: format!("joint {}", j + 1),
            y_label: match quantity {
                Quantity::Error => format!("q{0} − q_d{0} [rad]", j + 1),
                _ if unit.is_empty() => format!("{sym}{}", j + 1),
                _ => format!("{sym}{} [{unit}]", j + 1),
            },
            x_label: "t [s]".into(),
            series,
            hlines: Vec::new(),
        });
    }
    draw_panels(path, title, &panels, 900)
}

/// Barrier values: for each run `(label, log, column)` the barrier column, with `h = 0`.
///
/// # Errors
/// Drawing or I/O failures.
pub fn barrier_figure<const N: usize>(
    path: &Path,
    title: &str,
    runs: &[(&str, &Log<N>, usize)],
    zoom: Option<(f64, f64)>,
) -> Result<(), PlotError> {
    let series: Vec<Series> = runs
        .iter()
        .enumerate()
        .map(|(c, (label, log, k))| Series {
            label: label.to_string(),
            points: (0..log.len()).map(|i| (log.t[i], log.h[*k][i])).collect(),
            color: c,
            dashed: false,
        })
        .collect();
    let mut panels = vec![Panel {
        title: "barrier value".into(),
        y_label: "h".into(),
        x_label: "t [s]".into(),
        series: series.clone(),
        hlines: vec![(0.0, "h = 0".into())],
    }];
    if let Some((lo, hi)) = zoom {
        let clipped = series
            .into_iter()
            .map(|mut s| {
                for p in &mut s.points {
                    if p.1 < lo || p.1 > hi {
                        p.1 = f64::NAN;
                    }
                }
                s
            })
            .collect();
        panels.push(Panel {
            title: format!("zoom: {lo:e} ≤ h ≤ {hi:e}"),
            y_label: "h".into(),
            x_label: "t [s]".into(),
            series: clipped,
            hlines: vec![(0.0, "h = 0".into())],
        });
    }
    draw_panels(path, title, &panels, 900)
}

/// An arm configuration to draw: polyline of joint positions `(x, z)` from the base.
#[derive(Debug, Clone, PartialEq)]
pub struct Snapshot {
    /// Time (s).
    pub t: f64,
    /// Base, elbow, …, tip.
    pub points: Vec<(f64, f64)>,
}

/// A strip of arm snapshots (paper fig. 12): one row per run, one cell per snapshot, with
/// a horizontal wall at `wall` drawn dashed.
///
/// # Errors
/// Drawing or I/O failures.
pub fn arm_strip(
    path: &Path,
    title: &str,
    rows: &[(&str, Vec<Snapshot>)],
    wall: Option<f64>,
) -> Result<(), PlotError> {
    let cols = rows.iter().map(|r| r.1.len()).max().unwrap_or(1).max(1);
    let cell = 190u32;
    let root = SVGBackend::new(
        path,
        (cell * cols as u32 + 20, 40 + 220 * rows.len() as u32),
    )
    .into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(path, e))?;
    let root = root
        .titled(title, ("sans-serif", 20))
        .map_err(|e| err(path, e))?;
    let row_areas = root.split_evenly((rows.len().max(1), 1));
    for ((label, snaps), area) in rows.iter().zip(row_areas.iter()) {
        let area = area
            .titled(label, ("sans-serif", 15))
            .map_err(|e| err(path, e))?;
        let cells = area.split_evenly((1, cols));
        for (snap, cell_area) in snaps.iter().zip(cells.iter()) {
            let mut chart = ChartBuilder::on(cell_area)
                .caption(format!("t = {:.2} s", snap.t), ("sans-serif", 13))
                .margin(4)
                .build_cartesian_2d(-2.0..2.0, -2.0..2.0)
                .map_err(|e| err(path, e))?;
            if let Some(h) = wall {
                let style = ShapeStyle::from(&BLACK).stroke_width(1);
                chart
                    .draw_series(DashedLineSeries::new(
                        vec![(-2.0, h), (2.0, h)],
                        5,
                        3,
                        style,
                    ))
                    .map_err(|e| err(path, e))?;
            }
            for (k, w) in snap.points.windows(2).enumerate() {
                let color = PALETTE[k % PALETTE.len()];
                chart
                    .draw_series(LineSeries::new(
                        w.to_vec(),
                        ShapeStyle::from(&color).stroke_width(3),
                    ))
                    .map_err(|e| err(path, e))?;
            }
            chart
                .draw_series(
                    snap.points
                        .iter()
                        .map(|&p| Circle::new(p, 3, BLACK.filled())),
                )
                .map_err(|e| err(path, e))?;
        }
    }
    root.present().map_err(|e| err(path, e))
}

/// Snapshots of a planar arm from a log at the given times, using `points(q)` for the
/// joint positions (e.g. from [`crate::Dynamics::frame_pose`] projected on x–z).
pub fn snapshots<const N: usize>(
    log: &Log<N>,
    times: &[f64],
    points: impl Fn(&crate::Vector<N>) -> Vec<(f64, f64)>,
) -> Vec<Snapshot> {
    times
        .iter()
        .filter_map(|&t| {
            let i = log.t.iter().position(|&x| x >= t - 1e-12)?;
            Some(Snapshot {
                t: log.t[i],
                points: points(&log.q[i]),
            })
        })
        .collect()
}
