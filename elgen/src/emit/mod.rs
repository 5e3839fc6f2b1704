//! Rust code emission: from the live expression graph of a [`SymbolicDynamics`] to a
//! module implementing `elgen_runtime::Dynamics` for a struct whose fields are the
//! model's runtime parameters.
//!
//! Each function is straight-line code: one `let` per live node in topological order
//! (so every shared subexpression is computed once), `sin`/`cos` of each coordinate once
//! (`elgen_runtime::math::sin_cos`, one argument reduction, when both are needed), constants as literals, symmetric entries of `M`
//! computed once. No allocation, no panics, no `unsafe`. The output is formatted with
//! prettyplease and is byte-identical for the same input.

pub mod barrier;
pub mod controller_crate;
mod dispatch;
mod function;
pub mod regressor;
pub mod tree;

use proc_macro2::TokenStream;
use quote::{format_ident, quote};

use crate::derive::symbolic::SymbolicDynamics;
use crate::model::Model;
use function::{lit, FnEmitter, Inputs};

/// How to emit a model.
#[derive(Debug, Clone, PartialEq)]
pub struct EmitOptions {
    /// The input named in the header (a relative path or a file name, never absolute).
    pub source: String,
    /// A hash of the input files, printed in the header.
    pub source_hash: u64,
    /// Name of the generated struct; `None` derives it from the model name
    /// (`two_link` → `TwoLink`).
    pub type_name: Option<String>,
    /// Path of the runtime crate in the generated code.
    pub runtime_path: String,
    /// Define the struct (true), or implement the traits for a struct the user wrote
    /// (false: the derive macro), whose `f64` fields are the parameters.
    pub define_struct: bool,
    /// Emit `impl Default` with the description's parameter values.
    pub define_default: bool,
    /// Emit SIMD batched functions (`elgen_runtime::DynamicsBatch` over four states in
    /// `F64x4` lanes) for straight-line models; otherwise (and in the rolled form) the
    /// trait's provided methods evaluate the states in turn.
    pub batch: bool,
    /// Likewise the `f32` batched functions (eight states in `F32x8` lanes, the trait's
    /// `*_batch_f32` methods).
    pub batch_f32: bool,
}

impl Default for EmitOptions {
    fn default() -> Self {
        EmitOptions {
            source: String::from("<memory>"),
            source_hash: 0,
            type_name: None,
            runtime_path: String::from("::elgen_runtime"),
            define_struct: true,
            define_default: true,
            batch: false,
            batch_f32: false,
        }
    }
}

/// Emits the roots of one function body: its statements and the roots' values.
type EmitBody<'a> = dyn Fn(&[crate::sym::Id], &[&str]) -> (TokenStream, Vec<TokenStream>) + 'a;

/// The body of forward dynamics: M and C q̇ + G emitted together by `emit`, then the
/// unrolled Cholesky solve of [`cholesky_solve_tokens`] (in `lanes` where given).
fn forward_dynamics_tokens(
    sd: &SymbolicDynamics,
    emit: &EmitBody<'_>,
    rt: &syn::Path,
    lanes: Option<&TokenStream>,
) -> TokenStream {
    let n = sd.dof;
    let mut roots = sd.mass_matrix.clone();
    roots.extend(&sd.nonlinear_effects);
    let (body, vals) = emit(&roots, &["q", "qd"]);
    let zero: Vec<bool> = sd
        .mass_matrix
        .iter()
        .map(|&id| sd.graph.as_const(id) == Some(0.0))
        .collect();
    let solve = cholesky_solve_tokens(n, &vals[..n * n], &zero, &vals[n * n..], rt, lanes);
    quote!({ #body #solve })
}

/// Straight-line `q̈ = M⁻¹ (τ − nle)`: an unrolled Cholesky factorization `M = L Lᵀ` that
/// skips the entries of `L` known to be zero (from exact zeros of `M`, e.g. decoupled
/// fingers), then the two triangular solves. `m` holds `M`'s entries row-major, `nle` the
/// values of `C q̇ + G`; `tau` is the function's argument. A pivot that is not positive
/// returns `DynamicsError::NotPositiveDefinite`, a non-finite result `NonFinite`.
/// With `lanes` (the lane type, `elgen_runtime::batch::F64x4` or `F32x8`) the values hold
/// the states of a batch: no early return, each lane's pivots are checked into a mask and
/// the lane type's `solutions` makes each lane's result.
fn cholesky_solve_tokens(
    n: usize,
    m: &[TokenStream],
    m_zero: &[bool],
    nle: &[TokenStream],
    rt: &syn::Path,
    lanes: Option<&TokenStream>,
) -> TokenStream {
    let l = |i: usize, j: usize| format_ident!("l{}_{}", i, j);
    let inv = |j: usize| format_ident!("inv{}", j);
    let mut nonzero = vec![vec![false; n]; n];
    let mut out = TokenStream::new();
    for j in 0..n {
        // diagonal
        let mjj = &m[j * n + j];
        let mut d = quote!(#mjj);
        for k in 0..j {
            if nonzero[j][k] {
                let ljk = l(j, k);
                d = quote!(#d - #ljk * #ljk);
            }
        }
        let (ljj, ij) = (l(j, j), inv(j));
        // the pivot's check: into the lanes' mask, or an early return
        let (check, one) = match lanes {
            Some(lanes) => (
                quote!(let positive = positive & #ljj.positive();),
                quote!(#lanes::splat(1.0)),
            ),
            None => (
                quote! {
                    if !(#ljj > 0.0) {
                        return ::core::result::Result::Err(#rt::DynamicsError::NotPositiveDefinite {
                            q: q.iter().copied().collect(),
                        });
                    }
                },
                quote!(1.0),
            ),
        };
        out.extend(quote! {
            let #ljj = #d;
            #check
            let #ljj = #ljj.sqrt();
            let #ij = #one / #ljj;
        });
        nonzero[j][j] = true;
        for i in j + 1..n {
            let products: Vec<usize> = (0..j).filter(|&k| nonzero[i][k] && nonzero[j][k]).collect();
            if m_zero[i * n + j] && products.is_empty() {
                continue;
            }
            let mij = &m[i * n + j];
            let mut e = quote!(#mij);
            for k in products {
                let (lik, ljk) = (l(i, k), l(j, k));
                e = quote!(#e - #lik * #ljk);
            }
            let lij = l(i, j);
            out.extend(quote!(let #lij = (#e) * #ij;));
            nonzero[i][j] = true;
        }
    }
    // L y = τ − nle
    let y = |i: usize| format_ident!("y{}", i);
    for i in 0..n {
        let b = &nle[i];
        let mut e = match lanes {
            Some(lanes) => quote!(#lanes::gather(tau, #i) - #b),
            None => quote!(tau[#i] - #b),
        };
        for k in 0..i {
            if nonzero[i][k] {
                let (lik, yk) = (l(i, k), y(k));
                e = quote!(#e - #lik * #yk);
            }
        }
        let (yi, ii) = (y(i), inv(i));
        out.extend(quote!(let #yi = (#e) * #ii;));
    }
    // Lᵀ x = y
    let x = |i: usize| format_ident!("a{}", i);
    for i in (0..n).rev() {
        let yi = y(i);
        let mut e = quote!(#yi);
        for k in i + 1..n {
            if nonzero[k][i] {
                let (lki, xk) = (l(k, i), x(k));
                e = quote!(#e - #lki * #xk);
            }
        }
        let (xi, ii) = (x(i), inv(i));
        out.extend(quote!(let #xi = (#e) * #ii;));
    }
    let xs = (0..n).map(x);
    let xs2 = (0..n).map(x);
    if let Some(lanes) = lanes {
        return quote! {
            let positive: u8 = #lanes::ALL;
            #out
            #lanes::solutions(positive, [#(#xs),*], q)
        };
    }
    quote! {
        #out
        if !(true #( && #xs.is_finite() )*) {
            return ::core::result::Result::Err(#rt::DynamicsError::NonFinite { what: "forward dynamics q̈" });
        }
        ::core::result::Result::Ok(#rt::nalgebra::SVector::<f64, #n>::from([#(#xs2),*]))
    }
}

/// Most coordinates for which `forward_dynamics` is straight-line code: the unrolled
/// Cholesky factorization (`cholesky_solve_tokens`) over `M` and `C q̇ + G` computed in
/// the same body, and `terms` one body for `M`, `C q̇` and `G`. Above it the unrolled
/// factorization, O(n³) statements, dominates the generated file (34 MB for a dense
/// 200-coordinate `M`) and its compile time, so `forward_dynamics` calls `mass_matrix`
/// and `nonlinear_effects` and factorizes with the loops of
/// `elgen_runtime::math::cholesky_solve`, and `terms` calls `mass_matrix`,
/// `coriolis_times_qd` and `gravity` (their shared subexpressions, a small part of an
/// O(n²) `M` at that size, are then computed twice). The choice is stated in the
/// generated struct's documentation. Measured in docs/performance.md ("Derivation
/// scaling").
pub const UNROLL_MAX_DOF: usize = 16;

/// Default of [`statement_limit`]: 3 million statements. Emission holds about 3 KB a
/// statement at its peak (tokens, syntax tree, text; measured 1.3 GB for the 400 000
/// statements of a 50-joint chain, docs/performance.md), so this is about 9 GB, and a
/// file far beyond what rustc compiles in reasonable time.
pub const DEFAULT_STATEMENT_LIMIT: usize = 3_000_000;

/// The environment variable that sets [`statement_limit`].
pub const STATEMENT_LIMIT_VAR: &str = "ELGEN_MAX_STATEMENTS";

/// Most statements ([`statement_count`]) the generated dynamics may have:
/// `ELGEN_MAX_STATEMENTS` if set to a number, else [`DEFAULT_STATEMENT_LIMIT`]; the
/// pipeline refuses to emit more
/// ([`crate::model::error::ModelError::TooLarge`]).
pub fn statement_limit() -> usize {
    std::env::var(STATEMENT_LIMIT_VAR)
        .ok()
        .and_then(|v| v.trim().parse().ok())
        .unwrap_or(DEFAULT_STATEMENT_LIMIT)
}

/// The number of `let` statements of the generated dynamics, within a few per function:
/// the live nodes of every emitted function (each a `let`, leaves included) before
/// emission, in time linear in that number.
pub fn statement_count(sd: &SymbolicDynamics) -> usize {
    let n = sd.dof;
    let live = |roots: &[crate::sym::Id]| sd.graph.live(roots).len();
    let mut total = live(&sd.mass_matrix)
        + live(&sd.coriolis_matrix)
        + live(&sd.coriolis_times_qd)
        + live(&sd.gravity)
        + live(&sd.inverse_dynamics)
        + live(&sd.nonlinear_effects)
        + live(&[sd.kinetic_energy])
        + live(&[sd.potential_energy]);
    if n <= UNROLL_MAX_DOF {
        let mut terms = sd.mass_matrix.clone();
        terms.extend(&sd.coriolis_times_qd);
        terms.extend(&sd.gravity);
        let mut fdyn = sd.mass_matrix.clone();
        fdyn.extend(&sd.nonlinear_effects);
        // the unrolled factorization: n(n+1)/2 entries of L, 2n solves
        total += live(&terms) + live(&fdyn) + n * (n + 1) / 2 + 2 * n;
    }
    for (r, p) in &sd.frames {
        let mut roots = r.to_vec();
        roots.extend(p);
        total += live(&roots);
    }
    total
}

/// How `forward_dynamics` solves for `q̈` with `dof` coordinates (see [`UNROLL_MAX_DOF`]).
pub fn forward_dynamics_form(dof: usize) -> &'static str {
    if dof <= UNROLL_MAX_DOF {
        "an unrolled Cholesky factorization"
    } else {
        "`elgen_runtime::math::cholesky_solve` (loops; more coordinates than the 16 up to which the factorization is unrolled)"
    }
}

/// 64-bit FNV-1a of `bytes` (stable across platforms and releases; used in headers).
pub fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, &b| {
        (h ^ b as u64).wrapping_mul(0x0100_0000_01b3)
    })
}

/// The header line every generated file starts with.
pub fn header(opts: &EmitOptions) -> String {
    format!(
        "// @generated by elgen {} from {} (input hash {:016x}). Do not edit.\n",
        env!("CARGO_PKG_VERSION"),
        crate::text::comment_text(&opts.source),
        opts.source_hash
    )
}

/// A generated file: the header, then `tokens` formatted by prettyplease. Every
/// generated Rust file goes through here.
pub fn render_file(header: &str, tokens: &TokenStream) -> String {
    let file: syn::File = syn::parse2(tokens.clone())
        .expect("emitted tokens form a valid Rust file (names pass through crate::naming)");
    let mut out = header.to_string();
    out.push_str(&prettyplease::unparse(&file));
    out
}

/// [`render_file`] with the header of `opts`.
pub fn render(opts: &EmitOptions, tokens: &TokenStream) -> String {
    render_file(&header(opts), tokens)
}

/// Emit the dynamics module of `model` as formatted Rust source.
pub fn emit_dynamics(model: &Model, sd: &SymbolicDynamics, opts: &EmitOptions) -> String {
    render(opts, &dynamics_tokens(model, sd, opts))
}

/// The tokens of the dynamics module (unformatted).
pub fn dynamics_tokens(model: &Model, sd: &SymbolicDynamics, opts: &EmitOptions) -> TokenStream {
    dynamics_tokens_with(model, sd, opts, &mut |_| {})
}

/// [`dynamics_tokens`], calling `stage` with the name of each function as its emission
/// starts (progress display and the derivation benchmark).
pub fn dynamics_tokens_with(
    model: &Model,
    sd: &SymbolicDynamics,
    opts: &EmitOptions,
    stage: &mut dyn FnMut(&str),
) -> TokenStream {
    let n = sd.dof;
    let n_lit = proc_macro2::Literal::usize_unsuffixed(n);
    let ty = format_ident!(
        "{}",
        opts.type_name
            .clone()
            .unwrap_or_else(|| crate::naming::type_name(&model.name))
    );
    let rt: syn::Path = syn::parse_str(&opts.runtime_path)
        .expect("runtime path is a Rust path (checked by pipeline::run)");
    let na = quote!(#rt::nalgebra);
    let inputs = Inputs {
        params: model.parameters.iter().map(|p| p.name.clone()).collect(),
        runtime: quote!(#rt),
        dof: sd.dof,
    };
    // every body is generic over the arithmetic `A` of `elgen_runtime::isa` (dispatch.rs)
    let emit = |roots: &[crate::sym::Id], args: &[&str]| {
        FnEmitter::new(&sd.graph, &inputs)
            .with_arith(quote!(A))
            .emit(roots, args)
    };

    let unrolled = n <= UNROLL_MAX_DOF;
    let extra = (!unrolled).then(|| {
        format!(
            "`forward_dynamics` solves with {}; `terms` calls `mass_matrix`, \
             `coriolis_times_qd` and `gravity`.",
            forward_dynamics_form(n)
        )
    });
    let (items, derived) = struct_items(model, opts, &ty, extra);

    let matrix = |roots: &[crate::sym::Id], args: &[&str]| -> TokenStream {
        let (body, vals) = emit(roots, args);
        // column-major: an array of columns
        let cols = (0..n).map(|j| {
            let col = (0..n).map(|i| &vals[i * n + j]);
            quote!([#(#col),*])
        });
        quote!({ #body #na::SMatrix::<f64, #n_lit, #n_lit>::from([#(#cols),*]) })
    };
    let vector = |roots: &[crate::sym::Id], args: &[&str]| -> TokenStream {
        let (body, vals) = emit(roots, args);
        quote!({ #body #na::SVector::<f64, #n_lit>::from([#(#vals),*]) })
    };
    let scalar = |root: crate::sym::Id, args: &[&str]| -> TokenStream {
        let (body, vals) = emit(&[root], args);
        let v = &vals[0];
        quote!({ #body #v })
    };

    stage("emit mass_matrix");
    let m = matrix(&sd.mass_matrix, &["q"]);
    stage("emit coriolis_matrix");
    let c = matrix(&sd.coriolis_matrix, &["q", "qd"]);
    stage("emit coriolis_times_qd, gravity, inverse_dynamics, nonlinear_effects");
    let cqd = vector(&sd.coriolis_times_qd, &["q", "qd"]);
    let g = vector(&sd.gravity, &["q"]);
    let tau = vector(&sd.inverse_dynamics, &["q", "qd", "qdd"]);
    let nle = vector(&sd.nonlinear_effects, &["q", "qd"]);
    stage("emit energies");
    let ke = scalar(sd.kinetic_energy, &["q", "qd"]);
    let pe = scalar(sd.potential_energy, &["q"]);
    stage("emit terms");
    let terms = if !unrolled {
        quote!({
            #rt::Terms {
                mass_matrix: self.mass_matrix(q),
                coriolis_times_qd: self.coriolis_times_qd(q, qd),
                gravity: self.gravity(q),
            }
        })
    } else {
        let mut roots = sd.mass_matrix.clone();
        roots.extend(&sd.coriolis_times_qd);
        roots.extend(&sd.gravity);
        let (body, vals) = emit(&roots, &["q", "qd"]);
        let cols = (0..n).map(|j| {
            let col = (0..n).map(|i| &vals[i * n + j]);
            quote!([#(#col),*])
        });
        let cq = &vals[n * n..n * n + n];
        let gv = &vals[n * n + n..];
        quote!({
            #body
            #rt::Terms {
                mass_matrix: #na::SMatrix::<f64, #n_lit, #n_lit>::from([#(#cols),*]),
                coriolis_times_qd: #na::SVector::<f64, #n_lit>::from([#(#cq),*]),
                gravity: #na::SVector::<f64, #n_lit>::from([#(#gv),*]),
            }
        })
    };
    stage("emit forward_dynamics");
    let fdyn = if !unrolled {
        quote!({
            let mut m = self.mass_matrix(q);
            let b = tau - self.nonlinear_effects(q, qd);
            match #rt::math::cholesky_solve(&mut m, b) {
                ::core::option::Option::Some(a) if a.iter().all(|x| x.is_finite()) => {
                    ::core::result::Result::Ok(a)
                }
                ::core::option::Option::Some(_) => ::core::result::Result::Err(
                    #rt::DynamicsError::NonFinite { what: "forward dynamics q̈" },
                ),
                ::core::option::Option::None => ::core::result::Result::Err(
                    #rt::DynamicsError::NotPositiveDefinite { q: q.iter().copied().collect() },
                ),
            }
        })
    } else {
        forward_dynamics_tokens(sd, &emit, &rt, None)
    };
    stage("emit frame_pose");
    let frame_arms: Vec<TokenStream> = sd
        .frames
        .iter()
        .enumerate()
        .map(|(k, (r, p))| {
            let mut roots: Vec<crate::sym::Id> = r.to_vec();
            roots.extend(p);
            let (body, vals) = emit(&roots, &[]);
            let rv = &vals[..9];
            let (px, py, pz) = (&vals[9], &vals[10], &vals[11]);
            let k = proc_macro2::Literal::usize_unsuffixed(k);
            quote!(#k => {
                #body
                let rotation = #na::Rotation3::from_matrix_unchecked(#na::Matrix3::new(#(#rv),*));
                ::core::option::Option::Some(#na::Isometry3::from_parts(
                    #na::Translation3::new(#px, #py, #pz),
                    #na::UnitQuaternion::from_rotation_matrix(&rotation),
                ))
            })
        })
        .collect();

    // the cost of each method, for dispatch::DISPATCH_MIN_COST
    let count = |roots: &[crate::sym::Id]| dispatch::cost(&sd.graph, roots);
    let ops = |name: &str| -> usize {
        let joined = |parts: &[&[crate::sym::Id]]| count(&parts.concat());
        match name {
            "mass_matrix" => count(&sd.mass_matrix),
            "coriolis_matrix" => count(&sd.coriolis_matrix),
            "coriolis_times_qd" => count(&sd.coriolis_times_qd),
            "gravity" => count(&sd.gravity),
            "inverse_dynamics" => count(&sd.inverse_dynamics),
            "nonlinear_effects" => count(&sd.nonlinear_effects),
            "terms" => joined(&[&sd.mass_matrix, &sd.coriolis_times_qd, &sd.gravity]),
            // and the factorization's n³/6
            "forward_dynamics" => joined(&[&sd.mass_matrix, &sd.nonlinear_effects]) + n * n * n / 6,
            "kinetic_energy" => count(&[sd.kinetic_energy]),
            "potential_energy" => count(&[sd.potential_energy]),
            _ => sd
                .frames
                .iter()
                .map(|(r, p)| joined(&[&r[..], &p[..]]))
                .max()
                .unwrap_or(0),
        }
    };
    let (bodies, mut kernels, mut methods) = dispatch::dispatched(
        &quote!(#rt),
        &ty,
        &n_lit,
        DynamicsBodies {
            m,
            c,
            cqd,
            g,
            tau,
            nle,
            terms,
            fdyn,
            ke,
            pe,
            frame_pose: quote!({
                match frame {
                    #(#frame_arms)*
                    _ => {
                        let _ = q;
                        ::core::option::Option::None
                    }
                }
            }),
        },
        &ops,
    );
    let allow = quote!(#[allow(clippy::all, clippy::pedantic, unused_parens)]);
    let dynamics_impl = dynamics_impl(&quote!(#rt), &ty, &n_lit, allow.clone(), bodies);
    let kinds: Vec<&LaneKind> = LANE_KINDS
        .iter()
        .zip([opts.batch, opts.batch_f32])
        .filter_map(|(k, on)| on.then_some(k))
        .collect();
    let batch_impl = if unrolled && !kinds.is_empty() {
        stage("emit batched functions");
        let mut implementation = TokenStream::new();
        for kind in kinds {
            let b = batch_methods(sd, &inputs, &rt, &ty, &n_lit, &ops, kind);
            kernels.extend(b.kernels);
            methods.extend(b.methods);
            implementation.extend(b.implementation);
        }
        let (simd, simd_f32) = (opts.batch, opts.batch_f32);
        quote! {
            impl #rt::DynamicsBatch<#n_lit> for #ty {
                const SIMD: bool = #simd;
                const SIMD_F32: bool = #simd_f32;
                #implementation
            }
        }
    } else {
        quote!(impl #rt::DynamicsBatch<#n_lit> for #ty {})
    };
    quote! {
        #items

        #kernels

        #derived
        #allow
        impl #ty {
            #methods
        }

        #derived
        #dynamics_impl

        #derived
        #allow
        #batch_impl
    }
}

/// The SIMD implementation of `DynamicsBatch` of a straight-line model: its kernels,
/// inherent `<name>_with` methods and the trait impl's methods.
struct BatchMethods {
    kernels: TokenStream,
    methods: TokenStream,
    implementation: TokenStream,
}

/// The lanes of one set of batched methods.
struct LaneKind {
    /// The lane type under the runtime's `batch` module.
    ty: &'static str,
    /// Its table of constants (`FnEmitter::with_lanes`).
    table: &'static str,
    /// The states per call, a constant of the runtime's `batch` module.
    count: &'static str,
    /// The methods' suffix after `_batch`.
    suffix: &'static str,
}

/// Four states in `f64` and eight in `f32`.
const LANE_KINDS: [LaneKind; 2] = [
    LaneKind {
        ty: "F64x4",
        table: "Splats",
        count: "LANES",
        suffix: "",
    },
    LaneKind {
        ty: "F32x8",
        table: "Splats32",
        count: "LANES_F32",
        suffix: "_f32",
    },
];

/// `M`, `τ`, `C q̇ + G` and forward dynamics at the states of a batch in the lanes of
/// `kind` ([`FnEmitter::with_lanes`]), each dispatched exactly when its single-state
/// method is (the same [`dispatch::cost`]): in `F64x4` lanes lane `k` runs the
/// single-state call's arithmetic and rounds as it does; in `F32x8` lanes the same
/// operations in `f32`.
fn batch_methods(
    sd: &SymbolicDynamics,
    inputs: &Inputs,
    rt: &syn::Path,
    ty: &proc_macro2::Ident,
    n_lit: &proc_macro2::Literal,
    ops: &dyn Fn(&str) -> usize,
    kind: &LaneKind,
) -> BatchMethods {
    let n = sd.dof;
    // each body names the lane type `L` (a local alias) to keep the emitted code short
    let lanes = quote!(L);
    let lane_ty = format_ident!("{}", kind.ty);
    let count = format_ident!("{}", kind.count);
    let emitter = || {
        FnEmitter::new(&sd.graph, inputs)
            .with_arith(quote!(A))
            .with_lanes(lanes.clone(), kind.table)
    };
    let emit = |roots: &[crate::sym::Id], args: &[&str]| {
        let (body, vals) = emitter().emit(roots, args);
        (quote!(type L = #rt::batch::#lane_ty; #body), vals)
    };
    let vec_n = quote!(#rt::Vector<#n_lit>);
    let mat_n = quote!(#rt::Matrix<#n_lit>);
    let states = quote!([#vec_n; #rt::batch::#count]);
    let arg = |name: &str| dispatch::Param::by_ref(name, states.clone());
    // the outputs of `M`, `τ`, `C q̇ + G`: each group of four entries written into the
    // result (`put4` of the lane type) as soon as its last entry is computed
    let into = |roots: &[crate::sym::Id], args: &[&str], out: &TokenStream| {
        let groups: Vec<Vec<usize>> = (0..roots.len())
            .collect::<Vec<_>>()
            .chunks(4)
            .map(<[usize]>::to_vec)
            .collect();
        let put = |g: usize, vals: &[TokenStream]| {
            let at = |j: usize| proc_macro2::Literal::usize_unsuffixed(4 * g + j);
            if vals.len() == 4 {
                let e = at(0);
                return quote!(L::put4(&mut out, #e, [#(#vals),*]););
            }
            let mut st = TokenStream::new();
            for (j, v) in vals.iter().enumerate() {
                let e = at(j);
                st.extend(quote!(L::put1(&mut out, #e, #v);));
            }
            st
        };
        let body = emitter().emit_groups(roots, args, &groups, &put);
        quote!({
            type L = #rt::batch::#lane_ty;
            let mut out = [<#out>::zeros(); L::LANES];
            #body
            out
        })
    };
    // column-major, as nalgebra stores it: entry (i, j) at j n + i
    let m_roots: Vec<crate::sym::Id> = (0..n * n)
        .map(|e| sd.mass_matrix[(e % n) * n + e / n])
        .collect();
    let m = into(&m_roots, &["q"], &mat_n);
    let vectors = |roots: &[crate::sym::Id], args: &[&str]| into(roots, args, &vec_n);
    let tau = vectors(&sd.inverse_dynamics, &["q", "qd", "qdd"]);
    let nle = vectors(&sd.nonlinear_effects, &["q", "qd"]);
    let fdyn = forward_dynamics_tokens(sd, &emit, rt, Some(&lanes));
    let rtt = quote!(#rt);
    let mut kernels = TokenStream::new();
    let mut methods = TokenStream::new();
    let name = |base: &str| format!("{base}_batch{}", kind.suffix);
    let mut wrap = |base: &str, params: &[dispatch::Param], ret: TokenStream, body| {
        let m = dispatch::method(&rtt, ty, &name(base), params, &ret, body, ops(base));
        kernels.extend(m.kernel);
        methods.extend(m.method);
        m.call
    };
    let matrices = quote!([#mat_n; #rt::batch::#count]);
    let m = wrap("mass_matrix", &[arg("q")], matrices.clone(), m);
    let tau = wrap(
        "inverse_dynamics",
        &[arg("q"), arg("qd"), arg("qdd")],
        states.clone(),
        tau,
    );
    let nle = wrap(
        "nonlinear_effects",
        &[arg("q"), arg("qd")],
        states.clone(),
        nle,
    );
    let results = quote!(
        [::core::result::Result<#vec_n, #rt::DynamicsError>; #rt::batch::#count]
    );
    let fdyn = wrap(
        "forward_dynamics",
        &[arg("q"), arg("qd"), arg("tau")],
        results.clone(),
        fdyn,
    );
    let [m_name, tau_name, nle_name, fdyn_name] = [
        "mass_matrix",
        "inverse_dynamics",
        "nonlinear_effects",
        "forward_dynamics",
    ]
    .map(|b| format_ident!("{}", name(b)));
    let implementation = quote! {
        fn #m_name(&self, q: &#states) -> #matrices #m
        fn #tau_name(&self, q: &#states, qd: &#states, qdd: &#states) -> #states #tau
        fn #nle_name(&self, q: &#states, qd: &#states) -> #states #nle
        fn #fdyn_name(&self, q: &#states, qd: &#states, tau: &#states) -> #results #fdyn
    };
    BatchMethods {
        kernels,
        methods,
        implementation,
    }
}

/// The method bodies of a generated `impl Dynamics<N>`, each a block.
pub(crate) struct DynamicsBodies {
    pub m: TokenStream,
    pub c: TokenStream,
    pub cqd: TokenStream,
    pub g: TokenStream,
    pub tau: TokenStream,
    pub nle: TokenStream,
    pub terms: TokenStream,
    pub fdyn: TokenStream,
    pub ke: TokenStream,
    pub pe: TokenStream,
    pub frame_pose: TokenStream,
}

/// `impl rt::Dynamics<n> for ty` with the given bodies, under `allow` (both forms emit
/// it: the straight-line code and the rolled form).
pub(crate) fn dynamics_impl(
    rt: &TokenStream,
    ty: &proc_macro2::Ident,
    n: &proc_macro2::Literal,
    allow: TokenStream,
    b: DynamicsBodies,
) -> TokenStream {
    let na = quote!(#rt::nalgebra);
    let vec_n = quote!(#rt::Vector<#n>);
    let mat_n = quote!(#rt::Matrix<#n>);
    let DynamicsBodies {
        m,
        c,
        cqd,
        g,
        tau,
        nle,
        terms,
        fdyn,
        ke,
        pe,
        frame_pose,
    } = b;
    quote! {
        #allow
        impl #rt::Dynamics<#n> for #ty {
            fn coordinate_names(&self) -> &'static [&'static str] {
                &Self::COORDINATES
            }
            fn mass_matrix(&self, q: &#vec_n) -> #mat_n #m
            fn coriolis_matrix(&self, q: &#vec_n, qd: &#vec_n) -> #mat_n #c
            fn coriolis_times_qd(&self, q: &#vec_n, qd: &#vec_n) -> #vec_n #cqd
            fn gravity(&self, q: &#vec_n) -> #vec_n #g
            fn inverse_dynamics(&self, q: &#vec_n, qd: &#vec_n, qdd: &#vec_n) -> #vec_n #tau
            fn nonlinear_effects(&self, q: &#vec_n, qd: &#vec_n) -> #vec_n #nle
            fn terms(&self, q: &#vec_n, qd: &#vec_n) -> #rt::Terms<#n> #terms
            fn forward_dynamics(
                &self,
                q: &#vec_n,
                qd: &#vec_n,
                tau: &#vec_n,
            ) -> ::core::result::Result<#vec_n, #rt::DynamicsError> #fdyn
            fn kinetic_energy(&self, q: &#vec_n, qd: &#vec_n) -> f64 #ke
            fn potential_energy(&self, q: &#vec_n) -> f64 #pe
            fn frame_names(&self) -> &'static [&'static str] {
                &Self::FRAMES
            }
            fn frame_pose(&self, frame: usize, q: &#vec_n) -> ::core::option::Option<#na::Isometry3<f64>> #frame_pose
        }
    }
}

/// The struct (when defined), its `Default` (when asked for) and the inherent items both
/// forms share (`scale_parameters`, `DOF`, `COORDINATES`, `FRAMES`, `PARAMETERS`), and
/// the attribute that marks impls on a user's struct. `extra` is a paragraph appended to
/// the struct's documentation.
fn struct_items(
    model: &Model,
    opts: &EmitOptions,
    ty: &proc_macro2::Ident,
    extra: Option<String>,
) -> (TokenStream, TokenStream) {
    let n = model.dof();
    let n_lit = proc_macro2::Literal::usize_unsuffixed(n);
    // struct and its defaults
    let fields = model.parameters.iter().map(|p| {
        let name = format_ident!("{}", p.name);
        let doc = format!("{} (default {})", crate::text::doc_text(&p.doc), p.default);
        quote!(#[doc = #doc] pub #name: f64,)
    });
    let defaults = model.parameters.iter().map(|p| {
        let name = format_ident!("{}", p.name);
        let v = lit(p.default);
        quote!(#name: #v,)
    });
    let mut doc = format!(
        "The {} model: {} generalized coordinates, generated by elgen from {}.\n\n\
         Fields are the runtime parameters; `Default` gives the description's values.",
        crate::text::doc_code(&model.name),
        n,
        crate::text::doc_code(&opts.source)
    );
    if let Some(extra) = extra {
        doc.push_str("\n\n");
        doc.push_str(&extra);
    }
    let coord_names = model.coordinates.iter().map(|c| c.name.as_str());
    let frame_names: Vec<&str> = model.frames.iter().map(|f| f.name.as_str()).collect();
    let n_frames = proc_macro2::Literal::usize_unsuffixed(frame_names.len());
    let param_names = model.parameters.iter().map(|p| p.name.as_str());
    let n_params = proc_macro2::Literal::usize_unsuffixed(model.parameters.len());
    let scale = model.parameters.iter().map(|p| {
        let name = format_ident!("{}", p.name);
        quote!(self.#name *= k;)
    });

    let definition = if opts.define_struct {
        quote! {
            #[doc = #doc]
            #[derive(Debug, Clone, Copy, PartialEq)]
            #[allow(non_snake_case)] // parameter names as the description writes them (J1, L)
            pub struct #ty {
                #(#fields)*
            }
        }
    } else {
        let _ = (fields.count(), doc);
        TokenStream::new()
    };
    // impls on the user's struct (the derive macro) are marked as derived, so lints and
    // coverage treat them as the macro's
    let derived = if opts.define_struct {
        TokenStream::new()
    } else {
        quote!(#[automatically_derived])
    };
    let default_impl = if opts.define_default {
        quote! {
            #derived
            #[allow(clippy::derivable_impls)]
            impl ::core::default::Default for #ty {
                fn default() -> Self {
                    #ty { #(#defaults)* }
                }
            }
        }
    } else {
        let _ = defaults.count();
        TokenStream::new()
    };
    let items = quote! {
        #definition

        #default_impl

        impl #ty {
            /// Multiply every runtime parameter by `k` (e.g. a nominal model with
            /// underestimated masses: `k = 0.8`).
            pub fn scale_parameters(&mut self, k: f64) {
                let _ = k;
                #(#scale)*
            }
            /// Number of generalized coordinates.
            pub const DOF: usize = #n_lit;
            /// Names of the generalized coordinates, in order.
            pub const COORDINATES: [&'static str; #n_lit] = [#(#coord_names),*];
            /// Names of the frames `frame_pose` computes, in order.
            pub const FRAMES: [&'static str; #n_frames] = [#(#frame_names),*];
            /// Names of the runtime parameters (the struct's fields), in order.
            pub const PARAMETERS: [&'static str; #n_params] = [#(#param_names),*];
        }
    };
    (items, derived)
}

/// The dynamics module of a kinematic tree in the rolled form ([`tree`]): the same
/// struct, `Default` and inherent items as [`dynamics_tokens`], the model's tables and a
/// `Dynamics<N>` implementation over `elgen_runtime::tree`. Needs no derivation.
pub fn rolled_dynamics_tokens(model: &Model, opts: &EmitOptions) -> TokenStream {
    let ty = format_ident!(
        "{}",
        opts.type_name
            .clone()
            .unwrap_or_else(|| crate::naming::type_name(&model.name))
    );
    let rt: syn::Path = syn::parse_str(&opts.runtime_path)
        .expect("runtime path is a Rust path (checked by pipeline::run)");
    let extra = format!(
        "Computed by the recursive algorithms of `elgen_runtime::tree` over the model's \
         constant tables ({} bodies): elgen's rolled form, chosen for kinematic trees with \
         at least {} coordinates or when asked for (`--form`, `Config::form`).",
        model.bodies().len(),
        tree::ROLLED_MIN_DOF
    );
    let (items, derived) = struct_items(model, opts, &ty, Some(extra));
    let rolled = tree::rolled_tokens(model, &ty, &quote!(#rt), &derived);
    quote! {
        #items

        #rolled
    }
}
