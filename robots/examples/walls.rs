//! The case for forward-kinematics barriers: the paper's wall scenario (section 4.3)
//! filtered by the wall as printed (eq. 37, `1.5 − r1 sin q1 − r2 sin q2`) and by the wall
//! as forward kinematics (`1.5 − z(tip)`), both generated from `two_link.elgen.toml`, with
//! the true tip height `r1 sin q1 + r2 sin(q1 + q2)` plotted against the wall at 1.5 m.
//!
//! ```text
//! cargo run --release -p elgen-robots --example walls [-- --out docs/figures]
//! ```
//!
//! Writes `wall_printed_vs_fk.svg` into the output folder (default: the workspace's
//! `docs/figures`) and prints each run's minimum clearance. The set-up is the paper's
//! (`elgen_runtime::scenarios::wall` with its default options: 10 s, control and RK4 at
//! 1e-4 s, disturbance on; plant masses 0.5/1.5 kg, nominal model 0.4/1.2 kg).

use std::path::PathBuf;

use elgen_robots::{PrintedWallBarrier, TwoLink, WallBarrier};
use elgen_runtime::metrics::{has_non_finite, min_h, tracking_settle_time};
use elgen_runtime::plot::{decimate, draw_panels, Panel, Series};
use elgen_runtime::scenarios::{wall, FilterMode, RunOptions};
use elgen_runtime::Log;

const WALL: f64 = 1.5;

/// One run: label, log, the log column holding the FK wall `1.5 − z(tip)`, colour, dashed.
struct Run {
    label: &'static str,
    log: Log<2>,
    tip_column: usize,
    color: usize,
    dashed: bool,
}

impl Run {
    fn clearance(&self) -> f64 {
        min_h(&self.log, self.tip_column)
    }

    /// `(t, f(1.5 − z(tip)))` per tick.
    fn series(&self, f: impl Fn(f64) -> f64) -> Series {
        let pts: Vec<(f64, f64)> = self
            .log
            .t
            .iter()
            .zip(&self.log.h[self.tip_column])
            .map(|(&t, &h)| (t, f(h)))
            .collect();
        Series {
            label: self.label.to_string(),
            points: decimate(&pts, 2000),
            color: self.color,
            dashed: self.dashed,
        }
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut out = PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../docs/figures"));
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--out" => out = PathBuf::from(args.next().ok_or("--out needs a folder")?),
            _ => return Err(format!("unknown argument {a:?} (expected --out DIR)").into()),
        }
    }
    std::fs::create_dir_all(&out)?;

    let plant = TwoLink {
        link1_mass: 0.5,
        link2_mass: 1.5,
    };
    let nominal = TwoLink {
        link1_mass: 0.4,
        link2_mass: 1.2,
    };
    let opts = RunOptions::default();
    let printed = PrintedWallBarrier::new(nominal);
    let fk = WallBarrier::new(nominal);
    // columns: the enforced (or, without filter, first monitored) barrier, then the monitor
    let runs = [
        Run {
            label: "NFTSM alone",
            log: wall(&plant, &nominal, printed, fk, FilterMode::Off, &opts)?,
            tip_column: 1,
            color: 5,
            dashed: true,
        },
        Run {
            label: "filter on the printed wall (eq. 37)",
            log: wall(&plant, &nominal, printed, fk, FilterMode::Paper, &opts)?,
            tip_column: 1,
            color: 3,
            dashed: false,
        },
        Run {
            label: "filter on the FK wall 1.5 − z(tip)",
            log: wall(&plant, &nominal, fk, printed, FilterMode::Paper, &opts)?,
            tip_column: 0,
            color: 0,
            dashed: false,
        },
        Run {
            label: "robust filter on the FK wall",
            log: wall(&plant, &nominal, fk, printed, FilterMode::Robust, &opts)?,
            tip_column: 0,
            color: 2,
            dashed: true,
        },
    ];

    for r in &runs {
        assert!(!has_non_finite(&r.log), "{}: non-finite values", r.label);
        let settle =
            tracking_settle_time(&r.log, 0.01).map_or("never".to_string(), |t| format!("{t:.3} s"));
        println!(
            "{:<38} min clearance 1.5 − z(tip) = {:+.4} m (highest tip {:.4} m), settles {settle}",
            r.label,
            r.clearance(),
            WALL - r.clearance(),
        );
    }

    let hline = |y: f64, s: &str| (y, s.to_string());
    let panels = [
        Panel {
            title: "true tip height r1 sin q1 + r2 sin(q1 + q2) (all runs settle by 3 s of 10)"
                .into(),
            y_label: "tip height (m)".into(),
            x_label: "t (s)".into(),
            series: runs
                .iter()
                .map(|r| {
                    // settled by 3 s in every run
                    let mut s = r.series(|h| WALL - h);
                    s.points.retain(|p| p.0 <= 4.0);
                    s
                })
                .collect(),
            hlines: vec![hline(WALL, "wall z = 1.5 m")],
        },
        Panel {
            title: "clearance 1.5 − tip height around the wall (negative: through it)".into(),
            y_label: "clearance (m)".into(),
            x_label: "t (s)".into(),
            series: runs
                .iter()
                .map(|r| {
                    let mut s = r.series(|h| h);
                    s.points.retain(|p| p.0 <= 4.0);
                    // off-scale (far below the wall) as gaps
                    s.points
                        .iter_mut()
                        .filter(|p| p.1 > 0.3)
                        .for_each(|p| p.1 = f64::NAN);
                    s
                })
                .collect(),
            hlines: vec![hline(0.0, "wall")],
        },
    ];
    let path = out.join("wall_printed_vs_fk.svg");
    draw_panels(
        &path,
        "Wall scenario (4.3): printed barrier vs forward-kinematics barrier",
        &panels,
        900,
    )?;
    println!("wrote {}", path.display());
    Ok(())
}
