//! External cross-check of URDF conventions (rpy order, inertia frames, axes, lumping of
//! fixed joints): our numeric reference against Pinocchio 4.1.0 on the UR5 and the Panda
//! (mimic treated as independent, as Pinocchio does), 20 states each, from
//! `tests/fixtures/pinocchio/` (see the README there).
//!
//! The fixtures store values printed to full double precision, so agreement is limited
//! only by the two implementations' rounding: 1e-10 relative to the largest entry.

mod common;

use common::max_abs;
use elgen::derive::numeric::Numeric;
use elgen::model::options::{MimicMode, ModelOptions};
use serde_json::Value;

fn check(robot: &str, urdf: &str, opts: ModelOptions) {
    let path = std::path::Path::new(elgen_robots::ROBOTS_DIR).join(urdf);
    let model = elgen::model::urdf::load(&path, &opts).expect("load");
    let fixture = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join(format!("fixtures/pinocchio/{robot}.json"));
    let data: Value = serde_json::from_str(&std::fs::read_to_string(fixture).unwrap()).unwrap();
    let names: Vec<&str> = data["joint_names"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_str().unwrap())
        .collect();
    let ours: Vec<&str> = model.coordinates.iter().map(|c| c.name.as_str()).collect();
    assert_eq!(ours, names, "{robot}: coordinate order");
    let vec = |v: &Value| -> Vec<f64> {
        v.as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect()
    };
    let mat = |v: &Value| -> Vec<f64> { v.as_array().unwrap().iter().flat_map(vec).collect() };
    let num = Numeric::new(&model);
    let states = data["states"].as_array().unwrap();
    assert_eq!(states.len(), 20);
    for (k, s) in states.iter().enumerate() {
        let (q, qd, qdd) = (vec(&s["q_angle"]), vec(&s["qd"]), vec(&s["qdd"]));
        let close = |what: &str, ours: &[f64], theirs: &[f64]| {
            let scale = max_abs(theirs.iter().copied()).max(1e-3);
            let err = max_abs(ours.iter().zip(theirs).map(|(a, b)| a - b));
            assert!(
                err <= 1e-10 * scale,
                "{robot} state {k}: {what} differs by {err} (scale {scale})"
            );
        };
        close("M", num.mass_matrix(&q).entries(), &mat(&s["M"]));
        close("C", num.coriolis_matrix(&q, &qd).entries(), &mat(&s["C"]));
        close("G", &num.gravity(&q), &vec(&s["G"]));
        close("tau", &num.inverse_dynamics(&q, &qd, &qdd), &vec(&s["tau"]));
        close(
            "nle",
            &num.inverse_dynamics(&q, &qd, &vec![0.0; q.len()]),
            &vec(&s["nle"]),
        );
        close(
            "T",
            &[num.kinetic_energy(&q, &qd)],
            &[s["kinetic_energy"].as_f64().unwrap()],
        );
        close(
            "V",
            &[num.potential_energy(&q)],
            &[s["potential_energy"].as_f64().unwrap()],
        );
    }
}

#[test]
fn ur5_matches_pinocchio() {
    check("ur5", "ur5_robot.urdf", ModelOptions::default());
}

#[test]
fn panda_with_independent_fingers_matches_pinocchio() {
    check(
        "panda",
        "panda.urdf",
        ModelOptions::default().with_mimic(MimicMode::Independent),
    );
}
