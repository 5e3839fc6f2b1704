//! The generation pipeline every face calls — the CLI, [`crate::Config`] (build scripts)
//! and `#[derive(EulerLagrange)]`:
//!
//! ```text
//! Input ──load──► Model (+ its description) ──derive──► dynamics, barriers, warnings
//!       ──emit──► tokens ──render──► formatted source with its header
//! ```
//!
//! It writes nothing (like prost-build's `generate`): inputs are read through
//! [`crate::input`], and each face maps its own inputs (arguments, builder settings,
//! struct attributes) to a [`Request`] and writes its own outputs.

use std::path::{Path, PathBuf};

use proc_macro2::TokenStream;

use crate::barrier::{derive_barriers, BarrierError, BarrierSpec, SymbolicBarriers};
use crate::derive::derive_all;
use crate::derive::symbolic::{Output, SymbolicDynamics};
use crate::description::{read_any, Description, LoadInfo};
use crate::emit::tree::Form;
use crate::emit::{barrier::barrier_tokens, dynamics_tokens_with, fnv1a, render, EmitOptions};
use crate::model::error::ModelError;
use crate::model::options::ModelOptions;
use crate::model::Model;
use crate::sym::OpCount;

/// Error of a generation run.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The model could not be loaded, or fails its checks.
    #[error(transparent)]
    Model(#[from] ModelError),
    /// A barrier of the description is invalid.
    #[error("{}: {source}", file.display())]
    Barrier {
        /// The description that declares it.
        file: PathBuf,
        /// What is wrong.
        source: Box<BarrierError>,
    },
    /// [`Request::runtime_path`] is not a Rust path.
    #[error("runtime path `{path}` is not a Rust path (such as `::elgen_runtime` or `crate::rt`)")]
    RuntimePath {
        /// The path as given.
        path: String,
    },
    /// The model has no moving joints (every joint fixed or locked), so no dynamics.
    #[error("{}: the model has no coordinates (every joint is fixed or locked): there are no dynamics to generate", file.display())]
    NoCoordinates {
        /// The model's input.
        file: PathBuf,
    },
    /// The regressor was asked for and cannot be derived.
    #[error(transparent)]
    Regressor(#[from] crate::derive::regressor::RegressorError),
    /// Strict mode ([`ModelOptions::with_strict`]) and the run had warnings.
    #[error("{} (an error with --strict)", warnings.join("\n"))]
    Strict {
        /// The warnings.
        warnings: Vec<String>,
    },
}

/// What to generate from.
#[derive(Debug, Clone)]
pub enum Input {
    /// A URDF (its `*.elgen.toml` sidecar picked up) or a description file (`*.toml`).
    File(PathBuf),
    /// A description held in memory (the derive macro builds one from its attributes):
    /// a system defined by its Lagrangian, or, with `urdf`, the sidecar of that URDF.
    Description {
        /// The description.
        description: Box<Description>,
        /// The URDF it describes, if any.
        urdf: Option<PathBuf>,
        /// Whether the description was read from its [`Description::path`] (then that
        /// file is an input of the run).
        from_file: bool,
    },
}

/// One generation run: what to read and how to emit it.
#[derive(Debug, Clone)]
pub struct Request {
    /// The input.
    pub input: Input,
    /// Model options on top of the description's.
    pub options: ModelOptions,
    /// Name of the generated (or the user's) struct; `None`: from the model name.
    pub type_name: Option<String>,
    /// Path of the runtime crate in the generated code.
    pub runtime_path: String,
    /// Define the struct (false: implement the traits for the user's struct).
    pub define_struct: bool,
    /// Emit `impl Default` with the parameters' values.
    pub define_default: bool,
    /// How the header and docs name the input; `None`: the path as given, or its file
    /// name when absolute.
    pub source: Option<String>,
    /// Also emit the joint-torque regressor and its base parameters
    /// ([`crate::emit::regressor`]).
    pub regressor: bool,
    /// With the regressor: armature, viscous and Coulomb friction columns.
    pub friction: bool,
    /// Straight-line or table-driven dynamics for a kinematic tree
    /// ([`crate::emit::tree::Form`]; default: by size).
    pub form: Form,
    /// SIMD batched dynamics (`elgen_runtime::DynamicsBatch`, [`EmitOptions::batch`]).
    pub batch: bool,
    /// The `f32` batched dynamics ([`EmitOptions::batch_f32`]).
    pub batch_f32: bool,
}

impl Request {
    /// A request for the file `path` with default settings (`::elgen_runtime`, the
    /// struct and its `Default` defined).
    pub fn file(path: impl AsRef<Path>) -> Request {
        Request {
            input: Input::File(path.as_ref().to_path_buf()),
            options: ModelOptions::default(),
            type_name: None,
            runtime_path: String::from("::elgen_runtime"),
            define_struct: true,
            define_default: true,
            source: None,
            regressor: false,
            friction: false,
            form: Form::Auto,
            batch: false,
            batch_f32: false,
        }
    }
}

/// One generated model.
#[derive(Debug, Clone)]
pub struct Generated {
    /// The model as loaded.
    pub model: Model,
    /// What was read (URDF, description, effective options).
    pub info: LoadInfo,
    /// The description (a sidecar or the file given), parsed once.
    pub description: Option<Description>,
    /// Name of the generated struct.
    pub type_name: String,
    /// File name of the output (the type name in snake case: `two_link.rs`).
    pub file_name: String,
    /// The dynamics and the barriers as tokens (unformatted; [`Generated::code`] formats
    /// them).
    pub tokens: TokenStream,
    /// Operation counts per output.
    pub op_counts: Vec<(Output, OpCount)>,
    /// Input files read (for `cargo:rerun-if-changed`).
    pub inputs: Vec<PathBuf>,
    /// The emission options used (source name and input hash of the header).
    pub emit_options: EmitOptions,
    /// The barriers of the description (`[[barrier]]`), emitted after the dynamics as
    /// `<Name>Barrier` structs implementing `elgen_runtime::Barrier<N>`.
    pub barriers: Vec<BarrierSpec>,
    /// Warnings (e.g. a barrier's `sqrt` that may not be differentiable), each naming
    /// its file and element.
    pub warnings: Vec<String>,
    /// The regressor, when [`Request::regressor`] asked for it.
    pub regressor: Option<crate::derive::regressor::SymbolicRegressor>,
    /// Whether the dynamics are in the rolled form ([`crate::emit::tree`]); then
    /// [`Generated::op_counts`] is empty (nothing is derived symbolically).
    pub rolled: bool,
    /// The form in one sentence ([`crate::emit::tree::form_note`]).
    pub form_note: String,
}

impl Generated {
    /// The formatted Rust source, header first (what `Config` and the CLI write; the
    /// derive macro hands the tokens to rustc as they are).
    ///
    /// In the rolled form a second comment line after the header names the form.
    pub fn code(&self) -> String {
        let code = render(&self.emit_options, &self.tokens);
        if !self.rolled {
            return code;
        }
        let at = code.find('\n').map_or(code.len(), |i| i + 1);
        format!(
            "{}// elgen: {}.\n{}",
            &code[..at],
            crate::text::comment_text(&self.form_note),
            &code[at..]
        )
    }
}

/// A model as read, before derivation.
struct Loaded {
    model: Model,
    info: LoadInfo,
    description: Option<Description>,
    inputs: Vec<PathBuf>,
}

fn load(input: &Input, options: &ModelOptions) -> Result<Loaded, ModelError> {
    let (model, info, description) = match input {
        Input::File(path) => read_any(path, options)?,
        Input::Description {
            description,
            urdf,
            from_file,
        } => {
            let (model, mut info) = match urdf {
                Some(u) => description.load_model_from(u, options, *from_file)?,
                None => description.load_model(options)?,
            };
            if !from_file {
                info.description = None;
            }
            (model, info, Some((**description).clone()))
        }
    };
    let mut inputs: Vec<PathBuf> = info.urdf.iter().cloned().collect();
    inputs.extend(info.description.clone());
    inputs.extend(info.options.params().map(Path::to_path_buf));
    Ok(Loaded {
        model,
        info,
        description,
        inputs,
    })
}

/// Load a model from a URDF (picking up its `*.elgen.toml` sidecar) or from a description
/// (`*.toml`), with `overrides` applied on top, and check it: a system defined by its
/// Lagrangian is derived once to run its checks (quadratic `T`, `M` symmetric positive
/// definite at the sample states, `G` a gradient).
///
/// # Errors
/// Reading the files, or a failed check.
pub fn load_model(path: &Path, overrides: &ModelOptions) -> Result<(Model, LoadInfo), ModelError> {
    let (model, info, _) = read_any(path, overrides)?;
    if matches!(model.system, crate::model::System::Lagrangian(_)) {
        derive_all(&model)?;
    }
    Ok((model, info))
}

/// A model loaded and checked as [`run`] checks it, without emitting anything (what
/// `elgen info` and `elgen eval` need).
#[derive(Debug, Clone)]
pub struct Checked {
    /// The model.
    pub model: Model,
    /// What was read.
    pub info: LoadInfo,
    /// The description, if any.
    pub description: Option<Description>,
    /// The barriers of the description, derived.
    pub barriers: Option<SymbolicBarriers>,
    /// The model's and the barriers' warnings.
    pub warnings: Vec<String>,
}

/// Load `path` and run every check [`run`] runs — a Lagrangian system's checks, the
/// description's barriers (expressions, frames, relative degree, gains), strict mode —
/// without deriving a kinematic tree's dynamics or emitting code.
///
/// # Errors
/// As [`run`].
pub fn check(path: &Path, options: &ModelOptions) -> Result<Checked, Error> {
    let (model, info, description) = read_any(path, options)?;
    if matches!(model.system, crate::model::System::Lagrangian(_)) {
        derive_all(&model)?;
    }
    let mut warnings: Vec<String> = model.warnings.iter().map(|w| w.to_string()).collect();
    let (_, barriers) = barriers(&model, description.as_ref(), &mut warnings)?;
    if options.strict() && !warnings.is_empty() {
        return Err(Error::Strict { warnings });
    }
    Ok(Checked {
        model,
        info,
        description,
        barriers,
        warnings,
    })
}

/// The input named in a header: relative paths as given, absolute ones by file name.
fn display_source(path: &Path) -> String {
    let shown = if path.is_absolute() {
        path.file_name().map(PathBuf::from).unwrap_or_default()
    } else {
        path.to_path_buf()
    };
    shown.to_string_lossy().replace('\\', "/")
}

/// A hash of the input files (FNV-1a of their texts, each followed by a NUL byte).
fn source_hash(inputs: &[PathBuf], options: &ModelOptions) -> Result<u64, ModelError> {
    let policy = options.input_policy();
    let mut bytes = Vec::new();
    for f in inputs {
        bytes.extend_from_slice(crate::input::read_text(f, &policy)?.as_bytes());
        bytes.push(0);
    }
    Ok(fnv1a(&bytes))
}

/// The barriers of a description, derived, and their warnings.
fn barriers(
    model: &Model,
    description: Option<&Description>,
    warnings: &mut Vec<String>,
) -> Result<(Vec<BarrierSpec>, Option<SymbolicBarriers>), Error> {
    let specs = match description {
        Some(d) => crate::barrier::specs(d, model)?,
        None => Vec::new(),
    };
    if specs.is_empty() {
        return Ok((specs, None));
    }
    let file = description.map(|d| d.path.clone()).unwrap_or_default();
    let sb = derive_barriers(model, &specs).map_err(|source| Error::Barrier {
        file: file.clone(),
        source: Box::new(source),
    })?;
    for b in &sb.barriers {
        for w in &b.warnings {
            warnings.push(format!(
                "{}: barrier `{}`: {w}",
                file.display(),
                b.spec.name
            ));
        }
    }
    Ok((specs, Some(sb)))
}

/// Run the pipeline: load, derive, emit, render.
///
/// # Errors
/// Loading or checking the model, or an invalid barrier.
///
/// ```
/// use elgen::pipeline::{run, Request};
/// let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../robots/two_link.urdf");
/// let g = run(&Request::file(&path))?;
/// assert_eq!(g.type_name, "TwoLink");
/// assert!(g.code().starts_with("// @generated by elgen"));
/// # Ok::<(), elgen::pipeline::Error>(())
/// ```
pub fn run(request: &Request) -> Result<Generated, Error> {
    run_with_progress(request, &mut |_| {})
}

/// [`run`], calling `stage` with the name of each stage as it starts (loading, each
/// stage of the derivation, the barriers, the emission of each function, the operation
/// counts): the command line shows them when a run takes longer than a second.
///
/// # Errors
/// As [`run`].
pub fn run_with_progress(
    request: &Request,
    stage: &mut dyn FnMut(&str),
) -> Result<Generated, Error> {
    if syn::parse_str::<syn::Path>(&request.runtime_path).is_err() {
        return Err(Error::RuntimePath {
            path: request.runtime_path.clone(),
        });
    }
    stage("loading the model");
    let Loaded {
        model,
        info,
        description,
        inputs,
    } = load(&request.input, &request.options)?;
    if model.dof() == 0 {
        let file = info.urdf.clone().or_else(|| info.description.clone());
        return Err(Error::NoCoordinates {
            file: file.unwrap_or_default(),
        });
    }
    let rolled = request.form.rolled_for(&model);
    let sd: Option<SymbolicDynamics> = if rolled {
        None
    } else {
        Some(crate::derive::derive_all_with(&model, stage)?)
    };
    stage("barriers");
    let mut warnings: Vec<String> = model.warnings.iter().map(|w| w.to_string()).collect();
    let (barrier_specs, sb) = barriers(&model, description.as_ref(), &mut warnings)?;
    if request.options.strict() && !warnings.is_empty() {
        return Err(Error::Strict { warnings });
    }
    let type_name = request
        .type_name
        .clone()
        .unwrap_or_else(|| crate::naming::type_name(&model.name));
    let mut source = match (&request.source, &request.input) {
        (Some(s), _) => s.clone(),
        (None, Input::File(path)) => display_source(path),
        (None, Input::Description { description, .. }) => display_source(&description.path),
    };
    if let Some(p) = info.options.params() {
        source = format!("{source} with parameters {}", display_source(p));
    }
    let emit_options = EmitOptions {
        source,
        source_hash: source_hash(&inputs, &request.options)?,
        type_name: Some(type_name.clone()),
        runtime_path: request.runtime_path.clone(),
        define_struct: request.define_struct,
        define_default: request.define_default,
        batch: request.batch,
        batch_f32: request.batch_f32,
    };
    let mut tokens = match &sd {
        Some(sd) => {
            stage("counting the statements to emit");
            let statements = crate::emit::statement_count(sd);
            let limit = crate::emit::statement_limit();
            if statements > limit {
                return Err(Error::Model(ModelError::TooLarge {
                    model: crate::text::comment_text(&model.name),
                    reason: format!(
                        "its generated dynamics would have about {statements} statements, more than \
                         the {limit} elgen emits (the budget, set by the environment variable {}: \
                         emission holds about 3 KB a statement; rustc would take hours on such a file)",
                        crate::emit::STATEMENT_LIMIT_VAR
                    ),
                }));
            }
            dynamics_tokens_with(&model, sd, &emit_options, stage)
        }
        None => {
            stage("emit the tables");
            crate::emit::rolled_dynamics_tokens(&model, &emit_options)
        }
    };
    if let Some(sb) = &sb {
        stage("emit barriers");
        tokens.extend(barrier_tokens(&model, sb, &emit_options));
    }
    let regressor = if request.regressor || request.friction {
        stage("regressor and base parameters");
        let sr = crate::derive::regressor::derive_regressor(&model, request.friction)?;
        stage("emit regressor");
        tokens.extend(crate::emit::regressor::regressor_tokens(
            &model,
            &sr,
            &emit_options,
        ));
        Some(sr)
    } else {
        None
    };
    stage("operation counts");
    let op_counts = match &sd {
        Some(sd) => Output::ALL.iter().map(|&o| (o, sd.op_count(o))).collect(),
        None => Vec::new(),
    };
    let form_note = crate::emit::tree::form_note(&model, request.form);
    Ok(Generated {
        file_name: format!("{}.rs", crate::naming::snake_case(&type_name)),
        type_name,
        tokens,
        op_counts,
        inputs,
        emit_options,
        barriers: barrier_specs,
        warnings,
        regressor,
        rolled,
        form_note,
        model,
        info,
        description,
    })
}
