"""Combines the rounds of bench/corpus/run.sh and prints the markdown table.

    table.py ROUND_DIR ELGEN_JSON PINOCCHIO_JSON CPU

ROUND_DIR holds elgen-R.json (elgen-corpus-bench --json) and pinocchio-R.json
(bench/pinocchio/run.sh --corpus) for R = 1, 2, ...; per robot and output the figure is the
median over rounds of each round's median ns per call (thread CPU time). Writes the
combined JSONs (each with its per-round figures) and prints the tables on stdout.
"""

import datetime
import glob
import json
import os
import statistics
import subprocess
import sys

round_dir, elgen_out, pin_out, cpu = sys.argv[1:5]


def rounds(prefix):
    paths = sorted(glob.glob(os.path.join(round_dir, prefix + "-*.json")),
                   key=lambda p: int(p.rsplit("-", 1)[1].split(".")[0]))
    assert paths, f"no {prefix}-*.json in {round_dir}"
    return [json.load(open(p)) for p in paths]


E, P = rounds("elgen"), rounds("pinocchio")
assert len(E) == len(P), (len(E), len(P))
n_rounds = len(E)
keys = [r["key"] for r in E[0]["robots"]]
for doc in E:
    assert [r["key"] for r in doc["robots"]] == keys
for doc in P:
    assert list(doc["robots"]) == keys, (list(doc["robots"]), keys)

# (label, elgen key, Pinocchio key, Pinocchio call)
OUTPUTS = [("M", "M", "crba", "crba"),
           ("C", "C", "coriolis", "computeCoriolisMatrix"),
           ("G", "G", "gravity", "computeGeneralizedGravity"),
           ("τ", "tau", "rnea", "rnea"),
           ("q̈", "fd", "aba", "aba")]
EXTRA = [("C q̇ + G", "nle", "nle", "nonLinearEffects")]
TARGET = 5.0

# --- combine ----------------------------------------------------------------------------
root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
git = lambda *a: subprocess.run(["git", "-C", root, *a], capture_output=True, text=True).stdout.strip()
elgen_doc = dict(E[0])
elgen_doc["git_commit"] = git("rev-parse", "HEAD")
# uncommitted changes to what is measured (the generator, the runtime, the robots' timer),
# not to bench/ or docs/
elgen_doc["git_dirty_outside_bench_and_docs"] = bool(
    git("status", "--porcelain", "--", ".", ":(exclude)bench", ":(exclude)docs"))
elgen_doc["dates"] = [datetime.datetime.fromtimestamp(d["unix_time"], datetime.timezone.utc)
                      .strftime("%Y-%m-%dT%H:%M:%SZ") for d in E]
elgen_doc["rounds"] = n_rounds
elgen_doc["unix_time"] = [d["unix_time"] for d in E]
elgen_doc["figure"] = "median over rounds of each round's median thread CPU ns per call"
robots = []
for i, key in enumerate(keys):
    r = dict(E[0]["robots"][i])
    per = [d["robots"][i]["median_cpu"] for d in E]
    r["median_cpu"] = {k: round(statistics.median(p[k] for p in per), 1) for k in per[0]}
    r["rounds_median_cpu"] = per
    r["rounds_min_wall"] = [d["robots"][i]["min_wall"] for d in E]
    del r["min_wall"]
    robots.append(r)
elgen_doc["robots"] = robots

pin_doc = {k: v for k, v in P[0].items() if k not in ("robots", "date")}
pin_doc["dates"] = [d["date"] for d in P]
pin_doc["rounds"] = n_rounds
pin_doc["figure"] = "median over rounds of each round's median thread CPU ns per call"
pin_doc["robots"] = {}
for key in keys:
    per = [d["robots"][key] for d in P]
    algos = [k for k in per[0] if k.endswith("_ns")]
    r = {"nv": per[0]["nv"]}
    r.update({a: round(statistics.median(p[a] for p in per), 1) for a in algos})
    r["rounds"] = [{a: p[a] for a in algos} for p in per]
    pin_doc["robots"][key] = r

for path, doc in ((elgen_out, elgen_doc), (pin_out, pin_doc)):
    with open(path, "w") as f:
        json.dump(doc, f, indent=2, ensure_ascii=False)
        f.write("\n")
    print(f"written to {path}", file=sys.stderr)

# --- tables -----------------------------------------------------------------------------
e = {r["key"]: r for r in robots}
p = pin_doc["robots"]


def ratio(key, ek, pk):
    return p[key][pk + "_ns"] / e[key]["median_cpu"][ek + "_ns"]


def spread(values):
    return max(values) / min(values)


date = datetime.datetime.fromtimestamp(E[-1]["unix_time"], datetime.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")
feat = E[0]["target_features"]
isa = ("AVX2 and FMA at compile time, so no run-time dispatch" if feat["avx2"] and feat["fma"] else
       "x86-64 baseline at compile time; functions of dispatch cost >= 100 run their AVX2+FMA "
       "variant, chosen at run time")
print(f"elgen generated code ({E[0].get('rustc', 'rustc')}, cargo --release, RUSTFLAGS "
      f"\"{E[0]['rustflags']}\": {isa}) against Pinocchio {P[0]['pinocchio_version']} "
      f"({P[0].get('compiler', 'g++')} {P[0]['flags']} -DNDEBUG, header-only algorithms). "
      f"{cpu}, {date}, {n_rounds} round(s). Median over rounds of each side's median ns per call "
      f"(thread CPU time), the same 20 states per robot on both sides; × = Pinocchio / elgen, "
      f"**bold** below {TARGET:g}×.\n")
head = "| robot | nv | " + " | ".join(f"{o} elgen | {o} Pin. | {o} ×" for o, *_ in OUTPUTS) + " |"
print(head)
print("|---|---:|" + "---:|---:|---:|" * len(OUTPUTS))
misses = []
for key in keys:
    cells = []
    for label, ek, pk, _ in OUTPUTS:
        x = ratio(key, ek, pk)
        if x < TARGET:
            misses.append(f"{key} {label} ({x:.2f}×)")
        cells += [f"{e[key]['median_cpu'][ek + '_ns']:.0f}", f"{p[key][pk + '_ns']:.0f}",
                  f"**{x:.1f}**" if x < TARGET else f"{x:.1f}"]
    print(f"| {key} | {e[key]['dof']} | " + " | ".join(cells) + " |")
print()
ratios = {label: [ratio(k, ek, pk) for k in keys] for label, ek, pk, _ in OUTPUTS}
print("Ratio range over the robots: " + "; ".join(
    f"{label} {min(v):.1f}–{max(v):.1f}× (median {statistics.median(v):.1f}×)" for label, v in ratios.items()))
print(f"\nBelow {TARGET:g}×: " + (", ".join(misses) if misses else "none") +
      f" ({len(misses)} of {len(keys) * len(OUTPUTS)}).")
if n_rounds > 1:
    es = max(spread([rr[ek + "_ns"] for rr in e[k]["rounds_median_cpu"]]) for k in keys for _, ek, _, _ in OUTPUTS + EXTRA)
    ps = max(spread([rr[pk + "_ns"] for rr in p[k]["rounds"]]) for k in keys for _, _, pk, _ in OUTPUTS + EXTRA)
    print(f"\nLargest max/min across rounds of one figure: elgen {es:.2f}, Pinocchio {ps:.2f}.")

print("\nAlso measured (same run): C q̇ + G (elgen `nonlinear_effects`, Pinocchio "
      "`nonLinearEffects`):\n")
print("| robot | nv | " + " | ".join(f"{o} elgen | {o} Pin. | {o} ×" for o, *_ in EXTRA) + " |")
print("|---|---:|" + "---:|---:|---:|" * len(EXTRA))
for key in keys:
    cells = []
    for label, ek, pk, _ in EXTRA:
        cells += [f"{e[key]['median_cpu'][ek + '_ns']:.0f}", f"{p[key][pk + '_ns']:.0f}", f"{ratio(key, ek, pk):.1f}"]
    print(f"| {key} | {e[key]['dof']} | " + " | ".join(cells) + " |")
