//! `--batch` (a build with `CORPUS_BATCH=1`, whose models have both batched kinds): per
//! robot, the batched functions (`DynamicsBatch`: four states per call in `f64`, eight in
//! `f32`) checked and timed against the single-state functions of the same generated
//! code, with the protocol of `robots/examples/batch_speed.rs`.
//!
//! Checks, at every state: the `f64` lanes equal the single-state calls bit for bit; the
//! `f32` lanes are within 2⁻¹⁶ of each output's scale (`M`: its largest entry; `C q̇ + G`:
//! `|G| + |M| |q̇|²`; `τ`: `|M| |q̈|` plus that), and forward dynamics within 2⁻¹⁶ of the
//! perturbation bound `κ(M) |q̈| + (|τ| + |C q̇ + G|) / λ_min(M)`, the bounds of
//! `robots/tests/batch_f32.rs`. Timing: each (single, `f64` batched, `f32` batched)
//! triple measured five times in alternation, the median of each, ns per state.

use std::hint::black_box;

use elgen_runtime::batch::{LANES, LANES_F32};
use elgen_runtime::nalgebra::DMatrix;
use elgen_runtime::{DynamicsBatch, Vector};
use serde_json::{json, Value};

use crate::timer;

/// `f32` tolerance relative to an output's scale (as robots/tests/batch_f32.rs).
const TOL_F32: f64 = 1.0 / 65536.0;
/// Alternations of each timed triple.
const ROUNDS: usize = 5;
/// The outputs, in the order of the results.
pub const OUTPUTS: [&str; 4] = ["M", "tau", "nle", "fd"];

/// One state: q, q̇, q̈ and τ = ID(q, q̇, q̈).
pub struct Sample<const N: usize> {
    pub q: Vector<N>,
    pub qd: Vector<N>,
    pub qdd: Vector<N>,
    pub tau: Vector<N>,
}

/// The states in groups of `L` (a multiple of `L` states).
struct Groups<const N: usize, const L: usize> {
    q: Vec<[Vector<N>; L]>,
    qd: Vec<[Vector<N>; L]>,
    qdd: Vec<[Vector<N>; L]>,
    tau: Vec<[Vector<N>; L]>,
}

fn groups<const N: usize, const L: usize>(s: &[Sample<N>]) -> Groups<N, L> {
    assert_eq!(s.len() % L, 0);
    let g = |f: fn(&Sample<N>) -> Vector<N>| {
        s.chunks(L)
            .map(|c| core::array::from_fn(|k| f(&c[k])))
            .collect()
    };
    Groups {
        q: g(|x| x.q),
        qd: g(|x| x.qd),
        qdd: g(|x| x.qdd),
        tau: g(|x| x.tau),
    }
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn same_bits<const N: usize>(a: &[f64], b: &[f64], what: &str, key: &str, i: usize) {
    let same = a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits());
    assert!(
        same,
        "{key} state {i}: the f64 batch's {what} differs from the single-state call"
    );
}

/// The largest `f32` error relative to its bound, per output, over the states.
fn f32_errors<const N: usize, D: DynamicsBatch<N>>(key: &str, d: &D, s: &[Sample<N>]) -> [f64; 4] {
    let h = groups::<N, LANES_F32>(s);
    let mut worst = [0.0f64; 4];
    for (g, chunk) in s.chunks(LANES_F32).enumerate() {
        let m32 = d.mass_matrix_batch_f32(&h.q[g]);
        let tau32 = d.inverse_dynamics_batch_f32(&h.q[g], &h.qd[g], &h.qdd[g]);
        let nle32 = d.nonlinear_effects_batch_f32(&h.q[g], &h.qd[g]);
        let fd32 = d.forward_dynamics_batch_f32(&h.q[g], &h.qd[g], &h.tau[g]);
        for (k, x) in chunk.iter().enumerate() {
            let m = d.mass_matrix(&x.q);
            let nle = d.nonlinear_effects(&x.q, &x.qd);
            let scale_m = m.amax();
            let scale_nle = d.gravity(&x.q).amax() + scale_m * x.qd.amax().powi(2);
            let scale_tau = scale_m * x.qdd.amax() + scale_nle;
            let eig = DMatrix::from_column_slice(N, N, m.as_slice())
                .symmetric_eigen()
                .eigenvalues;
            let (lo, hi) = (eig.min(), eig.max());
            let fd_bound = (hi / lo) * x.qdd.norm() + (x.tau.norm() + nle.norm()) / lo;
            let back = fd32[k]
                .as_ref()
                .unwrap_or_else(|e| panic!("{key}: f32 forward dynamics: {e}"));
            let r = [
                (m32[k] - m).amax() / scale_m,
                (tau32[k] - x.tau).amax() / scale_tau,
                (nle32[k] - nle).amax() / scale_nle,
                (back - x.qdd).norm() / fd_bound,
            ];
            for (w, r) in worst.iter_mut().zip(r) {
                *w = w.max(r / TOL_F32);
            }
        }
    }
    worst
}

/// Checks and times the batched functions of `d` at `s` (a multiple of eight states);
/// prints and returns the figures.
pub fn run<const N: usize, D: DynamicsBatch<N>>(key: &str, d: &D, s: &[Sample<N>]) -> Value {
    assert!(
        D::SIMD && D::SIMD_F32,
        "{key}: not generated with both batched kinds (build with CORPUS_BATCH=1)"
    );
    let g = groups::<N, LANES>(s);
    for (gi, chunk) in s.chunks(LANES).enumerate() {
        let m = d.mass_matrix_batch(&g.q[gi]);
        let tau = d.inverse_dynamics_batch(&g.q[gi], &g.qd[gi], &g.qdd[gi]);
        let nle = d.nonlinear_effects_batch(&g.q[gi], &g.qd[gi]);
        let fd = d.forward_dynamics_batch(&g.q[gi], &g.qd[gi], &g.tau[gi]);
        for (k, x) in chunk.iter().enumerate() {
            let i = LANES * gi + k;
            same_bits::<N>(m[k].as_slice(), d.mass_matrix(&x.q).as_slice(), "M", key, i);
            let single = d.inverse_dynamics(&x.q, &x.qd, &x.qdd);
            same_bits::<N>(tau[k].as_slice(), single.as_slice(), "τ", key, i);
            let single = d.nonlinear_effects(&x.q, &x.qd);
            same_bits::<N>(nle[k].as_slice(), single.as_slice(), "C q̇ + G", key, i);
            let single = d
                .forward_dynamics(&x.q, &x.qd, &x.tau)
                .expect("forward dynamics");
            let lane = fd[k].as_ref().expect("batched forward dynamics");
            same_bits::<N>(lane.as_slice(), single.as_slice(), "q̈", key, i);
        }
    }
    let err = f32_errors(key, d, s);
    assert!(
        err.iter().all(|&e| e <= 1.0),
        "{key}: f32 batch beyond its bound: {err:?}"
    );

    let h = groups::<N, LANES_F32>(s);
    let n = s.len();
    let d = black_box(d);
    let x = |i: usize| black_box(&s[i]);
    let triple =
        |single: &mut dyn FnMut(usize), b4: &mut dyn FnMut(usize), b8: &mut dyn FnMut(usize)| {
            let (mut a, mut b, mut c) = (Vec::new(), Vec::new(), Vec::new());
            for _ in 0..ROUNDS {
                a.push(timer::time(n, &mut *single).0);
                b.push(timer::time(n / LANES, &mut *b4).0 / LANES as f64);
                c.push(timer::time(n / LANES_F32, &mut *b8).0 / LANES_F32 as f64);
            }
            [median(a), median(b), median(c)]
        };
    let times = [
        triple(
            &mut |i| {
                black_box(d.mass_matrix(&x(i).q));
            },
            &mut |i| {
                black_box(d.mass_matrix_batch(black_box(&g.q[i])));
            },
            &mut |i| {
                black_box(d.mass_matrix_batch_f32(black_box(&h.q[i])));
            },
        ),
        triple(
            &mut |i| {
                black_box(d.inverse_dynamics(&x(i).q, &x(i).qd, &x(i).qdd));
            },
            &mut |i| {
                let (q, qd, qdd) = black_box((&g.q[i], &g.qd[i], &g.qdd[i]));
                black_box(d.inverse_dynamics_batch(q, qd, qdd));
            },
            &mut |i| {
                let (q, qd, qdd) = black_box((&h.q[i], &h.qd[i], &h.qdd[i]));
                black_box(d.inverse_dynamics_batch_f32(q, qd, qdd));
            },
        ),
        triple(
            &mut |i| {
                black_box(d.nonlinear_effects(&x(i).q, &x(i).qd));
            },
            &mut |i| {
                let (q, qd) = black_box((&g.q[i], &g.qd[i]));
                black_box(d.nonlinear_effects_batch(q, qd));
            },
            &mut |i| {
                let (q, qd) = black_box((&h.q[i], &h.qd[i]));
                black_box(d.nonlinear_effects_batch_f32(q, qd));
            },
        ),
        triple(
            &mut |i| {
                let _ = black_box(d.forward_dynamics(&x(i).q, &x(i).qd, &x(i).tau));
            },
            &mut |i| {
                let (q, qd, tau) = black_box((&g.q[i], &g.qd[i], &g.tau[i]));
                let _ = black_box(d.forward_dynamics_batch(q, qd, tau));
            },
            &mut |i| {
                let (q, qd, tau) = black_box((&h.q[i], &h.qd[i], &h.tau[i]));
                let _ = black_box(d.forward_dynamics_batch_f32(q, qd, tau));
            },
        ),
    ];
    let round1 = |x: f64| (x * 10.0).round() / 10.0;
    let round3 = |x: f64| (x * 1000.0).round() / 1000.0;
    let mut per = serde_json::Map::new();
    for ((o, [single, b4, b8]), e) in OUTPUTS.iter().zip(times).zip(err) {
        println!(
            "| {key} | {o} | {single:.1} | {b4:.1} | {:.2}× | {b8:.1} | {:.2}× | {e:.3} |",
            single / b4,
            single / b8
        );
        per.insert(
            o.to_string(),
            json!({"single_ns": round1(single), "f64x4_ns": round1(b4), "f32x8_ns": round1(b8),
                   "f64x4_ratio": round3(single / b4), "f32x8_ratio": round3(single / b8),
                   "f32_error_of_bound": round3(e)}),
        );
    }
    json!({"key": key, "dof": N, "states": n, "outputs": per})
}
