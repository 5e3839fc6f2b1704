//! `#[derive(EulerLagrange)]`: the dynamics of a user's struct whose `f64` fields are the
//! physical parameters, generated at compile time by the same code as the `elgen` CLI.
//!
//! The macro is thin: it reads the attributes into an
//! [`elgen::macro_support::StructSpec`] and calls [`elgen::macro_support::expand`]; all the
//! mathematics (and every check, with its message) is in the elgen library. Errors are
//! compile errors pointing at the offending attribute. Each key is given once (the
//! repeatable entries `coordinate(…)`, `body(…)`, `frame(…)`, `barrier(…)`, `lock(…)`
//! aside); all the attribute errors are reported together, before any derivation.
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
//! (where `elgen_runtime` is, default `::elgen_runtime`); `strict` (every warning is an
//! error); `batch` (SIMD batched dynamics, `elgen_runtime::DynamicsBatch` over four
//! states per call); `batch_f32` (the same at eight states per call in `f32`). Field attribute:
//! `#[elgen(default = 1.0)]` (required for a Lagrangian system; a URDF gives the values).
//!
//! Warnings of the generator (an invalid inertia, a singular mass matrix, a barrier that
//! may not be differentiable) appear as compiler warnings at the derive — through the
//! use of a deprecated item whose note is the warning, since stable proc macros cannot
//! emit warnings of their own.
//!
//! The macro implements `elgen_runtime::Dynamics<N>` for the struct, `Default` (the
//! parameter defaults) unless `no_default`, inherent `DOF`, `COORDINATES`, `FRAMES`,
//! `PARAMETERS` and `scale_parameters`, and one `<Struct><Name>Barrier` struct per
//! barrier (`PendulumSwingBarrier`; it holds a copy of the model, so the struct must then
//! derive `Debug, Clone, Copy, PartialEq`). With `urdf = …`, the barriers of the URDF's
//! sidecar come along (`TwoLinkJointBoxBarrier` …).
#![forbid(unsafe_code)]

mod attrs;
mod errors;
mod values;

use std::collections::HashMap;

use proc_macro2::{Span, TokenStream};
use quote::{quote, quote_spanned};
use syn::{parse_macro_input, DeriveInput};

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
    /// Records `key` at `span` unless it has a span already.
    fn put(&mut self, key: impl Into<String>, span: Span) {
        self.0.entry(key.into()).or_insert(span);
    }

    /// Records `key` at `span`, replacing an earlier one.
    fn set(&mut self, key: impl Into<String>, span: Span) {
        self.0.insert(key.into(), span);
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

/// The attributes read ([`attrs::parse`]), then the library's expansion, its error pointed
/// at the attribute element it names. The trait impls on the user's struct come marked
/// `#[automatically_derived]` from the library; the macro adds only `const _` items (no
/// impls) that make rustc track the files read.
fn derive(input: &DeriveInput) -> syn::Result<TokenStream> {
    let p = attrs::parse(input)?;
    let out = elgen::macro_support::expand(&p.spec).map_err(|e| {
        let span = e.key().and_then(|k| p.spans.find(&k)).unwrap_or(p.fallback);
        values::err(span, e.message())
    })?;
    let tokens = out.tokens;
    let tracked = out.inputs.iter().filter_map(|f| f.to_str()).map(|f| {
        quote!(
            const _: &[u8] = include_bytes!(#f);
        )
    });
    // Stable proc macros cannot emit warnings; a use of a deprecated item carrying the
    // message makes rustc show it at the derive (`#[elgen(strict)]` makes it an error).
    let warnings = out.warnings.iter().map(|w| {
        let note = format!("elgen: {}", elgen::text::comment_text(w));
        quote_spanned! {p.fallback=>
            const _: () = {
                #[deprecated(note = #note)]
                #[allow(non_upper_case_globals)]
                const elgen_warning: () = ();
                elgen_warning
            };
        }
    });
    Ok(quote! {
        #tokens
        #(#tracked)*
        #(#warnings)*
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The spring of the UI tests, with `attrs` as its struct attribute.
    fn spring(attrs: TokenStream) -> DeriveInput {
        syn::parse_quote! {
            #[elgen(#attrs)]
            pub struct Spring {
                #[elgen(default = 1.0)]
                pub m: f64,
                #[elgen(default = 4.0)]
                pub k: f64,
            }
        }
    }

    #[test]
    fn batch_generates_the_simd_batched_functions() {
        let attrs = quote!(coordinates = ["x"], T = "0.5*m*x_dot^2", V = "0.5*k*x^2");
        let plain = derive(&spring(attrs.clone())).unwrap().to_string();
        let batched = derive(&spring(quote!(#attrs, batch))).unwrap().to_string();
        let simd = "const SIMD : bool = true";
        assert!(!plain.contains(simd) && batched.contains(simd));
        assert!(batched.contains("fn forward_dynamics_batch"));
    }

    #[test]
    fn trait_impls_on_the_struct_are_automatically_derived() {
        let input = spring(quote!(
            coordinates = ["x"],
            T = "0.5*m*x_dot^2",
            V = "0.5*k*x^2"
        ));
        let file: syn::File = syn::parse2(derive(&input).unwrap()).unwrap();
        let mut traits = Vec::new();
        for item in &file.items {
            if let syn::Item::Impl(i) = item {
                // the user's struct; the kernel structs of run-time dispatch are the
                // macro's own
                let on_spring =
                    matches!(&*i.self_ty, syn::Type::Path(p) if p.path.is_ident("Spring"));
                if let (Some((_, path, _)), true) = (&i.trait_, on_spring) {
                    let marked = i
                        .attrs
                        .iter()
                        .any(|a| a.path().is_ident("automatically_derived"));
                    traits.push(quote!(#path).to_string());
                    assert!(
                        marked,
                        "impl {} is not #[automatically_derived]",
                        quote!(#path)
                    );
                }
            }
        }
        assert_eq!(
            traits.len(),
            3,
            "Default, Dynamics and DynamicsBatch: {traits:?}"
        );
    }

    /// The messages of all the errors for `attrs`.
    fn errors(input: &DeriveInput) -> Vec<String> {
        match attrs::parse(input) {
            Ok(_) => Vec::new(),
            Err(e) => e.into_iter().map(|e| e.to_string()).collect(),
        }
    }

    #[test]
    fn every_attribute_error_is_reported() {
        let input = spring(quote!(
            coordinates = ["x"],
            T = "0.5*m*x_dot^2",
            T = "m*x_dot^2",
            V = 1 + 2,
            wibble = 3,
            body(
                name = "b",
                mass = "m",
                mass = "k",
                position = [0, 0, 0],
                colour = "red"
            ),
            lock(j = 0.1),
        ));
        assert_eq!(
            errors(&input),
            [
                "duplicate `T`: each key is given once",
                "`T` first given here",
                "expected an expression as a string (\"l*sin(theta)\") or a number",
                "unknown key `wibble`; expected urdf, coordinates, coordinate(…), T, V, M, G, \
                 body(…), frame(…), barrier(…), gravity, samples, name, lock(…), mimic, \
                 no_default, strict, batch, batch_f32, runtime",
                "duplicate `mass` in `body(…)`: each key is given once",
                "`mass` in `body(…)` first given here",
                "unknown key `colour` in `body(…)`; expected name, mass, position, rotation, inertia",
                "`lock(…)` applies to a URDF model only: add `urdf = \"…\"` or remove it",
            ]
        );
    }

    #[test]
    fn field_attribute_errors_come_with_the_others() {
        let input: DeriveInput = syn::parse_quote! {
            #[elgen(urdf = "robot.urdf", T = "0", urdf = "other.urdf")]
            pub struct Arm {
                #[elgen(default = 1.0, default = 2.0, scale = 3)]
                pub link1_mass: f64,
                pub link2_mass: f32,
            }
        };
        assert_eq!(
            errors(&input),
            [
                "duplicate `urdf`: each key is given once",
                "`urdf` first given here",
                "`T` conflicts with `urdf`: a URDF model takes no coordinates, T, V, M, G, \
                 body, frame, samples or name (give one or the other)",
                "duplicate `default`: each key is given once",
                "`default` first given here",
                "unknown field attribute `scale`; expected `default = …`",
                "parameter field `link2_mass` must be f64",
            ]
        );
    }
}
