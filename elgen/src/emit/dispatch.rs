//! Straight-line methods (the `Dynamics` methods, the barriers' terms) run through
//! `elgen_runtime::isa::dispatch`: each body becomes an `#[inline(always)]` inherent
//! method generic over the arithmetic (`<name>_with::<A: Arith>`), a kernel struct holds
//! its arguments, and the trait method dispatches the kernel — compiled for AVX2 and FMA where the CPU has both, portable
//! otherwise (docs/performance.md, "Run-time dispatch").

use proc_macro2::{Ident, Literal, TokenStream};
use quote::{format_ident, quote};

use super::DynamicsBodies;

/// Smallest [`cost`] for which a method is dispatched; cheaper ones call their portable
/// variant directly. A dispatched call costs a few nanoseconds (an atomic load, a call
/// that cannot be inlined, the result through memory), while the AVX2 + FMA code saves
/// about 0.04 ns per operation (Panda9 `mass_matrix`, 614 operations, 146 → 120 ns) and
/// more on a group of three or four angles' sines and cosines (see [`cost`]). Measured on
/// the two-link arm with every function dispatched (Zen 4, `bench/dispatch_ab.sh`'s
/// loop, docs/performance.md): from cost 55 faster than portable (`G` 13.0 → 11.7 ns,
/// τ (75) 18.5 → 16.5, `terms` (78) 16.3 → 14.7, forward dynamics (78) 25.4 → 23.3),
/// below it slower (`M` and `C` (20) 8.2 → 9.8 and 9.0 → 10.3 ns, `C q̇` (35)
/// 12.0 → 12.7).
pub const DISPATCH_MIN_COST: usize = 50;

/// What a sine or cosine counts for in [`cost`], in operations.
const TRIG_COST: usize = 10;

/// The cost of a function for the dispatch decision: its operations (`add + mul + div`)
/// and [`TRIG_COST`] per sine or cosine; at least [`DISPATCH_MIN_COST`] where it takes
/// the sines and cosines of three or more joint angles. Those are a group of four lanes,
/// which the fused variant computes in one AVX2 register and the portable one in two
/// SSE2 registers without fused multiply-adds: the UR5's `G` (32 operations, 3 angles,
/// cost 92) 22.9 ns portable, 13.3 ns dispatched (`bench/dispatch_ab.sh`'s loop); a pair
/// of angles fits one SSE2 register.
pub(crate) fn cost(graph: &crate::sym::Graph, roots: &[crate::sym::Id]) -> usize {
    let c = graph.op_count(roots);
    let cost = c.total() + TRIG_COST * c.trig;
    if graph.live_angles(roots) >= 3 {
        cost.max(DISPATCH_MIN_COST)
    } else {
        cost
    }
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

/// One dispatched method of `owner`: the body of the method itself (a call of
/// `isa::dispatch`), the kernel struct with its `Kernel` impl, and the inherent
/// `#[inline(always)]` method `with::<A>` holding `body`.
pub(crate) struct Method {
    /// The method's body: `{ isa::dispatch(Kernel { this: self, … }) }`.
    pub call: TokenStream,
    /// The kernel struct and its `Kernel` impl (module-level items).
    pub kernel: TokenStream,
    /// `fn with<A: Arith>(&self, …) -> ret body`, for an `impl owner` block.
    pub method: TokenStream,
}

/// An argument after `&self`: its name, its type in the method (references with elided
/// lifetimes) and as a field of the kernel struct (references with `'a`).
pub(crate) struct Param {
    pub name: Ident,
    pub ty: TokenStream,
    pub field: TokenStream,
}

impl Param {
    /// `name: &T` (field `&'a T`).
    pub fn by_ref(name: &str, ty: TokenStream) -> Self {
        Param {
            name: format_ident!("{name}"),
            ty: quote!(&#ty),
            field: quote!(&'a #ty),
        }
    }

    /// `name: &mut T` (field `&'a mut T`).
    pub fn by_mut(name: &str, ty: TokenStream) -> Self {
        Param {
            name: format_ident!("{name}"),
            ty: quote!(&mut #ty),
            field: quote!(&'a mut #ty),
        }
    }

    /// `name: T` for a `Copy` type.
    pub fn by_value(name: &str, ty: TokenStream) -> Self {
        Param {
            name: format_ident!("{name}"),
            ty: ty.clone(),
            field: ty,
        }
    }
}

/// The method `name` of `owner` with `params`, returning `ret`, computing `body` (which
/// calls `A::fma`) at [`cost`] `ops`: dispatched ([`Method`]; the kernel struct is
/// `<owner><Name>Kernel`) from [`DISPATCH_MIN_COST`], below it a direct call of the
/// portable variant (no kernel).
pub(crate) fn method(
    rt: &TokenStream,
    owner: &Ident,
    name: &str,
    params: &[Param],
    ret: &TokenStream,
    body: TokenStream,
    ops: usize,
) -> Method {
    let with = format_ident!("{name}_with");
    let kernel = format_ident!("{owner}{}Kernel", camel(name));
    let names: Vec<&Ident> = params.iter().map(|p| &p.name).collect();
    let fn_args = params.iter().map(|p| {
        let (x, t) = (&p.name, &p.ty);
        quote!(#x: #t)
    });
    let fields = params.iter().map(|p| {
        let (x, t) = (&p.name, &p.field);
        quote!(#x: #t)
    });
    let doc = format!("Arguments of a dispatched `{name}` call (`elgen_runtime::isa`).");
    // `-> ()` spelled out is clippy's `unused_unit`
    let arrow = if ret.to_string() == "()" {
        TokenStream::new()
    } else {
        quote!(-> #ret)
    };
    let method = quote! {
        #[inline(always)]
        fn #with<A: #rt::isa::Arith>(&self, #(#fn_args),*) #arrow #body
    };
    if ops < DISPATCH_MIN_COST {
        return Method {
            call: quote!({ self.#with::<#rt::isa::Portable>(#(#names),*) }),
            kernel: TokenStream::new(),
            method,
        };
    }
    Method {
        call: quote!({ #rt::isa::dispatch(#kernel { this: self, #(#names),* }) }),
        kernel: quote! {
            #[doc = #doc]
            struct #kernel<'a> {
                this: &'a #owner,
                #(#fields,)*
            }
            impl #rt::isa::Kernel for #kernel<'_> {
                type Output = #ret;
                #[inline(always)]
                fn run<A: #rt::isa::Arith>(self) #arrow {
                    self.this.#with::<A>(#(self.#names),*)
                }
            }
        },
        method,
    }
}

/// The dispatched bodies of `b` for the model type `ty` with `n` coordinates, and the
/// items they need: the kernel structs with their `Kernel` impls, and the inherent
/// `<name>_with` methods (to be put in an `impl ty` block). `ops` gives each method's
/// [`cost`] by name ([`method`]).
pub(crate) fn dispatched(
    rt: &TokenStream,
    ty: &Ident,
    n: &Literal,
    b: DynamicsBodies,
    ops: &dyn Fn(&str) -> usize,
) -> (DynamicsBodies, TokenStream, TokenStream) {
    let na = quote!(#rt::nalgebra);
    let vec_n = quote!(#rt::Vector<#n>);
    let mat_n = quote!(#rt::Matrix<#n>);
    let mut kernels = TokenStream::new();
    let mut methods = TokenStream::new();
    let v = |name: &str| Param::by_ref(name, vec_n.clone());
    let mut wrap = |name: &str, params: &[Param], ret: TokenStream, body: TokenStream| {
        let m = method(rt, ty, name, params, &ret, body, ops(name));
        kernels.extend(m.kernel);
        methods.extend(m.method);
        m.call
    };
    let bodies = DynamicsBodies {
        m: wrap("mass_matrix", &[v("q")], mat_n.clone(), b.m),
        c: wrap("coriolis_matrix", &[v("q"), v("qd")], mat_n, b.c),
        cqd: wrap(
            "coriolis_times_qd",
            &[v("q"), v("qd")],
            vec_n.clone(),
            b.cqd,
        ),
        g: wrap("gravity", &[v("q")], vec_n.clone(), b.g),
        tau: wrap(
            "inverse_dynamics",
            &[v("q"), v("qd"), v("qdd")],
            vec_n.clone(),
            b.tau,
        ),
        nle: wrap(
            "nonlinear_effects",
            &[v("q"), v("qd")],
            vec_n.clone(),
            b.nle,
        ),
        terms: wrap("terms", &[v("q"), v("qd")], quote!(#rt::Terms<#n>), b.terms),
        fdyn: wrap(
            "forward_dynamics",
            &[v("q"), v("qd"), v("tau")],
            quote!(::core::result::Result<#vec_n, #rt::DynamicsError>),
            b.fdyn,
        ),
        ke: wrap("kinetic_energy", &[v("q"), v("qd")], quote!(f64), b.ke),
        pe: wrap("potential_energy", &[v("q")], quote!(f64), b.pe),
        frame_pose: wrap(
            "frame_pose",
            &[Param::by_value("frame", quote!(usize)), v("q")],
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
