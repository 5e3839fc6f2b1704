//! The physically consistent fit (`elgen identify --consistent`): the full parameters `π`
//! closest to the data whose every body is a physical rigid body.
//!
//! A body's ten parameters are physically consistent — some mass density produces them —
//! exactly when its **pseudo-inertia** is positive semidefinite (Wensing, Kim and Slotine,
//! "Linear matrix inequalities for physically consistent inertial parameter
//! identification", IEEE RA-L 3(1), 2017):
//!
//! ```text
//! J(π_b) = [ ½ tr(I) 1 − I   h ]  ⪰ 0      (I about the body origin, h = m c)
//!          [ hᵀ              m ]
//! ```
//!
//! which implies `m ≥ 0`, the inertia about the centre of mass positive semidefinite and
//! the triangle inequalities. Armature and friction coefficients are constrained to be
//! nonnegative. The problem
//!
//! ```text
//! minimise ½ ‖R E π − r‖² + ½ γ ‖π_D − π0_D‖²   subject to J(π_b) ⪰ 0 for every body,
//!                                                 armature, friction ≥ 0
//! ```
//!
//! (`[R | r]` the weighted least-squares factor of [`super::Identified::factor`], `E` the
//! map from full to base parameters, `D` the columns that only act in combinations or not
//! at all, `π0` the model's own values) is a small semidefinite program: the data fix the
//! base parameters; the tiny `γ` (`1e-8` of the data term's mean curvature) picks, among
//! the full parameter sets with the fitted base parameters, the one nearest the model's
//! own values, and does not bias the identifiable combinations.
//!
//! It is solved by a primal log-barrier interior-point method (Boyd and Vandenberghe,
//! *Convex Optimization*, 2004, §11.3 and §11.6): Newton's method on
//! `t f(π) − Σ_b log det J(π_b) − Σ_j log π_j` with a backtracking line search that keeps
//! every `J` positive definite, `t` growing fiftyfold until the duality gap `m / t` (`m` =
//! 4 per body + 1 per coefficient) is below `1e-7` of the least-squares residual sum of
//! squares or `1e-12` of the weighted torques' energy, whichever is larger. It starts from the least-squares completion, each pseudo-inertia shifted to be
//! positive definite. Newton's method is affine invariant, so the mixed units (kg, kg m,
//! kg m²) and the weights need no scaling. clarabel, which solves the same program, needs
//! a LAPACK library for its semidefinite cones (its feature `sdp`), which a fresh machine
//! does not have; with 4 × 4 cones and at most a few hundred variables, the Hessian
//! `tr(J⁻¹ A_k J⁻¹ A_l)` is cheap and a dense Cholesky factorization (faer) per Newton step
//! is all the method needs.

use faer::linalg::solvers::{DenseSolveCore, Solve};
use faer::{Mat, Side};

use crate::derive::base_parameters::BaseParameters;
use crate::derive::regressor::{Column, ColumnKind};

/// Relative duality gap at which the fit stops (of the least-squares residual sum of
/// squares): far below the residual sum of squares' own sampling spread
/// (`√(2/(S n − B))` relative, 1e-2 for a few thousand equations).
pub const TOLERANCE: f64 = 1e-7;

/// Most Newton steps, over all barrier parameters.
pub const MAX_ITERATIONS: usize = 5_000;

/// Result of the consistent fit.
#[derive(Debug, Clone, PartialEq)]
pub struct Fit {
    /// The full parameters (regressor column order): every body's pseudo-inertia
    /// positive semidefinite, armature and friction nonnegative.
    pub parameters: Vec<f64>,
    /// Their base parameters.
    pub beta: Vec<f64>,
    /// Weighted residual sum of squares of this fit and of the (unconstrained) least
    /// squares: the price of consistency.
    pub rss: (f64, f64),
    /// The smallest eigenvalue of each body's pseudo-inertia (body name, value), for
    /// this fit and for the least-squares completion ([`super::Identified::parameters`]).
    pub min_eigenvalues: Vec<(String, f64, f64)>,
    /// Newton steps taken.
    pub iterations: usize,
    /// The final duality gap bound `m / t` (in weighted residual-sum-of-squares units).
    pub gap: f64,
    /// Whether the gap fell below its target (module docs) within
    /// [`MAX_ITERATIONS`] Newton steps.
    pub converged: bool,
}

/// One cone of `w = T π`.
enum Block {
    /// A body's pseudo-inertia: the columns of its ten parameters, Pinocchio's order.
    Body { name: String, cols: [usize; 10] },
    /// A nonnegative coefficient (armature, friction): its column.
    NonNegative(usize),
}

/// `svec(J(π_b))`: `[J00, J11, J22, J33, √2 J01, √2 J02, √2 J12, √2 J03, √2 J13, √2 J23]`
/// from `[m, hx, hy, hz, Ixx, Ixy, Iyy, Ixz, Iyz, Izz]`.
fn svec(p: &[f64; 10]) -> [f64; 10] {
    let s = std::f64::consts::SQRT_2;
    let [m, hx, hy, hz, ixx, ixy, iyy, ixz, iyz, izz] = *p;
    [
        0.5 * (-ixx + iyy + izz),
        0.5 * (ixx - iyy + izz),
        0.5 * (ixx + iyy - izz),
        m,
        -s * ixy,
        -s * ixz,
        -s * iyz,
        s * hx,
        s * hy,
        s * hz,
    ]
}

/// The inverse of [`svec`].
fn unsvec(w: &[f64; 10]) -> [f64; 10] {
    let s = std::f64::consts::SQRT_2;
    let [j00, j11, j22, j33, j01, j02, j12, j03, j13, j23] = *w;
    [
        j33,
        j03 / s,
        j13 / s,
        j23 / s,
        j11 + j22,
        -j01 / s,
        j00 + j22,
        -j02 / s,
        -j12 / s,
        j00 + j11,
    ]
}

/// The 4 × 4 matrix of an svec.
fn unpack(w: &[f64; 10]) -> Mat<f64> {
    let s = std::f64::consts::SQRT_2;
    let mut j = Mat::<f64>::zeros(4, 4);
    for k in 0..4 {
        j[(k, k)] = w[k];
    }
    for (idx, (a, b)) in [(0, 1), (0, 2), (1, 2), (0, 3), (1, 3), (2, 3)]
        .into_iter()
        .enumerate()
    {
        j[(a, b)] = w[4 + idx] / s;
        j[(b, a)] = w[4 + idx] / s;
    }
    j
}

/// The smallest eigenvalue of the pseudo-inertia of a body's ten parameters
/// (`[m, hx, hy, hz, Ixx, Ixy, Iyy, Ixz, Iyz, Izz]`): negative when they are not
/// physically consistent.
pub fn pseudo_inertia_min_eigenvalue(p: &[f64; 10]) -> f64 {
    min_eigenvalue(&svec(p))
}

/// The smallest eigenvalue of a pseudo-inertia given as svec.
fn min_eigenvalue(w: &[f64; 10]) -> f64 {
    unpack(w)
        .self_adjoint_eigenvalues(Side::Lower)
        .map(|v| v.into_iter().fold(f64::INFINITY, f64::min))
        .unwrap_or(f64::NAN)
}

fn blocks(columns: &[Column], names: &dyn Fn(usize) -> String) -> Vec<Block> {
    let mut out = Vec::new();
    let mut body: Option<(usize, [usize; 10])> = None;
    for (j, c) in columns.iter().enumerate() {
        match c.kind {
            ColumnKind::Inertial { body: b, k } => {
                let entry = body.get_or_insert((b, [usize::MAX; 10]));
                if entry.0 != b {
                    out.push(Block::Body {
                        name: names(entry.0),
                        cols: entry.1,
                    });
                    *entry = (b, [usize::MAX; 10]);
                }
                entry.1[k] = j;
            }
            ColumnKind::Armature { .. }
            | ColumnKind::Viscous { .. }
            | ColumnKind::Coulomb { .. } => out.push(Block::NonNegative(j)),
        }
    }
    if let Some((b, cols)) = body {
        out.push(Block::Body {
            name: names(b),
            cols,
        });
    }
    out
}

/// `∂J/∂π_k` for the ten parameters of a body (constant: `J` is linear).
fn basis() -> [Mat<f64>; 10] {
    std::array::from_fn(|k| {
        let mut e = [0.0; 10];
        e[k] = 1.0;
        unpack(&svec(&e))
    })
}

/// The pseudo-inertias' Cholesky factors at `pi`, or `None` if one is not positive
/// definite or a nonnegative coefficient is not positive.
fn interior(blocks: &[Block], pi: &[f64]) -> Option<Vec<Mat<f64>>> {
    let mut inverses = Vec::new();
    for blk in blocks {
        match blk {
            Block::Body { cols, .. } => {
                let j = unpack(&svec(&cols.map(|c| pi[c])));
                let llt = j.llt(Side::Lower).ok()?;
                let l = llt.L();
                if (0..4).any(|i| !positive(l[(i, i)])) {
                    return None;
                }
                inverses.push(llt.inverse());
            }
            Block::NonNegative(c) => {
                if !positive(pi[*c]) {
                    return None;
                }
            }
        }
    }
    Some(inverses)
}

/// Finite and strictly positive (false for NaN).
fn positive(x: f64) -> bool {
    x.is_finite() && x > 0.0
}

/// `−Σ log det J_b − Σ log π_j`, for a point of [`interior`].
fn barrier(blocks: &[Block], pi: &[f64]) -> f64 {
    let mut v = 0.0;
    for blk in blocks {
        match blk {
            Block::Body { cols, .. } => {
                let j = unpack(&svec(&cols.map(|c| pi[c])));
                if let Ok(llt) = j.llt(Side::Lower) {
                    let l = llt.L();
                    v -= 2.0 * (0..4).map(|i| l[(i, i)].ln()).sum::<f64>();
                } else {
                    return f64::INFINITY;
                }
            }
            Block::NonNegative(c) => v -= pi[*c].ln(),
        }
    }
    v
}

/// The physically consistent fit of the identification whose weighted factor is
/// `factor` (see the [module docs](self)); `pi0` the model's own parameters, `body_name`
/// the name of body `b`.
pub fn fit(
    factor: &[Vec<f64>],
    base: &BaseParameters,
    columns: &[Column],
    pi0: &[f64],
    body_name: &dyn Fn(usize) -> String,
) -> Fit {
    let p = columns.len();
    let b = base.len();
    // E (b × P): β = E π
    let mut e = Mat::<f64>::zeros(b, p);
    for (i, (&ind, comb)) in base.independent.iter().zip(&base.combinations).enumerate() {
        e[(i, ind)] = 1.0;
        for &(d, k) in comb {
            e[(i, d)] += k;
        }
    }
    let a = Mat::<f64>::from_fn(b, b, |i, j| factor[i][j]);
    let c = Mat::<f64>::from_fn(b, 1, |i, _| factor[i][b]);
    let ae = &a * &e;
    let mut h = ae.transpose() * &ae;
    let mean_curvature = (0..p).map(|j| h[(j, j)]).sum::<f64>() / b.max(1) as f64;
    let gamma = 1e-8 * mean_curvature.max(f64::MIN_POSITIVE);
    let mut free = vec![true; p];
    for &i in &base.independent {
        free[i] = false;
    }
    for j in (0..p).filter(|&j| free[j]) {
        h[(j, j)] += gamma;
    }
    let blocks = blocks(columns, body_name);
    let basis = basis();
    let rss = |pi: &[f64]| -> f64 {
        let beta = base.map(pi);
        let mut s = factor[b][b] * factor[b][b];
        for i in 0..b {
            let r: f64 = (i..b).map(|j| factor[i][j] * beta[j]).sum::<f64>() - factor[i][b];
            s += r * r;
        }
        s
    };
    // f(π) = ½ ‖A E π − c‖² + ½ γ ‖π_D − π0_D‖² and its gradient, from the residuals
    // (no cancellation between ½ πᵀHπ and qᵀπ)
    let residual = |pi: &[f64]| -> Vec<f64> {
        (0..b)
            .map(|i| (0..p).map(|j| ae[(i, j)] * pi[j]).sum::<f64>() - c[(i, 0)])
            .collect()
    };
    let objective = |pi: &[f64]| -> f64 {
        let r = residual(pi);
        let data: f64 = r.iter().map(|x| x * x).sum();
        let prior: f64 = (0..p)
            .filter(|&j| free[j])
            .map(|j| (pi[j] - pi0[j]).powi(2))
            .sum();
        0.5 * data + 0.5 * gamma * prior
    };
    let gradient = |pi: &[f64]| -> Vec<f64> {
        let r = residual(pi);
        (0..p)
            .map(|j| {
                let g: f64 = (0..b).map(|i| ae[(i, j)] * r[i]).sum();
                g + if free[j] {
                    gamma * (pi[j] - pi0[j])
                } else {
                    0.0
                }
            })
            .collect()
    };
    let ls = {
        let mut x = vec![0.0; b];
        for i in (0..b).rev() {
            let s: f64 = ((i + 1)..b).map(|j| factor[i][j] * x[j]).sum();
            x[i] = (factor[i][b] - s) / factor[i][i];
        }
        base.complete(&x, pi0)
    };
    let rss_ls = rss(&ls);

    // a strictly feasible start: the least-squares completion, each pseudo-inertia
    // shifted by its most negative eigenvalue plus 1e-3 of its trace (at least 1e-9) times
    // the identity, coefficients at least 1e-6
    let mut pi = ls.clone();
    let mut dims = 0usize;
    for blk in &blocks {
        match blk {
            Block::Body { cols, .. } => {
                dims += 4;
                let mut w = svec(&cols.map(|c| pi[c]));
                let tr = (w[0] + w[1] + w[2] + w[3]).abs();
                let min = min_eigenvalue(&w).min(0.0);
                let shift = -min + 1e-3 * tr + 1e-9;
                for v in &mut w[..4] {
                    *v += shift;
                }
                let v = unsvec(&w);
                for (k, &c) in cols.iter().enumerate() {
                    pi[c] = v[k];
                }
            }
            Block::NonNegative(c) => {
                dims += 1;
                pi[*c] = pi[*c].max(1e-6);
            }
        }
    }
    let m = dims.max(1) as f64;
    // the gap asked for: TOLERANCE of the least-squares residual, but no finer than
    // 1e-12 of the weighted torques' energy ‖r‖² (noise-free logs have a residual of
    // rounding, which no fit can be asked to match to nine digits)
    let energy: f64 = (0..=b).map(|i| factor[i][b] * factor[i][b]).sum();
    let target = (TOLERANCE * rss_ls)
        .max(1e-12 * energy)
        .max(f64::MIN_POSITIVE);
    // t such that the barrier and the data weigh alike at the start
    let f_scale = (objective(&pi) - objective(&ls))
        .abs()
        .max(rss_ls)
        .max(f64::MIN_POSITIVE);
    let mut t = m / f_scale;
    let mut iterations = 0;
    let mut converged = false;
    'outer: loop {
        // centering: Newton on t f + φ
        loop {
            if iterations >= MAX_ITERATIONS {
                break 'outer;
            }
            let Some(inverses) = interior(&blocks, &pi) else {
                break 'outer;
            };
            iterations += 1;
            let mut grad: Vec<f64> = gradient(&pi).into_iter().map(|g| t * g).collect();
            let mut hess = Mat::<f64>::zeros(p, p);
            for i in 0..p {
                for j in 0..p {
                    hess[(i, j)] = t * h[(i, j)];
                }
            }
            let mut bi = 0;
            for blk in &blocks {
                match blk {
                    Block::Body { cols, .. } => {
                        let jinv = &inverses[bi];
                        bi += 1;
                        let ja: Vec<Mat<f64>> = basis.iter().map(|ak| jinv * ak).collect();
                        for k in 0..10 {
                            let tr_k: f64 = (0..4).map(|i| ja[k][(i, i)]).sum();
                            grad[cols[k]] -= tr_k;
                            for l in 0..10 {
                                // tr(J⁻¹A_k J⁻¹A_l)
                                let mut tr = 0.0;
                                for i in 0..4 {
                                    for r in 0..4 {
                                        tr += ja[k][(i, r)] * ja[l][(r, i)];
                                    }
                                }
                                hess[(cols[k], cols[l])] += tr;
                            }
                        }
                    }
                    Block::NonNegative(c) => {
                        grad[*c] -= 1.0 / pi[*c];
                        hess[(*c, *c)] += 1.0 / (pi[*c] * pi[*c]);
                    }
                }
            }
            let Ok(llt) = hess.llt(Side::Lower) else {
                break 'outer;
            };
            let g = Mat::<f64>::from_fn(p, 1, |i, _| -grad[i]);
            let step = llt.solve(&g);
            let dir: Vec<f64> = (0..p).map(|i| step[(i, 0)]).collect();
            let decrement: f64 = -grad.iter().zip(&dir).map(|(g, d)| g * d).sum::<f64>();
            if decrement / 2.0 <= 1e-10 {
                break;
            }
            // backtracking: stay interior, then Armijo
            let value = |x: &[f64]| t * objective(x) + barrier(&blocks, x);
            let v0 = value(&pi);
            let mut s = 1.0;
            let next = loop {
                let x: Vec<f64> = pi.iter().zip(&dir).map(|(a, d)| a + s * d).collect();
                if interior(&blocks, &x).is_some() && value(&x) <= v0 - 0.25 * s * decrement {
                    break Some(x);
                }
                s *= 0.5;
                if s < 1e-12 {
                    break None;
                }
            };
            match next {
                Some(x) => pi = x,
                None => break,
            }
        }
        if m / t <= target {
            converged = true;
            break;
        }
        t *= 50.0;
    }
    let min_eigenvalues = blocks
        .iter()
        .filter_map(|blk| match blk {
            Block::Body { name, cols } => Some((
                name.clone(),
                min_eigenvalue(&svec(&cols.map(|c| pi[c]))),
                min_eigenvalue(&svec(&cols.map(|c| ls[c]))),
            )),
            Block::NonNegative(_) => None,
        })
        .collect();
    Fit {
        beta: base.map(&pi),
        rss: (rss(&pi), rss_ls),
        min_eigenvalues,
        iterations,
        gap: m / t,
        converged,
        parameters: pi,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn svec_round_trips_and_is_the_pseudo_inertia() {
        let p = [2.0, 0.1, -0.2, 0.3, 0.5, 0.01, 0.4, -0.02, 0.03, 0.3];
        let back = unsvec(&svec(&p));
        for (a, b) in p.iter().zip(&back) {
            assert!((a - b).abs() < 1e-15, "{a} vs {b}");
        }
        // a point mass m at c: J = m [c; 1][c; 1]ᵀ, rank one
        let (m, c) = (1.5, [0.1, -0.2, 0.3]);
        let cc: f64 = c.iter().map(|x| x * x).sum();
        let i = |r: usize, s: usize| m * (if r == s { cc } else { 0.0 } - c[r] * c[s]);
        let point = [
            m,
            m * c[0],
            m * c[1],
            m * c[2],
            i(0, 0),
            i(0, 1),
            i(1, 1),
            i(0, 2),
            i(1, 2),
            i(2, 2),
        ];
        let j = unpack(&svec(&point));
        let v = [c[0], c[1], c[2], 1.0];
        for a in 0..4 {
            for b in 0..4 {
                assert!((j[(a, b)] - m * v[a] * v[b]).abs() < 1e-14);
            }
        }
        assert!(min_eigenvalue(&svec(&point)).abs() < 1e-12);
    }
}
