//! Small dense Cholesky factorizations and eigenvalue bounds of mass matrices.

use crate::dynamics::{Matrix, Vector};

/// The previous tick's estimate of the eigenvector of `λ_min(M0)`, the warm start of
/// [`min_eigenvalue_certified`]. [`Default`] (zero) means "none": the routine then starts
/// from a fixed vector.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MinEigenWarmStart<const N: usize> {
    v: Vector<N>,
    steps: usize,
    fallbacks: usize,
}

impl<const N: usize> Default for MinEigenWarmStart<N> {
    fn default() -> Self {
        Self {
            v: Vector::zeros(),
            steps: 0,
            fallbacks: 0,
        }
    }
}

impl<const N: usize> MinEigenWarmStart<N> {
    /// The stored unit vector (zero before the first call).
    pub fn vector(&self) -> &Vector<N> {
        &self.v
    }

    /// Inverse iterations of the last call.
    pub fn last_steps(&self) -> usize {
        self.steps
    }

    /// Calls so far that ended in the Newton fallback (no certificate from the inverse
    /// iteration).
    pub fn fallbacks(&self) -> usize {
        self.fallbacks
    }
}

/// Inverse iterations [`min_eigenvalue_certified`] runs before it falls back to
/// [`min_eigenvalue_lower_bound`].
pub const MIN_EIG_MAX_INVERSE_ITERATIONS: usize = 16;

/// The rounding margin `δ = 2 (N + 2) ε tr(M)` of a Cholesky certificate: when the
/// factorization of `M − σI` (diagonal shifted first, as `cholesky_shifted` does)
/// completes in floating point, `λ_min(M) ≥ σ − δ`. Higham, *Accuracy and Stability of
/// Numerical Algorithms*, Thm. 10.3: the computed factor satisfies
/// `RᵀR = fl(M − σI) + ΔA` with `|ΔA| ≤ γ_{N+1} |Rᵀ||R|`, so
/// `‖ΔA‖₂ ≤ γ_{N+1} ‖R‖²_F = γ_{N+1} tr(RᵀR) ≤ γ_{N+1} tr(M) / (1 − γ_{N+1})`, and
/// forming the shifted diagonal adds at most `ε max|m_jj − σ| ≤ ε tr(M)`; together less
/// than `(N + 2) ε tr(M)` for `N ε ≪ 1`, doubled to cover the rounding of `δ`, `tr` and
/// the final subtraction.
pub fn cholesky_certificate_margin<const N: usize>(m: &Matrix<N>) -> f64 {
    let tr: f64 = (0..N).map(|i| m[(i, i)].abs()).sum();
    2.0 * (N as f64 + 2.0) * f64::EPSILON * tr
}

/// A certified lower bound on `λ_min(M)` for a symmetric positive definite `M`, given the
/// lower triangle of its Cholesky factor `L` (only that triangle is read), by inverse
/// iteration warm-started from `warm` (updated to the new eigenvector estimate).
///
/// Each step solves `M y = x` with `L` (two triangular solves, `N²` multiplications), sets
/// `x = y/‖y‖` and `θ = xᵀ_old y / yᵀy`, the Rayleigh quotient of `M` at `y` (no product
/// with `M`: `M y = x_old`). `θ ≥ λ_min` and `θ → λ_min` linearly with ratio
/// `(λ_1/λ_2)²`. Once `θ` changes by at most `MIN_EIG_RTOL θ` between steps the
/// candidate `σ = θ (1 − MIN_EIG_RTOL)` is **certified** by a Cholesky factorization of
/// `M − σI`: if it completes, `λ_min ≥ σ − δ` with the rounding margin
/// `δ =` [`cholesky_certificate_margin`], and `σ − δ` is returned; otherwise the
/// iteration goes on. Whatever the iterates (a warm start far off, a cluster or a double
/// smallest eigenvalue, rounding), the returned value is a lower bound: after
/// [`MIN_EIG_MAX_INVERSE_ITERATIONS`] steps without a certificate, or for a non-finite
/// iterate, the routine returns [`min_eigenvalue_lower_bound`] `− δ` (Newton from below,
/// certified by the same Cholesky argument).
///
/// Accuracy: `λ_min (1 − MIN_EIG_RTOL) − 2δ ≤ x ≤ λ_min` (the lower side: `θ` is a
/// Rayleigh quotient of a solve with backward error below `δ`; the fallback has the same
/// bound). On the Panda (`λ_2/λ_1 ≈ 5`) at 1 kHz: 2–4 steps and one factorization from
/// the previous tick's vector, against 4–6 Newton steps of one factorization and one
/// triangular inverse each.
pub fn min_eigenvalue_certified<const N: usize>(
    m: &Matrix<N>,
    l: &Matrix<N>,
    warm: &mut MinEigenWarmStart<N>,
) -> f64 {
    let delta = cholesky_certificate_margin(m);
    let mut x = warm.v;
    let xn = x.norm();
    if xn > 0.0 && xn.is_finite() {
        x /= xn;
    } else {
        // cold start: a fixed vector with a component along every axis
        x = Vector::from_fn(|i, _| 1.0 + i as f64 / N as f64);
        x /= x.norm();
    }
    let mut inv_diag = [0.0f64; N];
    for i in 0..N {
        inv_diag[i] = 1.0 / l[(i, i)];
    }
    let mut theta_prev = f64::INFINITY;
    for step in 1..=MIN_EIG_MAX_INVERSE_ITERATIONS {
        warm.steps = step;
        let y = cholesky_solve_lower(l, &inv_diag, &x);
        let yy = y.norm_squared();
        let theta = x.dot(&y) / yy;
        if !(theta > 0.0 && theta.is_finite() && yy.is_finite()) {
            break;
        }
        x = y / yy.sqrt();
        if (theta_prev - theta).abs() <= MIN_EIG_RTOL * theta {
            let sigma = theta * (1.0 - MIN_EIG_RTOL);
            if cholesky_shifted_exists(m, sigma) {
                warm.v = x;
                return sigma - delta;
            }
        }
        theta_prev = theta;
    }
    warm.v = if x.iter().all(|v| v.is_finite()) {
        x
    } else {
        Vector::zeros()
    };
    warm.fallbacks += 1;
    min_eigenvalue_lower_bound(m, l) - delta
}

/// `M⁻¹ x = L⁻ᵀ L⁻¹ x` for the lower triangle of `l` with the reciprocals of its diagonal.
#[inline]
fn cholesky_solve_lower<const N: usize>(
    l: &Matrix<N>,
    inv_diag: &[f64; N],
    x: &Vector<N>,
) -> Vector<N> {
    let mut z = *x;
    for i in 0..N {
        let mut s = z[i];
        for k in 0..i {
            s -= l[(i, k)] * z[k];
        }
        z[i] = s * inv_diag[i];
    }
    for i in (0..N).rev() {
        let mut s = z[i];
        for k in i + 1..N {
            s -= l[(k, i)] * z[k];
        }
        z[i] = s * inv_diag[i];
    }
    z
}

/// Relative accuracy of [`min_eigenvalue_lower_bound`]: it stops once `λ_min` is known to
/// lie in `[x, x (1 + MIN_EIG_RTOL)]`.
pub const MIN_EIG_RTOL: f64 = 1e-10;

/// A certified lower bound `x ≤ λ_min(M)` within [`MIN_EIG_RTOL`] relative, for a
/// symmetric positive definite `M` given the lower triangle of its Cholesky factor (only
/// the lower triangle of `l` is read).
///
/// Newton's method on `p(λ) = det(M − λI)` from `λ = 0`: the step is
/// `−p/p' = 1 / tr((M − λI)⁻¹) = 1 / ‖L_λ⁻¹‖²_F` with `L_λ` the Cholesky factor of
/// `M − λI`. For a polynomial with only real roots, Newton started left of the smallest
/// root increases monotonically towards it and never passes it
/// (`Σ_i 1/(λ_i − x) ≥ 1/(λ_1 − x)`, so the step is at most `λ_1 − x`), and, since
/// `Σ_i 1/(λ_i − x) ≤ N/(λ_1 − x)`, `λ_1 − x ≤ N · step`: the iteration stops when
/// `N · step ≤ MIN_EIG_RTOL · x`. Each iterate is accepted only if `M − xI` has a
/// Cholesky factor (positive definite, so `x < λ_1` up to rounding of order
/// `ε‖M‖`); the next step needs that factor anyway. Convergence is quadratic for a
/// simple smallest eigenvalue (4–6 steps on the Panda, whose smallest eigenvalue is
/// 5× below the next), linear with ratio `1 − 1/k` for a cluster of `k` (then at most
/// 60 steps, still a lower bound). Cost per step: one `N × N` Cholesky and one
/// triangular inverse, `N³/3` multiplications.
pub fn min_eigenvalue_lower_bound<const N: usize>(m: &Matrix<N>, l: &Matrix<N>) -> f64 {
    let mut x = 0.0f64;
    let mut l = *l;
    for _ in 0..60 {
        let t = inverse_frobenius_sq(&l);
        if !(t > 0.0 && t.is_finite()) {
            break;
        }
        let mut step = 1.0 / t;
        // In exact arithmetic `x + step ≤ λ_1`; near convergence the computed trace of
        // the nearly singular `(M − xI)⁻¹` can be off by rounding, so a refused step is
        // halved (the bound `λ_1 − x ≤ N · step` still holds for the full step).
        let full = step;
        let mut accepted = false;
        for _ in 0..4 {
            if let Some(lc) = cholesky_shifted(m, x + step) {
                x += step;
                l = lc;
                accepted = true;
                break;
            }
            step *= 0.5;
        }
        if !accepted || N as f64 * full <= MIN_EIG_RTOL * x {
            break;
        }
    }
    x
}

/// `‖L⁻¹‖²_F` for a lower-triangular `L` with positive diagonal (column by column of
/// `L⁻¹` by forward substitution).
fn inverse_frobenius_sq<const N: usize>(l: &Matrix<N>) -> f64 {
    let mut sum = 0.0;
    let mut col = [0.0f64; N];
    for j in 0..N {
        // L y = e_j: y_i = 0 for i < j.
        for i in j..N {
            let mut s = if i == j { 1.0 } else { 0.0 };
            for k in j..i {
                s -= l[(i, k)] * col[k];
            }
            col[i] = s / l[(i, i)];
            sum += col[i] * col[i];
        }
    }
    sum
}

/// `M⁻¹ b` for a symmetric positive definite `M`: the Cholesky factorization `M = L Lᵀ`
/// in place (the lower triangle of `m` is read and overwritten by `L`), then the two
/// triangular solves. `None` when a pivot is not positive (or is NaN).
///
/// The loop form of what generated `forward_dynamics` unrolls for small systems, with the
/// same operations in the same order (`l_jj = √(m_jj − Σ_k l_jk²)`, `l_ij = (m_ij −
/// Σ_k l_ik l_jk) · (1 / l_jj)`, sums in increasing `k`); generated code calls it above
/// the size where the unrolled factorization, O(N³) statements, costs more to compile
/// than it saves at run time (`elgen::emit`, `UNROLL_MAX_DOF`).
///
/// ```
/// use elgen_runtime::{Matrix, Vector};
/// let mut m = Matrix::<2>::new(4.0, 2.0, 2.0, 3.0);
/// let x = elgen_runtime::math::cholesky_solve(&mut m, Vector::<2>::new(2.0, 1.0)).unwrap();
/// assert!((x[0] - 0.5).abs() < 1e-15 && x[1].abs() < 1e-15);
/// assert!(elgen_runtime::math::cholesky_solve(&mut Matrix::<2>::zeros(), Vector::<2>::zeros()).is_none());
/// ```
pub fn cholesky_solve<const N: usize>(m: &mut Matrix<N>, b: Vector<N>) -> Option<Vector<N>> {
    let mut inv = [0.0f64; N];
    for j in 0..N {
        let mut d = m[(j, j)];
        for k in 0..j {
            d -= m[(j, k)] * m[(j, k)];
        }
        if !(d > 0.0) {
            return None;
        }
        let d = d.sqrt();
        m[(j, j)] = d;
        inv[j] = 1.0 / d;
        for i in j + 1..N {
            let mut s = m[(i, j)];
            for k in 0..j {
                s -= m[(i, k)] * m[(j, k)];
            }
            m[(i, j)] = s * inv[j];
        }
    }
    // L y = b, then Lᵀ x = y (in place)
    let mut x = b;
    for i in 0..N {
        let mut s = x[i];
        for k in 0..i {
            s -= m[(i, k)] * x[k];
        }
        x[i] = s * inv[i];
    }
    for i in (0..N).rev() {
        let mut s = x[i];
        for k in i + 1..N {
            s -= m[(k, i)] * x[k];
        }
        x[i] = s * inv[i];
    }
    Some(x)
}

/// Whether `M − σI` has a Cholesky factor (lower triangle of `M` read; every pivot positive
/// and finite): the operations of [`cholesky_shifted`] in the same order, so the same
/// answer, with the factor kept row by row on the stack and not returned.
#[allow(clippy::needless_range_loop)] // the order of the operations is the point
fn cholesky_shifted_exists<const N: usize>(m: &Matrix<N>, sigma: f64) -> bool {
    let mut l = [[0.0f64; N]; N];
    for j in 0..N {
        let mut d = m[(j, j)] - sigma;
        for k in 0..j {
            d -= l[j][k] * l[j][k];
        }
        if !(d > 0.0 && d.is_finite()) {
            return false;
        }
        let d = d.sqrt();
        for i in j + 1..N {
            let mut s = m[(i, j)];
            for k in 0..j {
                s -= l[i][k] * l[j][k];
            }
            l[i][j] = s / d;
        }
    }
    true
}

/// The Cholesky factor of `m` exactly as nalgebra's `Cholesky::new` computes it (0.34: for
/// each column `j`, `col_j[j..] += (−l_jk) col_k[j..]` for `k < j`, then the square root of
/// the pivot and a division of the column below it), so the same bits, without its
/// generic views; the upper triangle keeps `m`'s entries, as nalgebra leaves it (pack it
/// with `Cholesky::pack_dirty`). `None` when a pivot is not positive (or NaN), as
/// nalgebra.
#[inline]
pub(crate) fn cholesky_factor<const N: usize>(m: &Matrix<N>) -> Option<Matrix<N>> {
    let mut l = *m;
    for j in 0..N {
        for k in 0..j {
            let factor = -l[(j, k)];
            for i in j..N {
                l[(i, j)] += factor * l[(i, k)];
            }
        }
        let d = l[(j, j)];
        if !(d > 0.0) {
            return None;
        }
        let d = d.sqrt();
        l[(j, j)] = d;
        for i in j + 1..N {
            l[(i, j)] /= d;
        }
    }
    Some(l)
}

/// `M⁻¹ b` for the Cholesky factor `l` of `M` (lower triangle read) exactly as nalgebra's
/// `Cholesky::solve` computes it (0.34): forward substitution by columns (`x_i = b_i / l_ii`,
/// then `b_r −= x_i l_ri` below), back substitution by dot products accumulated from `0`
/// (eight partial sums per eight entries, as nalgebra's `dot`, the rest in order), so the
/// same bits without the generic views.
#[inline]
pub(crate) fn cholesky_solve_factor<const N: usize>(l: &Matrix<N>, b: &Vector<N>) -> Vector<N> {
    let mut x = *b;
    for i in 0..N {
        let c = x[i] / l[(i, i)];
        x[i] = c;
        let a = -c;
        for r in i + 1..N {
            x[r] += a * l[(r, i)];
        }
    }
    for i in (0..N).rev() {
        let mut p = i + 1;
        // nalgebra starts from `0` and adds its eight partial sums (`0` for fewer than
        // eight entries) before the rest
        let mut res = 0.0f64;
        if N - p >= 8 {
            let mut acc = [0.0f64; 8];
            while N - p >= 8 {
                for (t, a) in acc.iter_mut().enumerate() {
                    *a += l[(p + t, i)] * x[p + t];
                }
                p += 8;
            }
            res += acc[0] + acc[4];
            res += acc[1] + acc[5];
            res += acc[2] + acc[6];
            res += acc[3] + acc[7];
        }
        for k in p..N {
            res += l[(k, i)] * x[k];
        }
        x[i] = (x[i] - res) / l[(i, i)];
    }
    x
}

/// Lower Cholesky factor of `M − σI` (lower triangle of `M` read), `None` unless every
/// pivot is positive and finite.
fn cholesky_shifted<const N: usize>(m: &Matrix<N>, sigma: f64) -> Option<Matrix<N>> {
    let mut l = Matrix::<N>::zeros();
    for j in 0..N {
        let mut d = m[(j, j)] - sigma;
        for k in 0..j {
            d -= l[(j, k)] * l[(j, k)];
        }
        if !(d > 0.0 && d.is_finite()) {
            return None;
        }
        let d = d.sqrt();
        l[(j, j)] = d;
        for i in j + 1..N {
            let mut s = m[(i, j)];
            for k in 0..j {
                s -= l[(i, k)] * l[(j, k)];
            }
            l[(i, j)] = s / d;
        }
    }
    Some(l)
}

/// Smallest eigenvalue of a symmetric positive definite matrix: closed form for `N ≤ 2`;
/// otherwise [`min_eigenvalue_lower_bound`] (a certified lower bound within
/// [`MIN_EIG_RTOL`]), or Jacobi rotations when `M` has no Cholesky factor.
pub fn min_eigenvalue_spd<const N: usize>(m: &Matrix<N>) -> f64 {
    match N {
        0 => f64::INFINITY,
        1 => m[(0, 0)],
        2 => {
            let (a, b, c) = (m[(0, 0)], 0.5 * (m[(0, 1)] + m[(1, 0)]), m[(1, 1)]);
            let mean = 0.5 * (a + c);
            let half = 0.5 * (a - c);
            let r = (half * half + b * b).sqrt();
            // λ_min = mean − r, written as det / λ_max to avoid cancellation.
            let lmax = mean + r;
            if lmax > 0.0 {
                (a * c - b * b) / lmax
            } else {
                mean - r
            }
        }
        _ => match cholesky_shifted(m, 0.0) {
            Some(l) => min_eigenvalue_lower_bound(m, &l),
            None => jacobi_eigenvalues(m).min(),
        },
    }
}

/// Eigenvalues of a symmetric matrix by cyclic Jacobi rotations (allocation-free; meant
/// for the small matrices of robot models).
pub fn jacobi_eigenvalues<const N: usize>(m: &Matrix<N>) -> Vector<N> {
    let mut a = (m + m.transpose()) * 0.5;
    let scale = a.norm_squared();
    for _sweep in 0..64 {
        let mut off = 0.0;
        for p in 0..N {
            for q in p + 1..N {
                off += a[(p, q)] * a[(p, q)];
            }
        }
        if off <= 1e-32 * scale || off == 0.0 {
            break;
        }
        for p in 0..N {
            for q in p + 1..N {
                let apq = a[(p, q)];
                if apq == 0.0 {
                    continue;
                }
                let theta = (a[(q, q)] - a[(p, p)]) / (2.0 * apq);
                let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
                let t = if theta == 0.0 { 1.0 } else { t };
                let c = 1.0 / (t * t + 1.0).sqrt();
                let s = t * c;
                for k in 0..N {
                    let (akp, akq) = (a[(k, p)], a[(k, q)]);
                    a[(k, p)] = c * akp - s * akq;
                    a[(k, q)] = s * akp + c * akq;
                }
                for k in 0..N {
                    let (apk, aqk) = (a[(p, k)], a[(q, k)]);
                    a[(p, k)] = c * apk - s * aqk;
                    a[(q, k)] = s * apk + c * aqk;
                }
            }
        }
    }
    Vector::from_fn(|i, _| a[(i, i)])
}

#[cfg(test)]
mod tests {
    use super::{
        cholesky_certificate_margin, jacobi_eigenvalues, min_eigenvalue_certified,
        min_eigenvalue_lower_bound, min_eigenvalue_spd, MinEigenWarmStart, MIN_EIG_RTOL,
    };
    use crate::dynamics::{Matrix, Vector};

    /// `cholesky_factor` and `cholesky_solve_factor` give nalgebra's bits (sizes on both
    /// sides of its eight-way dot product), and refuse what nalgebra refuses.
    #[test]
    fn cholesky_is_nalgebras_bit_for_bit() {
        fn check<const N: usize>(seed: &mut u64) {
            let mut rnd = || {
                *seed ^= *seed << 13;
                *seed ^= *seed >> 7;
                *seed ^= *seed << 17;
                (*seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
            };
            for case in 0..200 {
                let a = Matrix::<N>::from_fn(|_, _| rnd());
                let mut m = a * a.transpose();
                if case % 4 == 0 {
                    // indefinite: both refuse
                    m[(N - 1, N - 1)] = -1.0;
                    assert!(super::cholesky_factor(&m).is_none());
                    assert!(m.cholesky().is_none());
                    continue;
                }
                for i in 0..N {
                    m[(i, i)] += 1e-3 * (1.0 + case as f64);
                }
                let b = Vector::<N>::from_fn(|_, _| rnd() * 10.0);
                let c = m.cholesky().expect("SPD");
                let l = super::cholesky_factor(&m).expect("SPD");
                let same =
                    |x: &[f64], y: &[f64]| x.iter().zip(y).all(|(p, q)| p.to_bits() == q.to_bits());
                assert!(
                    same(l.as_slice(), c.l_dirty().as_slice()),
                    "factor, N = {N}"
                );
                let x = super::cholesky_solve_factor(&l, &b);
                assert!(same(x.as_slice(), c.solve(&b).as_slice()), "solve, N = {N}");
            }
        }
        let mut seed = 0x9E37_79B9_7F4A_7C15u64;
        check::<1>(&mut seed);
        check::<2>(&mut seed);
        check::<3>(&mut seed);
        check::<7>(&mut seed);
        check::<8>(&mut seed);
        check::<9>(&mut seed);
        check::<12>(&mut seed);
        check::<17>(&mut seed);
    }

    /// The Newton bound is below the smallest eigenvalue (to rounding) and within its
    /// tolerance of it, on random SPD matrices with spread, clustered and double smallest
    /// eigenvalues (`Q diag(λ) Qᵀ` with a random orthogonal `Q`).
    #[test]
    fn min_eigenvalue_lower_bound_is_certified_and_tight() {
        let mut seed = 3u64;
        let mut rnd = move || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        for case in 0..300 {
            let a = Matrix::<7>::from_fn(|_, _| rnd() - 0.5);
            let q = a.qr().q();
            let mut lam: Vec<f64> = (0..7).map(|_| 10f64.powf(-3.0 + 3.5 * rnd())).collect();
            lam.sort_by(|a, b| a.total_cmp(b));
            match case % 3 {
                1 => lam[1] = lam[0] * (1.0 + 1e-3), // cluster
                2 => lam[1] = lam[0],                // double
                _ => {}
            }
            let m =
                q * Matrix::from_diagonal(&Vector::<7>::from_column_slice(&lam)) * q.transpose();
            let m = (m + m.transpose()) * 0.5;
            let exact = m.symmetric_eigenvalues().min();
            let l = m.cholesky().unwrap().l();
            let x = min_eigenvalue_lower_bound(&m, &l);
            let tol = 1e-14 * m.norm();
            assert!(x <= exact + tol, "case {case}: {x} > {exact}");
            assert!(
                x >= exact * (1.0 - 2.0 * MIN_EIG_RTOL) - tol,
                "case {case}: {x} ≪ {exact}"
            );
            assert!((min_eigenvalue_spd(&m) - x).abs() <= tol);
        }
    }

    /// `Q diag(λ) Qᵀ` with a random orthogonal `Q`, the `λ` spread over 3.5 decades and,
    /// by `case % 4`, a cluster, a double smallest eigenvalue, or a 5× gap (the Panda's).
    fn random_spd(rnd: &mut impl FnMut() -> f64, case: usize) -> Matrix<7> {
        let a = Matrix::<7>::from_fn(|_, _| rnd() - 0.5);
        let q = a.qr().q();
        let mut lam: Vec<f64> = (0..7).map(|_| 10f64.powf(-3.0 + 3.5 * rnd())).collect();
        lam.sort_by(|a, b| a.total_cmp(b));
        match case % 4 {
            1 => lam[1] = lam[0] * (1.0 + 1e-3),
            2 => lam[1] = lam[0],
            3 => {
                let floor = 5.0 * lam[0];
                for l in lam.iter_mut().skip(1) {
                    *l = l.max(floor);
                }
            }
            _ => {}
        }
        let m = q * Matrix::from_diagonal(&Vector::<7>::from_column_slice(&lam)) * q.transpose();
        (m + m.transpose()) * 0.5
    }

    /// The inverse-iteration bound against the Jacobi reference (and nalgebra's QR
    /// eigenvalues): never above `λ_min` beyond the reference's own rounding, never below
    /// `λ_min (1 − MIN_EIG_RTOL) − 2δ`; from a cold start, from the exact eigenvector, from
    /// the previous matrix's vector along a slowly changing family `M(t)` (a control
    /// loop's warm start), and from a vector orthogonal to the eigenvector (the iteration
    /// then first meets `λ_2`: the certificate must refuse it).
    #[test]
    fn certified_min_eigenvalue_against_jacobi() {
        let mut seed = 11u64;
        let mut rnd = move || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        let check = |m: &Matrix<7>, x: f64, what: &str| {
            let jac = jacobi_eigenvalues(m).min();
            let qr = m.symmetric_eigenvalues().min();
            // the references' own rounding: backward stable, ≤ a few ε‖M‖
            let reference_err = 64.0 * f64::EPSILON * m.norm();
            let delta = cholesky_certificate_margin(m);
            assert!((jac - qr).abs() <= reference_err, "{what}: {jac} vs {qr}");
            assert!(
                x <= jac + reference_err,
                "{what}: bound {x} above λ_min {jac}"
            );
            let low = jac * (1.0 - MIN_EIG_RTOL) - 2.0 * delta - reference_err;
            assert!(x >= low, "{what}: bound {x} far below λ_min {jac}");
        };
        for case in 0..400 {
            let m = random_spd(&mut rnd, case);
            let l = m.cholesky().unwrap().l();
            let mut cold = MinEigenWarmStart::default();
            check(&m, min_eigenvalue_certified(&m, &l, &mut cold), "cold");
            let mut again = cold;
            check(
                &m,
                min_eigenvalue_certified(&m, &l, &mut again),
                "warm, same matrix",
            );
            // orthogonal to the computed eigenvector
            let v = *cold.vector();
            let mut w = Vector::<7>::from_fn(|i, _| (i as f64 + 0.5).sin());
            w -= v * v.dot(&w);
            let mut orth = MinEigenWarmStart {
                v: w,
                ..Default::default()
            };
            check(
                &m,
                min_eigenvalue_certified(&m, &l, &mut orth),
                "orthogonal",
            );
            // a slowly changing family: M(t) = M + t S, 200 steps
            let s = Matrix::<7>::from_fn(|_, _| rnd() - 0.5);
            let s = (s + s.transpose()) * (0.5e-3 * m.symmetric_eigenvalues().min());
            let mut warm = MinEigenWarmStart::default();
            for k in 0..200 {
                let mk = m + s * (k as f64 / 200.0);
                let Some(c) = mk.cholesky() else { break };
                let x = min_eigenvalue_certified(&mk, &c.l(), &mut warm);
                check(&mk, x, "family");
                if case % 4 == 3 && k > 0 {
                    // a 5× gap and a vector from the previous step: a few steps suffice
                    assert!(warm.last_steps() <= 6, "{} steps", warm.last_steps());
                }
            }
        }
    }
}
