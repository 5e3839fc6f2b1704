# Shared by bench/pinocchio/run.sh and bench/casadi/run.sh (sourced, not run). The caller
# sets BENCH_TAG (log prefix) and BENCH (this directory), then calls the functions below.

ROOT=$(dirname "$BENCH")   # the repository
VENV="$BENCH/.venv"        # one virtualenv for both scripts
PY="${PYTHON:-python3}"
CXX="${CXX:-g++}"

log() { echo "[$BENCH_TAG] $*" >&2; }

apt_install() {  # last resort on a bare machine (CI-like machines run as root)
  if [[ $(id -u) -eq 0 ]] && command -v apt-get >/dev/null; then
    log "installing Debian packages: $*"
    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "$@" >/dev/null
  else
    log "missing $*; install it and rerun"
    exit 1
  fi
}

# setup_venv STAMP REQ...: create $VENV (reused) and pip-install REQ... unless the stamp file
# $VENV/STAMP already lists them (each script keeps its own stamp: the venv is shared).
# Sets PLATLIB (site-packages) and PREFIX (the cmeel prefix of the Pinocchio wheels).
setup_venv() {
  local stamp="$VENV/$1"; shift
  command -v "$PY" >/dev/null || apt_install python3 python3-venv
  if [[ ! -x "$VENV/bin/python" ]]; then
    log "creating $VENV"
    if ! "$PY" -m venv "$VENV"; then
      rm -rf "$VENV"
      apt_install python3-venv
      "$PY" -m venv "$VENV"
    fi
  fi
  if [[ "$(cat "$stamp" 2>/dev/null || true)" != "$*" ]]; then
    log "pip install $*"
    "$VENV/bin/python" -m pip install --disable-pip-version-check -q "$@"
    echo "$*" >"$stamp"
  fi
  PLATLIB=$("$VENV/bin/python" -c 'import sysconfig; print(sysconfig.get_paths()["platlib"])')
  PREFIX="$PLATLIB/cmeel.prefix"
}

find_one() {  # find_one DIR PATTERN-for-find -> first match, or exit
  local hit
  hit=$(find "$1" -path "$2" -print -quit 2>/dev/null || true)
  [[ -n "$hit" ]] || { log "not found under $1: $2"; exit 1; }
  echo "$hit"
}

# pinocchio_headers VERSION: locate the wheel's Pinocchio and Eigen headers (sets PIN_CONFIG,
# PIN_INC, EIGEN_INC, HDR_VERSION) and check that they are Pinocchio VERSION.
pinocchio_headers() {
  PIN_CONFIG=$(find_one "$PREFIX/include" '*/pinocchio/config.hpp')
  PIN_INC=$(dirname "$(dirname "$PIN_CONFIG")")
  EIGEN_INC=$(dirname "$(dirname "$(find_one "$PREFIX/include" '*/Eigen/Core')")")
  HDR_VERSION=$(sed -n 's/^# *define PINOCCHIO_VERSION "\(.*\)"/\1/p' "$PIN_CONFIG")
  [[ "$HDR_VERSION" == "$1" ]] || { log "headers say Pinocchio $HDR_VERSION, expected $1"; exit 1; }
}

# Boost definitions from Pinocchio's CMake config (the pinocchio_headers target).
BOOST_DEFS=(-DBOOST_MPL_LIMIT_LIST_SIZE=30 -DBOOST_MPL_LIMIT_VECTOR_SIZE=30
  -DBOOST_MPL_CFG_NO_PREPROCESSED_HEADERS -DBOOST_FUSION_INVOKE_MAX_ARITY=12)

CPU=$(sed -n 's/^model name[[:space:]]*: *//p' /proc/cpuinfo | head -n1)

# build OUT "INPUT FILES" CMD...: run CMD (a compiler command, under `nice`: the machine is
# shared) only when OUT is missing or an input, the command, the compiler's version or the
# CPU changed since OUT was built.
build() {
  local out=$1 inputs=$2; shift 2
  local key
  # shellcheck disable=SC2086
  key="$(cat $inputs | sha256sum | cut -c1-16) $* | $("$1" --version | head -n1) | $CPU"
  if [[ ! -e "$out" || "$(cat "$out.key" 2>/dev/null || true)" != "$key" ]]; then
    log "building $(basename "$out")"
    local t0; t0=$(date +%s)
    nice "$@"
    echo "$key" >"$out.key"
    log "built $(basename "$out") in $(($(date +%s) - t0)) s"
  fi
}

# fixture_states DIR: tests/fixtures/pinocchio/{ur5,panda}.json as the harnesses' plain-text
# states (n and the state count, then per state q, q̇, q̈, M, C, G, τ, one line each).
fixture_states() {
  mkdir -p "$1"
  "$VENV/bin/python" - "$ROOT/tests/fixtures/pinocchio" "$1" <<'PYEOF'
import json, sys, os
src, dst = sys.argv[1], sys.argv[2]
for name in ("ur5", "panda"):
    d = json.load(open(os.path.join(src, name + ".json")))
    n, states = d["nv"], d["states"]
    assert d["nq"] == n, "harness expects nq == nv (no continuous joints)"
    fmt = lambda xs: " ".join(repr(float(x)) for x in xs)
    lines = [f"{n} {len(states)}"]
    for s in states:
        for key in ("q_angle", "qd", "qdd"):
            assert len(s[key]) == n
            lines.append(fmt(s[key]))
        for key in ("M", "C"):
            lines.append(fmt(x for row in s[key] for x in row))
        lines.append(fmt(s["G"]))
        lines.append(fmt(s["tau"]))
    with open(os.path.join(dst, name + ".txt"), "w") as f:
        f.write("\n".join(lines) + "\n")
PYEOF
}
