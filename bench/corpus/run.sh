#!/usr/bin/env bash
# The corpus benchmark (issue 16, item 2): every 6–7-joint arm of tests/fixtures/corpus/,
# elgen's generated code against Pinocchio, at the same states, in one invocation.
#
#   bench/corpus/run.sh                 # default cargo flags (the generated code picks
#                                       # AVX2+FMA at run time where the CPU has them)
#   bench/corpus/run.sh --native        # RUSTFLAGS="-C target-cpu=native"
#   bench/corpus/run.sh --rounds 1      # one round instead of 3 (a quicker look)
#   bench/corpus/run.sh --batch [--native]  # instead: the batched functions (f64 × 4,
#                                       # f32 × 8) against the single-state ones, no
#                                       # Pinocchio (src/batch.rs; a build with
#                                       # CORPUS_BATCH=1 in the target's batch/ directory),
#                                       # to bench/results/elgen-corpus-batch[-native].json
#
# 1. builds bench/corpus (its build script generates every selected robot with elgen; see
#    build.rs for the selection) with `cargo build --release`, into $CARGO_TARGET_DIR
#    (default bench/corpus/target; --native: its subdirectory native/, so switching flags
#    does not rebuild everything);
# 2. `elgen-corpus-bench --states`: checks the generated code (self-consistency and the
#    corpus's Pinocchio fixtures) and writes the 20 seeded states per robot, with elgen's M,
#    C, G, τ and C q̇ + G at them, to bench/build/corpus/states[-native]/;
# 3. ROUNDS rounds (default 3), each timing elgen (elgen-corpus-bench) and Pinocchio
#    (bench/pinocchio/run.sh --corpus: same states, -O3 -march=native, checked against
#    elgen's values before timing), alternating which side goes first;
# 4. bench/corpus/table.py: per robot and output the median over rounds of each side's
#    median, written to bench/results/elgen-corpus[-native].json and
#    pinocchio-corpus[-native].json (per-round figures inside), and the markdown tables on
#    stdout and in bench/build/corpus/table[-native].md. Progress goes to stderr.
#
# Environment: CARGO_TARGET_DIR, PIN_BENCH_BATCHES / PIN_BENCH_BATCH_MS (Pinocchio's
# batches, default 21 of 30 ms), and what bench/pinocchio/run.sh reads.
set -euo pipefail

t_start=$(date +%s)
HERE=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
BENCH=$(dirname "$HERE")
ROUNDS=3
SUFFIX=
BATCH=
while [[ $# -gt 0 ]]; do
  case "$1" in
    --native) SUFFIX=-native ;;
    --rounds) ROUNDS=$2; shift ;;
    --batch) BATCH=1 ;;
    *) echo "usage: $0 [--native] [--rounds N] [--batch]" >&2; exit 2 ;;
  esac
  shift
done
log() { echo "[corpus-bench] $*" >&2; }

TARGET="${CARGO_TARGET_DIR:-$HERE/target}"
if [[ -n "$SUFFIX" ]]; then
  export RUSTFLAGS="-C target-cpu=native"
  TARGET="$TARGET/native"
else
  export RUSTFLAGS="${RUSTFLAGS:-}"
fi
if [[ -n "$BATCH" ]]; then
  TARGET="$TARGET/batch"
  log "cargo build --release with CORPUS_BATCH=1 (RUSTFLAGS \"$RUSTFLAGS\", target $TARGET)"
  CORPUS_BATCH=1 nice cargo build --release --quiet --manifest-path "$HERE/Cargo.toml" \
    --target-dir "$TARGET"
  mkdir -p "$BENCH/results" "$BENCH/build/corpus"
  "$TARGET/release/elgen-corpus-bench" --batch --json "$BENCH/results/elgen-corpus-batch$SUFFIX.json" \
    | tee "$BENCH/build/corpus/table-batch$SUFFIX.md"
  log "wall time $(($(date +%s) - t_start)) s"
  exit 0
fi
BUILD="$BENCH/build/corpus"
STATES="$BUILD/states$SUFFIX"
ROUND_DIR="$BUILD/rounds$SUFFIX"
mkdir -p "$ROUND_DIR" "$BENCH/results"
rm -f "$ROUND_DIR"/*.json

log "cargo build --release (RUSTFLAGS \"$RUSTFLAGS\", target $TARGET)"
nice cargo build --release --quiet --manifest-path "$HERE/Cargo.toml" --target-dir "$TARGET"
BIN="$TARGET/release/elgen-corpus-bench"

rm -rf "$STATES"
"$BIN" --states "$STATES" --states-only

for r in $(seq 1 "$ROUNDS"); do
  elgen() { log "round $r/$ROUNDS: elgen"; "$BIN" --json "$ROUND_DIR/elgen-$r.json"; }
  pin() {
    log "round $r/$ROUNDS: Pinocchio"
    PIN_BENCH_JSON="$ROUND_DIR/pinocchio-$r.json" "$BENCH/pinocchio/run.sh" --corpus "$STATES"
  }
  if (( r % 2 )); then elgen; pin; else pin; elgen; fi
done

python3 "$HERE/table.py" "$ROUND_DIR" "$BENCH/results/elgen-corpus$SUFFIX.json" \
  "$BENCH/results/pinocchio-corpus$SUFFIX.json" "$(lscpu | sed -n 's/^Model name: *//p' | head -n1)" \
  | tee "$BUILD/table$SUFFIX.md"
log "wall time $(($(date +%s) - t_start)) s"
