#!/usr/bin/env bash
# Measures the two forms of a kinematic tree's generated dynamics (docs/performance.md,
# "Large models: the rolled form") on serial chains of N joints:
#   generation  `elgen chainN.urdf --out DIR --form F` (wall time, peak RSS)
#   rustc       `cargo build --release --lib` in the generated crate, its dependencies
#               built beforehand (wall time, peak RSS of the largest process: rustc)
#   run time    median ns per call of M, C, τ, G and forward dynamics (an example added
#               to the generated crate; wall time of batches of ≥ 20 ms, median of 7)
#
#   bench/scaling/rolled_form.sh "8 16 32" "unrolled rolled" [WORKDIR]
#
# Needs target/release/elgen (cargo build --release -p elgen) at $ELGEN or in
# $CARGO_TARGET_DIR/release. The generated crates build in $BENCH_TARGET_DIR (default
# WORKDIR/target, shared: elgen-runtime is built once). Generation and rustc are each
# stopped after $LIMIT seconds (default 600; reported as "stopped"). Prints one line per
# (N, form).
set -euo pipefail
ns=${1:-"8 16 32"}
forms=${2:-"unrolled rolled"}
work=${3:-/tmp/elgen-rolled-bench}
limit=${LIMIT:-600}
root=$(cd "$(dirname "$0")/../.." && pwd)
elgen=${ELGEN:-${CARGO_TARGET_DIR:-$root/target}/release/elgen}
mkdir -p "$work"
for n in $ns; do
  ( cd "$root" && cargo run -q --release -p elgen --example chain_urdf -- "$n" ) > "$work/chain$n.urdf"
done
export CARGO_TARGET_DIR="${BENCH_TARGET_DIR:-$work/target}"
for n in $ns; do
  for form in $forms; do
    out="$work/chain${n}_$form"
    rm -rf "$out"
    if ! /usr/bin/time -f "%e %M" -o "$work/gen.time" timeout "$limit" "$elgen" "$work/chain$n.urdf" --out "$out" --form "$form" --runtime "$root/runtime" > /dev/null 2> "$work/gen.err"; then
      echo "n=$n form=$form gen stopped or failed after $(head -c 40 "$work/gen.time" | tr '\n' ' '): $(tail -1 "$work/gen.err")"
      continue
    fi
    read -r gen_s gen_kb < "$work/gen.time"
    size=$(stat -c %s "$out/src/dynamics.rs")
    crate=$(sed -n 's/^name = "\(.*\)"/\1/p' "$out/Cargo.toml" | head -1 | tr - _)
    ty=$(sed -n 's/^pub struct \([A-Za-z0-9_]*\) {/\1/p' "$out/src/dynamics.rs" | head -1)
    mkdir -p "$out/examples"
    cat > "$out/examples/ns.rs" <<RS
use elgen_runtime::{Dynamics, Vector};
use std::hint::black_box;
fn wall_ns() -> f64 {
    static START: std::sync::OnceLock<std::time::Instant> = std::sync::OnceLock::new();
    START.get_or_init(std::time::Instant::now).elapsed().as_nanos() as f64
}
fn time(f: &mut dyn FnMut()) -> f64 {
    let mut runs = Vec::new();
    let mut k = 1usize;
    loop {
        let t = wall_ns();
        for _ in 0..k { f(); }
        let dt = wall_ns() - t;
        if dt > 2e7 { break; }
        k *= 2;
    }
    for _ in 0..7 {
        let t = wall_ns();
        for _ in 0..k { f(); }
        runs.push((wall_ns() - t) / k as f64);
    }
    runs.sort_by(|a, b| a.partial_cmp(b).unwrap());
    runs[3]
}
fn main() {
    const N: usize = $n;
    let m = $crate::$ty::default();
    let q = Vector::<N>::from_fn(|i, _| 0.1 + 0.01 * i as f64);
    let qd = Vector::<N>::from_fn(|i, _| 0.2 - 0.003 * i as f64);
    let qdd = Vector::<N>::from_fn(|i, _| -0.1 + 0.002 * i as f64);
    let tau = m.inverse_dynamics(&q, &qd, &qdd);
    let r = [
        time(&mut || { black_box(m.mass_matrix(black_box(&q))); }),
        time(&mut || { black_box(m.coriolis_matrix(black_box(&q), black_box(&qd))); }),
        time(&mut || { black_box(m.inverse_dynamics(black_box(&q), black_box(&qd), black_box(&qdd))); }),
        time(&mut || { black_box(m.gravity(black_box(&q))); }),
        time(&mut || { black_box(m.forward_dynamics(black_box(&q), black_box(&qd), black_box(&tau))).ok(); }),
    ];
    println!("M {:.0} C {:.0} tau {:.0} G {:.0} fd {:.0}", r[0], r[1], r[2], r[3], r[4]);
}
RS
    ( cd "$out" && cargo build -q --release -p elgen-runtime 2>/dev/null || true )   # the dependencies
    touch "$out/src/dynamics.rs"
    if ! /usr/bin/time -f "%e %M" -o "$work/rustc.time" timeout "$limit" bash -c "cd '$out' && cargo build -q --release --lib"; then
      echo "n=$n form=$form gen=${gen_s}s/$((gen_kb / 1024))MB rustc stopped after ${limit}s"
      continue
    fi
    read -r rustc_s rustc_kb < "$work/rustc.time"
    ( cd "$out" && cargo build -q --release --example ns ) > /dev/null 2>&1
    speed=$( "$CARGO_TARGET_DIR/release/examples/ns" )
    echo "n=$n form=$form gen=${gen_s}s/$((gen_kb / 1024))MB dynamics.rs=$((size / 1024))KB rustc=${rustc_s}s/$((rustc_kb / 1024))MB ns: $speed load=$(cut -d' ' -f1 /proc/loadavg)"
  done
done
