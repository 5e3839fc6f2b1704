//! The Christoffel-consistent Coriolis matrix `C(q, q̇)`, by three constructions: the
//! Christoffel sums over `∂M/∂q` ([`christoffel`], the numeric reference), their
//! regrouping for the symbolic mass matrix ([`coriolis_from_mass_matrix`]), and the O(n²)
//! recursion over the tree ([`coriolis_matrix_recursive`]); [`coriolis_of_tree`] picks
//! the cheaper of the last two for a kinematic tree.

use super::crba::composite_inertias;
use super::kinematics::{
    body_velocities, force_to_parent, joint_state, motion_axis, prepare, project_matrix,
};
use super::spatial::{RigidInertia, V3};
use super::Mat;
use crate::model::Model;
use crate::scalar::Scalar;
use crate::sym::{Id, Leaf, Sym, SymContext};

/// Christoffel-consistent Coriolis matrix from the partial derivatives of `M`:
/// `C_ij = Σ_k ½ (∂_k M_ij + ∂_j M_ik − ∂_i M_jk) q̇_k`, with `dm[k] = ∂M/∂q_k`.
pub fn christoffel<S: Scalar>(dm: &[Mat<S>], qd: &[S]) -> Mat<S> {
    let n = dm.len();
    let half = S::from_f64(0.5);
    let mut c = Mat::zeros(n);
    for i in 0..n {
        for j in 0..n {
            let mut acc = S::zero();
            for (k, qdk) in qd.iter().enumerate() {
                let g = dm[k].get(i, j).clone() + dm[j].get(i, k).clone() - dm[i].get(j, k).clone();
                acc = acc + g * qdk.clone();
            }
            c.set(i, j, half.clone() * acc);
        }
    }
    c
}

/// `∂M/∂q_k` for every coordinate (symmetric entries differentiated once), then the
/// Christoffel-consistent `C(q, q̇)`: shared by the URDF and the Lagrangian paths.
///
/// The Christoffel sum `C_ij = ½ Σ_k (∂_k M_ij + ∂_j M_ik − ∂_i M_jk) q̇_k` is regrouped
/// as `C = ½ (Ṁ + P − Pᵀ)` with `P_ij = Σ_k ∂_j M_ik q̇_k`: each `∂M/∂q_j` is consumed
/// by column `j` of `P` right where it is computed, instead of by three sums scattered
/// over the matrix, which keeps far fewer values alive (Panda9 `C`: 885 ns against
/// 1 017 ns for the textbook sum, docs/performance.md); `Ṁ − 2C = Pᵀ − P` is skew-symmetric by construction. Small
/// systems have little to keep alive and the regrouping costs operations there (the
/// two-link arm: 14 instead of 10), so both forms are built and the one with fewer
/// operations is kept (ties: the regrouped one). The numeric reference
/// ([`christoffel`]) keeps the textbook sum, so the tests compare two groupings.
pub(crate) fn coriolis_from_mass_matrix(ctx: &SymContext, m: &Mat<Sym>, qd: &[Sym]) -> Mat<Sym> {
    let n = qd.len();
    let dm = MassMatrixPartials::new(ctx, m);
    let half = Sym::from_f64(0.5);
    // P_ij = Σ_k ∂_j M_ik q̇_k = (∂M/∂q_j · q̇)_i: column j of P needs only ∂M/∂q_j
    let mut p = Mat::zeros(n);
    for j in 0..n {
        for i in 0..n {
            if !dm.row_depends(i, j) {
                continue;
            }
            let mut acc = Sym::zero();
            for (k, qdk) in qd.iter().enumerate() {
                if let Some(d) = dm.get(j, i, k) {
                    acc = acc + d.clone() * qdk.clone();
                }
            }
            p.set(i, j, acc);
        }
    }
    let mut c = Mat::zeros(n);
    for i in 0..n {
        for j in i..n {
            // Ṁ_ij = Σ_k ∂_k M_ij q̇_k
            let mut md = Sym::zero();
            for (k, d) in dm.of(i, j) {
                md = md + d.clone() * qd[*k].clone();
            }
            let a = p.get(i, j).clone() - p.get(j, i).clone();
            c.set(i, j, half.clone() * (md.clone() + a.clone()));
            c.set(j, i, half.clone() * (md - a));
        }
    }
    let textbook = dm.christoffel(qd);
    if op_total(ctx, &textbook) < op_total(ctx, &c) {
        textbook
    } else {
        c
    }
}

/// `∂M/∂q` of a symmetric symbolic `M`, kept only where it is not structurally zero:
/// per entry `M_ij` (`i ≤ j`) the partials by the coordinates it depends on
/// ([`crate::sym::Graph::coordinate_dependencies`]). Built in the order of a dense
/// construction (coordinate-major, then row-major entries), skipping only derivatives
/// that are zero without differentiating, so the graph grows exactly as it would
/// densely; memory and time are O(entries + nonzero partials), where the dense form is
/// O(n³) whatever `M` depends on (a constant `M` of 300 coordinates: 27 million zeros).
struct MassMatrixPartials {
    n: usize,
    /// Per upper-triangle entry (row-major, `i ≤ j`): `(k, ∂M_ij/∂q_k)`, ascending `k`,
    /// nonzero only.
    entries: Vec<Vec<(usize, Sym)>>,
    /// `row_depends[i * n + j]`: some `M_ik` depends on `q_j`.
    row_depends: Vec<bool>,
}

impl MassMatrixPartials {
    fn new(ctx: &SymContext, m: &Mat<Sym>) -> Self {
        let n = m.n();
        let upper: Vec<(usize, usize)> = (0..n).flat_map(|i| (i..n).map(move |j| (i, j))).collect();
        let roots: Vec<Id> = upper
            .iter()
            .filter_map(|&(i, j)| m.get(i, j).node_id())
            .collect();
        let mut deps = ctx.graph().coordinate_dependencies(&roots).into_iter();
        let mut by_coordinate: Vec<Vec<usize>> = vec![Vec::new(); n];
        for (e, &(i, j)) in upper.iter().enumerate() {
            if m.get(i, j).node_id().is_some() {
                for k in deps.next().expect("one dependency list per root") {
                    by_coordinate[k as usize].push(e);
                }
            }
        }
        let mut entries: Vec<Vec<(usize, Sym)>> = vec![Vec::new(); upper.len()];
        let mut row_depends = vec![false; n * n];
        for (k, es) in by_coordinate.iter().enumerate() {
            for &e in es {
                let (i, j) = upper[e];
                let d = m.get(i, j).diff(Leaf::Q(k as u32));
                if !d.is_zero() {
                    entries[e].push((k, d));
                    row_depends[i * n + k] = true;
                    row_depends[j * n + k] = true;
                }
            }
        }
        MassMatrixPartials {
            n,
            entries,
            row_depends,
        }
    }

    /// The nonzero partials of `M_ij` (either triangle).
    fn of(&self, i: usize, j: usize) -> &[(usize, Sym)] {
        let (i, j) = (i.min(j), i.max(j));
        &self.entries[i * self.n - i * i.saturating_sub(1) / 2 + (j - i)]
    }

    /// `∂M_ij/∂q_k` if it is not structurally zero.
    fn get(&self, k: usize, i: usize, j: usize) -> Option<&Sym> {
        let e = self.of(i, j);
        e.binary_search_by_key(&k, |(c, _)| *c)
            .ok()
            .map(|p| &e[p].1)
    }

    fn row_depends(&self, i: usize, j: usize) -> bool {
        self.row_depends[i * self.n + j]
    }

    /// [`christoffel`] over the nonzero partials: the same sums, term for term, with the
    /// all-zero terms (which leave a sum unchanged) skipped.
    fn christoffel(&self, qd: &[Sym]) -> Mat<Sym> {
        let n = self.n;
        let half = Sym::from_f64(0.5);
        let zero = Sym::zero();
        let mut c = Mat::zeros(n);
        for i in 0..n {
            for j in 0..n {
                if self.of(i, j).is_empty() && !self.row_depends(i, j) && !self.row_depends(j, i) {
                    continue;
                }
                let mut acc = Sym::zero();
                for (k, qdk) in qd.iter().enumerate() {
                    let (a, b, d) = (self.get(k, i, j), self.get(j, i, k), self.get(i, j, k));
                    if a.is_none() && b.is_none() && d.is_none() {
                        continue;
                    }
                    let [a, b, d] = [a, b, d].map(|x| x.unwrap_or(&zero).clone());
                    acc = acc + (a + b - d) * qdk.clone();
                }
                c.set(i, j, half.clone() * acc);
            }
        }
        c
    }
}

/// The Christoffel-consistent Coriolis matrix by an O(n²) recursion over the tree, without
/// `∂M/∂q`: the algorithm of Echeandia & Wensing (*Numerical methods to compute the
/// Coriolis matrix and Christoffel symbols for rigid-body systems*, J. Comput. Nonlinear
/// Dynam. 16, 2021; Pinocchio's `computeCoriolisMatrix`), here in body frames.
///
/// Per body `j`, in its frame: twist `V_j`, joint axis `S_j` and its rate seen from the
/// base `Ṡ_j = V_j × S_j`, composite inertia `I_j` of the subtree and `F_j = I_j S_j`, the
/// rate `D_j` of `I_j` due to the motion of the subtree relative to `j`, and the subtree's
/// momentum relative to `j`, `h_j`. With `İ_j S_j = V_j ×* F_j − I_j Ṡ_j + D_j S_j` (the
/// base-frame rate of `I_j`) and the subtree's momentum `p_j = I_j V_j + h_j`,
///
/// ```text
/// u_j = I_j Ṡ_j + ½ (İ_j S_j + S_j ×* p_j),   w_j = ½ (İ_j S_j − S_j ×* p_j),
/// C_jj = S_j·u_j,   and for every strict ancestor i of j (u_j, w_j, F_j carried to i):
/// C_ij = S_i·u_j,   C_ji = Ṡ_i·F_j + S_i·w_j,
/// ```
///
/// other entries zero (`u_j = I_j Ṡ_j + B_j S_j`, `w_j = B_jᵀ S_j` for the paper's
/// `B = ½ (V×* I − I V× + (I V)×̄*)`). Cost: per pair of related bodies three force
/// transports, against the O(n³) sweeps behind `∂M/∂q` that
/// [`christoffel`] consumes; it agrees with that construction to rounding
/// (`tests/tests/dynamics_battery.rs`).
pub fn coriolis_matrix_recursive<S: Scalar>(
    model: &Model,
    params: &[S],
    q: &[S],
    qd: &[S],
) -> Mat<S> {
    let (jq, jqd, _) = joint_state(model, q, Some(qd), None);
    let pre = prepare(model, params, &jq);
    let nb = model.bodies().len();
    let vel = body_velocities(model, &pre, &jqd);
    let comp = composite_inertias(model, &pre);
    let axis: Vec<(V3<S>, V3<S>)> = model.bodies().iter().map(motion_axis).collect();
    let f: Vec<(V3<S>, V3<S>)> = (0..nb)
        .map(|j| comp[j].momentum(&axis[j].0, &axis[j].1))
        .collect();
    // rate of the composite inertia and momentum relative to each body: every child `c`
    // moves with `S_c q̇_c` relative to its parent
    let mut rate: Vec<RigidInertia<S>> = vec![RigidInertia::zero(); nb];
    let mut rel: Vec<(V3<S>, V3<S>)> = vec![(V3::zero(), V3::zero()); nb];
    for c in (0..nb).rev() {
        let Some(par) = model.bodies()[c].parent else {
            continue;
        };
        let (r, p) = &pre.local[c];
        let (sw, sv) = (axis[c].0.scale(&jqd[c]), axis[c].1.scale(&jqd[c]));
        let moved = rate[c].add(&comp[c].rate(&sw, &sv)).to_parent(r, p);
        rate[par] = rate[par].add(&moved);
        let own = (
            rel[c].0.add(&f[c].0.scale(&jqd[c])),
            rel[c].1.add(&f[c].1.scale(&jqd[c])),
        );
        let (n, fo) = force_to_parent(&own.0, &own.1, r, p);
        rel[par] = (rel[par].0.add(&n), rel[par].1.add(&fo));
    }
    let axis_rate: Vec<(V3<S>, V3<S>)> = (0..nb).map(|j| motion_cross(&vel[j], &axis[j])).collect();
    let dot = |m: &(V3<S>, V3<S>), x: &(V3<S>, V3<S>)| m.0.dot(&x.0) + m.1.dot(&x.1);
    let half = S::from_f64(0.5);
    let mut cj = Mat::zeros(nb);
    for j in 0..nb {
        let (s, sd) = (&axis[j], &axis_rate[j]);
        let isd = comp[j].momentum(&sd.0, &sd.1);
        let vxf = force_cross(&vel[j], &f[j]);
        let ds = rate[j].momentum(&s.0, &s.1);
        let idot_s = (vxf.0.sub(&isd.0).add(&ds.0), vxf.1.sub(&isd.1).add(&ds.1));
        let iv = comp[j].momentum(&vel[j].0, &vel[j].1);
        let sxp = force_cross(s, &(iv.0.add(&rel[j].0), iv.1.add(&rel[j].1)));
        let mut u = (
            isd.0.add(&idot_s.0.add(&sxp.0).scale(&half)),
            isd.1.add(&idot_s.1.add(&sxp.1).scale(&half)),
        );
        let mut w = (
            idot_s.0.sub(&sxp.0).scale(&half),
            idot_s.1.sub(&sxp.1).scale(&half),
        );
        let mut fj = f[j].clone();
        cj.set(j, j, dot(s, &u));
        let mut i = j;
        while let Some(par) = model.bodies()[i].parent {
            let (r, p) = &pre.local[i];
            u = force_to_parent(&u.0, &u.1, r, p);
            w = force_to_parent(&w.0, &w.1, r, p);
            fj = force_to_parent(&fj.0, &fj.1, r, p);
            i = par;
            cj.set(i, j, dot(&axis[i], &u));
            cj.set(j, i, dot(&axis_rate[i], &fj) + dot(&axis[i], &w));
        }
    }
    project_matrix(model, &cj)
}

/// Spatial motion cross product `m × x` of motions `(angular, linear)`.
fn motion_cross<S: Scalar>(m: &(V3<S>, V3<S>), x: &(V3<S>, V3<S>)) -> (V3<S>, V3<S>) {
    (m.0.cross(&x.0), m.0.cross(&x.1).add(&m.1.cross(&x.0)))
}

/// Spatial cross product `m ×* x` of a motion `m` and a force `x = (moment, force)`.
fn force_cross<S: Scalar>(m: &(V3<S>, V3<S>), x: &(V3<S>, V3<S>)) -> (V3<S>, V3<S>) {
    (m.0.cross(&x.0).add(&m.1.cross(&x.1)), m.0.cross(&x.1))
}

/// Largest share of the operations of the `∂M/∂q` form with which the recursion is chosen
/// (see [`coriolis_of_tree`]).
const RECURSION_MAX_OPS: (usize, usize) = (17, 20);

/// Largest mean number of joints an entry of `M` depends on ([`mass_matrix_dependence`])
/// with which the `∂M/∂q` forms are built and compared with the recursion at all (see
/// [`coriolis_of_tree`]).
const FROM_M_MAX_DEPENDENCE: usize = 8;

/// The structural size of the two constructions of `C` for the tree of `model`:
/// `(pairs, triples)`, where `pairs` counts the related pairs of bodies (`i` an ancestor of
/// `j` or `i = j`: the entries `M_ij` that are not structurally zero, one per symmetric
/// pair), on which the recursion spends a bounded number of operations each, and
/// `triples` counts the pairs `(M_ij, q_k)` with `M_ij` depending on joint `k`, on which
/// `∂M/∂q` spends a bounded number each. `M_ij = S_iᵀ X_{i←j} I^c_j S_j` in the frame of
/// `i` depends on the joints on the path from `i` (exclusive) to `j` (inclusive) and on
/// those strictly inside the subtree of `j`: `depth_j − depth_i + size_j − 1` joints.
pub(super) fn mass_matrix_dependence(model: &Model) -> (usize, usize) {
    let bodies = model.bodies();
    let mut depth = vec![0usize; bodies.len()];
    let mut size = vec![1usize; bodies.len()];
    for (i, b) in bodies.iter().enumerate() {
        if let Some(p) = b.parent {
            depth[i] = depth[p] + 1;
        }
    }
    for (i, b) in bodies.iter().enumerate().rev() {
        if let Some(p) = b.parent {
            size[p] += size[i];
        }
    }
    (0..bodies.len()).fold((0, 0), |(pairs, triples), j| {
        let (d, s) = (depth[j], size[j]);
        // Σ over the d + 1 ancestors-or-self i of (depth_j − depth_i) + (size_j − 1)
        (pairs + d + 1, triples + d * (d + 1) / 2 + (d + 1) * (s - 1))
    })
}

/// The Coriolis matrix of a kinematic tree: the O(n²) recursion
/// ([`coriolis_matrix_recursive`]) when it needs at most 85 % of the operations of the
/// best form built from `∂M/∂q` ([`coriolis_from_mass_matrix`]), else that form.
///
/// The `∂M/∂q` forms cost operations (and derivation time and memory) in proportion to
/// the pairs `(M_ij, q_k)` with `M_ij` depending on `q_k`, O(n³) for a chain of `n`
/// joints, the recursion in proportion to the entries of `M`, O(n²)
/// ([`mass_matrix_dependence`]); so they are built and compared only when an entry of `M`
/// depends on at most [`FROM_M_MAX_DEPENDENCE`] joints on average, else the recursion is
/// taken without them. Measured on serial chains (axes z, y or z, y, x, offset origins,
/// full inertias), operations of the recursion against the `∂M/∂q` form by mean
/// dependence: 2.0 (4 joints) 1.21, 2.67 (5) 0.98, 3.33 (6) 0.82, 4.0 (7) 0.70, 6.0 (10)
/// 0.48, 7.33 (12) 0.40, 10 (16) 0.29: beyond 8 the recursion wins by a wide margin and the
/// margin grows with `n`. The bundled robots are below it (two-link arm 0.67, UR5 3.33,
/// Panda 5.09), so their choice is made by the operation counts as before.
///
/// The margin is measured, not derived: the recursion keeps more values alive across its
/// passes, so each of its operations costs more, and the `∂M/∂q` forms' long sums of
/// products fuse into FMAs better. Native builds (docs/performance.md, the recursion
/// against the `∂M/∂q` forms), ratio of operations / of time: Panda with 9 coordinates
/// 0.70 / 0.74 (616 against 838 ns), with the fingers coupled (8) 0.83 / 0.96, with them
/// locked (7) 0.95 / 1.18; with default flags the recursion is faster in all three (0.72,
/// 0.79, 0.88). Small arms keep the `∂M/∂q` forms (UR5: 1 064 against 752 operations,
/// two-link arm 22 against 10).
pub(super) fn coriolis_of_tree(
    ctx: &SymContext,
    model: &Model,
    params: &[Sym],
    q: &[Sym],
    qd: &[Sym],
    m: &Mat<Sym>,
    stage: &mut dyn FnMut(&str),
) -> Mat<Sym> {
    let (pairs, triples) = mass_matrix_dependence(model);
    if triples > FROM_M_MAX_DEPENDENCE * pairs {
        stage("Coriolis matrix (recursion)");
        return coriolis_matrix_recursive(model, params, q, qd);
    }
    stage("Coriolis matrix (from ∂M/∂q)");
    let from_m = coriolis_from_mass_matrix(ctx, m, qd);
    stage("Coriolis matrix (recursion)");
    let recursive = coriolis_matrix_recursive(model, params, q, qd);
    stage("Coriolis matrix (choice)");
    let (num, den) = RECURSION_MAX_OPS;
    if den * op_total(ctx, &recursive) <= num * op_total(ctx, &from_m) {
        recursive
    } else {
        from_m
    }
}

/// Operations of the live subgraph of a symbolic matrix.
fn op_total(ctx: &SymContext, x: &Mat<Sym>) -> usize {
    let roots = ctx.ids(x.entries());
    ctx.graph().op_count(&roots).total()
}
