//! sin and cos of f64 in one branch-free kernel, shared by the scalar path and the lanes of a
//! [`crate::math::batch::Batch`], so that a batch of sigma points vectorizes its sin/cos and each
//! lane still gets the scalar path's bits.
//!
//! The kernel is Cephes' `sin.c`/`cos.c` as the VCL vector class library lays it out for
//! SIMD (the algorithm of `wide`'s `f64x4::sin_cos`): the argument is reduced by the nearest
//! multiple y of π/2 in three Cody–Waite parts, the degree-13 sine and degree-14 cosine
//! polynomials are both evaluated on the remainder, and y's two low bits select which of the
//! two is sin and which is cos, and their signs. Every step is plain IEEE arithmetic with no
//! fused multiply–add (Rust never contracts), so the scalar and the lane results agree to
//! the bit whatever the target's features; `wide` is not used because its result depends on
//! compile-time FMA and it has no scalar form. The polynomials' error is about 1 ULP; against
//! the platform's libm it is at most 2 ULP and 2.3e-16 absolute (tested below).
//!
//! Why not libm: its `sin_cos` runs lane by lane, 125 instructions a call, and was about 12 %
//! of a UKF step; this kernel takes about 100 instructions for four lanes in AVX registers and
//! about 70 for one f64, each lane the f64 result to the bit (callgrind counts, see
//! docs/performance.md; `benches/model.rs` times the batched model it serves).
//!
//! Beyond |x| = [`REDUCTION_LIMIT`] (and for NaN and ±∞) the reduction would lose accuracy, so
//! those arguments go to `f64::sin_cos`, in the scalar path and lane by lane alike.

/// Largest |x| reduced here: y ≤ 2¹⁶, so y times each part of π/2 (at most 27 significant
/// bits) is exact and the reduced argument's error stays far below 1 ULP.
pub const REDUCTION_LIMIT: f64 = 1.0e5;

/// 2⁵² + 2⁵¹: adding it to a non-negative number below 2⁵¹ rounds that number to the nearest
/// integer (ties to even) and leaves the integer in the sum's low mantissa bits.
const ROUNDER: f64 = 6_755_399_441_055_744.0;

/// The kernel on `L` lanes for |x| ≤ [`REDUCTION_LIMIT`] (any x: beyond it the result is
/// inaccurate and the callers replace it). One loop over the lanes with no branch in it, so
/// that `L` lanes compile to vector instructions; `L = 1` is the scalar form of the same
/// operations.
// Cephes' coefficients as it prints them (each rounds to the f64 it names).
#[allow(clippy::excessive_precision)]
#[inline(always)]
fn kernel<const L: usize>(x: [f64; L]) -> ([f64; L], [f64; L]) {
    // Cephes' coefficients (sin.c: sincof, coscof) and π/2 split in three (DP1..DP3 × 2).
    const S0: f64 = -1.666_666_666_666_663_072_95e-1;
    const S1: f64 = 8.333_333_333_322_118_588_78e-3;
    const S2: f64 = -1.984_126_982_958_953_859_96e-4;
    const S3: f64 = 2.755_731_362_138_572_452_13e-6;
    const S4: f64 = -2.505_074_776_285_780_728_66e-8;
    const S5: f64 = 1.589_623_015_765_465_680_60e-10;
    const C0: f64 = 4.166_666_666_666_659_292_18e-2;
    const C1: f64 = -1.388_888_888_887_305_641_16e-3;
    const C2: f64 = 2.480_158_728_885_170_453_48e-5;
    const C3: f64 = -2.755_731_417_929_673_881_12e-7;
    const C4: f64 = 2.087_570_084_197_473_167_78e-9;
    const C5: f64 = -1.135_853_652_138_768_173_00e-11;
    const HALF_PI_1: f64 = 7.853_981_554_508_209_228_515_625e-1 * 2.0;
    const HALF_PI_2: f64 = 7.946_627_356_147_928_367_14e-9 * 2.0;
    const HALF_PI_3: f64 = 3.061_616_997_868_382_943_07e-17 * 2.0;
    const TWO_OVER_PI: f64 = std::f64::consts::FRAC_2_PI;
    const SIGN: u64 = 1 << 63;

    let mut s = [0.0; L];
    let mut c = [0.0; L];
    for i in 0..L {
        let xa = x[i].abs();
        let rounded = xa * TWO_OVER_PI + ROUNDER;
        let y = rounded - ROUNDER;
        let quadrant = rounded.to_bits();
        let r = ((xa - y * HALF_PI_1) - y * HALF_PI_2) - y * HALF_PI_3;
        let r2 = r * r;
        let ps = ((((S5 * r2 + S4) * r2 + S3) * r2 + S2) * r2 + S1) * r2 + S0;
        let pc = ((((C5 * r2 + C4) * r2 + C3) * r2 + C2) * r2 + C1) * r2 + C0;
        let sin_r = (r * r2) * ps + r;
        let cos_r = (r2 * r2) * pc + (1.0 - r2 * 0.5);
        // Quadrant y mod 4: odd swaps sin and cos; sin(x) is negative for y mod 4 ∈ {2, 3}
        // (and odd in x), cos(x) for y mod 4 ∈ {1, 2}.
        let swap = quadrant & 1 == 1;
        let (si, ci) = if swap { (cos_r, sin_r) } else { (sin_r, cos_r) };
        let sign_s = ((quadrant << 62) ^ x[i].to_bits()) & SIGN;
        let sign_c = (quadrant.wrapping_add(1) & 2) << 62;
        s[i] = f64::from_bits(si.to_bits() ^ sign_s);
        c[i] = f64::from_bits(ci.to_bits() ^ sign_c);
    }
    (s, c)
}

/// Whether the kernel covers `x` (false for NaN and ±∞).
#[inline(always)]
fn in_range(x: f64) -> bool {
    x.abs() <= REDUCTION_LIMIT
}

/// (sin x, cos x).
///
/// (Crate-private, so not run as a doctest: the unit tests below check the same.)
///
/// ```ignore
/// let (s, c) = muav_validate::math::trig::sin_cos(0.5);
/// assert!((s - 0.5f64.sin()).abs() <= 2.3e-16 && (c - 0.5f64.cos()).abs() <= 2.3e-16);
/// ```
#[inline(always)]
pub fn sin_cos(x: f64) -> (f64, f64) {
    if in_range(x) {
        let ([s], [c]) = kernel([x]);
        (s, c)
    } else {
        x.sin_cos()
    }
}

/// [`sin_cos`] of every lane: the kernel on all lanes at once (vector instructions), then any
/// lane out of its range again through `f64::sin_cos`. Lane i is `sin_cos(x[i])` to the bit.
#[inline(always)]
pub fn sin_cos_lanes<const L: usize>(x: [f64; L]) -> ([f64; L], [f64; L]) {
    let (s, c) = kernel(x);
    // Every lane tested without short-circuit, so the test stays in vector registers.
    if x.iter().fold(true, |all, v| all & in_range(*v)) {
        (s, c)
    } else {
        beyond_range(x, s, c)
    }
}

/// The lanes of `x` out of the kernel's range through `f64::sin_cos` (out of line: inlined,
/// its calls would keep the kernel's lanes out of vector registers).
#[cold]
#[inline(never)]
fn beyond_range<const L: usize>(
    x: [f64; L],
    mut s: [f64; L],
    mut c: [f64; L],
) -> ([f64; L], [f64; L]) {
    for i in 0..L {
        if !in_range(x[i]) {
            (s[i], c[i]) = x[i].sin_cos();
        }
    }
    (s, c)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Distance in units in the last place (0 for equal values, including ±0).
    fn ulps(a: f64, b: f64) -> u64 {
        if a == b {
            return 0;
        }
        let (ia, ib) = (a.to_bits() as i64, b.to_bits() as i64);
        if (ia < 0) != (ib < 0) {
            return ((ia & i64::MAX) + (ib & i64::MAX)) as u64;
        }
        (ia - ib).unsigned_abs()
    }

    /// A seeded xorshift in [−1, 1).
    fn uniform(state: &mut u64) -> f64 {
        *state ^= *state << 13;
        *state ^= *state >> 7;
        *state ^= *state << 17;
        (*state >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    }

    /// Against libm (the known solution, itself within 1 ULP): at most 2 ULP where the value
    /// is not tiny, and 2.3e-16 absolute everywhere (about 1 ULP of 1: near a zero of sin or
    /// cos the remainder r is small and an ULP of the result is far below an ULP of x). The
    /// ranges cover the model's angles (|x| < 4), many turns, and the reduction's limit.
    #[test]
    fn sin_cos_is_within_two_ulp_of_libm() {
        let mut state = 0x9e37_79b9_7f4a_7c15;
        for range in [0.5, std::f64::consts::PI, 50.0, 1.0e3, REDUCTION_LIMIT] {
            let (mut worst_ulp, mut worst_abs) = (0, 0.0f64);
            for _ in 0..200_000 {
                let x = uniform(&mut state) * range;
                let (s, c) = sin_cos(x);
                let (ls, lc) = x.sin_cos();
                worst_abs = worst_abs.max((s - ls).abs()).max((c - lc).abs());
                for (v, l) in [(s, ls), (c, lc)] {
                    if l.abs() > 1e-3 {
                        worst_ulp = worst_ulp.max(ulps(v, l));
                    }
                }
            }
            assert!(worst_ulp <= 2, "|x| < {range}: {worst_ulp} ULP");
            assert!(
                worst_abs <= 2.3e-16,
                "|x| < {range}: {worst_abs:e} absolute"
            );
        }
    }

    /// Exact values and the edges: ±0 keep their sign in sin, multiples of π/2 land on the
    /// right quadrant, and NaN, ±∞ and arguments beyond the limit are libm's.
    #[test]
    fn signs_quadrants_and_special_values() {
        assert_eq!(sin_cos(0.0).0.to_bits(), 0.0f64.to_bits());
        assert_eq!(sin_cos(-0.0).0.to_bits(), (-0.0f64).to_bits());
        assert_eq!(sin_cos(0.0).1, 1.0);
        for k in -8i32..=8 {
            let x = f64::from(k) * std::f64::consts::FRAC_PI_2;
            let (s, c) = sin_cos(x);
            let (ls, lc) = x.sin_cos();
            assert!(
                (s - ls).abs() <= 2.3e-16 && (c - lc).abs() <= 2.3e-16,
                "k = {k}"
            );
        }
        for x in [
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            REDUCTION_LIMIT * 1.5,
            -3.0e12,
        ] {
            let (s, c) = sin_cos(x);
            let (ls, lc) = x.sin_cos();
            assert_eq!(
                (s.to_bits(), c.to_bits()),
                (ls.to_bits(), lc.to_bits()),
                "{x}"
            );
        }
    }

    /// Each lane is the scalar function to the bit, with lanes inside and beyond the range
    /// mixed in one batch.
    #[test]
    fn each_lane_is_the_scalar_sin_cos_to_the_bit() {
        let same_as_scalar = |x: [f64; 4]| {
            let (s, c) = sin_cos_lanes(x);
            for i in 0..4 {
                let (ss, cc) = sin_cos(x[i]);
                assert_eq!(
                    (s[i].to_bits(), c[i].to_bits()),
                    (ss.to_bits(), cc.to_bits())
                );
            }
        };
        let mut state = 0x2545_f491_4f6c_dd1d;
        for _ in 0..10_000 {
            same_as_scalar(std::array::from_fn(|_| uniform(&mut state) * 20.0));
        }
        same_as_scalar([0.3, f64::NAN, 2.0e6, -1.0]);
    }
}
