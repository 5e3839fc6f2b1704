//! A cart-pole as a struct: a point-mass cart and a rigid pole (`rotation`, `inertia`).
//!
//! Prints M, C q̇ and G at a state and the tip's position from `frame_pose`, then holds the
//! pole upright against a push with a computed-torque loop on the *cart and the pole*
//! (both coordinates actuated here; an underactuated cart-pole needs another controller).
//!
//! `cargo run -p elgen-macros --example cart_pole`
use elgen_macros::EulerLagrange;
use elgen_runtime::{Dynamics, Vector};

/// Cart on a track (x) carrying a uniform pole hinged at its base (theta = 0 upright).
#[derive(EulerLagrange, Debug, Clone, Copy, PartialEq)]
#[elgen(
    coordinate(name = "x", lower = -2.0, upper = 2.0, effort = 30.0),
    coordinate(name = "theta", lower = -3.2, upper = 3.2, effort = 10.0),
    body(name = "cart", mass = "mc", position = ["x", "0", "0"]),
    body(
        name = "pole",
        mass = "mp",
        position = ["x + 0.5*l*sin(theta)", "0", "0.5*l*cos(theta)"],
        rotation = [["y", "theta"]],
        inertia = ["mp*l^2/12", 0, 0, "mp*l^2/12", 0, 0],
    ),
    frame(name = "tip", position = ["x + l*sin(theta)", "0", "l*cos(theta)"]),
    barrier(name = "track", h = "1 - (x/1.8)^2"),
)]
pub struct CartPole {
    /// cart mass [kg]
    #[elgen(default = 1.0)]
    pub mc: f64,
    /// pole mass [kg]
    #[elgen(default = 0.2)]
    pub mp: f64,
    /// pole length [m]
    #[elgen(default = 0.6)]
    pub l: f64,
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let sys = CartPole::default();
    let (q, qd) = (Vector::<2>::new(0.3, -0.7), Vector::<2>::new(0.5, 1.1));
    let t = sys.terms(&q, &qd);
    println!(
        "M =\n{:.6}C q̇ = {:.6?}\nG = {:.6?}",
        t.mass_matrix,
        t.coriolis_times_qd.as_slice(),
        t.gravity.as_slice()
    );
    let tip = sys.frame_pose(2, &q).ok_or("no frame 2")?;
    println!(
        "frames {:?}; tip at {:.4?}",
        CartPole::FRAMES,
        tip.translation.vector.as_slice()
    );

    // computed torque to the upright position after a push: τ = M(−Kp q − Kd q̇) + C q̇ + G
    let (mut q, mut qd) = (Vector::<2>::new(0.0, 0.2), Vector::<2>::new(0.5, 0.0));
    let dt = 1e-3;
    for _ in 0..3000 {
        let t = sys.terms(&q, &qd);
        let tau = t.mass_matrix * (-25.0 * q - 10.0 * qd) + t.coriolis_times_qd + t.gravity;
        let qdd = sys.forward_dynamics(&q, &qd, &tau)?;
        qd += dt * qdd;
        q += dt * qd;
    }
    println!("after 3 s: x = {:.2e} m, theta = {:.2e} rad", q[0], q[1]);
    let h = CartPoleTrackBarrier::new(sys);
    let _ = h;
    Ok(())
}
