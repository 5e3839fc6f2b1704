//! The straight-line `Dynamics` methods run through `elgen_runtime::isa::dispatch`: each
//! body becomes an `#[inline(always)]` inherent method generic over the arithmetic
//! (`<name>_with::<A: Arith>`), a kernel struct holds its arguments, and the trait method
//! dispatches the kernel — compiled for AVX2 and FMA where the CPU has both, portable
//! otherwise (docs/performance.md, "Run-time dispatch").

use proc_macro2::{Ident, Literal, TokenStream};
use quote::{format_ident, quote};

use super::DynamicsBodies;

/// An argument of a method after `&self`.
#[derive(Clone, Copy)]
enum Arg {
    /// `&Vector<N>`.
    Vector(&'static str),
    /// `usize`.
    Index(&'static str),
}

/// `snake_case` → `CamelCase`.
fn camel(name: &str) -> String {
    name.split('_')
        .map(|w| {
            let mut c = w.chars();
            c.next()
                .map(|f| f.to_ascii_uppercase().to_string() + c.as_str())
                .unwrap_or_default()
        })
        .collect()
}

/// The dispatched bodies of `b` for the model type `ty` with `n` coordinates, and the
/// items they need: the kernel structs with their `Kernel` impls, and the inherent
/// `<name>_with` methods (to be put in an `impl ty` block).
pub(crate) fn dispatched(
    rt: &TokenStream,
    ty: &Ident,
    n: &Literal,
    b: DynamicsBodies,
) -> (DynamicsBodies, TokenStream, TokenStream) {
    let na = quote!(#rt::nalgebra);
    let vec_n = quote!(#rt::Vector<#n>);
    let mat_n = quote!(#rt::Matrix<#n>);
    let mut kernels = TokenStream::new();
    let mut methods = TokenStream::new();
    let mut wrap = |name: &str, args: &[Arg], ret: TokenStream, body: TokenStream| {
        let with = format_ident!("{name}_with");
        let kernel = format_ident!("{ty}{}Kernel", camel(name));
        let ident = |a: &Arg| match *a {
            Arg::Vector(s) | Arg::Index(s) => format_ident!("{s}"),
        };
        let names: Vec<Ident> = args.iter().map(ident).collect();
        let fn_args = args.iter().map(|a| {
            let x = ident(a);
            match a {
                Arg::Vector(_) => quote!(#x: &#vec_n),
                Arg::Index(_) => quote!(#x: usize),
            }
        });
        let fields = args.iter().map(|a| {
            let x = ident(a);
            match a {
                Arg::Vector(_) => quote!(#x: &'a #vec_n),
                Arg::Index(_) => quote!(#x: usize),
            }
        });
        let doc = format!("Arguments of a dispatched `{name}` call (`elgen_runtime::isa`).");
        kernels.extend(quote! {
            #[doc = #doc]
            struct #kernel<'a> {
                this: &'a #ty,
                #(#fields,)*
            }
            impl #rt::isa::Kernel for #kernel<'_> {
                type Output = #ret;
                #[inline(always)]
                fn run<A: #rt::isa::Arith>(self) -> #ret {
                    self.this.#with::<A>(#(self.#names),*)
                }
            }
        });
        methods.extend(quote! {
            #[inline(always)]
            fn #with<A: #rt::isa::Arith>(&self, #(#fn_args),*) -> #ret #body
        });
        quote!({ #rt::isa::dispatch(#kernel { this: self, #(#names),* }) })
    };
    let (q, qd, qdd, tau) = (
        Arg::Vector("q"),
        Arg::Vector("qd"),
        Arg::Vector("qdd"),
        Arg::Vector("tau"),
    );
    let bodies = DynamicsBodies {
        m: wrap("mass_matrix", &[q], mat_n.clone(), b.m),
        c: wrap("coriolis_matrix", &[q, qd], mat_n, b.c),
        cqd: wrap("coriolis_times_qd", &[q, qd], vec_n.clone(), b.cqd),
        g: wrap("gravity", &[q], vec_n.clone(), b.g),
        tau: wrap("inverse_dynamics", &[q, qd, qdd], vec_n.clone(), b.tau),
        nle: wrap("nonlinear_effects", &[q, qd], vec_n.clone(), b.nle),
        terms: wrap("terms", &[q, qd], quote!(#rt::Terms<#n>), b.terms),
        fdyn: wrap(
            "forward_dynamics",
            &[q, qd, tau],
            quote!(::core::result::Result<#vec_n, #rt::DynamicsError>),
            b.fdyn,
        ),
        ke: wrap("kinetic_energy", &[q, qd], quote!(f64), b.ke),
        pe: wrap("potential_energy", &[q], quote!(f64), b.pe),
        frame_pose: wrap(
            "frame_pose",
            &[Arg::Index("frame"), q],
            quote!(::core::option::Option<#na::Isometry3<f64>>),
            b.frame_pose,
        ),
    };
    (bodies, kernels, methods)
}

#[cfg(test)]
mod tests {
    #[test]
    fn camel_case() {
        assert_eq!(super::camel("coriolis_times_qd"), "CoriolisTimesQd");
        assert_eq!(super::camel("gravity"), "Gravity");
    }
}
