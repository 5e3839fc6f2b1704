//! Property tests of the symbolic core (`elgen::sym`).
//!
//! Random expression trees over a few leaves, constants (including 0, 1, −1) and every
//! operation are built twice — in a simplifying graph and in a plain (hash-consing only)
//! one — and compared numerically; symbolic derivatives are compared with forward-mode
//! dual numbers run on the tree itself and with central finite differences.
//!
//! ## Tolerances
//! Each graph is evaluated together with a first-order forward error bound `E`
//! (see [`eval_bound`]): every operation adds `ε|v|` (ε = `f64::EPSILON`, i.e. one ulp,
//! which also covers libm's sin/cos/exp/ln) plus the propagation of its operands' bounds
//! through its derivative (`|b|E_a + |a|E_b` for a product, `(E_a + |a/b|E_b)/|b|` for a
//! quotient, …). Two evaluations of the same exact value then differ by at most
//! `E₁ + E₂`; we allow `4(E₁ + E₂)` for the first-order slack.
//!
//! A point is skipped (counted, and a minimum number of checked points is asserted) when
//! either side produces a non-finite value or bound, or when the first-order analysis is
//! not trustworthy: an operand of `/`, `ln`, `sqrt`, `powi` is not known to within 0.1 %
//! of its magnitude (`E_a > 10⁻³|a|`), or the argument of `tan`/`exp` carries an
//! absolute bound above 10⁻³. That is how "hugely ill-conditioned" is detected.

use elgen::scalar::{Dual, Scalar};
use elgen::sym::{Env, Graph, Id, Leaf, Node, SymContext};
use proptest::prelude::*;
use std::sync::atomic::{AtomicUsize, Ordering};

const EPS: f64 = f64::EPSILON;

#[derive(Clone, Debug)]
enum E {
    Leaf(u8),
    C(f64),
    Bin(u8, Box<E>, Box<E>),
    Un(u8, Box<E>),
    Powi(Box<E>, i32),
}

const LEAVES: [Leaf; 6] = [
    Leaf::Q(0),
    Leaf::Q(1),
    Leaf::Qd(0),
    Leaf::Param(0),
    Leaf::SinQ(0),
    Leaf::CosQ(0),
];

fn consts() -> impl Strategy<Value = f64> {
    prop_oneof![
        Just(0.0),
        Just(1.0),
        Just(-1.0),
        Just(2.0),
        Just(-0.5),
        -10.0..10.0f64,
    ]
}

fn wild_consts() -> impl Strategy<Value = f64> {
    prop_oneof![
        consts(),
        Just(f64::NAN),
        Just(f64::INFINITY),
        Just(f64::NEG_INFINITY),
        Just(-0.0),
        Just(1e308),
        Just(5e-324),
        any::<f64>(),
    ]
}

fn tree(c: impl Strategy<Value = f64> + 'static) -> impl Strategy<Value = E> {
    let leaf = prop_oneof![(0u8..6).prop_map(E::Leaf), c.prop_map(E::C)];
    leaf.prop_recursive(6, 48, 2, |inner| {
        prop_oneof![
            4 => (0u8..4, inner.clone(), inner.clone())
                .prop_map(|(o, a, b)| E::Bin(o, Box::new(a), Box::new(b))),
            3 => (0u8..8, inner.clone()).prop_map(|(o, a)| E::Un(o, Box::new(a))),
            1 => (inner, -3i32..5).prop_map(|(a, n)| E::Powi(Box::new(a), n)),
        ]
    })
}

fn build(g: &mut Graph, e: &E) -> Id {
    match e {
        E::Leaf(i) => g.leaf(LEAVES[*i as usize]),
        E::C(c) => g.constant(*c),
        E::Bin(o, a, b) => {
            let (a, b) = (build(g, a), build(g, b));
            match o {
                0 => g.add(a, b),
                1 => g.sub(a, b),
                2 => g.mul(a, b),
                _ => g.div(a, b),
            }
        }
        E::Un(o, a) => {
            let a = build(g, a);
            match o {
                0 => g.neg(a),
                1 => g.sin(a),
                2 => g.cos(a),
                3 => g.tan(a),
                4 => g.exp(a),
                5 => g.ln(a),
                6 => g.sqrt(a),
                _ => g.neg(a),
            }
        }
        E::Powi(a, n) => {
            let a = build(g, a);
            g.powi(a, *n)
        }
    }
}

/// The same tree through the `Sym` handle (constants unboxed, folded in Rust).
fn build_sym(ctx: &SymContext, e: &E) -> elgen::sym::Sym {
    use elgen::sym::Sym;
    match e {
        E::Leaf(i) => ctx.leaf(LEAVES[*i as usize]),
        E::C(c) => Sym::from_f64(*c),
        E::Bin(o, a, b) => {
            let (a, b) = (build_sym(ctx, a), build_sym(ctx, b));
            match o {
                0 => a + b,
                1 => a - b,
                2 => a * b,
                _ => a / b,
            }
        }
        E::Un(o, a) => {
            let a = build_sym(ctx, a);
            match o {
                1 => a.sin(),
                2 => a.cos(),
                3 => a.tan(),
                4 => a.exp(),
                5 => a.ln(),
                6 => a.sqrt(),
                _ => -a,
            }
        }
        E::Powi(a, n) => build_sym(ctx, a).powi(*n),
    }
}

/// Forward-mode dual evaluation of the tree itself (independent of the graph code),
/// differentiating w.r.t. leaf `wrt` (`Q(0)` also drives `SinQ(0)`, `CosQ(0)`).
fn dual(e: &E, x: &[f64; 4], wrt: Leaf) -> Dual {
    let seed = |l: Leaf, v: f64| Dual::new(v, if l == wrt { 1.0 } else { 0.0 });
    match e {
        E::Leaf(i) => match LEAVES[*i as usize] {
            Leaf::SinQ(0) => seed(Leaf::Q(0), x[0]).sin(),
            Leaf::CosQ(0) => seed(Leaf::Q(0), x[0]).cos(),
            l @ Leaf::Q(0) => seed(l, x[0]),
            l @ Leaf::Q(1) => seed(l, x[1]),
            l @ Leaf::Qd(0) => seed(l, x[2]),
            l => seed(l, x[3]),
        },
        E::C(c) => Dual::from_f64(*c),
        E::Bin(o, a, b) => {
            let (a, b) = (dual(a, x, wrt), dual(b, x, wrt));
            match o {
                0 => a + b,
                1 => a - b,
                2 => a * b,
                _ => a / b,
            }
        }
        E::Un(o, a) => {
            let a = dual(a, x, wrt);
            match o {
                1 => a.sin(),
                2 => a.cos(),
                3 => {
                    let t = a.v.tan();
                    Dual::new(t, a.d * (1.0 + t * t))
                }
                4 => {
                    let v = a.v.exp();
                    Dual::new(v, a.d * v)
                }
                5 => Dual::new(a.v.ln(), a.d / a.v),
                6 => a.sqrt(),
                _ => -a,
            }
        }
        E::Powi(a, n) => {
            let a = dual(a, x, wrt);
            Dual::new(a.v.powi(*n), a.d * *n as f64 * a.v.powi(*n - 1))
        }
    }
}

/// Value and first-order absolute error bound of `root`; `None` when non-finite or
/// ill-conditioned (see the module docs).
fn eval_bound(g: &Graph, root: Id, env: &Env) -> Option<(f64, f64)> {
    let live = g.live(&[root]);
    let vals = g.eval(&live, env);
    let mut v = vec![0.0f64; root.index() + 1];
    let mut b = vec![0.0f64; root.index() + 1];
    const ILL: f64 = 1e-3;
    for (k, &id) in live.iter().enumerate() {
        let r = vals[k];
        if !r.is_finite() {
            return None;
        }
        let val = |i: Id| -> f64 { v[i.index()] };
        let err = |i: Id| -> f64 { b[i.index()] };
        let round = EPS * r.abs() + f64::MIN_POSITIVE;
        let e = match *g.node(id) {
            Node::Const(c) => EPS * c.abs(),
            Node::Leaf(Leaf::SinQ(_) | Leaf::CosQ(_)) => EPS,
            Node::Leaf(_) => 0.0,
            Node::Add(a, c) | Node::Sub(a, c) => err(a) + err(c) + round,
            Node::Mul(a, c) => {
                val(a).abs() * err(c) + val(c).abs() * err(a) + err(a) * err(c) + round
            }
            Node::Div(a, c) => {
                if err(c) > ILL * val(c).abs() {
                    return None;
                }
                (err(a) + r.abs() * err(c)) / val(c).abs() * (1.0 + 2.0 * ILL) + round
            }
            Node::Neg(a) => err(a),
            Node::Sin(a) | Node::Cos(a) => err(a) + EPS,
            Node::Tan(a) => {
                if err(a) > ILL {
                    return None;
                }
                (1.0 + r * r) * err(a) * (1.0 + 10.0 * ILL) + round
            }
            Node::Exp(a) => {
                if err(a) > ILL {
                    return None;
                }
                r.abs() * err(a) * (1.0 + 2.0 * ILL) + round
            }
            Node::Ln(a) => {
                if err(a) > ILL * val(a).abs() {
                    return None;
                }
                err(a) / val(a).abs() * (1.0 + 2.0 * ILL) + round + EPS
            }
            Node::Sqrt(a) => {
                if err(a) > ILL * val(a).abs() {
                    return None;
                }
                if err(a) == 0.0 {
                    round
                } else {
                    err(a) / (2.0 * r.abs()) * (1.0 + 2.0 * ILL) + round
                }
            }
            Node::Powi(a, n) => {
                let n = n as f64;
                if err(a) > ILL * val(a).abs() / n.abs().max(1.0) {
                    return None;
                }
                let prop = if err(a) == 0.0 {
                    0.0
                } else {
                    n.abs() * r.abs() * err(a) / val(a).abs() * (1.0 + 4.0 * ILL)
                };
                prop + (n.abs() + 1.0) * EPS * r.abs() + f64::MIN_POSITIVE
            }
        };
        if !e.is_finite() {
            return None;
        }
        v[id.index()] = r;
        b[id.index()] = e;
    }
    Some((v[root.index()], b[root.index()]))
}

fn env_of(x: &[f64; 4], q: &mut [f64; 2]) -> [f64; 4] {
    q[0] = x[0];
    q[1] = x[1];
    *x
}

fn point() -> impl Strategy<Value = [f64; 4]> {
    [-3.0..3.0f64, -3.0..3.0f64, -3.0..3.0f64, 0.1..3.0f64]
}

static CHECKED: AtomicUsize = AtomicUsize::new(0);
static SEEN: AtomicUsize = AtomicUsize::new(0);

fn evaluate(g: &Graph, root: Id, x: &[f64; 4]) -> Option<(f64, f64)> {
    let mut q = [0.0; 2];
    let x = env_of(x, &mut q);
    let env = Env {
        q: &q,
        qd: &x[2..3],
        qdd: &[],
        params: &x[3..4],
    };
    eval_bound(g, root, &env)
}

/// 512 cases per property, or `PROPTEST_CASES` when set (for longer soak runs).
fn cfg() -> ProptestConfig {
    let base = ProptestConfig::default();
    if std::env::var_os("PROPTEST_CASES").is_some() {
        base
    } else {
        ProptestConfig { cases: 512, ..base }
    }
}

proptest! {
    #![proptest_config(cfg())]

    /// Simplified and plain graphs of the same tree evaluate equal up to rounding.
    #[test]
    fn simplified_equals_plain(e in tree(consts()), pts in prop::collection::vec(point(), 4)) {
        let mut s = Graph::new();
        let mut p = Graph::with_simplification(false);
        let (rs, rp) = (build(&mut s, &e), build(&mut p, &e));
        for x in &pts {
            SEEN.fetch_add(1, Ordering::Relaxed);
            let (Some((vs, es)), Some((vp, ep))) = (evaluate(&s, rs, x), evaluate(&p, rp, x))
            else { continue };
            CHECKED.fetch_add(1, Ordering::Relaxed);
            prop_assert!(
                (vs - vp).abs() <= 4.0 * (es + ep),
                "at {x:?}: simplified {vs} (±{es}) vs plain {vp} (±{ep})"
            );
        }
    }

    /// Building through `Sym` gives bit-identical values to building through `Graph`.
    #[test]
    fn sym_handle_matches_graph(e in tree(wild_consts()), x in point()) {
        let mut g = Graph::new();
        let r = build(&mut g, &e);
        let ctx = SymContext::new();
        let s = build_sym(&ctx, &e);
        let mut q = [0.0; 2];
        let xx = env_of(&x, &mut q);
        let env = Env { q: &q, qd: &xx[2..3], qdd: &[], params: &xx[3..4] };
        let a = g.eval(&[r], &env)[0];
        let b = ctx.eval(&[s], &env)[0];
        prop_assert!(a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan()), "{a} vs {b}");
    }

    /// Any input, including NaN/inf/huge/subnormal constants: no panic anywhere.
    #[test]
    fn no_panic(e in tree(wild_consts()), x in point()) {
        for on in [true, false] {
            let mut g = Graph::with_simplification(on);
            let r = build(&mut g, &e);
            let mut roots = vec![r];
            for l in [Leaf::Q(0), Leaf::Q(1), Leaf::Qd(0), Leaf::Param(0), Leaf::SinQ(0)] {
                let d = g.diff(r, l);
                roots.push(d);
                roots.push(g.diff(d, l));
            }
            let _ = evaluate(&g, r, &x);
            let mut q = [0.0; 2];
            let xx = env_of(&x, &mut q);
            let env = Env { q: &q, qd: &xx[2..3], qdd: &[], params: &xx[3..4] };
            let _ = g.eval(&roots, &env);
            let _ = g.op_count(&roots).to_string();
            let live = g.live(&roots);
            prop_assert!(live.windows(2).all(|w| w[0] < w[1]));
            for id in &live {
                prop_assert!(g.node(*id).children().all(|c| c < *id));
            }
        }
    }

    /// Structural identities, as node ids, for any non-constant expression `e`:
    /// `e·0 = 0·e = e − e = 0` exactly when `e` does not depend on a NaN/inf constant;
    /// `e + 0 = e`, `1·e = e`, `e + e = 2·e`; `−(−e) = e` and `(−e)·e = −(e·e)` when
    /// `−e` is a `Neg` node; `diff` memoized.
    #[test]
    fn structural_identities(e in tree(consts())) {
        let mut g = Graph::new();
        let r = build(&mut g, &e);
        if g.as_const(r).is_some() {
            return Ok(()); // constant folding (signed zeros …), not identities
        }
        let (zero, one, two) = (g.constant(0.0), g.constant(1.0), g.constant(2.0));
        // Folding finite constants can yield inf/NaN (ln 0); such an `e` is kept.
        let finite = !g.depends_on_nonfinite(r);
        let is_zero = |g: &Graph, x: Id| g.as_const(x) == Some(0.0); // 0.0 or −0.0
        let (a, b, c) = (g.mul(r, zero), g.mul(zero, r), g.sub(r, r));
        prop_assert_eq!(is_zero(&g, a), finite);
        prop_assert_eq!(is_zero(&g, b), finite);
        prop_assert_eq!(is_zero(&g, c), finite);
        prop_assert_eq!(g.add(r, zero), r);
        prop_assert_eq!(g.mul(one, r), r);
        // −(−e) = e for Neg nodes (−(a − b) → b − a and friends may re-associate,
        // e.g. −((−2)·x − y) = y + 2x, whose negation is a Neg node again).
        let n = g.neg(r);
        if *g.node(n) == Node::Neg(r) {
            prop_assert_eq!(g.neg(n), r);
        }
        if let Node::Neg(x) = *g.node(r) {
            prop_assert_eq!(n, x);
        }
        let d = g.add(r, r);
        let t = g.mul(two, r);
        prop_assert_eq!(d, t);
        if *g.node(n) == Node::Neg(r) {
            let rr = g.mul(r, r);
            let nrr = g.neg(rr);
            prop_assert_eq!(g.mul(n, r), nrr);
        }
        // memoized: same id on a second call
        let d1 = g.diff(r, Leaf::Q(0));
        prop_assert_eq!(g.diff(r, Leaf::Q(0)), d1);
    }

    /// `diff` agrees with forward-mode duals run on the tree (an independent AD).
    #[test]
    fn diff_matches_dual(e in tree(consts()), x in point(), w in 0usize..4) {
        let wrt = [Leaf::Q(0), Leaf::Q(1), Leaf::Qd(0), Leaf::Param(0)][w];
        let mut s = Graph::new();
        let mut p = Graph::with_simplification(false);
        let (rs, rp) = (build(&mut s, &e), build(&mut p, &e));
        let (ds, dp) = (s.diff(rs, wrt), p.diff(rp, wrt));
        let du = dual(&e, &x, wrt);
        // The dual evaluates the same formulas as the plain derivative graph, so the
        // plain graph's bound stands in for the dual's own rounding.
        if let (Some((vs, es)), Some((_, ep))) = (evaluate(&s, ds, &x), evaluate(&p, dp, &x)) {
            if du.d.is_finite() {
                prop_assert!(
                    (vs - du.d).abs() <= 4.0 * (es + 2.0 * ep),
                    "d/d{wrt} at {x:?}: sym {vs} (±{es}), dual {} (plain ±{ep})", du.d
                );
            }
        }
    }

    /// `diff` agrees with central finite differences.
    ///
    /// With step h, (f(x+h) − f(x−h))/2h − f'(x) = h²/6 f'''(ξ) + rounding, the rounding
    /// being at most (E(x+h) + E(x−h))/2h with E the evaluation bounds. f''' is the
    /// symbolic third derivative evaluated at x−h, x, x+h (points where it varies by
    /// more than a factor 2 there are skipped: the Taylor model does not hold). The test
    /// allows twice the truncation bound plus four times the rounding bound.
    #[test]
    fn diff_matches_finite_differences(e in tree(consts()), x in point(), w in 0usize..4) {
        let wrt = [Leaf::Q(0), Leaf::Q(1), Leaf::Qd(0), Leaf::Param(0)][w];
        let k = [0, 1, 2, 3][w];
        let mut g = Graph::new();
        let f = build(&mut g, &e);
        let d1 = g.diff(f, wrt);
        let d2 = g.diff(d1, wrt);
        let d3 = g.diff(d2, wrt);
        let h = 1e-6 * x[k].abs().max(1.0);
        let at = |s: f64| { let mut y = x; y[k] += s; y };
        let (Some((fp, ep)), Some((fm, em)), Some((d, _))) =
            (evaluate(&g, f, &at(h)), evaluate(&g, f, &at(-h)), evaluate(&g, d1, &x))
        else { return Ok(()) };
        let mut t3 = Vec::new();
        for s in [-h, 0.0, h] {
            match evaluate(&g, d3, &at(s)) {
                Some((v, _)) => t3.push(v.abs()),
                None => return Ok(()),
            }
        }
        let (lo, hi) = t3.iter().fold((f64::MAX, 0.0f64), |(l, u), &v| (l.min(v), u.max(v)));
        if hi > 2.0 * lo + 1e-3 {
            return Ok(());
        }
        // The step actually taken (x ± h is rounded).
        let step = at(h)[k] - at(-h)[k];
        let fd = (fp - fm) / step;
        let tol = 2.0 * h * h / 6.0 * hi + 4.0 * (ep + em) / step;
        prop_assert!((fd - d).abs() <= tol, "d/d{wrt} at {x:?}: fd {fd}, sym {d}, tol {tol}");
    }
}

#[test]
fn enough_points_checked() {
    // Run the comparison on a fixed batch of trees and make sure most points are not
    // skipped (the skip rules must not swallow the test).
    use proptest::strategy::ValueTree;
    use proptest::test_runner::TestRunner;
    let mut runner = TestRunner::deterministic();
    let (mut seen, mut checked) = (0, 0);
    for _ in 0..300 {
        let e = tree(consts()).new_tree(&mut runner).unwrap().current();
        let x = point().new_tree(&mut runner).unwrap().current();
        let mut s = Graph::new();
        let mut p = Graph::with_simplification(false);
        let (rs, rp) = (build(&mut s, &e), build(&mut p, &e));
        seen += 1;
        if evaluate(&s, rs, &x).is_some() && evaluate(&p, rp, &x).is_some() {
            checked += 1;
        }
    }
    let _ = (&SEEN, &CHECKED);
    assert!(
        checked * 2 > seen,
        "only {checked} of {seen} points checked"
    );
}
