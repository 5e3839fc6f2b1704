//! `elgen info MODEL`: coordinates, frames, parameters, the form, operation counts per
//! output and, with `--regressor`, the regressor's columns and base parameters.

use super::*;

/// Runs `elgen info` for the model of `args`.
pub(crate) fn run(args: &ModelArgs, regressor: RegressorArgs) -> Result<(), Failure> {
    let (model, info, warnings) = args.load()?;
    let rolled = elgen::emit::tree::Form::Auto.rolled_for(&model);
    // a model too large to derive symbolically is still described when it generates in
    // the rolled form, which does not derive it; its operation counts are then missing
    let derived = match with_progress("deriving the dynamics", |stage| {
        elgen::derive::derive_all_with(&model, stage)
    }) {
        Ok(sd) => Ok(sd),
        Err(e @ elgen::model::error::ModelError::TooLarge { .. }) if rolled => Err(e),
        Err(e) => return Err(e.into()),
    };
    say!(
        "model {}: {} coordinates, {} bodies, {} frames",
        one_line(&model.name),
        model.dof(),
        model.bodies().len(),
        model.frames.len()
    );
    match &info.urdf {
        Some(u) => say!("  urdf: {}", u.display()),
        None => say!("  defined by its Lagrangian (no URDF)"),
    }
    if let Some(d) = &info.description {
        say!(
            "  description: {}{}",
            d.display(),
            if info.sidecar { " (sidecar)" } else { "" }
        );
    }
    say!("  gravity: {:?}", model.gravity);
    say!("coordinates:");
    for (i, c) in model.coordinates.iter().enumerate() {
        let lim = match (c.limits.lower, c.limits.upper) {
            (Some(a), Some(u)) => format!(" [{a}, {u}]"),
            _ => String::new(),
        };
        match c.body.map(|b| &model.bodies()[b]) {
            Some(b) => say!(
                "  {i}: {} ({:?}, axis {:?}){lim}",
                one_line(&c.name),
                b.kind,
                b.axis
            ),
            None => say!("  {i}: {}{lim}", one_line(&c.name)),
        }
    }
    let followers: Vec<String> = model
        .bodies()
        .iter()
        .filter_map(|b| match b.drive {
            elgen::model::Drive::Mimic {
                coordinate,
                multiplier,
                offset,
            } => Some(format!(
                "  {} = {multiplier}·{} + {offset}",
                b.joint, model.coordinates[coordinate].name
            )),
            elgen::model::Drive::Locked(v) => Some(format!("  {} locked at {v}", b.joint)),
            elgen::model::Drive::Coordinate(_) => None,
        })
        .collect();
    if !followers.is_empty() {
        say!("mimic and locked joints:");
        for f in followers {
            say!("{f}");
        }
    }
    say!(
        "frames: {}",
        model
            .frames
            .iter()
            .map(|f| one_line(&f.name))
            .collect::<Vec<_>>()
            .join(", ")
    );
    if model.parameters.is_empty() {
        say!("parameters: none (all inertial values folded to constants)");
    } else {
        say!("parameters:");
        for p in &model.parameters {
            say!("  {} = {} ({})", p.name, p.default, one_line(&p.doc));
        }
    }
    if !warnings.is_empty() {
        say!("warnings:");
        for w in &warnings {
            say!("  {w}");
        }
    }
    say!(
        "form: {}",
        elgen::emit::tree::form_note(&model, elgen::emit::tree::Form::Auto)
    );
    if rolled {
        say!("forward dynamics: M and C q̇ + G by the runtime, then its Cholesky solve");
    } else {
        say!(
            "forward dynamics: {}",
            elgen::emit::forward_dynamics_form(model.dof())
        );
    }
    if !model.notes.is_empty() {
        say!("notes:");
        for n in &model.notes {
            say!("  {}", one_line(n));
        }
    }
    match &derived {
        Ok(sd) => {
            say!("operation counts (add+sub, mul, div, trig, sqrt, other, neg; total = add+mul+div):");
            for o in elgen::derive::symbolic::Output::ALL {
                let c = sd.op_count(o);
                say!("  {:<6} total {:>6}   {c}", o.short_name(), c.total());
            }
        }
        Err(e) => say!(
            "operation counts: not derived ({e}); the rolled form, which generation takes, \
             needs no symbolic derivation"
        ),
    }
    if regressor.regressor || regressor.friction {
        let sr = with_progress("deriving the regressor", |_| {
            elgen::derive::regressor::derive_regressor(&model, regressor.friction)
        })?;
        let (c, cb) = (sr.op_count(), sr.base_op_count());
        let bp = &sr.base;
        say!(
            "regressor: {} × {} ({} bodies × 10{}), total {:>6}   {c}",
            sr.dof,
            sr.width(),
            model.bodies().len(),
            match sr.width() - 10 * model.bodies().len() {
                0 => String::new(),
                extra => format!(" + {extra} armature/friction"),
            },
            c.total()
        );
        say!(
            "base parameters: {} of {} (regressor_base: total {}   {cb}); {} columns without \
             effect; numerical rank from {} random states ({} rows), residuals: dependent \
             ≤ {:.1e}, independent ≥ {:.1e} (tolerance {:.0e})",
            bp.len(),
            sr.width(),
            cb.total(),
            bp.zero.len(),
            bp.samples.0,
            bp.samples.1,
            bp.gap.0,
            bp.gap.1,
            elgen::derive::base_parameters::RANK_TOL
        );
        for (i, e) in bp.expressions(&sr.columns).iter().enumerate() {
            say!("  β{i} = {}", one_line(e));
        }
    }
    Ok(())
}
