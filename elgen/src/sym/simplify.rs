//! Simplifying constructors. Every rule is local (looks at most two levels down), so
//! construction stays O(1) per node.
//!
//! Canonical form maintained in a simplifying graph:
//! - a product with a constant factor is `Mul(Const c, x)` with `c ∉ {0, 1, −1}` (unless
//!   `x` depends on a NaN/inf constant) and `x` itself neither a constant, a `Neg` nor a
//!   constant multiple;
//! - operands of `Add` and of non-constant `Mul` are ordered by id;
//! - negations are pulled outward: no `Neg(Neg x)`, `Neg(Sub ..)`, `Neg(Mul(Const, ..))`;
//! - constant offsets are outermost and merged: a sum with a constant is `Add(x, Const c)`
//!   with `x` not itself such a sum, and `x − c` is `x + (−c)`; two constants that cancel
//!   to within 8 ε of their magnitude (rounding noise of constant arithmetic, e.g. the
//!   same inertia summed in two orders) cancel exactly.

use super::graph::{Graph, Id, Leaf, Node};

impl Graph {
    /// Split `id` into `(k, base)` with `id = k · base` (`base = None` means `id = k`).
    fn split(&self, id: Id) -> (f64, Option<Id>) {
        match *self.node(id) {
            Node::Const(c) => (c, None),
            Node::Neg(x) => (-1.0, Some(x)),
            Node::Mul(a, x) => match *self.node(a) {
                Node::Const(c) => (c, Some(x)),
                _ => (1.0, Some(id)),
            },
            _ => (1.0, Some(id)),
        }
    }

    /// `k · x` in canonical form, `x` a base (as returned by `split`).
    fn scale(&mut self, k: f64, x: Option<Id>) -> Id {
        let Some(x) = x else {
            return self.constant(k);
        };
        if k == 1.0 {
            x
        } else if k == -1.0 {
            self.neg(x)
        } else if k == 0.0 && !self.is_nonfinite(x) {
            self.constant(0.0)
        } else {
            let c = self.constant(k);
            self.intern(Node::Mul(c, x))
        }
    }

    fn is_zero(&self, id: Id) -> bool {
        self.as_const(id) == Some(0.0)
    }

    /// `Some(x)` if `id` is `x·x` (or `x^2`).
    fn square_of(&self, id: Id) -> Option<Id> {
        match *self.node(id) {
            Node::Mul(a, b) if a == b => Some(a),
            Node::Powi(a, 2) => Some(a),
            _ => None,
        }
    }

    /// Whether `u + v` is `sin²x + cos²x` (either order).
    fn is_pythagorean(&self, u: Id, v: Id) -> bool {
        let (Some(s), Some(c)) = (self.square_of(u), self.square_of(v)) else {
            return false;
        };
        let pair = |s: Id, c: Id| match (self.node(s), self.node(c)) {
            (Node::Leaf(Leaf::SinQ(i)), Node::Leaf(Leaf::CosQ(j))) => i == j,
            (Node::Sin(x), Node::Cos(y)) => x == y,
            _ => false,
        };
        pair(s, c) || pair(c, s)
    }

    /// `Some((x, c))` if `id` is `x + c` with `c` a constant (`Add` with a constant
    /// operand; `x` is never itself such a sum in a simplifying graph).
    fn offset(&self, id: Id) -> Option<(Id, f64)> {
        match *self.node(id) {
            Node::Add(p, q) => match (self.as_const(p), self.as_const(q)) {
                (Some(c), None) => Some((q, c)),
                (None, Some(c)) => Some((p, c)),
                _ => None,
            },
            _ => None,
        }
    }

    /// `x + c` in canonical form: constants merged, a cancellation to within rounding of
    /// the merged constants (|c1 + c2| ≤ 8 ε max(|c1|, |c2|)) taken as exact zero.
    fn plus_const(&mut self, x: Id, c1: f64, c2: f64) -> Id {
        let c = c1 + c2;
        let c = if c.abs() <= 8.0 * f64::EPSILON * c1.abs().max(c2.abs()) {
            0.0
        } else {
            c
        };
        if c == 0.0 {
            return x;
        }
        let k = self.constant(c);
        let (a, b) = Self::ordered(x, k);
        self.intern(Node::Add(a, b))
    }

    /// Constant offsets pulled outward so that they merge: `(x + c1) + c2 → x + (c1 + c2)`,
    /// `(x + c) ± y → (x ± y) + c`, `y − (x + c) → (y − x) − c`, `c1 − (x + c2) →
    /// (c1 − c2) − x` (`x − c` is kept as `x + (−c)`). `None` if no rule applies.
    fn add_offsets(&mut self, a: Id, b: Id, minus: bool) -> Option<Id> {
        // x ± x is the like-term rule's (2·x, 0)
        if a == b || self.is_nonfinite(a) || self.is_nonfinite(b) {
            return None;
        }
        let sign = if minus { -1.0 } else { 1.0 };
        let (ca, cb) = (self.as_const(a), self.as_const(b));
        let (oa, ob) = (self.offset(a), self.offset(b));
        match (ca, cb, oa, ob) {
            // (x + c1) ± c2
            (None, Some(c2), Some((x, c1)), _) => Some(self.plus_const(x, c1, sign * c2)),
            // x − c (not an offset) → x + (−c)
            (None, Some(c2), None, _) if minus => Some(self.plus_const(a, 0.0, -c2)),
            // c1 + (x + c2)
            (Some(c1), None, _, Some((x, c2))) if !minus => Some(self.plus_const(x, c1, c2)),
            // c1 − (x + c2) → (c1 − c2) − x
            (Some(c1), None, _, Some((x, c2))) => {
                let k = self.constant(c1 - c2);
                Some(self.sub(k, x))
            }
            (None, None, Some((x, c1)), Some((y, c2))) => {
                let s = if minus {
                    self.sub(x, y)
                } else {
                    self.add(x, y)
                };
                Some(self.plus_const_any(s, c1, sign * c2))
            }
            (None, None, Some((x, c1)), None) => {
                let s = if minus {
                    self.sub(x, b)
                } else {
                    self.add(x, b)
                };
                Some(self.plus_const_any(s, c1, 0.0))
            }
            (None, None, None, Some((y, c2))) => {
                let s = if minus {
                    self.sub(a, y)
                } else {
                    self.add(a, y)
                };
                Some(self.plus_const_any(s, 0.0, sign * c2))
            }
            _ => None,
        }
    }

    /// Like terms one level down: `(p ± k1·v) ± k2·v → p ± (k1 ± k2)·v` (and with the
    /// like term first, or the sum on the right of `+`), so that `y + 0.176 x − 0.088 x −
    /// 0.088 x` collapses to `y`. Coefficients that cancel to within 8 ε are zero.
    fn merge_like(&mut self, a: Id, b: Id, minus: bool) -> Option<Id> {
        if a == b || self.is_nonfinite(a) || self.is_nonfinite(b) {
            return None;
        }
        let sign = if minus { -1.0 } else { 1.0 };
        let combine = |k1: f64, k2: f64| {
            let k = k1 + k2;
            if k.abs() <= 8.0 * f64::EPSILON * k1.abs().max(k2.abs()) {
                0.0
            } else {
                k
            }
        };
        let (kb, vb) = self.split(b);
        let vb = vb?;
        // a = p + q or p − q, with q or p like b
        let (p, q, q_sign) = match *self.node(a) {
            Node::Add(p, q) => (p, q, 1.0),
            Node::Sub(p, q) => (p, q, -1.0),
            _ => {
                // a + (p ± q) with p or q like a
                if minus {
                    return None;
                }
                return match *self.node(b) {
                    Node::Add(..) | Node::Sub(..) => self.merge_like(b, a, false),
                    _ => None,
                };
            }
        };
        let (kq, vq) = self.split(q);
        if vq == Some(vb) && self.as_const(q).is_none() {
            let k = combine(q_sign * kq, sign * kb);
            let t = self.scale(k.abs(), Some(vb));
            return Some(if k < 0.0 {
                self.sub(p, t)
            } else {
                self.add(p, t)
            });
        }
        let (kp, vp) = self.split(p);
        if vp == Some(vb) && self.as_const(p).is_none() {
            let k = combine(kp, sign * kb);
            let t = self.scale(k, Some(vb));
            return Some(if q_sign < 0.0 {
                self.sub(t, q)
            } else {
                self.add(t, q)
            });
        }
        None
    }

    /// `s + c1 + c2` for any `s` (which may itself have become a constant or an offset).
    fn plus_const_any(&mut self, s: Id, c1: f64, c2: f64) -> Id {
        if let Some(v) = self.as_const(s) {
            return self.constant(v + c1 + c2);
        }
        match self.offset(s) {
            Some((x, c0)) => {
                let c = c0 + c1;
                self.plus_const(x, c, c2)
            }
            None => self.plus_const(s, c1, c2),
        }
    }

    fn ordered(a: Id, b: Id) -> (Id, Id) {
        if a <= b {
            (a, b)
        } else {
            (b, a)
        }
    }

    /// `a + b`.
    pub fn add(&mut self, a: Id, b: Id) -> Id {
        if !self.simplify {
            return self.intern(Node::Add(a, b));
        }
        if let (Some(x), Some(y)) = (self.as_const(a), self.as_const(b)) {
            return self.constant(x + y);
        }
        if self.is_zero(a) {
            return b;
        }
        if self.is_zero(b) {
            return a;
        }
        // (x − y) + y → x
        match (*self.node(a), *self.node(b)) {
            (Node::Sub(x, y), _) if y == b && !self.is_nonfinite(b) => return x,
            (_, Node::Sub(x, y)) if y == a && !self.is_nonfinite(a) => return x,
            _ => {}
        }
        if let Some(r) = self.add_offsets(a, b, false) {
            return r;
        }
        if let Some(r) = self.merge_like(a, b, false) {
            return r;
        }
        let (ka, xa) = self.split(a);
        let (kb, xb) = self.split(b);
        if let (Some(u), Some(v)) = (xa, xb) {
            if u == v {
                // scale() keeps `0·u` when u depends on NaN/inf, so this is safe.
                return self.scale(ka + kb, Some(u));
            }
            if ka == kb && self.is_pythagorean(u, v) {
                return self.constant(ka);
            }
            if kb < 0.0 {
                // a + (−k)·v → a − k·v
                let t = self.scale(-kb, Some(v));
                return self.sub(a, t);
            }
            if ka < 0.0 {
                let t = self.scale(-ka, Some(u));
                return self.sub(b, t);
            }
        }
        if let (Some(u), Some(v)) = (xa, xb) {
            if let Some(r) = self.factor(ka, u, kb, v, false) {
                return r;
            }
        }
        let (a, b) = Self::ordered(a, b);
        self.intern(Node::Add(a, b))
    }

    /// `a − b`.
    pub fn sub(&mut self, a: Id, b: Id) -> Id {
        if !self.simplify {
            return self.intern(Node::Sub(a, b));
        }
        if let (Some(x), Some(y)) = (self.as_const(a), self.as_const(b)) {
            return self.constant(x - y);
        }
        if self.is_zero(b) {
            return a;
        }
        if self.is_zero(a) {
            return self.neg(b);
        }
        // (x + y) − y → x, (x + y) − x → y, x − (x − y) → y
        match (*self.node(a), *self.node(b)) {
            (Node::Add(x, y), _) if y == b && !self.is_nonfinite(b) => return x,
            (Node::Add(x, y), _) if x == b && !self.is_nonfinite(b) => return y,
            (_, Node::Sub(x, y)) if x == a && !self.is_nonfinite(a) => return y,
            _ => {}
        }
        if let Some(r) = self.add_offsets(a, b, true) {
            return r;
        }
        if let Some(r) = self.merge_like(a, b, true) {
            return r;
        }
        let (ka, xa) = self.split(a);
        let (kb, xb) = self.split(b);
        if let (Some(u), Some(v)) = (xa, xb) {
            if u == v {
                // scale() keeps `0·u` when u depends on NaN/inf, so this is safe.
                return self.scale(ka - kb, Some(u));
            }
            if kb < 0.0 {
                // a − (−k)·v → a + k·v
                let t = self.scale(-kb, Some(v));
                return self.add(a, t);
            }
            if ka == -1.0 {
                // (−u) − b → −(u + b); for other k, (−k)·u − b is as cheap as is.
                let s = self.add(u, b);
                return self.neg(s);
            }
        }
        if let (Some(u), Some(v)) = (xa, xb) {
            if let Some(r) = self.factor(ka, u, kb, v, true) {
                return r;
            }
        }
        self.intern(Node::Sub(a, b))
    }

    /// Common-factor extraction for `ka·u ± kb·v`: `k·u ± k·v → k·(u ± v)` and
    /// `ka·(f·x) ± kb·(f·y) → f·(ka·x ± kb·y)`.
    fn factor(&mut self, ka: f64, u: Id, kb: f64, v: Id, minus: bool) -> Option<Id> {
        let comb = |g: &mut Graph, x: Id, y: Id| if minus { g.sub(x, y) } else { g.add(x, y) };
        if ka == kb && ka != 1.0 && ka.is_finite() {
            let s = comb(self, u, v);
            return Some(self.scale(ka, Some(s)));
        }
        let (Node::Mul(p1, p2), Node::Mul(r1, r2)) = (*self.node(u), *self.node(v)) else {
            return None;
        };
        let (f, x, y) = if p1 == r1 {
            (p1, p2, r2)
        } else if p1 == r2 {
            (p1, p2, r1)
        } else if p2 == r1 {
            (p2, p1, r2)
        } else if p2 == r2 {
            (p2, p1, r1)
        } else {
            return None;
        };
        if self.as_const(f).is_some() {
            return None;
        }
        let x = self.scale(ka, Some(x));
        let y = self.scale(kb, Some(y));
        let s = comb(self, x, y);
        Some(self.mul(f, s))
    }

    /// `a · b`.
    pub fn mul(&mut self, a: Id, b: Id) -> Id {
        if !self.simplify {
            return self.intern(Node::Mul(a, b));
        }
        if let (Some(x), Some(y)) = (self.as_const(a), self.as_const(b)) {
            return self.constant(x * y);
        }
        let (ka, xa) = self.split(a);
        let (kb, xb) = self.split(b);
        let k = ka * kb;
        let base = match (xa, xb) {
            (Some(u), Some(v)) => {
                if k == 0.0 && !self.is_nonfinite(u) && !self.is_nonfinite(v) {
                    return self.constant(0.0);
                }
                let (u, v) = Self::ordered(u, v);
                Some(self.intern(Node::Mul(u, v)))
            }
            (Some(u), None) | (None, Some(u)) => Some(u),
            (None, None) => None,
        };
        self.scale(k, base)
    }

    /// `a / b`.
    pub fn div(&mut self, a: Id, b: Id) -> Id {
        if !self.simplify {
            return self.intern(Node::Div(a, b));
        }
        if let (Some(x), Some(y)) = (self.as_const(a), self.as_const(b)) {
            return self.constant(x / y);
        }
        if let Some(c) = self.as_const(b) {
            if c == 1.0 {
                return a;
            }
            if c == -1.0 {
                return self.neg(a);
            }
            let r = 1.0 / c;
            if c.is_finite() && c != 0.0 && r.is_finite() && r != 0.0 {
                // x / c → (1/c)·x: one rounding more, one division less.
                let r = self.constant(r);
                return self.mul(r, a);
            }
            return self.intern(Node::Div(a, b));
        }
        if self.is_zero(a) && !self.is_nonfinite(b) {
            return a;
        }
        let (ka, xa) = self.split(a);
        let (kb, xb) = self.split(b);
        let k = ka / kb;
        let Some(v) = xb else {
            return self.intern(Node::Div(a, b));
        };
        if !(kb.is_finite() && kb != 0.0 && k.is_finite() && k != 0.0) {
            return self.intern(Node::Div(a, b));
        }
        match xa {
            // c / (k·v) → (c/k) / v
            None => {
                let c = self.constant(k);
                self.intern(Node::Div(c, v))
            }
            // (ka·u) / (kb·v) → (ka/kb)·(u/v)
            Some(u) => {
                let q = self.intern(Node::Div(u, v));
                self.scale(k, Some(q))
            }
        }
    }

    /// `−a`.
    pub fn neg(&mut self, a: Id) -> Id {
        if !self.simplify {
            return self.intern(Node::Neg(a));
        }
        match *self.node(a) {
            Node::Const(c) => self.constant(-c),
            Node::Neg(x) => x,
            Node::Sub(x, y) => self.sub(y, x),
            Node::Mul(c, x) => match self.as_const(c) {
                Some(k) => self.scale(-k, Some(x)),
                None => self.intern(Node::Neg(a)),
            },
            _ => self.intern(Node::Neg(a)),
        }
    }

    /// `sin a`; `sin(q_i)` becomes the leaf [`Leaf::SinQ`]`(i)` (also without
    /// simplification).
    pub fn sin(&mut self, a: Id) -> Id {
        if let Node::Leaf(Leaf::Q(i)) = *self.node(a) {
            return self.leaf(Leaf::SinQ(i));
        }
        if !self.simplify {
            return self.intern(Node::Sin(a));
        }
        match *self.node(a) {
            Node::Const(c) => self.constant(c.sin()),
            Node::Neg(x) => {
                let s = self.sin(x);
                self.neg(s)
            }
            _ => self.intern(Node::Sin(a)),
        }
    }

    /// `cos a`; `cos(q_i)` becomes the leaf [`Leaf::CosQ`]`(i)` (also without
    /// simplification).
    pub fn cos(&mut self, a: Id) -> Id {
        if let Node::Leaf(Leaf::Q(i)) = *self.node(a) {
            return self.leaf(Leaf::CosQ(i));
        }
        if !self.simplify {
            return self.intern(Node::Cos(a));
        }
        match *self.node(a) {
            Node::Const(c) => self.constant(c.cos()),
            Node::Neg(x) => self.cos(x),
            _ => self.intern(Node::Cos(a)),
        }
    }

    /// `tan a`.
    pub fn tan(&mut self, a: Id) -> Id {
        if !self.simplify {
            return self.intern(Node::Tan(a));
        }
        match *self.node(a) {
            Node::Const(c) => self.constant(c.tan()),
            Node::Neg(x) => {
                let t = self.tan(x);
                self.neg(t)
            }
            _ => self.intern(Node::Tan(a)),
        }
    }

    /// `exp a`.
    pub fn exp(&mut self, a: Id) -> Id {
        if !self.simplify {
            return self.intern(Node::Exp(a));
        }
        match self.as_const(a) {
            Some(c) => self.constant(c.exp()),
            None => self.intern(Node::Exp(a)),
        }
    }

    /// Natural logarithm of `a`.
    pub fn ln(&mut self, a: Id) -> Id {
        if !self.simplify {
            return self.intern(Node::Ln(a));
        }
        match self.as_const(a) {
            Some(c) => self.constant(c.ln()),
            None => self.intern(Node::Ln(a)),
        }
    }

    /// Square root of `a`.
    pub fn sqrt(&mut self, a: Id) -> Id {
        if !self.simplify {
            return self.intern(Node::Sqrt(a));
        }
        match self.as_const(a) {
            Some(c) => self.constant(c.sqrt()),
            None => self.intern(Node::Sqrt(a)),
        }
    }

    /// `a^n` (as `f64::powi`). Simplified: `x^0 → 1`, `x^1 → x`, `x^2 → x·x`,
    /// `x^−1 → 1/x`, `(x^m)^n → x^(mn)`, `(−x)^n → ±x^n`, `(k·x)^n → k^n·x^n`.
    pub fn powi(&mut self, a: Id, n: i32) -> Id {
        if !self.simplify {
            return self.intern(Node::Powi(a, n));
        }
        if let Some(c) = self.as_const(a) {
            return self.constant(c.powi(n));
        }
        match n {
            0 => return self.constant(1.0),
            1 => return a,
            _ => {}
        }
        match *self.node(a) {
            Node::Powi(x, m) => {
                if let Some(mn) = m.checked_mul(n) {
                    return self.powi(x, mn);
                }
            }
            Node::Mul(x, y) if x == y => {
                if let Some(mn) = n.checked_mul(2) {
                    return self.powi(x, mn);
                }
            }
            Node::Neg(x) => {
                let p = self.powi(x, n);
                return if n % 2 == 0 { p } else { self.neg(p) };
            }
            Node::Mul(c, x) => {
                if let Some(k) = self.as_const(c) {
                    let kn = k.powi(n);
                    if kn.is_finite() && kn != 0.0 {
                        let p = self.powi(x, n);
                        let kn = self.constant(kn);
                        return self.mul(kn, p);
                    }
                }
            }
            _ => {}
        }
        match n {
            2 => self.intern(Node::Mul(a, a)),
            -1 => {
                let one = self.constant(1.0);
                self.div(one, a)
            }
            _ => self.intern(Node::Powi(a, n)),
        }
    }
}
