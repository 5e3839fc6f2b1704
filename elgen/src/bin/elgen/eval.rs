//! `elgen eval MODEL --q … [--qd …] [--qdd …] [--json]`: M, C, C q̇, G (and τ with
//! `--qdd`) at one state, without compiling anything.

use super::*;

/// An error naming the first non-finite entry of each output, at the state given.
fn check_finite(outputs: &[(&str, &[f64])], q: &[f64], qd: &[f64]) -> Result<(), Failure> {
    for (name, values) in outputs {
        if let Some((i, x)) = values.iter().enumerate().find(|(_, x)| !x.is_finite()) {
            return Err(Failure(format!(
                "{name}[{i}] = {x} at q = {q:?}, q̇ = {qd:?}: an expression of the model is not \
                 finite there (a division by zero, a logarithm or square root out of its \
                 domain, or an overflow; check the parameters and the state)"
            )));
        }
    }
    Ok(())
}

/// Runs `elgen eval` for the model of `args` at the state given.
pub(crate) fn run(
    args: &ModelArgs,
    q: Option<Vec<f64>>,
    qd: Option<Vec<f64>>,
    qdd: Option<Vec<f64>>,
    params: &[String],
    json: bool,
) -> Result<(), Failure> {
    let (model, _, warnings) = args.load()?;
    let n = model.dof();
    if n == 0 {
        return Err(Failure(format!(
            "{}: {NO_COORDINATES}: there is nothing to evaluate",
            args.path()?.display()
        )));
    }
    let Some(q) = q else {
        return Err(Failure(format!(
            "--q: required: the model has {n} coordinates ({})",
            coordinate_names(&model)
        )));
    };
    let check = |name: &str, v: &[f64]| -> Result<(), Failure> {
        if v.len() != n {
            return Err(Failure(format!(
                "--{name}: {} values given, the model has {n} coordinates ({})",
                v.len(),
                coordinate_names(&model)
            )));
        }
        if let Some(x) = v.iter().find(|x| !x.is_finite()) {
            return Err(Failure(format!("--{name}: {x} is not finite")));
        }
        Ok(())
    };
    check("q", &q)?;
    let qd = qd.unwrap_or_else(|| vec![0.0; n]);
    check("qd", &qd)?;
    if let Some(a) = &qdd {
        check("qdd", a)?;
    }
    let mut values = model.default_parameters();
    let mut given = std::collections::BTreeSet::new();
    for p in params {
        let (name, v) = key_value(p, "--param")?;
        if !given.insert(name.clone()) {
            return Err(Failure(format!("--param {name}: given twice")));
        }
        let i = model
            .parameters
            .iter()
            .position(|x| x.name == name)
            .ok_or_else(|| {
                let known: Vec<&str> = model.parameters.iter().map(|x| x.name.as_str()).collect();
                Failure(format!(
                    "--param: no parameter `{name}` (the model has: {})",
                    if known.is_empty() {
                        "none".to_string()
                    } else {
                        known.join(", ")
                    }
                ))
            })?;
        let is_mass = model.bodies().iter().any(|b| {
            b.inertials
                .iter()
                .any(|inr| inr.mass == elgen::model::Value::Param(i))
        });
        if is_mass && v < 0.0 {
            return Err(Failure(format!(
                "--param {name}={v}: a mass must be >= 0 (the mass matrix would not be \
                 positive definite)"
            )));
        }
        values[i] = v;
    }
    let mut warnings = warnings;
    for (c, &x) in model.coordinates.iter().zip(&q) {
        let (lo, up) = (c.limits.lower, c.limits.upper);
        if lo.is_some_and(|lo| x < lo) || up.is_some_and(|up| x > up) {
            let show = |v: Option<f64>, inf: &str| v.map_or(inf.to_string(), |v| format!("{v}"));
            warnings.push(format!(
                "--q: {} = {x} is outside its limits [{}, {}]",
                c.name,
                show(lo, "-inf"),
                show(up, "inf")
            ));
        }
    }
    // URDF models: the numeric recursive algorithms (no derivation needed); systems
    // given by their Lagrangian: the derived expression graph, evaluated.
    let (m, c, cqd, g, tau) = if let elgen::model::System::Tree(_) = model.system {
        let num = Numeric::with_parameters(&model, values);
        let flat = |mat: &elgen::derive::Mat<f64>| mat.entries().to_vec();
        (
            flat(&num.mass_matrix(&q)),
            flat(&num.coriolis_matrix(&q, &qd)),
            num.coriolis_times_qd(&q, &qd),
            num.gravity(&q),
            qdd.as_ref().map(|a| num.inverse_dynamics(&q, &qd, a)),
        )
    } else {
        let sd = elgen::derive::derive_all(&model)?;
        let zero = vec![0.0; n];
        let env = elgen::sym::Env::new(&q, &qd, qdd.as_deref().unwrap_or(&zero), &values);
        let ev = |roots: &[elgen::sym::Id]| sd.graph.eval(roots, &env);
        (
            ev(&sd.mass_matrix),
            ev(&sd.coriolis_matrix),
            ev(&sd.coriolis_times_qd),
            ev(&sd.gravity),
            qdd.as_ref().map(|_| ev(&sd.inverse_dynamics)),
        )
    };
    let mut outputs: Vec<(&str, &[f64])> = vec![("M", &m), ("C", &c), ("C q̇", &cqd), ("G", &g)];
    if let Some(t) = &tau {
        outputs.push(("τ", t));
    }
    check_finite(&outputs, &q, &qd)?;
    if elgen::derive::numeric::first_failing_pivot(&m, n, 1e-12).is_some() {
        warnings.push(format!(
            "M is not positive definite at q = {q:?} (check the parameters: masses and \
             inertias must describe physical bodies); forward dynamics fails there"
        ));
    }
    let rows = |flat: &[f64]| -> Vec<Vec<f64>> { flat.chunks(n).map(|r| r.to_vec()).collect() };
    if json {
        let mut obj = serde_json::json!({
            "joints": model.coordinates.iter().map(|c| c.name.clone()).collect::<Vec<_>>(),
            "M": rows(&m),
            "C": rows(&c),
            "Cqd": cqd,
            "G": g,
        });
        if let Some(t) = tau {
            obj["tau"] = serde_json::json!(t);
        }
        obj["warnings"] = serde_json::json!(warnings);
        say!("{}", serde_json::to_string_pretty(&obj)?);
    } else {
        for w in &warnings {
            tell!("elgen: warning: {w}");
        }
        let show = |name: &str, r: &[Vec<f64>]| {
            say!("{name} =");
            for row in r {
                say!(
                    "  [{}]",
                    row.iter()
                        .map(|x| format!("{x:>14.8e}"))
                        .collect::<Vec<_>>()
                        .join(", ")
                );
            }
        };
        say!("joints: {}", coordinate_names(&model));
        show("M", &rows(&m));
        show("C", &rows(&c));
        show("C q̇", &[cqd]);
        show("G", &[g]);
        if let Some(t) = tau {
            show("τ", &[t]);
        }
    }
    Ok(())
}
