//! A driver for instruction-count profiles of whole control steps (issue 17): builds the
//! closed-loop ticks of `barrier_table` for one case, then replays them in order through
//! `Step::run_warm` (nominal terms, warm λ_min, NFTSM, filter) in `replay`, which is kept
//! out of line so that a profiler can count it alone.
//!
//! ```text
//! cargo build --release -p elgen-robots --example filter_profile
//! valgrind --tool=callgrind --dump-instr=no --toggle-collect='*filter_profile*replay*' \
//!     target/release/examples/filter_profile panda16
//! ```
//!
//! Cases: `two_link` (box + printed wall), `panda16` (table + reach + 14 torque limits),
//! `panda48` (+ 14 joint-position, 14 velocity, 4 sphere rows). Prints the count of ticks
//! by filter status and a hash of the torques' bits.

#[path = "../benches/common/safety.rs"]
#[allow(unused_imports)]
mod safety;

#[path = "../benches/common/many_rows.rs"]
mod many_rows;

use std::hint::black_box;

use elgen_robots::Panda7;
use elgen_runtime::{Backend, Dynamics, NftsmGains};
use safety::{Step, Tick};

/// Every tick in order through one fresh step; the status counts and a hash of the bits of
/// every torque (equal hashes: bit-for-bit equal torques).
#[inline(never)]
fn replay<const N: usize, D: Dynamics<N>>(
    step: &mut Step<D, N>,
    ticks: &[Tick<N>],
) -> ([usize; 4], u64) {
    let mut counts = [0usize; 4];
    let mut hash = 0xcbf2_9ce4_8422_2325u64;
    for t in ticks {
        let (tau, status) = step.run_warm(black_box(t));
        counts[status.code() as usize] += 1;
        for x in tau.iter() {
            hash = (hash ^ x.to_bits()).wrapping_mul(0x0000_0100_0000_01b3);
        }
    }
    (counts, hash)
}

fn report((counts, hash): ([usize; 4], u64), ticks: usize) {
    println!(
        "{ticks} ticks: {} unconstrained, {} projected, {} relaxed, {} fallback; torque hash {hash:016x}",
        counts[0], counts[1], counts[2], counts[3]
    );
}

fn main() {
    let case = std::env::args().nth(1).unwrap_or_else(|| "panda16".into());
    let replays: usize = std::env::args()
        .nth(2)
        .map(|s| s.parse().expect("replays: a number"))
        .unwrap_or(1);
    match case.as_str() {
        "two_link" => {
            let (_, nominal) = safety::two_link_models();
            let run = safety::two_link_ticks(safety::two_link_paper_filter(Backend::Auto));
            for _ in 0..replays {
                let mut step = Step::new(
                    nominal,
                    NftsmGains::paper(),
                    safety::two_link_paper_filter(Backend::Auto),
                );
                report(replay(&mut step, &run.all), run.all.len());
            }
        }
        "panda16" | "panda48" => {
            let filter = |b| {
                let f = safety::panda7_filter(b);
                if case == "panda48" {
                    many_rows::add_many_rows(f)
                } else {
                    f
                }
            };
            let run = safety::panda7_ticks(filter(Backend::Auto));
            for _ in 0..replays {
                let mut step = Step::new(
                    Panda7::default(),
                    safety::panda_gains(),
                    filter(Backend::Auto),
                );
                report(replay(&mut step, &run.all), run.all.len());
            }
        }
        _ => panic!("unknown case {case}: two_link, panda16 or panda48"),
    }
}
