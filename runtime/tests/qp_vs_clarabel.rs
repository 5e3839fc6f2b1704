//! The dense active-set solver (`elgen_runtime::qp::project`, the safety filter's QP)
//! against clarabel on random problems `min ½‖u − τ‖²` s.t. `a_i·u + b_i ≥ 0` (up to 60
//! rows) and optional box limits, in `n ∈ {1, 2, 3, 5, 7, 9, 12}` variables: feasible
//! problems (a point strictly inside every constraint by a margin) and infeasible ones (a
//! pair of opposed rows, or a row beyond the box, contradicting by a margin), so that the
//! status is not a matter of tolerance. Statuses must be equal, and solutions agree to
//! 1e-8 (relative to `1 + ‖τ‖`); cold and warm-started solves return the same point.
//!
//! The case count is proptest's: 500 by default (fast in CI), more with
//! `PROPTEST_CASES`, e.g. the long run of docs/barriers.md:
//!
//! ```text
//! PROPTEST_CASES=20000 cargo test --release -p elgen-runtime --test qp_vs_clarabel
//! ```

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSolver, IPSolver, SolverStatus, SupportedConeT::NonnegativeConeT,
};
use elgen_runtime::qp::{project, ActiveSetError, WarmStart};
use elgen_runtime::Vector;
use proptest::prelude::*;

struct Rng(u64);

impl Rng {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next()
    }
}

/// One random problem: rows, optional limits, τ, and whether it was built feasible.
struct Case<const N: usize> {
    rows: Vec<(Vector<N>, f64)>,
    limits: Option<(Vector<N>, Vector<N>)>,
    tau: Vector<N>,
    feasible: bool,
}

fn case<const N: usize>(seed: u64, m: usize, with_limits: bool, feasible: bool) -> Case<N> {
    let mut r = Rng(seed);
    let limits = with_limits.then(|| {
        let lo = Vector::<N>::from_fn(|_, _| r.range(-20.0, -2.0));
        let hi = Vector::<N>::from_fn(|_, _| r.range(2.0, 20.0));
        (lo, hi)
    });
    // a point strictly inside the box
    let u0 = match &limits {
        Some((lo, hi)) => lo.zip_map(hi, |l, h| {
            l + (h - l) * (0.2 + 0.6 * ((l * 7.3).sin() * 0.5 + 0.5))
        }),
        None => Vector::<N>::from_fn(|_, _| r.range(-5.0, 5.0)),
    };
    let margin = 1e-2;
    let mut rows: Vec<(Vector<N>, f64)> = (0..m)
        .map(|_| {
            let a = Vector::<N>::from_fn(|_, _| r.range(-1.0, 1.0));
            // a·u0 + b = slack ≥ margin (scaled by ‖a‖)
            let slack = a.norm() * (margin + r.range(0.0, 3.0));
            (a, slack - a.dot(&u0))
        })
        .collect();
    if m >= 3 && r.next() < 0.3 {
        // a parallel pair with different offsets: degenerate but feasible
        let k = (r.next() * (m - 1) as f64) as usize;
        rows[k + 1] = (rows[k].0 * 2.0, 2.0 * rows[k].1 + 0.5);
    }
    if !feasible {
        let a = Vector::<N>::from_fn(|_, _| r.range(-1.0, 1.0));
        let an = a.norm();
        let k = (r.next() * m as f64) as usize;
        let use_box = limits.is_some() && r.next() < 0.5;
        if let (true, Some((lo, hi))) = (use_box, limits) {
            // a row that no point of the box satisfies: a·u ≥ max over the box + margin
            let max: f64 = (0..N)
                .map(|j| a[j] * if a[j] > 0.0 { hi[j] } else { lo[j] })
                .sum();
            rows[k] = (a, -(max + margin * an + r.range(0.0, 2.0)));
        } else if m == 1 {
            // a zero normal with a violated condition: nothing satisfies it
            rows[0] = (Vector::zeros(), -r.range(margin, 2.0));
        } else {
            // a·u + b ≥ 0 and −a·u + c ≥ 0 with b + c ≤ −margin ‖a‖
            let b = r.range(-5.0, 5.0);
            let c = -b - an * (margin + r.range(0.0, 2.0));
            rows[k] = (a, b);
            let k2 = (k + 1 + (r.next() * (m - 1) as f64) as usize) % m;
            rows[k2] = (-a, c);
        }
    }
    let tau = Vector::<N>::from_fn(|_, _| r.range(-25.0, 25.0));
    Case {
        rows,
        limits,
        tau,
        feasible,
    }
}

/// The constraints of `c` as `(c_k, d_k)`, `c_k·u ≥ d_k`.
fn constraints<const N: usize>(c: &Case<N>) -> Vec<(Vector<N>, f64)> {
    let mut v: Vec<_> = c.rows.iter().map(|(a, b)| (*a, -b)).collect();
    if let Some((lo, hi)) = &c.limits {
        for j in 0..N {
            let mut e = Vector::<N>::zeros();
            e[j] = 1.0;
            v.push((e, lo[j]));
            v.push((-e, -hi[j]));
        }
    }
    v
}

/// A point `uc` polished to the exact solution of the active set it identifies
/// (constraints within 1e-6 of equality): the projection of `τ` onto their affine set by
/// an SVD least-squares solve, verified to satisfy the KKT conditions (every constraint,
/// multipliers ≥ 0) to 1e-10; `None` if it does not (the identified active set is not the
/// optimal one).
fn polish<const N: usize>(c: &Case<N>, uc: &Vector<N>) -> Option<Vector<N>> {
    use elgen_runtime::nalgebra::{DMatrix, DVector};
    let all = constraints(c);
    let scale = |k: usize, u: &Vector<N>| 1.0 + all[k].1.abs() + all[k].0.norm() * u.norm();
    let act: Vec<usize> = (0..all.len())
        .filter(|&k| all[k].0.dot(uc) - all[k].1 <= 1e-6 * scale(k, uc))
        .collect();
    if act.is_empty() {
        return all
            .iter()
            .enumerate()
            .all(|(k, (ck, dk))| ck.dot(&c.tau) - dk >= -1e-10 * scale(k, &c.tau))
            .then_some(c.tau);
    }
    let ca = DMatrix::from_fn(act.len(), N, |i, j| all[act[i]].0[j]);
    let rhs = DVector::from_fn(act.len(), |i, _| all[act[i]].1 - all[act[i]].0.dot(&c.tau));
    let gram = &ca * ca.transpose();
    let lambda = gram.svd(true, true).solve(&rhs, 1e-12).unwrap();
    let du = ca.transpose() * &lambda;
    let u = c.tau + Vector::<N>::from_fn(|i, _| du[i]);
    let feasible = all
        .iter()
        .enumerate()
        .all(|(k, (ck, dk))| ck.dot(&u) - dk >= -1e-10 * scale(k, &u));
    let dual = lambda.iter().all(|l| *l >= -1e-10 * (1.0 + c.tau.norm()));
    (feasible && dual).then_some(u)
}

/// What clarabel found: the exact solution its active set gives ([`polish`]), or, where
/// that active set is not optimal (clarabel stopped a little off it), its raw point.
#[derive(Debug)]
enum Reference<const N: usize> {
    Exact(Vector<N>),
    Raw(Vector<N>),
    /// clarabel stopped at its iteration limit at a point that does not polish: the
    /// active-set point must then satisfy the KKT conditions itself ([`polish`] of it
    /// returns it), which for this strictly convex problem makes it the optimum.
    Stalled,
}

/// clarabel on the same problem (tolerances 1e-10), its solution polished to the exact
/// one where it can be ([`polish`]): `Some` when solved (or stopped at the iteration
/// limit at a point that polishes to the KKT point), `None` when primal infeasible;
/// panics on any other status.
fn clarabel<const N: usize>(c: &Case<N>) -> Option<Reference<N>> {
    let m = c.rows.len();
    let nbox = if c.limits.is_some() { 2 * N } else { 0 };
    let nrows = m + nbox;
    let mut colptr = vec![0];
    let mut rowval = Vec::new();
    let mut vals = Vec::new();
    for j in 0..N {
        for (i, (a, _)) in c.rows.iter().enumerate() {
            rowval.push(i);
            vals.push(-a[j]);
        }
        if nbox > 0 {
            rowval.push(m + j);
            vals.push(1.0);
            rowval.push(m + N + j);
            vals.push(-1.0);
        }
        colptr.push(rowval.len());
    }
    let a = CscMatrix::new(nrows, N, colptr, rowval, vals);
    let mut b: Vec<f64> = c.rows.iter().map(|(_, b)| *b).collect();
    if let Some((lo, hi)) = &c.limits {
        b.extend(hi.iter());
        b.extend(lo.iter().map(|x| -x));
    }
    let p = CscMatrix::new(N, N, (0..=N).collect(), (0..N).collect(), vec![1.0; N]);
    let q: Vec<f64> = c.tau.iter().map(|t| -t).collect();
    let settings = DefaultSettings::<f64> {
        verbose: false,
        tol_gap_abs: 1e-10,
        tol_gap_rel: 1e-10,
        tol_feas: 1e-10,
        max_iter: 400,
        ..Default::default()
    };
    let mut s = DefaultSolver::new(&p, &q, &a, &b, &[NonnegativeConeT(nrows)], settings).unwrap();
    s.solve();
    match s.solution.status {
        SolverStatus::Solved | SolverStatus::AlmostSolved | SolverStatus::InsufficientProgress => {
            let raw = Vector::from_fn(|i, _| s.solution.x[i]);
            Some(polish(c, &raw).map_or(Reference::Raw(raw), Reference::Exact))
        }
        SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => None,
        // stalled short of the 1e-10 gap (degenerate cases): its last point still gives
        // the reference where the active set it identifies satisfies the KKT conditions;
        // otherwise there is none (`Reference::Stalled`)
        SolverStatus::MaxIterations => {
            let raw = Vector::from_fn(|i, _| s.solution.x[i]);
            Some(polish(c, &raw).map_or(Reference::Stalled, Reference::Exact))
        }
        other => panic!("clarabel: {other:?}"),
    }
}

fn check<const N: usize>(seed: u64, m: usize, with_limits: bool, feasible: bool) {
    let c = case::<N>(seed, m, with_limits, feasible);
    let lim = c.limits.as_ref().map(|(l, h)| (l, h));
    let cold = project(&c.tau, &c.rows, &[], lim, None);
    let reference = clarabel(&c);
    match (&cold, reference) {
        (Ok(sol), Some(reference)) => {
            assert!(c.feasible, "built infeasible, both solved");
            match reference {
                Reference::Exact(u) => {
                    let dev = (sol.u - u).norm();
                    assert!(
                        dev <= 1e-8 * (1.0 + c.tau.norm()),
                        "n = {N}, m = {m}, seed {seed}: deviation {dev:e}"
                    );
                }
                // clarabel's near-active set does not polish to a KKT point (degenerate
                // rows whose least-squares multipliers go negative): then the active-set
                // point must be feasible and no farther from τ than clarabel's; by strong
                // convexity ‖u − u*‖² ≤ ‖u − τ‖² − ‖u* − τ‖² for feasible u, so both lie
                // near the unique optimum (clarabel to its 1e-10 gap)
                Reference::Raw(u) => {
                    let scale = 1.0 + c.tau.norm();
                    for (k, (ck, dk)) in constraints(&c).iter().enumerate() {
                        let s = ck.dot(&sol.u) - dk;
                        assert!(s >= -1e-9 * (1.0 + dk.abs() + ck.norm() * sol.u.norm()),
                            "n = {N}, m = {m}, seed {seed}: active-set point violates {k} by {s:e}");
                    }
                    let (fs, fc) = ((sol.u - c.tau).norm_squared(), (u - c.tau).norm_squared());
                    assert!(
                        fs <= fc + 1e-9 * scale * scale,
                        "n = {N}, m = {m}, seed {seed}: ‖u − τ‖² {fs:e}, clarabel {fc:e}"
                    );
                    let dev = (sol.u - u).norm();
                    assert!(dev <= 1e-4 * scale, "n = {N}, m = {m}, seed {seed}: deviation {dev:e}");
                }
                Reference::Stalled => {
                    let kkt = polish(&c, &sol.u).unwrap_or_else(|| {
                        panic!("n = {N}, m = {m}, seed {seed}: clarabel stalled and the active-set point is not a KKT point")
                    });
                    let dev = (sol.u - kkt).norm();
                    assert!(
                        dev <= 1e-8 * (1.0 + c.tau.norm()),
                        "n = {N}, m = {m}, seed {seed}: deviation from its KKT point {dev:e}"
                    );
                }
            }
            // a warm start from a nearby problem's active set returns the same point
            let mut warm = WarmStart::default();
            let shifted: Vec<_> = c.rows.iter().map(|(a, b)| (*a, b + 1e-3)).collect();
            let _ = project(&c.tau, &shifted, &[], lim, Some(&mut warm));
            let again = project(&c.tau, &c.rows, &[], lim, Some(&mut warm)).unwrap();
            assert!((again.u - sol.u).norm() <= 1e-10 * (1.0 + c.tau.norm()));
            assert!(sol.u.iter().all(|x| x.is_finite()));
            // a duplicated row (where interior-point methods lose accuracy) changes nothing
            let mut dup = c.rows.clone();
            dup.push(c.rows[seed as usize % m]);
            let d = project(&c.tau, &dup, &[], lim, None).unwrap();
            assert!((d.u - sol.u).norm() <= 1e-10 * (1.0 + c.tau.norm()));
        }
        (Err(ActiveSetError::Infeasible), None) => assert!(!c.feasible),
        (a, b) => panic!(
            "n = {N}, m = {m}, limits {with_limits}, built feasible {}, seed {seed}: active set {a:?}, clarabel {b:?}",
            c.feasible
        ),
    }
}

fn cases() -> u32 {
    std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(500)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: cases(), ..ProptestConfig::default() })]

    #[test]
    fn active_set_matches_clarabel(
        seed in any::<u64>(),
        n in 0usize..7,
        m in 1usize..=60,
        with_limits in any::<bool>(),
        feasible in prop::bool::weighted(0.7),
    ) {
        match n {
            0 => check::<1>(seed, m, with_limits, feasible),
            1 => check::<2>(seed, m, with_limits, feasible),
            2 => check::<3>(seed, m, with_limits, feasible),
            3 => check::<5>(seed, m, with_limits, feasible),
            4 => check::<7>(seed, m, with_limits, feasible),
            5 => check::<9>(seed, m, with_limits, feasible),
            _ => check::<12>(seed, m, with_limits, feasible),
        }
    }
}

/// A case where clarabel stops slightly off the optimal active set (its polished point
/// fails KKT): the comparison falls back to checking the active-set point itself.
#[test]
fn clarabel_off_the_optimal_active_set() {
    for with_limits in [false, true] {
        for feasible in [false, true] {
            check::<5>(1354774824565935936, 55, with_limits, feasible);
        }
    }
}

/// A case (found by the property test) where clarabel reaches its iteration limit at the
/// 1e-10 gap.
#[test]
fn clarabel_stalling_case() {
    check::<9>(7833639617529594944, 13, false, true);
}
