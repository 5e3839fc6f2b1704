//! Symbolic expression graph: a hash-consed arena with simplification on construction,
//! `sin q_i`/`cos q_i` as first-class leaves, memoized differentiation, evaluation and
//! operation counts.
//!
//! - [`Graph`] owns the nodes ([`Node`], addressed by [`Id`]); children always have
//!   smaller ids than parents, so increasing id order is a topological order and
//!   [`Graph::live`] is what an emitter walks.
//! - [`Sym`] is the symbolic [`Scalar`](crate::scalar::Scalar): an unboxed constant or a
//!   node of a shared graph, so the generic algorithms can call `S::from_f64` without a
//!   graph in reach. [`SymContext`] creates the inputs.
//! - Simplification rules are local and O(1) per constructed node (see the constructors
//!   in `simplify.rs`): constant folding; `x+0`, `x·1`, `x·0 → 0`, `0/x → 0`, `x/1`,
//!   `x/c → (1/c)·x`; operands of `+` and `·` ordered by id; negations and constant
//!   factors pulled outward; like terms `k₁x ± k₂x → (k₁±k₂)x` (so `x − x → 0`);
//!   common factors `k·u ± k·v → k·(u ± v)`, `f·x ± f·y → f·(x ± y)`;
//!   cancellation `(x + y) − y → x`, `(x − y) + y → x`, `x − (x − y) → y`;
//!   `k sin²q + k cos²q → k`; `sin q_i → SinQ(i)`; `powi` folding. Rules that would drop
//!   a subexpression never fire when it depends on a NaN/inf constant.
//! - Simplification only changes results by floating-point rounding (reassociated
//!   constant factors, `x/c → (1/c)·x`, factoring); it does not apply identities that
//!   fail at special points (`x/x`, `exp(ln x)`, `sqrt(x²)`) except `x·0 → 0`, `0/x → 0`,
//!   `x − x → 0` and the cancellations, which the rigid-body algorithms rely on and which
//!   differ only where the dropped term is non-finite at run time (or at `0/0`).
//! - Hash-consing is local: it finds equal nodes, not equal values (`a·(b+c)` and
//!   `a·b + a·c` stay distinct unless a rule maps one onto the other).
//!
//! ```
//! use elgen::scalar::Scalar;
//! use elgen::sym::{Env, Leaf, SymContext};
//!
//! let ctx = SymContext::new();
//! let (m, l, q0) = (ctx.param(0), ctx.param(1), ctx.q(0));
//! let e = m.clone() * l.clone() * q0.cos(); // m·l·cos(q0), cos(q0) is a leaf
//! let de = e.diff(Leaf::Q(0)); // −(m·l·sin(q0))
//!
//! let (q, p) = ([0.3], [2.0, 0.5]);
//! let env = Env { q: &q, params: &p, ..Env::default() };
//! let v = ctx.eval(&[e.clone(), de.clone()], &env);
//! assert!((v[0] - 2.0 * 0.5 * 0.3f64.cos()).abs() < 1e-15);
//! assert!((v[1] + 2.0 * 0.5 * 0.3f64.sin()).abs() < 1e-15);
//!
//! let roots = ctx.ids(&[e, de]);
//! let n = ctx.graph().op_count(&roots);
//! // m·l shared; (m·l)·cos, (m·l)·sin; one negation; sin q0 and cos q0 once each.
//! assert_eq!((n.mul, n.add, n.neg, n.trig), (3, 0, 1, 2));
//! println!("{n}");
//! ```

mod count;
mod diff;
mod eval;
mod graph;
mod handle;
mod simplify;
#[cfg(test)]
mod tests;

pub use count::{angles, OpCount};
pub use eval::Env;
pub use graph::{Graph, Id, Leaf, Node, NodeLimitExceeded};
pub use handle::{Sym, SymContext};
