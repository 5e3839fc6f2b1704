//! Rust code for barriers: one struct per [`DerivedBarrier`] implementing
//! `elgen_runtime::Barrier<N>`, and one struct for all of a model's barriers together
//! (`<Model>Barriers`) implementing `elgen_runtime::BarrierGroup<N>`.
//!
//! The struct wraps the generated model type (`pub struct WallBarrier { pub model:
//! TwoLink }`) and reads the runtime parameters as `self.model.<param>`, so a barrier
//! always sees the same parameter values as the model it was built with. The code names
//! the model type unqualified: emit it into the module that holds the dynamics (or one
//! that imports the type). `terms` is straight-line code like the dynamics: `sin`/`cos`
//! of each joint once, every shared subexpression (the forward kinematics) once.

use proc_macro2::{Literal, TokenStream};
use quote::{format_ident, quote};

use super::dispatch::Param;
use super::function::{lit, FnEmitter, Inputs};
use super::{render, EmitOptions};
use crate::barrier::{BarrierRoots, DerivedBarrier, RelativeDegree, SymbolicBarriers};
use crate::model::Model;

/// The generated type of a barrier: `wall` → `WallBarrier`, `tip_wall` →
/// `TipWallBarrier`.
pub fn barrier_type_name(name: &str) -> String {
    format!("{}Barrier", crate::naming::type_name(name))
}

/// Emit the barriers of `sb` as formatted Rust source (header included). `opts` gives the
/// model's type name (or derives it from the model name) and the runtime path.
pub fn emit_barriers(model: &Model, sb: &SymbolicBarriers, opts: &EmitOptions) -> String {
    render(opts, &barrier_tokens(model, sb, opts))
}

/// The tokens of every barrier of `sb` (unformatted).
pub fn barrier_tokens(model: &Model, sb: &SymbolicBarriers, opts: &EmitOptions) -> TokenStream {
    let rt: syn::Path = syn::parse_str(&opts.runtime_path)
        .expect("runtime path is a Rust path (checked by pipeline::run)");
    let model_ty = format_ident!(
        "{}",
        opts.type_name
            .clone()
            .unwrap_or_else(|| crate::naming::type_name(&model.name))
    );
    let inputs = Inputs {
        params: model.parameters.iter().map(|p| p.name.clone()).collect(),
        runtime: quote!(#rt),
        dof: sb.dof,
    };
    // a user's struct (the derive macro) may share its module with other models: prefix
    // the barrier types with the struct's name (`TwoLinkArmWallBarrier`)
    let prefix = if opts.define_struct {
        String::new()
    } else {
        model_ty.to_string()
    };
    let mut out = TokenStream::new();
    for b in &sb.barriers {
        out.extend(one(sb, b, &inputs, &rt, &model_ty, &prefix));
    }
    if !sb.barriers.is_empty() {
        out.extend(group(sb, &inputs, &rt, &model_ty));
    }
    out
}

/// The relative degree and the `BarrierTerms` value of a barrier whose roots (in
/// [`BarrierRoots::all`] order) the emitter computed into `vals`.
fn terms_tokens(
    roots: &BarrierRoots,
    vals: &[TokenStream],
    n: usize,
    rt: &syn::Path,
) -> (TokenStream, TokenStream) {
    let n_lit = Literal::usize_unsuffixed(n);
    let vector = |v: &[TokenStream]| quote!(#rt::nalgebra::SVector::<f64, #n_lit>::from([#(#v),*]));
    let h = &vals[0];
    match roots {
        BarrierRoots::Position { .. } => {
            let (gradient, curvature) = (vector(&vals[1..=n]), &vals[n + 1]);
            (
                quote!(#rt::RelativeDegree::Two),
                quote!(#rt::BarrierTerms::Position { h: #h, gradient: #gradient, curvature: #curvature }),
            )
        }
        BarrierRoots::Velocity { .. } => {
            let (dq, dqd) = (vector(&vals[1..=n]), vector(&vals[n + 1..=2 * n]));
            (
                quote!(#rt::RelativeDegree::One),
                quote!(#rt::BarrierTerms::Velocity { h: #h, dh_dq: #dq, dh_dqd: #dqd }),
            )
        }
    }
}

/// The type of the group of all barriers of a model: `TwoLink` → `TwoLinkBarriers`.
pub fn group_type_name(model_type: &str) -> String {
    format!("{model_type}Barriers")
}

/// All barriers of `sb` as one `elgen_runtime::BarrierGroup<N>`: one straight-line function
/// for every row, so what the rows share (the `sin`/`cos` of the joints, the forward
/// kinematics of a frame several barriers read) is computed once per tick.
fn group(
    sb: &SymbolicBarriers,
    inputs: &Inputs,
    rt: &syn::Path,
    model_ty: &proc_macro2::Ident,
) -> TokenStream {
    let n = sb.dof;
    let n_lit = Literal::usize_unsuffixed(n);
    let rows = sb.barriers.len();
    let rows_lit = Literal::usize_unsuffixed(rows);
    let ty = format_ident!("{}", group_type_name(&model_ty.to_string()));
    let roots: Vec<crate::sym::Id> = sb.barriers.iter().flat_map(|b| b.roots.all()).collect();
    let (body, vals) = FnEmitter::new(&sb.graph, inputs)
        .with_params_base(quote!(self.model))
        .with_arith(quote!(A))
        .emit(&roots, &["q", "qd"]);
    let mut at = 0;
    let mut writes = Vec::with_capacity(rows);
    let mut names = Vec::with_capacity(rows);
    let mut degrees = Vec::with_capacity(rows);
    let mut gains = Vec::with_capacity(rows);
    for (k, b) in sb.barriers.iter().enumerate() {
        let k_lit = Literal::usize_unsuffixed(k);
        let width = b.roots.all().len();
        let v = &vals[at..at + width];
        at += width;
        names.push(b.spec.name.as_str());
        let (k0, k1) = (lit(b.spec.k0), lit(b.spec.k1));
        let (degree, terms) = terms_tokens(&b.roots, v, n, rt);
        writes.push(quote!(out[#k_lit] = #terms;));
        degrees.push(degree);
        gains.push(match &b.roots {
            BarrierRoots::Position { .. } => quote!(#rt::EcbfGains::second_order(#k0, #k1)?),
            BarrierRoots::Velocity { .. } => quote!(#rt::EcbfGains::first_order(#k0)?),
        });
    }
    let rtp = quote!(#rt);
    let vec_n = quote!(#rt::Vector<#n_lit>);
    let terms_into = super::dispatch::method(
        &rtp,
        &ty,
        "terms_into",
        &[
            Param::by_ref("q", vec_n.clone()),
            Param::by_ref("qd", vec_n),
            Param::by_mut("out", quote!([#rt::BarrierTerms<#n_lit>])),
        ],
        &quote!(()),
        quote!({
            #body
            #(#writes)*
        }),
        super::dispatch::cost(&sb.graph, &roots),
    );
    let (call, kernel, with) = (terms_into.call, terms_into.kernel, terms_into.method);
    let doc = format!(
        "The description's barriers ({rows} rows) as one barrier group, rows in the \
         description's order (the single barrier types give the same terms row by row, to \
         rounding); add \
         it with `SafetyFilter::with_barrier_group(group, &{ty}::gains()?)`. One call computes \
         every row, what rows share once."
    );
    quote! {
        #[doc = #doc]
        #[derive(Debug, Clone, Copy, PartialEq, Default)]
        pub struct #ty {
            /// The model whose runtime parameters the barriers read.
            pub model: #model_ty,
        }

        impl #ty {
            /// Number of rows.
            pub const ROWS: usize = #rows_lit;
            /// The rows' names, in order.
            pub const NAMES: [&'static str; #rows_lit] = [#(#names),*];
            /// The rows' relative degrees, in order.
            pub const RELATIVE_DEGREES: [#rt::RelativeDegree; #rows_lit] = [#(#degrees),*];
            /// The barriers over `model`'s parameter values.
            pub fn new(model: #model_ty) -> Self {
                Self { model }
            }
            /// The ECBF gains of every row from the description, for
            /// `SafetyFilter::with_barrier_group` (checked at generation, so this is `Ok`).
            pub fn gains() -> ::core::result::Result<[#rt::EcbfGains; #rows_lit], #rt::GainError> {
                Ok([#(#gains),*])
            }
        }

        #kernel

        #[allow(clippy::all, clippy::pedantic, unused_parens)]
        impl #ty {
            #with
        }

        #[allow(clippy::all, clippy::pedantic, unused_parens)]
        impl #rt::BarrierGroup<#n_lit> for #ty {
            fn rows(&self) -> usize {
                Self::ROWS
            }
            fn row_name(&self, i: usize) -> &str {
                Self::NAMES[i]
            }
            fn row_relative_degree(&self, i: usize) -> #rt::RelativeDegree {
                Self::RELATIVE_DEGREES[i]
            }
            fn terms_into(
                &self,
                q: &#rt::Vector<#n_lit>,
                qd: &#rt::Vector<#n_lit>,
                out: &mut [#rt::BarrierTerms<#n_lit>],
            ) #call
        }
    }
}

fn one(
    sb: &SymbolicBarriers,
    b: &DerivedBarrier,
    inputs: &Inputs,
    rt: &syn::Path,
    model_ty: &proc_macro2::Ident,
    prefix: &str,
) -> TokenStream {
    let n = sb.dof;
    let n_lit = Literal::usize_unsuffixed(n);
    let vec_n = quote!(#rt::Vector<#n_lit>);
    let ty = format_ident!("{prefix}{}", barrier_type_name(&b.spec.name));
    let name = b.spec.name.as_str();
    let expr = b.spec.expr.as_str();
    let (k0, k1) = (lit(b.spec.k0), lit(b.spec.k1));
    let roots = b.roots.all();
    let (body, vals) = FnEmitter::new(&sb.graph, inputs)
        .with_params_base(quote!(self.model))
        .with_arith(quote!(A))
        .emit(&roots, &["q", "qd"]);
    let gains = match &b.roots {
        BarrierRoots::Position { .. } => quote!(#rt::EcbfGains::second_order(Self::K0, Self::K1)),
        BarrierRoots::Velocity { .. } => quote!(#rt::EcbfGains::first_order(Self::K0)),
    };
    let (degree, terms) = terms_tokens(&b.roots, &vals, n, rt);
    let degree_doc = match &b.roots {
        BarrierRoots::Position { .. } => "2: `terms` gives h, ∇_q h and q̇ᵀ ∇²h q̇",
        BarrierRoots::Velocity { .. } => "1: `terms` gives h, ∂h/∂q and ∂h/∂q̇",
    };
    debug_assert_eq!(
        b.relative_degree == RelativeDegree::Two,
        matches!(b.roots, BarrierRoots::Position { .. })
    );
    let terms_method = super::dispatch::method(
        &quote!(#rt),
        &ty,
        "terms",
        &[
            Param::by_ref("q", vec_n.clone()),
            Param::by_ref("qd", vec_n.clone()),
        ],
        &quote!(#rt::BarrierTerms<#n_lit>),
        quote!({
            #body
            #terms
        }),
        super::dispatch::cost(&sb.graph, &roots),
    );
    let (call, kernel, with) = (terms_method.call, terms_method.kernel, terms_method.method);
    let mut doc = format!(
        "Barrier {}: {}, safe set `h ≥ 0`; relative degree {degree_doc}; \
         gains `K = [{}, {}]`.",
        crate::text::doc_code(name),
        crate::text::doc_code(&format!("h = {expr}")),
        b.spec.k0,
        b.spec.k1
    );
    for w in &b.warnings {
        doc.push_str(&format!(
            "\n\nWarning ({}).",
            crate::text::doc_text(&w.to_string())
        ));
    }
    quote! {
        #[doc = #doc]
        #[derive(Debug, Clone, Copy, PartialEq, Default)]
        pub struct #ty {
            /// The model whose runtime parameters the barrier reads.
            pub model: #model_ty,
        }

        impl #ty {
            /// The barrier's name.
            pub const NAME: &'static str = #name;
            /// `h` as written in the description.
            pub const EXPRESSION: &'static str = #expr;
            /// `k0` of the ECBF gains from the description.
            pub const K0: f64 = #k0;
            /// `k1` of the ECBF gains from the description (unused for relative degree 1).
            pub const K1: f64 = #k1;
            /// The barrier over `model`'s parameter values.
            pub fn new(model: #model_ty) -> Self {
                Self { model }
            }
            /// The ECBF gains from the description, for `SafetyFilter::with_barrier`
            /// (checked at generation, so this is `Ok`).
            pub fn gains() -> ::core::result::Result<#rt::EcbfGains, #rt::GainError> {
                #gains
            }
        }

        #kernel

        #[allow(clippy::all, clippy::pedantic, unused_parens)]
        impl #ty {
            #with
        }

        #[allow(clippy::all, clippy::pedantic, unused_parens)]
        impl #rt::Barrier<#n_lit> for #ty {
            fn name(&self) -> &str {
                Self::NAME
            }
            fn relative_degree(&self) -> #rt::RelativeDegree {
                #degree
            }
            fn terms(&self, q: &#vec_n, qd: &#vec_n) -> #rt::BarrierTerms<#n_lit> #call
        }
    }
}
