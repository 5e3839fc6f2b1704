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
//! its two FK barriers and torque limits. Ratios in one run, CPU time:
//! `cargo run --release -p elgen-robots --example barrier_table`.

#[path = "common/safety.rs"]
mod safety;

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use elgen_robots::panda7::{ReachBarrier, TableBarrier};
use elgen_robots::{JointBoxBarrier, Panda7, PrintedWallBarrier, WallBarrier};
use elgen_runtime::{Backend, Barrier, Dynamics, NftsmGains};
use safety::{Step, Tick};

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
    g.finish();
}

fn bench(c: &mut Criterion) {
    two_link(c);
    panda7(c);
}

criterion_group!(benches, bench);
criterion_main!(benches);
