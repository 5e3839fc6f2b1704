//! The CPU-time timer of `examples/bench_table.rs`, `examples/barrier_table.rs` and
//! `benches/barriers.rs` (included by `#[path]`): median over batches of the thread's CPU
//! time per call, as the Pinocchio harness measures, so that time the thread is
//! descheduled on a shared machine is not counted.

#![allow(dead_code)]

use std::time::{Duration, Instant};

/// Batches per measurement.
pub const BATCHES: usize = 31;
/// Target length of one batch.
pub const BATCH: Duration = Duration::from_millis(2);

/// CPU time of this thread [ns] (`CLOCK_THREAD_CPUTIME_ID`).
pub fn thread_cpu_ns() -> f64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `ts` is a valid, writable timespec; the clock id is a constant Linux knows.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    assert_eq!(rc, 0, "clock_gettime(CLOCK_THREAD_CPUTIME_ID)");
    ts.tv_sec as f64 * 1e9 + ts.tv_nsec as f64
}

/// Median over batches of the thread CPU time per call [ns] and the minimum wall-clock
/// time per call [ns] of `f(k % n)`; `k` runs on across batches, so that every input is
/// used even when a batch makes fewer than `n` calls. Batches last about [`BATCH`] (the
/// number of calls calibrated first).
pub fn time(n: usize, mut f: impl FnMut(usize)) -> (f64, f64) {
    assert!(n > 0, "nothing to time");
    let mut k = 0usize;
    let mut next = || {
        let i = k;
        k = (k + 1) % n;
        i
    };
    let mut calls = 1usize;
    loop {
        let t = Instant::now();
        for _ in 0..calls {
            f(next());
        }
        if t.elapsed() >= BATCH / 4 || calls >= 1 << 24 {
            let per = t.elapsed().as_secs_f64() / calls as f64;
            calls = ((BATCH.as_secs_f64() / per) as usize).max(1);
            break;
        }
        calls *= 2;
    }
    let mut cpu = Vec::with_capacity(BATCHES);
    let mut wall = Vec::with_capacity(BATCHES);
    for _ in 0..BATCHES {
        let c = thread_cpu_ns();
        let t = Instant::now();
        for _ in 0..calls {
            f(next());
        }
        wall.push(t.elapsed().as_secs_f64() * 1e9 / calls as f64);
        cpu.push((thread_cpu_ns() - c) / calls as f64);
    }
    cpu.sort_by(|a, b| a.total_cmp(b));
    wall.sort_by(|a, b| a.total_cmp(b));
    (cpu[BATCHES / 2], wall[0])
}

/// As [`time`], but each batch is one full pass over the `n` inputs (for inputs of very
/// different cost, e.g. a whole run where the filter corrects some ticks, so that every
/// batch sees the run's mix).
pub fn time_passes(n: usize, mut f: impl FnMut(usize)) -> (f64, f64) {
    assert!(n > 0, "nothing to time");
    for i in 0..n {
        f(i);
    }
    let mut cpu = Vec::with_capacity(BATCHES);
    let mut wall = Vec::with_capacity(BATCHES);
    for _ in 0..BATCHES {
        let c = thread_cpu_ns();
        let t = Instant::now();
        for i in 0..n {
            f(i);
        }
        wall.push(t.elapsed().as_secs_f64() * 1e9 / n as f64);
        cpu.push((thread_cpu_ns() - c) / n as f64);
    }
    cpu.sort_by(|a, b| a.total_cmp(b));
    wall.sort_by(|a, b| a.total_cmp(b));
    (cpu[BATCHES / 2], wall[0])
}
