//! Reading the struct and its `#[elgen(…)]` attributes into a [`StructSpec`].
//!
//! Every attribute error (an unknown key, a value of the wrong type, a key given twice,
//! keys that do not go together, a field's attribute) is collected, and all are reported
//! at once with their spans; the library is called only when there are none.

use std::path::PathBuf;

use elgen::description::{
    BarrierEntry, BodyEntry, CoordinateEntry, CoordinateTable, Description, FrameEntry,
    LagrangianSection,
};
use elgen::macro_support::{Field, StructSpec, System};
use elgen::model::options::{MimicMode, ModelOptions};
use proc_macro2::Span;
use syn::meta::ParseNestedMeta;
use syn::spanned::Spanned;
use syn::{Data, DeriveInput, Expr, Meta, Token};

use crate::errors::{Errors, Seen};
use crate::values::{
    a_number, a_string, array, err, expr_text, expr_texts, key_of, numbers, optional, rotation,
    skip_value, string,
};
use crate::Spans;

/// The keys of the struct attribute, for the unknown-key message.
const KEYS: &str = "urdf, coordinates, coordinate(…), T, V, M, G, body(…), frame(…), \
                    barrier(…), gravity, samples, name, lock(…), mimic, no_default, strict, batch, batch_f32, runtime";
/// Keys that define a system by its Lagrangian: a URDF model takes none of them.
const LAGRANGIAN_ONLY: [&str; 10] = [
    "coordinates",
    "coordinate",
    "T",
    "V",
    "M",
    "G",
    "body",
    "frame",
    "samples",
    "name",
];
/// Keys that apply to a URDF model only.
const URDF_ONLY: [&str; 2] = ["lock", "mimic"];

/// The macro's reading of the struct.
pub(crate) struct Parsed {
    pub(crate) spec: StructSpec,
    /// Where each description key was written, for the library's errors.
    pub(crate) spans: Spans,
    /// The first `#[elgen(…)]` attribute: where an error without a better place points.
    pub(crate) fallback: Span,
}

/// What the attributes say so far.
struct Reader {
    errors: Errors,
    /// The struct attribute's keys.
    seen: Seen,
    spans: Spans,
    d: Description,
    section: LagrangianSection,
    any_section: bool,
    urdf: Option<PathBuf>,
    options: ModelOptions,
    define_default: bool,
    strict: bool,
    batch: bool,
    batch_f32: bool,
    runtime: String,
    /// The first span of each key that belongs to one kind of system only.
    kind_keys: Vec<(&'static str, Span)>,
}

/// Reads the struct; all attribute errors together, or the spec.
pub(crate) fn parse(input: &DeriveInput) -> syn::Result<Parsed> {
    let mut r = Reader {
        errors: Errors::default(),
        seen: Seen::default(),
        spans: Spans::default(),
        d: Description::default(),
        section: LagrangianSection::default(),
        any_section: false,
        urdf: None,
        options: ModelOptions::new(),
        define_default: true,
        strict: false,
        batch: false,
        batch_f32: false,
        runtime: String::from("::elgen_runtime"),
        kind_keys: Vec::new(),
    };
    let mut fallback = None;
    for a in input.attrs.iter().filter(|a| a.path().is_ident("elgen")) {
        fallback.get_or_insert(a.span());
        r.spans.put("lagrangian", a.span());
        let read = a.parse_nested_meta(|m| r.item(&m));
        r.errors.take(read);
    }
    r.conflicts();
    let Some(fields) = r.fields(input) else {
        return Err(r.errors.into_error());
    };
    let Some(fallback) = fallback else {
        r.errors.push(err(
            input.ident.span(),
            "EulerLagrange: add #[elgen(urdf = \"…\")] or #[elgen(coordinates = […], T = \"…\", V = \"…\")]",
        ));
        return Err(r.errors.into_error());
    };
    r.errors.check()?;
    let mut d = r.d;
    if r.any_section {
        d.lagrangian = Some(r.section);
    }
    let system = match r.urdf {
        Some(path) => System::Urdf {
            path,
            options: Box::new(match d.gravity {
                Some(g) => r.options.with_gravity(g),
                None => r.options,
            }),
            barriers: d.barriers,
        },
        None if d.is_lagrangian() => System::Description(Box::new(d)),
        None => {
            return Err(err(
                fallback,
                "missing coordinates: give `urdf = \"…\"`, or the generalized coordinates \
                 (`coordinates = [\"x\", \"theta\"]`) with T and V, M, or body(…) entries",
            ))
        }
    };
    Ok(Parsed {
        spec: StructSpec {
            type_name: input.ident.to_string(),
            fields,
            system,
            manifest_dir: std::env::var("CARGO_MANIFEST_DIR")
                .unwrap_or_else(|_| ".".into())
                .into(),
            define_default: r.define_default,
            runtime_path: r.runtime,
            strict: r.strict,
            batch: r.batch,
            batch_f32: r.batch_f32,
        },
        spans: r.spans,
        fallback,
    })
}

impl Reader {
    /// The fields (the parameters) with their docs and `#[elgen(default = …)]`; `None`
    /// if the input is not a struct.
    fn fields(&mut self, input: &DeriveInput) -> Option<Vec<Field>> {
        if !input.generics.params.is_empty() {
            self.errors.push(err(
                input.generics.span(),
                "EulerLagrange: generic structs are not supported",
            ));
        }
        let Data::Struct(data) = &input.data else {
            self.errors.push(err(
                input.ident.span(),
                "EulerLagrange: only structs (whose fields are the parameters)",
            ));
            return None;
        };
        if let syn::Fields::Unnamed(u) = &data.fields {
            self.errors.push(err(
                u.span(),
                "EulerLagrange: the struct needs named fields (the parameters)",
            ));
            return Some(Vec::new());
        }
        let mut fields = Vec::new();
        for f in &data.fields {
            let Some(name) = &f.ident else { continue };
            if !matches!(&f.ty, syn::Type::Path(p) if p.path.is_ident("f64")) {
                self.errors.push(err(
                    f.ty.span(),
                    format!("parameter field `{name}` must be f64"),
                ));
            }
            let doc: Vec<String> = f
                .attrs
                .iter()
                .filter(|a| a.path().is_ident("doc"))
                .filter_map(|a| match &a.meta {
                    Meta::NameValue(nv) => string(&nv.value).map(|s| s.trim().to_string()),
                    _ => None,
                })
                .collect();
            self.spans.put(format!("field.{name}"), name.span());
            self.spans.put(format!("parameters.{name}"), name.span());
            fields.push(Field {
                name: name.to_string(),
                default: self.field_default(f),
                doc: (!doc.is_empty()).then(|| doc.join(" ")),
            });
        }
        Some(fields)
    }

    /// The field's `#[elgen(default = …)]`, the only field attribute.
    fn field_default(&mut self, f: &syn::Field) -> Option<f64> {
        let mut seen = Seen::default();
        let mut default = None;
        for a in f.attrs.iter().filter(|a| a.path().is_ident("elgen")) {
            let read = a.parse_nested_meta(|m| {
                let key = key_of(&m.path);
                let kspan = m.path.span();
                if key != "default" {
                    self.errors.push(err(
                        kspan,
                        format!("unknown field attribute `{key}`; expected `default = …`"),
                    ));
                    return skip_value(&m);
                }
                let e: Expr = m.value()?.parse()?;
                if seen.once(&key, kspan, &mut self.errors) {
                    default = self.errors.take(a_number(&e));
                }
                Ok(())
            });
            self.errors.take(read);
        }
        default
    }

    /// One item of the struct attribute. Only a syntax error is returned (the rest of
    /// that attribute cannot be read then); the others are collected.
    fn item(&mut self, m: &ParseNestedMeta) -> syn::Result<()> {
        let key = key_of(&m.path);
        let kspan = m.path.span();
        match key.as_str() {
            "body" | "frame" | "barrier" | "coordinate" => return self.entry(&key, kspan, m),
            "lock" => return self.lock(kspan, m),
            "no_default" | "strict" | "batch" | "batch_f32" => {
                if !m.input.is_empty() && !m.input.peek(Token![,]) {
                    self.errors
                        .push(err(kspan, format!("`{key}` takes no value")));
                    skip_value(m)?;
                }
                if self.seen.once(&key, kspan, &mut self.errors) {
                    if key == "strict" {
                        self.strict = true;
                    } else if key == "batch" {
                        self.batch = true;
                    } else if key == "batch_f32" {
                        self.batch_f32 = true;
                    } else {
                        self.define_default = false;
                    }
                }
                return Ok(());
            }
            "urdf" | "runtime" | "mimic" | "name" | "coordinates" | "T" | "V" | "M" | "G"
            | "gravity" | "samples" => {}
            _ => {
                self.errors
                    .push(err(kspan, format!("unknown key `{key}`; expected {KEYS}")));
                return skip_value(m);
            }
        }
        let e: Expr = m.value()?.parse()?;
        if self.seen.once(&key, kspan, &mut self.errors) {
            self.note_kind(&key, kspan);
            let read = self.value(&key, &e);
            self.errors.take(read);
        }
        Ok(())
    }

    /// Remembers where a key that belongs to one kind of system was first given.
    fn note_kind(&mut self, key: &str, span: Span) {
        let known = LAGRANGIAN_ONLY
            .iter()
            .chain(&URDF_ONLY)
            .find(|k| **k == key);
        if let Some(k) = known {
            if !self.kind_keys.iter().any(|(n, _)| n == k) {
                self.kind_keys.push((k, span));
            }
        }
    }

    /// `urdf` with keys of a Lagrangian system, or URDF options without `urdf`: an error
    /// at each such key.
    fn conflicts(&mut self) {
        let urdf = self.seen.contains("urdf");
        for (key, span) in &self.kind_keys {
            let label = match *key {
                "coordinate" | "body" | "frame" | "lock" => format!("{key}(…)"),
                k => k.to_string(),
            };
            let message = match (urdf, URDF_ONLY.contains(key)) {
                (true, false) => format!(
                    "`{label}` conflicts with `urdf`: a URDF model takes no coordinates, T, V, \
                     M, G, body, frame, samples or name (give one or the other)"
                ),
                (false, true) => format!(
                    "`{label}` applies to a URDF model only: add `urdf = \"…\"` or remove it"
                ),
                _ => continue,
            };
            self.errors.push(err(*span, message));
        }
    }

    /// The value of `key = …` (a key read once).
    fn value(&mut self, key: &str, e: &Expr) -> syn::Result<()> {
        let span = e.span();
        match key {
            "urdf" => {
                self.urdf = Some(a_string(e, "expected the URDF path as a string")?.into());
                self.spans.put("urdf", span);
            }
            "runtime" => {
                self.runtime = a_string(e, "expected a path as a string")?;
                self.spans.put("runtime", span);
            }
            "mimic" => {
                let mode = match string(e).as_deref() {
                    Some("coupled") => MimicMode::Coupled,
                    Some("independent") => MimicMode::Independent,
                    _ => return Err(err(span, "expected \"coupled\" or \"independent\"")),
                };
                self.options = self.options.clone().with_mimic(mode);
            }
            "name" => {
                self.d.name = Some(a_string(e, "expected a string")?);
                self.spans.put("name", span);
            }
            "coordinates" => {
                self.spans.put("coordinates", span);
                for x in array(e)? {
                    let name = a_string(x, "expected a coordinate name as a string")?;
                    self.coordinate(x.span(), CoordinateEntry::Name(name));
                }
            }
            "T" | "V" => {
                let t = Some(expr_text(e)?);
                if key == "T" {
                    self.section.kinetic = t;
                } else {
                    self.section.potential = t;
                }
                self.lagrangian(key, span);
            }
            "M" => {
                let mut rows = Vec::new();
                for (i, r) in array(e)?.into_iter().enumerate() {
                    for (j, x) in array(r)?.into_iter().enumerate() {
                        let at = format!("lagrangian.M[{}][{}]", i + 1, j + 1);
                        self.spans.put(at, x.span());
                    }
                    rows.push(expr_texts(r)?);
                }
                self.section.mass_matrix = Some(rows);
                self.lagrangian(key, span);
            }
            "G" => {
                for (i, x) in array(e)?.into_iter().enumerate() {
                    self.spans.put(format!("lagrangian.G[{}]", i + 1), x.span());
                }
                self.section.gravity = Some(expr_texts(e)?);
                self.lagrangian(key, span);
            }
            "gravity" => {
                let &[x, y, z] = numbers(e)?.as_slice() else {
                    return Err(err(span, "expected [x, y, z]"));
                };
                self.d.gravity = Some([x, y, z]);
                self.spans.put("gravity", span);
            }
            "samples" => {
                let rows = array(e)?.into_iter().map(numbers);
                self.d.samples = Some(rows.collect::<syn::Result<_>>()?);
                self.spans.put("samples", span);
            }
            _ => unreachable!("`item` lists the keys with a value"),
        }
        Ok(())
    }

    /// T, V, M or G was given (at `span`).
    fn lagrangian(&mut self, key: &str, span: Span) {
        self.any_section = true;
        self.spans.put(format!("lagrangian.{key}"), span);
    }

    fn coordinate(&mut self, span: Span, c: CoordinateEntry) {
        let at = format!("coordinates[{}]", self.d.coordinates.len() + 1);
        self.spans.put(at, span);
        self.d.coordinates.push(c);
    }

    /// `lock(joint = position, …)`; may be repeated, each joint locked once.
    fn lock(&mut self, kspan: Span, m: &ParseNestedMeta) -> syn::Result<()> {
        self.note_kind("lock", kspan);
        self.spans.put("lock", kspan);
        m.parse_nested_meta(|inner| {
            let Some(joint) = inner.path.get_ident().map(|i| i.to_string()) else {
                self.errors.push(inner.error("expected a joint name"));
                return skip_value(&inner);
            };
            let v: Expr = inner.value()?.parse()?;
            let key = format!("lock({joint})");
            if self.seen.once(&key, inner.path.span(), &mut self.errors) {
                if let Some(x) = self.errors.take(a_number(&v)) {
                    self.options = self.options.clone().with_locked(joint, x);
                }
            }
            Ok(())
        })
    }

    /// `body(…)`, `frame(…)`, `barrier(…)` or `coordinate(…)` (`kind`); may be repeated.
    fn entry(&mut self, kind: &str, kspan: Span, m: &ParseNestedMeta) -> syn::Result<()> {
        let allowed: &[&str] = match kind {
            "body" => &["name", "mass", "position", "rotation", "inertia"],
            "frame" => &["name", "position", "rotation"],
            "barrier" => &["name", "h", "k0", "k1"],
            _ => &["name", "lower", "upper", "effort", "velocity"],
        };
        let mut seen = Seen::within(kind);
        let mut kv: Vec<(String, Expr)> = Vec::new();
        let errors = &mut self.errors;
        m.parse_nested_meta(|inner| {
            let k = key_of(&inner.path);
            let s = inner.path.span();
            if !allowed.contains(&k.as_str()) {
                let expected = allowed.join(", ");
                errors.push(err(
                    s,
                    format!("unknown key `{k}` in `{kind}(…)`; expected {expected}"),
                ));
                return skip_value(&inner);
            }
            let v: Expr = inner.value()?.parse()?;
            if seen.once(&k, s, errors) {
                kv.push((k, v));
            }
            Ok(())
        })?;
        self.note_kind(kind, kspan);

        let get = |k: &str| kv.iter().find(|(n, _)| n == k).map(|(_, v)| v);
        let need =
            |k: &str| get(k).ok_or_else(|| err(kspan, format!("`{kind}(…)` needs `{k} = …`")));
        let e = &mut self.errors;
        let name = e.take(need("name").and_then(|v| a_string(v, "expected a string")));
        let number = |k: &str| optional(get(k), a_number);
        let d = &mut self.d;
        let index_key = match kind {
            "body" => {
                let mass = e.take(need("mass").and_then(expr_text));
                let position = e.take(need("position").and_then(expr_texts));
                let rotation = e.take(optional(get("rotation"), rotation));
                let inertia = e.take(optional(get("inertia"), expr_texts));
                let index = d.bodies.len() + 1;
                if let (Some(name), Some(mass), Some(position), Some(rotation), Some(inertia)) =
                    (name.clone(), mass, position, rotation, inertia)
                {
                    d.bodies.push(BodyEntry {
                        name,
                        mass,
                        position,
                        rotation: rotation.unwrap_or_default(),
                        inertia,
                    });
                }
                Some(format!("body[{index}]"))
            }
            "frame" => {
                let position = e.take(need("position").and_then(expr_texts));
                let rotation = e.take(optional(get("rotation"), rotation));
                let index = d.frames.len() + 1;
                if let (Some(name), Some(position), Some(rotation)) =
                    (name.clone(), position, rotation)
                {
                    d.frames.push(FrameEntry {
                        name,
                        position,
                        rotation: rotation.unwrap_or_default(),
                    });
                }
                Some(format!("frame[{index}]"))
            }
            "barrier" => {
                let h =
                    e.take(need("h").and_then(|v| a_string(v, "expected the barrier as a string")));
                let (k0, k1) = (e.take(number("k0")), e.take(number("k1")));
                if let (Some(name), Some(h), Some(k0), Some(k1)) = (name.clone(), h, k0, k1) {
                    d.barriers.push(BarrierEntry { name, h, k0, k1 });
                }
                None
            }
            _ => {
                let limits = ["lower", "upper", "effort", "velocity"].map(|k| e.take(number(k)));
                if let (Some(name), [Some(lower), Some(upper), Some(effort), Some(velocity)]) =
                    (name.clone(), limits)
                {
                    let table = CoordinateTable {
                        name,
                        lower,
                        upper,
                        effort,
                        velocity,
                    };
                    self.spans.put("coordinates", kspan);
                    self.coordinate(kspan, CoordinateEntry::Full(table));
                }
                None
            }
        };
        if let Some(name) = name {
            self.entry_spans(kind, &name, kspan, index_key, &kv);
        }
        Ok(())
    }

    /// The spans of an entry's keys and list elements (`body.bob.position[2]`).
    fn entry_spans(
        &mut self,
        kind: &str,
        name: &str,
        kspan: Span,
        index_key: Option<String>,
        kv: &[(String, Expr)],
    ) {
        let base = format!("{kind}.{name}");
        if let Some(k) = index_key {
            self.spans.put(k, kspan);
        }
        self.spans.put(base.clone(), kspan);
        for (k, v) in kv {
            self.spans.put(format!("{base}.{k}"), v.span());
            if let Expr::Array(arr) = v {
                for (i, x) in arr.elems.iter().enumerate() {
                    self.spans.put(format!("{base}.{k}[{}]", i + 1), x.span());
                    if k == "inertia" {
                        if let Some(c) = ["ixx", "ixy", "ixz", "iyy", "iyz", "izz"].get(i) {
                            self.spans.put(format!("{base}.inertia.{c}"), x.span());
                        }
                    }
                }
            }
            if kind == "barrier" && k == "h" {
                // a barrier's errors point at its expression
                self.spans.set(base.clone(), v.span());
            }
        }
    }
}
