//! Emission of the joint-torque regressor (opt-in: `--regressor`, `Config::regressor`):
//! `REGRESSOR_COLUMNS`, `regressor` and `parameters` (the `elgen_runtime::Regressor`
//! implementation), and the base parameters: `BASE_PARAMETERS` (each written out with the
//! column names), `BASE_COLUMNS`, `regressor_base` and `base_parameters`.

use proc_macro2::{Literal, TokenStream};
use quote::{format_ident, quote};

use super::function::{lit, FnEmitter, Inputs};
use super::EmitOptions;
use crate::derive::regressor::{ColumnKind, SymbolicRegressor};
use crate::model::Model;

/// `y[i][j] = …` for every entry of a row-major `rows × width` set of roots, each stored
/// as soon as it is computed (zeros included: `y` is not cleared first), and the Coulomb
/// columns `sign q̇_i`.
fn fill(
    sr: &SymbolicRegressor,
    inputs: &Inputs,
    roots: &[crate::sym::Id],
    width: usize,
    coulomb: &[(usize, usize)],
) -> TokenStream {
    let dest = |k: usize| {
        let (i, j) = (
            Literal::usize_unsuffixed(k / width),
            Literal::usize_unsuffixed(k % width),
        );
        quote!(y[#i][#j])
    };
    let mut body = FnEmitter::new(&sr.graph, inputs)
        .with_arith(quote!(A))
        .emit_stores(roots, &["q", "qd", "qdd"], &dest);
    for &(i, j) in coulomb {
        let (i, j) = (Literal::usize_unsuffixed(i), Literal::usize_unsuffixed(j));
        body.extend(quote! {
            y[#i][#j] = if qd[#i] > 0.0 { 1.0 } else if qd[#i] < 0.0 { -1.0 } else { 0.0 };
        });
    }
    body
}

/// The regressor's items for the struct `ty` (see the module docs).
pub fn regressor_tokens(model: &Model, sr: &SymbolicRegressor, opts: &EmitOptions) -> TokenStream {
    let ty = format_ident!(
        "{}",
        opts.type_name
            .clone()
            .unwrap_or_else(|| crate::naming::type_name(&model.name))
    );
    let rt: syn::Path = syn::parse_str(&opts.runtime_path)
        .expect("runtime path is a Rust path (checked by pipeline::run)");
    let inputs = Inputs {
        params: model.parameters.iter().map(|p| p.name.clone()).collect(),
        runtime: quote!(#rt),
        dof: sr.dof,
    };
    let n = Literal::usize_unsuffixed(sr.dof);
    let p = sr.width();
    let p_lit = Literal::usize_unsuffixed(p);
    let b = sr.base.len();
    let b_lit = Literal::usize_unsuffixed(b);
    let vec_n = quote!(#rt::Vector<#n>);
    let names = sr.columns.iter().map(|c| c.name.as_str());
    let coulomb: Vec<(usize, usize)> = sr
        .columns
        .iter()
        .enumerate()
        .filter_map(|(j, c)| match c.kind {
            ColumnKind::Coulomb { coordinate } => Some((coordinate, j)),
            _ => None,
        })
        .collect();
    let full = fill(sr, &inputs, &sr.y, p, &coulomb);
    let base_coulomb: Vec<(usize, usize)> = coulomb
        .iter()
        .filter_map(|&(i, j)| {
            let k = sr.base.independent.iter().position(|&c| c == j)?;
            Some((i, k))
        })
        .collect();
    let base = fill(sr, &inputs, &sr.base_roots(), b, &base_coulomb);
    let (pbody, pvals) = FnEmitter::new(&sr.graph, &inputs).emit(&sr.parameters, &[]);
    let expressions = sr.base.expressions(&sr.columns);
    let base_cols = sr
        .base
        .independent
        .iter()
        .map(|&c| sr.columns[c].name.as_str());
    let maps = sr
        .base
        .independent
        .iter()
        .zip(&sr.base.combinations)
        .map(|(&i, comb)| {
            let i = Literal::usize_unsuffixed(i);
            let terms = comb.iter().map(|&(d, k)| {
                let d = Literal::usize_unsuffixed(d);
                let k = lit(k);
                quote!(+ #k * pi[#d])
            });
            quote!(pi[#i] #(#terms)*)
        });
    let doc_y = format!(
        "The joint-torque regressor `Y(q, q̇, q̈)`: `Y π = τ` ({} rows, {p} columns named by \
         `REGRESSOR_COLUMNS`; every entry of `y` is written).",
        sr.dof
    );
    let doc_base = format!(
        "`Y_base(q, q̇, q̈)`: the {b} independent columns of the regressor (`BASE_COLUMNS`), \
         with `Y_base β = Y π = τ` for `β = base_parameters(π)`."
    );
    let derived = if opts.define_struct {
        TokenStream::new()
    } else {
        quote!(#[automatically_derived])
    };
    let kernel = format_ident!("{ty}RegressorKernel");
    let kernel_base = format_ident!("{ty}RegressorBaseKernel");
    let kernel_items = [
        (&kernel, &p_lit, quote!(regressor_with)),
        (&kernel_base, &b_lit, quote!(regressor_base_with)),
    ]
    .map(|(k, width, with)| {
        quote! {
            /// Arguments of a dispatched regressor call (`elgen_runtime::isa`).
            struct #k<'a> {
                q: &'a #vec_n,
                qd: &'a #vec_n,
                qdd: &'a #vec_n,
                y: &'a mut [[f64; #width]; #n],
            }
            impl #rt::isa::Kernel for #k<'_> {
                type Output = ();
                #[inline(always)]
                fn run<A: #rt::isa::Arith>(self) {
                    #ty::#with::<A>(self.q, self.qd, self.qdd, self.y)
                }
            }
        }
    });
    quote! {
        #(#kernel_items)*

        #derived
        #[allow(clippy::all, clippy::pedantic, unused_parens)]
        impl #ty {
            /// Names of the regressor's columns, in order: ten per body (`<link>.m`,
            /// `.mcx`, `.mcy`, `.mcz`, `.Ixx`, `.Ixy`, `.Iyy`, `.Ixz`, `.Iyz`, `.Izz`,
            /// Pinocchio's order, inertia about the body frame's origin), then armature and
            /// friction columns.
            pub const REGRESSOR_COLUMNS: [&'static str; #p_lit] = [#(#names),*];
            /// The base parameters, each a combination of the columns' parameters.
            pub const BASE_PARAMETERS: [&'static str; #b_lit] = [#(#expressions),*];
            /// The columns of the regressor `regressor_base` keeps (one per base parameter).
            pub const BASE_COLUMNS: [&'static str; #b_lit] = [#(#base_cols),*];
            #[doc = #doc_y]
            pub fn regressor(q: &#vec_n, qd: &#vec_n, qdd: &#vec_n, y: &mut [[f64; #p_lit]; #n]) {
                #rt::isa::dispatch(#kernel { q, qd, qdd, y })
            }
            #[doc = #doc_base]
            pub fn regressor_base(q: &#vec_n, qd: &#vec_n, qdd: &#vec_n, y: &mut [[f64; #b_lit]; #n]) {
                #rt::isa::dispatch(#kernel_base { q, qd, qdd, y })
            }
            #[inline(always)]
            fn regressor_with<A: #rt::isa::Arith>(q: &#vec_n, qd: &#vec_n, qdd: &#vec_n, y: &mut [[f64; #p_lit]; #n]) {
                #full
            }
            #[inline(always)]
            fn regressor_base_with<A: #rt::isa::Arith>(q: &#vec_n, qd: &#vec_n, qdd: &#vec_n, y: &mut [[f64; #b_lit]; #n]) {
                #base
            }
            /// The base parameters `β` (`BASE_PARAMETERS`) of a full parameter vector `π`.
            pub fn base_parameters(pi: &[f64; #p_lit]) -> [f64; #b_lit] {
                let _ = pi;
                [#(#maps),*]
            }
        }

        #derived
        #[allow(clippy::all, clippy::pedantic, unused_parens)]
        impl #rt::Regressor<#n, #p_lit> for #ty {
            fn regressor_columns(&self) -> &'static [&'static str] {
                &Self::REGRESSOR_COLUMNS
            }
            fn regressor(&self, q: &#vec_n, qd: &#vec_n, qdd: &#vec_n, y: &mut [[f64; #p_lit]; #n]) {
                Self::regressor(q, qd, qdd, y)
            }
            fn parameters(&self) -> [f64; #p_lit] {
                #pbody
                [#(#pvals),*]
            }
        }
    }
}
