//! Inertial parameters read from a file (`--params FILE`,
//! [`ModelOptions::with_params`](super::ModelOptions::with_params), `Config::params`):
//! the `[[parameter]]` tables that `elgen identify` writes replace the URDF's values of
//! the bodies and joints they name.
//!
//! ```toml
//! [[parameter]]
//! column = "forearm_link.m"     # a regressor column (docs/identification.md)
//! value = 2.275
//! ```
//!
//! A body's ten parameters (`m, mcx, mcy, mcz, Ixx, Ixy, Iyy, Ixz, Iyz, Izz`: mass, first
//! moment, rotational inertia about the body frame's origin in the body frame's axes) are
//! given all or none; they become one inertial with the centre of mass `c = h/m` and the
//! inertia about it `I_c = I_o − m(cᵀc 1 − c cᵀ)`, which reproduces them exactly for any
//! nonzero mass, so the model's `M`, `C`, `G` and `τ` are those of the parameters as
//! given. `<joint>.armature` sets a joint's armature. Friction columns (`.viscous`,
//! `.coulomb`) are read and reported, not used: elgen's models have no friction term.
//! Parameters that are not physically consistent (negative mass, an inertia about the
//! centre of mass that is not positive semi-definite or violates the triangle
//! inequality, a negative armature) are warnings naming the file and line (errors with
//! `--strict`). Other keys of the file (the base parameters, the fit's statistics) are
//! not read.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use super::error::{Column, Line, ModelError};
use super::urdf::check_inertia;
use super::{Drive, Inertial, Model, Pose, System, Value, Warning, WarningKind};
use crate::derive::regressor::BODY_PARAMETERS;

/// One `[[parameter]]` table: a regressor column and its value.
#[derive(Debug, Clone, PartialEq)]
pub struct Entry {
    /// The column's name, e.g. `link3.mcx`, `joint2.armature`.
    pub column: String,
    /// Its value (SI units: kg, kg m, kg m², N m s/rad, N m).
    pub value: f64,
    /// 1-based line and column of the entry's `column` key.
    pub at: (u32, u32),
}

/// The parameters of a file, in its order.
#[derive(Debug, Clone, PartialEq)]
pub struct ParameterFile {
    /// The file, as named.
    pub path: PathBuf,
    /// Its entries.
    pub entries: Vec<Entry>,
}

#[derive(serde::Deserialize)]
struct Raw {
    #[serde(default)]
    parameter: Option<Vec<RawEntry>>,
}

#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct RawEntry {
    column: toml::Spanned<String>,
    value: toml::Spanned<toml::Value>,
    /// `elgen identify` writes the standard deviation beside a value (not read).
    #[serde(default)]
    #[allow(dead_code)]
    std: Option<toml::Value>,
}

fn error(path: &Path, at: Option<(u32, u32)>, message: String) -> ModelError {
    ModelError::Description {
        file: path.to_path_buf(),
        line: Line(at.map(|a| a.0)),
        column: Column(at.map(|a| a.1)),
        key: None,
        message,
    }
}

fn position(text: &str, offset: usize) -> (u32, u32) {
    (
        crate::description::locate::locate(text, offset).0,
        crate::description::locate::column_of(text, offset),
    )
}

impl ParameterFile {
    /// Reads `path` under `policy` (see [`crate::input`]).
    ///
    /// # Errors
    /// The file cannot be read, is not TOML, has no `[[parameter]]` table, or an entry
    /// lacks `column` or `value`, has another key, a value that is not a finite number,
    /// or repeats a column.
    pub fn read(path: &Path, policy: &crate::input::InputPolicy) -> Result<Self, ModelError> {
        let text = crate::input::read_text(path, policy)?;
        Self::from_str(&text, path)
    }

    /// Parses parameter-file text; `path` names it in messages.
    ///
    /// # Errors
    /// As [`ParameterFile::read`].
    pub fn from_str(text: &str, path: &Path) -> Result<Self, ModelError> {
        let raw: Raw = toml::from_str(text).map_err(|e| {
            let at = e.span().map(|s| position(text, s.start));
            error(path, at, e.message().trim().replace('\n', ": "))
        })?;
        let Some(raw) = raw.parameter.filter(|p| !p.is_empty()) else {
            return Err(error(
                path,
                None,
                "no [[parameter]] tables: a parameter file gives `column` and `value` for \
                 each regressor column it sets (what `elgen identify --out` writes)"
                    .into(),
            ));
        };
        let mut seen: BTreeMap<String, (u32, u32)> = BTreeMap::new();
        let mut entries = Vec::with_capacity(raw.len());
        for r in raw {
            let at = position(text, r.column.span().start);
            let column = r.column.into_inner();
            let value = match r.value.get_ref() {
                toml::Value::Float(v) => *v,
                toml::Value::Integer(v) => *v as f64,
                other => {
                    return Err(error(
                        path,
                        Some(position(text, r.value.span().start)),
                        format!("`{column}`: value {other} is not a number"),
                    ))
                }
            };
            if !value.is_finite() {
                return Err(error(
                    path,
                    Some(position(text, r.value.span().start)),
                    format!("`{column}`: value {value} is not finite"),
                ));
            }
            if let Some(first) = seen.insert(column.clone(), at) {
                return Err(error(
                    path,
                    Some(at),
                    format!(
                        "column `{column}` is given twice (first at line {})",
                        first.0
                    ),
                ));
            }
            entries.push(Entry { column, value, at });
        }
        Ok(ParameterFile {
            path: path.to_path_buf(),
            entries,
        })
    }

    /// Sets the parameters in `model` (see the [module docs](self)); physically
    /// inconsistent values become [`Model::warnings`], what was set a [`Model::notes`]
    /// line.
    ///
    /// # Errors
    /// A model given by its Lagrangian (no inertial parameters); a column naming no body,
    /// moving joint or coordinate of the model, or no known quantity; a body given only
    /// some of its ten parameters; a first moment without mass; a body that merges
    /// several links some of whose parameters `--symbolic` keeps as runtime parameters.
    /// (A body of one link with symbolic parameters keeps them, the file's values
    /// becoming their defaults.)
    pub fn apply(&self, model: &mut Model) -> Result<(), ModelError> {
        let path = &self.path;
        let coordinates: Vec<String> = model.coordinates.iter().map(|c| c.name.clone()).collect();
        let Model {
            name: model_name,
            system,
            parameters,
            ..
        } = &mut *model;
        let System::Tree(bodies) = system else {
            return Err(error(
                path,
                None,
                format!(
                    "model `{model_name}` is defined by its Lagrangian: it has no inertial \
                     parameters to set"
                ),
            ));
        };
        // per body: its ten values and the position of the first one given
        type Given = ([Option<f64>; 10], (u32, u32));
        let mut inertial: BTreeMap<usize, Given> = BTreeMap::new();
        let mut armature: Vec<(usize, f64, (u32, u32))> = Vec::new();
        let mut friction = 0usize;
        for e in &self.entries {
            let bad = |message: String| error(path, Some(e.at), message);
            let Some((name, what)) = e.column.rsplit_once('.') else {
                return Err(bad(format!(
                    "column `{}`: expected NAME.QUANTITY (a body's m, mcx, mcy, mcz, Ixx, Ixy, \
                     Iyy, Ixz, Iyz, Izz; a joint's armature; a coordinate's viscous or coulomb)",
                    e.column
                )));
            };
            if let Some(k) = BODY_PARAMETERS.iter().position(|p| *p == what) {
                let Some(b) = bodies.iter().position(|b| b.name == name) else {
                    let names: Vec<&str> = bodies.iter().map(|b| b.name.as_str()).collect();
                    return Err(bad(format!(
                        "column `{}`: model `{}` has no moving body `{name}` (its bodies: {})",
                        e.column,
                        model_name,
                        names.join(", ")
                    )));
                };
                let slot = inertial.entry(b).or_insert(([None; 10], e.at));
                slot.0[k] = Some(e.value);
            } else if what == "armature" {
                let Some(b) = bodies
                    .iter()
                    .position(|b| b.joint == name && !matches!(b.drive, Drive::Locked(_)))
                else {
                    return Err(bad(format!(
                        "column `{}`: model `{}` has no moving joint `{name}`",
                        e.column, model_name
                    )));
                };
                armature.push((b, e.value, e.at));
            } else if what == "viscous" || what == "coulomb" {
                if !coordinates.iter().any(|c| c == name) {
                    return Err(bad(format!(
                        "column `{}`: model `{}` has no coordinate `{name}`",
                        e.column, model_name
                    )));
                }
                friction += 1;
            } else {
                return Err(bad(format!(
                    "column `{}`: unknown quantity `{what}` (a body's m, mcx, mcy, mcz, Ixx, \
                     Ixy, Iyy, Ixz, Iyz, Izz; a joint's armature; a coordinate's viscous or \
                     coulomb)",
                    e.column
                )));
            }
        }
        let mut warnings = Vec::new();
        for (&b, (values, at)) in &inertial {
            let body = &mut bodies[b];
            let missing: Vec<&str> = BODY_PARAMETERS
                .iter()
                .zip(values)
                .filter(|(_, v)| v.is_none())
                .map(|(p, _)| *p)
                .collect();
            if !missing.is_empty() {
                return Err(error(
                    path,
                    Some(*at),
                    format!(
                        "body `{}`: {} missing; give all ten parameters of a body \
                         (m, mcx, mcy, mcz, Ixx, Ixy, Iyy, Ixz, Iyz, Izz) or none",
                        body.name,
                        missing
                            .iter()
                            .map(|p| format!("`{}.{p}`", body.name))
                            .collect::<Vec<_>>()
                            .join(", ")
                    ),
                ));
            }
            let symbolic = body.inertials.iter().any(|i| {
                matches!(i.mass, Value::Param(_))
                    || i.inertia.iter().any(|v| matches!(v, Value::Param(_)))
            });
            if symbolic && body.inertials.len() > 1 {
                return Err(error(
                    path,
                    Some(*at),
                    format!(
                        "body `{}` merges links {} and some of their inertial parameters are \
                         kept symbolic (--symbolic): a parameter file cannot set them",
                        body.name,
                        body.inertials
                            .iter()
                            .map(|i| i.link.as_str())
                            .collect::<Vec<_>>()
                            .join(", ")
                    ),
                ));
            }
            let p: Vec<f64> = values.iter().map(|v| v.unwrap_or(0.0)).collect();
            let (m, h) = (p[0], [p[1], p[2], p[3]]);
            let i_o = [[p[4], p[5], p[7]], [p[5], p[6], p[8]], [p[7], p[8], p[9]]];
            let scale = p.iter().fold(0.0f64, |a, v| a.max(v.abs()));
            let c = if m != 0.0 {
                h.map(|x| x / m)
            } else if h.iter().all(|x| x.abs() <= 1e-12 * scale.max(1.0)) {
                [0.0; 3]
            } else {
                return Err(error(
                    path,
                    Some(*at),
                    format!(
                        "body `{}`: mass 0 with first moment {:?}: no rigid body has it",
                        body.name, h
                    ),
                ));
            };
            let cc: f64 = c.iter().map(|x| x * x).sum();
            let mut i_c = [[0.0; 3]; 3];
            for r in 0..3 {
                for s in 0..3 {
                    let shift = m * (if r == s { cc } else { 0.0 } - c[r] * c[s]);
                    i_c[r][s] = i_o[r][s] - shift;
                }
            }
            let tensor = [
                i_c[0][0], i_c[0][1], i_c[0][2], i_c[1][1], i_c[1][2], i_c[2][2],
            ];
            let mut reasons = Vec::new();
            if m < 0.0 {
                reasons.push(format!("negative mass {m:.3e}"));
            }
            if let Err(r) = check_inertia(tensor) {
                reasons.push(format!("inertia about the centre of mass {r}"));
            }
            if !reasons.is_empty() {
                warnings.push(Warning {
                    kind: WarningKind::Inertia,
                    message: format!(
                        "{}:{}: body `{}`: the parameters are not physically consistent: {} \
                         (`elgen identify --consistent` fits parameters that are)",
                        path.display(),
                        at.0,
                        body.name,
                        reasons.join("; ")
                    ),
                });
            }
            // a symbolic quantity keeps its runtime parameter, with the value as default
            let mut set = |old: Option<Value>, v: f64| match old {
                Some(Value::Param(i)) => {
                    parameters[i].default = v;
                    Value::Param(i)
                }
                _ => Value::Const(v),
            };
            let old = body.inertials.first().cloned();
            let mass = set(old.as_ref().map(|i| i.mass), m);
            let mut inertia = [Value::Const(0.0); 6];
            for (k, slot) in inertia.iter_mut().enumerate() {
                *slot = set(old.as_ref().map(|i| i.inertia[k]), tensor[k]);
            }
            body.inertials = vec![Inertial {
                link: old.map_or_else(|| body.name.clone(), |i| i.link),
                pose: Pose {
                    rotation: Pose::IDENTITY.rotation,
                    translation: c,
                },
                mass,
                inertia,
            }];
        }
        for &(b, v, at) in &armature {
            let body = &mut bodies[b];
            if v < 0.0 {
                warnings.push(Warning {
                    kind: WarningKind::Inertia,
                    message: format!(
                        "{}:{}: joint `{}`: negative armature {v:.3e} is not physically consistent",
                        path.display(),
                        at.0,
                        body.joint
                    ),
                });
            }
            match body.armature {
                Value::Param(i) => parameters[i].default = v,
                Value::Const(_) => body.armature = Value::Const(v),
            }
        }
        let mut note = format!(
            "{}: inertial parameters of {} bodies and {} armatures set from it",
            path.display(),
            inertial.len(),
            armature.len()
        );
        if friction > 0 {
            note.push_str(&format!(
                "; its {friction} friction parameters are not used (the generated dynamics \
                 has no friction term)"
            ));
        }
        model.notes.push(note);
        model.warnings.extend(warnings);
        Ok(())
    }
}
