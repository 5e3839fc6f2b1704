//! Geometric barriers (`[[shape]]`, `[[obstacle]]`, `[[avoid]]`, `[[self_collision]]`),
//! on the Panda and on a small hand-written chain (`tests/geometry/chain.urdf`):
//!
//! - every row's `h` against an independent numeric computation from the numeric forward
//!   kinematics, `∇h` against central differences of it, the curvature `q̇ᵀ∇²h q̇` against
//!   second differences along `q + t q̇`;
//! - conservativeness: wherever every row of a pair has `h ≥ 0`, the exact distance of the
//!   two solids (point–segment, segment–segment and point/segment–box distances computed
//!   here) is at least the margin — at random states and at states on the boundary of the
//!   rows' safe set;
//! - the box bound: containment and its worst gap;
//! - schema errors at their file and line;
//! - a generated controller crate with geometric barriers builds without warnings.

mod common;
use common::Succeeds;

use std::path::{Path, PathBuf};
use std::process::Command;

use elgen::barrier::geometry::{GeometryRow, Target};
use elgen::barrier::{derive_barriers, BarrierRoots, RelativeDegree, SymbolicBarriers};
use elgen::derive::frame_poses;
use elgen::derive::spatial::{M3, V3};
use elgen::description::Description;
use elgen::model::options::ModelOptions;
use elgen::model::Model;
use elgen::sym::Env;

type P3 = [f64; 3];

fn data() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/geometry")
}

fn load(path: &Path) -> Model {
    elgen::load_model(path, &ModelOptions::default()).unwrap().0
}

/// Deterministic pseudo-random numbers in [0, 1).
struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
    /// A state inside the joint limits.
    fn state(&mut self, model: &Model) -> Vec<f64> {
        model
            .coordinates
            .iter()
            .map(|c| {
                let lo = c.limits.lower.unwrap_or(-3.0);
                let up = c.limits.upper.unwrap_or(3.0);
                lo + (up - lo) * self.next()
            })
            .collect()
    }
}

// ---- the test's own geometry (independent of elgen::barrier::geometry) ----

#[derive(Clone)]
enum Solid {
    Sphere {
        link: &'static str,
        c: P3,
        r: f64,
    },
    Capsule {
        link: &'static str,
        a: P3,
        b: P3,
        r: f64,
    },
}

#[derive(Clone)]
enum Obst {
    Sphere {
        c: P3,
        r: f64,
    },
    Plane {
        p: P3,
        n: P3,
    },
    Box {
        c: P3,
        half: P3,
        rpy: P3,
        exponent: i32,
    },
}

struct Scene {
    shapes: Vec<(&'static str, Solid)>,
    obstacles: Vec<(&'static str, Obst)>,
    /// shapes, obstacles, margin, tolerance
    avoid: Vec<(Vec<&'static str>, Vec<&'static str>, f64, f64)>,
    /// pairs, margin, tolerance
    selfc: Vec<(Vec<[&'static str; 2]>, f64, f64)>,
}

fn v(p: P3) -> String {
    format!("[{:?}, {:?}, {:?}]", p[0], p[1], p[2])
}

impl Scene {
    fn toml(&self) -> String {
        let mut s = String::new();
        for (name, solid) in &self.shapes {
            match solid {
                Solid::Sphere { link, c, r } => s.push_str(&format!(
                    "[[shape]]\nname = \"{name}\"\nlink = \"{link}\"\nsphere = {{ center = {}, radius = {r:?} }}\n\n",
                    v(*c)
                )),
                Solid::Capsule { link, a, b, r } => s.push_str(&format!(
                    "[[shape]]\nname = \"{name}\"\nlink = \"{link}\"\ncapsule = {{ a = {}, b = {}, radius = {r:?} }}\n\n",
                    v(*a),
                    v(*b)
                )),
            }
        }
        for (name, o) in &self.obstacles {
            let body = match o {
                Obst::Sphere { c, r } => {
                    format!("sphere = {{ center = {}, radius = {r:?} }}", v(*c))
                }
                Obst::Plane { p, n } => {
                    format!("plane = {{ point = {}, normal = {} }}", v(*p), v(*n))
                }
                Obst::Box {
                    c,
                    half,
                    rpy,
                    exponent,
                } => format!(
                    "box = {{ center = {}, half_extents = {}, rpy = {}, exponent = {exponent} }}",
                    v(*c),
                    v(*half),
                    v(*rpy)
                ),
            };
            s.push_str(&format!("[[obstacle]]\nname = \"{name}\"\n{body}\n\n"));
        }
        let list = |v: &[&str]| {
            v.iter()
                .map(|x| format!("\"{x}\""))
                .collect::<Vec<_>>()
                .join(", ")
        };
        for (shapes, obstacles, margin, tol) in &self.avoid {
            s.push_str(&format!(
                "[[avoid]]\nshapes = [{}]\nobstacles = [{}]\nmargin = {margin:?}\ntolerance = {tol:?}\n\n",
                list(shapes),
                list(obstacles)
            ));
        }
        for (pairs, margin, tol) in &self.selfc {
            let p: Vec<String> = pairs
                .iter()
                .map(|[a, b]| format!("[\"{a}\", \"{b}\"]"))
                .collect();
            s.push_str(&format!(
                "[[self_collision]]\npairs = [{}]\nmargin = {margin:?}\ntolerance = {tol:?}\n\n",
                p.join(", ")
            ));
        }
        s
    }

    fn shape(&self, name: &str) -> &Solid {
        &self.shapes.iter().find(|(n, _)| *n == name).unwrap().1
    }
    fn obstacle(&self, name: &str) -> &Obst {
        &self.obstacles.iter().find(|(n, _)| *n == name).unwrap().1
    }
}

fn sub(a: P3, b: P3) -> P3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
fn add(a: P3, b: P3) -> P3 {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}
fn scale(a: P3, s: f64) -> P3 {
    [a[0] * s, a[1] * s, a[2] * s]
}
fn dot(a: P3, b: P3) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
fn len(a: P3) -> f64 {
    dot(a, a).sqrt()
}
fn lerp(a: P3, b: P3, t: f64) -> P3 {
    add(a, scale(sub(b, a), t))
}

/// `Rz(y) Ry(p) Rx(r)`, from the three elementary rotations.
fn rpy_matrix(rpy: P3) -> [[f64; 3]; 3] {
    let mul = |a: [[f64; 3]; 3], b: [[f64; 3]; 3]| {
        let mut m = [[0.0; 3]; 3];
        for i in 0..3 {
            for j in 0..3 {
                m[i][j] = (0..3).map(|k| a[i][k] * b[k][j]).sum();
            }
        }
        m
    };
    let (sr, cr) = rpy[0].sin_cos();
    let (sp, cp) = rpy[1].sin_cos();
    let (sy, cy) = rpy[2].sin_cos();
    let rx = [[1.0, 0.0, 0.0], [0.0, cr, -sr], [0.0, sr, cr]];
    let ry = [[cp, 0.0, sp], [0.0, 1.0, 0.0], [-sp, 0.0, cp]];
    let rz = [[cy, -sy, 0.0], [sy, cy, 0.0], [0.0, 0.0, 1.0]];
    mul(rz, mul(ry, rx))
}

/// Box-local coordinates of a base-frame point.
fn to_box(p: P3, c: P3, rpy: P3) -> P3 {
    let r = rpy_matrix(rpy);
    let d = sub(p, c);
    [0, 1, 2].map(|j| (0..3).map(|i| r[i][j] * d[i]).sum())
}

/// Where a link's point is in the base frame, from the numeric forward kinematics.
fn world(model: &Model, poses: &[(M3<f64>, V3<f64>)], link: &str, p: P3) -> P3 {
    let (r, o) = &poses[model.frame_index(link).unwrap()];
    [0, 1, 2].map(|i| (0..3).map(|j| r.0[i][j] * p[j]).sum::<f64>() + o.0[i])
}

/// The test's covering of a capsule: k = 1 + ⌈L / (2√(2rt + t²))⌉ (at least 2) spheres
/// at a + j/(k−1)(b − a), radius √(r² + (L/(2(k−1)))²).
fn covering(a: P3, b: P3, r: f64, t: f64) -> (Vec<P3>, f64) {
    let l = len(sub(b, a));
    let k = ((l / (2.0 * (2.0 * r * t + t * t).sqrt())).ceil() as usize + 1).max(2);
    let c = (0..k)
        .map(|j| lerp(a, b, j as f64 / (k - 1) as f64))
        .collect();
    (c, (r * r + (l / (2.0 * (k - 1) as f64)).powi(2)).sqrt())
}

/// The superquadric bound of a point at box-local `x`, half-extents `half`, clearance `rho`.
fn box_h(x: P3, half: P3, rho: f64, p: i32) -> f64 {
    let a = half.map(|h| h + rho);
    let s: f64 = (0..3).map(|i| (x[i] / a[i]).powi(p)).sum();
    let m = a[0].min(a[1]).min(a[2]);
    m * (s.powf(1.0 / p as f64) - 3f64.powf(1.0 / p as f64))
}

/// A reference row: its name and `h(q)` from the numeric forward kinematics.
type RefRow<'a> = (String, Box<dyn Fn(&[f64]) -> f64 + 'a>);

/// The rows the scene must generate, in order, with independent `h`.
fn reference_rows<'a>(model: &'a Model, scene: &'a Scene) -> Vec<RefRow<'a>> {
    let mut out: Vec<RefRow<'a>> = Vec::new();
    let fk = move |q: &[f64]| frame_poses::<f64>(model, q);
    // (link, local centre, radius) of each ball of a solid
    let balls = |solid: &Solid, t: f64| -> Vec<(&'static str, P3, f64)> {
        match solid {
            Solid::Sphere { link, c, r } => vec![(*link, *c, *r)],
            Solid::Capsule { link, a, b, r } => {
                let (c, rr) = covering(*a, *b, *r, t);
                c.into_iter().map(|c| (*link, c, rr)).collect()
            }
        }
    };
    for (shapes, obstacles, margin, tol) in &scene.avoid {
        let m = *margin;
        for s in shapes {
            for o in obstacles {
                let solid = scene.shape(s);
                let obst = scene.obstacle(o).clone();
                let rows: Vec<(String, &'static str, P3, f64)> = match (&obst, solid) {
                    (Obst::Plane { .. }, Solid::Capsule { link, a, b, r }) => {
                        vec![("a".into(), *link, *a, *r), ("b".into(), *link, *b, *r)]
                    }
                    _ => balls(solid, *tol)
                        .into_iter()
                        .enumerate()
                        .map(|(j, (l, c, r))| ((j + 1).to_string(), l, c, r))
                        .collect(),
                };
                let multi = rows.len() > 1;
                for (suffix, link, c, r) in rows {
                    let name = if multi {
                        format!("avoid_{s}_{o}_{suffix}")
                    } else {
                        format!("avoid_{s}_{o}")
                    };
                    let obst = obst.clone();
                    out.push((
                        name,
                        Box::new(move |q: &[f64]| {
                            let p = world(model, &fk(q), link, c);
                            match &obst {
                                Obst::Sphere { c: oc, r: or } => len(sub(p, *oc)) - r - or - m,
                                Obst::Plane { p: p0, n } => {
                                    dot(scale(*n, 1.0 / len(*n)), sub(p, *p0)) - r - m
                                }
                                Obst::Box {
                                    c: bc,
                                    half,
                                    rpy,
                                    exponent,
                                } => box_h(to_box(p, *bc, *rpy), *half, r + m, *exponent),
                            }
                        }),
                    ));
                }
            }
        }
    }
    for (pairs, margin, tol) in &scene.selfc {
        let m = *margin;
        for [s1, s2] in pairs {
            let (b1, b2) = (balls(scene.shape(s1), *tol), balls(scene.shape(s2), *tol));
            for (i, (l1, c1, r1)) in b1.iter().copied().enumerate() {
                for (j, (l2, c2, r2)) in b2.iter().copied().enumerate() {
                    let suffix = match (b1.len() > 1, b2.len() > 1) {
                        (false, false) => String::new(),
                        (true, false) => format!("_{}", i + 1),
                        (false, true) => format!("_{}", j + 1),
                        (true, true) => format!("_{}x{}", i + 1, j + 1),
                    };
                    out.push((
                        format!("self_{s1}_{s2}{suffix}"),
                        Box::new(move |q: &[f64]| {
                            let poses = fk(q);
                            len(sub(
                                world(model, &poses, l1, c1),
                                world(model, &poses, l2, c2),
                            )) - r1
                                - r2
                                - m
                        }),
                    ));
                }
            }
        }
    }
    out
}

fn derive(model: &Model, scene: &Scene) -> SymbolicBarriers {
    let d = Description::from_str(&scene.toml(), Path::new("scene.elgen.toml")).unwrap();
    let specs = elgen::barrier::specs(&d, model).unwrap();
    derive_barriers(model, &specs).unwrap()
}

fn terms(sb: &SymbolicBarriers, k: usize, q: &[f64], qd: &[f64]) -> (f64, Vec<f64>, f64) {
    let BarrierRoots::Position {
        h,
        gradient,
        curvature,
    } = &sb.barriers[k].roots
    else {
        panic!("position barrier")
    };
    let mut roots = vec![*h, *curvature];
    roots.extend(gradient);
    let v = sb.graph.eval(
        &roots,
        &Env {
            q,
            qd,
            ..Env::default()
        },
    );
    (v[0], v[2..].to_vec(), v[1])
}

/// Every row of `scene` on `model` at `count` random states (q inside the limits,
/// |q̇_i| ≤ 1.5):
/// - the names and their order are the reference's;
/// - h equals the reference to 1e-12 (a few dozen flops of O(1) values);
/// - ∇h against central differences of the reference, step ε = 1e-6: error
///   ε²/6 |∂³h/∂q_i³| (truncation) + ~2·1e-16 |h|/ε (round-off, ~2e-10 for |h| ≤ 1), so the
///   tolerance 1e-8 holds while the third derivative along a coordinate stays below 6e4
///   (the superquadric's is largest near a box's edges, O(p³/A³) times the Jacobian's cube);
/// - the curvature against Richardson's second difference along q + t q̇ with ε = 1e-3,
///   (4 D(ε/2) − D(ε))/3, D(ε) = (h(q + εq̇) − 2h(q) + h(q − εq̇))/ε²: error
///   ε⁴/360 |d⁶h/dt⁶| (truncation) + (16/3)·4·1e-16 |h|/ε² (round-off, ~2e-9), so the
///   tolerance 1e-6 · max(1, ‖q̇‖²) holds while the sixth derivative along q̇ stays below
///   3e8.
fn check_rows(model: &Model, scene: &Scene, count: usize, seed: u64) -> usize {
    let sb = derive(model, scene);
    let reference = reference_rows(model, scene);
    let names: Vec<&str> = sb.barriers.iter().map(|b| b.spec.name.as_str()).collect();
    let expected: Vec<&str> = reference.iter().map(|(n, _)| n.as_str()).collect();
    assert_eq!(names, expected);
    let n = model.dof();
    let mut rng = Lcg(seed);
    for (k, (name, h_ref)) in reference.iter().enumerate() {
        assert_eq!(sb.barriers[k].relative_degree, RelativeDegree::Two);
        assert!(sb.barriers[k].warnings.is_empty());
        for _ in 0..count {
            let q = rng.state(model);
            let qd: Vec<f64> = (0..n).map(|_| 3.0 * rng.next() - 1.5).collect();
            let (h, grad, curv) = terms(&sb, k, &q, &qd);
            assert!(
                (h - h_ref(&q)).abs() < 1e-12,
                "{name}: h {h} vs {} at {q:?}",
                h_ref(&q)
            );
            let eps = 1e-6;
            for i in 0..n {
                let (mut a, mut b) = (q.clone(), q.clone());
                a[i] += eps;
                b[i] -= eps;
                let fd = (h_ref(&a) - h_ref(&b)) / (2.0 * eps);
                assert!(
                    (grad[i] - fd).abs() < 1e-8,
                    "{name}: ∂h/∂q{} = {} vs fd {fd} at {q:?}",
                    i + 1,
                    grad[i]
                );
            }
            let along =
                |t: f64| -> Vec<f64> { q.iter().zip(&qd).map(|(x, v)| x + t * v).collect() };
            let d2 = |e: f64| (h_ref(&along(e)) - 2.0 * h_ref(&q) + h_ref(&along(-e))) / (e * e);
            let eps = 1e-3;
            let fd2 = (4.0 * d2(eps / 2.0) - d2(eps)) / 3.0;
            let qd2: f64 = qd.iter().map(|v| v * v).sum();
            assert!(
                (curv - fd2).abs() < 1e-6 * qd2.max(1.0),
                "{name}: curvature {curv} vs fd {fd2} at q = {q:?}, qd = {qd:?}"
            );
        }
    }
    sb.barriers.len()
}

fn chain_scene() -> Scene {
    Scene {
        shapes: vec![
            (
                "hand",
                Solid::Sphere {
                    link: "tip",
                    c: [0.0, 0.0, 0.0],
                    r: 0.05,
                },
            ),
            (
                "upper",
                Solid::Capsule {
                    link: "upper_arm",
                    a: [0.05, 0.0, 0.0],
                    b: [0.33, 0.0, 0.0],
                    r: 0.04,
                },
            ),
            (
                "fore",
                Solid::Capsule {
                    link: "forearm",
                    a: [0.08, 0.0, 0.0],
                    b: [0.3, 0.0, 0.0],
                    r: 0.035,
                },
            ),
            (
                "post",
                Solid::Capsule {
                    link: "turret",
                    a: [0.0, 0.0, 0.0],
                    b: [0.0, 0.0, 0.15],
                    r: 0.05,
                },
            ),
        ],
        obstacles: vec![
            (
                "ball",
                Obst::Sphere {
                    c: [0.4, 0.2, 0.5],
                    r: 0.1,
                },
            ),
            (
                "floor",
                Obst::Plane {
                    p: [0.0, 0.0, 0.05],
                    n: [0.0, 0.3, 2.0],
                },
            ),
            (
                "crate",
                Obst::Box {
                    c: [0.5, -0.3, 0.15],
                    half: [0.15, 0.1, 0.15],
                    rpy: [0.1, -0.2, 0.4],
                    exponent: 8,
                },
            ),
        ],
        avoid: vec![(
            vec!["hand", "fore"],
            vec!["ball", "floor", "crate"],
            0.02,
            0.01,
        )],
        selfc: vec![(
            vec![["post", "fore"], ["hand", "post"], ["upper", "fore"]],
            0.01,
            0.01,
        )],
    }
}

fn panda_scene() -> Scene {
    Scene {
        shapes: vec![
            (
                "hand",
                Solid::Sphere {
                    link: "panda_hand",
                    c: [0.0, 0.0, 0.05],
                    r: 0.07,
                },
            ),
            (
                "forearm",
                Solid::Capsule {
                    link: "panda_link5",
                    a: [0.0, 0.0, -0.28],
                    b: [0.0, 0.0, -0.05],
                    r: 0.06,
                },
            ),
            (
                "upper",
                Solid::Capsule {
                    link: "panda_link2",
                    a: [0.0, -0.06, 0.0],
                    b: [0.0, -0.25, 0.0],
                    r: 0.06,
                },
            ),
            (
                "shoulder",
                Solid::Capsule {
                    link: "panda_link1",
                    a: [0.0, 0.0, -0.3],
                    b: [0.0, 0.0, 0.05],
                    r: 0.09,
                },
            ),
        ],
        obstacles: vec![
            (
                "ball",
                Obst::Sphere {
                    c: [0.5, 0.0, 0.3],
                    r: 0.1,
                },
            ),
            (
                "table",
                Obst::Plane {
                    p: [0.0, 0.0, 0.1],
                    n: [0.0, 0.0, 1.0],
                },
            ),
            (
                "shelf",
                Obst::Box {
                    c: [0.4, 0.4, 0.4],
                    half: [0.2, 0.1, 0.05],
                    rpy: [0.0, 0.0, 0.5],
                    exponent: 16,
                },
            ),
        ],
        avoid: vec![(
            vec!["hand", "forearm"],
            vec!["ball", "table", "shelf"],
            0.02,
            0.015,
        )],
        selfc: vec![(
            vec![
                ["hand", "shoulder"],
                ["forearm", "shoulder"],
                ["hand", "upper"],
            ],
            0.01,
            0.01,
        )],
    }
}

#[test]
fn chain_rows_against_numeric_kinematics_and_finite_differences() {
    let model = load(&data().join("chain.urdf"));
    let rows = check_rows(&model, &chain_scene(), 20, 7);
    // hand: 3 rows; fore (k = 5 at r = 0.035, t = 0.01): ball 5, floor 2, crate 5;
    // post (k = 4) × fore 5 = 20, hand × post 4, upper (k = 6) × fore 5 = 30
    assert_eq!(rows, 3 + 5 + 2 + 5 + 20 + 4 + 30);
}

#[test]
fn panda_rows_against_numeric_kinematics_and_finite_differences() {
    let model = load(&elgen_robots().join("panda.urdf"));
    let rows = check_rows(&model, &panda_scene(), 6, 11);
    // hand: 3 rows; forearm (k = 4 at r = 0.06, t = 0.015): ball 4, table 2, shelf 4;
    // hand × shoulder (k = 6 at r = 0.09, t = 0.01) 6, forearm (k = 5 at t = 0.01) ×
    // shoulder 30, hand × upper (k = 4) 4
    assert_eq!(rows, 3 + 4 + 2 + 4 + 6 + 30 + 4);
}

fn elgen_robots() -> PathBuf {
    common::robots()
}

// ---- exact distances ----

fn clamp01(t: f64) -> f64 {
    t.clamp(0.0, 1.0)
}

fn point_segment(p: P3, a: P3, b: P3) -> f64 {
    let d = sub(b, a);
    let dd = dot(d, d);
    let t = if dd == 0.0 {
        0.0
    } else {
        clamp01(dot(sub(p, a), d) / dd)
    };
    len(sub(p, lerp(a, b, t)))
}

/// Minimum of a convex function on [0, 1] (ternary search to 1e-15).
fn min_convex(f: impl Fn(f64) -> f64) -> f64 {
    let (mut lo, mut hi) = (0.0f64, 1.0f64);
    for _ in 0..90 {
        let m1 = lo + (hi - lo) / 3.0;
        let m2 = hi - (hi - lo) / 3.0;
        if f(m1) <= f(m2) {
            hi = m2;
        } else {
            lo = m1;
        }
    }
    f(0.0).min(f(1.0)).min(f(0.5 * (lo + hi)))
}

fn segment_segment(a: P3, b: P3, c: P3, d: P3) -> f64 {
    min_convex(|s| point_segment(lerp(a, b, s), c, d))
}

fn point_box(x: P3, half: P3) -> f64 {
    len([0, 1, 2].map(|i| (x[i].abs() - half[i]).max(0.0)))
}

/// The core (point or segment, base frame) and radius of a shape at `q`.
enum Core {
    Point(P3),
    Segment(P3, P3),
}

fn core(model: &Model, poses: &[(M3<f64>, V3<f64>)], s: &Solid) -> (Core, f64) {
    match s {
        Solid::Sphere { link, c, r } => (Core::Point(world(model, poses, link, *c)), *r),
        Solid::Capsule { link, a, b, r } => (
            Core::Segment(world(model, poses, link, *a), world(model, poses, link, *b)),
            *r,
        ),
    }
}

/// The exact distance between a shape and an obstacle (negative: penetration, for spheres
/// and planes; 0 − radii for boxes).
fn exact_obstacle(core: &Core, r: f64, o: &Obst) -> f64 {
    let (a, b) = match core {
        Core::Point(p) => (*p, *p),
        Core::Segment(a, b) => (*a, *b),
    };
    match o {
        Obst::Sphere { c, r: or } => point_segment(*c, a, b) - r - or,
        Obst::Plane { p, n } => {
            let n = scale(*n, 1.0 / len(*n));
            dot(n, sub(a, *p)).min(dot(n, sub(b, *p))) - r
        }
        Obst::Box { c, half, rpy, .. } => {
            min_convex(|t| point_box(to_box(lerp(a, b, t), *c, *rpy), *half)) - r
        }
    }
}

fn exact_pair(c1: &Core, r1: f64, c2: &Core, r2: f64) -> f64 {
    let seg = |c: &Core| match c {
        Core::Point(p) => (*p, *p),
        Core::Segment(a, b) => (*a, *b),
    };
    let ((a, b), (c, d)) = (seg(c1), seg(c2));
    segment_segment(a, b, c, d) - r1 - r2
}

/// Each pair of the scene: (rows' prefix, exact clearance at q, margin, the most the rows
/// may add to the margin where one of them is 0 — `None` for boxes, whose bound is
/// checked on its own).
///
/// Where a covering row is 0 the ball's centre (on the capsule's axis) is `R + ρ'` from the
/// target, so the exact clearance is at most `R − r ≤ tolerance` beyond the margin per
/// covered capsule; sphere and plane rows are exact (0 beyond).
type Pair<'a> = (String, Box<dyn Fn(&[f64]) -> f64 + 'a>, f64, Option<f64>);

fn capsules(s: &[&Solid]) -> f64 {
    s.iter()
        .filter(|s| matches!(s, Solid::Capsule { .. }))
        .count() as f64
}

fn pairs<'a>(model: &'a Model, scene: &'a Scene) -> Vec<Pair<'a>> {
    let mut out: Vec<Pair<'a>> = Vec::new();
    for (shapes, obstacles, margin, tol) in &scene.avoid {
        for s in shapes {
            for o in obstacles {
                let (solid, obst) = (scene.shape(s), scene.obstacle(o));
                let gap = match obst {
                    Obst::Box { .. } => None,
                    Obst::Plane { .. } => Some(0.0),
                    Obst::Sphere { .. } => Some(capsules(&[solid]) * tol),
                };
                out.push((
                    format!("avoid_{s}_{o}"),
                    Box::new(move |q: &[f64]| {
                        let poses = frame_poses::<f64>(model, q);
                        let (c, r) = core(model, &poses, solid);
                        exact_obstacle(&c, r, obst)
                    }),
                    *margin,
                    gap,
                ));
            }
        }
    }
    for (list, margin, tol) in &scene.selfc {
        for [s1, s2] in list {
            let (a, b) = (scene.shape(s1), scene.shape(s2));
            out.push((
                format!("self_{s1}_{s2}"),
                Box::new(move |q: &[f64]| {
                    let poses = frame_poses::<f64>(model, q);
                    let ((c1, r1), (c2, r2)) = (core(model, &poses, a), core(model, &poses, b));
                    exact_pair(&c1, r1, &c2, r2)
                }),
                *margin,
                Some(capsules(&[a, b]) * tol),
            ));
        }
    }
    out
}

/// `h ≥ 0` for every row of a pair ⇒ exact clearance ≥ margin (to 1e-12), at `count`
/// random states and at boundary states: bisection (60 steps) along the segment between a
/// random state whose rows are all positive and one with a negative row, to the last state
/// on the safe side. Returns, per pair, the range of exact clearance − margin at the
/// boundary states (how conservative the rows are there).
fn check_conservative(
    model: &Model,
    scene: &Scene,
    count: usize,
    seed: u64,
) -> Vec<(String, f64, f64)> {
    let sb = derive(model, scene);
    let mut rng = Lcg(seed);
    let mut report = Vec::new();
    for (prefix, exact, margin, gap) in pairs(model, scene) {
        let rows: Vec<usize> = sb
            .barriers
            .iter()
            .enumerate()
            .filter(|(_, b)| {
                b.spec.name == prefix || b.spec.name.starts_with(&format!("{prefix}_"))
            })
            .map(|(k, _)| k)
            .collect();
        assert!(!rows.is_empty(), "{prefix}");
        let roots: Vec<_> = rows.iter().map(|&k| sb.barriers[k].roots.h()).collect();
        let min_h = |q: &[f64]| {
            sb.graph
                .eval(
                    &roots,
                    &Env {
                        q,
                        ..Env::default()
                    },
                )
                .into_iter()
                .fold(f64::INFINITY, f64::min)
        };
        let (mut safe, mut unsafe_) = (Vec::new(), Vec::new());
        for _ in 0..count {
            let q = rng.state(model);
            if min_h(&q) >= 0.0 {
                let e = exact(&q);
                assert!(
                    e >= margin - 1e-12,
                    "{prefix}: rows ≥ 0 but clearance {e} < margin {margin} at {q:?}"
                );
                safe.push(q);
            } else {
                unsafe_.push(q);
            }
        }
        assert!(
            safe.len() >= 10 && unsafe_.len() >= 10,
            "{prefix}: {} safe, {} unsafe states",
            safe.len(),
            unsafe_.len()
        );
        let (mut lo_gap, mut hi_gap) = (f64::INFINITY, f64::NEG_INFINITY);
        for (s, u) in safe.iter().zip(&unsafe_).take(40) {
            let (mut a, mut b) = (0.0, 1.0);
            let at =
                |t: f64| -> Vec<f64> { s.iter().zip(u).map(|(x, y)| x + t * (y - x)).collect() };
            for _ in 0..60 {
                let m = 0.5 * (a + b);
                if min_h(&at(m)) >= 0.0 {
                    a = m;
                } else {
                    b = m;
                }
            }
            let q = at(a);
            let e = exact(&q);
            assert!(min_h(&q) >= 0.0);
            assert!(
                e >= margin - 1e-12,
                "{prefix}: boundary clearance {e} < margin {margin} at {q:?}"
            );
            if let Some(g) = gap {
                assert!(
                    e - margin <= g + 1e-9,
                    "{prefix}: boundary clearance {e} more than {g} beyond the margin {margin}"
                );
            }
            lo_gap = lo_gap.min(e - margin);
            hi_gap = hi_gap.max(e - margin);
        }
        report.push((prefix, lo_gap, hi_gap));
    }
    report
}

#[test]
fn chain_rows_are_conservative() {
    let model = load(&data().join("chain.urdf"));
    let report = check_conservative(&model, &chain_scene(), 1500, 3);
    for (p, lo, hi) in &report {
        println!(
            "chain {p}: exact clearance − margin at the rows' boundary: {lo:.3e} … {hi:.3e} m"
        );
    }
    // exact pair kinds: their boundary is the exact one (to the bisection's resolution)
    for (p, lo, hi) in &report {
        if ["avoid_hand_ball", "avoid_hand_floor", "avoid_fore_floor"].contains(&p.as_str()) {
            assert!(*lo >= -1e-12 && *hi < 1e-9, "{p}: {lo} … {hi}");
        }
    }
}

#[test]
fn panda_rows_are_conservative() {
    let model = load(&elgen_robots().join("panda.urdf"));
    let report = check_conservative(&model, &panda_scene(), 1500, 5);
    for (p, lo, hi) in &report {
        println!(
            "panda {p}: exact clearance − margin at the rows' boundary: {lo:.3e} … {hi:.3e} m"
        );
    }
}

/// The box bound on points: for a box (half-extents `a`, clearance ρ), points of the
/// superquadric `h = 0` (found by bisection along random directions from the centre) are
/// at distance ≥ ρ from the box (containment, to 1e-12) and at most
/// ‖3^{1/p} A − a‖ (every coordinate of the level set is within 3^{1/p} A_i); the worst gap
/// found is at least the face-centre gap (3^{1/p} − 1) A_max and is printed.
#[test]
fn box_bound_contains_the_inflated_box() {
    let half = [0.2, 0.1, 0.05];
    for p in [2u32, 4, 8, 16, 32] {
        for rho in [0.0, 0.03, 0.1] {
            let row = GeometryRow {
                frame: 0,
                point: [0.0; 3],
                target: Target::Box {
                    center: [0.0; 3],
                    rotation: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
                    half_extents: half,
                    exponent: p,
                },
                clearance: rho,
            };
            let h = |x: P3| {
                row.h::<f64>(&[(
                    M3::from_f64([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]),
                    V3(x),
                )])
            };
            let level = 3f64.powf(1.0 / p as f64);
            let a = half.map(|x| x + rho);
            let bound = len([0, 1, 2].map(|i| level * a[i] - half[i]));
            let face = (level - 1.0) * a[0].max(a[1]).max(a[2]);
            let mut rng = Lcg(u64::from(p) * 31 + (rho * 1000.0) as u64);
            let mut worst: f64 = 0.0;
            for _ in 0..4000 {
                let mut d = [0.0; 3];
                while len(d) < 1e-3 {
                    d = [0, 1, 2].map(|_| 2.0 * rng.next() - 1.0);
                }
                let d = scale(d, 1.0 / len(d));
                let (mut lo, mut hi) = (0.0, 10.0);
                for _ in 0..100 {
                    let m = 0.5 * (lo + hi);
                    if h(scale(d, m)) < 0.0 {
                        lo = m;
                    } else {
                        hi = m;
                    }
                }
                let x = scale(d, hi);
                let gap = point_box(x, half) - rho;
                assert!(
                    gap >= -1e-12,
                    "p = {p}, ρ = {rho}: {x:?} at distance {gap} + ρ"
                );
                assert!(gap <= bound - rho + 1e-12);
                worst = worst.max(gap);
            }
            // the face centres: along each axis the level set is at 3^{1/p} A_i
            for i in 0..3 {
                let mut x = [0.0; 3];
                x[i] = level * a[i];
                assert!(h(x).abs() < 1e-12, "{x:?}");
            }
            assert!(
                worst >= face * 0.95,
                "p = {p}, ρ = {rho}: worst {worst} vs face {face}"
            );
            println!("box {half:?}, p = {p}, ρ = {rho}: worst gap {worst:.4} m, face-centre gap {face:.4} m, bound {:.4} m", bound - rho);
        }
    }
}

/// The covering: every point of a capsule lies in one of its covering spheres, and their
/// radius exceeds the capsule's by at most the tolerance.
#[test]
fn covering_spheres_cover_the_capsule() {
    let mut rng = Lcg(17);
    for _ in 0..200 {
        let a = [0, 1, 2].map(|_| rng.next() - 0.5);
        let b = [0, 1, 2].map(|_| rng.next() - 0.5);
        let r = 0.01 + 0.1 * rng.next();
        let t = 0.001 + 0.03 * rng.next();
        let (centers, radius) = elgen::barrier::geometry::cover(a, b, r, t);
        assert!(radius - r <= t + 1e-15 && radius >= r);
        assert!(centers.len() >= 2);
        let (mine, my_r) = covering(a, b, r, t);
        assert_eq!(centers.len(), mine.len());
        assert!((radius - my_r).abs() < 1e-15);
        for _ in 0..200 {
            // a point of the capsule: axis point plus an offset of length ≤ r
            let z = lerp(a, b, rng.next());
            let mut u = [0, 1, 2].map(|_| 2.0 * rng.next() - 1.0);
            u = scale(u, r * rng.next().sqrt() / len(u).max(1e-9));
            let y = add(z, u);
            if point_segment(y, a, b) > r {
                continue;
            }
            let nearest = centers
                .iter()
                .map(|c| len(sub(y, *c)))
                .fold(f64::INFINITY, f64::min);
            assert!(nearest <= radius + 1e-12, "{y:?} outside the cover");
        }
    }
}

// ---- schema errors ----

#[test]
fn schema_errors_name_file_line_and_entry() {
    let model = load(&data().join("chain.urdf"));
    let base = "[[shape]]\nname = \"hand\"\nlink = \"tip\"\nsphere = { radius = 0.05 }\n\n\
                [[shape]]\nname = \"fore\"\nlink = \"forearm\"\ncapsule = { a = [0.08, 0, 0], b = [0.3, 0, 0], radius = 0.035 }\n\n\
                [[obstacle]]\nname = \"ball\"\nsphere = { center = [0.4, 0.2, 0.5], radius = 0.1 }\n";
    // (extra text, line, fragments)
    let cases: &[(&str, u32, &[&str])] = &[
        ("[[shape]]\nname = \"x\"\nlink = \"tipp\"\nsphere = { radius = 0.1 }\n", 17, &["shape `x`", "unknown link `tipp`", "links: base_link, turret"]),
        ("[[avoid]]\nshapes = [\"hand\", \"hnd\"]\nobstacles = [\"ball\"]\n", 16, &["avoid[1].shapes", "unknown shape `hnd`", "shapes: fore, hand"]),
        ("[[avoid]]\nshapes = [\"hand\"]\nobstacles = [\"wall\"]\n", 17, &["unknown obstacle `wall`", "obstacles: ball"]),
        ("[[obstacle]]\nname = \"floor\"\nplane = { point = [0, 0, 0], normal = [0, 0, 0] }\n", 17, &["obstacle `floor`", "no direction"]),
        ("[[shape]]\nname = \"s\"\nlink = \"tip\"\nsphere = { radius = -0.1 }\n", 18, &["shape `s`", "radius -0.1 must be positive"]),
        ("[[shape]]\nname = \"s\"\nlink = \"tip\"\ncapsule = { a = [0, 0, 0], b = [0, 0, 0], radius = 0.1 }\n", 18, &["capsule of length 0"]),
        ("[[obstacle]]\nname = \"b\"\nbox = { center = [0, 0, 0], half_extents = [0.1, 0, 0.1] }\n", 17, &["obstacle `b`", "0 is not positive"]),
        ("[[obstacle]]\nname = \"b\"\nbox = { center = [0, 0, 0], half_extents = [0.1, 0.1, 0.1], exponent = 6 }\n", 17, &["exponent 6"]),
        ("[[obstacle]]\nname = \"b\"\nsphere = { center = [0, nan, 0], radius = 0.1 }\n", 17, &["must be finite"]),
        ("[[obstacle]]\nname = \"b\"\nsphere = { center = [0, 0, 0], radius = inf }\n", 17, &["must be positive and finite"]),
        ("[[obstacle]]\nname = \"b\"\nsphere = { center = [0, 0, 0], radius = 0.1 }\nplane = { point = [0, 0, 0], normal = [0, 0, 1] }\n", 18, &["exactly one of"]),
        ("[[obstacle]]\nname = \"ball\"\nsphere = { center = [0, 0, 0], radius = 0.1 }\n", 16, &["a second obstacle named `ball`"]),
        ("[[shape]]\nname = \"2x\"\nlink = \"tip\"\nsphere = { radius = 0.1 }\n", 16, &["shape name `2x`"]),
        ("[[avoid]]\nshapes = [\"hand\"]\nobstacles = [\"ball\"]\nmargin = -0.01\n", 18, &["margin -0.01"]),
        ("[[avoid]]\nshapes = [\"fore\"]\nobstacles = [\"ball\"]\ntolerance = 0\n", 18, &["tolerance 0 must be positive"]),
        ("[[avoid]]\nshapes = [\"fore\"]\nobstacles = [\"ball\"]\ntolerance = 1e-7\n", 18, &["needs", "spheres", "raise the tolerance"]),
        // against a plane a capsule needs no covering, so no tolerance limit: accepted,
        // and the next entry's error is the one reported
        ("[[obstacle]]\nname = \"floor\"\nplane = { point = [0, 0, 0], normal = [0, 0, 1] }\n[[avoid]]\nshapes = [\"fore\"]\nobstacles = [\"floor\"]\ntolerance = 1e-7\n[[avoid]]\nshapes = [\"fore\"]\nobstacles = [\"ball\"]\ntolerance = 1e-7\n", 25, &["avoid[2].tolerance", "capsule `fore` needs"]),
        ("[[avoid]]\nshapes = [\"hand\"]\nobstacles = [\"ball\"]\nk0 = 600.0\nk1 = 10.0\n", 18, &["k1² ≥ 4 k0"]),
        ("[[avoid]]\nshapes = [\"hand\"]\nobstacles = [\"ball\"]\n\n[[avoid]]\nshapes = [\"hand\"]\nobstacles = [\"ball\"]\n", 20, &["avoid_hand_ball", "generated twice"]),
        // a sphere on the turret's axis and one at the shoulder joint's centre: constant
        ("[[shape]]\nname = \"a\"\nlink = \"turret\"\nsphere = { radius = 0.02 }\n[[shape]]\nname = \"b\"\nlink = \"upper_arm\"\nsphere = { radius = 0.02 }\n[[self_collision]]\npairs = [[\"a\", \"b\"]]\n", 24, &["self_a_b", "at every one of 64 states", "no torque can change it"]),
        // a shape on the base
        ("[[shape]]\nname = \"foot\"\nlink = \"base_link\"\nsphere = { radius = 0.05 }\n[[avoid]]\nshapes = [\"foot\"]\nobstacles = [\"ball\"]\n", 20, &["shape `foot` is fixed to `base_link`, which no joint moves"]),
        // same body: tip is fixed to the forearm
        ("[[self_collision]]\npairs = [[\"hand\", \"fore\"]]\n", 16, &["both on body `forearm`"]),
        // spheres just off the elbow's axis on both sides of it: they overlap at every
        // elbow angle, though their distance changes
        ("[[shape]]\nname = \"knob1\"\nlink = \"upper_arm\"\nsphere = { center = [0.4, 0, 0.03], radius = 0.05 }\n[[shape]]\nname = \"knob2\"\nlink = \"forearm\"\nsphere = { center = [0, 0, -0.03], radius = 0.05 }\n[[self_collision]]\npairs = [[\"knob1\", \"knob2\"]]\n", 24, &["self_knob1_knob2", "h < 0 (in contact) at every one of 64 states", "adjacent links"]),
    ];
    let file = Path::new("/x/chain.elgen.toml");
    for (extra, line, fragments) in cases {
        let text = format!("{base}\n{extra}");
        let msg = match Description::from_str(&text, file) {
            Err(e) => e.to_string(),
            Ok(d) => elgen::barrier::specs(&d, &model)
                .err()
                .unwrap_or_else(|| panic!("accepted:\n{text}"))
                .to_string(),
        };
        assert!(
            msg.contains(&format!("/x/chain.elgen.toml:{line}:")),
            "line {line} expected:\n{text}\n{msg}"
        );
        for f in *fragments {
            assert!(msg.contains(f), "`{f}` expected:\n{msg}");
        }
    }
    // unknown keys, at their line
    for (extra, line, key) in [
        ("[[shape]]\nname = \"s\"\nlink = \"tip\"\nsphere = { radius = 0.1, centre = [0, 0, 0] }\n", 18, "centre"),
        ("[[avoid]]\nshapes = [\"hand\"]\nobstacle = [\"ball\"]\n", 17, "obstacle"),
        ("[[obstacle]]\nname = \"b\"\nbox = { center = [0, 0, 0], half_extent = [1, 1, 1] }\n", 17, "half_extent"),
        ("[[self_collision]]\npair = [[\"hand\", \"fore\"]]\n", 16, "pair"),
    ] {
        let text = format!("{base}\n{extra}");
        let msg = Description::from_str(&text, file).unwrap_err().to_string();
        assert!(msg.contains(&format!("chain.elgen.toml:{line}:")), "{msg}");
        assert!(msg.contains(key), "{msg}");
    }
}

#[test]
fn geometry_needs_a_kinematic_tree() {
    let text = "coordinates = [\"x\"]\n[lagrangian]\nT = \"0.5*xd^2\"\nV = \"0.5*x^2\"\n\
                [[obstacle]]\nname = \"b\"\nsphere = { center = [0, 0, 0], radius = 0.1 }\n";
    let d = Description::from_str(text, Path::new("/x/osc.toml")).unwrap();
    let (model, _) = d.load_model(&ModelOptions::default()).unwrap();
    let e = elgen::barrier::specs(&d, &model).unwrap_err().to_string();
    assert!(
        e.contains("osc.toml:5:") && e.contains("kinematic tree"),
        "{e}"
    );
}

/// A controller crate generated from the chain with geometric barriers builds, example
/// included, with `-D warnings`.
#[test]
fn generated_controller_with_geometric_barriers_builds_without_warnings() {
    let dir = common::scratch("geometry_generate");
    std::fs::copy(data().join("chain.urdf"), dir.join("chain.urdf")).unwrap();
    std::fs::write(dir.join("chain.elgen.toml"), chain_scene().toml()).unwrap();
    let out = dir.join("chain_controller");
    common::elgen()
        .arg(dir.join("chain.urdf"))
        .arg("--out")
        .arg(&out)
        .arg("--runtime")
        .arg(common::runtime())
        .succeeds();
    let dynamics = std::fs::read_to_string(out.join("src/dynamics.rs")).unwrap();
    assert!(dynamics.contains("pub struct AvoidForeCrate5Barrier"));
    assert!(dynamics.contains("pub struct SelfUpperFore6x5Barrier"));
    let controller = std::fs::read_to_string(out.join("src/controller.rs")).unwrap();
    // every row reaches the filter through the generated group, one call per tick
    assert!(
        controller.contains("ChainBarriers::new(nominal)"),
        "{controller}"
    );
    let group = &dynamics[dynamics
        .find("pub struct ChainBarriers")
        .expect("the group")..];
    assert!(
        group.contains("\"avoid_hand_ball\""),
        "the group lists the geometric rows"
    );
    let target = Path::new(env!("CARGO_TARGET_TMPDIR")).join("controller-target");
    let build = Command::new(env!("CARGO"))
        .args(["build", "--quiet", "--examples"])
        .current_dir(&out)
        .env("CARGO_TARGET_DIR", &target)
        .env("RUSTFLAGS", "-D warnings")
        .output()
        .unwrap();
    assert!(
        build.status.success(),
        "generated crate failed:\n{}",
        String::from_utf8_lossy(&build.stderr)
    );
}

/// The example of docs/barriers.md ("Geometric barriers") is the Panda scene of these
/// tests: the same 53 rows, the same `h`.
#[test]
fn the_documented_example_is_the_tested_panda_scene() {
    let doc =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("../docs/barriers.md"))
            .unwrap();
    let section = &doc[doc.find("## Geometric barriers").unwrap()..];
    let start = section.find("```toml\n").unwrap() + "```toml\n".len();
    let text = &section[start..start + section[start..].find("```").unwrap()];
    let model = load(&elgen_robots().join("panda.urdf"));
    let d = Description::from_str(text, Path::new("panda.elgen.toml")).unwrap();
    let documented = elgen::barrier::specs(&d, &model).unwrap();
    let tested = derive(&model, &panda_scene());
    assert_eq!(documented.len(), 53);
    assert_eq!(documented.len(), tested.barriers.len());
    let mut rng = Lcg(23);
    let states: Vec<Vec<f64>> = (0..5).map(|_| rng.state(&model)).collect();
    for (a, b) in documented.iter().zip(&tested.barriers) {
        assert_eq!(a.name, b.spec.name);
        let row = a.geometry.as_ref().unwrap();
        for q in &states {
            let h = tested.graph.eval(
                &[b.roots.h()],
                &Env {
                    q,
                    ..Env::default()
                },
            )[0];
            assert!(
                (row.h(&frame_poses::<f64>(&model, q)) - h).abs() < 1e-12,
                "{}",
                a.name
            );
        }
    }
}

/// Operation counts of the Panda example's rows (printed; for the docs): each row's
/// `terms` is its own straight-line function, so its count includes the forward
/// kinematics of its link(s).
#[test]
fn panda_row_operation_counts() {
    let model = load(&elgen_robots().join("panda.urdf"));
    let sb = derive(&model, &panda_scene());
    let mut total = 0;
    let mut all = Vec::new();
    for b in &sb.barriers {
        let c = sb.graph.op_count(&b.roots.all()).total();
        assert!(c > 0);
        total += c;
        all.extend(b.roots.all());
    }
    let shared = sb.graph.op_count(&all).total();
    assert!(shared < total);
    println!(
        "panda example: {} rows, {total} operations row by row, {shared} with the kinematics shared",
        sb.barriers.len()
    );
    for name in [
        "avoid_hand_ball",
        "avoid_forearm_shelf_1",
        "self_forearm_shoulder_1x1",
    ] {
        let b = sb.barriers.iter().find(|b| b.spec.name == name).unwrap();
        println!("  {name}: {}", sb.graph.op_count(&b.roots.all()).total());
    }
}
