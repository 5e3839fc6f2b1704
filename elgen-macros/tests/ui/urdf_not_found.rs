use elgen_macros::EulerLagrange;

#[derive(EulerLagrange)]
#[elgen(urdf = "robots/no_such_robot.urdf")]
pub struct Arm {
    pub link1_mass: f64,
}

fn main() {}
