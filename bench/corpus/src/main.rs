//! Times elgen's generated code for every 6–7-joint arm of the corpus (see build.rs for the
//! selection rule) with the protocol of `robots/examples/bench_table.rs`: 20 seeded random
//! states (q uniform within the joint limits clipped to [−π, π], q̇ and q̈ uniform in
//! [−2, 2]), batches of ~2 ms, 31 batches, median thread CPU time per call, inputs and
//! results through `black_box` (the timer is robots/benches/common/timer.rs, included).
//!
//! ```text
//! elgen-corpus-bench [--json PATH] [--states DIR] [--states-only]
//! elgen-corpus-bench --batch [--json PATH]     # a build with CORPUS_BATCH=1 (src/batch.rs)
//! ```
//! `--states DIR` writes, per robot, the states and the generated M, C, G, τ, C q̇ + G at
//! them for bench/pinocchio/run.sh --corpus (`DIR/list.txt`, `DIR/<key>.txt`), which
//! times Pinocchio at the same states and checks it agrees with these values.
//!
//! Before timing, per robot: τ = M q̈ + C q̇ + G, nle = C q̇ + G and
//! forward_dynamics(τ) = q̈ at every state (1e-10 / 1e-8 relative), and, where the robot
//! is generated as in its Pinocchio fixture (tests/fixtures/corpus/ref/<name>.json, same
//! coordinates), M, C, G, τ and nle at the fixture's states against the fixture, within
//! the bound of elgen's angle-snapping note (10 × count × largest change, the bound
//! elgen/tests/model_urdf.rs checks for M and G), and at least 1e-9 (the corpus test's
//! tolerance, which also covers the snapping of constants within 1e-9 of 0 and ±1).

// (its own `#![allow(dead_code)]` covers the functions not used here)
#[path = "../../../robots/benches/common/timer.rs"]
mod timer;

mod batch;

use std::fmt::Write as _;
use std::hint::black_box;
use std::path::PathBuf;

use elgen_runtime::{DynamicsBatch, Matrix, Vector};
use serde_json::{json, Value};

/// Called by the generated `for_each_robot` once per robot.
pub trait RobotFn {
    fn run<const N: usize, D: DynamicsBatch<N>>(&mut self, index: usize, robot: D);
}

mod models {
    use super::RobotFn;
    include!(concat!(env!("OUT_DIR"), "/corpus_models.rs"));
}

const META: &str = include_str!(concat!(env!("OUT_DIR"), "/corpus_meta.json"));
const STATES: usize = 20;
const SEED: u64 = 20261224;

/// splitmix64, as in bench/pinocchio/harness.cpp and robots/benches/common.
struct SplitMix64(u64);
impl SplitMix64 {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * ((self.next_u64() >> 11) as f64) * (1.0 / (1u64 << 53) as f64)
    }
}

struct State<const N: usize> {
    q: Vector<N>,
    qd: Vector<N>,
    qdd: Vector<N>,
    tau: Vector<N>,
}

fn rel(a: &[f64], reference: &[f64]) -> f64 {
    let scale = reference
        .iter()
        .fold(0.0f64, |m, v| m.max(v.abs()))
        .max(1e-6);
    a.iter()
        .zip(reference)
        .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()))
        / scale
}

fn row_major<const N: usize>(m: &Matrix<N>) -> Vec<f64> {
    (0..N)
        .flat_map(|i| (0..N).map(move |j| m[(i, j)]))
        .collect()
}

/// "… N origin angles … (largest change X rad; …" → N · X
fn snap_product(notes: &[Value]) -> (f64, f64) {
    for n in notes {
        let n = n.as_str().unwrap();
        if !n.contains("origin angles") {
            continue;
        }
        let after = |tag: &str| -> f64 {
            n.rsplit_once(tag)
                .unwrap()
                .1
                .split(' ')
                .next()
                .unwrap()
                .parse()
                .unwrap()
        };
        // the file name may contain ": ", so take the count right before " origin angles"
        let count: f64 = n
            .split(" origin angles")
            .next()
            .unwrap()
            .rsplit(' ')
            .next()
            .unwrap()
            .parse()
            .unwrap();
        return (count, after("largest change "));
    }
    (0.0, 0.0)
}

struct Bench {
    meta: Vec<Value>,
    states_dir: Option<PathBuf>,
    time: bool,
    /// `--batch`: the batched functions instead (src/batch.rs).
    batch: bool,
    results: Vec<Value>,
    list: String,
}

const OUTPUTS: [&str; 6] = ["M", "C", "nle", "G", "tau", "fd"];

impl RobotFn for Bench {
    fn run<const N: usize, D: DynamicsBatch<N>>(&mut self, index: usize, robot: D) {
        let m = self.meta[index].clone();
        let key = m["key"].as_str().unwrap();
        let names = robot.coordinate_names();
        let coords = m["coordinates"].as_array().unwrap();
        assert_eq!(coords.len(), N);
        for (c, n) in coords.iter().zip(names) {
            assert_eq!(c["name"].as_str().unwrap(), *n);
        }
        let (count, largest) = snap_product(m["notes"].as_array().unwrap());
        let tol = (10.0 * count * largest).max(1e-9);

        // states (seed per robot: SEED + its index in the list)
        let pi = std::f64::consts::PI;
        let mut rng = SplitMix64(SEED + index as u64);
        // `--batch`: twice the states, a multiple of eight
        let count = if self.batch { 2 * STATES } else { STATES };
        let st: Vec<State<N>> = (0..count)
            .map(|_| {
                let q = Vector::<N>::from_iterator(coords.iter().map(|c| {
                    let lo = c["lower"].as_f64().unwrap_or(-pi).max(-pi);
                    let hi = c["upper"].as_f64().unwrap_or(pi).min(pi);
                    rng.uniform(lo, hi)
                }));
                let qd = Vector::<N>::from_iterator((0..N).map(|_| rng.uniform(-2.0, 2.0)));
                let qdd = Vector::<N>::from_iterator((0..N).map(|_| rng.uniform(-2.0, 2.0)));
                let tau = robot.inverse_dynamics(&q, &qd, &qdd);
                State { q, qd, qdd, tau }
            })
            .collect();

        // self-consistency
        let mut self_worst = 0.0f64;
        for (k, s) in st.iter().enumerate() {
            let mm = robot.mass_matrix(&s.q);
            let c = robot.coriolis_matrix(&s.q, &s.qd);
            let g = robot.gravity(&s.q);
            let nle = robot.nonlinear_effects(&s.q, &s.qd);
            let e1 = rel((mm * s.qdd + c * s.qd + g).as_slice(), s.tau.as_slice());
            let e2 = rel((c * s.qd + g).as_slice(), nle.as_slice());
            let fd = robot
                .forward_dynamics(&s.q, &s.qd, &s.tau)
                .expect("forward dynamics");
            let e3 = rel(fd.as_slice(), s.qdd.as_slice());
            assert!(
                e1 <= 1e-10 && e2 <= 1e-10 && e3 <= 1e-8,
                "{key} state {k}: {e1:e} {e2:e} {e3:e}"
            );
            self_worst = self_worst.max(e1).max(e2).max(e3);
        }

        // against the Pinocchio fixture, when the coordinates are the fixture's
        let mut fixture_check = Value::Null;
        let fx_path = m["fixture"].as_str().unwrap();
        if let Ok(text) = std::fs::read_to_string(fx_path) {
            let fx: Value = serde_json::from_str(&text).unwrap();
            let fnames: Vec<&str> = fx["joint_names"]
                .as_array()
                .unwrap()
                .iter()
                .map(|v| v.as_str().unwrap())
                .collect();
            let perm: Option<Vec<usize>> = names
                .iter()
                .map(|n| fnames.iter().position(|f| f == n))
                .collect();
            match perm {
                Some(perm) if fnames.len() == N => {
                    let v = |x: &Value| -> Vec<f64> {
                        let a: Vec<f64> = x
                            .as_array()
                            .unwrap()
                            .iter()
                            .map(|e| e.as_f64().unwrap())
                            .collect();
                        perm.iter().map(|&p| a[p]).collect()
                    };
                    let mtx = |x: &Value| -> Vec<f64> {
                        let rows = x.as_array().unwrap();
                        perm.iter()
                            .flat_map(|&i| perm.iter().map(move |&j| (i, j)))
                            .map(|(i, j)| rows[i][j].as_f64().unwrap())
                            .collect()
                    };
                    let mut worst = [0.0f64; 5];
                    let states = fx["states"].as_array().unwrap();
                    for s in states {
                        let q = Vector::<N>::from_vec(v(&s["q_angle"]));
                        let qd = Vector::<N>::from_vec(v(&s["qd"]));
                        let qdd = Vector::<N>::from_vec(v(&s["qdd"]));
                        let e = [
                            rel(&row_major(&robot.mass_matrix(&q)), &mtx(&s["M"])),
                            rel(&row_major(&robot.coriolis_matrix(&q, &qd)), &mtx(&s["C"])),
                            rel(robot.gravity(&q).as_slice(), &v(&s["G"])),
                            rel(
                                robot.inverse_dynamics(&q, &qd, &qdd).as_slice(),
                                &v(&s["tau"]),
                            ),
                            rel(robot.nonlinear_effects(&q, &qd).as_slice(), &v(&s["nle"])),
                        ];
                        for i in 0..5 {
                            worst[i] = worst[i].max(e[i]);
                        }
                    }
                    let ok = worst.iter().all(|&w| w <= tol);
                    eprintln!(
                        "  {key}: fixture ({} states) worst M {:.1e} C {:.1e} G {:.1e} tau {:.1e} nle {:.1e}, bound {tol:.1e}: {}",
                        states.len(), worst[0], worst[1], worst[2], worst[3], worst[4],
                        if ok { "ok" } else { "EXCEEDED" }
                    );
                    assert!(ok, "{key}: generated code disagrees with the Pinocchio fixture beyond the snapping bound");
                    fixture_check = json!({"states": states.len(), "bound": tol,
                        "M": worst[0], "C": worst[1], "G": worst[2], "tau": worst[3], "nle": worst[4]});
                }
                _ => {
                    eprintln!("  {key}: coordinates differ from the fixture's ({} there): checked against Pinocchio by run.sh --corpus instead", fnames.len());
                    fixture_check = json!("coordinates differ (locked joints): checked by bench/pinocchio/run.sh --corpus at the benchmark states");
                }
            }
        }

        if self.batch {
            let samples: Vec<batch::Sample<N>> = st
                .iter()
                .map(|s| batch::Sample {
                    q: s.q,
                    qd: s.qd,
                    qdd: s.qdd,
                    tau: s.tau,
                })
                .collect();
            self.results.push(batch::run(key, &robot, &samples));
            return;
        }

        // states and generated values for the Pinocchio harness
        if let Some(dir) = &self.states_dir {
            let fmt = |xs: &[f64]| {
                xs.iter()
                    .map(|x| format!("{x:?}"))
                    .collect::<Vec<_>>()
                    .join(" ")
            };
            let mut t = String::new();
            writeln!(t, "{N} {STATES} {tol:e}").unwrap();
            writeln!(t, "{}", names.join(" ")).unwrap();
            let locked = m["locked"].as_array().unwrap();
            write!(t, "{}", locked.len()).unwrap();
            for l in locked {
                write!(
                    t,
                    " {} {:?}",
                    l[0].as_str().unwrap(),
                    l[1].as_f64().unwrap()
                )
                .unwrap();
            }
            writeln!(t).unwrap();
            for s in &st {
                for v in [&s.q, &s.qd, &s.qdd] {
                    writeln!(t, "{}", fmt(v.as_slice())).unwrap();
                }
                writeln!(t, "{}", fmt(&row_major(&robot.mass_matrix(&s.q)))).unwrap();
                writeln!(
                    t,
                    "{}",
                    fmt(&row_major(&robot.coriolis_matrix(&s.q, &s.qd)))
                )
                .unwrap();
                writeln!(t, "{}", fmt(robot.gravity(&s.q).as_slice())).unwrap();
                writeln!(t, "{}", fmt(s.tau.as_slice())).unwrap();
                writeln!(
                    t,
                    "{}",
                    fmt(robot.nonlinear_effects(&s.q, &s.qd).as_slice())
                )
                .unwrap();
            }
            std::fs::write(dir.join(format!("{key}.txt")), t).unwrap();
            writeln!(self.list, "{key} {}", m["urdf"].as_str().unwrap()).unwrap();
        }
        if !self.time {
            return;
        }

        let robot = black_box(robot);
        let s = |i: usize| black_box(&st[i]);
        let t = |f: &mut dyn FnMut(usize)| timer::time(STATES, f);
        let times = [
            t(&mut |i| {
                black_box(robot.mass_matrix(&s(i).q));
            }),
            t(&mut |i| {
                black_box(robot.coriolis_matrix(&s(i).q, &s(i).qd));
            }),
            t(&mut |i| {
                black_box(robot.nonlinear_effects(&s(i).q, &s(i).qd));
            }),
            t(&mut |i| {
                black_box(robot.gravity(&s(i).q));
            }),
            t(&mut |i| {
                black_box(robot.inverse_dynamics(&s(i).q, &s(i).qd, &s(i).qdd));
            }),
            t(&mut |i| {
                let _ = black_box(robot.forward_dynamics(&s(i).q, &s(i).qd, &s(i).tau));
            }),
        ];
        let mut ns = serde_json::Map::new();
        let mut wall = serde_json::Map::new();
        for (k, (cpu, w)) in OUTPUTS.iter().zip(times) {
            ns.insert(format!("{k}_ns"), json!((cpu * 10.0).round() / 10.0));
            wall.insert(format!("{k}_ns"), json!((w * 10.0).round() / 10.0));
        }
        eprintln!(
            "  {key} (N {N}): {}",
            OUTPUTS
                .iter()
                .zip(times)
                .map(|(k, (c, _))| format!("{k} {c:.0}"))
                .collect::<Vec<_>>()
                .join(", ")
        );
        self.results.push(json!({
            "key": key, "corpus_name": m["corpus_name"], "dof": N,
            "locked": m["locked"], "notes": m["notes"], "ops": m["ops"],
            "median_cpu": ns, "min_wall": wall,
            "self_consistency": self_worst, "fixture_check": fixture_check,
        }));
    }
}

fn main() {
    let mut args = std::env::args().skip(1);
    let mut json_out: Option<PathBuf> = None;
    let mut states_dir = None;
    let mut time = true;
    let mut batch = false;
    while let Some(a) = args.next() {
        match a.as_str() {
            "--json" => json_out = Some(args.next().expect("--json PATH").into()),
            "--states" => states_dir = Some(PathBuf::from(args.next().expect("--states DIR"))),
            "--states-only" => time = false,
            "--batch" => batch = true,
            _ => panic!(
                "usage: elgen-corpus-bench [--json PATH] [--states DIR] [--states-only] | --batch [--json PATH]"
            ),
        }
    }
    if let Some(d) = &states_dir {
        std::fs::create_dir_all(d).unwrap();
    }
    let meta: Value = serde_json::from_str(META).unwrap();
    let mut b = Bench {
        meta: meta["robots"].as_array().unwrap().clone(),
        states_dir,
        time,
        batch,
        results: Vec::new(),
        list: String::new(),
    };
    let rustflags = env!("CORPUS_BENCH_RUSTFLAGS");
    eprintln!(
        "corpus-bench: {} robots, RUSTFLAGS \"{rustflags}\" (avx2 {}, fma {})",
        b.meta.len(),
        cfg!(target_feature = "avx2"),
        cfg!(target_feature = "fma")
    );
    if batch {
        println!(
            "| robot | output | single ns/state | f64 × 4 ns/state | single / f64 × 4 \
             | f32 × 8 ns/state | single / f32 × 8 | f32 error / bound |"
        );
        println!("|---|---|---:|---:|---:|---:|---:|---:|");
    }
    models::for_each_robot(&mut b);
    if let Some(d) = &b.states_dir {
        std::fs::write(d.join("list.txt"), &b.list).unwrap();
    }
    if let Some(path) = json_out {
        let cpu = std::fs::read_to_string("/proc/cpuinfo")
            .ok()
            .and_then(|t| {
                t.lines()
                    .find(|l| l.starts_with("model name"))
                    .map(|l| l.split(':').nth(1).unwrap().trim().to_string())
            })
            .unwrap_or_default();
        let doc = json!({
            "rustflags": rustflags,
            "rustc": env!("CORPUS_BENCH_RUSTC"),
            "target_features": {"avx2": cfg!(target_feature = "avx2"), "fma": cfg!(target_feature = "fma")},
            "profile": "release",
            "cpu": cpu,
            "protocol": if batch {
                "40 seeded states (ten groups of four, five of eight), batches of ~2 ms, 31 batches, median thread CPU ns per state; each (single, f64 × 4, f32 × 8) triple five times in alternation, the median of each"
            } else {
                "20 seeded states, batches of ~2 ms, 31 batches, median thread CPU ns per call (min wall-clock ns per call in min_wall)"
            },
            "unix_time": std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).unwrap().as_secs(),
            "selection": "build.rs: 6 or 7 moving joints (mimic independent), or an arm whose prismatic finger/gripper joints, locked at mid-limit, leave 6 or 7",
            "rejected_moving_joints": meta["rejected_moving_joints"],
            "robots": b.results,
        });
        std::fs::write(&path, serde_json::to_string_pretty(&doc).unwrap() + "\n").unwrap();
        eprintln!("written to {}", path.display());
    }
}
