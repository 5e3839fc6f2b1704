//! Recursive rigid-body algorithms over a kinematic tree given by constant tables: the
//! run-time half of elgen's table-driven ("rolled") form for large tree models.
//!
//! Above a size threshold elgen emits a model's constant data — per body its parent,
//! joint type and axis, fixed placement and coupling to the coordinates ([`Body`]), its
//! spatial inertia ([`Inertia`], or [`Piece`]s for inertias with runtime parameters),
//! the armature and the frames ([`Frame`]) — as `const` arrays, and its
//! [`Dynamics`](crate::Dynamics) implementation calls the functions here instead of
//! straight-line code. The algorithms are the ones elgen's derivation uses symbolically
//! (`elgen::derive`), all in body frames:
//!
//! - [`inverse_dynamics`]: the recursive Newton–Euler algorithm (also `C q̇`, `G` and
//!   `C q̇ + G` with parts of the state zero), O(n);
//! - [`mass_matrix`]: the composite-rigid-body algorithm, O(n · depth);
//! - [`coriolis_matrix`]: the Christoffel-consistent `C(q, q̇)` (`C_ij = Σ_k Γ_ijk q̇_k`,
//!   so `Ṁ − 2C` is skew-symmetric and `C q̇` equals the RNEA's) by the recursion of
//!   Echeandia & Wensing 2021 (Pinocchio's `computeCoriolisMatrix`), O(n · depth);
//! - [`kinetic_energy`], [`potential_energy`], [`frame_pose`] (the chain from the frame
//!   to the base only) and [`forward_dynamics`] (`M` and `C q̇ + G`, then
//!   [`math::cholesky_solve`](crate::math::cholesky_solve)).
//!
//! Joint quantities map to the coordinates through the coupling of [`Drive`]
//! (`q_joint = k q_i + c`, or locked): `M = Kᵀ M_joint K`, `τ = Kᵀ τ_joint`.
//!
//! Every function is generic over the number of coordinates `N` and of bodies `NB`, keeps
//! its work arrays on the stack and allocates nothing. The `*_into` variants take the
//! work arrays as slices (any number of bodies at run time) and are what the generic
//! functions call.

use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion};

use crate::dynamics::{DynamicsError, Matrix, Terms, Vector};

type V3 = [f64; 3];
type M3 = [[f64; 3]; 3];

/// Joint type of a moving joint.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Joint {
    /// Rotation about the axis.
    Revolute,
    /// Translation along the axis.
    Prismatic,
}

/// How a joint's position follows the generalized coordinates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Drive {
    /// The joint is coordinate number `i`.
    Coordinate(usize),
    /// `q_joint = multiplier · q_coordinate + offset`.
    Mimic {
        /// Coordinate followed.
        coordinate: usize,
        /// Multiplier `k`.
        multiplier: f64,
        /// Offset `c`.
        offset: f64,
    },
    /// Locked at a constant position.
    Locked(f64),
}

impl Drive {
    /// `(coordinate, multiplier)` of a joint that moves.
    #[inline]
    fn coupling(&self) -> Option<(usize, f64)> {
        match *self {
            Drive::Coordinate(i) => Some((i, 1.0)),
            Drive::Mimic {
                coordinate,
                multiplier,
                ..
            } => Some((coordinate, multiplier)),
            Drive::Locked(_) => None,
        }
    }
}

/// A moving body and the joint from its parent.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Body {
    /// Index of the parent body (smaller than this body's), `None` for the fixed base.
    pub parent: Option<usize>,
    /// Joint type.
    pub joint: Joint,
    /// Unit joint axis in the joint frame.
    pub axis: V3,
    /// Rotation of the joint's fixed placement in the parent body frame (row-major).
    pub rotation: M3,
    /// Translation of the joint's fixed placement in the parent body frame.
    pub translation: V3,
    /// How the joint follows the coordinates.
    pub drive: Drive,
}

/// Inertia of a body about its frame's origin, in its frame's axes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Inertia {
    /// Mass.
    pub mass: f64,
    /// First moment of mass `m c` (`c` the centre of mass).
    pub h: V3,
    /// Rotational inertia about the origin (symmetric, row-major).
    pub i: M3,
}

impl Inertia {
    /// The zero inertia.
    pub const ZERO: Inertia = Inertia {
        mass: 0.0,
        h: [0.0; 3],
        i: [[0.0; 3]; 3],
    };

    fn add(&self, o: &Inertia) -> Inertia {
        Inertia {
            mass: self.mass + o.mass,
            h: add(self.h, o.h),
            i: madd(&self.i, &o.i),
        }
    }

    /// This inertia, given in a child frame with rotation `r` and origin `p` in its
    /// parent, in the parent frame.
    fn in_parent(&self, r: &M3, p: &V3) -> Inertia {
        let hr = mul_v(r, &self.h);
        let mut i = congruence(r, &self.i);
        let pp = dot(p, p);
        let ph = dot(p, &hr);
        for a in 0..3 {
            for b in a..3 {
                let diag = if a == b {
                    self.mass * pp + 2.0 * ph
                } else {
                    0.0
                };
                let e = i[a][b] + diag - self.mass * p[a] * p[b] - p[a] * hr[b] - hr[a] * p[b];
                i[a][b] = e;
                i[b][a] = e;
            }
        }
        Inertia {
            mass: self.mass,
            h: add(hr, scale(p, self.mass)),
            i,
        }
    }

    /// Momentum `(I w + h × v, m v + w × h)` of the body moving with twist `(w, v)`.
    #[inline]
    fn momentum(&self, m: &(V3, V3)) -> (V3, V3) {
        let (w, v) = m;
        (
            add(mul_v(&self.i, w), cross(&self.h, v)),
            add(scale(v, self.mass), cross(w, &self.h)),
        )
    }

    /// Rate of this inertia seen from a fixed frame when the body moves with twist
    /// `(w, v)` (`V ×* I − I V×`): zero mass, first moment `w × h + m v`, rotational part
    /// `[w×] I − I [w×] + 2 (h·v) 1 − v hᵀ − h vᵀ`.
    fn rate(&self, w: &V3, v: &V3) -> Inertia {
        let h = add(cross(w, &self.h), scale(v, self.mass));
        let col = |b: usize| cross(w, &[self.i[0][b], self.i[1][b], self.i[2][b]]);
        let wi = [col(0), col(1), col(2)];
        let hv = 2.0 * dot(&self.h, v);
        let mut i = [[0.0; 3]; 3];
        for a in 0..3 {
            for b in a..3 {
                let mut e = wi[b][a] + wi[a][b] - v[a] * self.h[b] - self.h[a] * v[b];
                if a == b {
                    e += hv;
                }
                i[a][b] = e;
                i[b][a] = e;
            }
        }
        Inertia { mass: 0.0, h, i }
    }
}

/// A model quantity: a constant, or runtime parameter number `i` (a field of the
/// generated struct).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Value {
    /// A constant.
    Const(f64),
    /// Parameter number `i`.
    Param(usize),
}

impl Value {
    /// The value with parameter values `params`.
    #[inline]
    pub fn get(&self, params: &[f64]) -> f64 {
        match *self {
            Value::Const(c) => c,
            Value::Param(i) => params[i],
        }
    }
}

/// A rigid piece of a body whose inertia has runtime parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Piece {
    /// The body it belongs to.
    pub body: usize,
    /// Mass.
    pub mass: Value,
    /// Centre of mass in the body frame.
    pub com: V3,
    /// Rotation of the piece's inertial axes in the body frame (row-major).
    pub rotation: M3,
    /// Inertia about the centre of mass in the piece's axes: `[ixx, ixy, ixz, iyy, iyz,
    /// izz]`.
    pub inertia: [Value; 6],
}

/// A named frame rigidly attached to a body (or the base).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Frame {
    /// Body it is attached to, `None` for the base.
    pub body: Option<usize>,
    /// Rotation in the body frame (row-major).
    pub rotation: M3,
    /// Translation in the body frame.
    pub translation: V3,
}

/// A kinematic tree with the values of its inertial quantities: what every algorithm
/// reads. `bodies`, `inertia` and `armature` have one entry per body.
#[derive(Debug, Clone, Copy)]
pub struct Tree<'a> {
    /// The bodies in topological order (a parent before its children).
    pub bodies: &'a [Body],
    /// Inertia of each body about its origin.
    pub inertia: &'a [Inertia],
    /// Rotor inertia reflected to each joint (added to the joint-space `M`'s diagonal).
    pub armature: &'a [f64],
    /// Gravity acceleration in the base frame.
    pub gravity: V3,
}

/// Body inertias: `base` (the constant part of each body) plus the `pieces` with runtime
/// parameters `params`.
pub fn body_inertias<const NB: usize>(
    base: &[Inertia; NB],
    pieces: &[Piece],
    params: &[f64],
) -> [Inertia; NB] {
    let mut out = *base;
    for piece in pieces {
        let m = piece.mass.get(params);
        let [ixx, ixy, ixz, iyy, iyz, izz] = piece.inertia.map(|v| v.get(params));
        let ic = congruence(
            &piece.rotation,
            &[[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]],
        );
        let c = piece.com;
        let cc = dot(&c, &c);
        let mut i = [[0.0; 3]; 3];
        for (r, row) in i.iter_mut().enumerate() {
            for (k, e) in row.iter_mut().enumerate() {
                let diag = if r == k { cc } else { 0.0 };
                *e = ic[r][k] + m * (diag - c[r] * c[k]);
            }
        }
        let own = Inertia {
            mass: m,
            h: scale(&c, m),
            i,
        };
        out[piece.body] = out[piece.body].add(&own);
    }
    out
}

/// Per-body kinematic state: joint position, velocity, acceleration and the body's pose
/// in its parent (`x_parent = r x_body + p`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Joints {
    /// Joint position.
    pub q: f64,
    /// Joint velocity.
    pub qd: f64,
    /// Joint acceleration.
    pub qdd: f64,
    /// Rotation of the body in its parent.
    pub r: M3,
    /// Origin of the body in its parent.
    pub p: V3,
}

impl Joints {
    /// All zero.
    pub const ZERO: Joints = Joints {
        q: 0.0,
        qd: 0.0,
        qdd: 0.0,
        r: [[0.0; 3]; 3],
        p: [0.0; 3],
    };
}

/// Joint states and body poses in their parents from the coordinates (`qd`, `qdd`:
/// `None` for zero).
pub fn joints_into(
    tree: &Tree<'_>,
    q: &[f64],
    qd: Option<&[f64]>,
    qdd: Option<&[f64]>,
    out: &mut [Joints],
) {
    for (b, j) in tree.bodies.iter().zip(out.iter_mut()) {
        let (x, xd, xdd) = match b.drive {
            Drive::Coordinate(i) => (q[i], qd.map_or(0.0, |v| v[i]), qdd.map_or(0.0, |v| v[i])),
            Drive::Mimic {
                coordinate: i,
                multiplier: k,
                offset: c,
            } => (
                k * q[i] + c,
                qd.map_or(0.0, |v| k * v[i]),
                qdd.map_or(0.0, |v| k * v[i]),
            ),
            Drive::Locked(v) => (v, 0.0, 0.0),
        };
        let (r, p) = local_pose(b, x);
        *j = Joints {
            q: x,
            qd: xd,
            qdd: xdd,
            r,
            p,
        };
    }
}

/// Pose of body `b` in its parent at joint position `x`.
#[inline]
fn local_pose(b: &Body, x: f64) -> (M3, V3) {
    match b.joint {
        Joint::Revolute => {
            let (s, c) = crate::math::sin_cos(x);
            (
                mul(&b.rotation, &axis_rotation(&b.axis, c, s)),
                b.translation,
            )
        }
        Joint::Prismatic => (
            b.rotation,
            add(b.translation, mul_v(&b.rotation, &scale(&b.axis, x))),
        ),
    }
}

/// Rotation about the unit `axis` by the angle with cosine `c` and sine `s`.
#[inline]
fn axis_rotation(axis: &V3, c: f64, s: f64) -> M3 {
    let [x, y, z] = *axis;
    let skew = [[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]];
    let mut r = [[0.0; 3]; 3];
    for (i, row) in r.iter_mut().enumerate() {
        for (j, e) in row.iter_mut().enumerate() {
            let k = axis[i] * axis[j];
            let d = if i == j { 1.0 } else { 0.0 };
            *e = (d - k) * c + k + skew[i][j] * s;
        }
    }
    r
}

#[inline]
fn motion_axis(b: &Body) -> (V3, V3) {
    match b.joint {
        Joint::Revolute => (b.axis, [0.0; 3]),
        Joint::Prismatic => ([0.0; 3], b.axis),
    }
}

/// `S·(n, f)`: the joint's share of a spatial force.
#[inline]
fn project(b: &Body, n: &V3, f: &V3) -> f64 {
    match b.joint {
        Joint::Revolute => dot(&b.axis, n),
        Joint::Prismatic => dot(&b.axis, f),
    }
}

/// A spatial force `(n, f)` given in a child frame with rotation `r` and origin `p` in
/// its parent, in the parent frame.
#[inline]
fn force_to_parent(n: &V3, f: &V3, r: &M3, p: &V3) -> (V3, V3) {
    let fp = mul_v(r, f);
    (add(mul_v(r, n), cross(p, &fp)), fp)
}

/// Per-body work of the recursive Newton–Euler algorithm.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RneaWork {
    /// Angular velocity.
    pub w: V3,
    /// Angular acceleration.
    pub wd: V3,
    /// Linear acceleration of the origin (gravity folded in).
    pub a: V3,
    /// Moment about the origin.
    pub n: V3,
    /// Force.
    pub f: V3,
}

impl RneaWork {
    /// All zero.
    pub const ZERO: RneaWork = RneaWork {
        w: [0.0; 3],
        wd: [0.0; 3],
        a: [0.0; 3],
        n: [0.0; 3],
        f: [0.0; 3],
    };
}

/// The recursive Newton–Euler algorithm over joint states `joints`: `τ = Kᵀ τ_joint`
/// added into `tau` (length `N`, zeroed by the caller), with gravity when `gravity` is
/// true.
pub fn rnea_into(
    tree: &Tree<'_>,
    joints: &[Joints],
    gravity: bool,
    work: &mut [RneaWork],
    tau: &mut [f64],
) {
    let nb = tree.bodies.len();
    let base_a = if gravity {
        scale(&tree.gravity, -1.0)
    } else {
        [0.0; 3]
    };
    for i in 0..nb {
        let b = &tree.bodies[i];
        let js = &joints[i];
        let (wp, wdp, ap) = match b.parent {
            None => ([0.0; 3], [0.0; 3], base_a),
            Some(par) => (work[par].w, work[par].wd, work[par].a),
        };
        let p = &js.p;
        let a_origin = add(add(ap, cross(&wdp, p)), cross(&wp, &cross(&wp, p)));
        let wc = tr_mul_v(&js.r, &wp);
        let wdc = tr_mul_v(&js.r, &wdp);
        let ac = tr_mul_v(&js.r, &a_origin);
        let rel = scale(&b.axis, js.qd);
        let (w, wd, a) = match b.joint {
            Joint::Revolute => (
                add(wc, rel),
                add(add(wdc, scale(&b.axis, js.qdd)), cross(&wc, &rel)),
                ac,
            ),
            Joint::Prismatic => (
                wc,
                wdc,
                add(
                    add(ac, scale(&b.axis, js.qdd)),
                    scale(&cross(&wc, &rel), 2.0),
                ),
            ),
        };
        let ine = &tree.inertia[i];
        let f = add(
            add(scale(&a, ine.mass), cross(&wd, &ine.h)),
            cross(&w, &cross(&w, &ine.h)),
        );
        let n = add(
            add(mul_v(&ine.i, &wd), cross(&w, &mul_v(&ine.i, &w))),
            cross(&ine.h, &a),
        );
        work[i] = RneaWork { w, wd, a, n, f };
    }
    for i in (0..nb).rev() {
        let b = &tree.bodies[i];
        let RneaWork { n, f, .. } = work[i];
        if let Some((c, k)) = b.drive.coupling() {
            let t = project(b, &n, &f) + tree.armature[i] * joints[i].qdd;
            tau[c] += k * t;
        }
        if let Some(par) = b.parent {
            let (np, fp) = force_to_parent(&n, &f, &joints[i].r, &joints[i].p);
            work[par].n = add(work[par].n, np);
            work[par].f = add(work[par].f, fp);
        }
    }
}

/// Composite inertia of every body's subtree, in the body's frame, into `comp`.
fn composite_into(tree: &Tree<'_>, joints: &[Joints], comp: &mut [Inertia]) {
    comp.copy_from_slice(tree.inertia);
    for i in (0..tree.bodies.len()).rev() {
        if let Some(par) = tree.bodies[i].parent {
            let moved = comp[i].in_parent(&joints[i].r, &joints[i].p);
            comp[par] = comp[par].add(&moved);
        }
    }
}

/// The composite-rigid-body algorithm: `M = Kᵀ M_joint K` added into the column-major
/// `n × n` slice `m` (zeroed by the caller); `comp` is work.
pub fn mass_matrix_into(tree: &Tree<'_>, joints: &[Joints], comp: &mut [Inertia], m: &mut [f64]) {
    let n = (m.len() as f64).sqrt() as usize;
    composite_into(tree, joints, comp);
    let bodies = tree.bodies;
    for i in 0..bodies.len() {
        let bi = &bodies[i];
        let Some((ci, ki)) = bi.drive.coupling() else {
            continue;
        };
        let (mut fn_, mut ff) = comp[i].momentum(&motion_axis(bi));
        m[ci * n + ci] += ki * ki * (project(bi, &fn_, &ff) + tree.armature[i]);
        let mut j = i;
        while let Some(par) = bodies[j].parent {
            (fn_, ff) = force_to_parent(&fn_, &ff, &joints[j].r, &joints[j].p);
            j = par;
            let bj = &bodies[j];
            if let Some((cj, kj)) = bj.drive.coupling() {
                let e = ki * kj * project(bj, &fn_, &ff);
                m[cj * n + ci] += e;
                m[ci * n + cj] += e;
            }
        }
    }
}

/// Per-body work of the Coriolis-matrix recursion.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CoriolisWork {
    /// Composite inertia of the subtree.
    pub comp: Inertia,
    /// Rate of the composite inertia due to motion within the subtree.
    pub rate: Inertia,
    /// Body twist (angular, linear).
    pub vel: (V3, V3),
    /// Momentum of the subtree relative to the body.
    pub rel: (V3, V3),
    /// `F = I_c S`.
    pub f: (V3, V3),
    /// `Ṡ = V × S`.
    pub sd: (V3, V3),
}

impl CoriolisWork {
    /// All zero.
    pub const ZERO: CoriolisWork = CoriolisWork {
        comp: Inertia::ZERO,
        rate: Inertia::ZERO,
        vel: ([0.0; 3], [0.0; 3]),
        rel: ([0.0; 3], [0.0; 3]),
        f: ([0.0; 3], [0.0; 3]),
        sd: ([0.0; 3], [0.0; 3]),
    };
}

/// Spatial motion cross product `m × x`.
#[inline]
fn motion_cross(m: &(V3, V3), x: &(V3, V3)) -> (V3, V3) {
    (cross(&m.0, &x.0), add(cross(&m.0, &x.1), cross(&m.1, &x.0)))
}

/// Spatial cross product `m ×* x` of a motion and a force.
#[inline]
fn force_cross(m: &(V3, V3), x: &(V3, V3)) -> (V3, V3) {
    (add(cross(&m.0, &x.0), cross(&m.1, &x.1)), cross(&m.0, &x.1))
}

#[inline]
fn dot6(a: &(V3, V3), b: &(V3, V3)) -> f64 {
    dot(&a.0, &b.0) + dot(&a.1, &b.1)
}

/// The Christoffel-consistent Coriolis matrix `Kᵀ C_joint K` added into the column-major
/// `n × n` slice `c` (zeroed by the caller), by the recursion of Echeandia & Wensing
/// (J. Comput. Nonlinear Dynam. 16, 2021) in body frames, as `elgen::derive` builds it.
pub fn coriolis_matrix_into(
    tree: &Tree<'_>,
    joints: &[Joints],
    work: &mut [CoriolisWork],
    c: &mut [f64],
) {
    let n = (c.len() as f64).sqrt() as usize;
    let bodies = tree.bodies;
    let nb = bodies.len();
    for i in 0..nb {
        let b = &bodies[i];
        let js = &joints[i];
        let (wp, vp) = match b.parent {
            None => ([0.0; 3], [0.0; 3]),
            Some(par) => work[par].vel,
        };
        let wc = tr_mul_v(&js.r, &wp);
        let vc = tr_mul_v(&js.r, &add(vp, cross(&wp, &js.p)));
        let rel = scale(&b.axis, js.qd);
        let vel = match b.joint {
            Joint::Revolute => (add(wc, rel), vc),
            Joint::Prismatic => (wc, add(vc, rel)),
        };
        work[i] = CoriolisWork {
            comp: tree.inertia[i],
            rate: Inertia::ZERO,
            vel,
            rel: ([0.0; 3], [0.0; 3]),
            f: ([0.0; 3], [0.0; 3]),
            sd: motion_cross(&vel, &motion_axis(b)),
        };
    }
    for i in (0..nb).rev() {
        if let Some(par) = bodies[i].parent {
            let moved = work[i].comp.in_parent(&joints[i].r, &joints[i].p);
            work[par].comp = work[par].comp.add(&moved);
        }
    }
    for (wk, b) in work.iter_mut().zip(bodies) {
        wk.f = wk.comp.momentum(&motion_axis(b));
    }
    for ch in (0..nb).rev() {
        let Some(par) = bodies[ch].parent else {
            continue;
        };
        let (r, p) = (&joints[ch].r, &joints[ch].p);
        let s = motion_axis(&bodies[ch]);
        let qd = joints[ch].qd;
        let wk = work[ch];
        let moved = wk
            .rate
            .add(&wk.comp.rate(&scale(&s.0, qd), &scale(&s.1, qd)))
            .in_parent(r, p);
        work[par].rate = work[par].rate.add(&moved);
        let own = (
            add(wk.rel.0, scale(&wk.f.0, qd)),
            add(wk.rel.1, scale(&wk.f.1, qd)),
        );
        let (nn, ff) = force_to_parent(&own.0, &own.1, r, p);
        work[par].rel = (add(work[par].rel.0, nn), add(work[par].rel.1, ff));
    }
    for j in 0..nb {
        let bj = &bodies[j];
        let Some((cj, kj)) = bj.drive.coupling() else {
            continue;
        };
        let wk = &work[j];
        let s = motion_axis(bj);
        let isd = wk.comp.momentum(&wk.sd);
        let vxf = force_cross(&wk.vel, &wk.f);
        let ds = wk.rate.momentum(&s);
        let idot_s = (add(sub(vxf.0, isd.0), ds.0), add(sub(vxf.1, isd.1), ds.1));
        let iv = wk.comp.momentum(&wk.vel);
        let sxp = force_cross(&s, &(add(iv.0, wk.rel.0), add(iv.1, wk.rel.1)));
        let mut u = (
            add(isd.0, scale(&add(idot_s.0, sxp.0), 0.5)),
            add(isd.1, scale(&add(idot_s.1, sxp.1), 0.5)),
        );
        let mut w = (
            scale(&sub(idot_s.0, sxp.0), 0.5),
            scale(&sub(idot_s.1, sxp.1), 0.5),
        );
        let mut fj = wk.f;
        c[cj * n + cj] += kj * kj * dot6(&s, &u);
        let mut i = j;
        while let Some(par) = bodies[i].parent {
            let (r, p) = (&joints[i].r, &joints[i].p);
            u = force_to_parent(&u.0, &u.1, r, p);
            w = force_to_parent(&w.0, &w.1, r, p);
            fj = force_to_parent(&fj.0, &fj.1, r, p);
            i = par;
            let bi = &bodies[i];
            let Some((ci, ki)) = bi.drive.coupling() else {
                continue;
            };
            let si = motion_axis(bi);
            let k = ki * kj;
            // C_ij (row i, column j) and C_ji, column-major
            c[cj * n + ci] += k * dot6(&si, &u);
            c[ci * n + cj] += k * (dot6(&work[i].sd, &fj) + dot6(&si, &w));
        }
    }
}

/// Kinetic energy `Σ ½ (m v·v + 2 v·(ω × h) + ω·I ω + J q̇_joint²)`; `vel` is work.
pub fn kinetic_energy_into(tree: &Tree<'_>, joints: &[Joints], vel: &mut [(V3, V3)]) -> f64 {
    let mut t = 0.0;
    for (i, b) in tree.bodies.iter().enumerate() {
        let js = &joints[i];
        let (wp, vp) = match b.parent {
            None => ([0.0; 3], [0.0; 3]),
            Some(par) => vel[par],
        };
        let wc = tr_mul_v(&js.r, &wp);
        let vc = tr_mul_v(&js.r, &add(vp, cross(&wp, &js.p)));
        let rel = scale(&b.axis, js.qd);
        let (w, v) = match b.joint {
            Joint::Revolute => (add(wc, rel), vc),
            Joint::Prismatic => (wc, add(vc, rel)),
        };
        vel[i] = (w, v);
        let ine = &tree.inertia[i];
        let e = ine.mass * dot(&v, &v)
            + 2.0 * dot(&v, &cross(&w, &ine.h))
            + dot(&w, &mul_v(&ine.i, &w));
        t += 0.5 * (e + tree.armature[i] * js.qd * js.qd);
    }
    t
}

/// Potential energy `−Σ m g·p_com`; `world` is work (body poses in the base frame).
pub fn potential_energy_into(tree: &Tree<'_>, joints: &[Joints], world: &mut [(M3, V3)]) -> f64 {
    let mut v = 0.0;
    for (i, b) in tree.bodies.iter().enumerate() {
        let js = &joints[i];
        let pose = match b.parent {
            None => (js.r, js.p),
            Some(par) => {
                let (rw, pw) = &world[par];
                (mul(rw, &js.r), add(*pw, mul_v(rw, &js.p)))
            }
        };
        world[i] = pose;
        let ine = &tree.inertia[i];
        let first = add(scale(&pose.1, ine.mass), mul_v(&pose.0, &ine.h));
        v -= dot(&tree.gravity, &first);
    }
    v
}

/// Joint states for the generic functions.
#[inline]
fn joints<const N: usize, const NB: usize>(
    tree: &Tree<'_>,
    q: &Vector<N>,
    qd: Option<&Vector<N>>,
    qdd: Option<&Vector<N>>,
) -> [Joints; NB] {
    let mut js = [Joints::ZERO; NB];
    joints_into(
        tree,
        q.as_slice(),
        qd.map(|v| v.as_slice()),
        qdd.map(|v| v.as_slice()),
        &mut js,
    );
    js
}

fn rnea<const N: usize, const NB: usize>(
    tree: &Tree<'_>,
    q: &Vector<N>,
    qd: Option<&Vector<N>>,
    qdd: Option<&Vector<N>>,
    gravity: bool,
) -> Vector<N> {
    let js = joints::<N, NB>(tree, q, qd, qdd);
    let mut work = [RneaWork::ZERO; NB];
    let mut tau = Vector::<N>::zeros();
    rnea_into(tree, &js, gravity, &mut work, tau.as_mut_slice());
    tau
}

/// Inverse dynamics `τ = M q̈ + C q̇ + G` (recursive Newton–Euler).
pub fn inverse_dynamics<const N: usize, const NB: usize>(
    tree: &Tree<'_>,
    q: &Vector<N>,
    qd: &Vector<N>,
    qdd: &Vector<N>,
) -> Vector<N> {
    rnea::<N, NB>(tree, q, Some(qd), Some(qdd), true)
}

/// `C q̇ + G` (the recursive Newton–Euler algorithm with `q̈ = 0`).
pub fn nonlinear_effects<const N: usize, const NB: usize>(
    tree: &Tree<'_>,
    q: &Vector<N>,
    qd: &Vector<N>,
) -> Vector<N> {
    rnea::<N, NB>(tree, q, Some(qd), None, true)
}

/// `C q̇` (the recursive Newton–Euler algorithm with `q̈ = 0` and no gravity).
pub fn coriolis_times_qd<const N: usize, const NB: usize>(
    tree: &Tree<'_>,
    q: &Vector<N>,
    qd: &Vector<N>,
) -> Vector<N> {
    rnea::<N, NB>(tree, q, Some(qd), None, false)
}

/// Generalized gravity `G(q)`.
pub fn gravity<const N: usize, const NB: usize>(tree: &Tree<'_>, q: &Vector<N>) -> Vector<N> {
    rnea::<N, NB>(tree, q, None, None, true)
}

/// Mass matrix `M(q)` (composite-rigid-body algorithm), full and symmetric.
pub fn mass_matrix<const N: usize, const NB: usize>(tree: &Tree<'_>, q: &Vector<N>) -> Matrix<N> {
    let js = joints::<N, NB>(tree, q, None, None);
    let mut comp = [Inertia::ZERO; NB];
    let mut m = Matrix::<N>::zeros();
    mass_matrix_into(tree, &js, &mut comp, m.as_mut_slice());
    m
}

/// The Christoffel-consistent Coriolis matrix `C(q, q̇)`.
pub fn coriolis_matrix<const N: usize, const NB: usize>(
    tree: &Tree<'_>,
    q: &Vector<N>,
    qd: &Vector<N>,
) -> Matrix<N> {
    let js = joints::<N, NB>(tree, q, Some(qd), None);
    let mut work = [CoriolisWork::ZERO; NB];
    let mut c = Matrix::<N>::zeros();
    coriolis_matrix_into(tree, &js, &mut work, c.as_mut_slice());
    c
}

/// `M`, `C q̇` and `G` at one state (the joint transforms computed once).
pub fn terms<const N: usize, const NB: usize>(
    tree: &Tree<'_>,
    q: &Vector<N>,
    qd: &Vector<N>,
) -> Terms<N> {
    let js = joints::<N, NB>(tree, q, Some(qd), None);
    let mut comp = [Inertia::ZERO; NB];
    let mut m = Matrix::<N>::zeros();
    mass_matrix_into(tree, &js, &mut comp, m.as_mut_slice());
    let mut work = [RneaWork::ZERO; NB];
    let mut cqd = Vector::<N>::zeros();
    rnea_into(tree, &js, false, &mut work, cqd.as_mut_slice());
    let mut still = js;
    for j in &mut still {
        j.qd = 0.0;
    }
    let mut g = Vector::<N>::zeros();
    rnea_into(tree, &still, true, &mut work, g.as_mut_slice());
    Terms {
        mass_matrix: m,
        coriolis_times_qd: cqd,
        gravity: g,
    }
}

/// Forward dynamics `q̈ = M⁻¹ (τ − C q̇ − G)`: `M` and `C q̇ + G` (the joint transforms
/// computed once), then [`cholesky_solve`](crate::math::cholesky_solve).
///
/// # Errors
/// [`DynamicsError::NotPositiveDefinite`] when the factorization fails,
/// [`DynamicsError::NonFinite`] when the result is not finite.
pub fn forward_dynamics<const N: usize, const NB: usize>(
    tree: &Tree<'_>,
    q: &Vector<N>,
    qd: &Vector<N>,
    tau: &Vector<N>,
) -> Result<Vector<N>, DynamicsError> {
    let js = joints::<N, NB>(tree, q, Some(qd), None);
    let mut comp = [Inertia::ZERO; NB];
    let mut m = Matrix::<N>::zeros();
    mass_matrix_into(tree, &js, &mut comp, m.as_mut_slice());
    let mut work = [RneaWork::ZERO; NB];
    let mut nle = Vector::<N>::zeros();
    rnea_into(tree, &js, true, &mut work, nle.as_mut_slice());
    match crate::math::cholesky_solve(&mut m, tau - nle) {
        Some(a) if a.iter().all(|x| x.is_finite()) => Ok(a),
        Some(_) => Err(DynamicsError::NonFinite {
            what: "forward dynamics q̈",
        }),
        None => Err(DynamicsError::NotPositiveDefinite {
            q: q.iter().copied().collect(),
        }),
    }
}

/// Kinetic energy `T = ½ q̇ᵀ M q̇`, from the body velocities.
pub fn kinetic_energy<const N: usize, const NB: usize>(
    tree: &Tree<'_>,
    q: &Vector<N>,
    qd: &Vector<N>,
) -> f64 {
    let js = joints::<N, NB>(tree, q, Some(qd), None);
    let mut vel = [([0.0; 3], [0.0; 3]); NB];
    kinetic_energy_into(tree, &js, &mut vel)
}

/// Potential energy `V = −Σ m g·p_com`.
pub fn potential_energy<const N: usize, const NB: usize>(tree: &Tree<'_>, q: &Vector<N>) -> f64 {
    let js = joints::<N, NB>(tree, q, None, None);
    let mut world = [([[0.0; 3]; 3], [0.0; 3]); NB];
    potential_energy_into(tree, &js, &mut world)
}

/// The pose of `frame` in the base frame at coordinates `q` (only the bodies between the
/// frame and the base are visited), as `(rotation, translation)`.
pub fn frame_transform(bodies: &[Body], frame: &Frame, q: &[f64]) -> (M3, V3) {
    let (mut r, mut p) = (frame.rotation, frame.translation);
    let mut at = frame.body;
    while let Some(b) = at {
        let body = &bodies[b];
        let x = match body.drive {
            Drive::Coordinate(i) => q[i],
            Drive::Mimic {
                coordinate,
                multiplier,
                offset,
            } => multiplier * q[coordinate] + offset,
            Drive::Locked(v) => v,
        };
        let (rl, pl) = local_pose(body, x);
        p = add(pl, mul_v(&rl, &p));
        r = mul(&rl, &r);
        at = body.parent;
    }
    (r, p)
}

/// Pose of frame number `frame` of `frames` in the base frame, `None` if there is no such
/// frame.
pub fn frame_pose<const N: usize>(
    bodies: &[Body],
    frames: &[Frame],
    frame: usize,
    q: &Vector<N>,
) -> Option<Isometry3<f64>> {
    let f = frames.get(frame)?;
    let (r, p) = frame_transform(bodies, f, q.as_slice());
    let rotation = Rotation3::from_matrix_unchecked(Matrix3::new(
        r[0][0], r[0][1], r[0][2], r[1][0], r[1][1], r[1][2], r[2][0], r[2][1], r[2][2],
    ));
    Some(Isometry3::from_parts(
        Translation3::new(p[0], p[1], p[2]),
        UnitQuaternion::from_rotation_matrix(&rotation),
    ))
}

#[inline]
fn add(a: V3, b: V3) -> V3 {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

#[inline]
fn sub(a: V3, b: V3) -> V3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

#[inline]
fn scale(a: &V3, s: f64) -> V3 {
    [a[0] * s, a[1] * s, a[2] * s]
}

#[inline]
fn dot(a: &V3, b: &V3) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

#[inline]
fn cross(a: &V3, b: &V3) -> V3 {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

#[inline]
fn mul_v(m: &M3, v: &V3) -> V3 {
    [dot(&m[0], v), dot(&m[1], v), dot(&m[2], v)]
}

#[inline]
fn tr_mul_v(m: &M3, v: &V3) -> V3 {
    let mut out = [0.0; 3];
    for (i, o) in out.iter_mut().enumerate() {
        *o = m[0][i] * v[0] + m[1][i] * v[1] + m[2][i] * v[2];
    }
    out
}

#[inline]
fn mul(a: &M3, b: &M3) -> M3 {
    let mut out = [[0.0; 3]; 3];
    for (i, row) in out.iter_mut().enumerate() {
        for (j, e) in row.iter_mut().enumerate() {
            *e = a[i][0] * b[0][j] + a[i][1] * b[1][j] + a[i][2] * b[2][j];
        }
    }
    out
}

#[inline]
fn madd(a: &M3, b: &M3) -> M3 {
    let mut out = *a;
    for (row, rb) in out.iter_mut().zip(b) {
        for (e, x) in row.iter_mut().zip(rb) {
            *e += x;
        }
    }
    out
}

/// `r s rᵀ` for a symmetric `s`.
#[inline]
fn congruence(r: &M3, s: &M3) -> M3 {
    let rs = mul(r, s);
    let mut out = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in i..3 {
            let e = dot(&rs[i], &r[j]);
            out[i][j] = e;
            out[j][i] = e;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A planar two-link arm (unit masses at the link ends, unit lengths, rotation about
    /// z, gravity along −y): `M` and `G` in closed form.
    #[test]
    fn two_link_closed_form() {
        let link = |parent: Option<usize>, x: f64| Body {
            parent,
            joint: Joint::Revolute,
            axis: [0.0, 0.0, 1.0],
            rotation: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
            translation: [x, 0.0, 0.0],
            drive: Drive::Coordinate(parent.map_or(0, |p| p + 1)),
        };
        let bodies = [link(None, 0.0), link(Some(0), 1.0)];
        let point = Inertia {
            mass: 1.0,
            h: [1.0, 0.0, 0.0],
            i: [[0.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
        };
        let tree = Tree {
            bodies: &bodies,
            inertia: &[point, point],
            armature: &[0.0, 0.0],
            gravity: [0.0, -9.81, 0.0],
        };
        let q = Vector::<2>::new(0.3, -0.7);
        let m = mass_matrix::<2, 2>(&tree, &q);
        let c2 = q[1].cos();
        let want = [[3.0 + 2.0 * c2, 1.0 + c2], [1.0 + c2, 1.0]];
        for i in 0..2 {
            for j in 0..2 {
                assert!((m[(i, j)] - want[i][j]).abs() < 1e-14, "{m}");
            }
        }
        let g = gravity::<2, 2>(&tree, &q);
        let g1 = 9.81 * (q[0] + q[1]).cos();
        assert!((g[0] - (2.0 * 9.81 * q[0].cos() + g1)).abs() < 1e-13);
        assert!((g[1] - g1).abs() < 1e-13);
        // C q̇ from the matrix equals the RNEA's
        let qd = Vector::<2>::new(1.1, -0.4);
        let c = coriolis_matrix::<2, 2>(&tree, &q, &qd);
        let cqd = coriolis_times_qd::<2, 2>(&tree, &q, &qd);
        assert!((c * qd - cqd).norm() < 1e-13);
    }
}
