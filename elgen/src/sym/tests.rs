//! Unit tests of the simplification rules, hash-consing, differentiation and counts.

use super::*;
use crate::scalar::Scalar;

fn g3() -> (Graph, Id, Id, Id) {
    let mut g = Graph::new();
    let x = g.leaf(Leaf::Q(0));
    let y = g.leaf(Leaf::Qd(0));
    let z = g.leaf(Leaf::Param(0));
    (g, x, y, z)
}

#[test]
fn hash_consing_and_commutativity() {
    let (mut g, x, y, _) = g3();
    assert_eq!(g.add(x, y), g.add(y, x));
    assert_eq!(g.mul(x, y), g.mul(y, x));
    assert_ne!(g.sub(x, y), g.sub(y, x));
    let n = g.len();
    let a = g.add(x, y);
    let b = g.add(x, y);
    assert_eq!(a, b);
    assert_eq!(g.len(), n);
    // Plain graph: no reordering, still hash-consed.
    let mut p = Graph::with_simplification(false);
    let (x, y) = (p.leaf(Leaf::Q(0)), p.leaf(Leaf::Q(1)));
    assert_ne!(p.add(x, y), p.add(y, x));
    assert_eq!(p.add(x, y), p.add(x, y));
}

#[test]
fn constant_folding() {
    let mut g = Graph::new();
    let (a, b) = (g.constant(2.0), g.constant(3.0));
    let s = g.add(a, b);
    assert_eq!(g.as_const(s), Some(5.0));
    let m = g.mul(a, b);
    assert_eq!(g.as_const(m), Some(6.0));
    let d = g.div(a, b);
    assert_eq!(g.as_const(d), Some(2.0 / 3.0));
    let c = g.cos(a);
    assert_eq!(g.as_const(c), Some(2f64.cos()));
    let p = g.powi(a, 10);
    assert_eq!(g.as_const(p), Some(1024.0));
    let n = g.neg(a);
    assert_eq!(g.as_const(n), Some(-2.0));
}

#[test]
fn zero_one_identities() {
    let (mut g, x, _, _) = g3();
    let (zero, one, mone) = (g.constant(0.0), g.constant(1.0), g.constant(-1.0));
    assert_eq!(g.add(x, zero), x);
    assert_eq!(g.add(zero, x), x);
    assert_eq!(g.sub(x, zero), x);
    assert_eq!(g.mul(x, one), x);
    assert_eq!(g.mul(one, x), x);
    assert_eq!(g.mul(x, zero), zero);
    assert_eq!(g.mul(zero, x), zero);
    assert_eq!(g.div(zero, x), zero);
    assert_eq!(g.div(x, one), x);
    let nx = g.neg(x);
    assert_eq!(g.mul(x, mone), nx);
    assert_eq!(g.div(x, mone), nx);
    assert_eq!(g.sub(zero, x), nx);
    let s = g.sin(x);
    let big = g.add(s, x);
    assert_eq!(g.mul(big, zero), zero);
}

#[test]
fn nonfinite_constants_not_hidden() {
    let (mut g, x, _, _) = g3();
    let nan = g.constant(f64::NAN);
    let zero = g.constant(0.0);
    let e = g.add(x, nan);
    let z = g.mul(e, zero);
    assert_ne!(z, zero, "x·0 must not drop a NaN");
    let d = g.sub(e, e);
    assert_ne!(d, zero, "e − e must not drop a NaN");
    let v = g.eval(
        &[z, d],
        &Env {
            q: &[1.0],
            ..Env::default()
        },
    );
    assert!(v[0].is_nan() && v[1].is_nan());
    let inf = g.constant(f64::INFINITY);
    let m = g.mul(inf, zero);
    assert!(g.as_const(m).unwrap().is_nan());
}

#[test]
fn negations_and_constant_factors() {
    let (mut g, x, y, _) = g3();
    let nx = g.neg(x);
    assert_eq!(g.neg(nx), x);
    let xy = g.mul(x, y);
    let nxy = g.neg(xy);
    assert_eq!(g.mul(nx, y), nxy);
    let sxy = g.sub(x, y);
    let syx = g.sub(y, x);
    assert_eq!(g.neg(sxy), syx);
    let ny = g.neg(y);
    assert_eq!(g.add(x, ny), sxy);
    let axy = g.add(x, y);
    assert_eq!(g.sub(x, ny), axy);
    // c1·(c2·x) → (c1c2)·x
    let (c2, c3) = (g.constant(2.0), g.constant(3.0));
    let x2 = g.mul(c2, x);
    let x6 = g.mul(c3, x2);
    let c6 = g.constant(6.0);
    assert_eq!(*g.node(x6), Node::Mul(c6, x));
    // (2x)·(3y) → 6·(xy)
    let y3 = g.mul(y, c3);
    let p = g.mul(x2, y3);
    assert_eq!(*g.node(p), Node::Mul(c6, xy));
    // a + (−3)·y → a − 3y
    let cm3 = g.constant(-3.0);
    let ym3 = g.mul(cm3, y);
    let s = g.add(x, ym3);
    assert_eq!(*g.node(s), Node::Sub(x, y3));
    // −(3y) → (−3)·y
    assert_eq!(g.neg(y3), ym3);
    // (−x)·(−y) → x·y
    assert_eq!(g.mul(nx, ny), xy);
    // x / 2 → 0.5·x
    let h = g.div(x, c2);
    let c05 = g.constant(0.5);
    assert_eq!(*g.node(h), Node::Mul(c05, x));
    // (2x)/(3y) → (2/3)·(x/y)
    let q = g.div(x2, y3);
    let xdy = g.intern(Node::Div(x, y));
    let k = g.constant(2.0 / 3.0);
    assert_eq!(*g.node(q), Node::Mul(k, xdy));
    // sin(−x) → −sin x, cos(−x) → cos x
    let e = g.exp(x);
    let ne = g.neg(e);
    let se = g.sin(e);
    let nse = g.neg(se);
    assert_eq!(g.sin(ne), nse);
    let ce = g.cos(e);
    assert_eq!(g.cos(ne), ce);
}

#[test]
fn like_terms() {
    let (mut g, x, y, _) = g3();
    let zero = g.constant(0.0);
    let x2 = {
        let c = g.constant(2.0);
        g.mul(c, x)
    };
    assert_eq!(g.add(x, x), x2);
    assert_eq!(g.sub(x, x), zero);
    let c3 = g.constant(3.0);
    let x3 = g.mul(c3, x);
    let c5 = g.constant(5.0);
    let x5 = g.mul(c5, x);
    assert_eq!(g.add(x2, x3), x5);
    assert_eq!(g.sub(x5, x3), x2);
    let nx = g.neg(x);
    assert_eq!(g.add(x, nx), zero);
    let xy = g.mul(x, y);
    let yx = g.mul(y, x);
    assert_eq!(g.sub(xy, yx), zero);
}

#[test]
fn trig_leaves_and_pythagoras() {
    let mut g = Graph::new();
    let q = g.leaf(Leaf::Q(1));
    let s = g.sin(q);
    let c = g.cos(q);
    assert_eq!(*g.node(s), Node::Leaf(Leaf::SinQ(1)));
    assert_eq!(*g.node(c), Node::Leaf(Leaf::CosQ(1)));
    let mut p = Graph::with_simplification(false);
    let pq = p.leaf(Leaf::Q(1));
    let ps = p.sin(pq);
    assert_eq!(*p.node(ps), Node::Leaf(Leaf::SinQ(1)));
    let s2 = g.mul(s, s);
    let c2 = g.mul(c, c);
    let one = g.add(s2, c2);
    assert_eq!(g.as_const(one), Some(1.0));
    let k = g.constant(0.7);
    let ks2 = g.mul(k, s2);
    let kc2 = g.mul(c2, k);
    let r = g.add(kc2, ks2);
    assert_eq!(g.as_const(r), Some(0.7));
}

#[test]
fn powi_folding() {
    let (mut g, x, _, _) = g3();
    let one = g.constant(1.0);
    assert_eq!(g.powi(x, 0), one);
    assert_eq!(g.powi(x, 1), x);
    let xx = g.mul(x, x);
    assert_eq!(g.powi(x, 2), xx);
    let x3 = g.powi(x, 3);
    assert_eq!(*g.node(x3), Node::Powi(x, 3));
    let x6 = g.powi(x, 6);
    assert_eq!(g.powi(x3, 2), x6);
    assert_eq!(g.powi(xx, 3), x6);
    let nx = g.neg(x);
    let nx3 = g.neg(x3);
    assert_eq!(g.powi(nx, 3), nx3);
    assert_eq!(g.powi(nx, 6), x6);
    let inv = g.div(one, x);
    assert_eq!(g.powi(x, -1), inv);
}

#[test]
fn diff_identities() {
    let mut g = Graph::new();
    let q = g.leaf(Leaf::Q(0));
    let s = g.sin(q);
    let c = g.cos(q);
    let ns = g.neg(s);
    assert_eq!(g.diff(s, Leaf::Q(0)), c);
    assert_eq!(g.diff(c, Leaf::Q(0)), ns);
    let d = g.diff(s, Leaf::Q(1));
    assert_eq!(g.as_const(d), Some(0.0));
    let d = g.diff(q, Leaf::Q(0));
    assert_eq!(g.as_const(d), Some(1.0));
    // d/dq q² = 2q
    let q2 = g.mul(q, q);
    let two = g.constant(2.0);
    let tq = g.mul(two, q);
    assert_eq!(g.diff(q2, Leaf::Q(0)), tq);
    // d/dq (s² + c²) = 0 exactly, and s² + c² is already 1
    let s2 = g.mul(s, s);
    let c2 = g.mul(c, c);
    let one = g.add(s2, c2);
    let d = g.diff(one, Leaf::Q(0));
    assert_eq!(g.as_const(d), Some(0.0));
    // d/dp (p·cos q) = cos q, d/dqd qd² = 2 qd
    let p = g.leaf(Leaf::Param(0));
    let pc = g.mul(p, c);
    assert_eq!(g.diff(pc, Leaf::Param(0)), c);
    let v = g.leaf(Leaf::Qd(0));
    let v2 = g.powi(v, 2);
    let tv = g.mul(two, v);
    assert_eq!(g.diff(v2, Leaf::Qd(0)), tv);
    // memo
    let n = g.len();
    g.diff(pc, Leaf::Param(0));
    assert_eq!(g.len(), n);
}

#[test]
fn diff_is_linear_per_variable() {
    // A deep, shared chain: x_{k+1} = sin(x_k)·q_{k%6} + x_k·qd_0.
    let mut g = Graph::new();
    let qs: Vec<Id> = (0..6).map(|i| g.leaf(Leaf::Q(i))).collect();
    let v = g.leaf(Leaf::Qd(0));
    let mut x = qs[0];
    for k in 0..3000 {
        let s = g.sin(x);
        let a = g.mul(s, qs[k % 6]);
        let b = g.mul(x, v);
        x = g.add(a, b);
    }
    let n0 = g.len();
    for i in 0..6 {
        let before = g.len();
        let d = g.diff(x, Leaf::Q(i));
        // Each original node gives O(1) derivative nodes (≤ 6 here).
        assert!(
            g.len() - before <= 6 * n0,
            "q{i}: {} new nodes",
            g.len() - before
        );
        let _ = d;
    }
}

#[test]
fn op_count_hand_checked() {
    let (mut g, x, y, z) = g3();
    // (x + y)·(x + y) + sin(x + y)·z — the sum is shared
    let s = g.add(x, y);
    let sq = g.mul(s, s);
    let sn = g.sin(s);
    let t = g.mul(sn, z);
    let e = g.add(sq, t);
    let n = g.op_count(&[e]);
    assert_eq!(
        n,
        OpCount {
            add: 2,
            mul: 2,
            trig: 1,
            ..OpCount::default()
        }
    );
    assert_eq!(n.total(), 4);
    // sin q0 used twice counts once; neg counted apart; constants are free
    let q = g.leaf(Leaf::Q(0));
    let sq0 = g.sin(q);
    let c = g.constant(3.0);
    let a = g.mul(c, sq0);
    let b = g.sub(a, sq0);
    let c2 = g.constant(2.0);
    assert_eq!(*g.node(b), Node::Mul(c2, sq0));
    let nb = g.neg(sq0);
    let m = g.mul(nb, y);
    let n = g.op_count(&[b, m]);
    // b = 2·sinq0 (like terms): 1 mul; m = −(sinq0·y): 1 mul + 1 neg; 1 trig leaf
    assert_eq!((n.add, n.mul, n.neg, n.trig), (0, 2, 1, 1));
    let d = g.div(x, y);
    let r = g.sqrt(d);
    let l = g.ln(r);
    let n = g.op_count(&[l, d]);
    assert_eq!((n.div, n.sqrt, n.other, n.total()), (1, 1, 1, 1));
    assert!(n.to_string().contains("div 1"));
}

#[test]
fn live_is_topological_and_minimal() {
    let (mut g, x, y, z) = g3();
    let a = g.add(x, y);
    let _dead = g.mul(a, z);
    let b = g.sin(a);
    let live = g.live(&[b]);
    assert_eq!(live, vec![x, y, a, b]);
    let v = g.eval(&[b], &Env::new(&[0.25], &[0.5], &[], &[]));
    assert_eq!(v[0], (0.75f64).sin());
}

#[test]
fn sym_handle() {
    let ctx = SymContext::new();
    let q = ctx.q(0);
    let z = Sym::zero();
    assert!(z.is_zero() && Sym::one().is_one());
    // Consts fold in Rust
    let c = Sym::from_f64(2.0) * Sym::from_f64(3.0);
    assert_eq!(c.as_const(), Some(6.0));
    // x·0 collapses to an unboxed constant
    let e = q.clone() * Sym::zero();
    assert!(e.is_zero());
    let e = q.sin() * Sym::one() + Sym::zero();
    assert_eq!(
        *ctx.graph().node(e.node_id().unwrap()),
        Node::Leaf(Leaf::SinQ(0))
    );
    let d = &q - &q;
    assert!(d.is_zero());
    let w = (q.clone() * 2.0 + 1.0) / q.cos() - (-q.clone());
    let v = ctx.eval(
        &[w],
        &Env {
            q: &[0.4],
            ..Env::default()
        },
    );
    assert!((v[0] - ((0.8 + 1.0) / 0.4f64.cos() + 0.4)).abs() < 1e-14);
    let g = ctx.into_graph();
    assert!(g.len() > 3);
}

#[test]
#[should_panic(expected = "different graphs")]
fn sym_two_graphs_panics() {
    let (a, b) = (SymContext::new(), SymContext::new());
    let _ = a.q(0) + b.q(0);
}

#[test]
fn common_factors() {
    let (mut g, x, y, z) = g3();
    // x·y + x·z → x·(y + z)
    let xy = g.mul(x, y);
    let xz = g.mul(x, z);
    let s = g.add(xy, xz);
    let yz = g.add(y, z);
    let f = g.mul(x, yz);
    assert_eq!(s, f);
    assert_eq!(g.op_count(&[s]).total(), 2);
    // 3y − 3z → 3·(y − z)
    let c3 = g.constant(3.0);
    let y3 = g.mul(c3, y);
    let z3 = g.mul(c3, z);
    let d = g.sub(y3, z3);
    let ymz = g.sub(y, z);
    assert_eq!(*g.node(d), Node::Mul(c3, ymz));
    // 2·(x·y) − 5·(y·z) → y·(2x − 5z)
    let c2 = g.constant(2.0);
    let c5 = g.constant(5.0);
    let a = g.mul(c2, xy);
    let yz_ = g.mul(y, z);
    let b = g.mul(c5, yz_);
    let r = g.sub(a, b);
    let x2 = g.mul(c2, x);
    let z5 = g.mul(c5, z);
    let inner = g.sub(x2, z5);
    let expect = g.mul(y, inner);
    assert_eq!(r, expect);
}

#[test]
fn dump_lists_live_nodes() {
    let (mut g, x, y, _) = g3();
    let c = g.constant(2.0);
    let a = g.add(x, y);
    let m = g.mul(c, a);
    let s = g.dump(&[m, x]);
    assert_eq!(
        s,
        format!(
            "t{} = q0 + qd0\nt{} = 2.0 * t{}\nroots: t{}, q0\n",
            a.0, m.0, a.0, m.0
        )
    );
}

#[test]
fn cancellation() {
    let (mut g, x, y, _) = g3();
    let s = g.add(x, y);
    assert_eq!(g.sub(s, y), x);
    assert_eq!(g.sub(s, x), y);
    let d = g.sub(x, y);
    assert_eq!(g.add(d, y), x);
    assert_eq!(g.add(y, d), x);
    assert_eq!(g.sub(x, d), y);
    // not when the cancelled term depends on a NaN/inf constant
    let inf = g.constant(f64::INFINITY);
    let yi = g.add(y, inf);
    let s = g.add(x, yi);
    assert_ne!(g.sub(s, yi), x);
}

#[test]
fn coordinate_dependencies_are_the_nonzero_partials() {
    let mut g = Graph::new();
    let q70 = g.leaf(Leaf::Q(70));
    let s2 = g.leaf(Leaf::SinQ(2));
    let c5 = g.leaf(Leaf::CosQ(5));
    let qd1 = g.leaf(Leaf::Qd(1));
    let p = g.leaf(Leaf::Param(3));
    let a = g.mul(s2, qd1);
    let b = g.add(a, c5);
    let e = g.sin(q70);
    let f = g.mul(e, b);
    let only_inputs = g.mul(qd1, p);
    let roots = [a, b, f, only_inputs, q70];
    let deps = g.coordinate_dependencies(&roots);
    assert_eq!(
        deps,
        vec![vec![2], vec![2, 5], vec![2, 5, 70], vec![], vec![70]]
    );
    for (r, d) in roots.iter().zip(&deps) {
        for k in 0..72u32 {
            let partial = g.diff(*r, Leaf::Q(k));
            assert_eq!(
                g.as_const(partial) != Some(0.0),
                d.contains(&k),
                "root {r}, q{k}"
            );
        }
    }
    // no coordinate anywhere
    assert_eq!(
        g.coordinate_dependencies(&[only_inputs]),
        vec![Vec::<u32>::new()]
    );
}
