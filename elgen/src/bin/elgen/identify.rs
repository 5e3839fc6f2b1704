//! `elgen identify MODEL --log CSV`: the base parameters from a log
//! ([`elgen::identify::identify_log`]), reported on stderr and written as the TOML that
//! `--params` reads back.

use std::path::Path;

use super::{one_line, with_progress, Failure, ModelArgs};

/// Runs `elgen identify` for the model of `args` on the log `log`.
pub(crate) fn run(
    args: &ModelArgs,
    log: Option<&Path>,
    friction: bool,
    consistent: bool,
    out: Option<&Path>,
) -> Result<(), Failure> {
    let log = log.ok_or_else(|| Failure("--log CSV is required".into()))?;
    let (model, _, _) = args.load()?;
    let policy = args.options()?.input_policy();
    let text = elgen::input::read_text(log, &policy)?;
    let fit = with_progress("identifying", |stage| {
        elgen::identify::identify_log(&model, log, &text, friction, consistent, stage)
    })?;
    if !fit.ignored_columns.is_empty() {
        tell!(
            "elgen: {}: columns not used: {}",
            log.display(),
            one_line(&fit.ignored_columns.join(", "))
        );
    }
    let id = &fit.identified;
    if let Some(window) = fit.differentiated {
        tell!(
            "elgen: {}: positions only: velocities and accelerations by Savitzky–Golay differentiation ({window} samples, degree 4), torques smoothed alike; {} samples kept",
            log.display(),
            id.samples
        );
    }
    tell!(
        "elgen: {} samples, {} base parameters, condition number {:.3e}, residual RMS per joint {:?}",
        id.samples,
        id.names.len(),
        id.condition,
        id.residual_rms
            .iter()
            .map(|x| format!("{x:.3e}"))
            .collect::<Vec<_>>()
    );
    if let Some(fit) = &id.consistent {
        tell!(
            "elgen: physically consistent fit: weighted RSS {:.6e} (least squares {:.6e}, +{:.3} %), {} Newton steps{}",
            fit.rss.0,
            fit.rss.1,
            100.0 * (fit.rss.0 / fit.rss.1 - 1.0),
            fit.iterations,
            if fit.converged { "" } else { " (not converged: duality gap above the tolerance)" }
        );
    } else {
        let bad = elgen::identify::inconsistent_bodies(id, &model, &fit.columns);
        if !bad.is_empty() {
            tell!(
                "elgen: the least-squares parameters of {} are not physically consistent (--consistent fits ones that are)",
                one_line(&bad.join(", "))
            );
        }
    }
    let toml = id.to_toml(&model.name, &log.display().to_string());
    match out {
        None => print!("{toml}"),
        Some(path) => {
            super::write::write_file(path, toml.as_bytes(), &[log, args.path()?])?;
            tell!("elgen: wrote {}", path.display());
        }
    }
    Ok(())
}
