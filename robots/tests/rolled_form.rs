//! The rolled form (constant tables and `elgen_runtime::tree`, build.rs:
//! `Config::form(Form::Rolled)`) against the straight-line code of the same robots,
//! compiled: every function of `Dynamics` at random states, to 1e-10 relative to the
//! quantity's size — the two-link arm with symbolic masses and armature (also with its
//! parameters changed), UR5, the Panda with its finger mimic coupled and Panda7 with the
//! fingers locked — and the public items (`DOF`, `COORDINATES`, `FRAMES`, `PARAMETERS`).

use elgen_robots::rolled::{Panda7Rolled, PandaRolled, TwoLinkRolled, Ur5Rolled};
use elgen_robots::{Panda, Panda7, TwoLink, Ur5};
use elgen_runtime::Dynamics;

mod common;
use common::Rng;

const TOL: f64 = 1e-10;

fn close(what: &str, a: &[f64], b: &[f64]) {
    assert_eq!(a.len(), b.len(), "{what}: sizes");
    let scale = b.iter().fold(1e-9f64, |m, x| m.max(x.abs()));
    let err = a
        .iter()
        .zip(b)
        .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
    assert!(
        err <= TOL * scale,
        "{what}: rolled and unrolled differ by {err:e} (scale {scale:e})\nrolled {a:?}\nunrolled {b:?}"
    );
}

fn compare<const N: usize>(name: &str, rolled: &impl Dynamics<N>, unrolled: &impl Dynamics<N>) {
    let mut rng = Rng(0x5eed ^ N as u64);
    assert_eq!(rolled.coordinate_names(), unrolled.coordinate_names());
    assert_eq!(rolled.frame_names(), unrolled.frame_names());
    for _ in 0..20 {
        let (q, qd, qdd) = (
            rng.vector::<N>(3.0),
            rng.vector::<N>(2.0),
            rng.vector::<N>(2.0),
        );
        let tau = rng.vector::<N>(10.0);
        let at = |f: &str| format!("{name} {f} at q = {:?}", q.as_slice());
        close(
            &at("M"),
            rolled.mass_matrix(&q).as_slice(),
            unrolled.mass_matrix(&q).as_slice(),
        );
        close(
            &at("C"),
            rolled.coriolis_matrix(&q, &qd).as_slice(),
            unrolled.coriolis_matrix(&q, &qd).as_slice(),
        );
        close(
            &at("C q̇"),
            rolled.coriolis_times_qd(&q, &qd).as_slice(),
            unrolled.coriolis_times_qd(&q, &qd).as_slice(),
        );
        close(
            &at("G"),
            rolled.gravity(&q).as_slice(),
            unrolled.gravity(&q).as_slice(),
        );
        close(
            &at("τ"),
            rolled.inverse_dynamics(&q, &qd, &qdd).as_slice(),
            unrolled.inverse_dynamics(&q, &qd, &qdd).as_slice(),
        );
        close(
            &at("C q̇ + G"),
            rolled.nonlinear_effects(&q, &qd).as_slice(),
            unrolled.nonlinear_effects(&q, &qd).as_slice(),
        );
        let (tr, tu) = (rolled.terms(&q, &qd), unrolled.terms(&q, &qd));
        close(
            &at("terms M"),
            tr.mass_matrix.as_slice(),
            tu.mass_matrix.as_slice(),
        );
        close(
            &at("terms C q̇"),
            tr.coriolis_times_qd.as_slice(),
            tu.coriolis_times_qd.as_slice(),
        );
        close(&at("terms G"), tr.gravity.as_slice(), tu.gravity.as_slice());
        match (
            rolled.forward_dynamics(&q, &qd, &tau),
            unrolled.forward_dynamics(&q, &qd, &tau),
        ) {
            // q̈ through M⁻¹: its conditioning scales the rounding
            (Ok(a), Ok(b)) => {
                let back = unrolled.inverse_dynamics(&q, &qd, &a);
                close(
                    &at("τ(q̈ of the rolled forward dynamics)"),
                    back.as_slice(),
                    tau.as_slice(),
                );
                let _ = b;
            }
            (a, b) => assert_eq!(a.is_ok(), b.is_ok(), "{}", at("forward dynamics")),
        }
        close(
            &at("T"),
            &[rolled.kinetic_energy(&q, &qd)],
            &[unrolled.kinetic_energy(&q, &qd)],
        );
        close(
            &at("V"),
            &[rolled.potential_energy(&q)],
            &[unrolled.potential_energy(&q)],
        );
        for f in 0..rolled.frame_names().len() + 1 {
            match (rolled.frame_pose(f, &q), unrolled.frame_pose(f, &q)) {
                (Some(a), Some(b)) => {
                    let (ma, mb) = (a.to_homogeneous(), b.to_homogeneous());
                    close(&at(&format!("frame {f}")), ma.as_slice(), mb.as_slice());
                }
                (a, b) => assert_eq!(a.is_some(), b.is_some(), "{}", at("frame")),
            }
        }
    }
}

#[test]
fn public_items_are_those_of_the_unrolled_form() {
    assert_eq!(TwoLinkRolled::DOF, TwoLink::DOF);
    assert_eq!(TwoLinkRolled::COORDINATES, TwoLink::COORDINATES);
    assert_eq!(TwoLinkRolled::FRAMES, TwoLink::FRAMES);
    assert_eq!(TwoLinkRolled::PARAMETERS, TwoLink::PARAMETERS);
    assert_eq!(Ur5Rolled::FRAMES, Ur5::FRAMES);
    assert_eq!(PandaRolled::COORDINATES, Panda::COORDINATES);
    assert_eq!(Panda7Rolled::COORDINATES, Panda7::COORDINATES);
    assert_eq!(Panda7Rolled::PARAMETERS, Panda7::PARAMETERS);
}

#[test]
fn two_link_with_parameters() {
    compare::<2>("two_link", &TwoLinkRolled::default(), &TwoLink::default());
    let (mut r, mut u) = (TwoLinkRolled::default(), TwoLink::default());
    r.scale_parameters(1.7);
    u.scale_parameters(1.7);
    r.link1_mass = 0.3;
    u.link1_mass = 0.3;
    compare::<2>("two_link, parameters changed", &r, &u);
}

#[test]
fn ur5() {
    compare::<6>("ur5", &Ur5Rolled::default(), &Ur5::default());
}

#[test]
fn panda_mimic_coupled() {
    compare::<8>("panda", &PandaRolled::default(), &Panda::default());
}

#[test]
fn panda7_fingers_locked() {
    compare::<7>("panda7", &Panda7Rolled::default(), &Panda7::default());
}
