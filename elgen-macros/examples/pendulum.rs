//! A simple pendulum as a struct: `#[derive(EulerLagrange)]` with one point mass.
//!
//! Prints M, G at a state, then lets the pendulum swing freely for 5 s (RK4, 1 ms) and
//! reports the drift of its total energy T + V (fourth-order small).
//!
//! `cargo run -p elgen-macros --example pendulum`
use elgen_macros::EulerLagrange;
use elgen_runtime::{Dynamics, Vector};

/// A point mass `m` on a massless rod of length `l`, swinging in the x-z plane;
/// `theta = 0` hangs straight down.
#[derive(EulerLagrange, Debug, Clone, Copy, PartialEq)]
#[elgen(
    coordinate(name = "theta", lower = -3.2, upper = 3.2, effort = 20.0),
    body(name = "bob", mass = "m", position = ["l*sin(theta)", "0", "-l*cos(theta)"]),
    barrier(name = "swing", h = "(pi/3)^2 - theta^2"),
)]
pub struct Pendulum {
    /// bob mass [kg]
    #[elgen(default = 1.0)]
    pub m: f64,
    /// rod length [m]
    #[elgen(default = 0.5)]
    pub l: f64,
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let p = Pendulum::default();
    let q = Vector::<1>::new(0.3);
    println!(
        "Pendulum: coordinates {:?}, parameters {:?}",
        Pendulum::COORDINATES,
        Pendulum::PARAMETERS
    );
    println!(
        "M(0.3) = {:.6} (m l² = {:.6})",
        p.mass_matrix(&q)[(0, 0)],
        p.m * p.l * p.l
    );
    println!(
        "G(0.3) = {:.6} (m g l sin q = {:.6})",
        p.gravity(&q)[0],
        p.m * 9.81 * p.l * 0.3f64.sin()
    );

    // free swing: RK4 on q̈ = M⁻¹(−C q̇ − G)
    let (mut q, mut qd) = (Vector::<1>::new(1.0), Vector::<1>::zeros());
    let energy = |q: &Vector<1>, qd: &Vector<1>| p.kinetic_energy(q, qd) + p.potential_energy(q);
    let e0 = energy(&q, &qd);
    let dt = 1e-3;
    let f = |q: &Vector<1>, qd: &Vector<1>| p.forward_dynamics(q, qd, &Vector::zeros());
    for _ in 0..5000 {
        let k1 = (qd, f(&q, &qd)?);
        let k2 = (
            qd + 0.5 * dt * k1.1,
            f(&(q + 0.5 * dt * k1.0), &(qd + 0.5 * dt * k1.1))?,
        );
        let k3 = (
            qd + 0.5 * dt * k2.1,
            f(&(q + 0.5 * dt * k2.0), &(qd + 0.5 * dt * k2.1))?,
        );
        let k4 = (qd + dt * k3.1, f(&(q + dt * k3.0), &(qd + dt * k3.1))?);
        q += dt / 6.0 * (k1.0 + 2.0 * k2.0 + 2.0 * k3.0 + k4.0);
        qd += dt / 6.0 * (k1.1 + 2.0 * k2.1 + 2.0 * k3.1 + k4.1);
    }
    let e1 = energy(&q, &qd);
    println!(
        "free swing from 1 rad, 5 s: energy {e0:.9} → {e1:.9} (relative drift {:.1e})",
        ((e1 - e0) / e0).abs()
    );
    let b = PendulumSwingBarrier::new(p);
    println!(
        "barrier `{}`: h = {} (K = [{}, {}])",
        PendulumSwingBarrier::NAME,
        PendulumSwingBarrier::EXPRESSION,
        PendulumSwingBarrier::K0,
        PendulumSwingBarrier::K1
    );
    let _ = b;
    Ok(())
}
