//! Straight-line code for a set of roots of the graph.

use proc_macro2::{Literal, TokenStream};
use quote::{format_ident, quote};
use std::cell::RefCell;
use std::collections::{BTreeMap, BTreeSet};

/// Most `let`s in one block of generated code (see [`FnEmitter::chunked`]).
const CHUNK: usize = 128;

/// Lanes of `elgen_runtime::math::sin_cos4` (one call for up to four joint angles).
const SIN_COS_LANES: usize = 4;

/// How many of the most recently readied nodes the scheduler compares (see
/// [`FnEmitter::schedule`]); bounds its cost to `O(nodes · WINDOW)`. 8 to 100 000 gave
/// the same times within 1.5 % on the Panda.
const WINDOW: usize = 64;

use crate::sym::{Graph, Id, Leaf, Node};

/// Names of the inputs of generated functions.
pub struct Inputs {
    /// Field names of the runtime parameters, by parameter index.
    pub params: Vec<String>,
    /// Path of the runtime crate (for `math::sin_cos`).
    pub runtime: TokenStream,
    /// The number of coordinates (the length of `q`).
    pub dof: usize,
}

/// A float literal (`f64::NAN` and friends for non-finite values, parenthesized when
/// negative so it can stand anywhere an operand can).
pub fn lit(c: f64) -> TokenStream {
    if c.is_nan() {
        quote!(f64::NAN)
    } else if c.is_infinite() {
        if c > 0.0 {
            quote!(f64::INFINITY)
        } else {
            quote!(f64::NEG_INFINITY)
        }
    } else if c < 0.0 || (c == 0.0 && c.is_sign_negative()) {
        let l = Literal::f64_suffixed(-c);
        quote!((-#l))
    } else {
        let l = Literal::f64_suffixed(c);
        quote!(#l)
    }
}

/// Emits the `let` statements computing some roots.
pub struct FnEmitter<'a> {
    graph: &'a Graph,
    inputs: &'a Inputs,
    params_base: TokenStream,
    /// The type whose `fma` fused products call (`elgen_runtime::isa::Arith`), or `None`
    /// for `math::fma`.
    arith: Option<TokenStream>,
    /// The lane type (`elgen_runtime::batch::F64x4`) when every value holds four states'
    /// values ([`Self::with_lanes`]).
    lanes: Option<TokenStream>,
    /// In lanes mode, the nonzero constants, one entry per use in the order of the uses:
    /// each is read from the function's table (`elgen_runtime::batch::Splats`) as the
    /// memory operand of its instruction. One entry per distinct value instead measured
    /// no faster: the compiler keeps a value loaded once in a register across its uses,
    /// and spills it.
    splats: RefCell<Vec<f64>>,
    /// The type of that table (`Splats`, or `Splats32` for `F32x8` lanes), under the
    /// runtime's `batch` module.
    table: proc_macro2::Ident,
}

impl<'a> FnEmitter<'a> {
    /// An emitter over `graph`.
    pub fn new(graph: &'a Graph, inputs: &'a Inputs) -> Self {
        FnEmitter {
            graph,
            inputs,
            params_base: quote!(self),
            arith: None,
            lanes: None,
            splats: RefCell::new(Vec::new()),
            table: format_ident!("Splats"),
        }
    }

    /// Fused products as `A::fma(…)` for the type parameter `A: elgen_runtime::isa::Arith`
    /// of a kernel (`elgen_runtime::isa::dispatch`) instead of `math::fma(…)`.
    pub fn with_arith(mut self, arith: TokenStream) -> Self {
        self.arith = Some(arith);
        self
    }

    /// Every value in the lanes of `lanes` (`elgen_runtime::batch::F64x4`): the vector
    /// arguments are arrays of four vectors (`q: &[Vector<N>; 4]`), each coordinate read
    /// as the lanes of the four states, parameters splat to all lanes, constants read from
    /// a table of splats (`elgen_runtime::batch::<table>`: `Splats`), the
    /// same operations in the same order as the single-state code (lane `k` is the
    /// single-state function at state `k`, bit for bit). `F32x8` lanes with the table
    /// `Splats32` are the same code at eight states in `f32`. Needs [`Self::with_arith`].
    pub fn with_lanes(mut self, lanes: TokenStream, table: &str) -> Self {
        self.lanes = Some(lanes);
        self.table = format_ident!("{}", table);
        self
    }

    /// Read the runtime parameters as fields of `base` (e.g. `self.model`) instead of
    /// `self`.
    pub fn with_params_base(mut self, base: TokenStream) -> Self {
        self.params_base = base;
        self
    }

    /// The statements computing `roots` and, for each root, the expression holding its
    /// value (an identifier or a literal). `args` are the function's vector arguments
    /// (`q`, `qd`, `qdd`); those the roots do not use are consumed with `let _ = …;` so
    /// the function compiles without warnings.
    pub fn emit(&self, roots: &[Id], args: &[&str]) -> (TokenStream, Vec<TokenStream>) {
        self.emit_impl(roots, args, Sink::None)
    }

    /// The statements computing `roots` with each root's value stored into
    /// `dest(k)` (a place expression such as `y[2][7]`) as soon as it is computed, every
    /// root once (constants too, zeros included, so the destination needs no clearing).
    /// For outputs written through a `&mut` (the regressor's hundreds of entries): a
    /// root's live range then ends at its store instead of at the end of the function,
    /// which keeps the stack frame small (docs/performance.md, "Regressor").
    pub fn emit_stores(
        &self,
        roots: &[Id],
        args: &[&str],
        dest: &dyn Fn(usize) -> TokenStream,
    ) -> TokenStream {
        self.emit_impl(roots, args, Sink::Each(dest)).0
    }

    /// The statements computing `roots`, each group of roots (indices into `roots`,
    /// in the order of the groups) written by `put(g, values)` as soon as the last of its
    /// roots is computed. For the batched functions' outputs (`batch::put4`): a root's
    /// live range ends at its group's store instead of at the end of the function.
    pub fn emit_groups(
        &self,
        roots: &[Id],
        args: &[&str],
        groups: &[Vec<usize>],
        put: &dyn Fn(usize, &[TokenStream]) -> TokenStream,
    ) -> TokenStream {
        self.emit_impl(roots, args, Sink::Groups(groups, put)).0
    }

    fn emit_impl(
        &self,
        roots: &[Id],
        args: &[&str],
        sink: Sink<'_>,
    ) -> (TokenStream, Vec<TokenStream>) {
        let topo = self.graph.live(roots);
        let fusion = self.fusion(&topo, roots);
        let live = self.schedule(&topo, roots, &fusion, matches!(sink, Sink::Each(_)));
        let live_leaves: BTreeSet<Leaf> = live
            .iter()
            .filter_map(|&id| self.graph.as_leaf(id))
            .collect();
        let mut used_args: BTreeSet<&str> = BTreeSet::new();
        let mut stmts = TokenStream::new();
        let mut interior: Vec<(Id, TokenStream)> = Vec::new();
        // sin/cos of the angles in SIMD lanes (`math::sin_cos4` per group of four, a
        // remainder of two or three by `sin_cos2` / `sin_cos4`, docs/performance.md); a last
        // single angle beside them by `sin_cos` / `sin` / `cos` below
        let angles = crate::sym::angles(live_leaves.iter().copied());
        let mut batched: BTreeSet<u32> = BTreeSet::new();
        // `sin_i` / `cos_i` where live, `_` otherwise
        let bind = |i: u32, f: fn(u32) -> Leaf| {
            if live_leaves.contains(&f(i)) {
                let x = leaf_ident(f(i));
                quote!(#x)
            } else {
                quote!(_)
            }
        };
        // the arguments read in lanes mode, each gathered once into `[F64x4; N]` (4 × 4
        // transposes) as `q_lanes` and friends
        let gathered: RefCell<BTreeSet<&str>> = RefCell::new(BTreeSet::new());
        let lanes_of = |arg: &'static str| {
            gathered.borrow_mut().insert(arg);
            format_ident!("{}_lanes", arg)
        };
        // in lanes mode every angle the single-state function computes by the polynomial
        // (those of the groups, and a last single angle whose sine and cosine are both
        // used) in one `sin_cos_n`: lane k computes what the single-state function
        // computes at state k, bit for bit
        if let Some(l) = &self.lanes {
            let lone = |g: &[u32]| g.len() == 1 && angles.len() > 1;
            let both = |i: u32| {
                live_leaves.contains(&Leaf::SinQ(i)) && live_leaves.contains(&Leaf::CosQ(i))
            };
            let poly: Vec<u32> = angles
                .chunks(SIN_COS_LANES)
                .filter(|g| !lone(g) || both(g[0]))
                .flatten()
                .copied()
                .collect();
            if !poly.is_empty() {
                used_args.insert("q");
                batched.extend(poly.iter().copied());
                let q = lanes_of("q");
                let sins = poly.iter().map(|&i| bind(i, Leaf::SinQ));
                let coss = poly.iter().map(|&i| bind(i, Leaf::CosQ));
                let xs = poly.iter().map(|&i| {
                    let iu = Literal::usize_unsuffixed(i as usize);
                    quote!(#q[#iu])
                });
                let arith = self.arith.as_ref().expect("lanes need an arithmetic");
                let k = Literal::usize_unsuffixed(poly.len());
                stmts.extend(quote!(
                    let ([#(#sins),*], [#(#coss),*]) = #l::sin_cos_n::<#arith, #k>([#(#xs),*]);
                ));
            }
        }
        // single-state code: the groups of `math::sin_cos4_with` / `sin_cos2_with`
        for group in angles
            .chunks(SIN_COS_LANES)
            .filter(|_| self.lanes.is_none())
        {
            // a last single angle beside a group of four: one scalar call, which overlaps
            // with the lanes (UR5 2–3 % faster than a padded pair); alone: a padded pair,
            // branch-free (the two-link M 21 → 16 ns)
            if group.len() == 1 && angles.len() > 1 {
                continue;
            }
            used_args.insert("q");
            batched.extend(group.iter().copied());
            let (lanes, func) = match (group.len() <= 2, &self.arith) {
                (true, None) => (2, quote!(sin_cos2)),
                (false, None) => (SIN_COS_LANES, quote!(sin_cos4)),
                (true, Some(a)) => (2, quote!(sin_cos2_with::<#a>)),
                (false, Some(a)) => (SIN_COS_LANES, quote!(sin_cos4_with::<#a>)),
            };
            let lane = |k: usize, f: fn(u32) -> Leaf| match group.get(k) {
                Some(&i) => bind(i, f),
                None => quote!(_),
            };
            let sins = (0..lanes).map(|k| lane(k, Leaf::SinQ));
            let coss = (0..lanes).map(|k| lane(k, Leaf::CosQ));
            // a padding lane takes a coordinate, never a constant: a constant there would
            // be folded, and LLVM would split the other three lanes into a pair and a
            // scalar (the Panda's M 7 % slower than four lanes). The next coordinates
            // where the group is a run of them (`q[1..5]` for the angles 1, 2, 3: one
            // vector load), else the group's first angle, as often as needed
            let run = group.windows(2).all(|w| w[1] == w[0] + 1)
                && group[0] as usize + lanes <= self.inputs.dof;
            let args = (0..lanes).map(|k| {
                let i = match group.get(k) {
                    Some(&i) => i,
                    None if run => group[0] + k as u32,
                    None => group[0],
                };
                let iu = Literal::usize_unsuffixed(i as usize);
                quote!(q[#iu])
            });
            let rt = &self.inputs.runtime;
            stmts.extend(quote!(
                let ([#(#sins),*], [#(#coss),*]) = #rt::math::#func([#(#args),*]);
            ));
        }
        // entry `i` of the argument `arg`: of each of the four states in lanes mode
        let read = |arg: &'static str, i: u32| {
            let i = Literal::usize_unsuffixed(i as usize);
            let a = match &self.lanes {
                Some(_) => lanes_of(arg),
                None => format_ident!("{}", arg),
            };
            quote!(#a[#i])
        };
        for &id in &live {
            match *self.graph.node(id) {
                Node::Const(_) => {}
                Node::Leaf(l) => {
                    let name = leaf_ident(l);
                    match l {
                        Leaf::Q(i) => {
                            used_args.insert("q");
                            let x = read("q", i);
                            stmts.extend(quote!(let #name = #x;));
                        }
                        Leaf::Qd(i) => {
                            used_args.insert("qd");
                            let x = read("qd", i);
                            stmts.extend(quote!(let #name = #x;));
                        }
                        Leaf::Qdd(i) => {
                            used_args.insert("qdd");
                            let x = read("qdd", i);
                            stmts.extend(quote!(let #name = #x;));
                        }
                        Leaf::Param(i) => {
                            let field = format_ident!("{}", self.inputs.params[i as usize]);
                            let base = &self.params_base;
                            stmts.extend(match &self.lanes {
                                Some(l) => quote!(let #name = #l::splat(#base.#field);),
                                None => quote!(let #name = #base.#field;),
                            });
                        }
                        Leaf::SinQ(i) | Leaf::CosQ(i) if batched.contains(&i) => {}
                        Leaf::SinQ(i) => {
                            used_args.insert("q");
                            let both = live_leaves.contains(&Leaf::CosQ(i));
                            let s = leaf_ident(Leaf::SinQ(i));
                            let x = read("q", i);
                            if both {
                                let c = leaf_ident(Leaf::CosQ(i));
                                let rt = &self.inputs.runtime;
                                stmts.extend(match (&self.lanes, &self.arith) {
                                    (Some(_), Some(a)) => {
                                        quote!(let (#s, #c) = #x.sin_cos::<#a>();)
                                    }
                                    (_, None) => quote!(let (#s, #c) = #rt::math::sin_cos(#x);),
                                    (None, Some(a)) => {
                                        quote!(let (#s, #c) = #rt::math::sin_cos_with::<#a>(#x);)
                                    }
                                });
                            } else {
                                stmts.extend(quote!(let #s = #x.sin();));
                            }
                        }
                        Leaf::CosQ(i) => {
                            used_args.insert("q");
                            let both = live_leaves.contains(&Leaf::SinQ(i));
                            if !both {
                                let c = leaf_ident(Leaf::CosQ(i));
                                let x = read("q", i);
                                stmts.extend(quote!(let #c = #x.cos();));
                            }
                        }
                    }
                }
                _ if fusion.absorbed.contains(&id) => {}
                node => {
                    let e = match fusion.fma.get(&id) {
                        Some(f) => self.fma_expr(f),
                        None => self.expr(node),
                    };
                    interior.push((id, e));
                }
            }
        }
        // the stores of the roots: constants and leaves first, interior nodes after their `let`
        let mut stores: BTreeMap<Id, Vec<TokenStream>> = BTreeMap::new();
        // (value, position in `interior` of the statement that reads it) of the stores
        let mut reads: Vec<(Id, usize)> = Vec::new();
        let position: BTreeMap<Id, usize> = interior
            .iter()
            .enumerate()
            .map(|(k, (id, _))| (*id, k))
            .collect();
        match sink {
            Sink::None => {}
            Sink::Each(dest) => {
                for (k, &r) in roots.iter().enumerate() {
                    let d = dest(k);
                    let v = self.operand(r);
                    let st = quote!(#d = #v;);
                    if position.contains_key(&r) {
                        stores.entry(r).or_default().push(st);
                    } else {
                        stmts.extend(st);
                    }
                }
            }
            Sink::Groups(groups, put) => {
                for (g, members) in groups.iter().enumerate() {
                    let vals: Vec<TokenStream> =
                        members.iter().map(|&k| self.operand(roots[k])).collect();
                    let st = put(g, &vals);
                    // after the member computed last, which reads the others there
                    let last = members
                        .iter()
                        .filter_map(|&k| position.get(&roots[k]).map(|&p| (p, roots[k])))
                        .max();
                    match last {
                        Some((p, id)) => {
                            stores.entry(id).or_default().push(st);
                            reads.extend(members.iter().map(|&k| (roots[k], p)));
                        }
                        None => stmts.extend(st),
                    }
                }
            }
        }
        // the roots read after all the statements: their values, unless stored
        let to_end: Vec<Id> = match sink {
            Sink::None => roots.to_vec(),
            Sink::Each(_) | Sink::Groups(..) => Vec::new(),
        };
        stmts.extend(self.chunked(&interior, &to_end, &fusion, &stores, &reads));
        for a in args {
            if !used_args.contains(a) {
                let a = format_ident!("{}", a);
                stmts.extend(quote!(let _ = #a;));
            }
        }
        let vals = match sink {
            Sink::Groups(..) => Vec::new(), // written by the groups' statements
            _ => roots.iter().map(|&r| self.operand(r)).collect(),
        };
        let splats = self.splats.borrow();
        if let Some(l) = &self.lanes {
            let mut head = TokenStream::new();
            if !splats.is_empty() {
                let rt = &self.inputs.runtime;
                let n = Literal::usize_unsuffixed(splats.len());
                let values = splats.iter().map(|&c| lit(c));
                let table = &self.table;
                head.extend(quote! {
                    static SPLATS: #rt::batch::#table<#n> = #rt::batch::#table::new([#(#values),*]);
                    let k = SPLATS.opaque();
                });
            }
            for arg in gathered.borrow().iter() {
                let (a, lanes) = (format_ident!("{}", arg), format_ident!("{}_lanes", arg));
                head.extend(quote!(let #lanes = #l::gather_all(#a);));
            }
            return (quote!(#head #stmts), vals);
        }
        (stmts, vals)
    }

    /// The live nodes in the order they are emitted: the leaves, then the interior nodes
    /// by greedy top-down list scheduling for register pressure. Among the nodes whose
    /// operands are all computed (the last [`WINDOW`] made ready), take the one that ends
    /// the most live ranges (operands at their last use); ties go to the most recently
    /// readied, which keeps a depth-first locality: a value is computed close to its
    /// uses. A product fused into an `fma` is not a node of its own here; its operands
    /// are the fused node's. Against a plain depth-first order from the roots this
    /// removed 10–15 % of the stack traffic: Panda9 M 175 → 166 ns, τ 235 → 226 ns
    /// (docs/performance.md). Deterministic: it depends only on the graph, the roots and
    /// the fusion, all ordered by node id.
    /// With `stored_roots` a root is stored as soon as it is computed
    /// ([`Self::emit_stores`]) and its range ends at its last use like any node's.
    fn schedule(&self, topo: &[Id], roots: &[Id], fusion: &Fusion, stored_roots: bool) -> Vec<Id> {
        let mut order: Vec<Id> = topo
            .iter()
            .copied()
            .filter(|&id| matches!(self.graph.node(id), Node::Leaf(_)))
            .collect();
        let is_unit = |id: Id| {
            !matches!(self.graph.node(id), Node::Leaf(_) | Node::Const(_))
                && !fusion.absorbed.contains(&id)
        };
        let units: Vec<Id> = topo.iter().copied().filter(|&id| is_unit(id)).collect();
        // per unit, by its position in `units` (sorted by id, so a binary search finds it;
        // arrays indexed by node id would cost the size of the whole graph per function):
        // interior operands, remaining uses, consumers, operands pending
        let at = |id: Id| units.binary_search(&id).expect("a unit");
        let k = units.len();
        let mut ops: Vec<Vec<usize>> = vec![Vec::new(); k];
        let mut uses = vec![0usize; k];
        let mut consumers: Vec<Vec<usize>> = vec![Vec::new(); k];
        let mut unmet = vec![0usize; k];
        for (ui, &u) in units.iter().enumerate() {
            let mut o: Vec<usize> = fusion
                .operands(self.graph, u)
                .into_iter()
                .filter(|&c| is_unit(c))
                .map(at)
                .collect();
            o.sort();
            o.dedup();
            for &c in &o {
                uses[c] += 1;
                consumers[c].push(ui);
            }
            unmet[ui] = o.len();
            ops[ui] = o;
        }
        for r in roots {
            if let Ok(ri) = units.binary_search(r) {
                if !stored_roots {
                    uses[ri] = usize::MAX / 2; // a root stays live to the end
                } else if uses[ri] == 0 {
                    uses[ri] = 1; // its store is its only use
                }
            }
        }
        let mut ready: Vec<usize> = (0..k)
            .rev() // the first created at the end: taken first on ties
            .filter(|&u| unmet[u] == 0)
            .collect();
        while !ready.is_empty() {
            let lo = ready.len().saturating_sub(WINDOW);
            let mut best = ready.len() - 1;
            let mut best_kills = 0;
            for k in (lo..ready.len()).rev() {
                let kills = ops[ready[k]].iter().filter(|&&c| uses[c] == 1).count();
                if kills > best_kills {
                    best_kills = kills;
                    best = k;
                }
            }
            let u = ready.remove(best);
            order.push(units[u]);
            for &c in &ops[u] {
                uses[c] -= 1;
            }
            for &w in &consumers[u] {
                unmet[w] -= 1;
                if unmet[w] == 0 {
                    ready.push(w);
                }
            }
        }
        order
    }

    /// The `let`s of the interior nodes, grouped into blocks of at most [`CHUNK`] that
    /// hand on only the values later code uses:
    /// `let (x7, x9) = { let x5 = …; let x7 = …; let x9 = …; (x7, x9) };`.
    /// A flat run of thousands of `let`s nests as many lexical scopes, and LLVM's DWARF
    /// writer recurses once per scope: the Panda's Coriolis matrix (≈ 3 900 `let`s)
    /// overflowed rustc's stack in optimized builds with debug info. Blocks bound the
    /// nesting depth by about `n / CHUNK + CHUNK`.
    /// `to_end` are the values read after the last block (the function's results);
    /// `stores` the statements that follow a node's `let` (values stored into an output,
    /// [`Self::emit_stores`], [`Self::emit_groups`]), `reads` the values such a
    /// statement reads, with the position of the node it follows.
    fn chunked(
        &self,
        interior: &[(Id, TokenStream)],
        to_end: &[Id],
        fusion: &Fusion,
        stores: &BTreeMap<Id, Vec<TokenStream>>,
        reads: &[(Id, usize)],
    ) -> TokenStream {
        let stored = |id: &Id| -> TokenStream {
            let mut s = TokenStream::new();
            for st in stores.get(id).into_iter().flatten() {
                s.extend(st.clone());
            }
            s
        };
        if interior.len() <= CHUNK {
            let mut out = TokenStream::new();
            for (id, e) in interior {
                let x = node_ident(*id);
                let st = stored(id);
                out.extend(quote!(let #x = #e; #st));
            }
            return out;
        }
        // last chunk that reads each node (usize::MAX for roots: read after all chunks)
        let chunk_of: BTreeMap<Id, usize> = interior
            .iter()
            .enumerate()
            .map(|(k, (id, _))| (*id, k / CHUNK))
            .collect();
        let mut last_use: BTreeMap<Id, usize> = BTreeMap::new();
        for (k, (id, _)) in interior.iter().enumerate() {
            for child in fusion.operands(self.graph, *id) {
                if chunk_of.contains_key(&child) {
                    let e = last_use.entry(child).or_insert(0);
                    *e = (*e).max(k / CHUNK);
                }
            }
        }
        for &(id, at) in reads {
            if chunk_of.contains_key(&id) {
                let e = last_use.entry(id).or_insert(0);
                *e = (*e).max(at / CHUNK);
            }
        }
        for r in to_end {
            if chunk_of.contains_key(r) {
                last_use.insert(*r, usize::MAX);
            }
        }
        let mut out = TokenStream::new();
        for (c, chunk) in interior.chunks(CHUNK).enumerate() {
            let mut body = TokenStream::new();
            let mut exported = Vec::new();
            for (id, e) in chunk {
                let x = node_ident(*id);
                let st = stored(id);
                body.extend(quote!(let #x = #e; #st));
                if last_use.get(id).is_some_and(|&u| u > c) {
                    exported.push(x);
                }
            }
            match exported.len() {
                0 => out.extend(quote!({ #body })),
                1 => {
                    let x = &exported[0];
                    out.extend(quote!(let #x = { #body #x };));
                }
                _ => out.extend(quote!(let (#(#exported),*) = { #body (#(#exported),*) };)),
            }
        }
        out
    }

    /// Which `a·b ± c` become one `math::fma(a, b, ±c)`: a product used exactly once, by
    /// an addition or subtraction, and not itself a root (its `let` is then not emitted).
    fn fusion(&self, live: &[Id], roots: &[Id]) -> Fusion {
        let mut uses: BTreeMap<Id, usize> = BTreeMap::new();
        for &id in live {
            for c in self.graph.node(id).children() {
                *uses.entry(c).or_insert(0) += 1;
            }
        }
        for r in roots {
            *uses.entry(*r).or_insert(0) += 2; // a root's value is always needed
        }
        let single_mul =
            |id: Id| matches!(self.graph.node(id), Node::Mul(..)) && uses.get(&id) == Some(&1);
        let mut f = Fusion::default();
        for &id in live {
            let (x, y, minus) = match *self.graph.node(id) {
                Node::Add(x, y) => (x, y, false),
                Node::Sub(x, y) => (x, y, true),
                _ => continue,
            };
            // prefer the second operand (the later, usually the deeper, product); never
            // chain (an addend that is itself a fused sum): `a·b + c·d + e·f` as nested
            // fmas has a longer critical path than two fmas side by side
            let chained = |c: Id| f.fma.contains_key(&c);
            let pick = if single_mul(y) && !f.absorbed.contains(&y) && !chained(x) {
                Some((y, x, false))
            } else if single_mul(x) && !f.absorbed.contains(&x) && !chained(y) {
                Some((x, y, true))
            } else {
                None
            };
            let Some((m, other, mul_first)) = pick else {
                continue;
            };
            let Node::Mul(a, b) = *self.graph.node(m) else {
                continue;
            };
            // x + a·b, a·b + y, x − a·b = fma(−a, b, x), a·b − y = fma(a, b, −y)
            let (neg_product, neg_addend) = match (minus, mul_first) {
                (false, _) => (false, false),
                (true, false) => (true, false),
                (true, true) => (false, true),
            };
            f.absorbed.insert(m);
            f.fma.insert(
                id,
                Fma {
                    a,
                    b,
                    c: other,
                    neg_product,
                    neg_addend,
                },
            );
        }
        f
    }

    fn fma_expr(&self, f: &Fma) -> TokenStream {
        let rt = &self.inputs.runtime;
        let (a, b, c) = (self.operand(f.a), self.operand(f.b), self.operand(f.c));
        let a = if f.neg_product { quote!(-#a) } else { a };
        let c = if f.neg_addend { quote!(-#c) } else { c };
        match (&self.arith, &self.lanes) {
            (Some(arith), Some(l)) => quote!(#l::fma::<#arith>(#a, #b, #c)),
            (Some(arith), None) => quote!(#arith::fma(#a, #b, #c)),
            (None, _) => quote!(#rt::math::fma(#a, #b, #c)),
        }
    }

    fn operand(&self, id: Id) -> TokenStream {
        match *self.graph.node(id) {
            Node::Const(c) => {
                let l = lit(c);
                match &self.lanes {
                    Some(lanes) if c == 0.0 => quote!(#lanes::splat(#l)),
                    Some(_) => {
                        let mut splats = self.splats.borrow_mut();
                        splats.push(c);
                        let i = splats.len() - 1;
                        let i = Literal::usize_unsuffixed(i);
                        quote!(k.at(#i))
                    }
                    None => l,
                }
            }
            Node::Leaf(l) => {
                let x = leaf_ident(l);
                quote!(#x)
            }
            _ => {
                let x = node_ident(id);
                quote!(#x)
            }
        }
    }

    fn expr(&self, node: Node) -> TokenStream {
        let o = |id: Id| self.operand(id);
        match node {
            Node::Add(a, b) => {
                let (a, b) = (o(a), o(b));
                quote!(#a + #b)
            }
            Node::Sub(a, b) => {
                let (a, b) = (o(a), o(b));
                quote!(#a - #b)
            }
            Node::Mul(a, b) => {
                let (a, b) = (o(a), o(b));
                quote!(#a * #b)
            }
            Node::Div(a, b) => {
                let (a, b) = (o(a), o(b));
                quote!(#a / #b)
            }
            Node::Neg(a) => {
                let a = o(a);
                quote!(-#a)
            }
            Node::Sin(a) => self.method(a, quote!(sin())),
            Node::Cos(a) => self.method(a, quote!(cos())),
            Node::Tan(a) => self.method(a, quote!(tan())),
            Node::Exp(a) => self.method(a, quote!(exp())),
            Node::Ln(a) => self.method(a, quote!(ln())),
            Node::Sqrt(a) => self.method(a, quote!(sqrt())),
            Node::Powi(a, n) => self.method(a, quote!(powi(#n))),
            Node::Const(_) | Node::Leaf(_) => unreachable!("leaves and constants are operands"),
        }
    }

    fn method(&self, a: Id, call: TokenStream) -> TokenStream {
        match *self.graph.node(a) {
            Node::Const(c) => {
                let l = lit(c);
                match &self.lanes {
                    Some(lanes) => quote!(#lanes::splat((#l as f64).#call)),
                    None => quote!((#l as f64).#call),
                }
            }
            _ => {
                let a = self.operand(a);
                quote!(#a.#call)
            }
        }
    }
}

/// Where [`FnEmitter::emit_impl`] writes the roots.
#[derive(Clone, Copy)]
enum Sink<'s> {
    /// Nowhere: the caller takes the roots' values.
    None,
    /// Each root `k` into the place `dest(k)`.
    Each(&'s dyn Fn(usize) -> TokenStream),
    /// Each group of roots by the statement `put(g, values)`.
    Groups(
        &'s [Vec<usize>],
        &'s dyn Fn(usize, &[TokenStream]) -> TokenStream,
    ),
}

/// One fused multiply-add `±a·b ± c` replacing the node that adds the product `a·b`.
#[derive(Debug, Clone, Copy)]
struct Fma {
    a: Id,
    b: Id,
    c: Id,
    neg_product: bool,
    neg_addend: bool,
}

/// The fused multiply-adds of one function (see [`FnEmitter::fusion`]).
#[derive(Debug, Default)]
struct Fusion {
    /// Consumer node → its fused form.
    fma: BTreeMap<Id, Fma>,
    /// Products computed inside an `fma` (no `let` of their own).
    absorbed: BTreeSet<Id>,
}

impl Fusion {
    /// The values node `id` reads once emitted (a fused node reads `a`, `b`, `c`).
    fn operands(&self, g: &Graph, id: Id) -> Vec<Id> {
        match self.fma.get(&id) {
            Some(f) => vec![f.a, f.b, f.c],
            None => g.node(id).children().collect(),
        }
    }
}

fn leaf_ident(l: Leaf) -> proc_macro2::Ident {
    match l {
        Leaf::Q(i) => format_ident!("q{}", i),
        Leaf::Qd(i) => format_ident!("qd{}", i),
        Leaf::Qdd(i) => format_ident!("qdd{}", i),
        Leaf::Param(i) => format_ident!("p{}", i),
        Leaf::SinQ(i) => format_ident!("s{}", i),
        Leaf::CosQ(i) => format_ident!("c{}", i),
    }
}

fn node_ident(id: Id) -> proc_macro2::Ident {
    format_ident!("x{}", id.index())
}
