//! Run time of the rolled form (constant tables and `elgen_runtime::tree`) against the
//! straight-line code of the same robot, in one process (docs/performance.md, "Large
//! models: the rolled form"):
//!
//! ```text
//! cargo run --release -p elgen-robots --example rolled_speed
//! ```
//!
//! Timing as `bench_table`: 20 seeded random states, batches of ~2 ms, 31 batches, the
//! median over batches of the thread's CPU time per call; the inputs go through
//! `black_box`. Prints one line per (robot, function): unrolled ns, rolled ns, ratio.

#[path = "../benches/common/mod.rs"]
mod common;
#[path = "../benches/common/timer.rs"]
mod timer;

use std::hint::black_box;

use elgen_robots::rolled::{Panda7Rolled, TwoLinkRolled, Ur5Rolled};
use elgen_robots::{Panda7, TwoLink, Ur5};
use elgen_runtime::Dynamics;

/// CPU-time median ns per call of every function of `d` at the states `st`.
fn times<const N: usize>(d: &impl Dynamics<N>, st: &[common::State<N>]) -> [f64; 7] {
    let s = |i: usize| black_box(&st[i]);
    let t = |f: &mut dyn FnMut(usize)| timer::time(st.len(), f).0;
    [
        t(&mut |i| {
            black_box(d.mass_matrix(&s(i).q));
        }),
        t(&mut |i| {
            black_box(d.coriolis_matrix(&s(i).q, &s(i).qd));
        }),
        t(&mut |i| {
            black_box(d.coriolis_times_qd(&s(i).q, &s(i).qd));
        }),
        t(&mut |i| {
            black_box(d.gravity(&s(i).q));
        }),
        t(&mut |i| {
            black_box(d.inverse_dynamics(&s(i).q, &s(i).qd, &s(i).qdd));
        }),
        t(&mut |i| {
            black_box(d.nonlinear_effects(&s(i).q, &s(i).qd));
        }),
        t(&mut |i| {
            black_box(d.forward_dynamics(&s(i).q, &s(i).qd, &s(i).tau)).ok();
        }),
    ]
}

fn row<const N: usize>(name: &str, unrolled: &impl Dynamics<N>, rolled: &impl Dynamics<N>) {
    let st = common::states::<N>(&common::model(name), 0x5eed);
    let (u, r) = (
        times(black_box(unrolled), &st),
        times(black_box(rolled), &st),
    );
    let names = ["M", "C", "C q̇", "G", "τ", "C q̇ + G", "forward dynamics"];
    for ((f, u), r) in names.iter().zip(u).zip(r) {
        println!("| {name} | {f} | {u:.0} | {r:.0} | {:.2}× |", r / u);
    }
}

fn main() {
    println!("| robot | function | unrolled ns | rolled ns | rolled / unrolled |");
    println!("|---|---|---:|---:|---:|");
    row::<2>("two_link", &TwoLink::default(), &TwoLinkRolled::default());
    row::<6>("ur5", &Ur5::default(), &Ur5Rolled::default());
    row::<7>("panda7", &Panda7::default(), &Panda7Rolled::default());
}
