//! The sections of a description that define a system by its Lagrangian (no URDF), and
//! their reading into a [`Model`] with a [`LagrangianSystem`].
//!
//! ```toml
//! name = "cart_pole"
//! gravity = [0.0, 0.0, -9.81]            # optional (the default)
//! coordinates = ["x", { name = "theta", lower = -3.2, upper = 3.2, effort = 50.0 }]
//!
//! [parameters]                           # defaults; units in comments or in `doc`
//! mc = 1.0                               # cart mass [kg]
//! mp = { value = 0.1, doc = "pole mass [kg]" }
//! l = 0.5                                # pole length [m]
//!
//! [[body]]                               # point masses and rigid bodies
//! name = "cart"
//! mass = "mc"
//! position = ["x", "0", "0"]
//!
//! [[body]]
//! name = "pole"
//! mass = "mp"
//! position = ["x + l*sin(theta)", "0", "l*cos(theta)"]
//! rotation = [["y", "theta"]]            # elementary rotations, applied in order
//! inertia = ["mp*l^2/12", 0, 0, "mp*l^2/12", 0, 0]   # about the COM: ixx ixy ixz iyy iyz izz
//!
//! [[frame]]                              # further named points (for barriers, frame_pose)
//! name = "tip"
//! position = ["x + 2*l*sin(theta)", "0", "2*l*cos(theta)"]
//!
//! [lagrangian]                           # energies written directly (optional here)
//! T = "0.5*J*theta_dot^2"                # added to the bodies' kinetic energy
//! V = "0"                                # added to the bodies' gravity potential
//! # or: M = [["…", "…"], ["…", "…"]] instead of T and bodies, G = ["…", "…"] instead of V
//!
//! samples = [[0.0, 0.0], [0.5, -1.0]]    # optional: states where M and G are checked
//! ```
//!
//! Expressions use the language of [`crate::expr`]: coordinates by name (`theta`, or
//! `q2`), velocities as `theta_dot` (or `qd2`), the parameters, `pi`, and — in `T`, `V`,
//! `M`, `G` and barriers, not in the placements themselves — `x(frame)`, `y(…)`, `z(…)`,
//! `dist(…, …)` of the bodies and frames. A number can be written as a TOML number.

use serde::Deserialize;

use super::{Description, LoadInfo};
use crate::expr::parse;
use crate::model::error::ModelError;
use crate::model::lagrangian::{
    Axis, ExprBody, ExprPlacement, Kinetic, LagrangianSystem, Potential, Source,
};
use crate::model::options::ModelOptions;
use crate::model::{
    Coordinate, Frame, Limits, Model, Parameter, Pose, System, Warning, WarningKind,
};

/// An expression written as text or as a TOML number.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(untagged)]
pub enum ExprText {
    /// `0.5`, `2`.
    Number(f64),
    /// `"l*sin(theta)"`.
    Text(String),
}

impl ExprText {
    /// The expression's text.
    pub fn text(&self) -> String {
        match self {
            ExprText::Number(x) => format!("{x:?}"),
            ExprText::Text(s) => s.clone(),
        }
    }
}

impl From<&str> for ExprText {
    fn from(s: &str) -> Self {
        ExprText::Text(s.to_string())
    }
}

/// A generalized coordinate: a name, or a table with limits.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(untagged)]
pub enum CoordinateEntry {
    /// `"theta"`.
    Name(String),
    /// `{ name = "theta", lower = -1, upper = 1, effort = 10, velocity = 5 }`.
    Full(CoordinateTable),
}

/// A coordinate with limits.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CoordinateTable {
    /// Name.
    pub name: String,
    /// Lower position limit.
    #[serde(default)]
    pub lower: Option<f64>,
    /// Upper position limit.
    #[serde(default)]
    pub upper: Option<f64>,
    /// Effort (force or torque) limit.
    #[serde(default)]
    pub effort: Option<f64>,
    /// Velocity limit.
    #[serde(default)]
    pub velocity: Option<f64>,
}

impl CoordinateEntry {
    /// The coordinate's name.
    pub fn name(&self) -> &str {
        match self {
            CoordinateEntry::Name(n) => n,
            CoordinateEntry::Full(t) => &t.name,
        }
    }

    fn limits(&self) -> Limits {
        match self {
            CoordinateEntry::Name(_) => Limits::default(),
            CoordinateEntry::Full(t) => Limits {
                lower: t.lower,
                upper: t.upper,
                effort: t.effort,
                velocity: t.velocity,
            },
        }
    }
}

/// The `[lagrangian]` section: energies or matrices written directly.
#[derive(Debug, Clone, PartialEq, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LagrangianSection {
    /// Kinetic energy `T(q, q̇)` (added to the bodies').
    #[serde(default, rename = "T")]
    pub kinetic: Option<ExprText>,
    /// Potential energy `V(q)` (added to the bodies' gravity potential).
    #[serde(default, rename = "V")]
    pub potential: Option<ExprText>,
    /// Explicit mass matrix, rows of expressions (instead of `T` and bodies).
    #[serde(default, rename = "M")]
    pub mass_matrix: Option<Vec<Vec<ExprText>>>,
    /// Explicit generalized gravity (instead of `V`).
    #[serde(default, rename = "G")]
    pub gravity: Option<Vec<ExprText>>,
}

/// A `[[body]]`: point mass (no `inertia`) or rigid body.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BodyEntry {
    /// Name (its frame's name).
    pub name: String,
    /// Mass.
    pub mass: ExprText,
    /// Centre of mass in the base frame, three expressions.
    pub position: Vec<ExprText>,
    /// Orientation: elementary rotations `[axis, angle]` applied in order.
    #[serde(default)]
    pub rotation: Vec<(String, ExprText)>,
    /// Inertia about the centre of mass, `[ixx, ixy, ixz, iyy, iyz, izz]`.
    #[serde(default)]
    pub inertia: Option<Vec<ExprText>>,
}

/// A `[[frame]]`: a named placement.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FrameEntry {
    /// Name.
    pub name: String,
    /// Origin in the base frame, three expressions.
    pub position: Vec<ExprText>,
    /// Orientation: elementary rotations `[axis, angle]`.
    #[serde(default)]
    pub rotation: Vec<(String, ExprText)>,
}

/// Names the expression language gives a meaning of its own.
fn reserved(name: &str) -> Option<&'static str> {
    if name == "pi" {
        return Some("the constant π");
    }
    for prefix in ["qdot", "qdd", "qd", "q"] {
        if let Some(d) = name.strip_prefix(prefix) {
            if !d.is_empty() && d.bytes().all(|b| b.is_ascii_digit()) {
                return Some("an indexed coordinate, velocity or acceleration (q1, qd1, qdd1)");
            }
        }
    }
    None
}

impl Description {
    /// Whether this description defines its system by a Lagrangian (it has
    /// `coordinates`, `[lagrangian]`, `[[body]]` or `[[frame]]`) rather than naming a URDF.
    pub fn is_lagrangian(&self) -> bool {
        !self.coordinates.is_empty()
            || self.lagrangian.is_some()
            || !self.bodies.is_empty()
            || !self.frames.is_empty()
    }

    pub(super) fn load_lagrangian(
        &self,
        overrides: &ModelOptions,
    ) -> Result<(Model, LoadInfo), ModelError> {
        let path = &self.path;
        let e = |key: &str, msg: String| self.error(key, msg);
        // URDF-only settings
        let urdf_only: [(&str, bool); 5] = [
            ("urdf", self.urdf.is_some()),
            ("armature", !self.armature.is_empty()),
            ("locked", !self.locked.is_empty()),
            ("parameters.symbolic", !self.parameters.symbolic.is_empty()),
            (
                "options",
                self.options.mimic.is_some()
                    || self.options.snap_tolerance.is_some()
                    || self.options.angle_snap_tolerance.is_some(),
            ),
        ];
        for (key, set) in urdf_only {
            if set {
                return Err(e(
                    key,
                    "applies to a URDF model; this description defines its system by a \
                     Lagrangian (coordinates, [lagrangian], [[body]])"
                        .into(),
                ));
            }
        }
        let cli_only = [
            ("locked joints (--lock)", !overrides.locked().is_empty()),
            ("armature (--armature)", !overrides.armature().is_empty()),
            (
                "symbolic parameters (--symbolic)",
                !overrides.symbolic().is_empty(),
            ),
            (
                "inertial parameters (--params)",
                overrides.params().is_some(),
            ),
        ];
        for (what, set) in cli_only {
            if set {
                return Err(ModelError::BadOption {
                    file: path.display().to_string(),
                    option: what.into(),
                    reason: "applies to URDF models only; write it into the description's \
                             expressions instead"
                        .into(),
                });
            }
        }
        if self.coordinates.is_empty() {
            return Err(e(
                "coordinates",
                "missing: list the generalized coordinates, e.g. coordinates = [\"x\", \"theta\"]"
                    .into(),
            ));
        }
        let name = match &self.name {
            Some(n) if !n.trim().is_empty() => n.trim().to_string(),
            Some(_) => return Err(e("name", "must not be empty".into())),
            None => path
                .file_name()
                .and_then(|f| f.to_str())
                .map(|f| f.split('.').next().unwrap_or(f).to_string())
                .filter(|f| !f.is_empty())
                .ok_or_else(|| e("name", "missing: name the system".into()))?,
        };

        // names: coordinates, parameters, bodies and frames share one namespace
        let mut seen: Vec<(String, String)> = Vec::new(); // (name, what)
        let mut claim = |name: &str, what: String, key: String| -> Result<(), ModelError> {
            if !crate::naming::is_identifier(name) {
                return Err(e(
                    &key,
                    format!("`{name}` is not a valid name (letters, digits and _, not starting with a digit)"),
                ));
            }
            if let Some(r) = reserved(name) {
                return Err(e(&key, format!("`{name}` is reserved: it means {r}")));
            }
            if let Some((_, other)) = seen.iter().find(|(n, _)| n == name) {
                return Err(e(
                    &key,
                    format!("duplicate name `{name}`: already used by {other}"),
                ));
            }
            seen.push((name.to_string(), what));
            Ok(())
        };
        let mut coordinates = Vec::new();
        for (i, c) in self.coordinates.iter().enumerate() {
            let key = format!("coordinates[{}]", i + 1);
            claim(c.name(), format!("coordinate {}", i + 1), key.clone())?;
            let limits = c.limits();
            for (what, v) in [
                ("lower", limits.lower),
                ("upper", limits.upper),
                ("effort", limits.effort),
                ("velocity", limits.velocity),
            ] {
                if v.is_some_and(|x| !x.is_finite()) {
                    return Err(e(&key, format!("`{what}` must be finite")));
                }
            }
            if let (Some(a), Some(b)) = (limits.lower, limits.upper) {
                if a > b {
                    return Err(e(&key, format!("lower limit {a} above upper limit {b}")));
                }
            }
            coordinates.push(Coordinate {
                name: c.name().to_string(),
                body: None,
                limits,
            });
        }
        let mut parameters = Vec::new();
        for p in &self.parameters.values {
            let key = format!("parameters.{}", p.name);
            claim(&p.name, format!("parameter `{}`", p.name), key.clone())?;
            if crate::naming::is_keyword(&p.name) {
                return Err(e(
                    &key,
                    format!("`{}` is a Rust keyword and cannot name a field", p.name),
                ));
            }
            if !p.value.is_finite() {
                return Err(e(&key, "the default value must be finite".into()));
            }
            parameters.push(Parameter {
                name: p.name.clone(),
                default: p.value,
                doc: p
                    .doc
                    .clone()
                    .unwrap_or_else(|| format!("parameter `{}`", p.name)),
            });
        }
        for (i, b) in self.bodies.iter().enumerate() {
            claim(
                &b.name,
                format!("body `{}`", b.name),
                format!("body[{}].name", i + 1),
            )?;
        }
        for (i, f) in self.frames.iter().enumerate() {
            claim(
                &f.name,
                format!("frame `{}`", f.name),
                format!("frame[{}].name", i + 1),
            )?;
        }
        // coordinates' `_dot` names must not collide with other names
        for c in &coordinates {
            for suffix in ["_dot", "_ddot"] {
                let d = format!("{}{suffix}", c.name);
                if let Some((_, other)) = seen.iter().find(|(n, _)| *n == d) {
                    return Err(e(
                        "coordinates",
                        format!(
                            "`{d}` is the velocity of coordinate `{}` and cannot also name {other}",
                            c.name
                        ),
                    ));
                }
            }
        }

        let n = coordinates.len();
        let src = |key: String, t: &ExprText| -> Result<Source, ModelError> {
            let text = t.text();
            let expr = parse(&text).map_err(|er| e(&key, er.explain(&text)))?;
            Ok(Source { key, text, expr })
        };
        let triple = |key: String, v: &[ExprText]| -> Result<[Source; 3], ModelError> {
            if v.len() != 3 {
                return Err(e(
                    &key,
                    format!("expected 3 expressions (x, y, z), found {}", v.len()),
                ));
            }
            Ok([
                src(format!("{key}[1]"), &v[0])?,
                src(format!("{key}[2]"), &v[1])?,
                src(format!("{key}[3]"), &v[2])?,
            ])
        };
        let rotation =
            |key: String, v: &[(String, ExprText)]| -> Result<Vec<(Axis, Source)>, ModelError> {
                v.iter()
                    .enumerate()
                    .map(|(k, (axis, angle))| {
                        let k = format!("{key}[{}]", k + 1);
                        let a = Axis::parse(axis).ok_or_else(|| {
                            e(
                                &k,
                                format!("unknown axis `{axis}`: expected \"x\", \"y\" or \"z\""),
                            )
                        })?;
                        Ok((a, src(k, angle)?))
                    })
                    .collect()
            };
        let mut bodies = Vec::new();
        for b in &self.bodies {
            let key = format!("body.{}", b.name);
            let inertia = match &b.inertia {
                None => None,
                Some(v) if v.len() == 6 => {
                    let comp = ["ixx", "ixy", "ixz", "iyy", "iyz", "izz"];
                    let mut out = Vec::new();
                    for (k, x) in v.iter().enumerate() {
                        out.push(src(format!("{key}.inertia.{}", comp[k]), x)?);
                    }
                    Some(std::array::from_fn(|k| out[k].clone()))
                }
                Some(v) => {
                    return Err(e(
                        &format!("{key}.inertia"),
                        format!(
                            "expected 6 entries (ixx, ixy, ixz, iyy, iyz, izz), found {}",
                            v.len()
                        ),
                    ))
                }
            };
            bodies.push(ExprBody {
                name: b.name.clone(),
                mass: src(format!("{key}.mass"), &b.mass)?,
                placement: ExprPlacement {
                    position: triple(format!("{key}.position"), &b.position)?,
                    rotation: rotation(format!("{key}.rotation"), &b.rotation)?,
                },
                inertia,
            });
        }
        let mut frames = Vec::new();
        for f in &self.frames {
            let key = format!("frame.{}", f.name);
            frames.push((
                f.name.clone(),
                ExprPlacement {
                    position: triple(format!("{key}.position"), &f.position)?,
                    rotation: rotation(format!("{key}.rotation"), &f.rotation)?,
                },
            ));
        }
        let section = self.lagrangian.clone().unwrap_or_default();
        let kinetic = match (&section.mass_matrix, &section.kinetic) {
            (Some(_), Some(_)) => {
                return Err(e("lagrangian.M", "give either T or M, not both".into()))
            }
            (Some(_), None) if !self.bodies.is_empty() => {
                return Err(e(
                    "lagrangian.M",
                    "an explicit M cannot be combined with [[body]] entries (their kinetic \
                     energy would be ignored); write T instead, or fold the bodies into M"
                        .into(),
                ))
            }
            (Some(rows), None) => {
                if rows.len() != n || rows.iter().any(|r| r.len() != n) {
                    return Err(e(
                        "lagrangian.M",
                        format!("expected {n} rows of {n} expressions (one per coordinate)"),
                    ));
                }
                let mut v = Vec::new();
                for (i, r) in rows.iter().enumerate() {
                    for (j, x) in r.iter().enumerate() {
                        v.push(src(format!("lagrangian.M[{}][{}]", i + 1, j + 1), x)?);
                    }
                }
                Kinetic::MassMatrix(v)
            }
            (None, t) => {
                if t.is_none() && self.bodies.is_empty() {
                    return Err(e(
                        "lagrangian",
                        "no kinetic energy: give lagrangian.T, lagrangian.M or [[body]] entries"
                            .into(),
                    ));
                }
                Kinetic::Energy(
                    t.as_ref()
                        .map(|t| src("lagrangian.T".into(), t))
                        .transpose()?,
                )
            }
        };
        let potential = match (&section.gravity, &section.potential) {
            (Some(_), Some(_)) => {
                return Err(e("lagrangian.G", "give either V or G, not both".into()))
            }
            (Some(g), None) => {
                if g.len() != n {
                    return Err(e(
                        "lagrangian.G",
                        format!(
                            "expected {n} expressions (one per coordinate), found {}",
                            g.len()
                        ),
                    ));
                }
                let mut v = Vec::new();
                for (i, x) in g.iter().enumerate() {
                    v.push(src(format!("lagrangian.G[{}]", i + 1), x)?);
                }
                Potential::Gravity(v)
            }
            (None, v) => Potential::Energy(
                v.as_ref()
                    .map(|v| src("lagrangian.V".into(), v))
                    .transpose()?,
            ),
        };
        let samples = match &self.samples {
            Some(s) => {
                for (k, q) in s.iter().enumerate() {
                    if q.len() != n {
                        return Err(e(
                            "samples",
                            format!(
                                "sample {} has {} values for {n} coordinates",
                                k + 1,
                                q.len()
                            ),
                        ));
                    }
                    if q.iter().any(|x| !x.is_finite()) {
                        return Err(e("samples", format!("sample {} is not finite", k + 1)));
                    }
                }
                if s.is_empty() {
                    return Err(e("samples", "must list at least one state".into()));
                }
                s.clone()
            }
            None => default_samples(&coordinates),
        };
        let options = self.model_options().merged_with(overrides);
        let gravity = options.gravity();
        let frame_names = self
            .bodies
            .iter()
            .map(|b| b.name.clone())
            .chain(self.frames.iter().map(|f| f.name.clone()));
        let mut warnings = Vec::new();
        if self.samples.is_some() {
            for (k, q) in samples.iter().enumerate() {
                for (c, &x) in coordinates.iter().zip(q) {
                    let (lo, up) = (c.limits.lower, c.limits.upper);
                    if lo.is_some_and(|lo| x < lo) || up.is_some_and(|up| x > up) {
                        let show =
                            |v: Option<f64>, inf: &str| v.map_or(inf.into(), |v| format!("{v}"));
                        warnings.push(Warning {
                            kind: WarningKind::Limit,
                            message: e(
                                "samples",
                                format!(
                                    "sample {}: {} = {x} is outside its limits [{}, {}]",
                                    k + 1,
                                    c.name,
                                    show(lo, "-inf"),
                                    show(up, "inf")
                                ),
                            )
                            .to_string(),
                        });
                    }
                }
            }
        }
        let model = Model {
            name,
            frames: frame_names
                .map(|name| Frame {
                    name,
                    body: None,
                    pose: Pose::IDENTITY,
                })
                .collect(),
            coordinates,
            parameters,
            gravity,
            warnings,
            notes: Vec::new(),
            system: System::Lagrangian(Box::new(LagrangianSystem {
                file: path.clone(),
                source: self.source.clone(),
                kinetic,
                potential,
                bodies,
                frames,
                samples,
            })),
        };
        Ok((
            model,
            LoadInfo {
                urdf: None,
                description: Some(path.clone()),
                sidecar: false,
                options,
            },
        ))
    }
}

/// `q = 0` (a coordinate whose limits exclude 0 at their midpoint) and six
/// deterministic states spread over each coordinate's limits (or `[−1, 1]` without
/// limits): all inside the limits.
fn default_samples(coordinates: &[Coordinate]) -> Vec<Vec<f64>> {
    let zero = coordinates
        .iter()
        .map(|c| match (c.limits.lower, c.limits.upper) {
            (Some(a), Some(b)) if !(a..=b).contains(&0.0) => 0.5 * (a + b),
            (Some(a), None) if a > 0.0 => a + 1.0,
            (None, Some(b)) if b < 0.0 => b - 1.0,
            _ => 0.0,
        })
        .collect();
    let mut out = vec![zero];
    for k in 1..=6 {
        out.push(
            coordinates
                .iter()
                .enumerate()
                .map(|(i, c)| {
                    // a low-discrepancy point in (0, 1)
                    let u = ((k as f64) * 0.754_877_666 + (i as f64 + 1.0) * 0.569_840_29).fract();
                    let (lo, hi) = match (c.limits.lower, c.limits.upper) {
                        (Some(a), Some(b)) => (a, b),
                        _ => (-1.0, 1.0),
                    };
                    lo + (hi - lo) * (0.05 + 0.9 * u)
                })
                .collect(),
        );
    }
    out
}
