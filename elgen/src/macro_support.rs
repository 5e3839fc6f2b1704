//! The library side of `#[derive(EulerLagrange)]` (crate `elgen-macros`): the macro parses
//! the attributes into a [`StructSpec`] and calls [`expand`]; everything else — reading
//! the URDF or building the description, derivation, checks, emission — is the same code
//! the CLI and [`crate::Config`] run.
//!
//! ```
//! use elgen::macro_support::{expand, Field, StructSpec, System};
//! use elgen::description::{BodyEntry, CoordinateEntry, Description};
//!
//! let mut d = Description::default();
//! d.coordinates = vec![CoordinateEntry::Name("theta".into())];
//! d.bodies = vec![BodyEntry {
//!     name: "bob".into(),
//!     mass: "m".into(),
//!     position: vec!["l*sin(theta)".into(), "0".into(), "-l*cos(theta)".into()],
//!     rotation: vec![],
//!     inertia: None,
//! }];
//! let spec = StructSpec {
//!     type_name: "Pendulum".into(),
//!     fields: vec![Field::new("m", Some(1.0)), Field::new("l", Some(0.5))],
//!     system: System::Description(Box::new(d)),
//!     manifest_dir: ".".into(),
//!     define_default: true,
//!     runtime_path: "::elgen_runtime".into(),
//!     strict: false,
//!     batch: false,
//!     batch_f32: false,
//! };
//! let out = expand(&spec).unwrap();
//! assert!(out.tokens.to_string().contains("Dynamics < 1 > for Pendulum"));
//! ```

use std::collections::BTreeSet;
use std::path::PathBuf;

use proc_macro2::TokenStream;

use crate::barrier::BarrierError;
use crate::description::{Description, ParameterEntry};
use crate::model::error::ModelError;
use crate::model::options::ModelOptions;
use crate::model::Model;
use crate::naming::identifier as sanitize;
use crate::pipeline::{run, Input, Request};

/// One field of the user's struct (a runtime parameter).
#[derive(Debug, Clone, PartialEq)]
pub struct Field {
    /// Field name.
    pub name: String,
    /// `#[elgen(default = …)]`.
    pub default: Option<f64>,
    /// The field's doc comment.
    pub doc: Option<String>,
}

impl Field {
    /// A field without doc.
    pub fn new(name: &str, default: Option<f64>) -> Field {
        Field {
            name: name.into(),
            default,
            doc: None,
        }
    }
}

/// Where the system comes from.
#[derive(Debug, Clone, PartialEq)]
pub enum System {
    /// A URDF (relative to the manifest directory), with its sidecar if any; the struct's
    /// fields choose which inertial parameters stay symbolic (`link1_mass`,
    /// `link1_ixx`…`link1_izz` for the whole inertia, `joint1_armature`), replacing the
    /// sidecar's `[parameters] symbolic`. `barriers` given in the attribute are added
    /// to the sidecar's.
    Urdf {
        /// The path as written.
        path: PathBuf,
        /// Extra `[[barrier]]` entries.
        barriers: Vec<crate::description::BarrierEntry>,
        /// Options on top of the sidecar's (gravity, locked joints, mimic mode).
        options: Box<ModelOptions>,
    },
    /// A system defined by its Lagrangian; `parameters` are filled from the fields.
    Description(Box<Description>),
}

/// What the macro hands to [`expand`].
#[derive(Debug, Clone, PartialEq)]
pub struct StructSpec {
    /// The struct's name.
    pub type_name: String,
    /// Its `f64` fields, in order.
    pub fields: Vec<Field>,
    /// The system.
    pub system: System,
    /// `CARGO_MANIFEST_DIR` of the crate being compiled.
    pub manifest_dir: PathBuf,
    /// Emit `impl Default` with the parameter defaults.
    pub define_default: bool,
    /// Path of the runtime crate (`::elgen_runtime`).
    pub runtime_path: String,
    /// Every warning is an error (`#[elgen(strict)]`).
    pub strict: bool,
    /// SIMD batched dynamics (`#[elgen(batch)]`, [`crate::Config::batch`]).
    pub batch: bool,
    /// The `f32` batched dynamics (`#[elgen(batch_f32)]`, [`crate::Config::batch_f32`]).
    pub batch_f32: bool,
}

/// The expansion.
#[derive(Debug, Clone)]
pub struct Expansion {
    /// The items (impls of `Dynamics`, barrier structs named `<Struct><Name>Barrier`).
    pub tokens: TokenStream,
    /// Files read (the macro makes rustc track them with `include_bytes!`).
    pub inputs: Vec<PathBuf>,
    /// Warnings of the run (the pipeline's), each naming its file and element.
    pub warnings: Vec<String>,
}

/// Why the expansion failed; [`ExpandError::key`] tells the macro where to point.
#[derive(Debug, thiserror::Error)]
pub enum ExpandError {
    /// Loading or checking the model failed.
    #[error("{0}")]
    Model(#[from] ModelError),
    /// A barrier is invalid.
    #[error("{0}")]
    Barrier(Box<BarrierError>),
    /// The `runtime` attribute is not a Rust path.
    #[error("`{0}` is not a Rust path (such as `::elgen_runtime` or `crate::rt`)")]
    RuntimePath(String),
    /// The model has no coordinates: every joint is fixed or locked.
    #[error("the model has no coordinates (every joint is fixed or locked): there are no dynamics to generate")]
    NoCoordinates,
    /// Strict mode and the run had warnings.
    #[error("{} (an error in strict mode)", .0.join("; "))]
    Strict(Vec<String>),
    /// The regressor could not be derived.
    #[error("{0}")]
    Regressor(crate::derive::regressor::RegressorError),
    /// A field does not fit the model.
    #[error("field `{field}`: {message}")]
    Field {
        /// The field.
        field: String,
        /// What is wrong.
        message: String,
    },
}

impl From<crate::pipeline::Error> for ExpandError {
    fn from(e: crate::pipeline::Error) -> Self {
        match e {
            crate::pipeline::Error::Model(m) => ExpandError::Model(m),
            crate::pipeline::Error::Barrier { source, .. } => ExpandError::Barrier(source),
            crate::pipeline::Error::Strict { warnings } => ExpandError::Strict(warnings),
            crate::pipeline::Error::NoCoordinates { .. } => ExpandError::NoCoordinates,
            crate::pipeline::Error::RuntimePath { path } => ExpandError::RuntimePath(path),
            crate::pipeline::Error::Regressor(r) => ExpandError::Regressor(r),
        }
    }
}

impl ExpandError {
    /// The element at fault: a description key (`lagrangian.T`, `body.bob.mass`,
    /// `coordinates`, `urdf`), `barrier.<name>`, or `field.<name>`.
    pub fn key(&self) -> Option<String> {
        match self {
            ExpandError::Model(ModelError::Description { key, .. }) => key.clone(),
            ExpandError::Model(ModelError::Read(_)) => Some("urdf".into()),
            ExpandError::Model(_) => Some("urdf".into()),
            ExpandError::Barrier(b) => Some(format!("barrier.{}", b.name())),
            ExpandError::Field { field, .. } => Some(format!("field.{field}")),
            ExpandError::RuntimePath(_) => Some("runtime".into()),
            ExpandError::Strict(_) | ExpandError::NoCoordinates | ExpandError::Regressor(_) => None,
        }
    }

    /// The message without the file prefix the CLI shows (the macro points at the
    /// attribute instead).
    pub fn message(&self) -> String {
        match self {
            ExpandError::Model(ModelError::Description { message, .. }) => {
                message.trim_start_matches('\n').to_string()
            }
            other => other.to_string(),
        }
    }
}

/// The symbolic-parameter selector that makes parameter `name` of a URDF model.
fn selector_for(model: &Model, name: &str) -> Option<(String, Vec<String>)> {
    const COMPONENTS: [&str; 6] = ["ixx", "ixy", "ixz", "iyy", "iyz", "izz"];
    for f in &model.frames {
        let l = &f.name;
        if sanitize(&format!("{l}_mass")) == name {
            return Some((format!("{l}.mass"), vec![name.to_string()]));
        }
        let all: Vec<String> = COMPONENTS
            .iter()
            .map(|c| sanitize(&format!("{l}_{c}")))
            .collect();
        if all.iter().any(|x| x == name) {
            return Some((format!("{l}.inertia"), all));
        }
    }
    for b in model.bodies() {
        if sanitize(&format!("{}_armature", b.joint)) == name {
            return Some((format!("{}.armature", b.joint), vec![name.to_string()]));
        }
    }
    None
}

/// Derive and emit the system of `spec` for the user's struct.
pub fn expand(spec: &StructSpec) -> Result<Expansion, ExpandError> {
    let mut seen = BTreeSet::new();
    for f in &spec.fields {
        if !seen.insert(f.name.as_str()) {
            return Err(ExpandError::Field {
                field: f.name.clone(),
                message: "duplicate field".into(),
            });
        }
    }
    let (input, options) = match &spec.system {
        System::Urdf {
            path,
            barriers,
            options,
        } => {
            let full = spec.manifest_dir.join(path);
            if !full.is_file() {
                return Err(ModelError::Description {
                    file: path.clone(),
                    line: crate::model::error::Line(None),
                    column: crate::model::error::Column(None),
                    key: Some("urdf".into()),
                    message: format!(
                        "URDF file not found: `{}` (paths are relative to the crate's \
                         manifest directory, CARGO_MANIFEST_DIR)",
                        path.display()
                    ),
                }
                .into());
            }
            if let Some(f) = spec.fields.iter().find(|f| f.default.is_some()) {
                return Err(ExpandError::Field {
                    field: f.name.clone(),
                    message: "a URDF model takes its parameter values from the URDF; remove \
                              `default`"
                        .into(),
                });
            }
            let side = crate::description::sidecar_path(&full);
            let found = crate::description::sidecar_of(&full, &options.input_policy())?;
            let has_sidecar = found.is_some();
            let mut d = found.unwrap_or_else(|| Description {
                path: side.clone(),
                ..Description::default()
            });
            d.barriers.extend(barriers.iter().cloned());
            d.parameters.symbolic.clear();
            let overrides = (**options).clone();
            // first without symbolic parameters, to map the fields to selectors
            let (plain, _) = d.load_model_from(&full, &overrides, has_sidecar)?;
            let mut selectors: Vec<String> = Vec::new();
            let mut wanted: BTreeSet<String> = BTreeSet::new();
            for f in &spec.fields {
                let Some((sel, names)) = selector_for(&plain, &f.name) else {
                    let links: Vec<String> = plain
                        .frames
                        .iter()
                        .take(4)
                        .map(|l| format!("{}_mass", sanitize(&l.name)))
                        .collect();
                    return Err(ExpandError::Field {
                        field: f.name.clone(),
                        message: format!(
                            "not a parameter of the URDF: fields are LINK_mass, \
                             LINK_ixx … LINK_izz (all six) or JOINT_armature, e.g. {}",
                            links.join(", ")
                        ),
                    });
                };
                if !selectors.contains(&sel) {
                    selectors.push(sel);
                }
                wanted.extend(names);
            }
            for w in &wanted {
                if !spec.fields.iter().any(|f| &f.name == w) {
                    return Err(ExpandError::Field {
                        field: w.clone(),
                        message: "missing: an inertia is symbolic as a whole, so all six \
                                  components need a field"
                            .into(),
                    });
                }
            }
            d.parameters.symbolic = selectors;
            (
                Input::Description {
                    description: Box::new(d),
                    urdf: Some(full),
                    from_file: has_sidecar,
                },
                overrides,
            )
        }
        System::Description(d) => {
            let mut d = (**d).clone();
            d.parameters.values = spec
                .fields
                .iter()
                .map(|f| {
                    let value = f.default.ok_or_else(|| ExpandError::Field {
                        field: f.name.clone(),
                        message: "needs a default value: #[elgen(default = …)]".into(),
                    })?;
                    Ok(ParameterEntry {
                        name: f.name.clone(),
                        value,
                        doc: f.doc.clone(),
                    })
                })
                .collect::<Result<_, ExpandError>>()?;
            if d.name.is_none() {
                d.name = Some(spec.type_name.clone());
            }
            (
                Input::Description {
                    description: Box::new(d),
                    urdf: None,
                    from_file: false,
                },
                ModelOptions::new(),
            )
        }
    };
    let options = options.with_strict(spec.strict);
    let g = run(&Request {
        input,
        options,
        type_name: Some(spec.type_name.clone()),
        runtime_path: spec.runtime_path.clone(),
        define_struct: false,
        define_default: spec.define_default,
        source: Some(format!("#[derive(EulerLagrange)] on {}", spec.type_name)),
        regressor: false,
        friction: false,
        form: crate::emit::tree::Form::Auto,
        batch: spec.batch,
        batch_f32: spec.batch_f32,
    })?;
    Ok(Expansion {
        tokens: g.tokens,
        inputs: g.inputs,
        warnings: g.warnings,
    })
}
