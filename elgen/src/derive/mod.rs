//! Rigid-body algorithms written once over [`Scalar`]: forward kinematics, the recursive
//! Newton–Euler algorithm (inverse dynamics, `C q̇`, `G`), the composite-rigid-body
//! algorithm (`M`), the Christoffel-consistent Coriolis matrix, and the energies.
//!
//! Over `f64` they are the numeric reference ([`numeric`]); over [`crate::sym::Sym`]
//! they build the expression graphs that code generation emits. All recursions run in
//! local (body) frames: a world-frame formulation costs two to six times more operations
//! for `M` and `C`.
//!
//! Every algorithm works on *joint* quantities (one per moving body) and maps to the
//! generalized coordinates through the coupling `q_joint = k q_coord + c` of
//! [`crate::model::Drive`]: `M = Kᵀ M_joint K`, `τ = Kᵀ τ_joint`.

pub mod lagrangian;
pub mod numeric;
pub mod spatial;
pub mod symbolic;

use crate::model::{Drive, JointKind, Model, Value};
use crate::scalar::Scalar;
use spatial::{axis_rotation, RigidInertia, M3, V3};

/// A dense square matrix, row-major.
#[derive(Debug, Clone, PartialEq)]
pub struct Mat<S> {
    n: usize,
    data: Vec<S>,
}

impl<S: Scalar> Mat<S> {
    /// The `n × n` zero matrix.
    pub fn zeros(n: usize) -> Self {
        Mat {
            n,
            data: vec![S::zero(); n * n],
        }
    }
    /// Dimension.
    pub fn n(&self) -> usize {
        self.n
    }
    /// Entry `(i, j)`.
    pub fn get(&self, i: usize, j: usize) -> &S {
        &self.data[i * self.n + j]
    }
    /// Set entry `(i, j)`.
    pub fn set(&mut self, i: usize, j: usize, v: S) {
        self.data[i * self.n + j] = v;
    }
    /// Row-major entries.
    pub fn entries(&self) -> &[S] {
        &self.data
    }
    /// `self · v`.
    pub fn mul_vec(&self, v: &[S]) -> Vec<S> {
        (0..self.n)
            .map(|i| {
                (0..self.n).fold(S::zero(), |acc, j| {
                    acc + self.get(i, j).clone() * v[j].clone()
                })
            })
            .collect()
    }
}

/// How one joint follows the coordinates: `(coordinate, multiplier)` when it moves.
fn coupling(drive: &Drive) -> Option<(usize, f64)> {
    match *drive {
        Drive::Coordinate(i) => Some((i, 1.0)),
        Drive::Mimic {
            coordinate,
            multiplier,
            ..
        } => Some((coordinate, multiplier)),
        Drive::Locked(_) => None,
    }
}

/// The resolved value of a model quantity.
pub fn value<S: Scalar>(v: &Value, params: &[S]) -> S {
    match *v {
        Value::Const(c) => S::from_f64(c),
        Value::Param(i) => params[i].clone(),
    }
}

/// Joint positions, velocities and accelerations (one per body) from coordinate ones.
/// Missing slices (`None`) mean zero.
pub fn joint_state<S: Scalar>(
    model: &Model,
    q: &[S],
    qd: Option<&[S]>,
    qdd: Option<&[S]>,
) -> (Vec<S>, Vec<S>, Vec<S>) {
    let mut jq = Vec::with_capacity(model.bodies.len());
    let mut jqd = Vec::with_capacity(model.bodies.len());
    let mut jqdd = Vec::with_capacity(model.bodies.len());
    for b in &model.bodies {
        let scaled = |x: Option<&[S]>, i: usize, k: f64| match x {
            Some(x) if k == 1.0 => x[i].clone(),
            Some(x) => S::from_f64(k) * x[i].clone(),
            None => S::zero(),
        };
        match b.drive {
            Drive::Coordinate(i) => {
                jq.push(q[i].clone());
                jqd.push(scaled(qd, i, 1.0));
                jqdd.push(scaled(qdd, i, 1.0));
            }
            Drive::Mimic {
                coordinate: i,
                multiplier: k,
                offset: c,
            } => {
                let base = if k == 1.0 {
                    q[i].clone()
                } else {
                    S::from_f64(k) * q[i].clone()
                };
                jq.push(base + S::from_f64(c));
                jqd.push(scaled(qd, i, k));
                jqdd.push(scaled(qdd, i, k));
            }
            Drive::Locked(v) => {
                jq.push(S::from_f64(v));
                jqd.push(S::zero());
                jqdd.push(S::zero());
            }
        }
    }
    (jq, jqd, jqdd)
}

/// Pose of each body in its parent's frame: rotation `R` and origin `p`, with
/// `x_parent = R x_body + p`.
pub fn local_transforms<S: Scalar>(model: &Model, jq: &[S]) -> Vec<(M3<S>, V3<S>)> {
    model
        .bodies
        .iter()
        .zip(jq)
        .map(|(b, q)| {
            let ro = M3::from_f64(b.origin.rotation);
            let po = V3::from_f64(b.origin.translation);
            match b.kind {
                JointKind::Revolute => {
                    let ra = axis_rotation(b.axis, &q.cos(), &q.sin());
                    (ro.mul(&ra), po)
                }
                JointKind::Prismatic => {
                    let shift = ro.mul_v(&V3::from_f64(b.axis).scale(q));
                    (ro, po.add(&shift))
                }
            }
        })
        .collect()
}

/// Pose of each body in the base frame.
pub fn forward_kinematics<S: Scalar>(model: &Model, q: &[S]) -> Vec<(M3<S>, V3<S>)> {
    let (jq, _, _) = joint_state(model, q, None, None);
    let local = local_transforms(model, &jq);
    world_poses(model, &local)
}

fn world_poses<S: Scalar>(model: &Model, local: &[(M3<S>, V3<S>)]) -> Vec<(M3<S>, V3<S>)> {
    let mut world: Vec<(M3<S>, V3<S>)> = Vec::with_capacity(local.len());
    for (b, (r, p)) in model.bodies.iter().zip(local) {
        let pose = match b.parent {
            None => (r.clone(), p.clone()),
            Some(par) => {
                let (rw, pw) = &world[par];
                (rw.mul(r), pw.add(&rw.mul_v(p)))
            }
        };
        world.push(pose);
    }
    world
}

/// Pose of every named frame ([`Model::frames`]) in the base frame.
pub fn frame_poses<S: Scalar>(model: &Model, q: &[S]) -> Vec<(M3<S>, V3<S>)> {
    let bodies = forward_kinematics(model, q);
    model
        .frames
        .iter()
        .map(|f| {
            let r = M3::from_f64(f.pose.rotation);
            let p = V3::from_f64(f.pose.translation);
            match f.body {
                None => (r, p),
                Some(b) => {
                    let (rw, pw) = &bodies[b];
                    (rw.mul(&r), pw.add(&rw.mul_v(&p)))
                }
            }
        })
        .collect()
}

/// Inertia of each body about its own origin in its own axes (all pieces summed).
pub fn body_inertias<S: Scalar>(model: &Model, params: &[S]) -> Vec<RigidInertia<S>> {
    model
        .bodies
        .iter()
        .map(|b| {
            b.inertials.iter().fold(RigidInertia::zero(), |acc, piece| {
                let m = value(&piece.mass, params);
                let [ixx, ixy, ixz, iyy, iyz, izz] = piece.inertia.map(|v| value(&v, params));
                let ic = M3([
                    [ixx, ixy.clone(), ixz.clone()],
                    [ixy, iyy, iyz.clone()],
                    [ixz, iyz, izz],
                ]);
                let r = M3::from_f64(piece.pose.rotation);
                let ic_body = r.congruence_sym(&ic);
                let c = V3::from_f64(piece.pose.translation);
                acc.add(&RigidInertia::from_com(m, &c, &ic_body))
            })
        })
        .collect()
}

/// Per-call data shared by the algorithms.
struct Prepared<S> {
    local: Vec<(M3<S>, V3<S>)>,
    inertia: Vec<RigidInertia<S>>,
}

fn prepare<S: Scalar>(model: &Model, params: &[S], jq: &[S]) -> Prepared<S> {
    Prepared {
        local: local_transforms(model, jq),
        inertia: body_inertias(model, params),
    }
}

/// Recursive Newton–Euler: the generalized forces `τ = M q̈ + C q̇ + G` with gravity
/// `gravity` (pass `[0; 3]` to get `M q̈ + C q̇`). `qd`/`qdd` `None` mean zero.
pub fn rnea<S: Scalar>(
    model: &Model,
    params: &[S],
    q: &[S],
    qd: Option<&[S]>,
    qdd: Option<&[S]>,
    gravity: [f64; 3],
) -> Vec<S> {
    let (jq, jqd, jqdd) = joint_state(model, q, qd, qdd);
    let pre = prepare(model, params, &jq);
    let nb = model.bodies.len();
    // forward pass: ω, ω̇, a (linear acceleration of the body origin, gravity folded in
    // as an upward acceleration of the base), all in body frames.
    let mut w: Vec<V3<S>> = Vec::with_capacity(nb);
    let mut wd: Vec<V3<S>> = Vec::with_capacity(nb);
    let mut a: Vec<V3<S>> = Vec::with_capacity(nb);
    let base_a = V3::from_f64(gravity.map(|g| -g));
    for (i, b) in model.bodies.iter().enumerate() {
        let (r, p) = &pre.local[i];
        let (wp, wdp, ap) = match b.parent {
            None => (V3::zero(), V3::zero(), base_a.clone()),
            Some(par) => (w[par].clone(), wd[par].clone(), a[par].clone()),
        };
        // acceleration of this body's origin, in the parent frame
        let a_origin = ap.add(&wdp.cross(p)).add(&wp.cross(&wp.cross(p)));
        let wp_c = r.tr_mul_v(&wp);
        let wdp_c = r.tr_mul_v(&wdp);
        let a_c = r.tr_mul_v(&a_origin);
        let axis = V3::from_f64(b.axis);
        let (wi, wdi, ai) = match b.kind {
            JointKind::Revolute => {
                let rel = axis.scale(&jqd[i]);
                let wi = wp_c.add(&rel);
                let wdi = wdp_c.add(&axis.scale(&jqdd[i])).add(&wp_c.cross(&rel));
                (wi, wdi, a_c)
            }
            JointKind::Prismatic => {
                let rel = axis.scale(&jqd[i]);
                let two = S::from_f64(2.0);
                let ai = a_c
                    .add(&axis.scale(&jqdd[i]))
                    .add(&wp_c.cross(&rel).scale(&two));
                (wp_c, wdp_c, ai)
            }
        };
        w.push(wi);
        wd.push(wdi);
        a.push(ai);
    }
    // body forces (about the body origin) from the Newton–Euler equations
    let mut n: Vec<V3<S>> = Vec::with_capacity(nb);
    let mut f: Vec<V3<S>> = Vec::with_capacity(nb);
    for i in 0..nb {
        let ine = &pre.inertia[i];
        let (wi, wdi, ai) = (&w[i], &wd[i], &a[i]);
        // f = m a + ω̇ × h + ω × (ω × h);  n = I ω̇ + ω × (I ω) + h × a
        let fi = ai
            .scale(&ine.m)
            .add(&wdi.cross(&ine.h))
            .add(&wi.cross(&wi.cross(&ine.h)));
        let ni = ine
            .i
            .mul_v(wdi)
            .add(&wi.cross(&ine.i.mul_v(wi)))
            .add(&ine.h.cross(ai));
        n.push(ni);
        f.push(fi);
    }
    // backward pass
    let mut tau_joint: Vec<S> = vec![S::zero(); nb];
    for i in (0..nb).rev() {
        let b = &model.bodies[i];
        let axis = V3::from_f64(b.axis);
        let t = match b.kind {
            JointKind::Revolute => axis.dot(&n[i]),
            JointKind::Prismatic => axis.dot(&f[i]),
        };
        tau_joint[i] = t + value(&b.armature, params) * jqdd[i].clone();
        if let Some(par) = b.parent {
            let (r, p) = &pre.local[i];
            let fp = r.mul_v(&f[i]);
            let np = r.mul_v(&n[i]).add(&p.cross(&fp));
            f[par] = f[par].add(&fp);
            n[par] = n[par].add(&np);
        }
    }
    project_vector(model, &tau_joint)
}

/// `Kᵀ v` for a joint-space vector `v`.
fn project_vector<S: Scalar>(model: &Model, v: &[S]) -> Vec<S> {
    let mut out = vec![S::zero(); model.dof()];
    for (b, x) in model.bodies.iter().zip(v) {
        if let Some((c, k)) = coupling(&b.drive) {
            let term = if k == 1.0 {
                x.clone()
            } else {
                S::from_f64(k) * x.clone()
            };
            out[c] = out[c].clone() + term;
        }
    }
    out
}

/// Composite-rigid-body algorithm: the mass matrix `M(q)` (full, symmetric), armature on
/// the diagonal.
pub fn crba<S: Scalar>(model: &Model, params: &[S], q: &[S]) -> Mat<S> {
    let (jq, _, _) = joint_state(model, q, None, None);
    let pre = prepare(model, params, &jq);
    let nb = model.bodies.len();
    let mut comp = pre.inertia.clone();
    for i in (0..nb).rev() {
        if let Some(par) = model.bodies[i].parent {
            let (r, p) = &pre.local[i];
            let moved = comp[i].to_parent(r, p);
            comp[par] = comp[par].add(&moved);
        }
    }
    let mut mj = Mat::zeros(nb);
    for i in 0..nb {
        let b = &model.bodies[i];
        let axis = V3::from_f64(b.axis);
        // spatial force F = I_c S_i, expressed in frame i
        let (mut n, mut f) = match b.kind {
            JointKind::Revolute => comp[i].momentum(&axis, &V3::zero()),
            JointKind::Prismatic => comp[i].momentum(&V3::zero(), &axis),
        };
        let sdot = |kind: JointKind, ax: &V3<S>, n: &V3<S>, f: &V3<S>| match kind {
            JointKind::Revolute => ax.dot(n),
            JointKind::Prismatic => ax.dot(f),
        };
        let d = sdot(b.kind, &axis, &n, &f) + value(&b.armature, params);
        mj.set(i, i, d);
        let mut j = i;
        while let Some(par) = model.bodies[j].parent {
            let (r, p) = &pre.local[j];
            let fp = r.mul_v(&f);
            n = r.mul_v(&n).add(&p.cross(&fp));
            f = fp;
            j = par;
            let bj = &model.bodies[j];
            let e = sdot(bj.kind, &V3::from_f64(bj.axis), &n, &f);
            mj.set(i, j, e.clone());
            mj.set(j, i, e);
        }
    }
    project_matrix(model, &mj)
}

/// `Kᵀ M K` for a joint-space matrix.
fn project_matrix<S: Scalar>(model: &Model, mj: &Mat<S>) -> Mat<S> {
    let n = model.dof();
    let nb = model.bodies.len();
    let direct = model
        .bodies
        .iter()
        .all(|b| matches!(b.drive, Drive::Coordinate(_)))
        && model
            .bodies
            .iter()
            .enumerate()
            .all(|(i, b)| b.drive == Drive::Coordinate(i));
    if direct && n == nb {
        return mj.clone();
    }
    let mut out: Mat<S> = Mat::zeros(n);
    let cp: Vec<Option<(usize, f64)>> = model.bodies.iter().map(|b| coupling(&b.drive)).collect();
    for a in 0..nb {
        let Some((ca, ka)) = cp[a] else { continue };
        for b in 0..nb {
            let Some((cb, kb)) = cp[b] else { continue };
            let x = mj.get(a, b).clone();
            let k = ka * kb;
            let term = if k == 1.0 { x } else { S::from_f64(k) * x };
            let cur = out.get(ca, cb).clone();
            out.set(ca, cb, cur + term);
        }
    }
    out
}

/// Kinetic energy `T = Σ_b ½ (m v·v + 2 v·(ω × h) + ω·I ω) + Σ_j ½ J_j q̇_j²` from the
/// body velocities (a computation independent of [`crba`]).
pub fn kinetic_energy<S: Scalar>(model: &Model, params: &[S], q: &[S], qd: &[S]) -> S {
    let (jq, jqd, _) = joint_state(model, q, Some(qd), None);
    let pre = prepare(model, params, &jq);
    let mut w: Vec<V3<S>> = Vec::new();
    let mut v: Vec<V3<S>> = Vec::new();
    let mut t = S::zero();
    let half = S::from_f64(0.5);
    for (i, b) in model.bodies.iter().enumerate() {
        let (r, p) = &pre.local[i];
        let (wp, vp) = match b.parent {
            None => (V3::zero(), V3::zero()),
            Some(par) => (w[par].clone(), v[par].clone()),
        };
        let axis = V3::from_f64(b.axis);
        let wc = r.tr_mul_v(&wp);
        let vc = r.tr_mul_v(&vp.add(&wp.cross(p)));
        let (wi, vi) = match b.kind {
            JointKind::Revolute => (wc.add(&axis.scale(&jqd[i])), vc),
            JointKind::Prismatic => (wc, vc.add(&axis.scale(&jqd[i]))),
        };
        let ine = &pre.inertia[i];
        let e = ine.m.clone() * vi.dot(&vi)
            + S::from_f64(2.0) * vi.dot(&wi.cross(&ine.h))
            + wi.dot(&ine.i.mul_v(&wi));
        let rotor = value(&b.armature, params) * jqd[i].clone() * jqd[i].clone();
        t = t + half.clone() * (e + rotor);
        w.push(wi);
        v.push(vi);
    }
    t
}

/// Potential energy `V = −Σ m g·p_com` (zero with every centre of mass at the base origin).
pub fn potential_energy<S: Scalar>(model: &Model, params: &[S], q: &[S]) -> S {
    let world = forward_kinematics(model, q);
    let inertia = body_inertias(model, params);
    let g = V3::from_f64(model.gravity);
    let mut v = S::zero();
    for ((r, p), ine) in world.iter().zip(&inertia) {
        // Σ m p_com (world) = m p + R h
        let first_moment = p.scale(&ine.m).add(&r.mul_v(&ine.h));
        v = v - g.dot(&first_moment);
    }
    v
}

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

#[cfg(test)]
mod tests;
