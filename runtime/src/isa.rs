//! Run-time choice of the instruction set for generated code.
//!
//! A crate built with the default target features (`cargo build --release`, no
//! `RUSTFLAGS`) targets the x86-64 baseline: SSE2, no fused multiply-add, two-operand
//! instructions. Generated functions are long straight-line arithmetic, and on a CPU with
//! AVX2 and FMA they run about twice as fast compiled for it (docs/performance.md). So a
//! generated function that opts in is a [`Kernel`], generic over its [`Arith`], and
//! [`dispatch`] runs it
//!
//! - as [`Fused`] (every `a·b + c` the generator marks one fused multiply-add, the code
//!   compiled for AVX2 and FMA) when the CPU has both — detected once, at the first call;
//! - as [`Portable`] otherwise, on other architectures, when the build already targets
//!   AVX2 and FMA (then the portable code is that code), or when [`set_mode`] or the
//!   environment variable `ELGEN_ISA=portable` (read at the first call) asks for it.
//!
//! **Rounding.** A fused multiply-add rounds once where the product and the sum round
//! twice; every other operation is the same IEEE operation in both variants, in the same
//! order. The two variants of a function therefore differ by rounding only: per
//! operation at most one unit in the last place of the product, so the results agree to
//! the floating-point error of the expression itself, the bound the tests use
//! (`robots/tests/dispatch.rs`: relative `1e-12` of each output's scale). Results are
//! reproducible on one machine; `ELGEN_ISA=portable` gives the same bits on every x86-64
//! machine.
//!
//! **Sines and cosines.** Every angle of a generated function goes through one
//! polynomial ([`crate::math::sin_cos4_with`]); where the code may run AVX2 and FMA (a
//! build that targets them, and the [`Fused`] variant once [`mode`] found them) it runs
//! in AVX2 registers, written with the vector instructions, which LLVM does not find in
//! the plain lanes of a default build (the UR5's `G` 24.5 ns portable, 17.0 dispatched,
//! docs/performance.md). Same operations in the same order: the same bits.
//!
//! **Safety.** The runtime's `unsafe` blocks are all here, and each calls a function
//! compiled for AVX2 and FMA, which is sound only on a CPU that has them: [`dispatch`]'s
//! call of a kernel's fused variant, after `is_x86_feature_detected!` found both, and
//! the AVX2 sines and cosines (`sin_cos_avx2`), in a build that targets both or after
//! the same detection. Generated code stays `#![forbid(unsafe_code)]`.

#![allow(unsafe_code)]

use std::sync::atomic::{AtomicU8, Ordering};

/// The arithmetic a kernel is instantiated with.
pub trait Arith {
    /// Whether [`Arith::fma`] rounds once (a fused multiply-add) whatever the build's
    /// target features.
    const FUSED: bool;
    /// `a·b + c` as the generator emits it for a product used once by a sum.
    fn fma(a: f64, b: f64, c: f64) -> f64;
}

/// The build's own arithmetic: `a·b + c` (two roundings) unless the build targets FMA
/// ([`crate::math::fma`]).
#[derive(Debug, Clone, Copy)]
pub struct Portable;

impl Arith for Portable {
    const FUSED: bool = false;
    #[inline(always)]
    fn fma(a: f64, b: f64, c: f64) -> f64 {
        crate::math::fma(a, b, c)
    }
}

/// A fused multiply-add (one rounding), for code compiled for FMA.
#[derive(Debug, Clone, Copy)]
pub struct Fused;

impl Arith for Fused {
    const FUSED: bool = true;
    #[inline(always)]
    fn fma(a: f64, b: f64, c: f64) -> f64 {
        a.mul_add(b, c)
    }
}

/// A generated function with its arguments: `run` computes its result with the
/// arithmetic `A`. Implementations mark `run` `#[inline(always)]`, so that its body is
/// compiled inside [`dispatch`]'s AVX2 + FMA function.
pub trait Kernel {
    /// The result.
    type Output;
    /// Compute the result with the arithmetic `A`.
    fn run<A: Arith>(self) -> Self::Output;
}

/// Which variant [`dispatch`] runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    /// [`Portable`]: the build's target features.
    Portable,
    /// [`Fused`], compiled for AVX2 and FMA (x86-64 CPUs that have both).
    Fused,
}

/// [`UNDECIDED`], [`PORTABLE`] or [`FUSED`].
static MODE: AtomicU8 = AtomicU8::new(UNDECIDED);
const UNDECIDED: u8 = 0;
const PORTABLE: u8 = 1;
const FUSED: u8 = 2;

/// Whether this build runs the fused variant at all: x86-64, and the build does not
/// already target AVX2 and FMA (then the portable code is compiled for them).
const FUSED_VARIANT: bool = cfg!(all(
    target_arch = "x86_64",
    not(all(target_feature = "avx2", target_feature = "fma"))
));

fn detect() -> Mode {
    let portable_asked = std::env::var_os("ELGEN_ISA").is_some_and(|v| v == "portable");
    if FUSED_VARIANT && !portable_asked && cpu_has_avx2_fma() {
        Mode::Fused
    } else {
        Mode::Portable
    }
}

#[cfg(target_arch = "x86_64")]
fn cpu_has_avx2_fma() -> bool {
    std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma")
}

#[cfg(not(target_arch = "x86_64"))]
fn cpu_has_avx2_fma() -> bool {
    false
}

/// The variant [`dispatch`] runs (decided at the first call: the CPU, `ELGEN_ISA`).
/// Inlined into every dispatched call: one load and a compare once decided.
#[inline]
pub fn mode() -> Mode {
    match MODE.load(Ordering::Relaxed) {
        PORTABLE => Mode::Portable,
        FUSED => Mode::Fused,
        _ => decide(),
    }
}

/// The first call's [`detect`], stored.
#[cold]
#[inline(never)]
fn decide() -> Mode {
    let m = detect();
    store(m);
    m
}

fn store(m: Mode) {
    MODE.store(
        if m == Mode::Fused { FUSED } else { PORTABLE },
        Ordering::Relaxed,
    );
}

/// Make [`dispatch`] run `mode` from now on, in every thread (for tests and benchmarks
/// that compare the variants). [`Mode::Fused`] is taken only where the CPU and the build
/// allow it; returns the mode in effect.
pub fn set_mode(mode: Mode) -> Mode {
    let m = if mode == Mode::Fused && FUSED_VARIANT && cpu_has_avx2_fma() {
        Mode::Fused
    } else {
        Mode::Portable
    };
    store(m);
    m
}

/// Run `kernel` with the variant of [`mode`].
#[inline(always)]
pub fn dispatch<K: Kernel>(kernel: K) -> K::Output {
    #[cfg(target_arch = "x86_64")]
    if FUSED_VARIANT && mode() == Mode::Fused {
        // SAFETY: `mode()` is `Fused` only when `is_x86_feature_detected!` found AVX2
        // and FMA on this CPU (`detect`, `set_mode`).
        return unsafe { fused(kernel) };
    }
    kernel.run::<Portable>()
}

/// Sines and cosines of the lanes of `x` by the AVX2 + FMA polynomial
/// (`math::avx2::sin_cos4_n`) where the code calling may run it: in a build that targets
/// AVX2 and FMA, and for the arithmetic [`Fused`] once [`mode`] is [`Mode::Fused`] (inside
/// [`dispatch`]'s AVX2 + FMA function, where it is inlined); `None` otherwise, and the
/// caller computes the plain lanes.
#[inline(always)]
pub(crate) fn sin_cos_avx2<A: Arith, const K: usize>(
    x: [[f64; 4]; K],
) -> Option<crate::math::SinCos4<K>> {
    #[cfg(target_arch = "x86_64")]
    {
        if cfg!(all(target_feature = "avx2", target_feature = "fma")) {
            // SAFETY: the build targets AVX2 and FMA: every CPU it runs on has both.
            return Some(unsafe { crate::math::avx2::sin_cos4_n(x) });
        }
        if A::FUSED && MODE.load(Ordering::Relaxed) == FUSED {
            // SAFETY: `MODE` holds `FUSED` only after `is_x86_feature_detected!` found AVX2
            // and FMA on this CPU (`mode`, `set_mode`).
            return Some(unsafe { crate::math::avx2::sin_cos4_n(x) });
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = x;
    None
}

/// `kernel` compiled for AVX2 and FMA.
///
/// # Safety
/// The CPU must have AVX2 and FMA.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn fused<K: Kernel>(kernel: K) -> K::Output {
    kernel.run::<Fused>()
}

#[cfg(test)]
mod tests {
    use super::*;

    struct Dot<'a>(&'a [f64], &'a [f64]);

    impl Kernel for Dot<'_> {
        type Output = f64;
        #[inline(always)]
        fn run<A: Arith>(self) -> f64 {
            self.0
                .iter()
                .zip(self.1)
                .fold(0.0, |s, (a, b)| A::fma(*a, *b, s))
        }
    }

    #[test]
    fn both_variants_agree_to_rounding() {
        let a: Vec<f64> = (0..64).map(|i| (i as f64 * 0.37).sin()).collect();
        let b: Vec<f64> = (0..64).map(|i| (i as f64 * 0.11).cos()).collect();
        let portable = Dot(&a, &b).run::<Portable>();
        let dispatched = dispatch(Dot(&a, &b));
        let scale: f64 = a.iter().zip(&b).map(|(x, y)| (x * y).abs()).sum();
        assert!((portable - dispatched).abs() <= 64.0 * f64::EPSILON * scale);
        // the mode is one of the two and stays decided
        assert_eq!(mode(), mode());
    }
}
