//! `#[derive(EulerLagrange)]`: the dynamics of a user's struct whose `f64` fields are the
//! physical parameters, generated at compile time by the same code as the `elgen` CLI.
//!
//! The macro is thin: it reads the attributes into an
//! [`elgen::macro_support::StructSpec`] and calls [`elgen::macro_support::expand`]; all the
//! mathematics (and every check, with its message) is in the elgen library. Errors are
//! compile errors pointing at the offending attribute.
//!
//! # From a URDF
//!
//! ```ignore
//! use elgen_macros::EulerLagrange;
//!
//! /// The fields choose the symbolic parameters: LINK_mass, LINK_ixx … LINK_izz (all six),
//! /// JOINT_armature; their values default to the URDF's. A sidecar `two_link.elgen.toml`
//! /// is applied (armature, barriers) as by the CLI.
//! #[derive(EulerLagrange, Debug, Clone, Copy, PartialEq)]
//! #[elgen(urdf = "../robots/two_link.urdf")] // relative to CARGO_MANIFEST_DIR
//! pub struct TwoLink {
//!     pub link1_mass: f64,
//!     pub link2_mass: f64,
//! }
//! ```
//!
//! # From the Lagrangian
//!
//! ```ignore
//! #[derive(EulerLagrange, Debug, Clone, Copy, PartialEq)]
//! #[elgen(
//!     coordinates = ["theta"],
//!     body(name = "bob", mass = "m", position = ["l*sin(theta)", "0", "-l*cos(theta)"]),
//!     barrier(name = "swing", h = "1 - theta^2"),
//! )]
//! pub struct Pendulum {
//!     /// bob mass [kg]
//!     #[elgen(default = 1.0)]
//!     pub m: f64,
//!     /// rod length [m]
//!     #[elgen(default = 0.5)]
//!     pub l: f64,
//! }
//! ```
//!
//! Attribute keys (the description format's, see `elgen::description`):
//! `urdf = "…"`; `coordinates = ["x", "theta"]` or `coordinate(name = "x", lower = …,
//! upper = …, effort = …, velocity = …)` repeated; `T = "…"`, `V = "…"`,
//! `M = [["…", …], …]`, `G = ["…", …]`; `body(name, mass, position = [x, y, z],
//! rotation = [["y", "theta"]], inertia = [ixx, ixy, ixz, iyy, iyz, izz])`;
//! `frame(name, position, rotation)`; `barrier(name, h, k0, k1)`; `gravity = [x, y, z]`;
//! `samples = [[…], …]`; for a URDF `lock(joint_name = 0.02)` and
//! `mimic = "independent"` (default `"coupled"`); `no_default` (do not implement `Default`); `runtime = "path"`
//! (where `elgen_runtime` is, default `::elgen_runtime`). Field attribute:
//! `#[elgen(default = 1.0)]` (required for a Lagrangian system; a URDF gives the values).
//!
//! The macro implements `elgen_runtime::Dynamics<N>` for the struct, `Default` (the
//! parameter defaults) unless `no_default`, inherent `DOF`, `COORDINATES`, `FRAMES`,
//! `PARAMETERS` and `scale_parameters`, and one `<Struct><Name>Barrier` struct per
//! barrier (`PendulumSwingBarrier`; it holds a copy of the model, so the struct must then
//! derive `Debug, Clone, Copy, PartialEq`). With `urdf = …`, the barriers of the URDF's
//! sidecar come along (`TwoLinkJointBoxBarrier` …).
#![forbid(unsafe_code)]

use std::collections::HashMap;
use std::path::PathBuf;

use elgen::description::{
    BarrierEntry, BodyEntry, CoordinateEntry, CoordinateTable, Description, ExprText, FrameEntry,
    LagrangianSection,
};
use elgen::macro_support::{expand, Field, StructSpec, System};
use proc_macro2::{Span, TokenStream};
use quote::quote;
use syn::spanned::Spanned;
use syn::{parse_macro_input, Data, DeriveInput, Expr, Lit, Meta};

/// Implements `elgen_runtime::Dynamics` (and the barriers) for a struct of parameters;
/// see the crate docs.
#[proc_macro_derive(EulerLagrange, attributes(elgen))]
pub fn derive_euler_lagrange(input: proc_macro::TokenStream) -> proc_macro::TokenStream {
    let input = parse_macro_input!(input as DeriveInput);
    match derive(&input) {
        Ok(t) => t.into(),
        Err(e) => e.to_compile_error().into(),
    }
}

/// Spans of the attribute elements, by description key.
#[derive(Default)]
struct Spans(HashMap<String, Span>);

impl Spans {
    fn put(&mut self, key: impl Into<String>, span: Span) {
        self.0.entry(key.into()).or_insert(span);
    }

    /// The span of `key` or of its nearest recorded parent (`a.b[2]` → `a.b` → `a`).
    fn find(&self, key: &str) -> Option<Span> {
        let mut k = key.to_string();
        loop {
            if let Some(s) = self.0.get(&k) {
                return Some(*s);
            }
            let cut = k.rfind(['.', '[']);
            match cut {
                Some(i) if i > 0 => k.truncate(i),
                _ => return None,
            }
        }
    }
}

fn err(span: Span, msg: impl std::fmt::Display) -> syn::Error {
    syn::Error::new(span, msg)
}

fn number(e: &Expr) -> Option<f64> {
    match e {
        Expr::Lit(l) => match &l.lit {
            Lit::Float(f) => f.base10_parse().ok(),
            Lit::Int(i) => i.base10_parse::<i64>().ok().map(|v| v as f64),
            _ => None,
        },
        Expr::Unary(u) if matches!(u.op, syn::UnOp::Neg(_)) => number(&u.expr).map(|v| -v),
        Expr::Group(g) => number(&g.expr),
        _ => None,
    }
}

fn string(e: &Expr) -> Option<String> {
    match e {
        Expr::Lit(l) => match &l.lit {
            Lit::Str(s) => Some(s.value()),
            _ => None,
        },
        Expr::Group(g) => string(&g.expr),
        _ => None,
    }
}

fn expr_text(e: &Expr) -> syn::Result<ExprText> {
    if let Some(s) = string(e) {
        return Ok(ExprText::Text(s));
    }
    if let Some(x) = number(e) {
        return Ok(ExprText::Number(x));
    }
    Err(err(
        e.span(),
        "expected an expression as a string (\"l*sin(theta)\") or a number",
    ))
}

fn array(e: &Expr) -> syn::Result<Vec<&Expr>> {
    match e {
        Expr::Array(a) => Ok(a.elems.iter().collect()),
        Expr::Group(g) => array(&g.expr),
        _ => Err(err(e.span(), "expected a list `[…]`")),
    }
}

fn numbers(e: &Expr) -> syn::Result<Vec<f64>> {
    array(e)?
        .into_iter()
        .map(|x| number(x).ok_or_else(|| err(x.span(), "expected a number")))
        .collect()
}

fn rotation(e: &Expr) -> syn::Result<Vec<(String, ExprText)>> {
    array(e)?
        .into_iter()
        .map(|r| {
            let pair = array(r)?;
            if pair.len() != 2 {
                return Err(err(
                    r.span(),
                    "expected [axis, angle], e.g. [\"y\", \"theta\"]",
                ));
            }
            let axis = string(pair[0])
                .ok_or_else(|| err(pair[0].span(), "expected \"x\", \"y\" or \"z\""))?;
            Ok((axis, expr_text(pair[1])?))
        })
        .collect()
}

struct Parsed {
    spec: StructSpec,
    spans: Spans,
    fallback: Span,
}

fn parse(input: &DeriveInput) -> syn::Result<Parsed> {
    let ident = &input.ident;
    if !input.generics.params.is_empty() {
        return Err(err(
            input.generics.span(),
            "EulerLagrange: generic structs are not supported",
        ));
    }
    let Data::Struct(data) = &input.data else {
        return Err(err(
            ident.span(),
            "EulerLagrange: only structs (whose fields are the parameters)",
        ));
    };
    let mut spans = Spans::default();
    let mut fields = Vec::new();
    for f in &data.fields {
        let Some(name) = &f.ident else {
            return Err(err(
                f.span(),
                "EulerLagrange: the struct needs named fields (the parameters)",
            ));
        };
        let is_f64 = matches!(&f.ty, syn::Type::Path(p) if p.path.is_ident("f64"));
        if !is_f64 {
            return Err(err(
                f.ty.span(),
                format!("parameter field `{name}` must be f64"),
            ));
        }
        let mut default = None;
        let mut doc = Vec::new();
        for a in &f.attrs {
            if a.path().is_ident("doc") {
                if let Meta::NameValue(nv) = &a.meta {
                    if let Some(s) = string(&nv.value) {
                        doc.push(s.trim().to_string());
                    }
                }
            } else if a.path().is_ident("elgen") {
                a.parse_nested_meta(|m| {
                    if m.path.is_ident("default") {
                        let e: Expr = m.value()?.parse()?;
                        default =
                            Some(number(&e).ok_or_else(|| err(e.span(), "expected a number"))?);
                        Ok(())
                    } else {
                        Err(m.error("unknown field attribute; expected `default = …`"))
                    }
                })?;
            }
        }
        spans.put(format!("field.{name}"), name.span());
        spans.put(format!("parameters.{name}"), name.span());
        fields.push(Field {
            name: name.to_string(),
            default,
            doc: if doc.is_empty() {
                None
            } else {
                Some(doc.join(" "))
            },
        });
    }

    let mut d = Description::default();
    let mut urdf: Option<PathBuf> = None;
    let mut define_default = true;
    let mut runtime = String::from("::elgen_runtime");
    let mut section = LagrangianSection::default();
    let mut any_section = false;
    let mut urdf_options = elgen::model::options::ModelOptions::new();
    let mut fallback = None;
    for a in input.attrs.iter().filter(|a| a.path().is_ident("elgen")) {
        fallback.get_or_insert(a.span());
        spans.put("lagrangian", a.span());
        a.parse_nested_meta(|m| {
            let key = m
                .path
                .get_ident()
                .map(|i| i.to_string())
                .unwrap_or_default();
            let kspan = m.path.span();
            match key.as_str() {
                "no_default" => {
                    define_default = false;
                    return Ok(());
                }
                "lock" => {
                    m.parse_nested_meta(|inner| {
                        let joint = inner
                            .path
                            .get_ident()
                            .map(|i| i.to_string())
                            .ok_or_else(|| inner.error("expected a joint name"))?;
                        let v: Expr = inner.value()?.parse()?;
                        let x = number(&v).ok_or_else(|| err(v.span(), "expected a number"))?;
                        urdf_options = urdf_options.clone().with_locked(joint, x);
                        Ok(())
                    })?;
                    spans.put("lock", kspan);
                    return Ok(());
                }
                "body" | "frame" | "barrier" | "coordinate" => {
                    let mut kv: Vec<(String, Span, Expr)> = Vec::new();
                    m.parse_nested_meta(|inner| {
                        let k = inner
                            .path
                            .get_ident()
                            .map(|i| i.to_string())
                            .ok_or_else(|| inner.error("expected a key"))?;
                        let v: Expr = inner.value()?.parse()?;
                        kv.push((k, inner.path.span(), v));
                        Ok(())
                    })?;
                    let get = |k: &str| kv.iter().find(|(n, _, _)| n == k);
                    let name = get("name")
                        .map(|(_, _, v)| string(v).ok_or_else(|| err(v.span(), "expected a string")))
                        .transpose()?
                        .ok_or_else(|| err(kspan, format!("`{key}(…)` needs `name = \"…\"`")))?;
                    let allowed: &[&str] = match key.as_str() {
                        "body" => &["name", "mass", "position", "rotation", "inertia"],
                        "frame" => &["name", "position", "rotation"],
                        "barrier" => &["name", "h", "k0", "k1"],
                        _ => &["name", "lower", "upper", "effort", "velocity"],
                    };
                    if let Some((k, s, _)) = kv.iter().find(|(k, _, _)| !allowed.contains(&k.as_str())) {
                        return Err(err(*s, format!("unknown key `{k}` in `{key}(…)`; expected {}", allowed.join(", "))));
                    }
                    let base = format!("{key}.{name}");
                    spans.put(base.clone(), kspan);
                    for (k, s, v) in &kv {
                        spans.put(format!("{base}.{k}"), v.span());
                        let _ = s;
                        if let Expr::Array(arr) = v {
                            for (i, x) in arr.elems.iter().enumerate() {
                                spans.put(format!("{base}.{k}[{}]", i + 1), x.span());
                            }
                        }
                    }
                    let need = |k: &str| {
                        get(k).map(|(_, _, v)| v).ok_or_else(|| err(kspan, format!("`{key}(…)` needs `{k} = …`")))
                    };
                    match key.as_str() {
                        "body" => {
                            spans.put(format!("body[{}]", d.bodies.len() + 1), kspan);
                            let position = array(need("position")?)?.into_iter().map(expr_text).collect::<syn::Result<_>>()?;
                            let inertia = get("inertia")
                                .map(|(_, _, v)| array(v)?.into_iter().map(expr_text).collect::<syn::Result<Vec<_>>>())
                                .transpose()?;
                            if let Some((_, _, Expr::Array(arr))) = get("inertia") {
                                {
                                    for (i, c) in ["ixx", "ixy", "ixz", "iyy", "iyz", "izz"].iter().enumerate() {
                                        if let Some(x) = arr.elems.iter().nth(i) {
                                            spans.put(format!("{base}.inertia.{c}"), x.span());
                                        }
                                    }
                                }
                            }
                            d.bodies.push(BodyEntry {
                                name,
                                mass: expr_text(need("mass")?)?,
                                position,
                                rotation: get("rotation").map(|(_, _, v)| rotation(v)).transpose()?.unwrap_or_default(),
                                inertia,
                            });
                        }
                        "frame" => {
                            spans.put(format!("frame[{}]", d.frames.len() + 1), kspan);
                            let position = array(need("position")?)?.into_iter().map(expr_text).collect::<syn::Result<_>>()?;
                            d.frames.push(FrameEntry {
                                name,
                                position,
                                rotation: get("rotation").map(|(_, _, v)| rotation(v)).transpose()?.unwrap_or_default(),
                            });
                        }
                        "barrier" => {
                            let h = need("h")?;
                            spans.0.insert(base.clone(), h.span());
                            let h = string(h).ok_or_else(|| err(h.span(), "expected the barrier as a string"))?;
                            let gain = |k: &str| -> syn::Result<Option<f64>> {
                                get(k).map(|(_, _, v)| number(v).ok_or_else(|| err(v.span(), "expected a number"))).transpose()
                            };
                            d.barriers.push(BarrierEntry { name, h, k0: gain("k0")?, k1: gain("k1")? });
                        }
                        _ => {
                            spans.put(format!("coordinates[{}]", d.coordinates.len() + 1), kspan);
                            spans.put("coordinates", kspan);
                            let lim = |k: &str| -> syn::Result<Option<f64>> {
                                get(k).map(|(_, _, v)| number(v).ok_or_else(|| err(v.span(), "expected a number"))).transpose()
                            };
                            d.coordinates.push(CoordinateEntry::Full(CoordinateTable {
                                name,
                                lower: lim("lower")?,
                                upper: lim("upper")?,
                                effort: lim("effort")?,
                                velocity: lim("velocity")?,
                            }));
                        }
                    }
                    return Ok(());
                }
                _ => {}
            }
            let e: Expr = m.value()?.parse()?;
            let vspan = e.span();
            match key.as_str() {
                "urdf" => {
                    urdf = Some(PathBuf::from(string(&e).ok_or_else(|| err(vspan, "expected the URDF path as a string"))?));
                    spans.put("urdf", vspan);
                }
                "runtime" => runtime = string(&e).ok_or_else(|| err(vspan, "expected a path as a string"))?,
                "mimic" => {
                    let mode = match string(&e).as_deref() {
                        Some("coupled") => elgen::model::options::MimicMode::Coupled,
                        Some("independent") => elgen::model::options::MimicMode::Independent,
                        _ => return Err(err(vspan, "expected \"coupled\" or \"independent\"")),
                    };
                    urdf_options = urdf_options.clone().with_mimic(mode);
                }
                "name" => {
                    d.name = Some(string(&e).ok_or_else(|| err(vspan, "expected a string"))?);
                    spans.put("name", vspan);
                }
                "coordinates" => {
                    spans.put("coordinates", vspan);
                    for (i, x) in array(&e)?.into_iter().enumerate() {
                        spans.put(format!("coordinates[{}]", d.coordinates.len() + 1), x.span());
                        let _ = i;
                        d.coordinates.push(CoordinateEntry::Name(
                            string(x).ok_or_else(|| err(x.span(), "expected a coordinate name as a string"))?,
                        ));
                    }
                }
                "T" | "V" => {
                    any_section = true;
                    spans.put(format!("lagrangian.{key}"), vspan);
                    let t = Some(expr_text(&e)?);
                    if key == "T" { section.kinetic = t } else { section.potential = t }
                }
                "M" => {
                    any_section = true;
                    spans.put("lagrangian.M", vspan);
                    let mut rows = Vec::new();
                    for (i, r) in array(&e)?.into_iter().enumerate() {
                        let mut row = Vec::new();
                        for (j, x) in array(r)?.into_iter().enumerate() {
                            spans.put(format!("lagrangian.M[{}][{}]", i + 1, j + 1), x.span());
                            row.push(expr_text(x)?);
                        }
                        rows.push(row);
                    }
                    section.mass_matrix = Some(rows);
                }
                "G" => {
                    any_section = true;
                    spans.put("lagrangian.G", vspan);
                    let mut g = Vec::new();
                    for (i, x) in array(&e)?.into_iter().enumerate() {
                        spans.put(format!("lagrangian.G[{}]", i + 1), x.span());
                        g.push(expr_text(x)?);
                    }
                    section.gravity = Some(g);
                }
                "gravity" => {
                    let g = numbers(&e)?;
                    if g.len() != 3 {
                        return Err(err(vspan, "expected [x, y, z]"));
                    }
                    d.gravity = Some([g[0], g[1], g[2]]);
                    spans.put("gravity", vspan);
                }
                "samples" => {
                    spans.put("samples", vspan);
                    d.samples = Some(array(&e)?.into_iter().map(numbers).collect::<syn::Result<_>>()?);
                }
                _ => {
                    return Err(err(
                        kspan,
                        format!(
                            "unknown key `{key}`; expected urdf, coordinates, coordinate(…), T, V, M, G, \
                             body(…), frame(…), barrier(…), gravity, samples, name, lock(…), mimic, no_default, runtime"
                        ),
                    ))
                }
            }
            Ok(())
        })?;
    }
    let Some(fallback) = fallback else {
        return Err(err(
            ident.span(),
            "EulerLagrange: add #[elgen(urdf = \"…\")] or #[elgen(coordinates = […], T = \"…\", V = \"…\")]",
        ));
    };
    if any_section {
        d.lagrangian = Some(section);
    }
    let manifest_dir =
        PathBuf::from(std::env::var("CARGO_MANIFEST_DIR").unwrap_or_else(|_| ".".into()));
    let system = match urdf {
        Some(path) => {
            if d.is_lagrangian() {
                return Err(err(
                    spans.find("urdf").unwrap_or(fallback),
                    "a URDF model takes no coordinates, T, V, M, G, body or frame (give one or the other)",
                ));
            }
            if let Some(g) = d.gravity {
                urdf_options = urdf_options.with_gravity(g);
            }
            System::Urdf {
                path,
                barriers: d.barriers,
                options: urdf_options,
            }
        }
        None => {
            if !d.is_lagrangian() {
                return Err(err(
                    fallback,
                    "missing coordinates: give `urdf = \"…\"`, or the generalized coordinates \
                     (`coordinates = [\"x\", \"theta\"]`) with T and V, M, or body(…) entries",
                ));
            }
            System::Description(Box::new(d))
        }
    };
    Ok(Parsed {
        spec: StructSpec {
            type_name: ident.to_string(),
            fields,
            system,
            manifest_dir,
            define_default,
            runtime_path: runtime,
        },
        spans,
        fallback,
    })
}

fn derive(input: &DeriveInput) -> syn::Result<TokenStream> {
    let p = parse(input)?;
    let out = expand(&p.spec).map_err(|e| {
        let span = e.key().and_then(|k| p.spans.find(&k)).unwrap_or(p.fallback);
        err(span, e.message())
    })?;
    let tokens = out.tokens;
    let tracked = out.inputs.iter().filter_map(|f| f.to_str()).map(|f| {
        quote!(
            const _: &[u8] = include_bytes!(#f);
        )
    });
    Ok(quote! {
        #tokens
        #(#tracked)*
    })
}
