#!/usr/bin/env bash
# Default build (run-time dispatch) against a `-C target-cpu=native` build of the same
# generated code, one function at a time (issue 16, item 1; docs/performance.md,
# "Run-time dispatch"). Both builds of `bench_table` run `--loop MODEL FUNCTION CALLS`
# alternately, ROUNDS times each; per build the minimum over rounds of the loop's
# wall-clock ns per call is kept (the machine's noise only adds time), and the ratio
# default / native is printed. Third column: the default build forced portable
# (`ELGEN_ISA=portable`), for scale.
#
#   bench/dispatch_ab.sh [ROUNDS] [MODEL:FUNCTION ...]
#
# Builds into target/ and $NATIVE_TARGET_DIR (default target/native/).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
rounds=${1:-7}
shift || true
cases=("$@")
if [[ ${#cases[@]} -eq 0 ]]; then
  for m in two_link ur5 panda9 panda7; do
    for f in mass_matrix coriolis_matrix coriolis_times_qd gravity inverse_dynamics \
      nonlinear_effects terms forward_dynamics regressor; do
      cases+=("$m:$f")
    done
  done
fi
native_dir=${NATIVE_TARGET_DIR:-$root/target/native}
cd "$root"
cargo build -q --release -p elgen-robots --example bench_table
RUSTFLAGS="-C target-cpu=native" CARGO_TARGET_DIR="$native_dir" \
  cargo build -q --release -p elgen-robots --example bench_table
default_bin="$root/target/release/examples/bench_table"
native_bin="$native_dir/release/examples/bench_table"
ns() { # BIN MODEL FUNCTION [env...]: ns per call of ~0.2 s of calls
  local bin=$1 model=$2 func=$3
  shift 3
  env "$@" "$bin" --loop "$model" "$func" 400000 2>&1 >/dev/null | awk '/ns per call/ {print $1}'
}
min() { sort -g | head -1; }
printf '| model | function | default ns | native ns | default / native | portable ns |\n'
printf '|---|---|---:|---:|---:|---:|\n'
for c in "${cases[@]}"; do
  model=${c%%:*} func=${c#*:}
  d=() n=() p=()
  for ((r = 0; r < rounds; r++)); do
    d+=("$(ns "$default_bin" "$model" "$func")")
    n+=("$(ns "$native_bin" "$model" "$func")")
    p+=("$(ns "$default_bin" "$model" "$func" ELGEN_ISA=portable)")
  done
  dm=$(printf '%s\n' "${d[@]}" | min)
  nm=$(printf '%s\n' "${n[@]}" | min)
  pm=$(printf '%s\n' "${p[@]}" | min)
  printf '| %s | %s | %.1f | %.1f | %.2f | %.1f |\n' "$model" "$func" "$dm" "$nm" \
    "$(awk -v a="$dm" -v b="$nm" 'BEGIN { print a / b }')" "$pm"
done
