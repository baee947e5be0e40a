//! The weighted second moments of a sigma-point set, the UKF's inner sums: the lower triangle
//! of Σ Wᶜᵢ (χᵢ − x̄)(χᵢ − x̄)ᵀ, and the cross moments P_y and P_xy of the update. Every entry
//! is accumulated over the points in order, the same operations as the plain loops; on a
//! processor with AVX the loops are compiled for it (four f64 lanes a register instead of two,
//! IEEE lane by lane, no fused multiply-add), so the result is the same to the bit either way.
//!
//! Matrices are column-major slices (nalgebra's `DMatrix` storage); a set of points is one
//! column per point.

/// Adds the lower triangle of Σ Wᶜᵢ dᵢ dᵢᵀ, dᵢ = χᵢ − x̄, to the n × n matrix `p`: entry
/// (r, c), r ≥ c, gains dᵢ[r] · (Wᶜᵢ dᵢ[c]) point after point; the strictly upper triangle
/// is left as it is. `d` is scratch of length n.
pub fn add_lower_moment(p: &mut [f64], points: &[f64], mean: &[f64], wc: &[f64], d: &mut [f64]) {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx") {
        // SAFETY: the processor has AVX (checked just above).
        return unsafe { add_lower_moment_avx(p, points, mean, wc, d) };
    }
    add_lower_moment_with(p, points, mean, wc, d)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx")]
fn add_lower_moment_avx(p: &mut [f64], points: &[f64], mean: &[f64], wc: &[f64], d: &mut [f64]) {
    add_lower_moment_with(p, points, mean, wc, d)
}

#[inline(always)]
fn add_lower_moment_with(p: &mut [f64], points: &[f64], mean: &[f64], wc: &[f64], d: &mut [f64]) {
    let n = mean.len();
    for (w, chi) in wc.iter().zip(points.chunks_exact(n)) {
        for ((d, &c), &m) in d.iter_mut().zip(chi).zip(mean) {
            *d = c - m;
        }
        for (c, p_c) in p.chunks_exact_mut(n).enumerate() {
            let wd = *w * d[c];
            for (p_rc, &d_r) in p_c[c..].iter_mut().zip(&d[c..]) {
                *p_rc += d_r * wd;
            }
        }
    }
}

/// Adds P_y = Σ Wᶜᵢ eᵢ eᵢᵀ (m × m) and P_xy = Σ Wᶜᵢ dᵢ eᵢᵀ (n × m) to `py` and `pxy`, with
/// eᵢ = ŷᵢ − ȳ and dᵢ = χᵢ − x̄: entry (a, b) of P_y gains eᵢ[a] · (Wᶜᵢ eᵢ[b]) and entry
/// (r, b) of P_xy gains (χᵢ[r] − x̄[r]) · (Wᶜᵢ eᵢ[b]), point after point. The scratch holds
/// eᵢ and dᵢ, m + n values.
pub struct CrossMoments<'a> {
    /// Predicted measurements, one column (m) per point.
    pub ys: &'a [f64],
    pub y_mean: &'a [f64],
    /// The points, one column (n) per point.
    pub points: &'a [f64],
    pub x_mean: &'a [f64],
    pub wc: &'a [f64],
}

impl CrossMoments<'_> {
    pub fn add_to(&self, py: &mut [f64], pxy: &mut [f64], scratch: &mut [f64]) {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx") {
            // SAFETY: the processor has AVX (checked just above).
            return unsafe { self.add_to_avx(py, pxy, scratch) };
        }
        self.add_to_with(py, pxy, scratch)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx")]
    fn add_to_avx(&self, py: &mut [f64], pxy: &mut [f64], scratch: &mut [f64]) {
        self.add_to_with(py, pxy, scratch)
    }

    #[inline(always)]
    fn add_to_with(&self, py: &mut [f64], pxy: &mut [f64], scratch: &mut [f64]) {
        let (m, n) = (self.y_mean.len(), self.x_mean.len());
        let (e, d) = scratch[..m + n].split_at_mut(m);
        let columns = self.ys.chunks_exact(m).zip(self.points.chunks_exact(n));
        for (w, (ys_i, chi_i)) in self.wc.iter().zip(columns) {
            for ((v, &y), &ym) in e.iter_mut().zip(ys_i).zip(self.y_mean) {
                *v = y - ym;
            }
            // dᵢ once per point, not once per measurement row (the same differences).
            for ((v, &c), &xm) in d.iter_mut().zip(chi_i).zip(self.x_mean) {
                *v = c - xm;
            }
            let py_columns = py.chunks_exact_mut(m);
            let pxy_columns = pxy.chunks_exact_mut(n);
            for ((&eb, py_b), pxy_b) in e.iter().zip(py_columns).zip(pxy_columns) {
                let wb = *w * eb;
                for (p, &ea) in py_b.iter_mut().zip(e.iter()) {
                    *p += ea * wb;
                }
                for (p, &dr) in pxy_b.iter_mut().zip(d.iter()) {
                    *p += dr * wb;
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Both sums against the textbook (row, column) loops, to the bit, at sizes with and
    /// without a remainder past the vector width.
    #[test]
    fn the_moments_are_the_plain_loops_to_the_bit() {
        for (n, m, k) in [(16, 6, 33), (7, 3, 15), (28, 6, 57)] {
            let value = |i: usize| ((i as f64) * 0.731).sin() * (1.0 + (i % 5) as f64);
            let points: Vec<f64> = (0..n * k).map(value).collect();
            let ys: Vec<f64> = (0..m * k).map(|i| value(i + 1000)).collect();
            let x_mean: Vec<f64> = (0..n).map(|i| value(i + 2000) * 0.1).collect();
            let y_mean: Vec<f64> = (0..m).map(|i| value(i + 3000) * 0.1).collect();
            let wc: Vec<f64> = (0..k)
                .map(|i| 0.5 / k as f64 + 0.01 * value(i + 4000))
                .collect();

            let mut p = vec![0.25; n * n];
            add_lower_moment(&mut p, &points, &x_mean, &wc, &mut vec![0.0; n]);
            let mut p_ref = vec![0.25; n * n];
            for (i, w) in wc.iter().enumerate() {
                let d: Vec<f64> = (0..n).map(|r| points[i * n + r] - x_mean[r]).collect();
                for c in 0..n {
                    let wd = w * d[c];
                    for r in c..n {
                        p_ref[c * n + r] += d[r] * wd;
                    }
                }
            }
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&p), bits(&p_ref), "lower moment, n = {n}");

            let (mut py, mut pxy) = (vec![0.0; m * m], vec![0.0; n * m]);
            let moments = CrossMoments {
                ys: &ys,
                y_mean: &y_mean,
                points: &points,
                x_mean: &x_mean,
                wc: &wc,
            };
            moments.add_to(&mut py, &mut pxy, &mut vec![0.0; m + n]);
            let (mut py_ref, mut pxy_ref) = (vec![0.0; m * m], vec![0.0; n * m]);
            for (i, w) in wc.iter().enumerate() {
                let e: Vec<f64> = (0..m).map(|a| ys[i * m + a] - y_mean[a]).collect();
                for b in 0..m {
                    let wb = w * e[b];
                    for a in 0..m {
                        py_ref[b * m + a] += e[a] * wb;
                    }
                    for r in 0..n {
                        pxy_ref[b * n + r] += (points[i * n + r] - x_mean[r]) * wb;
                    }
                }
            }
            assert_eq!(bits(&py), bits(&py_ref), "P_y, n = {n}, m = {m}");
            assert_eq!(bits(&pxy), bits(&pxy_ref), "P_xy, n = {n}, m = {m}");
        }
    }
}
