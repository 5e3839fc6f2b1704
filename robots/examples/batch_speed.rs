//! Throughput of the SIMD batched functions (`elgen_runtime::DynamicsBatch`, four states
//! per call) against the single-state functions of the same generated model, in one
//! process (docs/performance.md, "Many states per call"):
//!
//! ```text
//! cargo run --release -p elgen-robots --example batch_speed
//! RUSTFLAGS="-C target-cpu=native" cargo run --release -p elgen-robots --example batch_speed
//! ```
//!
//! Timing as `bench_table`: 20 seeded random states (five groups of four for the batched
//! calls), batches of ~2 ms, 31 batches, the median over batches of the thread's CPU time
//! per call, divided by the states per call; the inputs go through `black_box`. Each
//! (single, batched) pair is measured seven times in alternation and each side reported
//! as its median. Prints one line per (robot, function): ns per state single, ns per
//! state batched, and the ratio (single / batched: how many times more states per
//! second).

#[path = "../benches/common/mod.rs"]
mod common;
#[path = "../benches/common/timer.rs"]
mod timer;

use std::hint::black_box;

use elgen_robots::{Panda, Panda7, TwoLink, Ur5};
use elgen_runtime::batch::LANES;
use elgen_runtime::{isa, DynamicsBatch, Vector};

/// The states of `st` in groups of [`LANES`].
struct Groups<const N: usize> {
    q: Vec<[Vector<N>; LANES]>,
    qd: Vec<[Vector<N>; LANES]>,
    qdd: Vec<[Vector<N>; LANES]>,
    tau: Vec<[Vector<N>; LANES]>,
}

fn groups<const N: usize>(st: &[common::State<N>]) -> Groups<N> {
    assert_eq!(st.len() % LANES, 0);
    let g = |f: fn(&common::State<N>) -> Vector<N>| {
        st.chunks(LANES)
            .map(|c| core::array::from_fn(|k| f(&c[k])))
            .collect()
    };
    Groups {
        q: g(|s| s.q),
        qd: g(|s| s.qd),
        qdd: g(|s| s.qdd),
        tau: g(|s| s.tau),
    }
}

/// Rounds of each pair of measurements.
const ROUNDS: usize = 7;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// `[single, batched]`: ns per state of `single(state)` and of `batched(group)` (four
/// states per call), measured [`ROUNDS`] times in alternation (the load of a shared
/// machine changes on the scale of seconds), the median of each side.
fn pair(states: usize, mut single: impl FnMut(usize), mut batched: impl FnMut(usize)) -> [f64; 2] {
    let (mut a, mut b) = (Vec::new(), Vec::new());
    for _ in 0..ROUNDS {
        a.push(timer::time(states, &mut single).0);
        b.push(timer::time(states / LANES, &mut batched).0 / LANES as f64);
    }
    [median(a), median(b)]
}

/// ns per state of M, τ, C q̇ + G and forward dynamics: single-state calls, batched calls.
fn times<const N: usize>(d: &impl DynamicsBatch<N>, st: &[common::State<N>]) -> [[f64; 2]; 4] {
    let g = groups(st);
    let s = |i: usize| black_box(&st[i]);
    let n = st.len();
    [
        pair(
            n,
            |i| {
                black_box(d.mass_matrix(&s(i).q));
            },
            |i| {
                black_box(d.mass_matrix_batch(black_box(&g.q[i])));
            },
        ),
        pair(
            n,
            |i| {
                black_box(d.inverse_dynamics(&s(i).q, &s(i).qd, &s(i).qdd));
            },
            |i| {
                let (q, qd, qdd) = black_box((&g.q[i], &g.qd[i], &g.qdd[i]));
                black_box(d.inverse_dynamics_batch(q, qd, qdd));
            },
        ),
        pair(
            n,
            |i| {
                black_box(d.nonlinear_effects(&s(i).q, &s(i).qd));
            },
            |i| {
                let (q, qd) = black_box((&g.q[i], &g.qd[i]));
                black_box(d.nonlinear_effects_batch(q, qd));
            },
        ),
        pair(
            n,
            |i| {
                black_box(d.forward_dynamics(&s(i).q, &s(i).qd, &s(i).tau)).ok();
            },
            |i| {
                let (q, qd, tau) = black_box((&g.q[i], &g.qd[i], &g.tau[i]));
                let _ = black_box(d.forward_dynamics_batch(q, qd, tau));
            },
        ),
    ]
}

fn row<const N: usize>(name: &str, d: &impl DynamicsBatch<N>) {
    let st = common::states::<N>(&common::model(name), 0x5eed);
    let names = ["M", "τ", "C q̇ + G", "forward dynamics"];
    for (f, [single, batched]) in names.iter().zip(times(black_box(d), &st)) {
        println!(
            "| {name} | {f} | {single:.1} | {batched:.1} | {:.2}× |",
            single / batched
        );
    }
}

fn main() {
    println!(
        "arithmetic: {:?} (target features: avx2 {}, fma {})\n",
        isa::mode(),
        cfg!(target_feature = "avx2"),
        cfg!(target_feature = "fma")
    );
    println!("| robot | function | single ns/state | batched ns/state | single / batched |");
    println!("|---|---|---:|---:|---:|");
    row::<2>("two_link", &TwoLink::default());
    row::<6>("ur5", &Ur5::default());
    row::<7>("panda7", &Panda7::default());
    row::<8>("panda", &Panda::default());
}
