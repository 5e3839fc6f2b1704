#!/usr/bin/env bash
# Pinocchio reference timings for elgen's benchmarks (issue 6, item 5).
#
#   bench/pinocchio/run.sh            # full run (about a minute once built)
#   bench/pinocchio/run.sh --quick    # 3 short batches per algorithm: a smoke test
#   bench/pinocchio/run.sh --baseline # the harness for the x86-64 baseline (-O3 only)
#   bench/pinocchio/run.sh --corpus [STATES_DIR]
#                                     # the corpus arms (issue 16, item 2) at the states
#                                     # elgen's side wrote: see bench/corpus/run.sh
#
# 1. creates bench/.venv (reused) and pip-installs Pinocchio from PyPI (wheel `pin`, which
#    ships the C++ headers and shared libraries under site-packages/cmeel.prefix) plus the
#    header-only cmeel wheels it does not pull in itself (Eigen, urdfdom_headers);
# 2. builds bench/pinocchio/harness.cpp with g++ -O3 -march=native -DNDEBUG (--baseline:
#    without -march=native, into harness-baseline), and the URDF
#    exporter export_model.cpp, into bench/build/pinocchio/ (reused while the source, flags
#    and CPU are unchanged), and exports the three URDFs to Pinocchio model files;
# 3. converts tests/fixtures/pinocchio/{ur5,panda}.json into plain-text states;
# 4. runs the harness (which fails loudly if Pinocchio disagrees with the fixtures), then
#    prints a markdown table and writes bench/results/pinocchio.json (--baseline:
#    pinocchio-baseline.json).
#
# Environment: PYTHON (interpreter for the venv, default python3), PIN_BENCH_BATCHES
# (default 21), PIN_BENCH_BATCH_MS (default 30), PIN_BENCH_JSON (output path, default
# bench/results/pinocchio.json), CXX (default g++).
#
# --corpus: builds corpus.cpp instead of harness.cpp (same flags), exports every URDF of
# STATES_DIR/list.txt (default bench/build/corpus/states, written by `elgen-corpus-bench
# --states DIR`), runs it at the states of STATES_DIR and writes
# bench/results/pinocchio-corpus.json (PIN_BENCH_JSON overrides; with --baseline:
# pinocchio-corpus-baseline.json).
set -euo pipefail

PIN_VERSION=4.1.0
REQS=("pin==${PIN_VERSION}" "cmeel-eigen==3.4.1" "cmeel-urdfdom-headers==3.0.0")

t_start=$(date +%s)
HERE=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
BENCH=$(dirname "$HERE")
BUILD="$BENCH/build/pinocchio"
OUT_JSON="${PIN_BENCH_JSON:-$BENCH/results/pinocchio.json}"

# The harness is built with -O3 -march=native (the issue's reference); --baseline builds
# it for the x86-64 baseline instead (-O3 only), the flags of a default cargo build, and
# writes bench/results/pinocchio-baseline.json.
MARCH=(-march=native)
HARNESS=harness
CORPUS=
BASELINE=
while [[ $# -gt 0 ]]; do
  case "$1" in
    --quick) export PIN_BENCH_BATCHES="${PIN_BENCH_BATCHES:-3}" PIN_BENCH_BATCH_MS="${PIN_BENCH_BATCH_MS:-10}" ;;
    --baseline) MARCH=(); HARNESS=harness-baseline; BASELINE=1
                OUT_JSON="${PIN_BENCH_JSON:-$BENCH/results/pinocchio-baseline.json}" ;;
    --corpus) CORPUS="$BENCH/build/corpus/states"
              if [[ $# -gt 1 && "$2" != --* ]]; then CORPUS=$(cd "$2" && pwd); shift; fi ;;
    *) echo "usage: $0 [--quick] [--baseline] [--corpus [STATES_DIR]]" >&2; exit 2 ;;
  esac
  shift
done
if [[ -n "$CORPUS" ]]; then
  HARNESS=corpus${BASELINE:+-baseline}
  OUT_JSON="${PIN_BENCH_JSON:-$BENCH/results/pinocchio-corpus${BASELINE:+-baseline}.json}"
fi
FLAGS="-O3${MARCH[*]:+ ${MARCH[*]}}"

BENCH_TAG=pinocchio-bench
# shellcheck source=../common.sh
source "$BENCH/common.sh"

# --- 1. virtualenv with Pinocchio --------------------------------------------------------
setup_venv .elgen-bench-requirements "${REQS[@]}"
pinocchio_headers "$PIN_VERSION"
URDF_INC=$(dirname "$(dirname "$(find_one "$PREFIX/include" '*/urdf_model/model.h')")")
PIN_LIB=$(dirname "$(find_one "$PREFIX" '*/libpinocchio_parsers.so')")

# --- 2. build the harness ----------------------------------------------------------------
command -v "$CXX" >/dev/null || apt_install g++
mkdir -p "$BUILD"
# Definitions from Pinocchio's CMake config (pinocchio_headers and pinocchio_parsers
# targets), without PINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION: the algorithms are compiled
# here from the headers with -O3 -march=native rather than taken from the wheel's
# precompiled libpinocchio_default.so.
DEFS=("${BOOST_DEFS[@]}" -DPINOCCHIO_WITH_URDFDOM -DPINOCCHIO_URDFDOM_HEADERS_MAJOR_VERSION=3
  -DPINOCCHIO_URDFDOM_HEADERS_MINOR_VERSION=0 -DPINOCCHIO_URDFDOM_HEADERS_PATCH_VERSION=0)
COMMON=("${DEFS[@]}" -isystem "$PIN_INC" -isystem "$EIGEN_INC" -isystem "$URDF_INC")
# export_model calls the wheel's URDF parser, so it is compiled like the wheel (baseline
# x86-64, no -march=native): see export_model.cpp for the ABI reason.
build "$BUILD/export_model" "$HERE/export_model.cpp" "$CXX" -std=c++17 -O1 "${COMMON[@]}" "$HERE/export_model.cpp" -o "$BUILD/export_model" \
  -L"$PIN_LIB" -lpinocchio_parsers -lpinocchio_default -lboost_serialization -Wl,-rpath,"$PIN_LIB"
if [[ -n "$CORPUS" ]]; then
  # --- corpus mode (issue 16, item 2): own harness, the states elgen's side wrote ---------
  [[ -s "$CORPUS/list.txt" ]] || { log "no $CORPUS/list.txt: run bench/corpus/run.sh (or elgen-corpus-bench --states $CORPUS --states-only) first"; exit 1; }
  build "$BUILD/$HARNESS" "$HERE/corpus.cpp $HERE/timing.hpp" "$CXX" -std=c++17 -O3 "${MARCH[@]}" -DNDEBUG "${COMMON[@]}" "$HERE/corpus.cpp" -o "$BUILD/$HARNESS" \
    -L"$PIN_LIB" -lboost_serialization -Wl,-rpath,"$PIN_LIB"
  mkdir -p "$BUILD/corpus-models"
  while read -r key urdf; do
    "$BUILD/export_model" "$urdf" "$BUILD/corpus-models/$key.bin"
  done <"$CORPUS/list.txt"
  log "timing $HARNESS ($FLAGS; batches=${PIN_BENCH_BATCHES:-21}, batch_ms=${PIN_BENCH_BATCH_MS:-30}) at the states of $CORPUS"
  "$BUILD/$HARNESS" "$BUILD/corpus-models" "$CORPUS" "$BUILD/corpus-results.tsv" >&2
  mkdir -p "$(dirname "$OUT_JSON")"
  "$VENV/bin/python" - "$BUILD/corpus-results.tsv" "$OUT_JSON" "$HDR_VERSION" "$CPU" "$FLAGS" "$CORPUS/list.txt" \
    "$("$CXX" --version | head -n1)" "${REQS[*]}" <<'EOF'
import json, sys, datetime
tsv, out, version, cpu, flags, listing, compiler, reqs = sys.argv[1:9]
robots, order = {}, [line.split()[0] for line in open(listing) if line.strip()]
for line in open(tsv):
    key, nv, algo, med, mn, mx, med_wall, min_wall, calls, batches = line.rstrip("\n").split("\t")
    r = robots.setdefault(key, {"nv": int(nv), "wall_median": {}, "calls_per_batch": {}})
    r[algo + "_ns"] = round(float(med), 1)
    r["wall_median"][algo + "_ns"] = round(float(med_wall), 1)
    r["calls_per_batch"][algo] = int(calls)
    r["batches"] = int(batches)
assert list(robots) == order, (list(robots), order)
date = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")
doc = {"pinocchio_version": version, "pip_requirements": reqs, "compiler": compiler, "cpu": cpu,
       "date": date, "flags": flags,
       "protocol": "states of elgen-corpus-bench --states; calibrated batches, median thread CPU ns per call",
       "robots": robots}
with open(out, "w") as f:
    json.dump(doc, f, indent=2)
    f.write("\n")
print(f"written to {out}", file=sys.stderr)
EOF
  log "wall time $(($(date +%s) - t_start)) s"
  exit 0
fi

# The harness: header-only Pinocchio algorithms, compiled here with $FLAGS.
build "$BUILD/$HARNESS" "$HERE/harness.cpp $HERE/timing.hpp" "$CXX" -std=c++17 -O3 "${MARCH[@]}" -DNDEBUG "${COMMON[@]}" "$HERE/harness.cpp" -o "$BUILD/$HARNESS" \
  -L"$PIN_LIB" -lboost_serialization -Wl,-rpath,"$PIN_LIB"

mkdir -p "$BUILD/models"
"$BUILD/export_model" "$ROOT/robots/two_link.urdf" "$BUILD/models/two_link.bin"
"$BUILD/export_model" "$ROOT/robots/ur5_robot.urdf" "$BUILD/models/ur5.bin"
"$BUILD/export_model" "$ROOT/robots/panda.urdf" "$BUILD/models/panda.bin"

# --- 3. fixture states as plain text -----------------------------------------------------
fixture_states "$BUILD/states"

# --- 4. run and report -------------------------------------------------------------------
log "timing $HARNESS ($FLAGS; nice -n 0; batches=${PIN_BENCH_BATCHES:-21}, batch_ms=${PIN_BENCH_BATCH_MS:-30})"
nice -n 0 "$BUILD/$HARNESS" "$BUILD/models" "$BUILD/states" "$BUILD/results.tsv" >&2

mkdir -p "$(dirname "$OUT_JSON")"
"$VENV/bin/python" - "$BUILD/results.tsv" "$OUT_JSON" "$HDR_VERSION" "$CPU" "$FLAGS" <<'EOF'
import json, sys, datetime
tsv, out, version, cpu, flags = sys.argv[1:6]
order = ["ur5", "two_link", "panda9", "panda7"]
labels = {"ur5": "UR5", "two_link": "two_link (armature 5)",
          "panda9": "Panda, 9 coords (mimic independent)", "panda7": "Panda arm, 7 coords (fingers locked)"}
algos = ["crba", "rnea", "coriolis", "gravity", "nle", "aba", "regressor"]
models, wall = {}, {}
for line in open(tsv):
    key, nq, algo, med, _mn, _mx, med_wall = line.split("\t")[:7]
    m = models.setdefault(key, {"nq": int(nq)})
    m[algo + "_ns"] = round(float(med), 1)
    wall.setdefault(key, {})[algo] = float(med_wall)
assert sorted(models) == sorted(order) and all(len(m) == 8 for m in models.values()), models
date = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")
doc = {"pinocchio_version": version, "cpu": cpu, "date": date, "flags": flags,
       "models": {k: models[k] for k in order}}
with open(out, "w") as f:
    json.dump(doc, f, indent=2)
    f.write("\n")
print(f"Pinocchio {version} ({flags}), {cpu}, {date}: median ns per call, thread CPU time "
      "(crba fills the upper triangle only)\n")
header = ("| model | nq | " + " | ".join(["crba", "rnea", "computeCoriolisMatrix",
          "computeGeneralizedGravity", "nonLinearEffects", "aba",
          "computeJointTorqueRegressor"]) + " |\n"
          + "|---|---:|" + "---:|" * len(algos))
print(header)
for k in order:
    m = models[k]
    print(f"| {labels[k]} | {m['nq']} | " + " | ".join(f"{m[a + '_ns']:.0f}" for a in algos) + " |")
print("\nSame run, wall-clock medians (include time descheduled by other load):\n")
print(header)
for k in order:
    print(f"| {labels[k]} | {models[k]['nq']} | " + " | ".join(f"{wall[k][a]:.0f}" for a in algos) + " |")
print(f"\nwritten to {out}", file=sys.stderr)
EOF
log "wall time $(($(date +%s) - t_start)) s"
