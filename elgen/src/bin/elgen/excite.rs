//! `elgen excite MODEL`: an exciting trajectory for identification
//! ([`elgen::identify::excite::optimize_with_progress`]), written as the CSV of
//! `t, q, q̇, q̈` that a log for `elgen identify` extends with the measured torques; the
//! condition numbers and the limits used reported on stderr.

use std::path::Path;

use elgen::identify::excite::{optimize_with_progress, ExciteSpec};

use super::{one_line, with_progress, Failure, ModelArgs};

/// Runs `elgen excite` for the model of `args` with `spec`.
pub(crate) fn run(args: &ModelArgs, spec: &ExciteSpec, out: Option<&Path>) -> Result<(), Failure> {
    let (model, _, _) = args.load()?;
    let start = std::time::Instant::now();
    let ex = with_progress("looking for an exciting trajectory", |stage| {
        optimize_with_progress(&model, spec, stage)
    })?;
    let seconds = start.elapsed().as_secs_f64();
    tell!(
        "elgen: condition number of the column-normalized base regressor ({} base parameters, {} points): {:.3e} → {:.3e} ({} evaluations, {} restarts, {seconds:.1} s)",
        ex.parameters,
        spec.points,
        ex.initial_condition,
        ex.condition,
        ex.evaluations,
        ex.restarts
    );
    for (l, u) in ex.limits.iter().zip(ex.limit_use()) {
        let fraction =
            |x: Option<f64>| x.map_or("no limit".to_string(), |x| format!("{:.1} %", 100.0 * x));
        tell!(
            "elgen:   {}: position {:.1} % of the half range [{}, {}]{} (at most {:.1} % with the margin), velocity {}, acceleration {}",
            one_line(&l.name),
            100.0 * u.position,
            l.lower,
            l.upper,
            if l.from_model { "" } else { " (the model has no limits there)" },
            100.0 * (1.0 - 2.0 * spec.margin),
            fraction(u.velocity),
            fraction(u.acceleration)
        );
    }
    let csv = ex.to_csv();
    match out {
        None => print!("{csv}"),
        Some(path) => {
            super::write::write_file(path, csv.as_bytes(), &[args.path()?])?;
            tell!("elgen: wrote {}", path.display());
        }
    }
    Ok(())
}
