//! Seeded uniform numbers for unit tests (test builds only): a xorshift64 generator, so a test
//! draws the same numbers on every run without a dependency.

/// Uniform numbers in [−1, 1) from xorshift64 (shifts 13, 7, 17) started at `seed` (non-zero).
pub fn xorshift_uniform(seed: u64) -> impl FnMut() -> f64 {
    let mut state = seed;
    move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    }
}
