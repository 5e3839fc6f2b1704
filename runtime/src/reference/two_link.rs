//! The paper's two-link arm (section 4), hand-written as a test oracle.
//!
//! Point masses `m1`, `m2` at the ends of links `r1`, `r2`, joint armature `J1`, `J2`
//! (on `M`'s diagonal only), moving in the vertical x–z plane; `q = 0` is horizontal and a
//! positive angle lifts the link (the conventions of `robots/two_link.urdf`). With
//! `β = m2 r1 r2 sin q2`:
//!
//! ```text
//! M11 = (m1 + m2) r1² + m2 r2² + 2 m2 r1 r2 cos q2 + J1
//! M12 = M21 = m2 r2² + m2 r1 r2 cos q2
//! M22 = m2 r2² + J2
//! C q̇ = [−β (2 q̇1 q̇2 + q̇2²), β q̇1²]                 (Christoffel-consistent)
//! G   = [(m1 + m2) g r1 cos q1 + m2 g r2 cos(q1 + q2), m2 g r2 cos(q1 + q2)]
//! V   = (m1 + m2) g r1 sin q1 + m2 g r2 sin(q1 + q2)
//! ```
//!
//! This corrects two misprints of the paper: its `G1` has `cos q2` where the gradient of
//! the potential has `cos q1`, and its printed `C q̇` is garbled.

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

use crate::barrier::{Barrier, BarrierTerms, RelativeDegree};
use crate::dynamics::{Dynamics, Matrix, Terms, Vector};

/// The two-link arm with point masses and armature.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TwoLink {
    /// Mass at the end of link 1 (kg).
    pub m1: f64,
    /// Mass at the end of link 2 (kg).
    pub m2: f64,
    /// Length of link 1 (m).
    pub r1: f64,
    /// Length of link 2 (m).
    pub r2: f64,
    /// Armature of joint 1 (kg m²).
    pub j1: f64,
    /// Armature of joint 2 (kg m²).
    pub j2: f64,
    /// Gravity (m/s²).
    pub g: f64,
}

impl TwoLink {
    /// The true plant of the paper: m1 = 0.5, m2 = 1.5, r1 = 1, r2 = 0.8, J1 = J2 = 5, g = 9.81.
    pub fn paper_true() -> Self {
        Self {
            m1: 0.5,
            m2: 1.5,
            r1: 1.0,
            r2: 0.8,
            j1: 5.0,
            j2: 5.0,
            g: 9.81,
        }
    }

    /// The paper's nominal model: masses 0.4 and 1.2, the rest as [`TwoLink::paper_true`].
    pub fn paper_nominal() -> Self {
        Self {
            m1: 0.4,
            m2: 1.2,
            ..Self::paper_true()
        }
    }

    /// Elbow position `(x, z)` in the vertical plane.
    pub fn elbow(&self, q: &Vector<2>) -> (f64, f64) {
        (self.r1 * q[0].cos(), self.r1 * q[0].sin())
    }

    /// Tip position `(x, z)` in the vertical plane.
    pub fn tip(&self, q: &Vector<2>) -> (f64, f64) {
        let (x, z) = self.elbow(q);
        let a = q[0] + q[1];
        (x + self.r2 * a.cos(), z + self.r2 * a.sin())
    }
}

impl Dynamics<2> for TwoLink {
    fn coordinate_names(&self) -> &'static [&'static str] {
        &["joint1", "joint2"]
    }

    fn mass_matrix(&self, q: &Vector<2>) -> Matrix<2> {
        let c2 = q[1].cos();
        let (m1, m2, r1, r2) = (self.m1, self.m2, self.r1, self.r2);
        let m12 = m2 * r2 * r2 + m2 * r1 * r2 * c2;
        Matrix::<2>::new(
            (m1 + m2) * r1 * r1 + m2 * r2 * r2 + 2.0 * m2 * r1 * r2 * c2 + self.j1,
            m12,
            m12,
            m2 * r2 * r2 + self.j2,
        )
    }

    fn coriolis_matrix(&self, q: &Vector<2>, qd: &Vector<2>) -> Matrix<2> {
        let beta = self.m2 * self.r1 * self.r2 * q[1].sin();
        Matrix::<2>::new(-beta * qd[1], -beta * (qd[0] + qd[1]), beta * qd[0], 0.0)
    }

    fn coriolis_times_qd(&self, q: &Vector<2>, qd: &Vector<2>) -> Vector<2> {
        let beta = self.m2 * self.r1 * self.r2 * q[1].sin();
        Vector::<2>::new(
            -beta * (2.0 * qd[0] * qd[1] + qd[1] * qd[1]),
            beta * qd[0] * qd[0],
        )
    }

    fn gravity(&self, q: &Vector<2>) -> Vector<2> {
        let c12 = (q[0] + q[1]).cos();
        let g2 = self.m2 * self.g * self.r2 * c12;
        Vector::<2>::new((self.m1 + self.m2) * self.g * self.r1 * q[0].cos() + g2, g2)
    }

    fn terms(&self, q: &Vector<2>, qd: &Vector<2>) -> Terms<2> {
        let (s2, c2) = q[1].sin_cos();
        let (m1, m2, r1, r2) = (self.m1, self.m2, self.r1, self.r2);
        let m12 = m2 * r2 * r2 + m2 * r1 * r2 * c2;
        let beta = m2 * r1 * r2 * s2;
        let c12 = (q[0] + q[1]).cos();
        let g2 = m2 * self.g * r2 * c12;
        Terms {
            mass_matrix: Matrix::<2>::new(
                (m1 + m2) * r1 * r1 + m2 * r2 * r2 + 2.0 * m2 * r1 * r2 * c2 + self.j1,
                m12,
                m12,
                m2 * r2 * r2 + self.j2,
            ),
            coriolis_times_qd: Vector::<2>::new(
                -beta * (2.0 * qd[0] * qd[1] + qd[1] * qd[1]),
                beta * qd[0] * qd[0],
            ),
            gravity: Vector::<2>::new((m1 + m2) * self.g * r1 * q[0].cos() + g2, g2),
        }
    }

    fn potential_energy(&self, q: &Vector<2>) -> f64 {
        (self.m1 + self.m2) * self.g * self.r1 * q[0].sin()
            + self.m2 * self.g * self.r2 * (q[0] + q[1]).sin()
    }

    fn frame_names(&self) -> &'static [&'static str] {
        &["base_link", "link1", "link2", "tip"]
    }

    fn frame_pose(&self, frame: usize, q: &Vector<2>) -> Option<Isometry3<f64>> {
        // Joint axes along −y: a rotation by q maps x to (cos q, 0, sin q).
        let rot = |a: f64| UnitQuaternion::from_axis_angle(&-Vector3::y_axis(), a);
        let (ex, ez) = self.elbow(q);
        let (tx, tz) = self.tip(q);
        match frame {
            0 => Some(Isometry3::identity()),
            1 => Some(Isometry3::from_parts(Translation3::identity(), rot(q[0]))),
            2 => Some(Isometry3::from_parts(
                Translation3::new(ex, 0.0, ez),
                rot(q[0] + q[1]),
            )),
            3 => Some(Isometry3::from_parts(
                Translation3::new(tx, 0.0, tz),
                rot(q[0] + q[1]),
            )),
            _ => None,
        }
    }
}

/// The paper's printed wall barrier (eq. 37): `h = H − r1 sin q1 − r2 sin q2`.
///
/// This is **not** the tip height (which is `r1 sin q1 + r2 sin(q1 + q2)`): it uses the
/// absolute angle `q2` where the arm's geometry has `q1 + q2`. Kept as printed to reproduce
/// the paper; see [`TipWall`] for the physical constraint.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PrintedWall {
    /// Wall height `H` (m) (1.5 in the paper).
    pub height: f64,
    /// `r1`.
    pub r1: f64,
    /// `r2`.
    pub r2: f64,
}

impl PrintedWall {
    /// The paper's wall: H = 1.5, r1 = 1, r2 = 0.8.
    pub fn paper() -> Self {
        Self {
            height: 1.5,
            r1: 1.0,
            r2: 0.8,
        }
    }
}

impl Barrier<2> for PrintedWall {
    fn name(&self) -> &str {
        "wall (printed eq. 37)"
    }

    fn relative_degree(&self) -> RelativeDegree {
        RelativeDegree::Two
    }

    fn terms(&self, q: &Vector<2>, qd: &Vector<2>) -> BarrierTerms<2> {
        let (s1, c1) = q[0].sin_cos();
        let (s2, c2) = q[1].sin_cos();
        BarrierTerms::Position {
            h: self.height - self.r1 * s1 - self.r2 * s2,
            gradient: Vector::<2>::new(-self.r1 * c1, -self.r2 * c2),
            curvature: self.r1 * s1 * qd[0] * qd[0] + self.r2 * s2 * qd[1] * qd[1],
        }
    }
}

/// The physical wall: `h = H − (r1 sin q1 + r2 sin(q1 + q2))`, the clearance of the tip
/// below a horizontal wall at height `H`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TipWall {
    /// Wall height `H` (m).
    pub height: f64,
    /// `r1`.
    pub r1: f64,
    /// `r2`.
    pub r2: f64,
}

impl TipWall {
    /// H = 1.5, r1 = 1, r2 = 0.8.
    pub fn paper() -> Self {
        Self {
            height: 1.5,
            r1: 1.0,
            r2: 0.8,
        }
    }
}

impl Barrier<2> for TipWall {
    fn name(&self) -> &str {
        "wall (tip height)"
    }

    fn relative_degree(&self) -> RelativeDegree {
        RelativeDegree::Two
    }

    fn terms(&self, q: &Vector<2>, qd: &Vector<2>) -> BarrierTerms<2> {
        let (s1, c1) = q[0].sin_cos();
        let (s12, c12) = (q[0] + q[1]).sin_cos();
        let w = qd[0] + qd[1];
        BarrierTerms::Position {
            h: self.height - self.r1 * s1 - self.r2 * s12,
            gradient: Vector::<2>::new(-self.r1 * c1 - self.r2 * c12, -self.r2 * c12),
            curvature: self.r1 * s1 * qd[0] * qd[0] + self.r2 * s12 * w * w,
        }
    }
}
