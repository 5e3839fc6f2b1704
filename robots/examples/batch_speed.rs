//! Throughput of the SIMD batched functions (`elgen_runtime::DynamicsBatch`: four states
//! per call in `f64`, eight in `f32`) against the single-state functions of the same
//! generated model, in one process (docs/performance.md, "Many states per call"):
//!
//! ```text
//! cargo run --release -p elgen-robots --example batch_speed
//! RUSTFLAGS="-C target-cpu=native" cargo run --release -p elgen-robots --example batch_speed
//! ```
//!
//! Timing as `bench_table`: 40 seeded random states (ten groups of four, five of eight for
//! the batched calls), batches of ~2 ms, 31 batches, the median over batches of the
//! thread's CPU time per call, divided by the states per call; the inputs go through
//! `black_box`. Each (single, `f64` batched, `f32` batched) triple is measured seven times
//! in alternation and each reported as its median. Prints one line per (robot,
//! function): ns per state single, batched in `f64` and in `f32`, and the ratios
//! (single / batched: how many times more states per second).

#[path = "../benches/common/mod.rs"]
mod common;
#[path = "../benches/common/timer.rs"]
mod timer;

use std::hint::black_box;

use elgen_robots::{Panda, Panda7, TwoLink, Ur5};
use elgen_runtime::batch::{LANES, LANES_F32};
use elgen_runtime::{isa, DynamicsBatch, Vector};

/// The states of `st` in groups of `L`.
struct Groups<const N: usize, const L: usize> {
    q: Vec<[Vector<N>; L]>,
    qd: Vec<[Vector<N>; L]>,
    qdd: Vec<[Vector<N>; L]>,
    tau: Vec<[Vector<N>; L]>,
}

fn groups<const N: usize, const L: usize>(st: &[common::State<N>]) -> Groups<N, L> {
    assert_eq!(st.len() % L, 0);
    let g = |f: fn(&common::State<N>) -> Vector<N>| {
        st.chunks(L)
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

/// `[single, f64 batched, f32 batched]`: ns per state of `single(state)`, of
/// `batched(group)` (four states per call) and of `batched_f32(group)` (eight), measured
/// [`ROUNDS`] times in alternation (the load of a shared machine changes on the scale of
/// seconds), the median of each.
fn triple(
    states: usize,
    mut single: impl FnMut(usize),
    mut batched: impl FnMut(usize),
    mut batched_f32: impl FnMut(usize),
) -> [f64; 3] {
    let (mut a, mut b, mut c) = (Vec::new(), Vec::new(), Vec::new());
    for _ in 0..ROUNDS {
        a.push(timer::time(states, &mut single).0);
        b.push(timer::time(states / LANES, &mut batched).0 / LANES as f64);
        c.push(timer::time(states / LANES_F32, &mut batched_f32).0 / LANES_F32 as f64);
    }
    [median(a), median(b), median(c)]
}

/// ns per state of M, τ, C q̇ + G and forward dynamics: single-state calls, batched calls
/// in `f64` and in `f32`.
fn times<const N: usize>(d: &impl DynamicsBatch<N>, st: &[common::State<N>]) -> [[f64; 3]; 4] {
    let g = groups::<N, LANES>(st);
    let h = groups::<N, LANES_F32>(st);
    let s = |i: usize| black_box(&st[i]);
    let n = st.len();
    [
        triple(
            n,
            |i| {
                black_box(d.mass_matrix(&s(i).q));
            },
            |i| {
                black_box(d.mass_matrix_batch(black_box(&g.q[i])));
            },
            |i| {
                black_box(d.mass_matrix_batch_f32(black_box(&h.q[i])));
            },
        ),
        triple(
            n,
            |i| {
                black_box(d.inverse_dynamics(&s(i).q, &s(i).qd, &s(i).qdd));
            },
            |i| {
                let (q, qd, qdd) = black_box((&g.q[i], &g.qd[i], &g.qdd[i]));
                black_box(d.inverse_dynamics_batch(q, qd, qdd));
            },
            |i| {
                let (q, qd, qdd) = black_box((&h.q[i], &h.qd[i], &h.qdd[i]));
                black_box(d.inverse_dynamics_batch_f32(q, qd, qdd));
            },
        ),
        triple(
            n,
            |i| {
                black_box(d.nonlinear_effects(&s(i).q, &s(i).qd));
            },
            |i| {
                let (q, qd) = black_box((&g.q[i], &g.qd[i]));
                black_box(d.nonlinear_effects_batch(q, qd));
            },
            |i| {
                let (q, qd) = black_box((&h.q[i], &h.qd[i]));
                black_box(d.nonlinear_effects_batch_f32(q, qd));
            },
        ),
        triple(
            n,
            |i| {
                black_box(d.forward_dynamics(&s(i).q, &s(i).qd, &s(i).tau)).ok();
            },
            |i| {
                let (q, qd, tau) = black_box((&g.q[i], &g.qd[i], &g.tau[i]));
                let _ = black_box(d.forward_dynamics_batch(q, qd, tau));
            },
            |i| {
                let (q, qd, tau) = black_box((&h.q[i], &h.qd[i], &h.tau[i]));
                let _ = black_box(d.forward_dynamics_batch_f32(q, qd, tau));
            },
        ),
    ]
}

fn row<const N: usize, D: DynamicsBatch<N>>(name: &str, d: &D) {
    let mut st = common::states::<N>(&common::model(name), 0x5eed);
    st.extend(common::states::<N>(&common::model(name), 0x5eed + 1));
    let names = ["M", "τ", "C q̇ + G", "forward dynamics"];
    for (f, [single, batched, b32]) in names.iter().zip(times(black_box(d), &st)) {
        // a model generated without `batch_f32` runs the per-state loop there
        let f32x8 = if D::SIMD_F32 {
            format!("{b32:.1} | {:.2}×", single / b32)
        } else {
            String::from("– | –")
        };
        println!(
            "| {name} | {f} | {single:.1} | {batched:.1} | {:.2}× | {f32x8} |",
            single / batched,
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
    println!(
        "| robot | function | single ns/state | f64 × 4 ns/state | single / f64 × 4 \
         | f32 × 8 ns/state | single / f32 × 8 |"
    );
    println!("|---|---|---:|---:|---:|---:|---:|");
    row::<2, _>("two_link", &TwoLink::default());
    row::<6, _>("ur5", &Ur5::default());
    row::<7, _>("panda7", &Panda7::default());
    row::<8, _>("panda", &Panda::default());
}
