//! Issue 5, "Speed": generated barrier terms and the ECBF-QP safety filter.
//!
//! ```text
//! cargo bench -p elgen-robots --bench barriers -- --warm-up-time 1 --measurement-time 2
//! ```
//!
//! Ids: `two_link/terms` (generated dynamics, the baseline), `two_link/barrier/NAME`
//! (generated barrier `terms()`), `two_link/step/{free,active,mixed}` (one control tick:
//! `NominalState::evaluate` + NFTSM + filter with the joint box and the printed wall, on
//! closed-loop ticks where the filter was inactive, active, or over the whole run),
//! `two_link/box_filter/{closed_form,clarabel}` (the filter alone, joint box only, on
//! ticks where it corrects the torque), and the same for the Panda (7 coordinates) with
//! its two FK barriers and torque limits, plus `panda7/step_clarabel/active` (the same
//! steps with `Backend::Clarabel`) and `panda7/filter/{active_set,clarabel}` (the filter
//! alone on the corrected ticks). Ratios in one run, CPU time:
//! `cargo run --release -p elgen-robots --example barrier_table`, or for the Panda's filter
//! backends `BARRIERS_TABLE=1 cargo bench -p elgen-robots --bench barriers` (prints a
//! table of CPU-time medians and exits before criterion).

#[path = "common/safety.rs"]
mod safety;

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use elgen_robots::panda7::{ReachBarrier, TableBarrier};
use elgen_robots::{JointBoxBarrier, Panda7, PrintedWallBarrier, WallBarrier};
use elgen_runtime::{
    control::{jacobi_eigenvalues, min_eigenvalue_lower_bound},
    Backend, Barrier, Dynamics, FilterStatus, NftsmGains, NominalState, QpStatus,
};
use safety::{time, Step, Tick};

/// Time `f` on the ticks in turn, one tick per iteration.
fn cycle<const N: usize, T>(
    b: &mut criterion::Bencher<'_>,
    ticks: &[Tick<N>],
    mut f: impl FnMut(&Tick<N>) -> T,
) {
    let mut i = 0;
    b.iter(|| {
        let t = &ticks[i];
        i = (i + 1) % ticks.len();
        f(black_box(t))
    });
}

fn barrier_terms<const N: usize>(
    g: &mut criterion::BenchmarkGroup<'_, criterion::measurement::WallTime>,
    name: &str,
    b: impl Barrier<N>,
    ticks: &[Tick<N>],
) {
    let b = black_box(b);
    g.bench_function(format!("barrier/{name}"), |bn| {
        cycle(bn, ticks, |t| b.terms(&t.q, &t.qd))
    });
}

fn steps<const N: usize, D: Dynamics<N>>(
    g: &mut criterion::BenchmarkGroup<'_, criterion::measurement::WallTime>,
    prefix: &str,
    step: &mut Step<D, N>,
    ticks: &safety::Ticks<N>,
) {
    for (set, v) in [
        ("free", &ticks.free),
        ("active", &ticks.active),
        ("mixed", &ticks.mixed),
    ] {
        if v.is_empty() {
            continue;
        }
        g.bench_function(format!("{prefix}/{set}"), |b| cycle(b, v, |t| step.run(t)));
    }
}

fn two_link(c: &mut Criterion) {
    let (_, nominal) = safety::two_link_models();
    let paper = safety::two_link_ticks(safety::two_link_paper_filter(Backend::Auto));
    let single = safety::two_link_ticks(safety::two_link_box_filter(Backend::Auto));
    let mut g = c.benchmark_group("two_link");
    let model = black_box(nominal);
    g.bench_function("terms", |b| {
        cycle(b, &paper.mixed, |t| model.terms(&t.q, &t.qd))
    });
    barrier_terms(
        &mut g,
        "joint_box",
        JointBoxBarrier::new(nominal),
        &paper.mixed,
    );
    barrier_terms(
        &mut g,
        "printed_wall",
        PrintedWallBarrier::new(nominal),
        &paper.mixed,
    );
    barrier_terms(&mut g, "wall", WallBarrier::new(nominal), &paper.mixed);
    let mut step = Step::new(
        nominal,
        NftsmGains::paper(),
        safety::two_link_paper_filter(Backend::Auto),
    );
    steps(&mut g, "step", &mut step, &paper);
    for (name, backend) in [
        ("closed_form", Backend::Auto),
        ("clarabel", Backend::Clarabel),
    ] {
        let mut s = Step::new(
            nominal,
            NftsmGains::paper(),
            safety::two_link_box_filter(backend),
        );
        let inputs: Vec<_> = single.active.iter().map(|t| s.filter_input(t)).collect();
        let f = &mut s.filter;
        let mut i = 0;
        g.bench_function(format!("box_filter/{name}"), |b| {
            b.iter(|| {
                let x = black_box(&inputs[i]);
                i = (i + 1) % inputs.len();
                f.filter(&x.nominal, &x.q, &x.qd, &x.tau, x.rho)
            })
        });
    }
    g.finish();
}

fn panda7(c: &mut Criterion) {
    let model = Panda7::default();
    let run = safety::panda7_ticks(safety::panda7_filter(Backend::Auto));
    let mut g = c.benchmark_group("panda7");
    let m = black_box(model);
    g.bench_function("terms", |b| cycle(b, &run.mixed, |t| m.terms(&t.q, &t.qd)));
    barrier_terms(&mut g, "table", TableBarrier::new(model), &run.mixed);
    barrier_terms(&mut g, "reach", ReachBarrier::new(model), &run.mixed);
    let mut step = Step::new(
        model,
        safety::panda_gains(),
        safety::panda7_filter(Backend::Auto),
    );
    steps(&mut g, "step", &mut step, &run);
    let mut clar = Step::new(
        model,
        safety::panda_gains(),
        safety::panda7_filter(Backend::Clarabel),
    );
    g.bench_function("step_clarabel/active", |b| {
        cycle(b, &run.active, |t| clar.run(t))
    });
    for (name, backend) in [
        ("active_set", Backend::Auto),
        ("clarabel", Backend::Clarabel),
    ] {
        let mut s = Step::new(model, safety::panda_gains(), safety::panda7_filter(backend));
        let inputs: Vec<_> = run.active.iter().map(|t| s.filter_input(t)).collect();
        let f = &mut s.filter;
        let mut i = 0;
        g.bench_function(format!("filter/{name}"), |b| {
            b.iter(|| {
                let x = black_box(&inputs[i]);
                i = (i + 1) % inputs.len();
                f.filter(&x.nominal, &x.q, &x.qd, &x.tau, x.rho)
            })
        });
    }
    g.finish();
}

/// CPU-time table (median of batches, `safety::time`) of the Panda's filtered step with
/// both backends, in one run, as ratios to the generated `terms()`.
fn panda7_table() {
    let model = Panda7::default();
    let run = safety::panda7_ticks(safety::panda7_filter(Backend::Auto));
    eprintln!(
        "panda7: {} ticks, {:.1} % corrected; {} free / {} active kept",
        run.ticks,
        100.0 * run.active_share,
        run.free.len(),
        run.active.len()
    );
    let mut rows: Vec<(String, (f64, f64))> = Vec::new();
    let m = black_box(model);
    let terms = time(run.mixed.len(), |i| {
        let t = black_box(&run.mixed[i]);
        black_box(m.terms(&t.q, &t.qd));
    });
    rows.push(("generated `terms()` — baseline".into(), terms));
    let nominal: Vec<_> = run
        .mixed
        .iter()
        .map(|t| NominalState::evaluate(&model, &t.q, &t.qd).unwrap())
        .collect();
    rows.push((
        "`NominalState::evaluate`".into(),
        time(run.mixed.len(), |i| {
            let t = black_box(&run.mixed[i]);
            black_box(NominalState::evaluate(&model, &t.q, &t.qd).unwrap());
        }),
    ));
    rows.push((
        "λ_min(M0): Newton lower bound (`min_eigenvalue_lower_bound`, from the factor)".into(),
        time(nominal.len(), |i| {
            let n = black_box(&nominal[i]);
            black_box(min_eigenvalue_lower_bound(
                &n.terms.mass_matrix,
                n.cholesky.l_dirty(),
            ));
        }),
    ));
    rows.push((
        "λ_min(M0): Jacobi (`jacobi_eigenvalues`, before)".into(),
        time(nominal.len(), |i| {
            let n = black_box(&nominal[i]);
            black_box(jacobi_eigenvalues(&n.terms.mass_matrix).min());
        }),
    ));
    let mut auto = Step::new(
        model,
        safety::panda_gains(),
        safety::panda7_filter(Backend::Auto),
    );
    let mut clar = Step::new(
        model,
        safety::panda_gains(),
        safety::panda7_filter(Backend::Clarabel),
    );
    for t in &run.active {
        assert_eq!(auto.run(t).1, FilterStatus::Projected);
        assert_eq!(clar.run(t).1, FilterStatus::Projected);
    }
    let qp = |s: &mut Step<Panda7, 7>, t: &Tick<7>| {
        let x = s.filter_input(t);
        s.filter.filter(&x.nominal, &x.q, &x.qd, &x.tau, x.rho).qp
    };
    assert!(run
        .active
        .iter()
        .all(|t| qp(&mut auto, t) == QpStatus::ActiveSet));
    let dev = run
        .active
        .iter()
        .map(|t| (auto.run(t).0 - clar.run(t).0).norm() / (1.0 + auto.run(t).0.norm()))
        .fold(0.0, f64::max);
    eprintln!("active set vs clarabel on the corrected ticks: max relative deviation {dev:.1e}");
    rows.push((
        "step, filter inactive".into(),
        time(run.free.len(), |i| {
            black_box(auto.run(black_box(&run.free[i])));
        }),
    ));
    rows.push((
        "step, filter active: **active set** (default)".into(),
        time(run.active.len(), |i| {
            black_box(auto.run(black_box(&run.active[i])));
        }),
    ));
    rows.push((
        "step, filter active: **clarabel** (`Backend::Clarabel`, tuned)".into(),
        time(run.active.len(), |i| {
            black_box(clar.run(black_box(&run.active[i])));
        }),
    ));
    for (name, backend) in [
        ("filter alone, active ticks: active set", Backend::Auto),
        ("filter alone, active ticks: clarabel", Backend::Clarabel),
    ] {
        let mut s = Step::new(model, safety::panda_gains(), safety::panda7_filter(backend));
        let inputs: Vec<_> = run.active.iter().map(|t| s.filter_input(t)).collect();
        let f = &mut s.filter;
        rows.push((
            name.into(),
            time(inputs.len(), |i| {
                let x = black_box(&inputs[i]);
                let _ = black_box(f.filter(&x.nominal, &x.q, &x.qd, &x.tau, x.rho));
            }),
        ));
    }
    rows.push((
        "step, whole run (default backend)".into(),
        safety::time_passes(run.mixed.len(), |i| {
            black_box(auto.run(black_box(&run.mixed[i])));
        }),
    ));
    println!("| panda7 | CPU ns (median) | min wall ns | ratio to `terms()` |");
    println!("|---|---|---|---|");
    for (what, (cpu, wall)) in &rows {
        println!("| {what} | {cpu:.0} | {wall:.0} | {:.1}× |", cpu / terms.0);
    }
}

fn bench(c: &mut Criterion) {
    if std::env::var_os("BARRIERS_TABLE").is_some() {
        panda7_table();
        std::process::exit(0);
    }
    two_link(c);
    panda7(c);
}

criterion_group!(benches, bench);
criterion_main!(benches);
