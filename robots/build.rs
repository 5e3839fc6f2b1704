//! Generates every bundled model at build time with elgen's build.rs API.

use elgen::model::options::{MimicMode, ModelOptions};
use elgen::Config;

fn main() -> Result<(), elgen::Error> {
    // the URDFs, with their sidecars where present (two_link: armature, symbolic masses),
    // each with its joint-torque regressor and base parameters and the SIMD batched
    // functions in f64 and f32 (tests/batch.rs, tests/batch_f32.rs)
    Config::new()
        .model_as("two_link.urdf", "TwoLink")
        .model_as("ur5_robot.urdf", "Ur5")
        .model_as("panda.urdf", "Panda")
        .regressor(true)
        .batch(true)
        .batch_f32(true)
        .generate()?;
    // the Panda as Pinocchio sees it: the finger mimic as an independent joint
    Config::new()
        .model_as("panda.urdf", "Panda9")
        .options(ModelOptions::default().with_mimic(MimicMode::Independent))
        .regressor(true)
        .generate()?;
    // the 7-joint arm: fingers locked half open (the second follows the first); its
    // regressor with armature and friction columns; batched in f64 only
    Config::new()
        .model_as("panda.urdf", "Panda7")
        .options(ModelOptions::default().with_locked("panda_finger_joint1", 0.02))
        .friction(true)
        .batch(true)
        .generate()?;
    // the identification example (docs/identification.md): the simulated robot, on its
    // secret parameters, and the model identified from its log by `elgen identify`
    Config::new()
        .model_as("panda.urdf", "Panda7True")
        .options(ModelOptions::default().with_locked("panda_finger_joint1", 0.02))
        .params("identification/panda7_truth.toml")
        .generate()?;
    Config::new()
        .model_as("panda.urdf", "Panda7Identified")
        .options(ModelOptions::default().with_locked("panda_finger_joint1", 0.02))
        .params("identification/panda7_identified.toml")
        .generate()?;
    // the closed-loop scenario of docs/barriers.md: Panda7 with symbolic link masses, an
    // obstacle field, joint, velocity and effort limits (panda_scenario.elgen.toml)
    Config::new()
        .model_as("panda_scenario.elgen.toml", "PandaScenario")
        .generate()?;
    // systems defined by their Lagrangian (descriptions without a URDF), batched in f64
    // and f32
    Config::new()
        .model_as("pendulum.elgen.toml", "Pendulum")
        .model_as("cart_pole.elgen.toml", "CartPole")
        .model_as("two_link_lagrangian.elgen.toml", "TwoLinkLagrangian")
        .model_as("two_link_explicit.elgen.toml", "TwoLinkExplicit")
        .batch(true)
        .batch_f32(true)
        .generate()?;
    // the same trees in the rolled form (constant tables and elgen_runtime::tree), compared
    // with the straight-line code in tests/rolled_form.rs: symbolic masses and armature
    // (two-link, with its barriers), mimic fingers coupled (Panda), locked (Panda7)
    Config::new()
        .model_as("two_link.urdf", "TwoLinkRolled")
        .model_as("ur5_robot.urdf", "Ur5Rolled")
        .model_as("panda.urdf", "PandaRolled")
        .form(elgen::emit::tree::Form::Rolled)
        .generate()?;
    Config::new()
        .model_as("panda.urdf", "Panda7Rolled")
        .options(ModelOptions::default().with_locked("panda_finger_joint1", 0.02))
        .form(elgen::emit::tree::Form::Rolled)
        .generate()?;
    Ok(())
}
