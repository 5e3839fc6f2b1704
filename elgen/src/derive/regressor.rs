//! The joint-torque regressor: rigid-body dynamics is linear in the inertial parameters,
//! `τ(q, q̇, q̈) = Y(q, q̇, q̈) π`.
//!
//! # Parameters
//! Ten per body as the dynamics sees it (links on fixed joints merged into their parent,
//! [`crate::model::Body::inertials`]), in Pinocchio's order
//! (`pinocchio.Inertia.toDynamicParameters()`, [`BODY_PARAMETERS`]):
//! `[m, m·cx, m·cy, m·cz, Ixx, Ixy, Iyy, Ixz, Iyz, Izz]`, the rotational inertia about
//! the **body frame's origin** (the joint frame, which is the child link's frame), in the
//! body frame's axes. Then, when the model has an armature or friction columns are asked
//! for, one armature column per moving joint (`q̈` of its coordinate times `k²` for a
//! mimic joint `q_j = k q + c`, as the mass matrix has it), and with friction one viscous
//! (`q̇_i`) and one Coulomb (`sign q̇_i`, 0 at rest) column per coordinate.
//!
//! # Derivation
//! The body forces of the Newton–Euler equations are linear in the body's parameters:
//! `f = m a + ω̇ × h + ω × (ω × h)`, `n = I ω̇ + ω × (I ω) + h × a` (moment about the body
//! origin, `h = m c`), so each parameter of body `b` has a spatial force column `Ψ_b(k)`
//! built from the body's kinematics (shared with [`super::rnea`]). The torque it exerts
//! on an ancestor joint `j` is `S_jᵀ X*_{j←b} Ψ = (X_{b←j} S_j)ᵀ Ψ`: the joint axes of the
//! ancestors are carried forward into each body's frame once (one motion transform per
//! body-and-ancestor pair), and each entry of `Y` is then one 6-dot product. That is
//! `O(10 · n · depth)` entries for `O(n · depth)` transforms, about a third of the work of
//! carrying the ten force columns back to every ancestor (Pinocchio's
//! `computeJointTorqueRegressor`). Mimic joints project as the dynamics does,
//! `Y = Kᵀ Y_joint`.
//!
//! The Coulomb columns are not differentiable and not expressions of the graph: the
//! generic functions leave them zero ([`regressor`]) and the numeric one
//! ([`regressor_numeric`]) and generated code fill in `sign q̇_i`.

use super::kinematics::{
    body_inertias, coupling, joint_state, local_transforms, motion_axis, value,
};
use super::rnea::body_accelerations;
use super::spatial::{M3, V3};
use crate::model::{Drive, Model};
use crate::scalar::Scalar;

/// Names of the ten parameters of a body, in Pinocchio's order.
pub const BODY_PARAMETERS: [&str; 10] = [
    "m", "mcx", "mcy", "mcz", "Ixx", "Ixy", "Iyy", "Ixz", "Iyz", "Izz",
];

/// What one column of the regressor multiplies.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ColumnKind {
    /// Parameter `k` ([`BODY_PARAMETERS`]) of body `body`.
    Inertial {
        /// Body index.
        body: usize,
        /// Index into [`BODY_PARAMETERS`].
        k: usize,
    },
    /// Armature of the joint of body `body`.
    Armature {
        /// Body index.
        body: usize,
    },
    /// Viscous friction coefficient of a coordinate (`τ_i += F_v q̇_i`).
    Viscous {
        /// Coordinate index.
        coordinate: usize,
    },
    /// Coulomb friction of a coordinate (`τ_i += F_c sign q̇_i`).
    Coulomb {
        /// Coordinate index.
        coordinate: usize,
    },
}

/// One column of the regressor: its name (`link3.mcx`, `joint2.armature`,
/// `joint2.viscous`, `joint2.coulomb`) and what it multiplies.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Column {
    /// Name: `<link>.<parameter>` for inertial parameters, `<joint>.armature`,
    /// `<coordinate>.viscous` and `<coordinate>.coulomb`.
    pub name: String,
    /// What it multiplies.
    pub kind: ColumnKind,
}

/// Whether the model has an armature other than an exact zero on a moving joint.
fn has_armature(model: &Model) -> bool {
    model.bodies().iter().any(|b| {
        !matches!(b.drive, Drive::Locked(_))
            && !matches!(b.armature, crate::model::Value::Const(c) if c == 0.0)
    })
}

/// The columns of the regressor of `model`: ten per body (body order, Pinocchio's
/// parameter order), then armature columns (one per moving joint) when the model has an
/// armature or `friction` is set, then with `friction` the viscous columns and the
/// Coulomb columns (one per coordinate each).
pub fn columns(model: &Model, friction: bool) -> Vec<Column> {
    let mut out = Vec::new();
    for (b, body) in model.bodies().iter().enumerate() {
        for (k, p) in BODY_PARAMETERS.iter().enumerate() {
            out.push(Column {
                name: format!("{}.{p}", body.name),
                kind: ColumnKind::Inertial { body: b, k },
            });
        }
    }
    if friction || has_armature(model) {
        for (b, body) in model.bodies().iter().enumerate() {
            if !matches!(body.drive, Drive::Locked(_)) {
                out.push(Column {
                    name: format!("{}.armature", body.joint),
                    kind: ColumnKind::Armature { body: b },
                });
            }
        }
    }
    if friction {
        for (i, c) in model.coordinates.iter().enumerate() {
            out.push(Column {
                name: format!("{}.viscous", c.name),
                kind: ColumnKind::Viscous { coordinate: i },
            });
        }
        for (i, c) in model.coordinates.iter().enumerate() {
            out.push(Column {
                name: format!("{}.coulomb", c.name),
                kind: ColumnKind::Coulomb { coordinate: i },
            });
        }
    }
    out
}

/// The parameter vector `π` of the model itself in the order of `columns`: each body's
/// ten parameters from its inertials (about the body origin), the armatures, and zero
/// friction (the model has none). With the parameters as symbols these are the
/// expressions the generated `parameters()` evaluates.
pub fn parameters<S: Scalar>(model: &Model, params: &[S], columns: &[Column]) -> Vec<S> {
    let inertias = body_inertias(model, params);
    columns
        .iter()
        .map(|c| match c.kind {
            ColumnKind::Inertial { body, k } => {
                let ine = &inertias[body];
                let i = &ine.i.0;
                match k {
                    0 => ine.m.clone(),
                    1..=3 => ine.h.0[k - 1].clone(),
                    4 => i[0][0].clone(),
                    5 => i[0][1].clone(),
                    6 => i[1][1].clone(),
                    7 => i[0][2].clone(),
                    8 => i[1][2].clone(),
                    _ => i[2][2].clone(),
                }
            }
            ColumnKind::Armature { body } => value(&model.bodies()[body].armature, params),
            ColumnKind::Viscous { .. } | ColumnKind::Coulomb { .. } => S::zero(),
        })
        .collect()
}

/// `k · x`, without the multiplication when `k = 1`.
fn times<S: Scalar>(k: f64, x: S) -> S {
    if k == 1.0 {
        x
    } else {
        S::from_f64(k) * x
    }
}

/// The spatial force `(n, f)` (moment about the body origin, force, body frame) that
/// each of the ten parameters of a body with angular velocity `w`, angular acceleration
/// `wd` and origin acceleration `a` produces per unit value; `None` for a part that is
/// zero whatever the state (the mass's moment, the inertia's force), so that numeric
/// evaluation skips its products (symbolically they vanish anyway).
fn force_columns<S: Scalar>(w: &V3<S>, wd: &V3<S>, a: &V3<S>) -> Vec<ForceColumn<S>> {
    let mut out = Vec::with_capacity(10);
    // m: f = a
    out.push((None, Some(a.clone())));
    // h_k: f = ω̇ × e_k + ω × (ω × e_k), n = e_k × a
    for k in 0..3 {
        let mut e = [0.0; 3];
        e[k] = 1.0;
        let e = V3::from_f64(e);
        let f = wd.cross(&e).add(&w.cross(&w.cross(&e)));
        out.push((Some(e.cross(a)), Some(f)));
    }
    // I (symmetric unit E per entry, Pinocchio's order xx, xy, yy, xz, yz, zz):
    // n = E ω̇ + ω × (E ω)
    for (r, c) in [(0, 0), (0, 1), (1, 1), (0, 2), (1, 2), (2, 2)] {
        let mut e = [[0.0; 3]; 3];
        e[r][c] = 1.0;
        e[c][r] = 1.0;
        let e = M3::from_f64(e);
        let n = e.mul_v(wd).add(&w.cross(&e.mul_v(w)));
        out.push((Some(n), None));
    }
    out
}

/// A parameter's spatial force column `(n, f)`, its structurally zero parts `None`.
type ForceColumn<S> = (Option<V3<S>>, Option<V3<S>>);

/// `(sw, sv) · (n, f)`, the parts that are `None` left out.
fn project<S: Scalar>(sw: &V3<S>, sv: &V3<S>, column: &ForceColumn<S>) -> S {
    match column {
        (Some(n), Some(f)) => sw.dot(n) + sv.dot(f),
        (Some(n), None) => sw.dot(n),
        (None, Some(f)) => sv.dot(f),
        (None, None) => S::zero(),
    }
}

/// The regressor `Y(q, q̇, q̈)` of `model` with gravity `gravity`, `n` rows (coordinates)
/// of `columns.len()` entries: `Y π = τ` with `π` from [`parameters`]. The Coulomb
/// columns are left zero (see the module docs; [`regressor_numeric`] fills them).
pub fn regressor<S: Scalar>(
    model: &Model,
    columns: &[Column],
    q: &[S],
    qd: &[S],
    qdd: &[S],
    gravity: [f64; 3],
) -> Vec<Vec<S>> {
    let n = model.dof();
    let (jq, jqd, jqdd) = joint_state(model, q, Some(qd), Some(qdd));
    let local = local_transforms(model, &jq);
    let (w, wd, a) = body_accelerations(model, &local, &jqd, &jqdd, gravity);
    let bodies = model.bodies();
    let mut y: Vec<Vec<S>> = vec![vec![S::zero(); columns.len()]; n];
    // first column of each body's ten
    let mut first: Vec<Option<usize>> = vec![None; bodies.len()];
    for (ci, c) in columns.iter().enumerate() {
        if let ColumnKind::Inertial { body, k: 0 } = c.kind {
            first[body] = Some(ci);
        }
    }
    // the motion axes of the moving ancestors of each body (itself included), carried
    // into the body's frame: (ancestor, angular, linear)
    type Axes<S> = Vec<(usize, V3<S>, V3<S>)>;
    let mut axes: Vec<Axes<S>> = Vec::with_capacity(bodies.len());
    for (b, body) in bodies.iter().enumerate() {
        let (r, p) = &local[b];
        let mut list: Axes<S> = match body.parent {
            None => Vec::new(),
            Some(par) => axes[par]
                .iter()
                .map(|(j, sw, sv)| (*j, r.tr_mul_v(sw), r.tr_mul_v(&sv.add(&sw.cross(p)))))
                .collect(),
        };
        if coupling(&body.drive).is_some() {
            let (sw, sv) = motion_axis::<S>(body);
            list.push((b, sw, sv));
        }
        if let Some(c0) = first[b] {
            let forces = force_columns(&w[b], &wd[b], &a[b]);
            for (j, sw, sv) in &list {
                let (coord, k) = coupling(&bodies[*j].drive).expect("moving ancestors only");
                for (m, column) in forces.iter().enumerate() {
                    let t = project(sw, sv, column);
                    let cur = y[coord][c0 + m].clone();
                    y[coord][c0 + m] = cur + times(k, t);
                }
            }
        }
        axes.push(list);
    }
    for (ci, c) in columns.iter().enumerate() {
        match c.kind {
            ColumnKind::Inertial { .. } | ColumnKind::Coulomb { .. } => {}
            ColumnKind::Armature { body } => {
                if let Some((coord, k)) = coupling(&bodies[body].drive) {
                    y[coord][ci] = times(k, jqdd[body].clone());
                }
            }
            ColumnKind::Viscous { coordinate } => y[coordinate][ci] = qd[coordinate].clone(),
        }
    }
    y
}

/// `sign x` with `sign 0 = 0` (the Coulomb columns).
pub fn coulomb_sign(x: f64) -> f64 {
    if x > 0.0 {
        1.0
    } else if x < 0.0 {
        -1.0
    } else {
        0.0
    }
}

/// [`regressor`] in `f64` with the Coulomb columns filled in (`sign q̇_i`).
pub fn regressor_numeric(
    model: &Model,
    columns: &[Column],
    q: &[f64],
    qd: &[f64],
    qdd: &[f64],
) -> Vec<Vec<f64>> {
    let mut y = regressor(model, columns, q, qd, qdd, model.gravity);
    for (ci, c) in columns.iter().enumerate() {
        if let ColumnKind::Coulomb { coordinate } = c.kind {
            y[coordinate][ci] = coulomb_sign(qd[coordinate]);
        }
    }
    y
}

/// The regressor of a model as roots of an expression graph of its own (what code
/// generation emits), with the model's parameter vector and its base parameters.
#[derive(Debug, Clone)]
pub struct SymbolicRegressor {
    /// The expression graph.
    pub graph: crate::sym::Graph,
    /// Number of coordinates (rows).
    pub dof: usize,
    /// The columns.
    pub columns: Vec<Column>,
    /// `Y`, row-major `dof × columns.len()`; the Coulomb columns' entries are the
    /// constant 0 here and `sign q̇_i` in generated code.
    pub y: Vec<crate::sym::Id>,
    /// The model's parameter vector `π` as expressions of its runtime parameters.
    pub parameters: Vec<crate::sym::Id>,
    /// The base parameters.
    pub base: super::base_parameters::BaseParameters,
}

impl SymbolicRegressor {
    /// Number of columns.
    pub fn width(&self) -> usize {
        self.columns.len()
    }

    /// Operation count of `Y`.
    pub fn op_count(&self) -> crate::sym::OpCount {
        self.graph.op_count(&self.y)
    }

    /// The entries of `Y_base` (the independent columns), row-major.
    pub fn base_roots(&self) -> Vec<crate::sym::Id> {
        let p = self.width();
        (0..self.dof)
            .flat_map(|i| {
                self.base
                    .independent
                    .iter()
                    .map(move |&c| self.y[i * p + c])
            })
            .collect()
    }

    /// Operation count of `Y_base`.
    pub fn base_op_count(&self) -> crate::sym::OpCount {
        self.graph.op_count(&self.base_roots())
    }
}

/// Error of [`derive_regressor`].
#[derive(Debug, thiserror::Error)]
pub enum RegressorError {
    /// The model is a system given by its Lagrangian: it has no rigid bodies.
    #[error(
        "model `{0}` is defined by its Lagrangian: the regressor needs a kinematic tree \
         (a URDF)"
    )]
    NotATree(String),
    /// The base parameters could not be determined.
    #[error(transparent)]
    Base(#[from] super::base_parameters::BaseError),
    /// The derivation needs more expression nodes than the budget
    /// ([`super::node_limit`]).
    #[error(
        "model `{model}`: deriving its regressor needs more than {limit} expression nodes \
         (the budget, set by the environment variable {var})",
        var = super::NODE_LIMIT_VAR
    )]
    TooLarge {
        /// The model.
        model: String,
        /// The budget.
        limit: usize,
    },
}

/// Derive the regressor of `model` symbolically (with friction columns when `friction`)
/// and its base parameters.
///
/// # Errors
/// A model given by its Lagrangian, or an ambiguous numerical rank.
pub fn derive_regressor(
    model: &Model,
    friction: bool,
) -> Result<SymbolicRegressor, RegressorError> {
    if !matches!(model.system, crate::model::System::Tree(_)) {
        return Err(RegressorError::NotATree(crate::text::comment_text(
            &model.name,
        )));
    }
    let cols = columns(model, friction);
    let base = super::base_parameters::base_parameters(model, &cols)?;
    let limit = super::node_limit();
    let run = std::panic::AssertUnwindSafe(|| symbolic_regressor(model, &cols, limit));
    let (graph, y, parameters) = std::panic::catch_unwind(run).map_err(|payload| {
        match payload.downcast_ref::<crate::sym::NodeLimitExceeded>() {
            Some(e) => RegressorError::TooLarge {
                model: crate::text::comment_text(&model.name),
                limit: e.limit,
            },
            None => std::panic::resume_unwind(payload),
        }
    })?;
    Ok(SymbolicRegressor {
        graph,
        dof: model.dof(),
        columns: cols,
        y,
        parameters,
        base,
    })
}

/// The graph of `Y` and `π`, and their roots.
fn symbolic_regressor(
    model: &Model,
    cols: &[Column],
    node_limit: usize,
) -> (crate::sym::Graph, Vec<crate::sym::Id>, Vec<crate::sym::Id>) {
    let n = model.dof();
    let ctx = crate::sym::SymContext::new();
    ctx.graph_mut().set_node_limit(node_limit);
    let q: Vec<crate::sym::Sym> = (0..n).map(|i| ctx.q(i)).collect();
    let qd: Vec<crate::sym::Sym> = (0..n).map(|i| ctx.qd(i)).collect();
    let qdd: Vec<crate::sym::Sym> = (0..n).map(|i| ctx.qdd(i)).collect();
    let params: Vec<crate::sym::Sym> = (0..model.parameters.len()).map(|i| ctx.param(i)).collect();
    let y = regressor(model, cols, &q, &qd, &qdd, model.gravity);
    let pi = parameters(model, &params, cols);
    let y_ids: Vec<crate::sym::Id> = y.iter().flat_map(|row| ctx.ids(row)).collect();
    let pi_ids = ctx.ids(&pi);
    drop((y, pi, q, qd, qdd, params));
    (ctx.into_graph(), y_ids, pi_ids)
}
