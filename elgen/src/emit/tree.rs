//! The table-driven ("rolled") form of a kinematic tree: the model's constant data as
//! `const` arrays and a `Dynamics<N>` implementation that calls the recursive algorithms
//! of `elgen_runtime::tree` over them (see [`Form`] for when it is chosen).
//!
//! The tables, as associated constants of the generated struct (private, prefixed
//! `ELGEN_`): per body its parent, joint type and axis, fixed placement (rotation and
//! translation) and coupling to the coordinates (coordinate, mimic multiplier and offset,
//! or locked value) — `ELGEN_BODIES`; the constant part of each body's inertia about its
//! origin — `ELGEN_INERTIA`; the inertial pieces with runtime parameters —
//! `ELGEN_PIECES` (empty without parameters); the armature per body — `ELGEN_ARMATURE`;
//! the frames `frame_pose` computes — `ELGEN_FRAMES`; and gravity. The generated code
//! is O(bodies + frames) in size, whatever the model's depth.

use proc_macro2::TokenStream;
use quote::quote;

/// A table entry: `f64` literal, negative values written `-x` (no parentheses).
fn lit(c: f64) -> TokenStream {
    if c.is_finite() && (c < 0.0 || (c == 0.0 && c.is_sign_negative())) {
        let l = proc_macro2::Literal::f64_suffixed(-c);
        quote!(-#l)
    } else {
        super::function::lit(c)
    }
}
use crate::derive::spatial::{RigidInertia, M3, V3};
use crate::model::{Drive, JointKind, Model, Value};

/// Which form of the generated dynamics to emit for a kinematic tree.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Form {
    /// The rolled form for kinematic trees with at least [`ROLLED_MIN_DOF`] coordinates,
    /// else straight-line code (the default).
    #[default]
    Auto,
    /// Straight-line code for every function (the form of the bundled robots).
    Unrolled,
    /// The tables and the runtime's recursive algorithms ([`crate::emit::tree`]); a
    /// system given by its Lagrangian has no tree and keeps the unrolled form.
    Rolled,
}

impl Form {
    /// Parse `auto`, `unrolled` or `rolled`.
    pub fn parse(s: &str) -> Option<Form> {
        match s {
            "auto" => Some(Form::Auto),
            "unrolled" => Some(Form::Unrolled),
            "rolled" => Some(Form::Rolled),
            _ => None,
        }
    }

    /// Whether `model` is emitted in the rolled form under this setting.
    pub fn rolled_for(self, model: &Model) -> bool {
        let tree = matches!(model.system, crate::model::System::Tree(_));
        match self {
            Form::Auto => tree && model.dof() >= ROLLED_MIN_DOF,
            Form::Unrolled => false,
            Form::Rolled => tree,
        }
    }
}

/// Fewest coordinates with which [`Form::Auto`] emits a kinematic tree in the rolled
/// form. Below it the straight-line code compiles in seconds to minutes and runs faster;
/// above it rustc's time on the straight-line code (O(n²) statements) grows past minutes
/// while the rolled form's run time approaches it. Chosen by measurement
/// (docs/performance.md, "Large models: the rolled form"); every bundled robot (at most
/// 9 coordinates) is below it.
pub const ROLLED_MIN_DOF: usize = 17;

/// One sentence naming the form of `model` under `form` and why it was chosen, for the
/// command line (`elgen` and `elgen info`) and, in the rolled form, the generated file.
pub fn form_note(model: &Model, form: Form) -> String {
    let tree = matches!(model.system, crate::model::System::Tree(_));
    let n = model.dof();
    if form.rolled_for(model) {
        let why = match form {
            Form::Rolled => "asked for".to_string(),
            _ => format!("{n} coordinates, at least {ROLLED_MIN_DOF}"),
        };
        format!(
            "rolled form ({why}): constant tables and the recursive algorithms of \
             `elgen_runtime::tree` (generate with `--form unrolled` or `Config::form` for straight-line code)"
        )
    } else {
        let why = match form {
            _ if !tree => "a system given by its Lagrangian has no kinematic tree".to_string(),
            Form::Unrolled => "asked for".to_string(),
            _ => format!("{n} coordinates, fewer than {ROLLED_MIN_DOF}"),
        };
        let hint = if tree && form != Form::Unrolled {
            " (generate with `--form rolled` or `Config::form` for constant tables and `elgen_runtime::tree`)"
        } else {
            ""
        };
        format!("unrolled form ({why}): straight-line code{hint}")
    }
}

fn index(i: usize) -> proc_macro2::Literal {
    proc_macro2::Literal::usize_unsuffixed(i)
}

fn v3(v: &[f64; 3]) -> TokenStream {
    let [a, b, c] = v.map(lit);
    quote!([#a, #b, #c])
}

fn m3(m: &[[f64; 3]; 3]) -> TokenStream {
    let rows = m.iter().map(v3);
    quote!([#(#rows),*])
}

fn value(v: &Value, rt: &TokenStream) -> TokenStream {
    match *v {
        Value::Const(c) => {
            let c = lit(c);
            quote!(#rt::tree::Value::Const(#c))
        }
        Value::Param(i) => {
            let i = index(i);
            quote!(#rt::tree::Value::Param(#i))
        }
    }
}

fn inertia(x: &RigidInertia<f64>, rt: &TokenStream) -> TokenStream {
    let m = lit(x.m);
    let h = v3(&x.h.0);
    let i = m3(&x.i.0);
    quote!(#rt::tree::Inertia { mass: #m, h: #h, i: #i })
}

/// Whether a piece's inertial values are all constants.
fn constant_piece(p: &crate::model::Inertial) -> bool {
    matches!(p.mass, Value::Const(_)) && p.inertia.iter().all(|v| matches!(v, Value::Const(_)))
}

/// The pieces of the constant-valued inertia of a piece, in the body frame.
fn piece_inertia(p: &crate::model::Inertial) -> RigidInertia<f64> {
    let c = |v: &Value| match *v {
        Value::Const(c) => c,
        Value::Param(_) => 0.0,
    };
    let [ixx, ixy, ixz, iyy, iyz, izz] = p.inertia.map(|v| c(&v));
    let ic = M3([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]]);
    let r = M3(p.pose.rotation);
    RigidInertia::from_com(c(&p.mass), &V3(p.pose.translation), &r.congruence_sym(&ic))
}

/// The rolled form's items: the tables (an inherent impl of `ty`) and the `Dynamics<N>`
/// implementation. `derived` marks impls on the user's struct; `rt` is the runtime path.
pub(super) fn rolled_tokens(
    model: &Model,
    ty: &proc_macro2::Ident,
    rt: &TokenStream,
    derived: &TokenStream,
) -> TokenStream {
    let n = proc_macro2::Literal::usize_unsuffixed(model.dof());
    let bodies = model.bodies();
    let nb = proc_macro2::Literal::usize_unsuffixed(bodies.len());
    let body_rows = bodies.iter().map(|b| {
        let parent = match b.parent {
            Some(p) => {
                let p = index(p);
                quote!(::core::option::Option::Some(#p))
            }
            None => quote!(::core::option::Option::None),
        };
        let joint = match b.kind {
            JointKind::Revolute => quote!(#rt::tree::Joint::Revolute),
            JointKind::Prismatic => quote!(#rt::tree::Joint::Prismatic),
        };
        let drive = match b.drive {
            Drive::Coordinate(i) => {
                let i = index(i);
                quote!(#rt::tree::Drive::Coordinate(#i))
            }
            Drive::Mimic {
                coordinate,
                multiplier,
                offset,
            } => {
                let (coordinate, k, c) = (index(coordinate), lit(multiplier), lit(offset));
                quote!(#rt::tree::Drive::Mimic { coordinate: #coordinate, multiplier: #k, offset: #c })
            }
            Drive::Locked(v) => {
                let v = lit(v);
                quote!(#rt::tree::Drive::Locked(#v))
            }
        };
        let (axis, rot, tr) = (v3(&b.axis), m3(&b.origin.rotation), v3(&b.origin.translation));
        quote!(#rt::tree::Body {
            parent: #parent,
            joint: #joint,
            axis: #axis,
            rotation: #rot,
            translation: #tr,
            drive: #drive,
        })
    });
    let mut pieces = Vec::new();
    let base_rows = bodies.iter().enumerate().map(|(k, b)| {
        let mut acc = RigidInertia::<f64>::zero();
        for p in &b.inertials {
            if constant_piece(p) {
                acc = acc.add(&piece_inertia(p));
            } else {
                let (mass, com, rot) = (
                    value(&p.mass, rt),
                    v3(&p.pose.translation),
                    m3(&p.pose.rotation),
                );
                let ine = p.inertia.iter().map(|v| value(v, rt));
                let k = index(k);
                pieces.push(quote!(#rt::tree::Piece {
                    body: #k,
                    mass: #mass,
                    com: #com,
                    rotation: #rot,
                    inertia: [#(#ine),*],
                }));
            }
        }
        inertia(&acc, rt)
    });
    let base_rows: Vec<TokenStream> = base_rows.collect();
    let n_pieces = proc_macro2::Literal::usize_unsuffixed(pieces.len());
    let armature_params = bodies.iter().any(|b| matches!(b.armature, Value::Param(_)));
    let parametric = !pieces.is_empty() || armature_params;
    let armature_rows = bodies.iter().map(|b| {
        if parametric {
            value(&b.armature, rt)
        } else {
            lit(b.armature.default_value(&model.parameters))
        }
    });
    let armature_ty = if parametric {
        quote!(#rt::tree::Value)
    } else {
        quote!(f64)
    };
    let frame_rows = model.frames.iter().map(|f| {
        let body = match f.body {
            Some(b) => {
                let b = index(b);
                quote!(::core::option::Option::Some(#b))
            }
            None => quote!(::core::option::Option::None),
        };
        let (rot, tr) = (m3(&f.pose.rotation), v3(&f.pose.translation));
        quote!(#rt::tree::Frame { body: #body, rotation: #rot, translation: #tr })
    });
    let nf = proc_macro2::Literal::usize_unsuffixed(model.frames.len());
    let gravity = v3(&model.gravity);
    let params = model.parameters.iter().map(|p| {
        let name = quote::format_ident!("{}", p.name);
        quote!(self.#name)
    });
    let np = proc_macro2::Literal::usize_unsuffixed(model.parameters.len());

    // the tree every function reads: a constant, or built from the parameters
    let (tree_items, setup, tree) = if parametric {
        (
            quote! {
                /// The body inertias and armatures at this struct's parameter values.
                #[allow(clippy::type_complexity)]
                fn elgen_inertia(&self) -> ([#rt::tree::Inertia; #nb], [f64; #nb]) {
                    let p: [f64; #np] = [#(#params),*];
                    (
                        #rt::tree::body_inertias(&Self::ELGEN_INERTIA, &Self::ELGEN_PIECES, &p),
                        Self::ELGEN_ARMATURE.map(|v| v.get(&p)),
                    )
                }
            },
            quote! {
                let (inertia, armature) = self.elgen_inertia();
                let tree = #rt::tree::Tree {
                    bodies: &Self::ELGEN_BODIES,
                    inertia: &inertia,
                    armature: &armature,
                    gravity: Self::ELGEN_GRAVITY,
                };
            },
            quote!(&tree),
        )
    } else {
        (
            quote! {
                /// The tree every function reads.
                const ELGEN_TREE: #rt::tree::Tree<'static> = #rt::tree::Tree {
                    bodies: &Self::ELGEN_BODIES,
                    inertia: &Self::ELGEN_INERTIA,
                    armature: &Self::ELGEN_ARMATURE,
                    gravity: Self::ELGEN_GRAVITY,
                };
            },
            TokenStream::new(),
            quote!(&Self::ELGEN_TREE),
        )
    };
    let call = |f: TokenStream| quote!({ #setup #rt::tree::#f });
    let m = call(quote!(mass_matrix::<#n, #nb>(#tree, q)));
    let c = call(quote!(coriolis_matrix::<#n, #nb>(#tree, q, qd)));
    let cqd = call(quote!(coriolis_times_qd::<#n, #nb>(#tree, q, qd)));
    let g = call(quote!(gravity::<#n, #nb>(#tree, q)));
    let tau = call(quote!(inverse_dynamics::<#n, #nb>(#tree, q, qd, qdd)));
    let nle = call(quote!(nonlinear_effects::<#n, #nb>(#tree, q, qd)));
    let terms = call(quote!(terms::<#n, #nb>(#tree, q, qd)));
    let fdyn = call(quote!(forward_dynamics::<#n, #nb>(#tree, q, qd, tau)));
    let ke = call(quote!(kinetic_energy::<#n, #nb>(#tree, q, qd)));
    let pe = call(quote!(potential_energy::<#n, #nb>(#tree, q)));
    let dynamics_impl = super::dynamics_impl(
        &quote!(#rt),
        ty,
        &n,
        quote!(#[allow(clippy::all, clippy::pedantic)]),
        super::DynamicsBodies {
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
                #rt::tree::frame_pose(&Self::ELGEN_BODIES, &Self::ELGEN_FRAMES, frame, q)
            }),
        },
    );
    quote! {
        #derived
        // the tables hold the input's numbers as they are (e.g. 0.7071067811865476, which
        // clippy would write as FRAC_1_SQRT_2), like the straight-line code's impl
        #[allow(clippy::all, clippy::pedantic)]
        impl #ty {
            /// The bodies: parent, joint type and axis, fixed placement, coupling.
            const ELGEN_BODIES: [#rt::tree::Body; #nb] = [#(#body_rows),*];
            /// The constant part of each body's inertia about its origin.
            const ELGEN_INERTIA: [#rt::tree::Inertia; #nb] = [#(#base_rows),*];
            /// The inertial pieces with runtime parameters.
            #[allow(dead_code)]
            const ELGEN_PIECES: [#rt::tree::Piece; #n_pieces] = [#(#pieces),*];
            /// Rotor inertia reflected to each joint.
            const ELGEN_ARMATURE: [#armature_ty; #nb] = [#(#armature_rows),*];
            /// The frames `frame_pose` computes.
            const ELGEN_FRAMES: [#rt::tree::Frame; #nf] = [#(#frame_rows),*];
            /// Gravity in the base frame.
            const ELGEN_GRAVITY: [f64; 3] = #gravity;
            #tree_items
        }

        #derived
        #dynamics_impl

        // many states per call: the single-state recursions in turn
        #derived
        impl #rt::DynamicsBatch<#n> for #ty {}
    }
}

/// The tables of the rolled form as plain data, for tests that run the runtime's
/// algorithms on them without compiling generated code: per body `(parent, revolute,
/// axis, rotation, translation, drive)`, the body inertias `(m, h, I)` at the default
/// parameter values, the armatures at the defaults, and the frames `(body, rotation,
/// translation)`.
#[allow(clippy::type_complexity)]
pub fn tables(
    model: &Model,
) -> (
    Vec<(
        Option<usize>,
        bool,
        [f64; 3],
        [[f64; 3]; 3],
        [f64; 3],
        Drive,
    )>,
    Vec<(f64, [f64; 3], [[f64; 3]; 3])>,
    Vec<f64>,
    Vec<(Option<usize>, [[f64; 3]; 3], [f64; 3])>,
) {
    let bodies = model
        .bodies()
        .iter()
        .map(|b| {
            (
                b.parent,
                b.kind == JointKind::Revolute,
                b.axis,
                b.origin.rotation,
                b.origin.translation,
                b.drive,
            )
        })
        .collect();
    let params = model.default_parameters();
    let inertias = crate::derive::body_inertias(model, &params)
        .iter()
        .map(|x| (x.m, x.h.0, x.i.0))
        .collect();
    let armature = model
        .bodies()
        .iter()
        .map(|b| b.armature.default_value(&model.parameters))
        .collect();
    let frames = model
        .frames
        .iter()
        .map(|f| (f.body, f.pose.rotation, f.pose.translation))
        .collect();
    (bodies, inertias, armature, frames)
}
