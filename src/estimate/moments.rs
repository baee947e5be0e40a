//! The weighted second moments of a sigma-point set, the UKF's inner sums: the lower triangle
//! of Σ Wᶜᵢ (χᵢ − x̄)(χᵢ − x̄)ᵀ, and the cross moments P_y and P_xy of the update. Every entry
//! is accumulated over the points in order, the same operations as the plain loops; on a
//! processor with AVX the loops are compiled for it (four f64 lanes a register instead of two,
//! IEEE lane by lane, no fused multiply-add), so the result is the same to the bit either way.
//!
//! Matrices are column-major slices (nalgebra's `DMatrix` storage); a set of points is one
//! column per point.

use crate::math::avx::avx_dispatch;
avx_dispatch! {
    /// The weighted mean Σ Wᵢ χᵢ of the points (columns of n = `mean.len()`) into `mean`, as
    /// nalgebra's `axpy(Wᵢ, χᵢ, 1)` from zero point after point: mean(r) = Wᵢ χᵢ(r) + mean(r).
    pub fn weighted_mean(points: &[f64], w: &[f64], mean: &mut [f64]) {
        weighted_mean_with(points, w, mean)
    }
}

#[inline(always)]
fn weighted_mean_with(points: &[f64], w: &[f64], mean: &mut [f64]) {
    let n = mean.len();
    mean.fill(0.0);
    for (&wi, chi) in w.iter().zip(points.chunks_exact(n)) {
        for (m, &x) in mean.iter_mut().zip(chi) {
            *m += wi * x;
        }
    }
}

avx_dispatch! {
    /// The covariance update P ← P − K P_y Kᵀ of eq. (46) in place, as P − P_xy Kᵀ (n × n `p`,
    /// n × m `pxy` and `k`): the same in exact arithmetic, since K P_y = P_xy, and one small
    /// product instead of two. The lower triangle is computed from P's lower triangle, entry
    /// (r, c) losing P_xy(r, a) K(c, a) a after a, and mirrored, so the result is exactly
    /// symmetric (the filters keep P so: for a symmetric P this is the symmetrized update).
    pub fn subtract_gain_moment(p: &mut [f64], n: usize, pxy: &[f64], k: &[f64]) {
        subtract_gain_moment_with(p, n, pxy, k)
    }
}

#[inline(always)]
fn subtract_gain_moment_with(p: &mut [f64], n: usize, pxy: &[f64], k: &[f64]) {
    debug_assert_eq!((n * n, pxy.len()), (p.len(), k.len()));
    let full = n / ROWS * ROWS;
    let (pxy_columns, k_columns) = (pxy.chunks_exact(n), k.chunks_exact(n));
    for (c, column) in p.chunks_exact_mut(n).enumerate() {
        // Blocks of ROWS rows in registers from the block holding the diagonal (the entries
        // above it are overwritten by the mirror below).
        for r0 in (c / ROWS * ROWS..full).step_by(ROWS) {
            let mut acc: [f64; ROWS] = std::array::from_fn(|l| column[r0 + l]);
            for (pxy_a, k_a) in pxy_columns.clone().zip(k_columns.clone()) {
                let kc = k_a[c];
                let x: [f64; ROWS] = std::array::from_fn(|l| pxy_a[r0 + l]);
                for l in 0..ROWS {
                    acc[l] -= x[l] * kc;
                }
            }
            column[r0..r0 + ROWS].copy_from_slice(&acc);
        }
        for r in full.max(c)..n {
            let mut v = column[r];
            for (pxy_a, k_a) in pxy_columns.clone().zip(k_columns.clone()) {
                v -= pxy_a[r] * k_a[c];
            }
            column[r] = v;
        }
    }
    mirror_lower(p, n);
}

/// Row c of the later columns of the n × n `p` from column c's rows below the diagonal.
#[inline(always)]
fn mirror_lower(p: &mut [f64], n: usize) {
    for c in 0..n {
        let (head, tail) = p.split_at_mut((c + 1) * n);
        for (&v, later) in head[c * n + c + 1..].iter().zip(tail.chunks_exact_mut(n)) {
            later[c] = v;
        }
    }
}

avx_dispatch! {
    /// Adds the lower triangle of Σ Wᶜᵢ dᵢ dᵢᵀ, dᵢ = χᵢ − x̄, to the n × n matrix `p`: entry
    /// (r, c), r ≥ c, gains dᵢ\[r\] · (Wᶜᵢ dᵢ\[c\]) point after point; the strictly upper triangle
    /// is left as it is. `scratch` holds every point's Wᶜᵢ dᵢ, n k values for k points.
    pub fn add_lower_moment(
        p: &mut [f64],
        points: &[f64],
        mean: &[f64],
        wc: &[f64],
        scratch: &mut [f64],
    ) {
        add_lower_moment_with(p, points, mean, wc, scratch)
    }
}

#[inline(always)]
fn add_lower_moment_with(
    p: &mut [f64],
    points: &[f64],
    mean: &[f64],
    wc: &[f64],
    scratch: &mut [f64],
) {
    let n = mean.len();
    let wd = &mut scratch[..n * wc.len()];
    for ((w, chi), wd_i) in wc
        .iter()
        .zip(points.chunks_exact(n))
        .zip(wd.chunks_exact_mut(n))
    {
        for ((v, &x), &m) in wd_i.iter_mut().zip(chi).zip(mean) {
            *v = *w * (x - m);
        }
    }
    let moment = Moment {
        points,
        mean,
        weighted: wd,
    };
    // A block of rows × columns at a time, its sums held across all the points.
    // Square blocks of four columns: the rows of a block start at its first column.
    let mut c = 0;
    while c < n {
        c += moment.block(p, c, c, n, (n - c).min(4), |r, c| r >= c);
    }
}

/// Rows of a moment kept in registers at once (one AVX register of f64).
const ROWS: usize = 4;

/// Σᵢ (χᵢ − x̄) vᵢᵀ for the points χᵢ (columns of n) and weighted vectors vᵢ (columns of
/// `weighted`, m each), a block of columns at a time.
struct Moment<'a> {
    points: &'a [f64],
    mean: &'a [f64],
    weighted: &'a [f64],
}

impl Moment<'_> {
    /// [`Self::columns`] for a block of `width` columns (at most six; returns how many).
    #[inline(always)]
    fn block(
        &self,
        out: &mut [f64],
        c0: usize,
        from: usize,
        rows: usize,
        width: usize,
        keep: impl Fn(usize, usize) -> bool,
    ) -> usize {
        match width {
            1 => self.columns::<1>(out, c0, from, rows, keep),
            2 => self.columns::<2>(out, c0, from, rows, keep),
            3 => self.columns::<3>(out, c0, from, rows, keep),
            4 => self.columns::<4>(out, c0, from, rows, keep),
            5 => self.columns::<5>(out, c0, from, rows, keep),
            _ => self.columns::<6>(out, c0, from, rows, keep),
        }
    }

    /// Adds rows `from`.. of columns c₀ … c₀ + B − 1 of Σᵢ dᵢ vᵢᵀ to the column-major `out`
    /// (`rows` rows), entry (r, c) gaining dᵢ[r] · vᵢ[c] point after point, where `keep(r, c)`;
    /// returns B.
    #[inline(always)]
    fn columns<const B: usize>(
        &self,
        out: &mut [f64],
        c0: usize,
        from: usize,
        rows: usize,
        keep: impl Fn(usize, usize) -> bool,
    ) -> usize {
        let n = self.mean.len();
        let m = self.weighted.len() / (self.points.len() / n);
        let full = from + (n - from) / ROWS * ROWS;
        let points = self.points.chunks_exact(n);
        let weights = self.weighted.chunks_exact(m);
        for r0 in (from..full).step_by(ROWS) {
            let mut acc = [[0.0; ROWS]; B];
            for (j, a) in acc.iter_mut().enumerate() {
                a.copy_from_slice(&out[(c0 + j) * rows + r0..][..ROWS]);
            }
            let xm: [f64; ROWS] = self.mean[r0..r0 + ROWS].try_into().unwrap();
            for (chi_i, v_i) in points.clone().zip(weights.clone()) {
                let chi: [f64; ROWS] = chi_i[r0..r0 + ROWS].try_into().unwrap();
                let d: [f64; ROWS] = std::array::from_fn(|l| chi[l] - xm[l]);
                let vs: [f64; B] = v_i[c0..c0 + B].try_into().unwrap();
                // Index loops over the fixed sizes: they unroll into vector operations
                // (zipping arrays by value did not).
                for j in 0..B {
                    for l in 0..ROWS {
                        acc[j][l] += d[l] * vs[j];
                    }
                }
            }
            for (j, a) in acc.iter().enumerate() {
                for (l, &v) in a.iter().enumerate() {
                    if keep(r0 + l, c0 + j) {
                        out[(c0 + j) * rows + r0 + l] = v;
                    }
                }
            }
        }
        for r in full..n {
            for j in 0..B {
                if !keep(r, c0 + j) {
                    continue;
                }
                let mut acc = out[(c0 + j) * rows + r];
                for (chi_i, v_i) in points.clone().zip(weights.clone()) {
                    acc += (chi_i[r] - self.mean[r]) * v_i[c0 + j];
                }
                out[(c0 + j) * rows + r] = acc;
            }
        }
        B
    }
}

/// Adds P_y = Σ Wᶜᵢ eᵢ eᵢᵀ (m × m) and P_xy = Σ Wᶜᵢ dᵢ eᵢᵀ (n × m) to `py` and `pxy`, with
/// eᵢ = ŷᵢ − ȳ and dᵢ = χᵢ − x̄: entry (a, b) of P_y gains eᵢ\[a\] · (Wᶜᵢ eᵢ\[b\]) and entry
/// (r, b) of P_xy gains (χᵢ\[r\] − x̄\[r\]) · (Wᶜᵢ eᵢ\[b\]), point after point. The scratch holds
/// every point's Wᶜᵢ eᵢ, m k values for k points.
pub struct CrossMoments<'a> {
    /// Predicted measurements, one column (m) per point.
    pub ys: &'a [f64],
    /// The predicted measurements' mean ȳ (m values).
    pub y_mean: &'a [f64],
    /// The points, one column (n) per point.
    pub points: &'a [f64],
    /// The points' mean x̄ (n values).
    pub x_mean: &'a [f64],
    /// Covariance weights Wᶜᵢ, one per point.
    pub wc: &'a [f64],
}

impl CrossMoments<'_> {
    /// The scratch [`Self::add_to`] needs.
    pub fn scratch_len(&self) -> usize {
        self.ys.len()
    }

    /// Adds P_y and P_xy to `py` and `pxy`, with `scratch` of at least `scratch_len` values.
    pub fn add_to(&self, py: &mut [f64], pxy: &mut [f64], scratch: &mut [f64]) {
        self.add(py, Some(pxy), scratch)
    }

    /// P_y alone (`points` and `x_mean` are not read): for the symmetric set, P_xy has its
    /// own form ([`add_symmetric_cross_moment`]).
    pub fn add_py_to(&self, py: &mut [f64], scratch: &mut [f64]) {
        self.add(py, None, scratch)
    }

    fn add(&self, py: &mut [f64], pxy: Option<&mut [f64]>, scratch: &mut [f64]) {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx") {
            // SAFETY: the processor has AVX (checked just above).
            return unsafe { self.add_to_avx(py, pxy, scratch) };
        }
        self.add_to_with(py, pxy, scratch)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx")]
    fn add_to_avx(&self, py: &mut [f64], pxy: Option<&mut [f64]>, scratch: &mut [f64]) {
        self.add_to_with(py, pxy, scratch)
    }

    #[inline(always)]
    fn add_to_with(&self, py: &mut [f64], mut pxy: Option<&mut [f64]>, scratch: &mut [f64]) {
        let m = self.y_mean.len();
        let we = &mut scratch[..self.scratch_len()];
        // Wᶜᵢ eᵢ of every point, once.
        let columns = self.ys.chunks_exact(m).zip(we.chunks_exact_mut(m));
        for (w, (ys_i, we_i)) in self.wc.iter().zip(columns) {
            for ((v, &y), &ym) in we_i.iter_mut().zip(ys_i).zip(self.y_mean) {
                *v = *w * (y - ym);
            }
        }
        let we = &*we;
        let outputs = Moment {
            points: self.ys,
            mean: self.y_mean,
            weighted: we,
        };
        let states = Moment {
            points: self.points,
            mean: self.x_mean,
            weighted: we,
        };
        // Blocks of up to six columns: the IMU's six channels in one pass over the points.
        // P_y in registers for the common channel counts (the same operations per entry).
        let fixed = match m {
            1 => add_output_moment::<1>(py, self.ys, self.y_mean, we),
            2 => add_output_moment::<2>(py, self.ys, self.y_mean, we),
            3 => add_output_moment::<3>(py, self.ys, self.y_mean, we),
            4 => add_output_moment::<4>(py, self.ys, self.y_mean, we),
            5 => add_output_moment::<5>(py, self.ys, self.y_mean, we),
            6 => add_output_moment::<6>(py, self.ys, self.y_mean, we),
            _ => false,
        };
        let mut b = 0;
        while b < m {
            if !fixed {
                outputs.block(py, b, 0, m, m - b, |_, _| true);
            }
            b += match pxy.as_deref_mut() {
                Some(pxy) => states.block(pxy, b, 0, self.x_mean.len(), m - b, |_, _| true),
                None => m - b,
            };
        }
    }
}

/// Adds Σᵢ eᵢ (Wᶜᵢ eᵢ)ᵀ, eᵢ = ŷᵢ − ȳ, to the M × M `py` with every entry in a register:
/// entry (a, b) gains eᵢ[a] · (Wᶜᵢ eᵢ)[b] point after point, as [`Moment::columns`] does.
/// Returns true (done).
#[inline(always)]
fn add_output_moment<const M: usize>(
    py: &mut [f64],
    ys: &[f64],
    y_mean: &[f64],
    we: &[f64],
) -> bool {
    // acc[b][a] is entry (a, b).
    let mut acc = [[0.0; M]; M];
    for (b, column) in acc.iter_mut().enumerate() {
        column.copy_from_slice(&py[b * M..(b + 1) * M]);
    }
    let mean: [f64; M] = std::array::from_fn(|a| y_mean[a]);
    for (y_i, we_i) in ys.chunks_exact(M).zip(we.chunks_exact(M)) {
        let e: [f64; M] = std::array::from_fn(|a| y_i[a] - mean[a]);
        let w: [f64; M] = std::array::from_fn(|b| we_i[b]);
        // Index loops over the fixed sizes: they unroll into vector operations.
        for b in 0..M {
            for a in 0..M {
                acc[b][a] += e[a] * w[b];
            }
        }
    }
    for (b, column) in acc.iter().enumerate() {
        py[b * M..(b + 1) * M].copy_from_slice(column);
    }
    true
}

avx_dispatch! {
    /// Adds the scaled symmetric set's P_xy to the n × m `pxy` by its structure. The points are
    /// χ₀ = x̄ and χ_{1+j} = x̄ + γ S_j, χ_{1+n+j} = x̄ − γ S_j, all but the centre with one
    /// weight W (and Σ Wᵐ χ = x̄ exactly in exact arithmetic), so
    /// P_xy = Σ Wᶜᵢ (χᵢ − x̄)(ŷᵢ − ȳ)ᵀ = W γ Σ_j S_j (ŷ_{1+j} − ŷ_{1+n+j})ᵀ:
    /// n² m products instead of (2n + 1) n m, and no differences χᵢ − x̄ (equal within rounding).
    /// `root` is S (n × n, column-major), `ys` the predicted measurements (m per point, 2n + 1 points) and
    /// `w_gamma` the product W γ.
    pub fn add_symmetric_cross_moment(
        pxy: &mut [f64],
        n: usize,
        root: &[f64],
        ys: &[f64],
        w_gamma: f64,
    ) {
        add_symmetric_cross_moment_with(pxy, n, root, ys, w_gamma)
    }
}

#[inline(always)]
fn add_symmetric_cross_moment_with(
    pxy: &mut [f64],
    n: usize,
    root: &[f64],
    ys: &[f64],
    w_gamma: f64,
) {
    let m = pxy.len() / n.max(1);
    debug_assert_eq!(
        (n * n, n * m, (2 * n + 1) * m),
        (root.len(), pxy.len(), ys.len())
    );
    // W γ (ŷ_{1+j} − ŷ_{1+n+j}) for every j, then Σ_j (S_j − 0) · that, as a moment whose
    // "points" are the columns of S about a zero mean (S_j − 0 = S_j exactly).
    let (plus, minus) = ys[m..].split_at(n * m);
    let coefficients: Vec<f64> = plus
        .iter()
        .zip(minus)
        .map(|(p, q)| w_gamma * (p - q))
        .collect();
    let zeros = vec![0.0; n];
    let moment = Moment {
        points: root,
        mean: &zeros,
        weighted: &coefficients,
    };
    let mut b = 0;
    while b < m {
        b += moment.block(pxy, b, 0, n, m - b, |_, _| true);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The mean against nalgebra's axpy and both sums against the textbook (row, column) loops, to the bit, at sizes with and
    /// without a remainder past the vector width.
    #[test]
    fn the_moments_are_the_plain_loops_to_the_bit() {
        for (n, m, k) in [
            (16, 6, 33),
            (7, 3, 15),
            (28, 6, 57),
            (30, 5, 61),
            (9, 1, 19),
        ] {
            let value = |i: usize| ((i as f64) * 0.731).sin() * (1.0 + (i % 5) as f64);
            let points: Vec<f64> = (0..n * k).map(value).collect();
            let ys: Vec<f64> = (0..m * k).map(|i| value(i + 1000)).collect();
            let x_mean: Vec<f64> = (0..n).map(|i| value(i + 2000) * 0.1).collect();
            let y_mean: Vec<f64> = (0..m).map(|i| value(i + 3000) * 0.1).collect();
            let wc: Vec<f64> = (0..k)
                .map(|i| 0.5 / k as f64 + 0.01 * value(i + 4000))
                .collect();

            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            let mut mean = vec![7.0; n];
            weighted_mean(&points, &wc, &mut mean);
            let mut mean_ref = nalgebra::DVector::zeros(n);
            for (i, w) in wc.iter().enumerate() {
                mean_ref.axpy(
                    *w,
                    &nalgebra::DVector::from_column_slice(&points[i * n..][..n]),
                    1.0,
                );
            }
            assert_eq!(bits(&mean), bits(mean_ref.as_slice()), "mean, n = {n}");

            let mut p = vec![0.25; n * n];
            add_lower_moment(&mut p, &points, &x_mean, &wc, &mut vec![0.0; n * k]);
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
            assert_eq!(bits(&p), bits(&p_ref), "lower moment, n = {n}");

            let (mut py, mut pxy) = (vec![0.0; m * m], vec![0.0; n * m]);
            let moments = CrossMoments {
                ys: &ys,
                y_mean: &y_mean,
                points: &points,
                x_mean: &x_mean,
                wc: &wc,
            };
            moments.add_to(&mut py, &mut pxy, &mut vec![0.0; moments.scratch_len()]);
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

    /// P − P_xy Kᵀ is eq. (46)'s P − K P_y Kᵀ (symmetrized) within rounding when K P_y = P_xy,
    /// exactly symmetric, and moved by every entry of P_xy Kᵀ (a planted defect: dropping one
    /// column of the gain leaves a difference far above rounding).
    #[test]
    fn the_gain_moment_is_k_py_kt() {
        use nalgebra::DMatrix;
        for (n, m) in [(28, 6), (9, 3), (10, 8)] {
            let value = |i: usize| ((i as f64) * 0.377).sin();
            let a = DMatrix::from_fn(n + m, n + m, |r, c| value(r * 41 + c));
            // A joint covariance of (x, y): its blocks are P, P_xy and P_y.
            let joint = &a * a.transpose() + DMatrix::identity(n + m, n + m);
            let p = joint.view((0, 0), (n, n)).into_owned();
            let pxy = joint.view((0, n), (n, m)).into_owned();
            let py = joint.view((n, n), (m, m)).into_owned();
            let k = &pxy * py.clone().try_inverse().expect("P_y is SPD");
            let reference = {
                let d = &p - &k * &py * k.transpose();
                (&d + d.transpose()) * 0.5
            };
            let update = |k: &DMatrix<f64>| {
                let mut out = p.clone();
                subtract_gain_moment(out.as_mut_slice(), n, pxy.as_slice(), k.as_slice());
                out
            };
            let out = update(&k);
            // Rounding of sums of m products of entries of size ~n (‖P‖ ~ 40): 1e-11
            // absolute is a few hundred ulps of P's entries.
            let error = (&out - &reference).amax();
            assert!(error < 1e-11, "n = {n}, m = {m}: {error}");
            assert_eq!(out, out.transpose(), "exactly symmetric");
            let mut planted = k.clone();
            planted.column_mut(2).fill(0.0);
            assert!((update(&planted) - &reference).amax() > 1e-3);
        }
    }

    /// The symmetric set's P_xy by its structure is the general sum within rounding, for a
    /// nonlinear h and a full lower-triangular root; a sign slip (the ± points swapped) fails.
    #[test]
    fn the_symmetric_cross_moment_is_the_general_sum() {
        use crate::estimate::sigma::{symmetric_points, SigmaSet};
        let (n, m) = (28, 6);
        let set = SigmaSet::scaled_symmetric(n, 1.0, 2.0, 0.0).expect("the paper's set");
        let gamma = set.symmetric_gamma.expect("symmetric");
        let value = |i: usize| ((i as f64) * 0.613).sin();
        let x: Vec<f64> = (0..n).map(|i| value(i) * 3.0).collect();
        let mut root = vec![0.0; n * n];
        for c in 0..n {
            for r in c..n {
                root[c * n + r] = if r == c {
                    0.5 + value(r + 900).abs()
                } else {
                    0.2 * value(r * n + c)
                };
            }
        }
        let npts = 2 * n + 1;
        let mut points = vec![0.0; n * npts];
        points[..n].copy_from_slice(&x);
        let (plus, minus) = points[n..].split_at_mut(n * n);
        symmetric_points(&x, &root, gamma, plus, minus);
        let h = |chi: &[f64], b: usize| {
            let s: f64 = chi
                .iter()
                .enumerate()
                .map(|(r, v)| v * value(b * 97 + r))
                .sum();
            s.sin() + chi[b] * chi[b + 7]
        };
        let ys: Vec<f64> = points
            .chunks_exact(n)
            .flat_map(|chi| (0..m).map(move |b| h(chi, b)))
            .collect();
        let (mut x_mean, mut y_mean) = (vec![0.0; n], vec![0.0; m]);
        weighted_mean(&points, &set.wm, &mut x_mean);
        weighted_mean(&ys, &set.wm, &mut y_mean);
        let moments = CrossMoments {
            ys: &ys,
            y_mean: &y_mean,
            points: &points,
            x_mean: &x_mean,
            wc: &set.wc,
        };
        let mut scratch = vec![0.0; moments.scratch_len()];
        let (mut py, mut pxy) = (vec![0.0; m * m], vec![0.0; n * m]);
        moments.add_to(&mut py, &mut pxy, &mut scratch);
        let mut py_alone = vec![0.0; m * m];
        moments.add_py_to(&mut py_alone, &mut scratch);
        assert_eq!(py, py_alone, "P_y alone is the same sum");
        let structured = |w_gamma: f64| {
            let mut out = vec![0.0; n * m];
            add_symmetric_cross_moment(&mut out, n, &root, &ys, w_gamma);
            out
        };
        let largest = pxy.iter().fold(0.0_f64, |a, v| a.max(v.abs()));
        let error = |out: &[f64]| {
            out.iter()
                .zip(&pxy)
                .fold(0.0_f64, |a, (u, v)| a.max((u - v).abs()))
        };
        // Rounding of 57-term sums of entries up to ~10: 1e-12 relative to the largest entry
        // is a few thousand ulps, far below any structural error.
        let w_gamma = set.wc[1] * gamma;
        assert!(
            error(&structured(w_gamma)) < 1e-12 * largest,
            "{}",
            error(&structured(w_gamma))
        );
        assert!(error(&structured(-w_gamma)) > 0.5 * largest);
    }
}
