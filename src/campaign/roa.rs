//! Region of attraction: success rate against offset size, with Wilson score intervals.

use super::trial::{Outcome, TrialResult};
use serde::{Deserialize, Serialize};

/// z of a two-sided 95 % interval.
pub const Z95: f64 = 1.959963984540054;

/// Wilson score interval of k successes in n trials at normal quantile z:
/// (p̂ + z²/2n ± z √(p̂(1 − p̂)/n + z²/4n²)) / (1 + z²/n). (0, 1) when n = 0.
pub fn wilson_interval(k: usize, n: usize, z: f64) -> (f64, f64) {
    if n == 0 {
        return (0.0, 1.0);
    }
    let (k, n) = (k as f64, n as f64);
    let p = k / n;
    let z2 = z * z;
    let centre = p + z2 / (2.0 * n);
    let half = z * (p * (1.0 - p) / n + z2 / (4.0 * n * n)).sqrt();
    let d = 1.0 + z2 / n;
    (
        ((centre - half) / d).max(0.0),
        ((centre + half) / d).min(1.0),
    )
}

/// One offset bin of a success-rate curve.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Bin {
    /// Offset-size interval [lo, hi) as fractions of the study's range (hi = 1 is closed).
    pub lo: f64,
    /// Upper edge of the bin, as a fraction of the study's range.
    pub hi: f64,
    /// Trials whose offset size falls in the bin.
    pub trials: usize,
    /// Of them, trials that converged.
    pub converged: usize,
    /// converged / trials (NaN for an empty bin).
    pub rate: f64,
    /// 95 % Wilson interval of the rate.
    pub ci_low: f64,
    /// Upper end of the 95 % Wilson interval of the rate.
    pub ci_high: f64,
}

/// Success rate against offset size for one configuration and one study.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Curve {
    /// Label of the configuration (`Configuration::label`).
    pub configuration: String,
    /// Name of the study: the state channel, "combined" or "nominal".
    pub study: String,
    /// Unit of the study's offsets ("m", "rad", "m/s", "rad/s"; "-" for the combined radius).
    pub unit: String,
    /// The study's full range in that unit (1 for the combined radius).
    pub range: f64,
    /// The offset bins, smallest offsets first.
    pub bins: Vec<Bin>,
    /// Largest offset (in `unit`) up to which every bin converged in ≥ 95 % of its trials:
    /// the upper edge of the last bin of the run of such bins that starts at zero. None when
    /// even the smallest offsets fall short, and for the nominal study (no offsets).
    pub largest_offset_95: Option<f64>,
    /// The same in degrees (degrees per second for rate channels), for angular studies.
    pub largest_offset_95_deg: Option<f64>,
    /// All trials with offsets up to `largest_offset_95` (every trial of the nominal study)
    /// pooled: converged / trials and the 95 % Wilson interval.
    pub pooled_converged: usize,
    /// Number of pooled trials.
    pub pooled_trials: usize,
    /// Lower end of the pooled rate's 95 % Wilson interval.
    pub pooled_ci_low: f64,
    /// Upper end of the pooled rate's 95 % Wilson interval.
    pub pooled_ci_high: f64,
}

/// The bin of offset size `s` ∈ [0, 1] among `bins` equal bins.
pub fn bin_of(s: f64, bins: usize) -> usize {
    ((s * bins as f64) as usize).min(bins - 1)
}

/// Builds the curve of `trials` (already filtered to one configuration and one study).
pub fn curve(
    configuration: String,
    study: String,
    unit: &str,
    range: f64,
    angular: bool,
    bins: usize,
    trials: &[&TrialResult],
) -> Curve {
    let mut counts = vec![(0usize, 0usize); bins];
    for t in trials {
        let b = bin_of(t.plan.offset_size, bins);
        counts[b].0 += 1;
        counts[b].1 += usize::from(t.outcome == Outcome::Converged);
    }
    let bins_out: Vec<Bin> = counts
        .iter()
        .enumerate()
        .map(|(b, &(n, k))| {
            let (lo, hi) = wilson_interval(k, n, Z95);
            Bin {
                lo: b as f64 / bins as f64,
                hi: (b + 1) as f64 / bins as f64,
                trials: n,
                converged: k,
                rate: if n > 0 { k as f64 / n as f64 } else { f64::NAN },
                ci_low: lo,
                ci_high: hi,
            }
        })
        .collect();
    let good = bins_out
        .iter()
        .take_while(|b| b.trials > 0 && b.rate >= 0.95)
        .count();
    // The pooled rate covers the region found, or every trial of a study without offsets.
    let pooled_bins = if range > 0.0 { good } else { bins };
    let (pk, pn) = counts[..pooled_bins]
        .iter()
        .fold((0, 0), |(k, n), c| (k + c.1, n + c.0));
    let (plo, phi) = wilson_interval(pk, pn, Z95);
    // A study without offsets (range 0) has a success rate but no region to report.
    let largest = (good > 0 && range > 0.0).then(|| bins_out[good - 1].hi * range);
    Curve {
        configuration,
        study,
        unit: unit.to_string(),
        range,
        bins: bins_out,
        largest_offset_95: largest,
        largest_offset_95_deg: if angular {
            largest.map(f64::to_degrees)
        } else {
            None
        },
        pooled_converged: pk,
        pooled_trials: pn,
        pooled_ci_low: plo,
        pooled_ci_high: phi,
    }
}

/// True when the curve falls with offset size within its confidence band: no bin's lower
/// bound lies above the upper bound of a bin at a smaller offset.
pub fn monotone_within_band(curve: &Curve) -> bool {
    let b = &curve.bins;
    (0..b.len()).all(|i| (i + 1..b.len()).all(|j| b[j].ci_low <= b[i].ci_high))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wilson_interval_matches_published_values() {
        // Newcombe (1998), Stat. Med. 17, 857, table I: 81/263 → (0.2553, 0.3662);
        // 15/148 → (0.0624, 0.1605); 0/20 → (0, 0.1611).
        for (k, n, lo, hi) in [
            (81, 263, 0.2553, 0.3662),
            (15, 148, 0.0624, 0.1605),
            (0, 20, 0.0, 0.1611),
        ] {
            let (a, b) = wilson_interval(k, n, Z95);
            assert!(
                (a - lo).abs() < 1e-4 && (b - hi).abs() < 1e-4,
                "{k}/{n}: ({a}, {b})"
            );
        }
    }

    #[test]
    fn a_rising_curve_is_not_monotone_and_a_falling_one_is() {
        let mk = |rates: &[(usize, usize)]| Curve {
            configuration: "c".into(),
            study: "s".into(),
            unit: "m".into(),
            range: 1.0,
            bins: rates
                .iter()
                .map(|&(k, n)| {
                    let (ci_low, ci_high) = wilson_interval(k, n, Z95);
                    Bin {
                        lo: 0.0,
                        hi: 1.0,
                        trials: n,
                        converged: k,
                        rate: k as f64 / n as f64,
                        ci_low,
                        ci_high,
                    }
                })
                .collect(),
            largest_offset_95: None,
            largest_offset_95_deg: None,
            pooled_converged: 0,
            pooled_trials: 0,
            pooled_ci_low: 0.0,
            pooled_ci_high: 1.0,
        };
        assert!(monotone_within_band(&mk(&[(20, 20), (15, 20), (2, 20)])));
        assert!(!monotone_within_band(&mk(&[(2, 20), (20, 20)])));
        // Noise within the band is tolerated.
        assert!(monotone_within_band(&mk(&[(17, 20), (19, 20)])));
    }
}
