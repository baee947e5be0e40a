//! Seeded points in the unit cube [0, 1)^d: plain random, Latin hypercube, or Owen-scrambled
//! Sobol (Burley's hash-based scrambling, `sobol_burley`). The same (method, n, d, seed)
//! always gives the same points, on any machine and any number of threads.

use rand::rngs::StdRng;
use rand::seq::SliceRandom;
use rand::{Rng, SeedableRng};

/// How a campaign draws its samples.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Deserialize, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Sampling {
    /// Independent uniform draws.
    Random,
    /// n strata per dimension, one point in each, strata permuted independently per dimension.
    LatinHypercube,
    /// Owen-scrambled Sobol sequence (at most 65 536 points in at most 256 dimensions).
    Sobol,
}

impl Sampling {
    /// Checks the method's limits.
    pub fn check(self, n: usize, dims: usize) -> Result<(), String> {
        match self {
            Sampling::Sobol if n > 1 << 16 => {
                Err(format!("sobol supports at most 65536 samples, asked {n}"))
            }
            Sampling::Sobol if dims > sobol_burley::NUM_DIMENSIONS as usize => Err(format!(
                "sobol supports at most {} dimensions, the campaign needs {dims}",
                sobol_burley::NUM_DIMENSIONS
            )),
            _ => Ok(()),
        }
    }

    /// `n` points of dimension `dims`, row-major (`points[i * dims + k]`).
    ///
    /// # Panics
    /// Never for inputs that passed [`Self::check`].
    pub fn unit_points(self, n: usize, dims: usize, seed: u64) -> Vec<f64> {
        let mut out = vec![0.0; n * dims];
        match self {
            Sampling::Random => {
                let mut rng = StdRng::seed_from_u64(seed);
                for v in &mut out {
                    *v = rng.random::<f64>();
                }
            }
            Sampling::LatinHypercube => {
                let mut rng = StdRng::seed_from_u64(seed);
                let mut strata: Vec<usize> = (0..n).collect();
                for k in 0..dims {
                    strata.shuffle(&mut rng);
                    for (i, &s) in strata.iter().enumerate() {
                        out[i * dims + k] = (s as f64 + rng.random::<f64>()) / n as f64;
                    }
                }
            }
            Sampling::Sobol => {
                // The scrambling seed is 32 bits: fold the 64-bit seed.
                let s = (seed ^ (seed >> 32)) as u32;
                for i in 0..n {
                    for k in 0..dims {
                        out[i * dims + k] = sobol_burley::sample(i as u32, k as u32, s) as f64;
                    }
                }
            }
        }
        out
    }
}

/// Standard normal quantile Φ⁻¹(p) for p ∈ (0, 1) (Acklam's rational approximation, relative
/// error below 1.2e-9; enough for sampling directions).
pub fn normal_quantile(p: f64) -> f64 {
    const A: [f64; 6] = [
        -3.969683028665376e1,
        2.209460984245205e2,
        -2.759285104469687e2,
        1.383_577_518_672_69e2,
        -3.066479806614716e1,
        2.506628277459239,
    ];
    const B: [f64; 5] = [
        -5.447609879822406e1,
        1.615858368580409e2,
        -1.556989798598866e2,
        6.680131188771972e1,
        -1.328068155288572e1,
    ];
    const C: [f64; 6] = [
        -7.784894002430293e-3,
        -3.223964580411365e-1,
        -2.400758277161838,
        -2.549732539343734,
        4.374664141464968,
        2.938163982698783,
    ];
    const D: [f64; 4] = [
        7.784695709041462e-3,
        3.224671290700398e-1,
        2.445134137142996,
        3.754408661907416,
    ];
    let p = p.clamp(1e-300, 1.0 - 1e-16);
    let low = 0.02425;
    if p < low {
        let q = (-2.0 * p.ln()).sqrt();
        (((((C[0] * q + C[1]) * q + C[2]) * q + C[3]) * q + C[4]) * q + C[5])
            / ((((D[0] * q + D[1]) * q + D[2]) * q + D[3]) * q + 1.0)
    } else if p <= 1.0 - low {
        let q = p - 0.5;
        let r = q * q;
        (((((A[0] * r + A[1]) * r + A[2]) * r + A[3]) * r + A[4]) * r + A[5]) * q
            / (((((B[0] * r + B[1]) * r + B[2]) * r + B[3]) * r + B[4]) * r + 1.0)
    } else {
        let q = (-2.0 * (1.0 - p).ln()).sqrt();
        -(((((C[0] * q + C[1]) * q + C[2]) * q + C[3]) * q + C[4]) * q + C[5])
            / ((((D[0] * q + D[1]) * q + D[2]) * q + D[3]) * q + 1.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_method_is_seeded_and_stays_in_the_unit_cube() {
        for m in [Sampling::Random, Sampling::LatinHypercube, Sampling::Sobol] {
            let a = m.unit_points(64, 7, 3);
            assert_eq!(a, m.unit_points(64, 7, 3), "{m:?} not reproducible");
            assert_ne!(a, m.unit_points(64, 7, 4), "{m:?} ignores its seed");
            assert!(
                a.iter().all(|v| (0.0..1.0).contains(v)),
                "{m:?} left [0, 1)"
            );
        }
    }

    #[test]
    fn latin_hypercube_puts_one_point_in_every_stratum_of_every_dimension() {
        let (n, d) = (50, 4);
        let p = Sampling::LatinHypercube.unit_points(n, d, 9);
        for k in 0..d {
            let mut hit = vec![false; n];
            for i in 0..n {
                hit[(p[i * d + k] * n as f64) as usize] = true;
            }
            assert!(hit.iter().all(|h| *h), "dimension {k} misses a stratum");
        }
    }

    #[test]
    fn sobol_fills_the_cube_more_evenly_than_random() {
        // Star-like discrepancy proxy: the worst count deviation over the 16 quadrant-boxes of
        // the first two dimensions, for 256 points (expected 16 per box). A scrambled Sobol
        // net of 2^8 points is exactly balanced on such dyadic boxes.
        let count = |p: &[f64]| {
            let mut c = [0i32; 16];
            for i in 0..256 {
                let a = (p[i * 2] * 4.0) as usize;
                let b = (p[i * 2 + 1] * 4.0) as usize;
                c[a * 4 + b] += 1;
            }
            c.iter().map(|v| (v - 16).abs()).max().unwrap()
        };
        assert_eq!(count(&Sampling::Sobol.unit_points(256, 2, 5)), 0);
        assert!(count(&Sampling::Random.unit_points(256, 2, 5)) > 0);
    }

    #[test]
    fn normal_quantile_matches_known_values() {
        for (p, z) in [
            (0.5, 0.0),
            (0.975, 1.959963984540054),
            (0.025, -1.959963984540054),
            (0.999, 3.090232306167813),
            (0.001, -3.090232306167813),
        ] {
            assert!((normal_quantile(p) - z).abs() < 1e-8, "Φ⁻¹({p})");
        }
    }

    #[test]
    fn sobol_limits_are_errors_not_panics() {
        assert!(Sampling::Sobol.check(70_000, 3).is_err());
        assert!(Sampling::Sobol.check(100, 300).is_err());
        assert!(Sampling::LatinHypercube.check(70_000, 300).is_ok());
    }
}
