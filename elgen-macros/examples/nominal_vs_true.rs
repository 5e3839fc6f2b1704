//! A nominal-vs-true model pair from one struct: the controller's model has the masses
//! the designer believes (0.4, 1.2 kg, as in the paper's nominal model), the plant has the
//! true ones (0.5, 1.5 kg). NFTSM tracks the paper's reference on the true plant in closed
//! loop under the paper's disturbance; the run prints the tracking metrics and writes
//! `out/nominal_vs_true.csv`.
//!
//! `cargo run --release -p elgen-macros --example nominal_vs_true [OUT_DIR]`
use elgen_macros::EulerLagrange;
use elgen_runtime::metrics::{max_abs_error, surface_reaching_time, tracking_settle_time};
use elgen_runtime::scenarios::{paper_disturbance, sinusoid_reference};
use elgen_runtime::{simulate, Filtered, Integrator, Nftsm, NftsmGains, SimConfig, Vector};

/// The paper's two-link arm; the fields are its two masses.
#[derive(EulerLagrange, Debug, Clone, Copy, PartialEq)]
#[elgen(
    coordinates = ["joint1", "joint2"],
    body(name = "elbow", mass = "m1", position = ["cos(joint1)", "0", "sin(joint1)"]),
    body(
        name = "tip",
        mass = "m2",
        position = ["cos(joint1) + 0.8*cos(joint1 + joint2)", "0", "sin(joint1) + 0.8*sin(joint1 + joint2)"],
    ),
    T = "2.5*joint1_dot^2 + 2.5*joint2_dot^2",
)]
pub struct Arm {
    /// mass at the end of link 1 [kg]
    #[elgen(default = 0.5)]
    pub m1: f64,
    /// mass at the end of link 2 [kg]
    #[elgen(default = 1.5)]
    pub m2: f64,
}

fn main() -> Result<(), Box<dyn std::error::Error + Send + Sync>> {
    let out = std::path::PathBuf::from(std::env::args().nth(1).unwrap_or_else(|| "out".into()));
    std::fs::create_dir_all(&out)?;
    let plant = Arm::default();
    let nominal = Arm { m1: 0.4, m2: 1.2 };
    let mut control = Filtered::unfiltered(Nftsm::new(nominal, NftsmGains::paper())?);
    let config = SimConfig {
        duration: 10.0,
        // 10 kHz zero-order hold, as the paper reproduction (docs/paper-reproduction.md)
        control_period: 1e-4,
        integrator: Integrator::Rk4 { dt: 1e-4 },
        q0: Vector::<2>::new(1.0, 0.0),
        qd0: Vector::zeros(),
    };
    let log = simulate(
        &plant,
        &sinusoid_reference,
        &mut control,
        |t, _, _| paper_disturbance(t),
        &config,
    )?;
    log.write_csv(out.join("nominal_vs_true.csv"), 10)?;
    let reach = surface_reaching_time(&log, 1e-2);
    let settle = tracking_settle_time(&log, 1e-2);
    let err = max_abs_error(&log, 5.0, 10.0);
    println!(
        "plant m = ({}, {}), nominal m = ({}, {})",
        plant.m1, plant.m2, nominal.m1, nominal.m2
    );
    println!(
        "NFTSM on the true plant: sliding surface reached at {reach:?} s, |e| < 1e-2 from {settle:?} s, \
         max |e| over [5, 10] s = {err:.2e} rad"
    );
    println!("(the URDF-generated model gives 0.405 s, 2.216 s and 4.95e-4 in docs/paper-reproduction.md)");
    Ok(())
}
