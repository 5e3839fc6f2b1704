//! Forward-mode symbolic differentiation through the DAG, memoized per `(node, leaf)`.

use super::graph::{FxMap, Graph, Id, Leaf, Node};

impl Graph {
    /// `∂e/∂wrt`, built with the (simplifying) constructors.
    ///
    /// `wrt` is normally [`Leaf::Q`], [`Leaf::Qd`], [`Leaf::Qdd`] or [`Leaf::Param`]; the
    /// trigonometric leaves follow the chain rule (`∂ SinQ(i)/∂ Q(i) = CosQ(i)`,
    /// `∂ CosQ(i)/∂ Q(i) = −SinQ(i)`). Passing a `SinQ`/`CosQ` leaf as `wrt` treats it as
    /// an independent input.
    ///
    /// Results are memoized per `(node, wrt)`, so differentiating many outputs of one
    /// graph w.r.t. the same input costs time linear in the (not yet differentiated)
    /// graph size; each node is differentiated at most once per input.
    pub fn diff(&mut self, e: Id, wrt: Leaf) -> Id {
        if let Some(&d) = self.diff_memo.get(&(e, wrt)) {
            return d;
        }
        // Collect the nodes below `e` whose derivative is not memoized yet.
        let mut todo = Vec::new();
        let mut seen: FxMap<Id, ()> = FxMap::default();
        let mut stack = vec![e];
        seen.insert(e, ());
        while let Some(id) = stack.pop() {
            todo.push(id);
            for c in self.node(id).children() {
                if !self.diff_memo.contains_key(&(c, wrt)) && seen.insert(c, ()).is_none() {
                    stack.push(c);
                }
            }
        }
        todo.sort_unstable();
        for id in todo {
            let d = self.diff_node(id, wrt);
            self.diff_memo.insert((id, wrt), d);
        }
        self.diff_memo[&(e, wrt)]
    }

    /// Derivative of one node, its children's derivatives being memoized.
    fn diff_node(&mut self, e: Id, wrt: Leaf) -> Id {
        let node = *self.node(e);
        let d = |g: &Graph, c: Id| g.diff_memo[&(c, wrt)];
        let zero = |g: &mut Graph| g.constant(0.0);
        if let Node::Leaf(l) = node {
            return match (l, wrt) {
                _ if l == wrt => self.constant(1.0),
                (Leaf::SinQ(i), Leaf::Q(j)) if i == j => self.leaf(Leaf::CosQ(i)),
                (Leaf::CosQ(i), Leaf::Q(j)) if i == j => {
                    let s = self.leaf(Leaf::SinQ(i));
                    self.neg(s)
                }
                _ => zero(self),
            };
        }
        if let Node::Const(_) = node {
            return zero(self);
        }
        // The derivative is linear in the children's derivatives: all zero → zero.
        if node
            .children()
            .all(|c| self.as_const(d(self, c)) == Some(0.0))
        {
            return zero(self);
        }
        match node {
            Node::Const(_) | Node::Leaf(_) => unreachable!(),
            Node::Add(a, b) => {
                let (da, db) = (d(self, a), d(self, b));
                self.add(da, db)
            }
            Node::Sub(a, b) => {
                let (da, db) = (d(self, a), d(self, b));
                self.sub(da, db)
            }
            Node::Mul(a, b) => {
                let (da, db) = (d(self, a), d(self, b));
                let l = self.mul(da, b);
                let r = self.mul(a, db);
                self.add(l, r)
            }
            Node::Div(a, b) => {
                // d(a/b) = (da − (a/b)·db) / b, reusing the node a/b itself.
                let (da, db) = (d(self, a), d(self, b));
                let t = self.mul(e, db);
                let n = self.sub(da, t);
                self.div(n, b)
            }
            Node::Neg(a) => {
                let da = d(self, a);
                self.neg(da)
            }
            Node::Sin(a) => {
                let da = d(self, a);
                let c = self.cos(a);
                self.mul(c, da)
            }
            Node::Cos(a) => {
                let da = d(self, a);
                let s = self.sin(a);
                let p = self.mul(s, da);
                self.neg(p)
            }
            Node::Tan(a) => {
                // d tan a = (1 + tan² a) da
                let da = d(self, a);
                let t2 = self.mul(e, e);
                let one = self.constant(1.0);
                let f = self.add(one, t2);
                self.mul(f, da)
            }
            Node::Exp(a) => {
                let da = d(self, a);
                self.mul(e, da)
            }
            Node::Ln(a) => {
                let da = d(self, a);
                self.div(da, a)
            }
            Node::Sqrt(a) => {
                // d √a = da / (2 √a)
                let da = d(self, a);
                let two = self.constant(2.0);
                let den = self.mul(two, e);
                self.div(da, den)
            }
            Node::Powi(a, n) => {
                // d a^n = n a^(n−1) da
                let da = d(self, a);
                let p = match n.checked_sub(1) {
                    Some(m) => self.powi(a, m),
                    None => self.div(e, a),
                };
                let k = self.constant(n as f64);
                let f = self.mul(k, p);
                self.mul(f, da)
            }
        }
    }
}
