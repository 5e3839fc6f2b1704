//! Options that turn a URDF into a [`Model`](super::Model): gravity, armature, symbolic
//! parameters, mimic handling, locked joints and the snapping tolerance.
//!
//! Every setting is remembered as *set* or *unset*, so options can be layered: a
//! description file's options first, then command-line overrides on top
//! ([`ModelOptions::merged_with`]).
//!
//! # Symbolic-parameter selectors
//! Inertial parameters are folded into constants ([`Value::Const`](super::Value)) unless
//! a selector keeps them symbolic ([`Value::Param`](super::Value), with the URDF value as
//! default). A selector is `NAME.WHAT` or `*`:
//!
//! | selector | parameters created |
//! | --- | --- |
//! | `link2.mass` | `link2_mass` |
//! | `link2.inertia` | `link2_ixx`, `link2_ixy`, `link2_ixz`, `link2_iyy`, `link2_iyz`, `link2_izz` |
//! | `link2.*` | both of the above (and `link2_armature` if `link2` is also a joint name) |
//! | `joint1.armature` | `joint1_armature` (default: its armature option, else 0) |
//! | `*.mass`, `*.inertia` | that quantity of every link with an `<inertial>` that moves |
//! | `*.armature` | the armature of every joint given an armature option |
//! | `*` or `*.*` | all of the above |
//!
//! The centre of mass (`link2.com`) cannot be symbolic yet (the inertial frame's
//! translation is a constant [`Pose`](super::Pose)); such a selector is an error, as is a
//! selector that matches nothing or names a link fixed to the base (whose inertia does
//! not enter the dynamics).

use std::collections::BTreeMap;

/// How `<mimic>` joints are treated (in a description: `mimic = "coupled"` or
/// `"independent"`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Deserialize, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum MimicMode {
    /// The mimic joint follows its leader, `q_j = k q_i + c`
    /// ([`Drive::Mimic`](super::Drive::Mimic)); it adds no coordinate.
    #[default]
    Coupled,
    /// The mimic joint becomes an independent coordinate (as Pinocchio's URDF reader
    /// does by default).
    Independent,
}

/// Default angle snapping tolerance in rad, see [`ModelOptions::with_angle_snap_tolerance`].
pub const DEFAULT_ANGLE_SNAP_TOLERANCE: f64 = 5e-5;

/// Default snapping tolerance, see [`ModelOptions::snap_tolerance`].
pub const DEFAULT_SNAP_TOLERANCE: f64 = 1e-9;

/// Default gravity [m/s²].
pub const DEFAULT_GRAVITY: [f64; 3] = [0.0, 0.0, -9.81];

/// Options for reading a model; see the [module docs](self).
///
/// ```
/// use elgen::model::options::{ModelOptions, MimicMode};
/// let opts = ModelOptions::new()
///     .with_armature("joint1", 5.0)
///     .with_symbolic("link2.mass")
///     .with_mimic(MimicMode::Independent)
///     .with_snap_tolerance(None);
/// assert_eq!(opts.gravity(), [0.0, 0.0, -9.81]);
/// assert_eq!(opts.snap_tolerance(), None);
/// ```
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ModelOptions {
    gravity: Option<[f64; 3]>,
    armature: BTreeMap<String, f64>,
    symbolic: Vec<String>,
    mimic: Option<MimicMode>,
    locked: BTreeMap<String, f64>,
    snap_tolerance: Option<Option<f64>>,
    angle_snap_tolerance: Option<Option<f64>>,
    input: Option<crate::input::InputPolicy>,
    strict: Option<bool>,
    params: Option<std::path::PathBuf>,
}

impl ModelOptions {
    /// All defaults (same as `Default::default()`).
    pub fn new() -> Self {
        Self::default()
    }

    /// Gravity acceleration in the base frame [m/s²] (default `[0, 0, -9.81]`).
    pub fn with_gravity(mut self, g: [f64; 3]) -> Self {
        self.gravity = Some(g);
        self
    }

    /// Rotor inertia reflected to joint `joint` [kg m² or kg], added to `M`'s diagonal.
    pub fn with_armature(mut self, joint: impl Into<String>, value: f64) -> Self {
        self.armature.insert(joint.into(), value);
        self
    }

    /// Keep the parameters matched by `selector` symbolic (see the [module docs](self)).
    pub fn with_symbolic(mut self, selector: impl Into<String>) -> Self {
        let s = selector.into();
        if !self.symbolic.contains(&s) {
            self.symbolic.push(s);
        }
        self
    }

    /// How mimic joints are treated (default [`MimicMode::Coupled`]).
    pub fn with_mimic(mut self, mode: MimicMode) -> Self {
        self.mimic = Some(mode);
        self
    }

    /// Lock joint `joint` at `value` (rad or m): it keeps its body but adds no
    /// coordinate ([`Drive::Locked`](super::Drive::Locked)). A joint mimicking a locked
    /// joint (in [`MimicMode::Coupled`]) is locked at `k value + c`.
    pub fn with_locked(mut self, joint: impl Into<String>, value: f64) -> Self {
        self.locked.insert(joint.into(), value);
        self
    }

    /// Snapping tolerance (default `Some(1e-9)`; `None` disables snapping).
    ///
    /// Rotation-matrix entries (computed from `rpy`), translations (`xyz`) and unit axis
    /// components that lie within `tol` of `0`, `1` or `-1` are replaced by those exact
    /// values. URDF files round angles (`1.57079632679` leaves `cos = 4.9e-12` in the
    /// UR5); exact zeros and ones let the symbolic engine drop whole subtrees of work.
    /// Snapping applies to joint origins, axes, inertial frames and link frames, and is
    /// repeated on poses composed through fixed joints. It changes no inertia value.
    pub fn with_snap_tolerance(mut self, tol: Option<f64>) -> Self {
        self.snap_tolerance = Some(tol);
        self
    }

    /// What files may be read ([`crate::input::InputPolicy`]: size cap, whether paths
    /// named inside an input may leave its directory). Set only by the caller (the
    /// command line, `Config`), never by a description: a description cannot widen what
    /// it may make elgen read.
    pub fn with_input_policy(mut self, policy: crate::input::InputPolicy) -> Self {
        self.input = Some(policy);
        self
    }

    /// Turn every warning (invalid inertias, a singular mass matrix, a barrier that may
    /// not be differentiable) into an error (default false).
    pub fn with_strict(mut self, strict: bool) -> Self {
        self.strict = Some(strict);
        self
    }

    /// Inertial parameters from a file ([`crate::model::params`]: the `[[parameter]]`
    /// tables `elgen identify` writes) in place of the URDF's values of the bodies and
    /// joints it names. Set only by the caller (the command line, `Config`).
    pub fn with_params(mut self, path: impl Into<std::path::PathBuf>) -> Self {
        self.params = Some(path.into());
        self
    }

    /// The parameter file, if any (see [`Self::with_params`]).
    pub fn params(&self) -> Option<&std::path::Path> {
        self.params.as_deref()
    }

    /// Whether warnings are errors.
    pub fn strict(&self) -> bool {
        self.strict.unwrap_or(false)
    }

    /// Effective input policy.
    pub fn input_policy(&self) -> crate::input::InputPolicy {
        self.input.unwrap_or_default()
    }

    /// Effective gravity.
    pub fn gravity(&self) -> [f64; 3] {
        self.gravity.unwrap_or(DEFAULT_GRAVITY)
    }

    /// Armature per joint name.
    pub fn armature(&self) -> &BTreeMap<String, f64> {
        &self.armature
    }

    /// Symbolic-parameter selectors, in the order given.
    pub fn symbolic(&self) -> &[String] {
        &self.symbolic
    }

    /// Effective mimic mode.
    pub fn mimic(&self) -> MimicMode {
        self.mimic.unwrap_or_default()
    }

    /// Locked joints and their values.
    pub fn locked(&self) -> &BTreeMap<String, f64> {
        &self.locked
    }

    /// Effective snapping tolerance.
    pub fn snap_tolerance(&self) -> Option<f64> {
        self.snap_tolerance.unwrap_or(Some(DEFAULT_SNAP_TOLERANCE))
    }

    /// Origin angles (`rpy`) within `tol` rad of a nonzero multiple of π/2 are set to it
    /// before the rotation is formed (default `Some(5e-5)`: half a unit in the fourth
    /// decimal, so `1.5708` and `3.1416` are read as π/2 and π). The reader reports how
    /// many angles it changed and by how much at most ([`crate::model::Model::notes`]).
    /// `None` disables it; it is off whenever entry snapping is
    /// ([`Self::with_snap_tolerance`]`(None)`).
    pub fn with_angle_snap_tolerance(mut self, tol: Option<f64>) -> Self {
        self.angle_snap_tolerance = Some(tol);
        self
    }

    /// Effective angle snapping tolerance (see [`Self::with_angle_snap_tolerance`]).
    pub fn angle_snap_tolerance(&self) -> Option<f64> {
        self.snap_tolerance()?;
        self.angle_snap_tolerance
            .unwrap_or(Some(DEFAULT_ANGLE_SNAP_TOLERANCE))
    }

    /// `self` with `overrides` layered on top: settings made in `overrides` win
    /// (gravity, mimic mode, snap tolerance); armature and locked entries are merged
    /// per joint, an override's entry replacing the same joint's; symbolic selectors
    /// are united.
    pub fn merged_with(&self, overrides: &ModelOptions) -> ModelOptions {
        let mut out = self.clone();
        if overrides.gravity.is_some() {
            out.gravity = overrides.gravity;
        }
        if overrides.mimic.is_some() {
            out.mimic = overrides.mimic;
        }
        if overrides.snap_tolerance.is_some() {
            out.snap_tolerance = overrides.snap_tolerance;
        }
        if overrides.angle_snap_tolerance.is_some() {
            out.angle_snap_tolerance = overrides.angle_snap_tolerance;
        }
        if overrides.input.is_some() {
            out.input = overrides.input;
        }
        if overrides.strict.is_some() {
            out.strict = overrides.strict;
        }
        if overrides.params.is_some() {
            out.params.clone_from(&overrides.params);
        }
        for (k, v) in &overrides.armature {
            out.armature.insert(k.clone(), *v);
        }
        for (k, v) in &overrides.locked {
            out.locked.insert(k.clone(), *v);
        }
        for s in &overrides.symbolic {
            if !out.symbolic.contains(s) {
                out.symbolic.push(s.clone());
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults() {
        let o = ModelOptions::default();
        assert_eq!(o.gravity(), [0.0, 0.0, -9.81]);
        assert_eq!(o.mimic(), MimicMode::Coupled);
        assert_eq!(o.snap_tolerance(), Some(1e-9));
        assert!(o.armature().is_empty() && o.locked().is_empty() && o.symbolic().is_empty());
    }

    #[test]
    fn merge_overrides_win_only_where_set() {
        let base = ModelOptions::new()
            .with_gravity([0.0, 0.0, -1.0])
            .with_armature("a", 1.0)
            .with_armature("b", 2.0)
            .with_symbolic("l.mass")
            .with_mimic(MimicMode::Independent);
        let over = ModelOptions::new()
            .with_armature("b", 3.0)
            .with_symbolic("l.mass")
            .with_symbolic("m.mass")
            .with_snap_tolerance(None);
        let m = base.merged_with(&over);
        assert_eq!(m.gravity(), [0.0, 0.0, -1.0]);
        assert_eq!(m.mimic(), MimicMode::Independent);
        assert_eq!(m.snap_tolerance(), None);
        assert_eq!(m.armature()["a"], 1.0);
        assert_eq!(m.armature()["b"], 3.0);
        assert_eq!(m.symbolic(), ["l.mass", "m.mass"]);
        // explicitly setting a default value in an override still overrides
        let m2 = m.merged_with(&ModelOptions::new().with_mimic(MimicMode::Coupled));
        assert_eq!(m2.mimic(), MimicMode::Coupled);
    }
}
