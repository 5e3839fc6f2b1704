#!/usr/bin/env bash
# CasADi code-generation peer for elgen's benchmarks: Pinocchio's algorithms traced with
# scalar casadi::SX, emitted as C by casadi::CodeGenerator, compiled with gcc -O3
# -march=native and timed like bench/pinocchio/run.sh times Pinocchio.
#
#   bench/casadi/run.sh            # full run
#   bench/casadi/run.sh --quick    # 3 short batches per function: a smoke test
#
# 1. reuses (or creates) bench/.venv and pip-installs Pinocchio 4.1.0 (as
#    bench/pinocchio/run.sh does) plus the pinned CasADi wheel, whose libcasadi.so and C++
#    headers are the C++ CasADi used here;
# 2. writes the URDF models as plain text with Pinocchio's own parser (Python bindings of
#    the same wheel, buildModelFromUrdf(urdf, mimic=False)), see gen.cpp for why not the
#    binary model file of bench/pinocchio;
# 3. builds gen.cpp (Pinocchio's headers with Scalar = casadi::SX, linked to libcasadi)
#    into bench/build/casadi/, runs it per model: C source for M, tau, C, G and op counts;
# 4. compiles the generated C and harness.c with gcc -O3 -march=native, runs the harness
#    (which fails loudly if the generated code disagrees with the Pinocchio fixtures), then
#    prints a markdown table and writes bench/results/casadi.json.
#
# Environment: PYTHON (interpreter for the venv, default python3), CASADI_BENCH_BATCHES
# (default 21), CASADI_BENCH_BATCH_MS (default 30), CASADI_BENCH_JSON (output path, default
# bench/results/casadi.json), CXX (default g++), CC (default gcc).
set -euo pipefail

PIN_VERSION=4.1.0
CASADI_VERSION=3.7.2   # newest 3.7.x; Pinocchio 4.1.0's casadi headers compile with it
REQS=("pin==${PIN_VERSION}" "cmeel-eigen==3.4.1" "cmeel-urdfdom-headers==3.0.0" "casadi==${CASADI_VERSION}")

t_start=$(date +%s)
HERE=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
BENCH=$(dirname "$HERE")
BUILD="$BENCH/build/casadi"
OUT_JSON="${CASADI_BENCH_JSON:-$BENCH/results/casadi.json}"
CC="${CC:-gcc}"

if [[ "${1:-}" == "--quick" ]]; then
  export CASADI_BENCH_BATCHES="${CASADI_BENCH_BATCHES:-3}" CASADI_BENCH_BATCH_MS="${CASADI_BENCH_BATCH_MS:-10}"
elif [[ $# -gt 0 ]]; then
  echo "usage: $0 [--quick]" >&2
  exit 2
fi

BENCH_TAG=casadi-bench
# shellcheck source=../common.sh
source "$BENCH/common.sh"

# --- 1. virtualenv with Pinocchio and CasADi ---------------------------------------------
# (own stamp: bench/pinocchio/run.sh keeps its own; the venv is shared)
setup_venv .elgen-bench-casadi-requirements "${REQS[@]}"
pinocchio_headers "$PIN_VERSION"
BOOST_INC=$(dirname "$(dirname "$(find_one "$PREFIX/include" '*/boost/version.hpp')")")
[[ -f "$PIN_INC/pinocchio/autodiff/casadi.hpp" ]] || { log "no pinocchio/autodiff/casadi.hpp in $PIN_INC"; exit 1; }
CASADI_DIR="$PLATLIB/casadi"
CASADI_INC="$CASADI_DIR/include"
CASADI_CONFIG="$CASADI_INC/casadi/config.h"
[[ -f "$CASADI_DIR/libcasadi.so" && -f "$CASADI_INC/casadi/casadi.hpp" && -f "$CASADI_CONFIG" ]] \
  || { log "the casadi wheel has no libcasadi.so / C++ headers under $CASADI_DIR"; exit 1; }
CASADI_HDR_VERSION=$(sed -n 's/^#define CASADI_VERSION_STRING "\(.*\)"/\1/p' "$CASADI_CONFIG")
[[ "$CASADI_HDR_VERSION" == "$CASADI_VERSION" ]] || { log "headers say CasADi $CASADI_HDR_VERSION, expected $CASADI_VERSION"; exit 1; }

# libstdc++ string ABI of libcasadi.so: its std::string signatures are mangled either as
# std::__cxx11::basic_string (new ABI) or std::string (old ABI, _GLIBCXX_USE_CXX11_ABI=0).
command -v nm >/dev/null || apt_install binutils
SYMS=$(nm -DC --defined-only "$CASADI_DIR/libcasadi.so" | grep 'casadi::SXElem::sym(' || true)
if grep -q 'sym(std::__cxx11::basic_string' <<<"$SYMS"; then
  CXX11_ABI=1
elif grep -q 'sym(std::string const&)' <<<"$SYMS"; then
  CXX11_ABI=0
else
  log "cannot tell the libstdc++ ABI of $CASADI_DIR/libcasadi.so (casadi::SXElem::sym not found)"
  exit 1
fi
log "CasADi $CASADI_HDR_VERSION (libcasadi.so built with _GLIBCXX_USE_CXX11_ABI=$CXX11_ABI), Pinocchio $HDR_VERSION"

# --- 2. the models as plain text, from Pinocchio's URDF parser ---------------------------
mkdir -p "$BUILD/models" "$BUILD/gen" "$BUILD/states"
"$VENV/bin/python" - "$ROOT/robots" "$BUILD/models" <<'EOF'
# Format: see readModel in gen.cpp. repr() of a float is its shortest round-trip decimal,
# so gen.cpp reads back the parser's doubles exactly.
import os, sys
import pinocchio as pin
robots, out = sys.argv[1], sys.argv[2]
f = lambda xs: " ".join(repr(float(x)) for x in xs)
for key, urdf, n in (("ur5", "ur5_robot.urdf", 6), ("panda9", "panda.urdf", 9)):
    m = pin.buildModelFromUrdf(os.path.join(robots, urdf), mimic=False)  # fixed base
    assert m.nq == n and m.nv == n, (key, m.nq, m.nv)
    lines = [f"{m.nq} {m.nv} {m.njoints}", f(list(m.gravity.linear) + list(m.gravity.angular)), f(m.armature)]
    for i in range(1, m.njoints):
        j, t = m.joints[i], m.joints[i].shortname()
        axis = list(j.extract().axis) if t.endswith("Unaligned") else [0.0, 0.0, 0.0]
        assert " " not in m.names[i]
        P, I = m.jointPlacements[i], m.inertias[i]
        lines.append(f"{m.names[i]} {t} {m.parents[i]} {f(axis)}")
        lines.append(f(list(P.rotation.flatten()) + list(P.translation)))
        lines.append(f([I.mass] + list(I.lever) + list(I.inertia.flatten())))
    with open(os.path.join(out, key + ".txt"), "w") as fh:
        fh.write("\n".join(lines) + "\n")
EOF

# --- 3. build and run the generator ------------------------------------------------------
command -v "$CXX" >/dev/null || apt_install g++
command -v "$CC" >/dev/null || apt_install gcc
# The same Boost definitions as bench/pinocchio/run.sh (Pinocchio's CMake config). gen's own
# speed is not measured (it runs for well under a second), so -O1 keeps its compile short.
DEFS=("${BOOST_DEFS[@]}" -D_GLIBCXX_USE_CXX11_ABI=$CXX11_ABI)
build "$BUILD/gen_bin" "$HERE/gen.cpp" "$CXX" -std=c++17 -O1 "${DEFS[@]}" -isystem "$CASADI_INC" \
  -isystem "$PIN_INC" -isystem "$EIGEN_INC" -isystem "$BOOST_INC" "$HERE/gen.cpp" -o "$BUILD/gen_bin" \
  -L"$CASADI_DIR" -lcasadi -Wl,-rpath,"$CASADI_DIR"
for key in ur5 panda9; do
  "$BUILD/gen_bin" "$BUILD/models/$key.txt" "$key" "$BUILD/gen"
done

# --- 4. compile the generated C and the harness, with the flags under test ---------------
CFLAGS=(-O3 -march=native)
for key in ur5 panda9; do  # one compiler process at a time
  build "$BUILD/$key.o" "$BUILD/gen/$key.c $BUILD/gen/$key.h" "$CC" "${CFLAGS[@]}" -c "$BUILD/gen/$key.c" -o "$BUILD/$key.o"
done
build "$BUILD/harness" "$HERE/harness.c $BUILD/gen/ur5.h $BUILD/gen/panda9.h $BUILD/ur5.o $BUILD/panda9.o" \
  "$CC" -std=gnu11 "${CFLAGS[@]}" -Wall -I"$BUILD/gen" "$HERE/harness.c" "$BUILD/ur5.o" "$BUILD/panda9.o" \
  -o "$BUILD/harness" -lm

fixture_states "$BUILD/states"

# --- 5. run and report -------------------------------------------------------------------
log "timing (batches=${CASADI_BENCH_BATCHES:-21}, batch_ms=${CASADI_BENCH_BATCH_MS:-30})"
"$BUILD/harness" "$BUILD/states" "$BUILD/results.tsv" >&2

mkdir -p "$(dirname "$OUT_JSON")"
"$VENV/bin/python" - "$BUILD/results.tsv" "$BUILD/gen" "$OUT_JSON" "$CASADI_HDR_VERSION" "$HDR_VERSION" "$CPU" <<'EOF'
import json, os, sys, datetime
tsv, gen, out, casadi_version, pin_version, cpu = sys.argv[1:7]
order, fns = ["ur5", "panda9"], ["M", "tau", "C", "G"]
labels = {"ur5": "UR5", "panda9": "Panda, 9 coords (mimic independent)"}
models, wall = {}, {}
for line in open(tsv):
    key, nq, fn, med, _mn, _mx, med_wall = line.split("\t")[:7]
    m = models.setdefault(key, {"nq": int(nq)})
    m[fn + "_ns"] = round(float(med), 1)
    wall.setdefault(key, {})[fn] = round(float(med_wall), 1)
detail = {}
for key in order:
    for line in open(os.path.join(gen, key + "_ops.tsv")):
        k, fn, n_instr, add, sub, mul, div, neg, sin, cos, other, cse = line.rstrip("\n").split("\t")
        add, sub, mul, div, neg, sin, cos = map(int, (add, sub, mul, div, neg, sin, cos))
        m = models[key]
        m[fn + "_ops"] = add + sub + mul + div + neg
        m[fn + "_trig"] = sin + cos
        other = dict((kv.split(":")[0], int(kv.split(":")[1])) for kv in other.split(",") if kv)
        m[fn + "_sq"] = other.get("sq", 0)  # x*x, emitted by CasADi as its own op (not in _ops)
        detail.setdefault(key, {})[fn] = {
            "n_instructions": int(n_instr), "add": add, "sub": sub, "mul": mul, "div": div, "neg": neg,
            "sin": sin, "cos": cos, "other_instructions": other, "ops_with_cse_option": int(cse),
            "wall_ns": wall[key][fn]}
for key in order:
    assert all(f"{fn}_{x}" in models[key] for fn in fns for x in ("ns", "ops", "trig")), models[key]
    models[key]["detail"] = detail[key]
date = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")
doc = {"casadi_version": casadi_version, "pinocchio_version": pin_version, "cpu": cpu, "date": date,
       "models": {k: models[k] for k in order}}
with open(out, "w") as f:
    json.dump(doc, f, indent=2)
    f.write("\n")
print(f"CasADi {casadi_version} codegen of Pinocchio {pin_version}, gcc -O3 -march=native, {cpu}, {date}: "
      "median ns per call, thread CPU time [wall-clock median]; arithmetic ops (add+sub+mul+div+neg), sin+cos\n")
print("| model | nq | M ns | τ ns | C ns | G ns | M ops | τ ops | C ops | G ops | M trig | τ trig | C trig | G trig |")
print("|---|---:|" + "---:|" * 12)
for k in order:
    m = models[k]
    print(f"| {labels[k]} | {m['nq']} | " + " | ".join(f"{m[fn + '_ns']:.0f} [{wall[k][fn]:.0f}]" for fn in fns)
          + " | " + " | ".join(str(m[fn + "_ops"]) for fn in fns)
          + " | " + " | ".join(str(m[fn + "_trig"]) for fn in fns) + " |")
print(f"\nwritten to {out}", file=sys.stderr)
EOF
log "wall time $(($(date +%s) - t_start)) s"
