//! Operation counts of the live graph — the code generator's figure of merit.

use std::fmt;

use super::graph::{Graph, Id, Leaf, Node};

/// Operations of the code emitted for a set of roots; every live node counts once
/// (shared subexpressions are computed once).
///
/// - `add`: `Add` and `Sub` nodes; `mul`: `Mul`; `div`: `Div`;
/// - `neg`: `Neg` nodes, reported apart since they fold into adds in emitted code;
/// - `trig`: `Sin`/`Cos`/`Tan` of non-leaves, plus each distinct live `SinQ(i)`/`CosQ(i)`
///   leaf once (computed once per call);
/// - `sqrt`: `Sqrt`; `other`: `Exp`, `Ln`, `Powi` (a simplifying graph has no
///   `Powi(x, 2)`: it is built as `Mul(x, x)` and counts as one mul).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct OpCount {
    /// Additions and subtractions.
    pub add: usize,
    /// Multiplications.
    pub mul: usize,
    /// Divisions.
    pub div: usize,
    /// Sines, cosines and tangents (including `sin q_i`/`cos q_i` leaves).
    pub trig: usize,
    /// Square roots.
    pub sqrt: usize,
    /// `exp`, `ln`, `powi`.
    pub other: usize,
    /// Negations.
    pub neg: usize,
}

impl OpCount {
    /// `add + mul + div`: the figure compared with CasADi's operation counts.
    pub fn total(&self) -> usize {
        self.add + self.mul + self.div
    }
}

impl std::ops::Add for OpCount {
    type Output = OpCount;
    fn add(self, o: OpCount) -> OpCount {
        OpCount {
            add: self.add + o.add,
            mul: self.mul + o.mul,
            div: self.div + o.div,
            trig: self.trig + o.trig,
            sqrt: self.sqrt + o.sqrt,
            other: self.other + o.other,
            neg: self.neg + o.neg,
        }
    }
}

impl fmt::Display for OpCount {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{} ops (add {}, mul {}, div {}); neg {}, trig {}, sqrt {}, other {}",
            self.total(),
            self.add,
            self.mul,
            self.div,
            self.neg,
            self.trig,
            self.sqrt,
            self.other
        )
    }
}

impl Graph {
    /// Operation counts of the subgraph live from `roots`.
    pub fn op_count(&self, roots: &[Id]) -> OpCount {
        let mut c = OpCount::default();
        for id in self.live(roots) {
            match self.node(id) {
                Node::Const(_) => {}
                Node::Leaf(Leaf::SinQ(_) | Leaf::CosQ(_)) => c.trig += 1,
                Node::Leaf(_) => {}
                Node::Add(..) | Node::Sub(..) => c.add += 1,
                Node::Mul(..) => c.mul += 1,
                Node::Div(..) => c.div += 1,
                Node::Neg(_) => c.neg += 1,
                Node::Sin(_) | Node::Cos(_) | Node::Tan(_) => c.trig += 1,
                Node::Sqrt(_) => c.sqrt += 1,
                Node::Exp(_) | Node::Ln(_) | Node::Powi(..) => c.other += 1,
            }
        }
        c
    }

    /// How many joint angles have their `SinQ`/`CosQ` live from `roots` ([`angles`]).
    pub fn live_angles(&self, roots: &[Id]) -> usize {
        angles(
            self.live(roots)
                .into_iter()
                .filter_map(|id| self.as_leaf(id)),
        )
        .len()
    }
}

/// The joint angles `i`, ascending, of the `SinQ(i)` and `CosQ(i)` among `leaves`: what
/// generated code computes in groups of sine/cosine lanes.
pub fn angles(leaves: impl IntoIterator<Item = Leaf>) -> Vec<u32> {
    let mut angles: Vec<u32> = leaves
        .into_iter()
        .filter_map(|l| match l {
            Leaf::SinQ(i) | Leaf::CosQ(i) => Some(i),
            _ => None,
        })
        .collect();
    angles.sort_unstable();
    angles.dedup();
    angles
}
