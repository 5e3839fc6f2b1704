//! Numeric evaluation and liveness.

use super::graph::{Graph, Id, Leaf, Node};

/// Numeric values of the inputs for [`Graph::eval`]. `SinQ(i)`/`CosQ(i)` are computed
/// from `q[i]`.
#[derive(Clone, Copy, Debug, Default)]
pub struct Env<'a> {
    /// Coordinates `q`.
    pub q: &'a [f64],
    /// Velocities `q̇`.
    pub qd: &'a [f64],
    /// Accelerations `q̈`.
    pub qdd: &'a [f64],
    /// Runtime parameters.
    pub params: &'a [f64],
}

impl<'a> Env<'a> {
    /// An environment from its four slices.
    pub fn new(q: &'a [f64], qd: &'a [f64], qdd: &'a [f64], params: &'a [f64]) -> Self {
        Env { q, qd, qdd, params }
    }

    /// The value of leaf `l`. Panics (programming error) if the slice is too short.
    pub fn leaf(&self, l: Leaf) -> f64 {
        let get = |s: &[f64], name: &str, i: u32| -> f64 {
            *s.get(i as usize).unwrap_or_else(|| {
                panic!(
                    "sym::Env: leaf {l} needs {name}[{i}] but {name} has {} entries",
                    s.len()
                )
            })
        };
        match l {
            Leaf::Q(i) => get(self.q, "q", i),
            Leaf::Qd(i) => get(self.qd, "qd", i),
            Leaf::Qdd(i) => get(self.qdd, "qdd", i),
            Leaf::Param(i) => get(self.params, "params", i),
            Leaf::SinQ(i) => get(self.q, "q", i).sin(),
            Leaf::CosQ(i) => get(self.q, "q", i).cos(),
        }
    }
}

impl Graph {
    /// The nodes reachable from `roots`, in increasing id (topological) order.
    pub fn live(&self, roots: &[Id]) -> Vec<Id> {
        let Some(max) = roots.iter().max() else {
            return Vec::new();
        };
        let mut mark = vec![false; max.index() + 1];
        let mut stack: Vec<Id> = Vec::new();
        let mut out = Vec::new();
        for &r in roots {
            if !mark[r.index()] {
                mark[r.index()] = true;
                stack.push(r);
            }
        }
        while let Some(id) = stack.pop() {
            out.push(id);
            for c in self.node(id).children() {
                if !mark[c.index()] {
                    mark[c.index()] = true;
                    stack.push(c);
                }
            }
        }
        out.sort_unstable();
        out
    }

    /// For each of `roots`, the coordinates `k` (ascending) it depends on through
    /// `Q(k)`, `SinQ(k)` or `CosQ(k)`: exactly those whose partial derivative
    /// ([`Graph::diff`] by `Q(k)`) is not structurally zero. One pass over the live
    /// nodes, a bit set of the coordinates per node: time and memory O(live nodes ×
    /// coordinates / 64).
    pub fn coordinate_dependencies(&self, roots: &[Id]) -> Vec<Vec<u32>> {
        let live = self.live(roots);
        let coordinate = |id: Id| match self.node(id) {
            Node::Leaf(Leaf::Q(k) | Leaf::SinQ(k) | Leaf::CosQ(k)) => Some(*k as usize),
            _ => None,
        };
        let words = live
            .iter()
            .filter_map(|&id| coordinate(id))
            .max()
            .map_or(0, |k| k / 64 + 1);
        if words == 0 {
            return vec![Vec::new(); roots.len()];
        }
        // live is sorted: its last id is the largest
        let mut position = vec![0usize; live.last().map_or(0, |id| id.index() + 1)];
        let mut bits = vec![0u64; live.len() * words];
        for (p, &id) in live.iter().enumerate() {
            position[id.index()] = p;
            if let Some(k) = coordinate(id) {
                bits[p * words + k / 64] |= 1 << (k % 64);
            }
            for c in self.node(id).children() {
                let pc = position[c.index()];
                for w in 0..words {
                    bits[p * words + w] |= bits[pc * words + w];
                }
            }
        }
        roots
            .iter()
            .map(|r| {
                let row = &bits[position[r.index()] * words..][..words];
                (0..words * 64)
                    .filter(|&k| row[k / 64] >> (k % 64) & 1 == 1)
                    .map(|k| k as u32)
                    .collect()
            })
            .collect()
    }

    /// Evaluate `roots` at `env`, visiting only the live subgraph. Follows IEEE
    /// semantics (NaN/inf propagate; no panic) except that a leaf index beyond its
    /// `env` slice panics.
    pub fn eval(&self, roots: &[Id], env: &Env) -> Vec<f64> {
        let live = self.live(roots);
        let n = live.last().map_or(0, |l| l.index() + 1);
        let mut v = vec![0.0f64; n];
        for id in live {
            let x = |i: Id| v[i.index()];
            v[id.index()] = match *self.node(id) {
                Node::Const(c) => c,
                Node::Leaf(l) => env.leaf(l),
                Node::Add(a, b) => x(a) + x(b),
                Node::Sub(a, b) => x(a) - x(b),
                Node::Mul(a, b) => x(a) * x(b),
                Node::Div(a, b) => x(a) / x(b),
                Node::Neg(a) => -x(a),
                Node::Sin(a) => x(a).sin(),
                Node::Cos(a) => x(a).cos(),
                Node::Tan(a) => x(a).tan(),
                Node::Exp(a) => x(a).exp(),
                Node::Ln(a) => x(a).ln(),
                Node::Sqrt(a) => x(a).sqrt(),
                Node::Powi(a, k) => x(a).powi(k),
            };
        }
        roots.iter().map(|r| v[r.index()]).collect()
    }
}

impl Graph {
    /// A readable listing of the live subgraph of `roots`, one `tN = …` line per node
    /// (constants and leaves inline), for debugging and docs.
    pub fn dump(&self, roots: &[Id]) -> String {
        use std::fmt::Write;
        let name = |i: Id| match *self.node(i) {
            Node::Const(c) => format!("{c:?}"),
            Node::Leaf(l) => l.to_string(),
            _ => format!("t{}", i.0),
        };
        let mut s = String::new();
        for id in self.live(roots) {
            let rhs = match *self.node(id) {
                Node::Const(_) | Node::Leaf(_) => continue,
                Node::Add(a, b) => format!("{} + {}", name(a), name(b)),
                Node::Sub(a, b) => format!("{} - {}", name(a), name(b)),
                Node::Mul(a, b) => format!("{} * {}", name(a), name(b)),
                Node::Div(a, b) => format!("{} / {}", name(a), name(b)),
                Node::Neg(a) => format!("-{}", name(a)),
                Node::Sin(a) => format!("sin({})", name(a)),
                Node::Cos(a) => format!("cos({})", name(a)),
                Node::Tan(a) => format!("tan({})", name(a)),
                Node::Exp(a) => format!("exp({})", name(a)),
                Node::Ln(a) => format!("ln({})", name(a)),
                Node::Sqrt(a) => format!("sqrt({})", name(a)),
                Node::Powi(a, n) => format!("{}^{n}", name(a)),
            };
            let _ = writeln!(s, "t{} = {rhs}", id.0);
        }
        let r: Vec<String> = roots.iter().map(|&r| name(r)).collect();
        let _ = writeln!(s, "roots: {}", r.join(", "));
        s
    }
}
