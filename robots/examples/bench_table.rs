//! The benchmark summary: generated code against the numeric reference (same process),
//! against Pinocchio (`bench/results/pinocchio.json`, built with `-march=native`, and
//! `pinocchio-baseline.json`, built without, if present) and against the CasADi
//! code-generation peer (operation counts and published timings; and as measured on this
//! machine by `bench/casadi/run.sh`, `bench/results/casadi.json`, if present).
//!
//! ```text
//! cargo run --release -p elgen-robots --example bench_table
//! ```
//!
//! Timing: each function cycles over 20 seeded random states; calls are timed in batches
//! of ~2 ms, 31 batches; reported is the median over batches of the thread's CPU time per
//! call (as the Pinocchio harness does), with the minimum wall-clock time per call beside
//! it in the first table. The inputs go through `black_box`.

#[path = "../benches/common/mod.rs"]
mod common;
#[path = "../benches/common/timer.rs"]
mod timer;

use std::collections::BTreeMap;
use std::hint::black_box;

use elgen::derive::numeric::Numeric;
use elgen::derive::regressor::{columns, derive_regressor, regressor_numeric};
use elgen::derive::{derive_all, symbolic::Output};
use elgen_robots::{Panda7, Panda9, TwoLink, Ur5};
use elgen_runtime::{Dynamics, Regressor};

/// Median (thread CPU time) and minimum (wall clock) ns per call of `f(state index)`.
fn time(f: impl FnMut(usize)) -> (f64, f64) {
    timer::time(common::STATES, f)
}

/// Timings of one model: function name → (generated, reference) median/min ns.
struct ModelTimes {
    name: &'static str,
    gen: BTreeMap<&'static str, (f64, f64)>,
    refr: BTreeMap<&'static str, (f64, f64)>,
    ops: BTreeMap<&'static str, usize>,
}

fn measure<const N: usize, const P: usize, D: Dynamics<N> + Regressor<N, P>>(
    name: &'static str,
    gen: D,
    seed: u64,
) -> ModelTimes {
    let model = common::model(name);
    let num = Numeric::new(&model);
    let st = common::states::<N>(&model, seed);
    let gen = black_box(gen);
    let mut g = BTreeMap::new();
    let mut r = BTreeMap::new();
    let s = |i: usize| black_box(&st[i]);
    g.insert(
        "mass_matrix",
        time(|i| {
            black_box(gen.mass_matrix(&s(i).q));
        }),
    );
    r.insert(
        "mass_matrix",
        time(|i| {
            black_box(num.mass_matrix(&s(i).qv));
        }),
    );
    g.insert(
        "coriolis_matrix",
        time(|i| {
            black_box(gen.coriolis_matrix(&s(i).q, &s(i).qd));
        }),
    );
    r.insert(
        "coriolis_matrix",
        time(|i| {
            black_box(num.coriolis_matrix(&s(i).qv, &s(i).qdv));
        }),
    );
    g.insert(
        "coriolis_times_qd",
        time(|i| {
            black_box(gen.coriolis_times_qd(&s(i).q, &s(i).qd));
        }),
    );
    r.insert(
        "coriolis_times_qd",
        time(|i| {
            black_box(num.coriolis_times_qd(&s(i).qv, &s(i).qdv));
        }),
    );
    g.insert(
        "gravity",
        time(|i| {
            black_box(gen.gravity(&s(i).q));
        }),
    );
    r.insert(
        "gravity",
        time(|i| {
            black_box(num.gravity(&s(i).qv));
        }),
    );
    g.insert(
        "inverse_dynamics",
        time(|i| {
            black_box(gen.inverse_dynamics(&s(i).q, &s(i).qd, &s(i).qdd));
        }),
    );
    r.insert(
        "inverse_dynamics",
        time(|i| {
            black_box(num.inverse_dynamics(&s(i).qv, &s(i).qdv, &s(i).qddv));
        }),
    );
    g.insert(
        "nonlinear_effects",
        time(|i| {
            black_box(gen.nonlinear_effects(&s(i).q, &s(i).qd));
        }),
    );
    g.insert(
        "terms",
        time(|i| {
            black_box(gen.terms(&s(i).q, &s(i).qd));
        }),
    );
    g.insert(
        "forward_dynamics",
        time(|i| {
            let _ = black_box(gen.forward_dynamics(&s(i).q, &s(i).qd, &s(i).tau));
        }),
    );
    r.insert(
        "forward_dynamics",
        time(|i| {
            black_box(num.forward_dynamics(&s(i).qv, &s(i).qdv, &s(i).tauv));
        }),
    );
    // the floor every generated function pays: sin_cos of each coordinate, with the
    // runtime's sin_cos (what generated code calls) and with std's
    g.insert(
        "sin_cos_all",
        time(|i| {
            let q = &s(i).q;
            for k in 0..N {
                black_box(elgen_runtime::math::sin_cos(q[k]));
            }
        }),
    );
    g.insert(
        "std_sin_cos_all",
        time(|i| {
            let q = &s(i).q;
            for k in 0..N {
                black_box(q[k].sin_cos());
            }
        }),
    );
    // the regressor (Panda7's has armature and friction columns: 111 of them)
    let friction = P != columns(&model, false).len();
    let cols = columns(&model, friction);
    assert_eq!(cols.len(), P, "{name}: the generated regressor's columns");
    let mut y = [[0.0; P]; N];
    g.insert(
        "regressor",
        time(|i| {
            gen.regressor(&s(i).q, &s(i).qd, &s(i).qdd, &mut y);
            black_box(&y);
        }),
    );
    r.insert(
        "regressor",
        time(|i| {
            black_box(regressor_numeric(
                &model,
                &cols,
                &s(i).qv,
                &s(i).qdv,
                &s(i).qddv,
            ));
        }),
    );
    let sd = derive_all(&model).expect("the model derives");
    let mut ops = BTreeMap::new();
    for (k, o) in [
        ("mass_matrix", Output::MassMatrix),
        ("coriolis_matrix", Output::CoriolisMatrix),
        ("coriolis_times_qd", Output::CoriolisTimesQd),
        ("gravity", Output::Gravity),
        ("inverse_dynamics", Output::InverseDynamics),
        ("nonlinear_effects", Output::NonlinearEffects),
        ("terms", Output::Terms),
    ] {
        ops.insert(k, sd.op_count(o).total());
    }
    let sr = derive_regressor(&model, friction).expect("the regressor derives");
    ops.insert("regressor", sr.op_count().total());
    eprintln!("measured {name}");
    ModelTimes {
        name,
        gen: g,
        refr: r,
        ops,
    }
}

const FUNCS: [&str; 11] = [
    "mass_matrix",
    "coriolis_matrix",
    "coriolis_times_qd",
    "gravity",
    "inverse_dynamics",
    "nonlinear_effects",
    "terms",
    "forward_dynamics",
    "regressor",
    "sin_cos_all",
    "std_sin_cos_all",
];

/// (our function, Pinocchio's key in pinocchio.json, Pinocchio's name)
const PIN: [(&str, &str, &str); 7] = [
    ("mass_matrix", "crba_ns", "crba"),
    ("inverse_dynamics", "rnea_ns", "rnea"),
    ("coriolis_matrix", "coriolis_ns", "computeCoriolisMatrix"),
    ("gravity", "gravity_ns", "computeGeneralizedGravity"),
    ("nonlinear_effects", "nle_ns", "nonLinearEffects"),
    ("forward_dynamics", "aba_ns", "aba"),
    ("regressor", "regressor_ns", "computeJointTorqueRegressor"),
];

/// CasADi peer: (model, function, ops, ns).
const CASADI: [(&str, &str, usize, f64); 8] = [
    ("ur5", "mass_matrix", 312, 113.0),
    ("ur5", "inverse_dynamics", 582, 139.0),
    ("ur5", "coriolis_matrix", 1659, 218.0),
    ("ur5", "gravity", 141, 104.0),
    ("panda9", "mass_matrix", 1423, 203.0),
    ("panda9", "inverse_dynamics", 1489, 199.0),
    ("panda9", "coriolis_matrix", 10941, 1638.0),
    ("panda9", "gravity", 381, 104.0),
];

/// `--loop MODEL FUNCTION CALLS`: call one generated function in a loop (for `perf stat`
/// or `valgrind --tool=callgrind`); prints the loop's wall-clock ns per call on stderr
/// (`bench/dispatch_ab.sh` compares builds with it).
fn run_loop<const N: usize, const P: usize, D: Dynamics<N> + Regressor<N, P>>(
    name: &str,
    gen: D,
    seed: u64,
    func: &str,
    calls: usize,
) {
    let st = common::states::<N>(&common::model(name), seed);
    let gen = black_box(gen);
    let mut y = [[0.0; P]; N];
    let start = std::time::Instant::now();
    for i in 0..calls {
        let s = black_box(&st[i % common::STATES]);
        match func {
            "mass_matrix" => drop(black_box(gen.mass_matrix(&s.q))),
            "coriolis_matrix" => drop(black_box(gen.coriolis_matrix(&s.q, &s.qd))),
            "coriolis_times_qd" => drop(black_box(gen.coriolis_times_qd(&s.q, &s.qd))),
            "gravity" => drop(black_box(gen.gravity(&s.q))),
            "inverse_dynamics" => drop(black_box(gen.inverse_dynamics(&s.q, &s.qd, &s.qdd))),
            "nonlinear_effects" => drop(black_box(gen.nonlinear_effects(&s.q, &s.qd))),
            "terms" => drop(black_box(gen.terms(&s.q, &s.qd))),
            "forward_dynamics" => drop(black_box(gen.forward_dynamics(&s.q, &s.qd, &s.tau))),
            "regressor" => {
                gen.regressor(&s.q, &s.qd, &s.qdd, &mut y);
                black_box(&y);
            }
            "sin_cos_all" => {
                for k in 0..N {
                    black_box(elgen_runtime::math::sin_cos(s.q[k]));
                }
            }
            _ => panic!("unknown function {func}"),
        }
    }
    eprintln!(
        "{:.2} ns per call",
        start.elapsed().as_secs_f64() * 1e9 / calls.max(1) as f64
    );
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if args.len() == 5 && args[1] == "--loop" {
        let calls: usize = args[4].parse().expect("CALLS is a number");
        match args[2].as_str() {
            "two_link" => run_loop::<2, 22, _>("two_link", TwoLink::default(), 1, &args[3], calls),
            "ur5" => run_loop::<6, 60, _>("ur5", Ur5::default(), 2, &args[3], calls),
            "panda9" => run_loop::<9, 90, _>("panda9", Panda9::default(), 3, &args[3], calls),
            "panda7" => run_loop::<7, 111, _>("panda7", Panda7::default(), 4, &args[3], calls),
            m => panic!("unknown model {m}"),
        }
        return;
    }
    let all = vec![
        measure::<2, 22, _>("two_link", TwoLink::default(), 1),
        measure::<6, 60, _>("ur5", Ur5::default(), 2),
        measure::<9, 90, _>("panda9", Panda9::default(), 3),
        measure::<7, 111, _>("panda7", Panda7::default(), 4),
    ];

    println!("## Generated vs numeric reference (ns per call: median CPU time of {} batches; min wall time)\n", timer::BATCHES);
    println!(
        "| model | function | generated | (min wall) | reference | (min wall) | speed-up | ops |"
    );
    println!("|---|---|---|---|---|---|---|---|");
    for m in &all {
        for f in FUNCS {
            let (g, gmin) = m.gen[f];
            match m.refr.get(f) {
                Some(&(r, rmin)) => println!(
                    "| {} | {f} | {g:.0} | {gmin:.0} | {r:.0} | {rmin:.0} | {:.1}× | {} |",
                    m.name,
                    r / g,
                    m.ops.get(f).map_or(String::from("–"), |o| o.to_string())
                ),
                None => println!(
                    "| {} | {f} | {g:.0} | {gmin:.0} | – | – | – | {} |",
                    m.name,
                    m.ops.get(f).map_or(String::from("–"), |o| o.to_string())
                ),
            }
        }
    }

    println!("\n## C q̇ + G against τ (generated; target ≤ 1.5×)\n");
    println!("| model | τ (ns) | C q̇ + G separately (ns) | ratio | nonlinear_effects (ns) | ratio | ops C q̇ + G / τ |");
    println!("|---|---|---|---|---|---|---|");
    for m in &all {
        let tau = m.gen["inverse_dynamics"].0;
        let sep = m.gen["coriolis_times_qd"].0 + m.gen["gravity"].0;
        let nle = m.gen["nonlinear_effects"].0;
        println!(
            "| {} | {tau:.0} | {sep:.0} | {:.2}× | {nle:.0} | {:.2}× | ({} + {}) / {} = {:.2} |",
            m.name,
            sep / tau,
            nle / tau,
            m.ops["coriolis_times_qd"],
            m.ops["gravity"],
            m.ops["inverse_dynamics"],
            (m.ops["coriolis_times_qd"] + m.ops["gravity"]) as f64
                / m.ops["inverse_dynamics"] as f64
        );
    }

    // Pinocchio built with -march=native (the issue's reference) and, if measured, for the
    // x86-64 baseline (`bench/pinocchio/run.sh --baseline`), the flags of a default build
    let ours = if cfg!(target_feature = "avx2") {
        "generated with AVX2 (e.g. -C target-cpu=native)"
    } else {
        "generated with the default target features"
    };
    for file in ["pinocchio.json", "pinocchio-baseline.json"] {
        let pin_path = std::path::Path::new(elgen_robots::ROBOTS_DIR)
            .join("../bench/results")
            .join(file);
        let Some(pin) = std::fs::read_to_string(&pin_path)
            .ok()
            .and_then(|s| serde_json::from_str::<serde_json::Value>(&s).ok())
        else {
            println!(
                "\n(no {}: that Pinocchio comparison skipped)",
                pin_path.display()
            );
            continue;
        };
        println!(
            "\n## Against Pinocchio {} built with {} ({}; {ours}; target: generated ≥ 5× faster)\n",
            pin["pinocchio_version"].as_str().unwrap_or("?"),
            pin["flags"].as_str().unwrap_or("-O3 -march=native"),
            pin_path.display()
        );
        println!(
            "| model | Pinocchio algorithm | Pinocchio (ns) | generated (ns) | speed-up | ≥ 5× |"
        );
        println!("|---|---|---|---|---|---|");
        for m in &all {
            for (f, key, pname) in PIN {
                let Some(p) = pin["models"][m.name][key].as_f64() else {
                    continue;
                };
                let g = m.gen[f].0;
                println!(
                    "| {} | {pname} | {p:.0} | {g:.0} ({f}) | {:.1}× | {} |",
                    m.name,
                    p / g,
                    if p / g >= 5.0 { "yes" } else { "**no**" }
                );
            }
        }
    }

    println!("\n## Against the CasADi code-generation peer (its published figures)\n");
    println!("| model | output | CasADi ops | our ops | CasADi (ns) | ours (ns) | speed-up | ≥ 1× | ≥ 1.5× |");
    println!("|---|---|---|---|---|---|---|---|---|");
    for (model, f, ops, ns) in CASADI {
        let m = all
            .iter()
            .find(|m| m.name == model)
            .expect("model measured");
        let g = m.gen[f].0;
        println!(
            "| {model} | {f} | {ops} | {} | {ns:.0} | {g:.0} | {:.2}× | {} | {} |",
            m.ops[f],
            ns / g,
            if ns / g >= 1.0 { "yes" } else { "**no**" },
            if ns / g >= 1.5 { "yes" } else { "**no**" }
        );
    }

    // the same peer measured on this machine by bench/casadi/run.sh
    let cas_path =
        std::path::Path::new(elgen_robots::ROBOTS_DIR).join("../bench/results/casadi.json");
    match std::fs::read_to_string(&cas_path)
        .ok()
        .and_then(|s| serde_json::from_str::<serde_json::Value>(&s).ok())
    {
        Some(cas) => {
            println!(
                "\n## Against the CasADi peer measured here (CasADi {}, {}; {})\n",
                cas["casadi_version"].as_str().unwrap_or("?"),
                cas_path.display(),
                cas["date"].as_str().unwrap_or("?"),
            );
            println!("| model | output | CasADi ops | our ops | CasADi (ns) | ours (ns) | speed-up | ≥ 1× | ≥ 1.5× |");
            println!("|---|---|---|---|---|---|---|---|---|");
            let keys = [
                ("mass_matrix", "M"),
                ("inverse_dynamics", "tau"),
                ("coriolis_matrix", "C"),
                ("gravity", "G"),
            ];
            for m in &all {
                for (f, k) in keys {
                    let entry = &cas["models"][m.name];
                    let (Some(ns), Some(ops)) = (
                        entry[format!("{k}_ns")].as_f64(),
                        entry[format!("{k}_ops")].as_u64(),
                    ) else {
                        continue;
                    };
                    let g = m.gen[f].0;
                    println!(
                        "| {} | {f} | {ops} | {} | {ns:.0} | {g:.0} | {:.2}× | {} | {} |",
                        m.name,
                        m.ops[f],
                        ns / g,
                        if ns / g >= 1.0 { "yes" } else { "**no**" },
                        if ns / g >= 1.5 { "yes" } else { "**no**" }
                    );
                }
            }
        }
        None => println!(
            "\n(no {}: run bench/casadi/run.sh for the peer measured on this machine)",
            cas_path.display()
        ),
    }
}
