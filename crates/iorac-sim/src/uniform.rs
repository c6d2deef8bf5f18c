//! docs/experiments.md#signal-generator: uniform U\[0, 1) draws for the multi-harmonic amplitudes: a seeded ChaCha8
//! stream (the default) and MATLAB's default start-up stream (MT19937, seed 5489).
//!
//! Both sources produce 53-bit doubles, so each draw is an exact multiple of 2⁻⁵³ in
//! \[0, 1). Both are fully specified here (no conversion hidden in a library), so the same
//! seed gives bit-identical draws on every platform.

use rand_chacha::rand_core::{RngCore, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A stream of uniform draws in \[0, 1).
pub trait UniformSource {
    /// The next draw, in \[0, 1).
    fn next_unit(&mut self) -> f64;
}

/// 2⁻⁵³ as f64.
const TWO_POW_MINUS_53: f64 = 1.0 / 9_007_199_254_740_992.0;

/// Seeded ChaCha8 stream: `ChaCha8Rng::seed_from_u64(seed)`, each draw is
/// `(next_u64() >> 11) · 2⁻⁵³` (the 53 high bits of one 64-bit output).
#[derive(Debug, Clone)]
pub struct SeededUniform {
    rng: ChaCha8Rng,
}

impl SeededUniform {
    /// Stream seeded from a `u64` with `rand_core`'s `seed_from_u64` (PCG32 expansion of
    /// the seed into the 32-byte ChaCha key, as documented by `rand_core`).
    pub fn new(seed: u64) -> Self {
        Self {
            rng: ChaCha8Rng::seed_from_u64(seed),
        }
    }
}

impl UniformSource for SeededUniform {
    fn next_unit(&mut self) -> f64 {
        (self.rng.next_u64() >> 11) as f64 * TWO_POW_MINUS_53
    }
}

/// MATLAB's default random stream at start-up (docs/experiments.md#signal-generator): MT19937 initialised with
/// `init_genrand(5489)`, each draw built from two 32-bit outputs `a`, `b` as
/// `((a >> 5) · 2²⁶ + (b >> 6)) · 2⁻⁵³` (the classic `genrand_res53`). Its first draws are
/// 0.8147, 0.9058, 0.1270, 0.9134, 0.6324, … (MATLAB `rand` after `rng default`).
///
/// Whether the authors' signal files came from this stream cannot be checked (their data
/// files are not published); this is a convenience, not a reproduction guarantee.
#[derive(Clone)]
pub struct MatlabDefaultStream {
    state: [u32; MT_N],
    index: usize,
}

const MT_N: usize = 624;
const MT_M: usize = 397;
const MT_MATRIX_A: u32 = 0x9908_b0df;
const MT_UPPER_MASK: u32 = 0x8000_0000;
const MT_LOWER_MASK: u32 = 0x7fff_ffff;

impl MatlabDefaultStream {
    /// The seed of MATLAB's default stream (`rng default`, "seed 0" in MATLAB's words).
    pub const DEFAULT_SEED: u32 = 5489;

    /// The stream as MATLAB starts it.
    pub fn new() -> Self {
        Self::with_seed(Self::DEFAULT_SEED)
    }

    /// MT19937 initialised with `init_genrand(seed)`.
    pub fn with_seed(seed: u32) -> Self {
        let mut state = [0u32; MT_N];
        state[0] = seed;
        for i in 1..MT_N {
            let previous = state[i - 1];
            state[i] = 1_812_433_253u32
                .wrapping_mul(previous ^ (previous >> 30))
                .wrapping_add(i as u32);
        }
        Self { state, index: MT_N }
    }

    /// Skip `count` unit draws (each uses two 32-bit outputs), e.g. the draws made by
    /// earlier generator calls of a reference script.
    pub fn skip_draws(&mut self, count: u64) {
        for _ in 0..count {
            self.next_unit();
        }
    }

    /// Regenerate the 624-word state block.
    fn twist(&mut self) {
        for i in 0..MT_N {
            let y = (self.state[i] & MT_UPPER_MASK) | (self.state[(i + 1) % MT_N] & MT_LOWER_MASK);
            let mut next = self.state[(i + MT_M) % MT_N] ^ (y >> 1);
            if y & 1 != 0 {
                next ^= MT_MATRIX_A;
            }
            self.state[i] = next;
        }
        self.index = 0;
    }

    /// The next tempered 32-bit output (`genrand_int32`).
    pub fn next_u32(&mut self) -> u32 {
        if self.index >= MT_N {
            self.twist();
        }
        let mut y = self.state[self.index];
        self.index += 1;
        y ^= y >> 11;
        y ^= (y << 7) & 0x9d2c_5680;
        y ^= (y << 15) & 0xefc6_0000;
        y ^= y >> 18;
        y
    }
}

impl Default for MatlabDefaultStream {
    fn default() -> Self {
        Self::new()
    }
}

impl std::fmt::Debug for MatlabDefaultStream {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("MatlabDefaultStream")
            .field("index", &self.index)
            .finish_non_exhaustive()
    }
}

impl UniformSource for MatlabDefaultStream {
    fn next_unit(&mut self) -> f64 {
        let a = f64::from(self.next_u32() >> 5);
        let b = f64::from(self.next_u32() >> 6);
        (a * 67_108_864.0 + b) * TWO_POW_MINUS_53
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matlab_stream_starts_with_the_documented_values() {
        // docs/experiments.md#signal-generator: MATLAB's default stream gives 0.8147, 0.9058, 0.1270, 0.9134, 0.6324.
        let documented = [0.8147, 0.9058, 0.1270, 0.9134, 0.6324];
        let mut stream = MatlabDefaultStream::new();
        for (k, expected) in documented.iter().enumerate() {
            let draw = stream.next_unit();
            assert!(
                (draw - expected).abs() < 5e-5,
                "draw {k}: {draw} vs documented {expected}"
            );
        }
    }

    #[test]
    fn matlab_stream_matches_an_independent_mt19937_res53() {
        // CPython's `random` (MT19937 + the same 53-bit construction) with its state set to
        // init_genrand(5489) gives these draws.
        let independent = [
            0.8147236863931789,
            0.9057919370756192,
            0.12698681629350606,
            0.9133758561390194,
            0.6323592462254095,
        ];
        let mut stream = MatlabDefaultStream::new();
        for expected in independent {
            assert_eq!(stream.next_unit(), expected);
        }
    }

    #[test]
    fn mt19937_matches_the_reference_10000th_output() {
        // The MT19937 reference (and C++ std::mt19937) gives 4123659995 as the 10000th
        // output of the default seed 5489.
        let mut stream = MatlabDefaultStream::new();
        let mut last = 0;
        for _ in 0..10_000 {
            last = stream.next_u32();
        }
        assert_eq!(last, 4_123_659_995);
    }

    #[test]
    fn skip_draws_equals_drawing() {
        let mut skipped = MatlabDefaultStream::new();
        skipped.skip_draws(700);
        let mut drawn = MatlabDefaultStream::new();
        for _ in 0..700 {
            drawn.next_unit();
        }
        assert_eq!(skipped.next_unit().to_bits(), drawn.next_unit().to_bits());
    }

    #[test]
    fn seeded_stream_is_deterministic_in_unit_interval_and_seed_dependent() {
        let mut a = SeededUniform::new(42);
        let mut b = SeededUniform::new(42);
        let mut c = SeededUniform::new(43);
        let mut differs = false;
        for _ in 0..1000 {
            let (x, y, z) = (a.next_unit(), b.next_unit(), c.next_unit());
            assert_eq!(x.to_bits(), y.to_bits());
            assert!((0.0..1.0).contains(&x));
            differs |= x != z;
        }
        assert!(differs);
    }

    #[test]
    fn seeded_stream_mean_and_variance_are_uniform() {
        let mut source = SeededUniform::new(7);
        let n = 200_000;
        let draws: Vec<f64> = (0..n).map(|_| source.next_unit()).collect();
        let mean = draws.iter().sum::<f64>() / n as f64;
        let variance = draws.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n as f64;
        // Standard errors: 0.29/sqrt(n) = 6.5e-4 for the mean, ~2e-4 for the variance.
        assert!((mean - 0.5).abs() < 4e-3, "mean {mean}");
        assert!(
            (variance - 1.0 / 12.0).abs() < 1.5e-3,
            "variance {variance}"
        );
    }
}
