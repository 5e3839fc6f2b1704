//! [`Sym`], the symbolic scalar the generic algorithms run on, and [`SymContext`].

use std::cell::{Ref, RefCell, RefMut};
use std::fmt;
use std::ops::{Add, Div, Mul, Neg, Sub};
use std::rc::Rc;

use super::eval::Env;
use super::graph::{Graph, Id, Leaf};
use crate::scalar::Scalar;

/// A symbolic scalar: an unboxed constant (so `Sym::from_f64` needs no graph) or a node
/// of a shared [`Graph`].
///
/// Operations on two constants fold in Rust; a constant combined with a node is inserted
/// into that node's graph; results that simplify to a constant come back as
/// [`Sym::Const`]. Combining nodes of two different graphs is a programming error and
/// panics. Arithmetic borrows the graph mutably, so do not hold a
/// [`SymContext::graph`] borrow across it.
#[derive(Clone)]
pub enum Sym {
    /// A constant.
    Const(f64),
    /// Node `Id` of the shared graph.
    Node(Rc<RefCell<Graph>>, Id),
}

impl fmt::Debug for Sym {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Sym::Const(c) => write!(f, "Sym::Const({c:?})"),
            Sym::Node(_, id) => write!(f, "Sym::Node({id})"),
        }
    }
}

fn same_graph(a: &Rc<RefCell<Graph>>, b: &Rc<RefCell<Graph>>) {
    assert!(
        Rc::ptr_eq(a, b),
        "sym::Sym: combining nodes of two different graphs (programming error)"
    );
}

impl Sym {
    /// The input `l` of graph `ctx`.
    pub fn leaf(ctx: &Rc<RefCell<Graph>>, l: Leaf) -> Sym {
        let id = ctx.borrow_mut().leaf(l);
        Sym::Node(ctx.clone(), id)
    }

    /// Wrap node `id` of `ctx` (a constant node becomes [`Sym::Const`]).
    pub fn from_id(ctx: &Rc<RefCell<Graph>>, id: Id) -> Sym {
        let c = ctx.borrow().as_const(id);
        match c {
            Some(c) => Sym::Const(c),
            None => Sym::Node(ctx.clone(), id),
        }
    }

    /// The node of this value in `g`, materializing a constant. Panics if `self` is a
    /// node of another graph.
    pub fn id(&self, g: &mut Graph) -> Id {
        match self {
            Sym::Const(c) => g.constant(*c),
            Sym::Node(rc, id) => {
                assert!(
                    std::ptr::eq(rc.as_ptr() as *const Graph, g as *const Graph),
                    "sym::Sym::id: the value belongs to another graph (programming error)"
                );
                *id
            }
        }
    }

    /// The constant value, if this is a constant.
    pub fn as_const(&self) -> Option<f64> {
        match self {
            Sym::Const(c) => Some(*c),
            Sym::Node(..) => None,
        }
    }

    /// The node id, if this is a node.
    pub fn node_id(&self) -> Option<Id> {
        match self {
            Sym::Const(_) => None,
            Sym::Node(_, id) => Some(*id),
        }
    }

    /// The graph this value lives in (`None` for a constant).
    pub fn context(&self) -> Option<&Rc<RefCell<Graph>>> {
        match self {
            Sym::Const(_) => None,
            Sym::Node(rc, _) => Some(rc),
        }
    }

    fn binop(&self, o: &Sym, f: fn(f64, f64) -> f64, g: fn(&mut Graph, Id, Id) -> Id) -> Sym {
        let rc = match (self, o) {
            (Sym::Const(x), Sym::Const(y)) => return Sym::Const(f(*x, *y)),
            (Sym::Node(a, _), Sym::Node(b, _)) => {
                same_graph(a, b);
                a
            }
            (Sym::Node(a, _), Sym::Const(_)) | (Sym::Const(_), Sym::Node(a, _)) => a,
        };
        let mut gr = rc.borrow_mut();
        let a = self.id(&mut gr);
        let b = o.id(&mut gr);
        let r = g(&mut gr, a, b);
        Self::wrap(rc, &gr, r)
    }

    fn unop(&self, f: impl Fn(f64) -> f64, g: impl Fn(&mut Graph, Id) -> Id) -> Sym {
        match self {
            Sym::Const(c) => Sym::Const(f(*c)),
            Sym::Node(rc, id) => {
                let mut gr = rc.borrow_mut();
                let r = g(&mut gr, *id);
                Self::wrap(rc, &gr, r)
            }
        }
    }

    fn wrap(rc: &Rc<RefCell<Graph>>, g: &Graph, id: Id) -> Sym {
        match g.as_const(id) {
            Some(c) => Sym::Const(c),
            None => Sym::Node(rc.clone(), id),
        }
    }

    /// Tangent.
    pub fn tan(&self) -> Sym {
        self.unop(f64::tan, Graph::tan)
    }
    /// Exponential.
    pub fn exp(&self) -> Sym {
        self.unop(f64::exp, Graph::exp)
    }
    /// Natural logarithm.
    pub fn ln(&self) -> Sym {
        self.unop(f64::ln, Graph::ln)
    }
    /// Integer power.
    pub fn powi(&self, n: i32) -> Sym {
        self.unop(|c| c.powi(n), |g, a| g.powi(a, n))
    }

    /// `∂self/∂wrt` (zero for a constant).
    pub fn diff(&self, wrt: Leaf) -> Sym {
        self.unop(|_| 0.0, |g, a| g.diff(a, wrt))
    }
}

impl Scalar for Sym {
    fn from_f64(c: f64) -> Self {
        Sym::Const(c)
    }
    fn sin(&self) -> Self {
        self.unop(f64::sin, Graph::sin)
    }
    fn cos(&self) -> Self {
        self.unop(f64::cos, Graph::cos)
    }
    fn sqrt(&self) -> Self {
        self.unop(f64::sqrt, Graph::sqrt)
    }
    fn is_zero(&self) -> bool {
        matches!(self, Sym::Const(c) if *c == 0.0)
    }
    fn is_one(&self) -> bool {
        matches!(self, Sym::Const(c) if *c == 1.0)
    }
}

macro_rules! binops {
    ($($tr:ident $m:ident $op:tt $g:ident;)*) => {$(
        impl $tr for Sym {
            type Output = Sym;
            fn $m(self, o: Sym) -> Sym {
                self.binop(&o, |x, y| x $op y, Graph::$g)
            }
        }
        impl<'a> $tr<&'a Sym> for &'a Sym {
            type Output = Sym;
            fn $m(self, o: &'a Sym) -> Sym {
                self.binop(o, |x, y| x $op y, Graph::$g)
            }
        }
        impl $tr<f64> for Sym {
            type Output = Sym;
            fn $m(self, o: f64) -> Sym {
                self.binop(&Sym::Const(o), |x, y| x $op y, Graph::$g)
            }
        }
        impl $tr<Sym> for f64 {
            type Output = Sym;
            fn $m(self, o: Sym) -> Sym {
                Sym::Const(self).binop(&o, |x, y| x $op y, Graph::$g)
            }
        }
    )*};
}

binops! {
    Add add + add;
    Sub sub - sub;
    Mul mul * mul;
    Div div / div;
}

impl Neg for Sym {
    type Output = Sym;
    fn neg(self) -> Sym {
        self.unop(|c| -c, Graph::neg)
    }
}

impl Neg for &Sym {
    type Output = Sym;
    fn neg(self) -> Sym {
        self.unop(|c| -c, Graph::neg)
    }
}

/// A shared graph plus convenience constructors for its inputs.
#[derive(Clone, Debug, Default)]
pub struct SymContext {
    g: Rc<RefCell<Graph>>,
}

fn idx(i: usize) -> u32 {
    u32::try_from(i).expect("sym: leaf index exceeds u32")
}

impl SymContext {
    /// A context over a new simplifying graph.
    pub fn new() -> Self {
        SymContext::from_graph(Graph::new())
    }
    /// A context over a new graph with simplification on or off.
    pub fn with_simplification(on: bool) -> Self {
        SymContext::from_graph(Graph::with_simplification(on))
    }
    /// A context over an existing graph.
    pub fn from_graph(g: Graph) -> Self {
        SymContext {
            g: Rc::new(RefCell::new(g)),
        }
    }
    /// The shared graph handle.
    pub fn rc(&self) -> &Rc<RefCell<Graph>> {
        &self.g
    }
    /// The input `l`.
    pub fn leaf(&self, l: Leaf) -> Sym {
        Sym::leaf(&self.g, l)
    }
    /// Coordinate `q_i`.
    pub fn q(&self, i: usize) -> Sym {
        self.leaf(Leaf::Q(idx(i)))
    }
    /// Velocity `q̇_i`.
    pub fn qd(&self, i: usize) -> Sym {
        self.leaf(Leaf::Qd(idx(i)))
    }
    /// Acceleration `q̈_i`.
    pub fn qdd(&self, i: usize) -> Sym {
        self.leaf(Leaf::Qdd(idx(i)))
    }
    /// Runtime parameter `p_i`.
    pub fn param(&self, i: usize) -> Sym {
        self.leaf(Leaf::Param(idx(i)))
    }
    /// `sin q_i` (the leaf).
    pub fn sin_q(&self, i: usize) -> Sym {
        self.leaf(Leaf::SinQ(idx(i)))
    }
    /// `cos q_i` (the leaf).
    pub fn cos_q(&self, i: usize) -> Sym {
        self.leaf(Leaf::CosQ(idx(i)))
    }
    /// The constant `c`.
    pub fn constant(&self, c: f64) -> Sym {
        Sym::Const(c)
    }
    /// Wrap node `id` of this graph.
    pub fn sym(&self, id: Id) -> Sym {
        Sym::from_id(&self.g, id)
    }
    /// Borrow the graph (release it before further `Sym` arithmetic).
    pub fn graph(&self) -> Ref<'_, Graph> {
        self.g.borrow()
    }
    /// Borrow the graph mutably.
    pub fn graph_mut(&self) -> RefMut<'_, Graph> {
        self.g.borrow_mut()
    }
    /// The node of `s` (materializing a constant).
    pub fn id(&self, s: &Sym) -> Id {
        s.id(&mut self.g.borrow_mut())
    }
    /// The nodes of `s` (materializing constants), e.g. the roots for emission.
    pub fn ids(&self, s: &[Sym]) -> Vec<Id> {
        let mut g = self.g.borrow_mut();
        s.iter().map(|x| x.id(&mut g)).collect()
    }
    /// Evaluate `s` at `env`.
    pub fn eval(&self, s: &[Sym], env: &Env) -> Vec<f64> {
        let roots = self.ids(s);
        self.g.borrow().eval(&roots, env)
    }
    /// The graph; cloned if `Sym`s of it are still alive elsewhere.
    pub fn into_graph(self) -> Graph {
        match Rc::try_unwrap(self.g) {
            Ok(cell) => cell.into_inner(),
            Err(rc) => rc.borrow().clone(),
        }
    }
}
