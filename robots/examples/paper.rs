//! Reproduces the paper's section 4 (three experiments) and writes every figure (SVG) and
//! the metrics table (markdown + CSV).
//!
//! ```text
//! cargo run --release -p elgen-robots --example paper -- --out docs/figures [--logs] [--oracle]
//! ```
//!
//! `--logs` also writes each run's log as CSV (decimated to 100 Hz) under `<out>/logs/`.
//! The plant and the nominal model are the model elgen generates from
//! `robots/two_link.urdf` + `two_link.elgen.toml` (`elgen_robots::TwoLink`, masses as
//! fields: 0.5/1.5 for the plant, 0.4/1.2 for the controller's nominal model); `--oracle`
//! runs the hand-written oracle (`elgen_runtime::reference::two_link`) instead, which gives
//! the same figures. Everything below is generic over `Dynamics<2>`.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use elgen_runtime::metrics::*;
use elgen_runtime::plot::{self, Quantity};
use elgen_runtime::reference::two_link::{self, PrintedWall, TipWall};
use elgen_runtime::scenarios::*;
use elgen_runtime::{Barrier, Dynamics, Integrator, Log, Vector};

struct Row {
    section: &'static str,
    claim: String,
    paper: String,
    ours: String,
    key: &'static str,
    value: f64,
}

fn opt(x: Option<f64>) -> (String, f64) {
    match x {
        Some(v) => (format!("{v:.3} s"), v),
        None => ("never".into(), f64::NAN),
    }
}

fn slice<const N: usize>(log: &Log<N>, t0: f64, t1: f64) -> Log<N> {
    let idx: Vec<usize> = (0..log.len())
        .filter(|&i| log.t[i] >= t0 && log.t[i] <= t1)
        .collect();
    let pick = |v: &Vec<Vector<N>>| idx.iter().map(|&i| v[i]).collect::<Vec<_>>();
    Log {
        t: idx.iter().map(|&i| log.t[i]).collect(),
        q: pick(&log.q),
        qd: pick(&log.qd),
        q_ref: pick(&log.q_ref),
        qd_ref: pick(&log.qd_ref),
        tau: pick(&log.tau),
        s: pick(&log.s),
        rho: idx.iter().map(|&i| log.rho[i]).collect(),
        barrier_names: log.barrier_names.clone(),
        h: log
            .h
            .iter()
            .map(|c| idx.iter().map(|&i| c[i]).collect())
            .collect(),
        status: idx.iter().map(|&i| log.status[i]).collect(),
        slack: idx.iter().map(|&i| log.slack[i]).collect(),
        rhs_evaluations: 0,
    }
}

/// Largest tracking error over ticks where the reference has been inside the box (its
/// barrier ≥ 0) for at least `hold` seconds.
fn inside_error(log: &Log<2>, hold: f64) -> Option<f64> {
    let b = paper_joint_box();
    let mut since: Option<f64> = None;
    let mut worst: Option<f64> = None;
    for i in 0..log.len() {
        let inside = b.value(&log.q_ref[i], &Vector::zeros()) >= 0.0;
        since = if inside {
            since.or(Some(log.t[i]))
        } else {
            None
        };
        if let Some(s) = since {
            if log.t[i] - s >= hold {
                let e = (log.q[i] - log.q_ref[i]).amax();
                worst = Some(worst.map_or(e, |w: f64| w.max(e)));
            }
        }
    }
    worst
}

fn arm_points<D: Dynamics<2>>(model: &D) -> impl Fn(&Vector<2>) -> Vec<(f64, f64)> + '_ {
    let names = model.frame_names();
    let find = |n: &str| names.iter().position(|x| *x == n);
    let (elbow, tip) = (find("link2"), find("tip"));
    move |q| {
        let mut pts = vec![(0.0, 0.0)];
        for f in [elbow, tip].into_iter().flatten() {
            if let Some(p) = model.frame_pose(f, q) {
                pts.push((p.translation.vector.x, p.translation.vector.z));
            }
        }
        pts
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut out = PathBuf::from("docs/figures");
    let mut logs = false;
    let mut oracle = false;
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--out" => out = PathBuf::from(args.next().ok_or("--out needs a directory")?),
            "--logs" => logs = true,
            "--oracle" => oracle = true,
            "-h" | "--help" => {
                println!("usage: paper [--out DIR] [--logs] [--oracle]");
                return Ok(());
            }
            other => return Err(format!("unknown argument {other:?}").into()),
        }
    }
    std::fs::create_dir_all(&out)?;
    if oracle {
        let plant = two_link::TwoLink::paper_true();
        let nominal = two_link::TwoLink::paper_nominal();
        run(&plant, &nominal, &out, logs)
    } else {
        let plant = elgen_robots::TwoLink {
            link1_mass: 0.5,
            link2_mass: 1.5,
        };
        let nominal = elgen_robots::TwoLink {
            link1_mass: 0.4,
            link2_mass: 1.2,
        };
        run(&plant, &nominal, &out, logs)
    }
}

fn run<D: Dynamics<2> + Clone>(
    plant: &D,
    nominal: &D,
    out: &Path,
    logs: bool,
) -> Result<(), Box<dyn std::error::Error>> {
    let o = RunOptions::default();
    let start = std::time::Instant::now();
    let f = |name: &str| out.join(name);

    // 4.1 tracking.
    let nftsm = tracking(plant, nominal, ControllerKind::Nftsm, &o)?;
    let ntsm = tracking(plant, nominal, ControllerKind::Ntsm, &o)?;
    let nftsm_dp = tracking(
        plant,
        nominal,
        ControllerKind::Nftsm,
        &RunOptions {
            integrator: Integrator::DormandPrince {
                rtol: 1e-9,
                atol: 1e-11,
                max_step: 1e-4,
            },
            ..o
        },
    )?;
    let nftsm_1khz = tracking(
        plant,
        nominal,
        ControllerKind::Nftsm,
        &RunOptions {
            control_period: 1e-3,
            ..o
        },
    )?;
    let runs = [("NFTSM", &nftsm), ("NTSM", &ntsm)];
    plot::joint_figure(
        &f("fig03_tracking_positions.svg"),
        "4.1 Tracking: positions (fig. 3)",
        &runs,
        Quantity::Position,
    )?;
    plot::joint_figure(
        &f("fig04_tracking_velocities.svg"),
        "4.1 Tracking: velocities (fig. 4)",
        &runs,
        Quantity::Velocity,
    )?;
    plot::joint_figure(
        &f("fig05_tracking_errors.svg"),
        "4.1 Tracking: position errors (fig. 5)",
        &runs,
        Quantity::Error,
    )?;
    let e_nf = slice(&nftsm, 2.0, 10.0);
    let e_nt = slice(&ntsm, 2.0, 10.0);
    plot::joint_figure(
        &f("fig05b_tracking_errors_zoom.svg"),
        "4.1 Tracking: position errors, t ≥ 2 s",
        &[("NFTSM", &e_nf), ("NTSM", &e_nt)],
        Quantity::Error,
    )?;
    plot::joint_figure(
        &f("fig06_tracking_torques.svg"),
        "4.1 Tracking: torques (fig. 6)",
        &runs,
        Quantity::Torque,
    )?;
    let s_nf = slice(&nftsm, 0.0, 2.0);
    let s_nt = slice(&ntsm, 0.0, 2.0);
    plot::joint_figure(
        &f("fig07_sliding_surfaces.svg"),
        "4.1 Tracking: sliding surfaces, first 2 s (fig. 7)",
        &[("NFTSM", &s_nf), ("NTSM", &s_nt)],
        Quantity::Surface,
    )?;
    let z10 = slice(&nftsm, 0.0, 1.5);
    let z1 = slice(&nftsm_1khz, 0.0, 1.5);
    plot::joint_figure(
        &f("sampling_torques.svg"),
        "NFTSM torques, first 1.5 s: control held 1 ms vs 0.1 ms",
        &[("1 kHz", &z1), ("10 kHz", &z10)],
        Quantity::Torque,
    )?;

    // 4.2 joint box.
    let box_paper = joint_box(plant, nominal, FilterMode::Paper, &o)?;
    let box_robust = joint_box(plant, nominal, FilterMode::Robust, &o)?;
    let box_off = joint_box(plant, nominal, FilterMode::Off, &o)?;
    let box_exact = joint_box(
        plant,
        plant,
        FilterMode::Paper,
        &RunOptions {
            disturbance: false,
            ..o
        },
    )?;
    let bruns = [
        ("ECBF-QP (paper)", &box_paper),
        ("ECBF-QP (robust)", &box_robust),
    ];
    plot::joint_figure(
        &f("fig08_box_positions.svg"),
        "4.2 Joint box: positions (fig. 8)",
        &bruns,
        Quantity::Position,
    )?;
    plot::joint_figure(
        &f("fig09_box_torques.svg"),
        "4.2 Joint box: torques (fig. 9)",
        &bruns,
        Quantity::Torque,
    )?;
    plot::barrier_figure(
        &f("box_barrier.svg"),
        "4.2 Joint box: h = 1 − q1⁴ − (q2/2)⁴",
        &[
            ("paper filter", &box_paper, 0),
            ("robust filter", &box_robust, 0),
            ("true model, no disturbance", &box_exact, 0),
        ],
        Some((-3e-3, 3e-3)),
    )?;

    // 4.3 wall.
    let wall_off = wall(
        plant,
        nominal,
        PrintedWall::paper(),
        TipWall::paper(),
        FilterMode::Off,
        &o,
    )?;
    let wall_paper = wall(
        plant,
        nominal,
        PrintedWall::paper(),
        TipWall::paper(),
        FilterMode::Paper,
        &o,
    )?;
    let wall_robust = wall(
        plant,
        nominal,
        PrintedWall::paper(),
        TipWall::paper(),
        FilterMode::Robust,
        &o,
    )?;
    let wall_tip = wall(
        plant,
        nominal,
        TipWall::paper(),
        PrintedWall::paper(),
        FilterMode::Paper,
        &o,
    )?;
    let wruns = [
        ("NFTSM only", &wall_off),
        ("NFTSM + ECBF-QP (printed h)", &wall_paper),
        ("NFTSM + ECBF-QP (tip h)", &wall_tip),
    ];
    let w5: Vec<Log<2>> = wruns.iter().map(|(_, l)| slice(l, 0.0, 5.0)).collect();
    let w5r: Vec<(&str, &Log<2>)> = wruns.iter().zip(&w5).map(|((n, _), l)| (*n, l)).collect();
    plot::joint_figure(
        &f("fig10_wall_positions.svg"),
        "4.3 Wall: positions, first 5 s (fig. 10)",
        &w5r,
        Quantity::Position,
    )?;
    plot::joint_figure(
        &f("fig11_wall_velocities.svg"),
        "4.3 Wall: velocities, first 5 s (fig. 11)",
        &w5r,
        Quantity::Velocity,
    )?;
    plot::joint_figure(
        &f("wall_torques.svg"),
        "4.3 Wall: torques, first 5 s",
        &w5r,
        Quantity::Torque,
    )?;
    plot::barrier_figure(
        &f("wall_barriers.svg"),
        "4.3 Wall: printed barrier 1.5 − r1 sin q1 − r2 sin q2 and true tip clearance 1.5 − tip height",
        &[
            ("printed h, NFTSM only", &w5[0], 0),
            ("printed h, filtered on printed h", &w5[1], 0),
            ("tip clearance, filtered on printed h", &w5[1], 1),
            ("tip clearance, filtered on tip h", &w5[2], 0),
        ],
        None,
    )?;
    let times = [0.0, 0.2, 0.3, 0.4, 0.5, 0.6, 0.8, 1.0, 1.5, 3.0];
    let pts = arm_points(plant);
    plot::arm_strip(
        &f("fig12_wall_snapshots.svg"),
        "4.3 Wall at 1.5 m (dashed): arm snapshots (fig. 12)",
        &[
            ("(a) NFTSM only", plot::snapshots(&wall_off, &times, &pts)),
            (
                "(b) NFTSM + ECBF-QP on the printed barrier (eq. 37)",
                plot::snapshots(&wall_paper, &times, &pts),
            ),
            (
                "(c) NFTSM + ECBF-QP on the tip-height barrier",
                plot::snapshots(&wall_tip, &times, &pts),
            ),
        ],
        Some(1.5),
    )?;

    if logs {
        let dir = out.join("logs");
        std::fs::create_dir_all(&dir)?;
        for (name, l) in [
            ("tracking_nftsm", &nftsm),
            ("tracking_ntsm", &ntsm),
            ("tracking_nftsm_1khz", &nftsm_1khz),
            ("box_paper", &box_paper),
            ("box_robust", &box_robust),
            ("box_exact_model", &box_exact),
            ("wall_nftsm_only", &wall_off),
            ("wall_printed_filter", &wall_paper),
            ("wall_robust_filter", &wall_robust),
            ("wall_tip_filter", &wall_tip),
        ] {
            let every = ((0.01 / (l.t[1] - l.t[0])).round() as usize).max(1);
            l.write_csv(dir.join(format!("{name}.csv")), every)?;
        }
    }

    // Metrics.
    let mut rows = Vec::new();
    let mut push = |section, claim: &str, paper: &str, ours: String, key, value| {
        rows.push(Row {
            section,
            claim: claim.into(),
            paper: paper.into(),
            ours,
            key,
            value,
        })
    };
    let (s, v) = opt(surface_reaching_time(&nftsm, 0.05));
    push(
        "4.1",
        "NFTSM sliding surfaces reach zero within 0.5 s (‖s‖ < 0.05 for good)",
        "< 0.5 s (fig. 7)",
        s,
        "nftsm_surface_reach_s",
        v,
    );
    let (s, v) = opt(surface_reaching_time(&ntsm, 0.05));
    push(
        "4.1",
        "comparison controller's surfaces (‖s‖ < 0.05 for good)",
        "slower than NFTSM (fig. 7)",
        format!("NTSM: {s}"),
        "ntsm_surface_reach_s",
        v,
    );
    let (s, v) = opt(tracking_settle_time(&nftsm, 0.01));
    push(
        "4.1",
        "NFTSM tracking error converges (‖q − q_d‖ < 0.01 for good)",
        "converges to zero (fig. 5)",
        s,
        "nftsm_settle_s",
        v,
    );
    let (s, v) = opt(tracking_settle_time(&ntsm, 0.01));
    push(
        "4.1",
        "comparison controller's error (‖q − q_d‖ < 0.01 for good)",
        "keeps fluctuating (fig. 5)",
        format!("NTSM: {s}"),
        "ntsm_settle_s",
        v,
    );
    let v = max_abs_error(&nftsm, 5.0, 10.0);
    push(
        "4.1",
        "NFTSM max |q_i − q_d,i| over [5, 10] s",
        "≈ 0 (fig. 5)",
        format!("{v:.2e} rad"),
        "nftsm_max_err_5_10",
        v,
    );
    let v = max_abs_error(&ntsm, 5.0, 10.0);
    push(
        "4.1",
        "NTSM max |q_i − q_d,i| over [5, 10] s",
        "fluctuates (fig. 5)",
        format!("{v:.2e} rad"),
        "ntsm_max_err_5_10",
        v,
    );
    let v = torque_ripple(&nftsm, 2.0, 10.0, 0.01);
    push(
        "4.1",
        "NFTSM torque ripple over [2, 10] s (max deviation from 10 ms mean)",
        "smooth (fig. 6)",
        format!("{v:.3} N m"),
        "nftsm_ripple",
        v,
    );
    let v = torque_ripple(&ntsm, 2.0, 10.0, 0.01);
    push(
        "4.1",
        "NTSM torque ripple over [2, 10] s",
        "changes sharply (fig. 6)",
        format!("{v:.3} N m"),
        "ntsm_ripple",
        v,
    );
    let nan = [
        &nftsm,
        &ntsm,
        &box_paper,
        &box_robust,
        &wall_off,
        &wall_paper,
        &wall_tip,
    ]
    .iter()
    .any(|l| has_non_finite(l));
    push(
        "4.1",
        "no singularity in the control (no NaN/inf anywhere, max |τ|)",
        "no singularity (fig. 6)",
        format!(
            "{} NaN; max |τ| NFTSM {:.1}, NTSM {:.1} N m",
            if nan { "some" } else { "no" },
            max_abs_torque(&nftsm, 0.0, 10.0),
            max_abs_torque(&ntsm, 0.0, 10.0)
        ),
        "any_non_finite",
        if nan { 1.0 } else { 0.0 },
    );
    let v = max_abs_error(&nftsm_dp, 5.0, 10.0);
    push("4.1", "cross-check: NFTSM max error over [5, 10] s with Dormand–Prince (rtol 1e-9) instead of RK4", "—", format!("{v:.2e} rad"), "nftsm_dp_max_err_5_10", v);
    let v = torque_ripple(&nftsm_1khz, 0.45, 1.0, 0.005);
    let v10 = torque_ripple(&nftsm, 0.45, 1.0, 0.005);
    push("4.1", "sampling: NFTSM torque ripple over [0.45, 1] s (max deviation from 5 ms mean), control held 1 ms vs 0.1 ms", "(200 Hz–1 kHz QP rate quoted)", format!("{v:.1} vs {v10:.2} N m"), "ripple_1khz", v);
    let v = min_h(&box_paper, 0);
    push(
        "4.2",
        "h ≥ 0 always, paper's filter (nominal model, disturbance on): min h",
        "h ≥ 0 (fig. 8)",
        format!("{v:.2e}"),
        "box_paper_min_h",
        v,
    );
    let v = min_h(&box_robust, 0);
    push(
        "4.2",
        "robust filter (‖∇h‖ρ tightening): min h",
        "—",
        format!("{v:.2e}"),
        "box_robust_min_h",
        v,
    );
    let v = min_h(&box_exact, 0);
    push(
        "4.2",
        "paper's filter, true model, no disturbance: min h (ZOH discretization only)",
        "—",
        format!("{v:.2e}"),
        "box_exact_min_h",
        v,
    );
    let v = min_h(&box_off, 0);
    push(
        "4.2",
        "without filter: min h",
        "—",
        format!("{v:.2}"),
        "box_off_min_h",
        v,
    );
    let (s, v) = match inside_error(&box_paper, 1.0) {
        Some(v) => (format!("{v:.2e} rad"), v),
        None => ("reference never inside for 1 s".into(), f64::NAN),
    };
    push(
        "4.2",
        "exact tracking while the reference is inside (max error once it has been inside ≥ 1 s)",
        "zero error (fig. 8)",
        s,
        "box_inside_err",
        v,
    );
    let (s, v) = opt(tracking_settle_time(&wall_paper, 0.01));
    push(
        "4.3",
        "reaches the target (‖q − q_d‖ < 0.01 for good), filter on printed h",
        "about 3 s (fig. 10)",
        s,
        "wall_settle_s",
        v,
    );
    let v = min_h(&wall_paper, 0);
    push(
        "4.3",
        "does not touch the wall: min printed h with the filter",
        "no contact (fig. 12b)",
        format!("{v:.2e} m"),
        "wall_paper_min_h",
        v,
    );
    let v = min_h(&wall_off, 0);
    push(
        "4.3",
        "NFTSM alone hits the wall: min printed h",
        "hits (fig. 12a)",
        format!("{v:.3} m"),
        "wall_off_min_h",
        v,
    );
    let v = min_h(&wall_paper, 1);
    push(
        "4.3",
        "true tip clearance 1.5 − tip height, filtered on the printed h",
        "— (not computed)",
        format!("{v:.3} m (crosses)"),
        "wall_paper_min_tip",
        v,
    );
    let v = min_h(&wall_off, 1);
    push(
        "4.3",
        "true tip clearance, NFTSM alone",
        "—",
        format!("{v:.3} m"),
        "wall_off_min_tip",
        v,
    );
    let v = min_h(&wall_tip, 0);
    let (s, t) = opt(tracking_settle_time(&wall_tip, 0.01));
    push(
        "4.3",
        "true tip clearance, filtered on the tip-height barrier (FK)",
        "—",
        format!("{v:.3} m, settles at {s}"),
        "wall_tip_min_tip",
        v,
    );
    let _ = t;
    let v = min_h(&wall_robust, 0);
    push(
        "4.3",
        "robust filter on the printed h: min printed h",
        "—",
        format!("{v:.2e} m"),
        "wall_robust_min_h",
        v,
    );

    let mut md = String::from("| § | claim | paper | ours |\n|---|---|---|---|\n");
    let mut csv = String::from("section,key,value,claim\n");
    for r in &rows {
        let esc = |x: &str| x.replace('|', "\\|");
        writeln!(
            md,
            "| {} | {} | {} | {} |",
            r.section,
            esc(&r.claim),
            esc(&r.paper),
            esc(&r.ours)
        )?;
        writeln!(
            csv,
            "{},{},{:e},\"{}\"",
            r.section,
            r.key,
            r.value,
            r.claim.replace('"', "'")
        )?;
    }
    std::fs::write(out.join("metrics.md"), &md)?;
    std::fs::write(out.join("metrics.csv"), &csv)?;
    print!("{md}");
    println!(
        "\nwrote figures and metrics to {} in {:.2?}",
        out.display(),
        start.elapsed()
    );
    Ok(())
}
