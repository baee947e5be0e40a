//! The unscented Kalman filter of paper eqs. (35)–(46), with the scaled symmetric set
//! (2n + 1 points) or the spherical simplex (n + 2 points), and a Cholesky or SVD square root.

use super::moments::{
    add_lower_moment, add_symmetric_cross_moment, subtract_gain_moment, weighted_mean, CrossMoments,
};
use super::sigma::{cholesky_lower_in_place, matrix_sqrt, symmetric_points, SigmaSet};
use super::{
    available_rows, check_measurement, kalman_gain, linear_update, Augmentation, Estimate,
    EstimateError, Estimator, EstimatorConfig, EstimatorKind, FilterLayout, Measurement,
    ProcessModel, SqrtMethod, UpdateInfo,
};
use crate::model::Model;
use nalgebra::{DMatrix, DVector};

/// The unscented Kalman filter (module documentation).
pub struct Ukf {
    process: ProcessModel,
    set: SigmaSet,
    sqrt: SqrtMethod,
    /// Q* of the whole filter state (the plant part, then the extra states' σ² dt).
    q: Vec<f64>,
    /// R* per sensor.
    r: Vec<Vec<f64>>,
    layout: FilterLayout,
    described: Augmentation,
    name: &'static str,
    /// Propagated sigma points (columns), reused between steps.
    chi: DMatrix<f64>,
    /// Scratch of the predicted covariance's sums: every point's Wᶜ (χ − x̄).
    weighted: Vec<f64>,
    /// Scaled symmetric set with a Cholesky root: factor with the passive states (position,
    /// sensor biases) last so that their sigma points are pure offsets, propagated for free
    /// (see `predict`).
    translation_shortcut: bool,
    /// Use the shortcut when propagating (off only in the test that checks it).
    skip_translations: bool,
    /// The factor's state order: the active states, then the passive ones.
    order: Vec<usize>,
    is_passive: Vec<bool>,
    passive_count: usize,
    /// Scratch of `passive_last_root`: the permuted P, factored in place (n × n).
    permuted: DMatrix<f64>,
    /// The root S of the last sigma points (n × n): with the translation shortcut the
    /// passive-last root, rows in state order.
    root: DMatrix<f64>,
}

impl Ukf {
    /// The filter of `config` on `model`; `sensor_names` name the sensor-bias states in
    /// reports. Errors when the sigma-point set cannot be built.
    pub fn new(
        model: &Model,
        config: &EstimatorConfig,
        sensor_names: &[&str],
    ) -> Result<Self, EstimateError> {
        let layout = FilterLayout::new(&model.layout(), &config.augmentation);
        let n = layout.n;
        let (set, name) = match config.kind {
            EstimatorKind::UkfSimplex => (
                SigmaSet::spherical_simplex(n, config.simplex_w0),
                "ukf-simplex",
            ),
            _ => (
                SigmaSet::scaled_symmetric(n, config.alpha, config.beta, config.kappa),
                match config.sqrt {
                    SqrtMethod::Cholesky => "ukf-cholesky",
                    SqrtMethod::Svd => "ukf-svd",
                },
            ),
        };
        let set = set?;
        let points = set.len();
        let passive = layout.passive();
        let mut is_passive = vec![false; n];
        for &i in &passive {
            is_passive[i] = true;
        }
        let order: Vec<usize> = (0..n)
            .filter(|i| !is_passive[*i])
            .chain(passive.iter().copied())
            .collect();
        let mut q = config.process_noise.clone();
        q.extend(config.augmentation.process_noise(config.dt));
        Ok(Self {
            process: ProcessModel::augmented(model, config.dt, &config.augmentation),
            set,
            sqrt: config.sqrt,
            q,
            r: config.measurement_noise.clone(),
            described: config.augmentation.describe(&model.layout(), sensor_names),
            layout,
            name,
            chi: DMatrix::zeros(n, points),
            weighted: vec![0.0; n * points],
            translation_shortcut: config.kind == EstimatorKind::Ukf
                && config.sqrt == SqrtMethod::Cholesky,
            skip_translations: true,
            passive_count: passive.len(),
            order,
            is_passive,
            permuted: DMatrix::zeros(n, n),
            root: DMatrix::zeros(n, n),
        })
    }

    /// Lower Cholesky factor of P with the passive states ordered last, rows put back in
    /// state order, into `self.root`: S Sᵀ = P and its last columns are non-zero only in the
    /// passive rows. The permuted P's lower triangle is gathered into scratch (whose strict
    /// upper triangle stays zero) and factored in place with nalgebra's operations per entry,
    /// so S is `pp.cholesky().l()` of the permuted P (rows scattered back) to the bit, without
    /// allocating. Err: the failing state.
    fn passive_last_root(&mut self, p: &DMatrix<f64>) -> Result<(), usize> {
        let n = p.nrows();
        let order = &self.order;
        let (ps, work) = (p.as_slice(), self.permuted.as_mut_slice());
        // Column k of the permuted P, lower part: P(order[i], order[k]) for i ≥ k, at k n + i.
        for (k, &ok) in order.iter().enumerate() {
            let column = &ps[ok * n..(ok + 1) * n];
            for (w, &oi) in work[k * n + k..(k + 1) * n].iter_mut().zip(&order[k..]) {
                *w = column[oi];
            }
        }
        cholesky_lower_in_place(work, n).map_err(|i| order[i])?;
        let (l, s) = (self.permuted.as_slice(), self.root.as_mut_slice());
        // Column c of S is column c of L (zeros above its diagonal) with row i at order[i].
        for (l_c, s_c) in l.chunks_exact(n).zip(s.chunks_exact_mut(n)) {
            for (&v, &oi) in l_c.iter().zip(order) {
                s_c[oi] = v;
            }
        }
        Ok(())
    }

    /// Sigma points of (x, P) into `self.chi` (eqs. 35 and 39).
    fn generate(
        &mut self,
        estimate: &Estimate,
        what: &'static str,
        time: f64,
    ) -> Result<(), EstimateError> {
        let not_pd = |pivot| EstimateError::NotPositiveDefinite { time, what, pivot };
        if self.translation_shortcut {
            self.passive_last_root(&estimate.p).map_err(not_pd)?;
        } else {
            self.root = matrix_sqrt(&estimate.p, self.sqrt).map_err(not_pd)?;
        }
        let s = &self.root;
        let n = estimate.x.len();
        match self.set.symmetric_gamma {
            // χ₀ = x, χ_{1+j} = x + γ S_j, χ_{1+n+j} = x − γ S_j.
            Some(gamma) if self.chi.ncols() == 2 * n + 1 => {
                self.chi.column_mut(0).copy_from(&estimate.x);
                let (plus, minus) = self.chi.as_mut_slice()[n..].split_at_mut(n * n);
                symmetric_points(estimate.x.as_slice(), s.as_slice(), gamma, plus, minus);
            }
            _ => {
                self.chi.gemm(1.0, s, &self.set.points, 0.0);
                for mut c in self.chi.column_iter_mut() {
                    c += &estimate.x;
                }
            }
        }
        Ok(())
    }

    /// Weighted mean of the columns of `m`.
    fn mean(&self, m: &DMatrix<f64>) -> DVector<f64> {
        let mut mean = DVector::zeros(m.nrows());
        weighted_mean(m.as_slice(), &self.set.wm, mean.as_mut_slice());
        mean
    }
}

impl Estimator for Ukf {
    fn checks_own_covariance(&self) -> bool {
        true
    }
    fn name(&self) -> &str {
        self.name
    }

    fn period(&self) -> f64 {
        self.process.dt
    }

    fn augmentation(&self) -> Augmentation {
        self.described.clone()
    }

    /// Eqs. (36)–(38) with Q* added: χ'ᵢ = F(χᵢ, u), x⁻ = Σ Wᵐ χ'ᵢ, P⁻ = Σ Wᶜ (χ' − x⁻)(χ' − x⁻)ᵀ + Q*.
    fn predict(
        &mut self,
        estimate: Estimate,
        inputs: &[f64],
        time: f64,
    ) -> Result<Estimate, EstimateError> {
        self.generate(&estimate, "P (prediction sigma points)", time)?;
        let n = estimate.x.len();
        // The dynamics do not depend on the position (uniform gravity) nor on the sensor
        // biases: a sigma point that differs from the centre only in these passive states
        // propagates to the propagated centre plus that offset. With the passive-last factor
        // these are the last columns of S, points 1 + j and 1 + n + j for j = n − np … n − 1:
        // for the paper's filter 6 of 33 propagations saved, exactly.
        let np = self.passive_count;
        let translations: Vec<usize> =
            if self.translation_shortcut && self.skip_translations && self.chi.ncols() == 2 * n + 1
            {
                (n - np..n).flat_map(|j| [1 + j, 1 + n + j]).collect()
            } else {
                Vec::new()
            };
        let centre_before: Vec<f64> = self.chi.column(0).iter().copied().collect();
        let propagated: Vec<usize> = (0..self.chi.ncols())
            .filter(|i| !translations.contains(i))
            .collect();
        self.process
            .propagate_columns(&mut self.chi, &propagated, inputs, time)?;
        for &i in &translations {
            for (r, before) in centre_before.iter().enumerate() {
                let offset = if self.is_passive[r] {
                    self.chi[(r, i)] - before
                } else {
                    0.0
                };
                self.chi[(r, i)] = self.chi[(r, 0)] + offset;
            }
        }
        let x = self.mean(&self.chi);
        let mut p = DMatrix::from_diagonal(&DVector::from_column_slice(&self.q));
        // Lower triangle of Σ Wᶜ d dᵀ.
        add_lower_moment(
            p.as_mut_slice(),
            self.chi.as_slice(),
            x.as_slice(),
            &self.set.wc,
            &mut self.weighted,
        );
        for r in 0..n {
            for c in r + 1..n {
                p[(r, c)] = p[(c, r)];
            }
        }
        if x.iter().any(|v| !v.is_finite()) {
            return Err(EstimateError::NonFinite { time });
        }
        Ok(Estimate { x, p })
    }

    /// Eqs. (39)–(45) on the available channels. For a selection (the paper's sensors) the
    /// covariance is updated in Joseph form (module doc); otherwise by eq. (46),
    /// P = P⁻ − K P_y Kᵀ, computed as P⁻ − P_xy Kᵀ (exactly symmetric).
    fn update(
        &mut self,
        estimate: Estimate,
        measurement: Measurement,
        time: f64,
    ) -> Result<(Estimate, UpdateInfo), EstimateError> {
        check_measurement(&measurement, &self.r)?;
        let y = measurement.y;
        if let Some(selection) = measurement.sensor.selection() {
            let rows = available_rows(selection, y);
            // A selection is linear, h(x) = H x, and the sigma points reproduce the mean and
            // P exactly, so eqs. (40)–(46) give ȳ = H x̄, P_y = H P Hᵀ + R*, P_xy = P Hᵀ: the
            // closed form is the same update without the 2n + 1 points (and their rounding).
            let mut estimate = estimate;
            let info = linear_update(&mut estimate, &rows, y, &self.r[measurement.index], time)?;
            return Ok((estimate, info));
        }
        let rows: Vec<usize> = (0..y.len()).filter(|r| y[*r].is_finite()).collect();
        let m = rows.len();
        if m == 0 {
            return Ok((estimate, UpdateInfo::NONE));
        }
        self.generate(&estimate, "P⁻ (update sigma points)", time)?;
        let npts = self.chi.ncols();
        // Eq. (40): ŷᵢ = h(χᵢ).
        let mut full = DMatrix::zeros(y.len(), npts);
        self.layout.predict_measurements(
            &self.chi,
            measurement.sensor,
            measurement.index,
            measurement.inputs,
            &mut full,
        );
        let ys = if m == y.len() {
            full
        } else {
            DMatrix::from_fn(m, npts, |a, i| full[(rows[a], i)])
        };
        let y_mean = self.mean(&ys);
        let n = estimate.x.len();
        // P_y = Σ Wᶜ (ŷᵢ − ȳ)(ŷᵢ − ȳ)ᵀ, P_xy = Σ Wᶜ (χᵢ − x̄)(ŷᵢ − ȳ)ᵀ (no temporaries); for
        // the scaled symmetric set P_xy = W γ Σ_j S_j (ŷ_{1+j} − ŷ_{1+n+j})ᵀ, the same sum
        // in exact arithmetic (`add_symmetric_cross_moment`).
        let mut py = DMatrix::zeros(m, m);
        let mut pxy = DMatrix::zeros(n, m);
        let symmetric = self.set.symmetric_gamma.filter(|_| npts == 2 * n + 1);
        let x_mean = match symmetric {
            Some(_) => DVector::zeros(0),
            None => self.mean(&self.chi),
        };
        let moments = CrossMoments {
            ys: ys.as_slice(),
            y_mean: y_mean.as_slice(),
            points: self.chi.as_slice(),
            x_mean: x_mean.as_slice(),
            wc: &self.set.wc,
        };
        let mut scratch = vec![0.0; moments.scratch_len()];
        match symmetric {
            Some(gamma) => {
                moments.add_py_to(py.as_mut_slice(), &mut scratch);
                let w_gamma = self.set.wc[1] * gamma;
                let (root, ys) = (self.root.as_slice(), ys.as_slice());
                add_symmetric_cross_moment(pxy.as_mut_slice(), n, root, ys, w_gamma);
            }
            None => moments.add_to(py.as_mut_slice(), pxy.as_mut_slice(), &mut scratch),
        }
        let r_star = &self.r[measurement.index];
        for (c, &r) in rows.iter().enumerate() {
            py[(c, c)] += r_star[r];
        }
        let nu = DVector::from_fn(m, |c, _| y[rows[c]] - y_mean[c]);
        // Eq. (44): K = P_xy P_y⁻¹; eq. (46).
        let (k, nis) = kalman_gain(py, &pxy, &nu, time)?;
        let x = &estimate.x + &k * &nu;
        let mut p = estimate.p;
        subtract_gain_moment(p.as_mut_slice(), n, pxy.as_slice(), k.as_slice());
        if x.iter().any(|v| !v.is_finite()) {
            return Err(EstimateError::NonFinite { time });
        }
        Ok((Estimate { x, p }, UpdateInfo { nis, channels: m }))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vehicle::load_urdf;

    /// The paper's UKF (Cholesky root, α = 1, β = 2, κ = 0) with its Q* and R*.
    fn paper_config(model: &Model) -> EstimatorConfig {
        let l = model.layout();
        EstimatorConfig {
            kind: EstimatorKind::Ukf,
            sqrt: SqrtMethod::Cholesky,
            alpha: 1.0,
            beta: 2.0,
            kappa: 0.0,
            simplex_w0: 0.0,
            process_noise: crate::estimate::paper_process_noise(l.nx()),
            measurement_noise: vec![crate::sensor::pose::paper_measurement_noise(&l)],
            dt: 0.01,
            augmentation: Default::default(),
        }
    }

    /// The translation shortcut gives the prediction of the full propagation to rounding.
    #[test]
    fn translation_shortcut_equals_full_propagation() {
        let v = load_urdf(&std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("urdf/muav.urdf"))
            .unwrap();
        let model = Model::new(&v, 9.81);
        let nx = model.layout().nx();
        let cfg = paper_config(&model);
        let x = DVector::from_vec(vec![
            0.3, -0.2, 1.5, 0.1, -0.05, 0.4, 0.2, 1.0, 0.5, -0.3, 0.2, 0.3, -0.2, 0.4, 1.0, -0.8,
        ]);
        let a = DMatrix::from_fn(nx, nx, |i, j| (((i * 7 + j * 3) % 11) as f64 - 5.0) * 1e-3);
        let p = &a * a.transpose() + DMatrix::<f64>::identity(nx, nx) * 1e-4;
        let u = [11.0, 12.0, 11.5, 12.2, 0.1, 0.2];
        let mut fast = Ukf::new(&model, &cfg, &[]).unwrap();
        let mut full = Ukf::new(&model, &cfg, &[]).unwrap();
        full.skip_translations = false;
        let ef = fast
            .predict(
                Estimate {
                    x: x.clone(),
                    p: p.clone(),
                },
                &u,
                0.0,
            )
            .unwrap();
        let eu = full.predict(Estimate { x, p }, &u, 0.0).unwrap();
        assert!((&ef.x - &eu.x).amax() < 1e-13, "{}", (&ef.x - &eu.x).amax());
        assert!((&ef.p - &eu.p).amax() < 1e-15 + 1e-12 * eu.p.amax());
    }

    /// The in-place passive-last root is nalgebra's Cholesky factor of the permuted P with
    /// its rows put back, to the bit (the paper's filter and one with disturbance and bias
    /// states, where the passive states are not the last ones), and an indefinite P fails.
    #[test]
    fn passive_last_root_is_nalgebras_factor_of_the_permuted_p_to_the_bit() {
        let v = load_urdf(&std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("urdf/muav.urdf"))
            .unwrap();
        let model = Model::new(&v, 9.81);
        let mut augmented = paper_config(&model);
        augmented.augmentation = crate::estimate::AugmentationConfig {
            disturbance: (0..model.layout().nq()).map(|c| (c, 1e-3)).collect(),
            payload: None,
            sensor_bias: vec![(1, vec![1e-4; 3])],
        };
        for cfg in [paper_config(&model), augmented] {
            let mut ukf = Ukf::new(&model, &cfg, &["pose", "bias"]).unwrap();
            let n = ukf.layout.n;
            let a = DMatrix::from_fn(n, n, |i, j| (((i * 7 + j * 3) % 11) as f64 - 5.0) * 1e-3);
            let p = &a * a.transpose() + DMatrix::<f64>::identity(n, n) * 1e-4;
            let order = ukf.order.clone();
            let l = DMatrix::from_fn(n, n, |r, c| p[(order[r], order[c])])
                .cholesky()
                .unwrap()
                .l();
            let mut expected = DMatrix::zeros(n, n);
            for (r, &orig) in order.iter().enumerate() {
                expected.row_mut(orig).copy_from(&l.row(r));
            }
            ukf.passive_last_root(&p).unwrap();
            let bits = |m: &DMatrix<f64>| m.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&ukf.root), bits(&expected), "n = {n}");
            assert_ne!(order, (0..n).collect::<Vec<_>>(), "the passive states move");
            let mut indefinite = p.clone();
            indefinite[(order[3], order[3])] = -1.0;
            assert_eq!(ukf.passive_last_root(&indefinite), Err(order[3]));
        }
    }

    /// The pose sensor without its selection: the filter must update it through the sigma
    /// points (eqs. 40–46), the algorithm the closed form replaces.
    struct Opaque(crate::sensor::pose::PoseSensor);

    impl crate::sensor::Sensor for Opaque {
        fn name(&self) -> &str {
            "opaque pose"
        }
        fn channels(&self) -> &[crate::sensor::Channel] {
            self.0.channels()
        }
        fn period(&self) -> f64 {
            self.0.period()
        }
        fn noise_variance(&self) -> &[f64] {
            self.0.noise_variance()
        }
        fn sample(&mut self, truth: &crate::sensor::PlantSample, y: &mut [f64]) {
            self.0.sample(truth, y)
        }
        fn predict(&mut self, x: &[f64], c: &crate::sensor::MeasurementContext, y: &mut [f64]) {
            self.0.predict(x, c, y)
        }
    }

    /// For a linear sensor the closed-form update and the sigma-point update are the same
    /// update: equal to rounding (a few ulps of x and of P's largest entry), with a lost
    /// channel too. And the closed form does not depend on the sigma points at all.
    #[test]
    fn the_closed_form_linear_update_is_the_sigma_point_update() {
        let v = load_urdf(&std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("urdf/muav.urdf"))
            .unwrap();
        let model = Model::new(&v, 9.81);
        let l = model.layout();
        let nx = l.nx();
        let r = crate::sensor::pose::paper_measurement_noise(&l);
        let mut cfg = paper_config(&model);
        let x = DVector::from_fn(nx, |i, _| 0.1 * (i as f64 + 0.5).cos());
        let a = DMatrix::from_fn(nx, nx, |i, j| (((i * 7 + j * 3) % 11) as f64 - 5.0) * 1e-3);
        let p = &a * a.transpose() + DMatrix::<f64>::identity(nx, nx) * 1e-4;
        let u = [11.0, 12.0, 11.5, 12.2, 0.1, 0.2];
        let pose = || crate::sensor::pose::PoseSensor::new(&l, 0.01, &r, 0.0, 1);
        for (sqrt, alpha) in [(SqrtMethod::Cholesky, 1.0), (SqrtMethod::Svd, 0.5)] {
            cfg.sqrt = sqrt;
            cfg.alpha = alpha;
            let mut y: Vec<f64> = crate::sensor::pose::pose_channels(&l)
                .iter()
                .map(|&i| x[i] + 0.02)
                .collect();
            for lost in [None, Some(2)] {
                if let Some(c) = lost {
                    y[c] = f64::NAN;
                }
                let mut closed = Ukf::new(&model, &cfg, &[]).unwrap();
                let mut sigma = Ukf::new(&model, &cfg, &[]).unwrap();
                let (mut s1, mut s2) = (pose(), Opaque(pose()));
                let e = || Estimate {
                    x: x.clone(),
                    p: p.clone(),
                };
                let m1 = Measurement {
                    index: 0,
                    sensor: &mut s1,
                    y: &y,
                    inputs: &u,
                };
                let m2 = Measurement {
                    index: 0,
                    sensor: &mut s2,
                    y: &y,
                    inputs: &u,
                };
                let (a, ia) = closed.update(e(), m1, 0.0).unwrap();
                let (b, ib) = sigma.update(e(), m2, 0.0).unwrap();
                assert_eq!(ia.channels, ib.channels);
                assert!(
                    (ia.nis - ib.nis).abs() < 1e-10 * ib.nis,
                    "{} {}",
                    ia.nis,
                    ib.nis
                );
                let dx = (&a.x - &b.x).amax();
                let dp = (&a.p - &b.p).amax();
                assert!(
                    dx < 1e-14 * b.x.amax().max(1.0),
                    "x moved {dx:e} ({sqrt:?})"
                );
                assert!(dp < 1e-13 * b.p.amax(), "P moved {dp:e} ({sqrt:?})");
                // The closed form is exactly the shared linear update.
                let mut direct = e();
                let rows = available_rows(&crate::sensor::pose::pose_channels(&l), &y);
                linear_update(&mut direct, &rows, &y, &r, 0.0).unwrap();
                assert_eq!(direct.x, a.x);
                assert_eq!(direct.p, a.p);
            }
        }
    }
}
