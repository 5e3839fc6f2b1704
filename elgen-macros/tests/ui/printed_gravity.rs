use elgen_macros::EulerLagrange;

// The paper's two-link G as printed (cos q2 in the first entry): not a gradient.
#[derive(EulerLagrange)]
#[elgen(
    coordinates = ["q1_", "q2_"],
    M = [["(m1 + m2)*r1^2 + m2*r2^2 + 2*m2*r1*r2*cos(q2_) + 5", "m2*r2^2 + m2*r1*r2*cos(q2_)"],
         ["m2*r2^2 + m2*r1*r2*cos(q2_)", "m2*r2^2 + 5"]],
    G = ["(m1 + m2)*9.81*r1*cos(q2_) + m2*9.81*r2*cos(q1_ + q2_)", "m2*9.81*r2*cos(q1_ + q2_)"],
)]
pub struct PrintedArm {
    #[elgen(default = 0.5)]
    pub m1: f64,
    #[elgen(default = 1.5)]
    pub m2: f64,
    #[elgen(default = 1.0)]
    pub r1: f64,
    #[elgen(default = 0.8)]
    pub r2: f64,
}

fn main() {}
