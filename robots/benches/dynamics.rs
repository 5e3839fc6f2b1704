//! Generated dynamics against the numeric recursive reference (`elgen::derive::numeric`,
//! the same RNEA/CRBA in `f64`, C from dual numbers) in the same process, for two_link,
//! UR5, Panda (9 coordinates) and Panda (7), cycling over 20 seeded random states.
//!
//! ```text
//! cargo bench -p elgen-robots --bench dynamics
//! ```
//!
//! Benchmark ids are `MODEL/FUNCTION/gen` (generated) and `MODEL/FUNCTION/ref` (numeric
//! reference); times are per call. Ratios, Pinocchio and CasADi columns:
//! `cargo run --release -p elgen-robots --example bench_table`.

mod common;

use std::hint::black_box;
use std::time::Duration;

use common::State;
use criterion::{criterion_group, criterion_main, Criterion};
use elgen::derive::numeric::Numeric;
use elgen_robots::{Panda7, Panda9, TwoLink, Ur5};
use elgen_runtime::Dynamics;

/// Time `f` on the states in turn, one state per iteration.
fn cycle<const N: usize, T>(
    b: &mut criterion::Bencher<'_>,
    states: &[State<N>],
    mut f: impl FnMut(&State<N>) -> T,
) {
    let mut i = 0;
    b.iter(|| {
        let s = &states[i];
        i = (i + 1) % states.len();
        f(black_box(s))
    });
}

fn bench_model<const N: usize, D: Dynamics<N>>(c: &mut Criterion, name: &str, gen: D, seed: u64) {
    let model = common::model(name);
    let num = Numeric::new(&model);
    let states = common::states::<N>(&model, seed);
    let gen = black_box(gen);
    let mut g = c.benchmark_group(name);
    g.warm_up_time(Duration::from_millis(500));
    g.measurement_time(Duration::from_millis(1500));
    g.sample_size(20);

    g.bench_function("mass_matrix/gen", |b| {
        cycle(b, &states, |s| gen.mass_matrix(&s.q))
    });
    g.bench_function("mass_matrix/ref", |b| {
        cycle(b, &states, |s| num.mass_matrix(&s.qv))
    });
    g.bench_function("coriolis_matrix/gen", |b| {
        cycle(b, &states, |s| gen.coriolis_matrix(&s.q, &s.qd))
    });
    g.bench_function("coriolis_matrix/ref", |b| {
        cycle(b, &states, |s| num.coriolis_matrix(&s.qv, &s.qdv))
    });
    g.bench_function("coriolis_times_qd/gen", |b| {
        cycle(b, &states, |s| gen.coriolis_times_qd(&s.q, &s.qd))
    });
    g.bench_function("coriolis_times_qd/ref", |b| {
        cycle(b, &states, |s| num.coriolis_times_qd(&s.qv, &s.qdv))
    });
    g.bench_function("gravity/gen", |b| cycle(b, &states, |s| gen.gravity(&s.q)));
    g.bench_function("gravity/ref", |b| cycle(b, &states, |s| num.gravity(&s.qv)));
    g.bench_function("inverse_dynamics/gen", |b| {
        cycle(b, &states, |s| gen.inverse_dynamics(&s.q, &s.qd, &s.qdd))
    });
    g.bench_function("inverse_dynamics/ref", |b| {
        cycle(b, &states, |s| num.inverse_dynamics(&s.qv, &s.qdv, &s.qddv))
    });
    g.bench_function("nonlinear_effects/gen", |b| {
        cycle(b, &states, |s| gen.nonlinear_effects(&s.q, &s.qd))
    });
    g.bench_function("terms/gen", |b| {
        cycle(b, &states, |s| gen.terms(&s.q, &s.qd))
    });
    g.bench_function("forward_dynamics/gen", |b| {
        cycle(b, &states, |s| gen.forward_dynamics(&s.q, &s.qd, &s.tau))
    });
    g.bench_function("forward_dynamics/ref", |b| {
        cycle(b, &states, |s| num.forward_dynamics(&s.qv, &s.qdv, &s.tauv))
    });
    g.finish();
}

fn bench(c: &mut Criterion) {
    bench_model::<2, _>(c, "two_link", TwoLink::default(), 1);
    bench_model::<6, _>(c, "ur5", Ur5::default(), 2);
    bench_model::<9, _>(c, "panda9", Panda9::default(), 3);
    bench_model::<7, _>(c, "panda7", Panda7::default(), 4);
}

criterion_group!(benches, bench);
criterion_main!(benches);
