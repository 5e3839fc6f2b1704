//! `elgen`: generate a controller crate, inspect or evaluate a model.
//!
//! ```text
//! elgen MODEL [--out DIR] [--force]      write a controller crate (default ./<name>_controller)
//! elgen info MODEL                        joints, frames, parameters, operation counts
//! elgen eval MODEL --q … [--qd …] [--qdd …] [--json]
//! ```
//! MODEL is a URDF (its `*.elgen.toml` sidecar is picked up) or a description (`*.toml`).
//! Model options (`--lock`, `--mimic`, `--gravity`, `--armature`, `--symbolic`, `--no-snap`)
//! are accepted by every subcommand.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Duration;

use clap::{Args, Parser, Subcommand, ValueEnum};
use elgen::derive::numeric::Numeric;
use elgen::emit::controller_crate::{controller_crate_files, default_out_dir, CrateSpec};
use elgen::model::options::{MimicMode, ModelOptions};
use elgen::model::Model;

mod write;

#[derive(Parser, Debug)]
#[command(
    name = "elgen",
    version,
    about = "Generate specialized Rust dynamics and controllers for Euler–Lagrange systems",
    args_conflicts_with_subcommands = true,
    subcommand_negates_reqs = true
)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
    #[command(flatten)]
    generate: GenerateArgs,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Write a controller crate for MODEL (the default command).
    Generate(GenerateArgs),
    /// Print the model: coordinates, frames, parameters, operation counts per output
    /// (with --regressor: the regressor's columns, operation count and base parameters).
    Info {
        #[command(flatten)]
        model: ModelArgs,
        #[command(flatten)]
        regressor: RegressorArgs,
    },
    /// Identify the base parameters from a CSV log of q, q̇, q̈, τ (weighted least squares;
    /// docs/identification.md).
    Identify {
        #[command(flatten)]
        model: ModelArgs,
        /// The log: a header naming q1…qn, qd1…qdn, qdd1…qddn, tau1…taun (other columns
        /// ignored), one sample a line.
        #[arg(long, value_name = "CSV", required = true)]
        log: Option<PathBuf>,
        /// Identify armature, viscous and Coulomb friction parameters too.
        #[arg(long)]
        friction: bool,
        /// Also fit full parameters that are physically consistent (every body's
        /// pseudo-inertia positive semidefinite; armature and friction ≥ 0): the
        /// `[[parameter]]` tables of the output are then those.
        #[arg(long)]
        consistent: bool,
        /// Write the result (TOML) here instead of standard output; never an input.
        #[arg(long, value_name = "FILE")]
        out: Option<PathBuf>,
    },
    /// Write an exciting trajectory for identification: a Fourier series per joint whose
    /// coefficients minimise the condition number of the base regressor within the joint
    /// limits (docs/identification.md), as CSV `t,q1…,qd1…,qdd1…` over one period.
    Excite {
        #[command(flatten)]
        model: ModelArgs,
        /// Harmonics of each joint's Fourier series.
        #[arg(long, default_value_t = 5)]
        harmonics: usize,
        /// Fundamental frequency [Hz] (the period is its inverse).
        #[arg(long, default_value_t = 0.1)]
        frequency: f64,
        /// Sample rate of the output [Hz]; above twice the highest harmonic's frequency.
        #[arg(long, default_value_t = 100.0)]
        rate: f64,
        /// Evaluations of the condition number the optimiser may spend.
        #[arg(long, default_value_t = 2000)]
        iterations: usize,
        /// Seed of the random start and of the optimiser's steps.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Instants of one period the condition number is evaluated at.
        #[arg(long, default_value_t = 100)]
        points: usize,
        /// Fraction of each joint's range kept free at each end.
        #[arg(long, default_value_t = 0.05)]
        margin: f64,
        /// Acceleration limit for every joint [rad/s² or m/s²] (default none).
        #[arg(long, value_name = "ACCELERATION")]
        max_acceleration: Option<f64>,
        /// Excite the armature, viscous and Coulomb friction columns too.
        #[arg(long)]
        friction: bool,
        /// Write the trajectory (CSV) here instead of standard output; never an input.
        #[arg(long, value_name = "FILE")]
        out: Option<PathBuf>,
    },
    /// Evaluate M, C, C q̇, G (and τ with --qdd) at one state, without compiling anything.
    Eval {
        #[command(flatten)]
        model: ModelArgs,
        /// Joint positions, comma-separated, one per coordinate (required).
        #[arg(long, value_parser = numbers, allow_hyphen_values = true)]
        q: Option<Numbers>,
        /// Joint velocities (default 0).
        #[arg(long, value_parser = numbers, allow_hyphen_values = true)]
        qd: Option<Numbers>,
        /// Joint accelerations: also print τ = M q̈ + C q̇ + G.
        #[arg(long, value_parser = numbers, allow_hyphen_values = true)]
        qdd: Option<Numbers>,
        /// Set a runtime parameter, NAME=VALUE (repeatable).
        #[arg(long = "param", value_name = "NAME=VALUE")]
        params: Vec<String>,
        /// Print one JSON object (keys joints, M, C, Cqd, G, and tau with --qdd).
        #[arg(long)]
        json: bool,
    },
}

#[derive(Args, Debug, Clone)]
struct GenerateArgs {
    #[command(flatten)]
    model: ModelArgs,
    /// Output directory (default: ./<model name>_controller).
    #[arg(long, short)]
    out: Option<PathBuf>,
    /// Replace the output directory if it exists.
    #[arg(long)]
    force: bool,
    /// Path of the elgen-runtime crate the generated crate depends on (default: the one
    /// this elgen was built from).
    #[arg(long, value_name = "DIR")]
    runtime: Option<PathBuf>,
    #[command(flatten)]
    regressor: RegressorArgs,
    /// Form of a kinematic tree's dynamics: straight-line code (unrolled), constant
    /// tables and the runtime's recursive algorithms (rolled), or by size (auto: rolled
    /// from 17 coordinates on).
    #[arg(long, value_enum, default_value = "auto")]
    form: FormArg,
    /// Also generate SIMD batched dynamics: four states per call in SIMD lanes
    /// (`DynamicsBatch`; the UR5: 1.4× the generated code, 2.5× its compile time).
    #[arg(long)]
    batch: bool,
    /// Also generate f32 batched dynamics: eight states per call in f32 SIMD lanes,
    /// within f32 rounding (`DynamicsBatch::*_batch_f32`; about as costly as `--batch`).
    #[arg(long)]
    batch_f32: bool,
}

#[derive(ValueEnum, Debug, Clone, Copy)]
enum FormArg {
    Auto,
    Unrolled,
    Rolled,
}

#[derive(Args, Debug, Clone, Copy)]
struct RegressorArgs {
    /// Also generate the joint-torque regressor Y (τ = Y π) and its base parameters
    /// (docs/identification.md).
    #[arg(long)]
    regressor: bool,
    /// Give the regressor armature, viscous and Coulomb friction columns (implies
    /// --regressor).
    #[arg(long)]
    friction: bool,
}

#[derive(Args, Debug, Clone)]
struct ModelArgs {
    /// A URDF (with its optional `<name>.elgen.toml` sidecar) or a description (`.toml`).
    #[arg(value_name = "MODEL", required = true)]
    path: Option<PathBuf>,
    /// Lock a joint at a value (rad or m), JOINT=VALUE; repeatable.
    #[arg(long = "lock", value_name = "JOINT=VALUE")]
    lock: Vec<String>,
    /// Mimic joints: coupled (q_j = k q_i + c, default) or independent coordinates.
    #[arg(long, value_enum)]
    mimic: Option<Mimic>,
    /// Gravity in the base frame, x,y,z [m/s²] (default 0,0,-9.81; `--gravity 0 0 -9.81`
    /// works too).
    #[arg(long, value_delimiter = ',', allow_negative_numbers = true)]
    gravity: Option<Vec<f64>>,
    /// Joint armature (rotor inertia), JOINT=VALUE [kg m²]; repeatable.
    #[arg(long = "armature", value_name = "JOINT=VALUE")]
    armature: Vec<String>,
    /// Keep inertial parameters symbolic (runtime fields), e.g. `link2.mass`, `*.mass`.
    #[arg(long = "symbolic", value_name = "SELECTOR")]
    symbolic: Vec<String>,
    /// Inertial parameters from a file (what `elgen identify --out` writes: its
    /// `[[parameter]]` tables) in place of the URDF's values.
    #[arg(long = "params", value_name = "FILE")]
    params_file: Option<PathBuf>,
    /// Do not snap near-0/±1 URDF constants to exact values.
    #[arg(long)]
    no_snap: bool,
    /// Let a description's `urdf` key, or a sidecar that is a symbolic link, point
    /// outside the description's directory (only for descriptions you trust).
    #[arg(long)]
    allow_outside_paths: bool,
    /// Largest input file read, in bytes (default 64 MiB).
    #[arg(long, value_name = "BYTES")]
    max_input_bytes: Option<u64>,
    /// Turn every warning (invalid inertias, a singular mass matrix, a barrier that may
    /// not be differentiable) into an error.
    #[arg(long)]
    strict: bool,
}

#[derive(ValueEnum, Debug, Clone, Copy)]
enum Mimic {
    Coupled,
    Independent,
}

/// `println!` with every control character of the text written visibly
/// ([`elgen::text::terminal`]): names and messages come from the input.
macro_rules! say {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let line = elgen::text::terminal(&format!($($arg)*));
        // a closed pipe (`elgen info … | head`) ends the output quietly
        if writeln!(std::io::stdout().lock(), "{line}").is_err() {
            std::process::exit(0);
        }
    }};
}

/// `eprintln!` with every control character of the text written visibly.
macro_rules! tell {
    ($($arg:tt)*) => {
        eprintln!("{}", elgen::text::terminal(&format!($($arg)*)))
    };
}

mod eval;
mod excite;
mod identify;
mod info;

/// A CLI error: a message with its context, printed as `elgen: …`.
struct Failure(String);

impl<E: std::fmt::Display> From<E> for Failure {
    fn from(e: E) -> Self {
        Failure(e.to_string())
    }
}

/// A pipeline error, with a joint that the command line's `--armature` or `--lock` named
/// and the model lacks told as the option's error (a description's own entries are
/// located in the description by the pipeline).
fn option_error(e: elgen::pipeline::Error) -> Failure {
    use elgen::model::error::ModelError;
    if let elgen::pipeline::Error::Model(ModelError::UnknownJoint {
        file,
        context,
        joint,
        ..
    }) = &e
    {
        let flag = match context.as_str() {
            "armature option" => "--armature",
            "locked option" => "--lock",
            _ => return Failure(e.to_string()),
        };
        return Failure(format!(
            "{flag} {joint}: no joint named \"{joint}\" in {file}"
        ));
    }
    Failure(e.to_string())
}

/// A comma-separated list of numbers, one command-line value.
#[derive(Debug, Clone)]
struct Numbers(Vec<f64>);

/// Parses [`Numbers`] (`""` is the empty list).
fn numbers(s: &str) -> Result<Numbers, String> {
    if s.trim().is_empty() {
        return Ok(Numbers(Vec::new()));
    }
    s.split(',')
        .map(|x| {
            x.trim()
                .parse::<f64>()
                .map_err(|e| format!("`{}`: {e}", x.trim()))
        })
        .collect::<Result<_, _>>()
        .map(Numbers)
}

/// Why a model without moving joints has no dynamics.
const NO_COORDINATES: &str = "the model has no coordinates (every joint is fixed or locked)";

/// The command line with each `--gravity X Y Z` (three numbers after the flag) joined
/// into `--gravity X,Y,Z`, the one form the parser takes: so both forms work, and a
/// model path after `--gravity X,Y,Z` is never read as a fourth component.
fn join_gravity(args: impl IntoIterator<Item = std::ffi::OsString>) -> Vec<std::ffi::OsString> {
    let mut args: Vec<_> = args.into_iter().collect();
    let number = |a: &std::ffi::OsString| a.to_str().is_some_and(|s| s.parse::<f64>().is_ok());
    let mut i = 0;
    while i < args.len() {
        if args[i] == "--" {
            break;
        }
        if args[i] == "--gravity" && i + 3 < args.len() && args[i + 1..i + 4].iter().all(number) {
            let joined: Vec<&str> = args[i + 1..i + 4]
                .iter()
                .filter_map(|a| a.to_str())
                .collect();
            let joined = joined.join(",");
            args.splice(i + 1..i + 4, [joined.into()]);
        }
        i += 1;
    }
    args
}

fn main() -> ExitCode {
    let cli = Cli::parse_from(join_gravity(std::env::args_os()));
    let result = match cli.command {
        Some(Command::Generate(args)) => generate(&args),
        Some(Command::Info { model, regressor }) => info::run(&model, regressor),
        Some(Command::Identify {
            model,
            log,
            friction,
            consistent,
            out,
        }) => identify::run(&model, log.as_deref(), friction, consistent, out.as_deref()),
        Some(Command::Excite {
            model,
            harmonics,
            frequency,
            rate,
            iterations,
            seed,
            points,
            margin,
            max_acceleration,
            friction,
            out,
        }) => excite::run(
            &model,
            &elgen::identify::excite::ExciteSpec {
                harmonics,
                frequency,
                rate,
                points,
                margin,
                acceleration: max_acceleration,
                seed,
                iterations,
                friction,
            },
            out.as_deref(),
        ),
        Some(Command::Eval {
            model,
            q,
            qd,
            qdd,
            params,
            json,
        }) => eval::run(
            &model,
            q.map(|n| n.0),
            qd.map(|n| n.0),
            qdd.map(|n| n.0),
            &params,
            json,
        ),
        None => generate(&cli.generate),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(Failure(msg)) => {
            tell!("elgen: error: {msg}");
            ExitCode::FAILURE
        }
    }
}

fn key_value(s: &str, what: &str) -> Result<(String, f64), Failure> {
    let (k, v) = s
        .split_once('=')
        .ok_or_else(|| Failure(format!("{what} `{s}`: expected NAME=VALUE")))?;
    let x: f64 = v
        .trim()
        .parse()
        .map_err(|_| Failure(format!("{what} `{s}`: `{v}` is not a number")))?;
    if !x.is_finite() {
        return Err(Failure(format!("{what} `{s}`: value must be finite")));
    }
    Ok((k.trim().to_string(), x))
}

impl ModelArgs {
    fn path(&self) -> Result<&Path, Failure> {
        self.path
            .as_deref()
            .ok_or_else(|| Failure("no MODEL given (see elgen --help)".into()))
    }

    fn options(&self) -> Result<ModelOptions, Failure> {
        let mut o = ModelOptions::default();
        let mut seen = std::collections::BTreeSet::new();
        for l in &self.lock {
            let (j, v) = key_value(l, "--lock")?;
            if !seen.insert(j.clone()) {
                return Err(Failure(format!("--lock {j}: given twice")));
            }
            o = o.with_locked(j, v);
        }
        if let Some(m) = self.mimic {
            o = o.with_mimic(match m {
                Mimic::Coupled => MimicMode::Coupled,
                Mimic::Independent => MimicMode::Independent,
            });
        }
        if let Some(g) = &self.gravity {
            if g.len() != 3 || g.iter().any(|x| !x.is_finite()) {
                return Err(Failure(
                    "--gravity: expected three finite numbers x,y,z".into(),
                ));
            }
            o = o.with_gravity([g[0], g[1], g[2]]);
        }
        let mut seen = std::collections::BTreeSet::new();
        for a in &self.armature {
            let (j, v) = key_value(a, "--armature")?;
            if !seen.insert(j.clone()) {
                return Err(Failure(format!("--armature {j}: given twice")));
            }
            o = o.with_armature(j, v);
        }
        for s in &self.symbolic {
            o = o.with_symbolic(s.clone());
        }
        if self.no_snap {
            o = o.with_snap_tolerance(None);
        }
        if let Some(p) = &self.params_file {
            o = o.with_params(p.clone());
        }
        let mut policy = elgen::input::InputPolicy {
            allow_outside: self.allow_outside_paths,
            ..elgen::input::InputPolicy::default()
        };
        if let Some(b) = self.max_input_bytes {
            policy.max_bytes = b;
        }
        o = o.with_input_policy(policy);
        if self.strict {
            o = o.with_strict(true);
        }
        Ok(o)
    }

    /// The model, checked as generation checks it (barriers included), and every
    /// warning of the check (the model's and the barriers').
    fn load(&self) -> Result<(Model, elgen::description::LoadInfo, Vec<String>), Failure> {
        let path = self.path()?;
        let checked = elgen::pipeline::check(path, &self.options()?).map_err(option_error)?;
        if checked.info.sidecar {
            if let Some(d) = &checked.info.description {
                tell!("elgen: using sidecar description {}", d.display());
            }
        }
        Ok((checked.model, checked.info, checked.warnings))
    }
}

/// Run `work`, showing a spinner on stderr with the stage `work` reports through its
/// argument and the time elapsed, if it takes longer than a second.
fn with_progress<T>(message: &str, work: impl FnOnce(&mut dyn FnMut(&str)) -> T) -> T {
    use std::sync::mpsc::RecvTimeoutError;
    // Some(stage): a stage starts; None: the work is done
    let (tx, rx) = std::sync::mpsc::channel::<Option<String>>();
    let msg = message.to_string();
    let spinner = std::thread::spawn(move || {
        let start = std::time::Instant::now();
        let mut current = String::new();
        loop {
            match rx.recv_timeout(Duration::from_secs(1).saturating_sub(start.elapsed())) {
                Ok(Some(s)) => current = s,
                Ok(None) | Err(RecvTimeoutError::Disconnected) => return,
                Err(RecvTimeoutError::Timeout) => break,
            }
        }
        let show = |s: &str| {
            if s.is_empty() {
                msg.clone()
            } else {
                format!("{msg}: {s}")
            }
        };
        let bar = indicatif::ProgressBar::new_spinner();
        if let Ok(style) = indicatif::ProgressStyle::with_template("{spinner} {msg} ({elapsed})") {
            bar.set_style(style);
        }
        bar.set_message(show(&current));
        bar.enable_steady_tick(Duration::from_millis(100));
        while let Ok(Some(s)) = rx.recv() {
            bar.set_message(show(&s));
        }
        bar.finish_and_clear();
    });
    let mut report = |s: &str| {
        let _ = tx.send(Some(s.to_string()));
    };
    let out = work(&mut report);
    let _ = tx.send(None);
    let _ = spinner.join();
    out
}

fn generate(args: &GenerateArgs) -> Result<(), Failure> {
    let path = args.model.path()?.to_path_buf();
    let request = elgen::pipeline::Request {
        options: args.model.options()?,
        regressor: args.regressor.regressor,
        friction: args.regressor.friction,
        form: match args.form {
            FormArg::Auto => elgen::emit::tree::Form::Auto,
            FormArg::Unrolled => elgen::emit::tree::Form::Unrolled,
            FormArg::Rolled => elgen::emit::tree::Form::Rolled,
        },
        batch: args.batch,
        batch_f32: args.batch_f32,
        ..elgen::pipeline::Request::file(&path)
    };
    let g = with_progress("deriving and emitting the dynamics", |stage| {
        elgen::pipeline::run_with_progress(&request, stage)
    })
    .map_err(option_error)?;
    if g.info.sidecar {
        if let Some(d) = &g.info.description {
            tell!("elgen: using sidecar description {}", d.display());
        }
    }
    for w in &g.warnings {
        tell!("elgen: warning: {w}");
    }
    tell!("elgen: {}", g.form_note);
    if !g.rolled && g.model.dof() > elgen::emit::UNROLL_MAX_DOF {
        tell!(
            "elgen: forward dynamics: {}",
            elgen::emit::forward_dynamics_form(g.model.dof())
        );
    }
    for n in &g.model.notes {
        tell!("elgen: note: {}", one_line(n));
    }
    if let Some(w) = g
        .model
        .warnings
        .iter()
        .find(|w| w.kind == elgen::model::WarningKind::SingularMass)
    {
        return Err(Failure(format!(
            "{w}\nthe controller needs M⁻¹, which does not exist for this model: lock the \
             joint (--lock JOINT=VALUE) or give it an armature (--armature JOINT=VALUE)"
        )));
    }
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| default_out_dir(&g.model));
    let runtime_dir = args
        .runtime
        .clone()
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("../runtime"));
    if !runtime_dir.join("Cargo.toml").is_file() {
        return Err(Failure(format!(
            "{}: no elgen-runtime crate there (pass --runtime DIR)",
            runtime_dir.display()
        )));
    }
    let crate_name = elgen::naming::crate_name(
        &out.file_name()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default(),
    );
    let controller = g.description.as_ref().map(|d| &d.controller);
    let torque_limits = match &g.description {
        Some(d) => d.torque_limits(&g.model)?,
        None => None,
    };
    let nftsm = with_progress("deriving the controller's default gains", |_| {
        elgen::gains::nftsm_settings(&g.model, g.description.as_ref())
    })?;
    let dynamics = with_progress("formatting the generated code", |_| g.code());
    let files = controller_crate_files(&CrateSpec {
        model: &g.model,
        type_name: &g.type_name,
        dynamics: &dynamics,
        emit_options: &g.emit_options,
        barriers: g.barriers.iter().map(|b| b.name.clone()).collect(),
        robust: controller.is_some_and(|c| c.robust),
        torque_limits,
        nftsm: &nftsm,
        crate_name,
        runtime_path: write::relative_path(&out, &runtime_dir)
            .display()
            .to_string()
            .replace('\\', "/"),
    });
    let files = write::write_crate(&files, &out, &g.inputs, args.force)?;
    say!(
        "wrote {} ({} files) for `{}` ({} coordinates):",
        out.display(),
        files.len(),
        one_line(&g.model.name),
        g.model.dof()
    );
    for f in &files {
        say!("  {}", f.display());
    }
    say!(
        "next: cd {} && cargo run --release --example simulate",
        out.display()
    );
    Ok(())
}

/// A name or doc from the input on one line (line breaks would let it pose as another
/// line of output, e.g. a fake `elgen: error`).
fn one_line(s: &str) -> String {
    elgen::text::comment_text(s)
}

/// The coordinates' names, comma-separated.
fn coordinate_names(model: &Model) -> String {
    model
        .coordinates
        .iter()
        .map(|c| one_line(&c.name))
        .collect::<Vec<_>>()
        .join(", ")
}
