//! [`DynamicsBatch`]: the batched methods, their per-state defaults and the slice methods.

use super::{LANES, LANES_F32};
use crate::{Dynamics, DynamicsError, Matrix, Vector};

/// A model's dynamics at [`LANES`] states per call. The provided methods call the
/// single-state methods of [`Dynamics`] in turn; generated straight-line models override
/// them with SIMD code ([`Self::SIMD`]). The `*_many` methods run slices of any length
/// through the batched ones.
pub trait DynamicsBatch<const N: usize>: Dynamics<N> {
    /// Whether the batched methods compute the lanes together in SIMD registers (generated
    /// straight-line code) rather than one state after another.
    const SIMD: bool = false;

    /// Whether the `*_batch_f32` methods compute eight states together in `f32` SIMD
    /// registers (generated straight-line code with `batch_f32`) rather than calling the
    /// `f64` single-state methods in turn.
    const SIMD_F32: bool = false;

    /// `M(q)` at four configurations.
    fn mass_matrix_batch(&self, q: &[Vector<N>; LANES]) -> [Matrix<N>; LANES] {
        core::array::from_fn(|k| self.mass_matrix(&q[k]))
    }

    /// `τ = M q̈ + C q̇ + G` at four states.
    fn inverse_dynamics_batch(
        &self,
        q: &[Vector<N>; LANES],
        qd: &[Vector<N>; LANES],
        qdd: &[Vector<N>; LANES],
    ) -> [Vector<N>; LANES] {
        core::array::from_fn(|k| self.inverse_dynamics(&q[k], &qd[k], &qdd[k]))
    }

    /// `C(q, q̇) q̇ + G(q)` at four states.
    fn nonlinear_effects_batch(
        &self,
        q: &[Vector<N>; LANES],
        qd: &[Vector<N>; LANES],
    ) -> [Vector<N>; LANES] {
        core::array::from_fn(|k| self.nonlinear_effects(&q[k], &qd[k]))
    }

    /// `q̈ = M⁻¹ (τ − C q̇ − G)` at four states, each lane its own result (a state whose
    /// mass matrix is not positive definite fails alone).
    fn forward_dynamics_batch(
        &self,
        q: &[Vector<N>; LANES],
        qd: &[Vector<N>; LANES],
        tau: &[Vector<N>; LANES],
    ) -> [Result<Vector<N>, DynamicsError>; LANES] {
        core::array::from_fn(|k| self.forward_dynamics(&q[k], &qd[k], &tau[k]))
    }

    /// `M(q)` at eight configurations in `f32` arithmetic ([`super::F32x8`]; generated
    /// straight-line models), otherwise the single-state method at each in turn.
    fn mass_matrix_batch_f32(&self, q: &[Vector<N>; LANES_F32]) -> [Matrix<N>; LANES_F32] {
        core::array::from_fn(|k| self.mass_matrix(&q[k]))
    }

    /// `τ` at eight states in `f32` arithmetic ([`Self::mass_matrix_batch_f32`]).
    fn inverse_dynamics_batch_f32(
        &self,
        q: &[Vector<N>; LANES_F32],
        qd: &[Vector<N>; LANES_F32],
        qdd: &[Vector<N>; LANES_F32],
    ) -> [Vector<N>; LANES_F32] {
        core::array::from_fn(|k| self.inverse_dynamics(&q[k], &qd[k], &qdd[k]))
    }

    /// `C(q, q̇) q̇ + G(q)` at eight states in `f32` arithmetic
    /// ([`Self::mass_matrix_batch_f32`]).
    fn nonlinear_effects_batch_f32(
        &self,
        q: &[Vector<N>; LANES_F32],
        qd: &[Vector<N>; LANES_F32],
    ) -> [Vector<N>; LANES_F32] {
        core::array::from_fn(|k| self.nonlinear_effects(&q[k], &qd[k]))
    }

    /// `q̈` at eight states in `f32` arithmetic ([`Self::mass_matrix_batch_f32`]), each
    /// lane its own result; the error of the solve grows with the condition number of `M`.
    fn forward_dynamics_batch_f32(
        &self,
        q: &[Vector<N>; LANES_F32],
        qd: &[Vector<N>; LANES_F32],
        tau: &[Vector<N>; LANES_F32],
    ) -> [Result<Vector<N>, DynamicsError>; LANES_F32] {
        core::array::from_fn(|k| self.forward_dynamics(&q[k], &qd[k], &tau[k]))
    }

    /// [`Self::mass_matrix_batch`] over a slice: `out[i] = M(q[i])`.
    ///
    /// # Panics
    /// If `out` and `q` differ in length.
    fn mass_matrix_many(&self, q: &[Vector<N>], out: &mut [Matrix<N>]) {
        for_lanes("mass_matrix_many", out, [q], |[q]| {
            self.mass_matrix_batch(q)
        });
    }

    /// [`Self::inverse_dynamics_batch`] over slices of equal length.
    ///
    /// # Panics
    /// If the slices differ in length.
    fn inverse_dynamics_many(
        &self,
        q: &[Vector<N>],
        qd: &[Vector<N>],
        qdd: &[Vector<N>],
        out: &mut [Vector<N>],
    ) {
        for_lanes("inverse_dynamics_many", out, [q, qd, qdd], |[q, qd, qdd]| {
            self.inverse_dynamics_batch(q, qd, qdd)
        });
    }

    /// [`Self::nonlinear_effects_batch`] over slices of equal length.
    ///
    /// # Panics
    /// If the slices differ in length.
    fn nonlinear_effects_many(&self, q: &[Vector<N>], qd: &[Vector<N>], out: &mut [Vector<N>]) {
        for_lanes("nonlinear_effects_many", out, [q, qd], |[q, qd]| {
            self.nonlinear_effects_batch(q, qd)
        });
    }

    /// [`Self::forward_dynamics_batch`] over slices of equal length.
    ///
    /// # Panics
    /// If the slices differ in length.
    fn forward_dynamics_many(
        &self,
        q: &[Vector<N>],
        qd: &[Vector<N>],
        tau: &[Vector<N>],
        out: &mut [Result<Vector<N>, DynamicsError>],
    ) {
        for_lanes("forward_dynamics_many", out, [q, qd, tau], |[q, qd, tau]| {
            self.forward_dynamics_batch(q, qd, tau)
        });
    }

    /// [`Self::mass_matrix_batch_f32`] over a slice: `out[i] = M(q[i])` in `f32`.
    ///
    /// # Panics
    /// If `out` and `q` differ in length.
    fn mass_matrix_many_f32(&self, q: &[Vector<N>], out: &mut [Matrix<N>]) {
        for_lanes("mass_matrix_many_f32", out, [q], |[q]| {
            self.mass_matrix_batch_f32(q)
        });
    }

    /// [`Self::inverse_dynamics_batch_f32`] over slices of equal length.
    ///
    /// # Panics
    /// If the slices differ in length.
    fn inverse_dynamics_many_f32(
        &self,
        q: &[Vector<N>],
        qd: &[Vector<N>],
        qdd: &[Vector<N>],
        out: &mut [Vector<N>],
    ) {
        for_lanes(
            "inverse_dynamics_many_f32",
            out,
            [q, qd, qdd],
            |[q, qd, qdd]| self.inverse_dynamics_batch_f32(q, qd, qdd),
        );
    }

    /// [`Self::nonlinear_effects_batch_f32`] over slices of equal length.
    ///
    /// # Panics
    /// If the slices differ in length.
    fn nonlinear_effects_many_f32(&self, q: &[Vector<N>], qd: &[Vector<N>], out: &mut [Vector<N>]) {
        for_lanes("nonlinear_effects_many_f32", out, [q, qd], |[q, qd]| {
            self.nonlinear_effects_batch_f32(q, qd)
        });
    }

    /// [`Self::forward_dynamics_batch_f32`] over slices of equal length.
    ///
    /// # Panics
    /// If the slices differ in length.
    fn forward_dynamics_many_f32(
        &self,
        q: &[Vector<N>],
        qd: &[Vector<N>],
        tau: &[Vector<N>],
        out: &mut [Result<Vector<N>, DynamicsError>],
    ) {
        for_lanes(
            "forward_dynamics_many_f32",
            out,
            [q, qd, tau],
            |[q, qd, tau]| self.forward_dynamics_batch_f32(q, qd, tau),
        );
    }
}

/// Fill `out` `L` entries at a time with `f` of the slices `args` gathered into groups of
/// `L` states; a last partial group repeats its last state in the unused lanes.
///
/// # Panics
/// If a slice of `args` and `out` differ in length (`what` names the method).
fn for_lanes<const L: usize, const K: usize, const N: usize, T>(
    what: &str,
    out: &mut [T],
    args: [&[Vector<N>]; K],
    f: impl Fn([&[Vector<N>; L]; K]) -> [T; L],
) {
    let n = out.len();
    assert!(
        args.iter().all(|a| a.len() == n),
        "{what}: slices differ in length"
    );
    let mut start = 0;
    while start < n {
        let lanes: [[Vector<N>; K]; L] =
            core::array::from_fn(|k| args.map(|a| a[(start + k).min(n - 1)]));
        let inputs: [[Vector<N>; L]; K] = core::array::from_fn(|a| lanes.map(|l| l[a]));
        let refs: [&[Vector<N>; L]; K] = core::array::from_fn(|a| &inputs[a]);
        for (k, r) in f(refs).into_iter().enumerate() {
            if start + k < n {
                out[start + k] = r;
            }
        }
        start += L;
    }
}
