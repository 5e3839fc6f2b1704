//! The numeric reference: the generic algorithms of [`crate::derive`] evaluated in `f64`
//! (and in [`Dual`] numbers for the exact `∂M/∂q` behind the Coriolis matrix). Tests and
//! benchmarks compare generated code against it.

use super::{
    christoffel, coriolis_matrix_recursive, crba, frame_poses, kinetic_energy, potential_energy,
    rnea, Mat,
};
use crate::model::Model;
use crate::scalar::Dual;

/// A model with parameter values, evaluated numerically.
#[derive(Debug, Clone)]
pub struct Numeric<'a> {
    model: &'a Model,
    params: Vec<f64>,
}

impl<'a> Numeric<'a> {
    /// The model with its default parameters.
    pub fn new(model: &'a Model) -> Self {
        Numeric {
            params: model.default_parameters(),
            model,
        }
    }

    /// The model with the given parameter values (in [`Model::parameters`] order).
    ///
    /// # Panics
    /// If `params` does not have one value per model parameter.
    pub fn with_parameters(model: &'a Model, params: Vec<f64>) -> Self {
        assert_eq!(
            params.len(),
            model.parameters.len(),
            "one value per model parameter"
        );
        Numeric { model, params }
    }

    /// The model.
    pub fn model(&self) -> &Model {
        self.model
    }

    /// Parameter values.
    pub fn parameters(&self) -> &[f64] {
        &self.params
    }

    /// Mass matrix `M(q)`.
    pub fn mass_matrix(&self, q: &[f64]) -> Mat<f64> {
        crba(self.model, &self.params, q)
    }

    /// `∂M/∂q_k` for every `k`, exact (forward-mode automatic differentiation).
    pub fn mass_matrix_derivatives(&self, q: &[f64]) -> Vec<Mat<f64>> {
        let params: Vec<Dual> = self.params.iter().map(|&p| Dual::new(p, 0.0)).collect();
        (0..q.len())
            .map(|k| {
                let qk: Vec<Dual> = q
                    .iter()
                    .enumerate()
                    .map(|(i, &x)| Dual::new(x, if i == k { 1.0 } else { 0.0 }))
                    .collect();
                let m = crba(self.model, &params, &qk);
                let n = m.n();
                let mut d = Mat::zeros(n);
                for i in 0..n {
                    for j in 0..n {
                        d.set(i, j, m.get(i, j).d);
                    }
                }
                d
            })
            .collect()
    }

    /// Christoffel-consistent Coriolis matrix `C(q, q̇)`, from the exact `∂M/∂q`.
    pub fn coriolis_matrix(&self, q: &[f64], qd: &[f64]) -> Mat<f64> {
        christoffel(&self.mass_matrix_derivatives(q), qd)
    }

    /// The same matrix by the O(n²) recursion of [`coriolis_matrix_recursive`] (which
    /// generated code uses for large trees): a second, independent construction.
    pub fn coriolis_matrix_recursive(&self, q: &[f64], qd: &[f64]) -> Mat<f64> {
        coriolis_matrix_recursive(self.model, &self.params, q, qd)
    }

    /// `C(q, q̇) q̇` (RNEA without gravity at q̈ = 0).
    pub fn coriolis_times_qd(&self, q: &[f64], qd: &[f64]) -> Vec<f64> {
        rnea(self.model, &self.params, q, Some(qd), None, [0.0; 3])
    }

    /// Generalized gravity `G(q)`.
    pub fn gravity(&self, q: &[f64]) -> Vec<f64> {
        rnea(self.model, &self.params, q, None, None, self.model.gravity)
    }

    /// Inverse dynamics `τ = M q̈ + C q̇ + G` (RNEA).
    pub fn inverse_dynamics(&self, q: &[f64], qd: &[f64], qdd: &[f64]) -> Vec<f64> {
        rnea(
            self.model,
            &self.params,
            q,
            Some(qd),
            Some(qdd),
            self.model.gravity,
        )
    }

    /// Kinetic energy from body velocities.
    pub fn kinetic_energy(&self, q: &[f64], qd: &[f64]) -> f64 {
        kinetic_energy(self.model, &self.params, q, qd)
    }

    /// Potential energy.
    pub fn potential_energy(&self, q: &[f64]) -> f64 {
        potential_energy(self.model, &self.params, q)
    }

    /// Poses of all named frames: `(rotation rows, origin)`.
    pub fn frame_poses(&self, q: &[f64]) -> Vec<([[f64; 3]; 3], [f64; 3])> {
        frame_poses(self.model, q)
            .into_iter()
            .map(|(r, p)| (r.0, p.0))
            .collect()
    }

    /// Forward dynamics `q̈ = M⁻¹ (τ − C q̇ − G)` by a Cholesky factorization; `None` when
    /// `M` is not positive definite.
    pub fn forward_dynamics(&self, q: &[f64], qd: &[f64], tau: &[f64]) -> Option<Vec<f64>> {
        let m = self.mass_matrix(q);
        let h = rnea(
            self.model,
            &self.params,
            q,
            Some(qd),
            None,
            self.model.gravity,
        );
        let rhs: Vec<f64> = tau.iter().zip(&h).map(|(t, h)| t - h).collect();
        cholesky_solve(&m, &rhs)
    }
}

/// Solve `A x = b` for a symmetric positive definite `A`; `None` if it is not.
pub fn cholesky_solve(a: &Mat<f64>, b: &[f64]) -> Option<Vec<f64>> {
    Some(Cholesky::new(a)?.solve(b))
}

/// The Cholesky factor `L` of a symmetric positive definite `A = L Lᵀ`, for solves with
/// several right-hand sides (one O(n³) factorization, O(n²) per solve).
pub struct Cholesky {
    n: usize,
    /// `L`, row-major; the strict upper triangle is zero.
    l: Vec<f64>,
}

impl Cholesky {
    /// The factor of `a` (its lower triangle is read); `None` if `a` is not positive
    /// definite (a pivot not above zero, or not finite).
    pub fn new(a: &Mat<f64>) -> Option<Self> {
        let n = a.n();
        let mut l = vec![0.0; n * n];
        for j in 0..n {
            let lj = &l[j * n..j * n + j];
            let d = *a.get(j, j) - dot(lj, lj);
            // `!(d > 0)` on purpose: it also rejects NaN
            #[allow(clippy::neg_cmp_op_on_partial_ord)]
            if !(d > 0.0) || !d.is_finite() {
                return None;
            }
            let d = d.sqrt();
            l[j * n + j] = d;
            for i in j + 1..n {
                let s = *a.get(i, j) - dot(&l[i * n..i * n + j], &l[j * n..j * n + j]);
                l[i * n + j] = s / d;
            }
        }
        Some(Cholesky { n, l })
    }

    /// The dimension `n` of `A`.
    pub fn n(&self) -> usize {
        self.n
    }

    /// `x` with `A x = b`: `L y = b` by rows, then `Lᵀ x = y` by columns of `Lᵀ` (rows
    /// of `L`), both reading `L` contiguously.
    pub fn solve(&self, b: &[f64]) -> Vec<f64> {
        let (n, l) = (self.n, &self.l);
        let mut y = b.to_vec();
        for i in 0..n {
            y[i] = (y[i] - dot(&l[i * n..i * n + i], &y[..i])) / l[i * n + i];
        }
        for i in (0..n).rev() {
            y[i] /= l[i * n + i];
            let yi = y[i];
            for (yk, lik) in y[..i].iter_mut().zip(&l[i * n..i * n + i]) {
                *yk -= lik * yi;
            }
        }
        y
    }
}

/// `Σ a_k b_k` in four interleaved partial sums added in a fixed order (the same bits
/// on every platform; the compiler keeps them in vector registers, which one running
/// sum does not allow).
fn dot(a: &[f64], b: &[f64]) -> f64 {
    let mut acc = [0.0f64; 4];
    let (ca, cb) = (a.chunks_exact(4), b.chunks_exact(4));
    let (ra, rb) = (ca.remainder(), cb.remainder());
    for (x, y) in ca.zip(cb) {
        for k in 0..4 {
            acc[k] += x[k] * y[k];
        }
    }
    let mut s = (acc[0] + acc[1]) + (acc[2] + acc[3]);
    for (x, y) in ra.iter().zip(rb) {
        s += x * y;
    }
    s
}

/// The first pivot `j` at which the Cholesky factorization of the symmetric `n × n`
/// row-major matrix `m` fails — a pivot not above `rel_tol` times `|m_jj|`, or NaN — or
/// `None` when `m` is positive definite to that tolerance.
///
/// ```
/// use elgen::derive::numeric::first_failing_pivot;
/// assert_eq!(first_failing_pivot(&[2.0, 1.0, 1.0, 2.0], 2, 1e-12), None);
/// assert_eq!(first_failing_pivot(&[1.0, 2.0, 2.0, 1.0], 2, 1e-12), Some(1));
/// ```
pub fn first_failing_pivot(m: &[f64], n: usize, rel_tol: f64) -> Option<usize> {
    let mut l = vec![0.0; n * n];
    for j in 0..n {
        let mut d = m[j * n + j];
        for k in 0..j {
            d -= l[j * n + k] * l[j * n + k];
        }
        let scale = m[j * n + j].abs().max(f64::MIN_POSITIVE);
        if d.is_nan() || d <= rel_tol * scale {
            return Some(j);
        }
        let d = d.sqrt();
        l[j * n + j] = d;
        for i in j + 1..n {
            let mut e = m[i * n + j];
            for k in 0..j {
                e -= l[i * n + k] * l[j * n + k];
            }
            l[i * n + j] = e / d;
        }
    }
    None
}
