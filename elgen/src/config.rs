//! The build-script face of the generator, the way prost-build works:
//!
//! ```no_run
//! // build.rs
//! fn main() -> Result<(), elgen::Error> {
//!     elgen::Config::new().model("robots/two_link.urdf").generate()?;
//!     Ok(())
//! }
//! ```
//! and in the crate: `include!(concat!(env!("OUT_DIR"), "/two_link.rs"));`, which
//! defines `pub struct TwoLink` implementing `elgen_runtime::Dynamics<2>`.
//!
//! It maps its settings to [`crate::pipeline::Request`]s and writes what the pipeline
//! returns: one file per model, `cargo:rerun-if-changed` for every input and
//! `cargo:warning` for every warning.

use std::path::{Path, PathBuf};

use crate::model::error::ModelError;
use crate::model::options::ModelOptions;
use crate::pipeline::{run, Generated, Input, Request};

/// Error of [`Config::generate`]: generating a model, or writing it.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The model could not be loaded, fails its checks, or has an invalid barrier.
    #[error(transparent)]
    Generate(#[from] crate::pipeline::Error),
    /// An output could not be written.
    #[error("{}: cannot write: {source}", path.display())]
    Write {
        /// The file or directory.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// No output directory was set and `OUT_DIR` is not in the environment (not a build
    /// script).
    #[error(
        "no output directory: call Config::out_dir or run from a build script (OUT_DIR unset)"
    )]
    NoOutDir,
}

impl From<ModelError> for Error {
    fn from(e: ModelError) -> Self {
        Error::Generate(e.into())
    }
}

/// Builder for a generation run (see the module docs).
#[derive(Debug, Clone)]
pub struct Config {
    models: Vec<(PathBuf, Option<String>)>,
    options: ModelOptions,
    out_dir: Option<PathBuf>,
    runtime_path: String,
    cargo_metadata: bool,
    input: crate::input::InputPolicy,
    strict: bool,
    regressor: bool,
    friction: bool,
    params: Option<PathBuf>,
    form: crate::emit::tree::Form,
    batch: bool,
    batch_f32: bool,
}

impl Default for Config {
    fn default() -> Self {
        Config::new()
    }
}

impl Config {
    /// An empty configuration.
    pub fn new() -> Self {
        Config {
            models: Vec::new(),
            options: ModelOptions::default(),
            out_dir: None,
            runtime_path: String::from("::elgen_runtime"),
            cargo_metadata: true,
            input: crate::input::InputPolicy::default(),
            strict: false,
            regressor: false,
            friction: false,
            params: None,
            form: crate::emit::tree::Form::Auto,
            batch: false,
            batch_f32: false,
        }
    }

    /// Add a model: a URDF (with its sidecar, if any) or a description.
    pub fn model(&mut self, path: impl AsRef<Path>) -> &mut Self {
        self.models.push((path.as_ref().to_path_buf(), None));
        self
    }

    /// Add a model whose generated struct is called `type_name`.
    pub fn model_as(&mut self, path: impl AsRef<Path>, type_name: &str) -> &mut Self {
        self.models
            .push((path.as_ref().to_path_buf(), Some(type_name.to_string())));
        self
    }

    /// Model options applied on top of each description (locked joints, mimic mode,
    /// gravity, …).
    pub fn options(&mut self, options: ModelOptions) -> &mut Self {
        self.options = options;
        self
    }

    /// Inertial parameters from a file (what `elgen identify --out` writes) in place of
    /// the URDF's values, for every model of this configuration
    /// ([`ModelOptions::with_params`]; see [`crate::model::params`]). The file is an
    /// input: `cargo:rerun-if-changed` names it and the generated header stamps it.
    pub fn params(&mut self, path: impl AsRef<Path>) -> &mut Self {
        self.params = Some(path.as_ref().to_path_buf());
        self
    }

    /// Output directory (default: `OUT_DIR`).
    pub fn out_dir(&mut self, dir: impl AsRef<Path>) -> &mut Self {
        self.out_dir = Some(dir.as_ref().to_path_buf());
        self
    }

    /// Path of the runtime crate in generated code (default `::elgen_runtime`).
    pub fn runtime_path(&mut self, path: &str) -> &mut Self {
        self.runtime_path = path.to_string();
        self
    }

    /// Whether [`Config::generate`] prints `cargo:rerun-if-changed` lines (default true).
    pub fn cargo_metadata(&mut self, on: bool) -> &mut Self {
        self.cargo_metadata = on;
        self
    }

    /// Let a path named inside a description (its `urdf` key) or a sidecar that is a
    /// symbolic link lie outside the description's directory (default false: see
    /// [`crate::input`]). Only for descriptions you trust.
    pub fn allow_outside_paths(&mut self, on: bool) -> &mut Self {
        self.input.allow_outside = on;
        self
    }

    /// Turn every warning (invalid inertias, a singular mass matrix, a barrier that may
    /// not be differentiable) into an error (default false: warnings are
    /// `cargo:warning` lines).
    pub fn strict(&mut self, on: bool) -> &mut Self {
        self.strict = on;
        self
    }

    /// Also generate the joint-torque regressor of every model (default false):
    /// `REGRESSOR_COLUMNS`, `regressor`, `parameters` (`elgen_runtime::Regressor`) and the
    /// base parameters (`BASE_PARAMETERS`, `regressor_base`, `base_parameters`); see
    /// docs/identification.md. Models defined by their Lagrangian have none (an error).
    pub fn regressor(&mut self, on: bool) -> &mut Self {
        self.regressor = on;
        self
    }

    /// Give the regressor armature, viscous and Coulomb friction columns (default false;
    /// implies [`Config::regressor`]).
    pub fn friction(&mut self, on: bool) -> &mut Self {
        self.friction = on;
        self
    }

    /// The form of a kinematic tree's dynamics (default
    /// [`Form::Auto`](crate::emit::tree::Form::Auto): straight-line code below
    /// [`ROLLED_MIN_DOF`](crate::emit::tree::ROLLED_MIN_DOF) coordinates, the table-driven
    /// rolled form from there on; `Form::Unrolled` and `Form::Rolled` force one). A system
    /// given by its Lagrangian is always straight-line code.
    pub fn form(&mut self, form: crate::emit::tree::Form) -> &mut Self {
        self.form = form;
        self
    }

    /// Also generate SIMD batched dynamics (default false): `M`, `τ`, `C q̇ + G` and
    /// forward dynamics at four states per call in `f64` SIMD lanes, bit-identical to the
    /// single-state calls (`elgen_runtime::DynamicsBatch`; docs/performance.md, "Many
    /// states per call"). Every model implements the trait; without this option (and in
    /// the rolled form) it evaluates the states in turn. For the UR5 the batched functions
    /// make the generated code 1.4× and its release compile time 2.5× as large.
    pub fn batch(&mut self, on: bool) -> &mut Self {
        self.batch = on;
        self
    }

    /// Also generate the `f32` batched dynamics (default false): the same functions at
    /// eight states per call in `f32` SIMD lanes, within `f32` rounding of the `f64`
    /// functions (`DynamicsBatch::*_batch_f32`), about 1.5–2× the throughput of the `f64`
    /// batch; independent of [`Config::batch`]. Costs about as much code and compile time
    /// as that option.
    pub fn batch_f32(&mut self, on: bool) -> &mut Self {
        self.batch_f32 = on;
        self
    }

    /// Largest input file read, in bytes (default
    /// [`DEFAULT_MAX_INPUT_BYTES`](crate::input::DEFAULT_MAX_INPUT_BYTES), 64 MiB).
    pub fn max_input_bytes(&mut self, bytes: u64) -> &mut Self {
        self.input.max_bytes = bytes;
        self
    }

    /// Generate every model without writing anything.
    pub fn generate_sources(&self) -> Result<Vec<Generated>, Error> {
        let mut options = self.options.clone().with_input_policy(self.input);
        if let Some(p) = &self.params {
            options = options.with_params(p.clone());
        }
        if self.strict {
            options = options.with_strict(true);
        }
        self.models
            .iter()
            .map(|(path, ty)| {
                Ok(run(&Request {
                    input: Input::File(path.clone()),
                    options: options.clone(),
                    type_name: ty.clone(),
                    runtime_path: self.runtime_path.clone(),
                    regressor: self.regressor,
                    friction: self.friction,
                    form: self.form,
                    batch: self.batch,
                    batch_f32: self.batch_f32,
                    ..Request::file(path)
                })?)
            })
            .collect()
    }

    /// Generate every model into the output directory as `<type name in snake case>.rs`
    /// (`TwoLink` → `two_link.rs`), rewriting a file only when its content changed, and
    /// (in a build script) print `cargo:rerun-if-changed` for every input and
    /// `cargo:warning` for every warning.
    pub fn generate(&self) -> Result<Vec<Generated>, Error> {
        let out = match &self.out_dir {
            Some(d) => d.clone(),
            None => std::env::var_os("OUT_DIR")
                .map(PathBuf::from)
                .ok_or(Error::NoOutDir)?,
        };
        let generated = self.generate_sources()?;
        let directives = cargo_directives(&generated)?;
        std::fs::create_dir_all(&out).map_err(|e| Error::Write {
            path: out.clone(),
            source: e,
        })?;
        for g in &generated {
            write_if_changed(&out.join(&g.file_name), &g.code())?;
        }
        if self.cargo_metadata {
            for d in directives {
                println!("{d}");
            }
        }
        Ok(generated)
    }
}

/// The build-script directives of a run, one per line: `cargo:rerun-if-changed` for
/// every input, `cargo:warning` for every warning (on one line, control characters
/// written visibly).
///
/// # Errors
/// An input path with a line break or another control character, which would start a
/// directive of its own ([`crate::text::directive_value`]).
pub fn cargo_directives(generated: &[Generated]) -> Result<Vec<String>, Error> {
    let mut out = Vec::new();
    for g in generated {
        for input in &g.inputs {
            let shown = input.display().to_string();
            let value = crate::text::directive_value(&shown).map_err(|reason| {
                ModelError::from(crate::input::InputError::Refused {
                    file: input.clone(),
                    reason: format!("path {reason}"),
                })
            })?;
            out.push(format!("cargo:rerun-if-changed={value}"));
        }
        for w in &g.warnings {
            out.push(format!("cargo:warning={}", crate::text::comment_text(w)));
        }
    }
    Ok(out)
}

/// Write `content` to `path` unless the file already holds exactly it.
pub fn write_if_changed(path: &Path, content: &str) -> Result<(), Error> {
    if std::fs::read_to_string(path).is_ok_and(|old| old == content) {
        return Ok(());
    }
    std::fs::write(path, content).map_err(|e| Error::Write {
        path: path.to_path_buf(),
        source: e,
    })
}
