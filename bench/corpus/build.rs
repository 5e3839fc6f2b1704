//! Generates every 6–7-joint arm of the corpus (tests/fixtures/corpus/) with elgen's
//! default options (angle snapping on), and writes `corpus_models.rs` (the modules and one
//! call per robot) and `corpus_meta.json` (per robot: URDF, coordinates and limits, locked
//! joints, elgen's notes and operation counts) into OUT_DIR.
//!
//! Selection rule, applied to every robot of the manifest that has a corpus URDF:
//! count the moving joints (revolute, continuous, prismatic; mimic joints as independent
//! joints, as Pinocchio counts them). A robot is selected
//!   (a) as is, when it has 6 or 7 moving joints;
//!   (b) with its gripper locked, when its gripper joints — moving prismatic joints whose
//!       name contains "finger" or "gripper" — are not all of them and locking them leaves
//!       6 or 7. The gripper joints are locked at the middle of their limits (the Panda:
//!       0.02 m, as robots/build.rs locks it); a mimic joint follows its leader (elgen's
//!       default mimic mode), so only leaders are passed to `with_locked`.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use elgen::model::options::ModelOptions;
use serde_json::{json, Value};

#[derive(Clone)]
struct Joint {
    name: String,
    kind: String,
    mimic: Option<(String, f64, f64)>,
    lower: Option<f64>,
    upper: Option<f64>,
}

fn joints(urdf: &Path) -> Vec<Joint> {
    let text = std::fs::read_to_string(urdf).unwrap();
    let doc = roxmltree::Document::parse(&text).unwrap();
    let root = doc.root_element();
    root.children()
        .filter(|n| n.has_tag_name("joint"))
        .map(|n| {
            let child = |tag: &str| n.children().find(|c| c.has_tag_name(tag));
            let num = |c: Option<roxmltree::Node>, a: &str| {
                c.and_then(|c| c.attribute(a))
                    .map(|v| v.trim().parse::<f64>().unwrap())
            };
            let lim = child("limit");
            let mimic = child("mimic").map(|m| {
                (
                    m.attribute("joint").unwrap().to_string(),
                    num(Some(m), "multiplier").unwrap_or(1.0),
                    num(Some(m), "offset").unwrap_or(0.0),
                )
            });
            Joint {
                name: n.attribute("name").unwrap().to_string(),
                kind: n.attribute("type").unwrap().to_string(),
                mimic,
                lower: num(lim, "lower"),
                upper: num(lim, "upper"),
            }
        })
        .collect()
}

fn camel(name: &str) -> String {
    name.split('_')
        .map(|p| {
            let mut c = p.chars();
            c.next()
                .map(|f| f.to_ascii_uppercase().to_string() + c.as_str())
                .unwrap_or_default()
        })
        .collect()
}

fn main() {
    let here = PathBuf::from(std::env::var("CARGO_MANIFEST_DIR").unwrap());
    let root = here.join("../..").canonicalize().unwrap();
    let corpus = root.join("tests/fixtures/corpus");
    let out = PathBuf::from(std::env::var("OUT_DIR").unwrap());
    println!("cargo:rerun-if-changed=build.rs");
    println!(
        "cargo:rerun-if-changed={}",
        corpus.join("manifest.json").display()
    );
    let rustflags = std::env::var("CARGO_ENCODED_RUSTFLAGS")
        .unwrap_or_default()
        .replace('\x1f', " ");
    println!("cargo:rustc-env=CORPUS_BENCH_RUSTFLAGS={rustflags}");
    let rustc = std::env::var("RUSTC").unwrap_or_else(|_| "rustc".into());
    let rustc_version = std::process::Command::new(rustc)
        .arg("-V")
        .output()
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_default();
    println!("cargo:rustc-env=CORPUS_BENCH_RUSTC={rustc_version}");
    println!("cargo:rerun-if-env-changed=CARGO_ENCODED_RUSTFLAGS");
    // CORPUS_BATCH=1 also generates both batched kinds (`elgen-corpus-bench --batch`)
    println!("cargo:rerun-if-env-changed=CORPUS_BATCH");
    let batch = std::env::var("CORPUS_BATCH").is_ok_and(|v| v == "1");
    // CORPUS_ONLY=ur5,xarm7 restricts the set (for quick iterations; run.sh never sets it)
    println!("cargo:rerun-if-env-changed=CORPUS_ONLY");
    let only: Option<Vec<String>> = std::env::var("CORPUS_ONLY")
        .ok()
        .filter(|s| !s.is_empty())
        .map(|s| s.split(',').map(str::to_string).collect());

    let manifest: Value =
        serde_json::from_str(&std::fs::read_to_string(corpus.join("manifest.json")).unwrap())
            .unwrap();
    let mut selected = Vec::new();
    let mut rejected = BTreeMap::new();
    for r in manifest["robots"].as_array().unwrap() {
        let name = r["name"].as_str().unwrap().to_string();
        let Some(rel) = r["corpus_urdf"].as_str() else {
            continue;
        };
        let urdf = root.join(rel);
        let js = joints(&urdf);
        let moving: Vec<&Joint> = js
            .iter()
            .filter(|j| matches!(j.kind.as_str(), "revolute" | "continuous" | "prismatic"))
            .collect();
        let gripper: Vec<&Joint> = moving
            .iter()
            .copied()
            .filter(|j| {
                j.kind == "prismatic" && (j.name.contains("finger") || j.name.contains("gripper"))
            })
            .collect();
        let n = moving.len();
        let (key, lock) = if n == 6 || n == 7 {
            (name.clone(), vec![])
        } else if !gripper.is_empty() && gripper.len() < n && matches!(n - gripper.len(), 6 | 7) {
            (
                format!("{name}_fingers_locked"),
                gripper.into_iter().cloned().collect(),
            )
        } else {
            rejected.insert(name.clone(), n);
            continue;
        };
        if let Some(o) = &only {
            if !o.contains(&key) && !o.contains(&name) {
                continue;
            }
        }
        selected.push((name, key, urdf, lock));
    }

    let mut modules = String::new();
    let mut calls = String::new();
    let mut meta = Vec::new();
    for (name, key, urdf, lock) in &selected {
        let mut opts = ModelOptions::default();
        // values: mid-limit for the leaders; followers from their mimic relation
        let mut pin_lock = Vec::new();
        let mid = |j: &Joint| 0.5 * (j.lower.unwrap_or(0.0) + j.upper.unwrap_or(0.0));
        for j in lock.iter().filter(|j| j.mimic.is_none()) {
            opts = opts.with_locked(j.name.clone(), mid(j));
            pin_lock.push((j.name.clone(), mid(j)));
        }
        for j in lock.iter() {
            if let Some((leader, m, o)) = &j.mimic {
                let lj = lock
                    .iter()
                    .find(|l| &l.name == leader)
                    .expect("a locked mimic's leader is a gripper joint");
                pin_lock.push((j.name.clone(), m * mid(lj) + o));
            }
        }
        let ty = camel(key);
        let t0 = std::time::Instant::now();
        let generated = elgen::Config::new()
            .model_as(urdf, &ty)
            .options(opts)
            .batch(batch)
            .batch_f32(batch)
            .generate()
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        let secs = t0.elapsed().as_secs_f64();
        let g = &generated[0];
        let n = g.model.coordinates.len();
        let module = format!("m_{key}");
        writeln!(
            modules,
            "#[allow(dead_code)]\npub mod {module} {{ include!(concat!(env!(\"OUT_DIR\"), \"/{}\")); }}",
            g.file_name
        )
        .unwrap();
        writeln!(
            calls,
            "    f.run::<{n}, _>({}, {module}::{ty}::default());",
            meta.len()
        )
        .unwrap();
        // per output: add + mul + div (elgen's figure of merit, `OpCount::total`), and the parts
        let ops: BTreeMap<String, Value> = g
            .op_counts
            .iter()
            .map(|(o, c)| {
                let v = json!({"total": c.total(), "add": c.add, "mul": c.mul, "div": c.div,
                    "neg": c.neg, "trig": c.trig, "sqrt": c.sqrt, "other": c.other});
                (format!("{o:?}"), v)
            })
            .collect();
        meta.push(json!({
            "key": key,
            "corpus_name": name,
            "urdf": urdf,
            "type": ty,
            "dof": n,
            "coordinates": g.model.coordinates.iter().map(|c| json!({
                "name": c.name, "lower": c.limits.lower, "upper": c.limits.upper})).collect::<Vec<_>>(),
            "locked": pin_lock,
            // paths relative to the repository, so the committed results name no checkout
            "notes": g.model.notes.iter().map(|n| n.replace(&format!("{}/", root.display()), "")).collect::<Vec<_>>(),
            "warnings": g.warnings,
            "ops": ops,
            "generate_seconds": secs,
            "fixture": corpus.join(format!("ref/{name}.json")),
        }));
    }
    let code = format!(
        "{modules}\n/// Runs `f` on every selected robot, in `corpus_meta.json`'s order.\n\
         pub fn for_each_robot<F: RobotFn>(f: &mut F) {{\n{calls}}}\n"
    );
    std::fs::write(out.join("corpus_models.rs"), code).unwrap();
    let doc = json!({"robots": meta, "rejected_moving_joints": rejected});
    std::fs::write(
        out.join("corpus_meta.json"),
        serde_json::to_string_pretty(&doc).unwrap(),
    )
    .unwrap();
}
