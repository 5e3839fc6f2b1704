//! The scalar abstraction that lets one implementation of each rigid-body algorithm
//! produce numbers (`f64`, the numeric reference), derivatives ([`Dual`], forward-mode
//! automatic differentiation) or expression graphs ([`crate::sym::Sym`], for code
//! generation).

use std::fmt::Debug;
use std::ops::{Add, Div, Mul, Neg, Sub};

/// A field-like scalar the algorithms in [`crate::derive`] are generic over.
///
/// Implementations must behave like real arithmetic; `is_zero` / `is_one` may return
/// `false` when unsure (they only enable skipping work, never change results).
pub trait Scalar:
    Clone
    + Debug
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
{
    /// The constant `c`.
    fn from_f64(c: f64) -> Self;
    /// Sine.
    fn sin(&self) -> Self;
    /// Cosine.
    fn cos(&self) -> Self;
    /// Square root.
    fn sqrt(&self) -> Self;
    /// True when the value is known to be exactly zero.
    fn is_zero(&self) -> bool;
    /// True when the value is known to be exactly one.
    fn is_one(&self) -> bool;

    /// The constant 0.
    fn zero() -> Self {
        Self::from_f64(0.0)
    }
    /// The constant 1.
    fn one() -> Self {
        Self::from_f64(1.0)
    }
}

impl Scalar for f64 {
    fn from_f64(c: f64) -> Self {
        c
    }
    fn sin(&self) -> Self {
        f64::sin(*self)
    }
    fn cos(&self) -> Self {
        f64::cos(*self)
    }
    fn sqrt(&self) -> Self {
        f64::sqrt(*self)
    }
    fn is_zero(&self) -> bool {
        *self == 0.0
    }
    fn is_one(&self) -> bool {
        *self == 1.0
    }
}

/// A dual number `v + d ε` with `ε² = 0`: evaluating an algorithm on duals seeded with
/// `d = 1` on one input yields the exact directional derivative along that input.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Dual {
    /// Value.
    pub v: f64,
    /// Derivative.
    pub d: f64,
}

impl Dual {
    /// A dual with value `v` and derivative `d`.
    pub fn new(v: f64, d: f64) -> Self {
        Dual { v, d }
    }
}

impl Add for Dual {
    type Output = Dual;
    fn add(self, o: Dual) -> Dual {
        Dual::new(self.v + o.v, self.d + o.d)
    }
}
impl Sub for Dual {
    type Output = Dual;
    fn sub(self, o: Dual) -> Dual {
        Dual::new(self.v - o.v, self.d - o.d)
    }
}
impl Mul for Dual {
    type Output = Dual;
    fn mul(self, o: Dual) -> Dual {
        Dual::new(self.v * o.v, self.d * o.v + self.v * o.d)
    }
}
impl Div for Dual {
    type Output = Dual;
    fn div(self, o: Dual) -> Dual {
        Dual::new(self.v / o.v, (self.d * o.v - self.v * o.d) / (o.v * o.v))
    }
}
impl Neg for Dual {
    type Output = Dual;
    fn neg(self) -> Dual {
        Dual::new(-self.v, -self.d)
    }
}

impl Scalar for Dual {
    fn from_f64(c: f64) -> Self {
        Dual::new(c, 0.0)
    }
    fn sin(&self) -> Self {
        Dual::new(self.v.sin(), self.d * self.v.cos())
    }
    fn cos(&self) -> Self {
        Dual::new(self.v.cos(), -self.d * self.v.sin())
    }
    fn sqrt(&self) -> Self {
        let r = self.v.sqrt();
        Dual::new(r, self.d / (2.0 * r))
    }
    fn is_zero(&self) -> bool {
        self.v == 0.0 && self.d == 0.0
    }
    fn is_one(&self) -> bool {
        self.v == 1.0 && self.d == 0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dual_product_rule_and_trig() {
        let x = Dual::new(0.7, 1.0);
        let y = x * x.sin();
        // d/dx (x sin x) = sin x + x cos x
        assert!((y.d - (0.7f64.sin() + 0.7 * 0.7f64.cos())).abs() < 1e-15);
        let z = (x / x.cos()).sqrt();
        let h = 1e-6;
        let f = |t: f64| (t / t.cos()).sqrt();
        let fd = (f(0.7 + h) - f(0.7 - h)) / (2.0 * h);
        // central difference error O(h²) ≈ 1e-12 here
        assert!((z.d - fd).abs() < 1e-8);
    }
}
