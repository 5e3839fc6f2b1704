//! The multibody model: a fixed-base kinematic tree of rigid bodies, read from a URDF
//! (see [`urdf`]) or built directly.
//!
//! A model is either a kinematic tree (read from a URDF) or a system given directly by its
//! Lagrangian ([`lagrangian`], read from a description); both feed the same derivation
//! and emission.
//!
//! Reading: [`urdf::load`] / [`urdf::from_str`] with [`ModelOptions`] (gravity, armature,
//! symbolic parameters, mimic mode, locked joints, snapping); errors are [`ModelError`].
//! The TOML description and the automatic `*.elgen.toml` sidecar are in
//! [`crate::description`].
//!
//! Conventions (those of URDF and Pinocchio):
//! - Every moving joint creates one [`Body`]; bodies are stored in topological order
//!   (a body's parent has a smaller index; `None` is the fixed base).
//! - A body's frame is its joint's frame *after* the joint motion: the pose of body `b`
//!   in its parent is `X = origin · motion(q)`, where `origin` is the joint's fixed
//!   placement (URDF `<origin xyz rpy>`, rotation `Rz(yaw) Ry(pitch) Rx(roll)`) and the
//!   motion is a rotation about (revolute) or translation along (prismatic) the unit
//!   `axis` expressed in the joint frame.
//! - Links attached through fixed joints are lumped into the moving body they hang from:
//!   their inertias become extra [`Inertial`] contributions of that body and their frames
//!   become [`Frame`]s of it.
//! - Inertial quantities are [`Value`]s: a constant folded into the code, or a runtime
//!   [`Parameter`] whose default is the URDF value.
//! - Generalized coordinates are the independent joint coordinates. A mimic joint follows
//!   `q_j = k q_i + c`; a locked joint stays at a constant value. Both keep their body.

pub mod error;
pub mod lagrangian;
pub mod options;
pub mod params;
pub mod urdf;

pub use error::ModelError;
pub use options::{MimicMode, ModelOptions};

/// A model quantity: a constant, or a runtime parameter (an index into
/// [`Model::parameters`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Value {
    /// Folded into the generated code.
    Const(f64),
    /// Runtime parameter number `i`.
    Param(usize),
}

impl Value {
    /// The value with parameters at their defaults.
    pub fn default_value(&self, params: &[Parameter]) -> f64 {
        match *self {
            Value::Const(c) => c,
            Value::Param(i) => params[i].default,
        }
    }
}

/// A runtime parameter of the model (a field of the generated struct).
#[derive(Debug, Clone, PartialEq)]
pub struct Parameter {
    /// Unique identifier, e.g. `link2_mass` (valid Rust identifier).
    pub name: String,
    /// Default value (from the URDF or the description).
    pub default: f64,
    /// Human-readable description with unit and validity, e.g. `mass of link2 [kg]; must be ≥ 0`.
    pub doc: String,
}

/// A rigid transform with constant entries: `p_parent = rotation · p_child + translation`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    /// Rotation matrix, row-major.
    pub rotation: [[f64; 3]; 3],
    /// Translation.
    pub translation: [f64; 3],
}

impl Pose {
    /// The identity transform.
    pub const IDENTITY: Pose = Pose {
        rotation: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
        translation: [0.0, 0.0, 0.0],
    };

    /// `self · other` (apply `other` first).
    pub fn compose(&self, other: &Pose) -> Pose {
        let a = &self.rotation;
        let b = &other.rotation;
        let mut r = [[0.0; 3]; 3];
        let mut t = self.translation;
        for i in 0..3 {
            for j in 0..3 {
                r[i][j] = (0..3).map(|k| a[i][k] * b[k][j]).sum();
            }
            t[i] += (0..3).map(|k| a[i][k] * other.translation[k]).sum::<f64>();
        }
        Pose {
            rotation: r,
            translation: t,
        }
    }
}

/// Inertial properties of one rigid piece, in the frame `pose` relative to its body frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Inertial {
    /// Name of the URDF link this inertia came from.
    pub link: String,
    /// Placement of the inertial frame (URDF `<inertial><origin>`, combined with any fixed
    /// joints lumped on the way) in the body frame.
    pub pose: Pose,
    /// Mass \[kg\].
    pub mass: Value,
    /// Rotational inertia about the centre of mass in the inertial frame's axes:
    /// `[ixx, ixy, ixz, iyy, iyz, izz]` [kg m²].
    pub inertia: [Value; 6],
}

/// How a joint's position follows the generalized coordinates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Drive {
    /// The joint is generalized coordinate number `i`.
    Coordinate(usize),
    /// Mimic joint: `q_joint = multiplier · q_i + offset`.
    Mimic {
        /// Coordinate followed.
        coordinate: usize,
        /// Multiplier `k`.
        multiplier: f64,
        /// Offset `c`.
        offset: f64,
    },
    /// Locked at a constant value (rad or m).
    Locked(f64),
}

/// Joint type of a moving joint.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum JointKind {
    /// Revolute or continuous: rotation about `axis`.
    Revolute,
    /// Prismatic: translation along `axis`.
    Prismatic,
}

/// Joint limits as given by URDF `<limit>`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Limits {
    /// Lower position limit (None for continuous joints).
    pub lower: Option<f64>,
    /// Upper position limit.
    pub upper: Option<f64>,
    /// Effort (torque or force) limit.
    pub effort: Option<f64>,
    /// Velocity limit.
    pub velocity: Option<f64>,
}

/// A moving rigid body and the joint that connects it to its parent.
#[derive(Debug, Clone, PartialEq)]
pub struct Body {
    /// Name of the URDF link.
    pub name: String,
    /// Index of the parent body, `None` for the fixed base.
    pub parent: Option<usize>,
    /// Name of the joint from the parent.
    pub joint: String,
    /// Joint type.
    pub kind: JointKind,
    /// Fixed placement of the joint frame in the parent body frame (including any fixed
    /// joints between the parent body and this joint).
    pub origin: Pose,
    /// Unit joint axis in the joint frame.
    pub axis: [f64; 3],
    /// How the joint moves.
    pub drive: Drive,
    /// Rotor inertia reflected to the joint, added to `M`'s diagonal (`k² J` for a mimic
    /// joint through the coupling).
    pub armature: Value,
    /// Rigid pieces making up the body (its own link and any lumped fixed links).
    pub inertials: Vec<Inertial>,
    /// Joint limits.
    pub limits: Limits,
}

/// A named frame rigidly attached to a body (or the base).
#[derive(Debug, Clone, PartialEq)]
pub struct Frame {
    /// Frame name (the URDF link name).
    pub name: String,
    /// Body it is attached to, `None` for the base.
    pub body: Option<usize>,
    /// Placement in that body's frame.
    pub pose: Pose,
}

/// A generalized coordinate.
#[derive(Debug, Clone, PartialEq)]
pub struct Coordinate {
    /// Name (the joint's name, or the description's coordinate name).
    pub name: String,
    /// Body whose joint it is (`None` for a system given by its Lagrangian).
    pub body: Option<usize>,
    /// Limits (the URDF joint's `<limit>`, or the description's).
    pub limits: Limits,
}

/// What a model's reader accepted but a user should know, naming file, line, element
/// and the condition that failed; `--strict` (`ModelOptions::with_strict`) makes each
/// an error.
#[derive(Debug, Clone, PartialEq)]
pub struct Warning {
    /// What kind of defect.
    pub kind: WarningKind,
    /// The message (file:line: element: condition, numbers as `%.3e`).
    pub message: String,
}

/// The kinds of [`Warning`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WarningKind {
    /// A moving body's inertia (its links merged) is not a physical rigid-body inertia:
    /// not positive semi-definite, or it violates the triangle inequality.
    Inertia,
    /// A coordinate's column of `M` vanishes (the bodies it moves carry no inertia about
    /// it): `M` is singular, forward dynamics fails at every state, and a controller that
    /// needs `M⁻¹` cannot be built.
    SingularMass,
    /// A joint is locked at a value outside its `<limit>`.
    Limit,
}

impl std::fmt::Display for Warning {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.message)
    }
}

/// What a model's dynamics are derived from.
#[derive(Debug, Clone, PartialEq)]
pub enum System {
    /// A fixed-base kinematic tree (a URDF): its moving bodies in topological order.
    Tree(Vec<Body>),
    /// A system given by its Lagrangian (a description with `[lagrangian]` or
    /// `[[body]]` sections): its expressions. [`Model::frames`] lists the description's
    /// bodies and frames.
    Lagrangian(Box<lagrangian::LagrangianSystem>),
}

/// A model: its coordinates, parameters and frames, and the [`System`] its dynamics come
/// from.
#[derive(Debug, Clone, PartialEq)]
pub struct Model {
    /// Model name (URDF `<robot name>`, or the description's `name`).
    pub name: String,
    /// The kinematic tree or the Lagrangian.
    pub system: System,
    /// Named frames: one per URDF link (moving bodies included, pose identity), or the
    /// description's bodies and frames.
    pub frames: Vec<Frame>,
    /// Generalized coordinates, in order.
    pub coordinates: Vec<Coordinate>,
    /// Runtime parameters.
    pub parameters: Vec<Parameter>,
    /// Gravity acceleration in the base frame [m/s²].
    pub gravity: [f64; 3],
    /// What the reader accepted with a warning.
    pub warnings: Vec<Warning>,
    /// What the reader changed that a user should know of, in words (e.g. origin angles
    /// snapped to multiples of π/2); not warnings (`--strict` ignores them).
    pub notes: Vec<String>,
}

impl Model {
    /// The moving bodies of a kinematic tree, in topological order (none for a system
    /// given by its Lagrangian).
    pub fn bodies(&self) -> &[Body] {
        match &self.system {
            System::Tree(bodies) => bodies,
            System::Lagrangian(_) => &[],
        }
    }

    /// The Lagrangian of a system given by one (`None` for a kinematic tree).
    pub fn lagrangian(&self) -> Option<&lagrangian::LagrangianSystem> {
        match &self.system {
            System::Tree(_) => None,
            System::Lagrangian(sys) => Some(sys),
        }
    }

    /// Number of generalized coordinates.
    pub fn dof(&self) -> usize {
        self.coordinates.len()
    }

    /// Default values of all parameters, in order.
    pub fn default_parameters(&self) -> Vec<f64> {
        self.parameters.iter().map(|p| p.default).collect()
    }

    /// Index of the frame called `name`.
    pub fn frame_index(&self, name: &str) -> Option<usize> {
        self.frames.iter().position(|f| f.name == name)
    }
}
