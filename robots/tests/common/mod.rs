//! What the robots' test binaries share (each includes it with `mod common;`).

#![allow(dead_code)]

use std::sync::Mutex;

use elgen_runtime::isa::{self, Mode};
use elgen_runtime::Vector;

/// A small deterministic generator (splitmix64).
pub struct Rng(pub u64);

impl Rng {
    /// Uniform in `[lo, hi)`.
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        lo + (hi - lo) * (((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64)
    }

    /// A vector with entries uniform in `[−r, r)`.
    pub fn vector<const N: usize>(&mut self, r: f64) -> Vector<N> {
        Vector::<N>::from_fn(|_, _| self.uniform(-r, r))
    }
}

/// Serializes the tests that switch the process-wide arithmetic mode.
pub static MODE_LOCK: Mutex<()> = Mutex::new(());

/// Runs `f` in each mode this CPU offers (portable always; fused where AVX2 + FMA are
/// there), returning the modes that ran.
pub fn in_each_mode(mut f: impl FnMut(Mode)) -> Vec<Mode> {
    let _guard = MODE_LOCK.lock().unwrap_or_else(|e| e.into_inner());
    let mut ran = Vec::new();
    for want in [Mode::Portable, Mode::Fused] {
        let got = isa::set_mode(want);
        if got == want {
            f(got);
            ran.push(got);
        }
    }
    ran
}
