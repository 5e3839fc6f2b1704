//! Barriers generated from `robots/two_link.elgen.toml` against the runtime's hand-written
//! ones (independent code), and the paper's wall scenario filtered by the generated
//! barriers.

mod common;

use common::Rng;
use elgen_robots::{JointBoxBarrier, PrintedWallBarrier, TwoLink, WallBarrier};
use elgen_runtime::reference::two_link::{PrintedWall, TipWall};
use elgen_runtime::scenarios::*;
use elgen_runtime::{metrics::*, Barrier, BarrierTerms, RelativeDegree, Vector};

fn position_terms(t: BarrierTerms<2>) -> (f64, Vector<2>, f64) {
    match t {
        BarrierTerms::Position {
            h,
            gradient,
            curvature,
        } => (h, gradient, curvature),
        BarrierTerms::Velocity { .. } => panic!("position barrier expected"),
    }
}

/// Same formulas evaluated by different code: rounding only.
fn assert_same(label: &str, ours: impl Barrier<2>, theirs: impl Barrier<2>) {
    assert_eq!(ours.relative_degree(), RelativeDegree::Two, "{label}");
    let mut rng = Rng::new(31);
    for _ in 0..200 {
        let q = Vector::<2>::from_iterator(rng.vec(2, -3.5, 3.5));
        let qd = Vector::<2>::from_iterator(rng.vec(2, -3.0, 3.0));
        let (h, g, c) = position_terms(ours.terms(&q, &qd));
        let (h2, g2, c2) = position_terms(theirs.terms(&q, &qd));
        let tol = 1e-12 * (1.0 + h2.abs() + g2.norm() + c2.abs());
        assert!(
            (h - h2).abs() <= tol && (g - g2).norm() <= tol && (c - c2).abs() <= tol,
            "{label} at {q:?}, {qd:?}"
        );
    }
}

#[test]
fn generated_barriers_equal_the_hand_written_ones() {
    let model = TwoLink::default();
    assert_same(
        "printed wall",
        PrintedWallBarrier::new(model),
        PrintedWall::paper(),
    );
    assert_same("tip wall", WallBarrier::new(model), TipWall::paper());
    assert_same("joint box", JointBoxBarrier::new(model), paper_joint_box());
}

#[test]
fn paper_wall_scenario_with_generated_barriers() {
    let plant = TwoLink {
        link1_mass: 0.5,
        link2_mass: 1.5,
    };
    let nominal = TwoLink {
        link1_mass: 0.4,
        link2_mass: 1.2,
    };
    let opts = RunOptions::default();
    let printed = PrintedWallBarrier::new(nominal);
    let tip = WallBarrier::new(nominal);
    // printed barrier enforced, tip height monitored: the paper's claim holds for the
    // printed h, but the real tip crosses the wall (issue 5 item 4)
    let log = wall(&plant, &nominal, printed, tip, FilterMode::Paper, &opts).unwrap();
    let (h_printed, h_tip) = (min_h(&log, 0), min_h(&log, 1));
    // the FK barrier enforced: the tip stays below the wall
    let log_fk = wall(&plant, &nominal, tip, printed, FilterMode::Robust, &opts).unwrap();
    let h_fk = min_h(&log_fk, 0);
    eprintln!("printed filter: min printed h {h_printed:.3e}, min tip clearance {h_tip:.3}; FK robust filter: min tip clearance {h_fk:.3e}");
    assert!(h_printed >= -1e-6, "printed h {h_printed}");
    assert!(
        h_tip < -0.1,
        "with the printed barrier the tip crosses the wall: {h_tip}"
    );
    assert!(
        h_fk >= -1e-6,
        "FK barrier with the robust filter keeps the tip below: {h_fk}"
    );
}
