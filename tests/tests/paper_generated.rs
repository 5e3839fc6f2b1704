//! The paper's section 4 on the model *generated* from `robots/two_link.urdf` (plant:
//! masses 0.5/1.5; nominal model: 0.4/1.2 — the same generated code with other field
//! values). The bounds are those of `runtime/tests/paper_claims.rs`, which runs the same
//! scenarios on the hand-written oracle; see there for why each bound is what it is.
//! The barriers are still the hand-written ones of the runtime (barrier generation is a
//! later issue).

use elgen_robots::TwoLink;
use elgen_runtime::metrics::*;
use elgen_runtime::reference::two_link::{PrintedWall, TipWall};
use elgen_runtime::scenarios::*;

fn models() -> (TwoLink, TwoLink) {
    (
        TwoLink {
            link1_mass: 0.5,
            link2_mass: 1.5,
        },
        TwoLink {
            link1_mass: 0.4,
            link2_mass: 1.2,
        },
    )
}

#[test]
fn tracking_with_the_generated_model() {
    let (plant, nominal) = models();
    let log = tracking(
        &plant,
        &nominal,
        ControllerKind::Nftsm,
        &RunOptions::default(),
    )
    .unwrap();
    assert!(!has_non_finite(&log));
    let reach = surface_reaching_time(&log, 0.05).expect("surfaces reach");
    let settle = tracking_settle_time(&log, 0.01).expect("error settles");
    let err = max_abs_error(&log, 5.0, 10.0);
    eprintln!(
        "generated model, NFTSM: reach {reach:.4} s, settle {settle:.4} s, max |ε1| {err:.3e}"
    );
    assert!(
        reach < 0.5 && settle < 2.5 && err < 1e-3,
        "{reach} {settle} {err}"
    );
}

#[test]
fn joint_box_with_the_generated_model() {
    let (plant, nominal) = models();
    let paper = joint_box(&plant, &nominal, FilterMode::Paper, &RunOptions::default()).unwrap();
    let robust = joint_box(&plant, &nominal, FilterMode::Robust, &RunOptions::default()).unwrap();
    let (hp, hr) = (min_h(&paper, 0), min_h(&robust, 0));
    eprintln!("generated model, joint box: paper filter min h {hp:.3e}, robust {hr:.3e}");
    assert!(hp >= -2e-3, "paper filter min h {hp}");
    assert!(hr >= -1e-6, "robust filter min h {hr}");
}

#[test]
fn wall_with_the_generated_model() {
    let (plant, nominal) = models();
    let opts = RunOptions::default();
    let filtered = wall(
        &plant,
        &nominal,
        PrintedWall::paper(),
        TipWall::paper(),
        FilterMode::Paper,
        &opts,
    )
    .unwrap();
    let alone = wall(
        &plant,
        &nominal,
        PrintedWall::paper(),
        TipWall::paper(),
        FilterMode::Off,
        &opts,
    )
    .unwrap();
    let (hf, ha) = (min_h(&filtered, 0), min_h(&alone, 0));
    let settle = tracking_settle_time(&filtered, 0.01).expect("reaches the target");
    eprintln!("generated model, wall: filtered min h {hf:.3e} (settle {settle:.3} s), NFTSM alone {ha:.3}");
    assert!(
        hf >= -1e-6 && settle < 3.5 && ha < -0.1,
        "{hf} {settle} {ha}"
    );
}
