//! The LQG prediction of the noise floor: the steady-state RMS of every state's control error
//! and estimation error that the linearized closed loop of plant, estimator and controller
//! reaches under the noise actually injected.
//!
//! Method. At the reference's equilibrium (x*, F*) the plant is linearized exactly (AD) and
//! discretized by zero-order hold at the estimator period h: δx⁺ = A_h δx + B_h δu. The
//! filter is the linear Kalman filter of its own model (the augmented [x; d; b] with the
//! disturbance and bias random walks), designed with its tuning Q*, R*: its gains L_k are the
//! periodic steady state of the Riccati recursion, with the sensors due at each tick of the
//! hyperperiod (multi-rate). The controller is the designed gain on [x̂ − x*; z] (and the
//! disturbance cancellation when offset-free), held between its updates. The injected noise
//! is the sensors' own (their physical variances, which may differ from R*) and the random
//! walk of the true sensor biases; the plant itself has no process noise.
//!
//! The closed loop over one tick is linear in s = [δx; b; x̂; z; u_prev] and the noise:
//! s⁺ = Φ_k s + Γ_k n. Its periodic steady-state covariance solves the discrete Lyapunov
//! equation of the hyperperiod's monodromy, Σ₀ = Φ_P Σ₀ Φ_Pᵀ + W_P (by doubling), and is
//! propagated through the phases; the RMS is the root of the variance averaged over them.
//! What it leaves out: saturation, the nonlinearity away from the reference, dropouts and the
//! transient from the initial state.

use crate::control::riccati::RiccatiError;
use nalgebra::{DMatrix, DVector};
use serde::Serialize;

/// The linear pieces of one closed loop, all at the estimator period h.
#[derive(Clone, Debug)]
pub struct LinearLoop {
    /// Plant: δp⁺ = a δp + b δu (np × np, np × nu). δp is the physical state δx (nx, the
    /// controller's and the filter's) or δx extended by actuator states (np > nx: lag,
    /// delayed commands), which the sensors do not see.
    pub a: DMatrix<f64>,
    /// Plant input matrix (np × nu).
    pub b: DMatrix<f64>,
    /// The filter's model: z⁺ = f z + g u, z = [x; d; b̂] (na), its process noise q (per
    /// tick).
    pub f: DMatrix<f64>,
    /// The filter model's input matrix (na × nu).
    pub g: DMatrix<f64>,
    /// The filter model's process noise covariance per tick (na × na).
    pub q: DMatrix<f64>,
    /// Per sensor: measurement Jacobians at the point, with respect to the filter state (h),
    /// to the plant state (c_x), to the true sensor biases (c_b, nb_true columns); the filter's
    /// R* and the true noise variances; its period in ticks. c_x has np columns.
    pub sensors: Vec<LinearSensor>,
    /// True sensor biases: random-walk variance per tick (nb_true), and the factor each keeps
    /// per tick (1 for a random walk, which has no stationary state; slightly below 1 for a
    /// first-order Gauss–Markov process), one per bias.
    pub bias_walk: Vec<f64>,
    /// The factor each true bias keeps per tick (nb_true).
    pub bias_decay: Vec<f64>,
    /// Controller: δu = −k_x x̂ − k_z z − k_d d̂ at every `control_ticks`-th tick;
    /// z⁺ = z + dt_c e_z x̂ (LQR-I).
    pub k_x: DMatrix<f64>,
    /// Gain on the integral state z (nu × integrated rows; no columns for LQR).
    pub k_z: DMatrix<f64>,
    /// Gain on the estimated disturbance d̂ (nu × disturbance states).
    pub k_d: DMatrix<f64>,
    /// Rows of x integrated by LQR-I (none for LQR).
    pub integrated: Vec<usize>,
    /// Ticks between controller updates.
    pub control_ticks: usize,
    /// s
    pub control_dt: f64,
    /// The estimated disturbance states' positions in z (for k_d).
    pub disturbance_states: std::ops::Range<usize>,
}

/// One sensor of a [`LinearLoop`].
#[derive(Clone, Debug)]
pub struct LinearSensor {
    /// Measurement Jacobian with respect to the filter state (rows × na).
    pub h: DMatrix<f64>,
    /// Measurement Jacobian with respect to the plant state (rows × np).
    pub c_x: DMatrix<f64>,
    /// Measurement Jacobian with respect to the true sensor biases (rows × nb_true).
    pub c_b: DMatrix<f64>,
    /// The filter's measurement noise variances R*, one per row.
    pub r_star: Vec<f64>,
    /// The true measurement noise variances, one per row.
    pub noise: Vec<f64>,
    /// The sensor's period in ticks.
    pub ticks: usize,
}

/// The predicted steady-state RMS of the control error δx and the estimation error x̂ − x,
/// per plant state channel (SI, radians).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct NoiseFloor {
    /// RMS of the control error δx per plant state channel.
    pub control_rms: Vec<f64>,
    /// RMS of the estimation error x̂ − x per plant state channel.
    pub estimation_rms: Vec<f64>,
    /// Ticks of the hyperperiod the statistics average over.
    pub hyperperiod: usize,
    /// Spectral radius of the closed loop over one hyperperiod.
    pub spectral_radius: f64,
}

/// Why the noise floor could not be predicted.
#[derive(Debug, thiserror::Error)]
pub enum LqgError {
    /// The doubling of the filter's Riccati map did not converge (step limit or non-finite).
    #[error("the filter's Riccati equation has no steady state ({iterations} doubling steps; its model is not detectable with these sensors)")]
    FilterNotSettling {
        /// Doubling steps taken.
        iterations: usize,
    },
    /// The innovation covariance, or a matrix the filter's Riccati map inverts, is singular.
    #[error("the innovation covariance is singular at phase {phase}")]
    Innovation {
        /// The phase of the hyperperiod where it failed.
        phase: usize,
    },
    /// The linearized closed loop is not stable over a hyperperiod (holds the spectral radius).
    #[error("the linearized closed loop is not stable (spectral radius {0:.6} over a hyperperiod): it has no noise floor")]
    Unstable(f64),
    /// A Riccati solve failed.
    #[error("{0}")]
    Riccati(#[from] RiccatiError),
    /// A matrix or vector of the linear loop has the wrong shape.
    #[error("the linear loop's {what} is {got_rows} × {got_cols}, expected {rows} × {cols}")]
    Dimension {
        /// Which piece.
        what: &'static str,
        /// Its rows.
        got_rows: usize,
        /// Its columns.
        got_cols: usize,
        /// The rows it must have.
        rows: usize,
        /// The columns it must have.
        cols: usize,
    },
    /// A period of the linear loop is zero ticks.
    #[error("the linear loop's {what} must be at least one tick")]
    ZeroPeriod {
        /// Which period.
        what: &'static str,
    },
    /// An index of the linear loop is outside the filter state.
    #[error("the linear loop's {what} ({index}) is outside the filter state (size {size})")]
    OutOfRange {
        /// Which index.
        what: &'static str,
        /// Its value.
        index: usize,
        /// The filter state's size na.
        size: usize,
    },
}

impl LinearLoop {
    /// Checks that the pieces fit together (every matrix's shape against the plant's, the
    /// filter's and the input's sizes, one decay factor per bias walk, periods of at least
    /// one tick), so that a loop assembled by hand is refused with the piece named instead
    /// of panicking inside the solve.
    pub fn check(&self) -> Result<(), LqgError> {
        let (np, nu, na) = (self.a.nrows(), self.b.ncols(), self.f.nrows());
        let (nb, nz, nxp) = (
            self.bias_walk.len(),
            self.integrated.len(),
            self.k_x.ncols(),
        );
        let nd = self.disturbance_states.len();
        let shape = |what: &'static str, m: &DMatrix<f64>, rows: usize, cols: usize| {
            if m.shape() == (rows, cols) {
                Ok(())
            } else {
                Err(LqgError::Dimension {
                    what,
                    got_rows: m.nrows(),
                    got_cols: m.ncols(),
                    rows,
                    cols,
                })
            }
        };
        let length = |what: &'static str, got: usize, expected: usize| {
            if got == expected {
                Ok(())
            } else {
                Err(LqgError::Dimension {
                    what,
                    got_rows: got,
                    got_cols: 1,
                    rows: expected,
                    cols: 1,
                })
            }
        };
        shape("plant matrix a", &self.a, np, np)?;
        shape("plant input matrix b", &self.b, np, nu)?;
        shape("filter model f", &self.f, na, na)?;
        shape("filter input matrix g", &self.g, na, nu)?;
        shape("filter process noise q", &self.q, na, na)?;
        // The controller sees the physical states: the leading rows of the plant's and of
        // the filter's state.
        shape("state gain k_x", &self.k_x, nu, nxp.min(np).min(na))?;
        shape("integral gain k_z", &self.k_z, nu, nz)?;
        if nd > 0 {
            shape("disturbance gain k_d", &self.k_d, nu, nd)?;
        }
        length("bias decay factors", self.bias_decay.len(), nb)?;
        for (what, index) in self
            .integrated
            .iter()
            .map(|&r| ("integrated row", r))
            .chain((nd > 0).then_some(("disturbance states' end", self.disturbance_states.end - 1)))
        {
            if index >= na {
                return Err(LqgError::OutOfRange {
                    what,
                    index,
                    size: na,
                });
            }
        }
        if self.control_ticks == 0 {
            return Err(LqgError::ZeroPeriod {
                what: "control period",
            });
        }
        for s in &self.sensors {
            let rows = s.h.nrows();
            shape("sensor Jacobian h", &s.h, rows, na)?;
            shape("sensor plant Jacobian c_x", &s.c_x, rows, np)?;
            shape("sensor bias Jacobian c_b", &s.c_b, rows, nb)?;
            length("sensor R*", s.r_star.len(), rows)?;
            length("sensor noise variances", s.noise.len(), rows)?;
            if s.ticks == 0 {
                return Err(LqgError::ZeroPeriod {
                    what: "sensor period",
                });
            }
        }
        Ok(())
    }
}

fn gcd(a: usize, b: usize) -> usize {
    if b == 0 {
        a
    } else {
        gcd(b, a % b)
    }
}

/// Ticks of the common period of the sensors and the controller.
pub fn hyperperiod(l: &LinearLoop) -> usize {
    l.sensors
        .iter()
        .map(|s| s.ticks)
        .chain([l.control_ticks])
        .fold(1, |p, t| p / gcd(p, t) * t)
}

/// The sensors due at phase k: stacked H, R*, and their rows' (sensor, row) origin.
fn due(l: &LinearLoop, phase: usize) -> Vec<usize> {
    (0..l.sensors.len())
        .filter(|&s| phase.is_multiple_of(l.sensors[s].ticks))
        .collect()
}

fn stack(blocks: &[&DMatrix<f64>], cols: usize) -> DMatrix<f64> {
    let rows: usize = blocks.iter().map(|b| b.nrows()).sum();
    let mut m = DMatrix::zeros(rows, cols);
    let mut r = 0;
    for b in blocks {
        m.view_mut((r, 0), (b.nrows(), cols)).copy_from(b);
        r += b.nrows();
    }
    m
}

/// A Riccati map in the form of the structure-preserving doubling algorithm,
/// X ↦ Aᵀ X (I + G X)⁻¹ A + H. The Kalman prior recursion P⁺ = F P (I + Hᵀ R⁻¹ H P)⁻¹ Fᵀ + Q
/// is (A, G, H) = (Fᵀ, Hᵀ R⁻¹ H, Q).
#[derive(Clone, Debug)]
struct RiccatiMap {
    a: DMatrix<f64>,
    g: DMatrix<f64>,
    h: DMatrix<f64>,
}

impl RiccatiMap {
    #[cfg(test)]
    fn apply(&self, x: &DMatrix<f64>) -> Option<DMatrix<f64>> {
        let n = x.nrows();
        let inner = (DMatrix::<f64>::identity(n, n) + &self.g * x).try_inverse()?;
        Some(self.a.transpose() * x * inner * &self.a + &self.h)
    }

    /// The map X ↦ next(self(X)) as one triplet (the doubling algorithm's step is this with
    /// next = self).
    fn then(&self, next: &RiccatiMap) -> Option<RiccatiMap> {
        let n = self.a.nrows();
        let w = (DMatrix::<f64>::identity(n, n) + &next.g * &self.h).try_inverse()?;
        let a = &self.a * &w * &next.a;
        let g = &self.g + &self.a * &w * &next.g * self.a.transpose();
        let v = (DMatrix::<f64>::identity(n, n) + &self.h * &next.g).try_inverse()?;
        let h = &next.h + next.a.transpose() * &v * &self.h * &next.a;
        Some(RiccatiMap {
            a,
            g: (&g + g.transpose()) * 0.5,
            h: (&h + h.transpose()) * 0.5,
        })
    }
}

/// The innovation data of phase k: stacked H, R* (empty when no sensor is due).
fn phase_measurement(l: &LinearLoop, phase: usize) -> (DMatrix<f64>, Vec<f64>) {
    let na = l.f.nrows();
    let sensors = due(l, phase);
    let hs: Vec<&DMatrix<f64>> = sensors.iter().map(|&s| &l.sensors[s].h).collect();
    let r: Vec<f64> = sensors
        .iter()
        .flat_map(|&s| l.sensors[s].r_star.iter().copied())
        .collect();
    (stack(&hs, na), r)
}

/// The periodic steady-state Kalman gains L_k (na × rows due at k) of the filter's model: the
/// prior at phase 0 is the fixed point of the hyperperiod's composed Riccati map, found by
/// the structure-preserving doubling algorithm (quadratic convergence, where iterating the
/// recursion converges as slowly as the filter's slowest mode); the other phases follow.
pub fn periodic_kalman_gains(l: &LinearLoop, period: usize) -> Result<Vec<DMatrix<f64>>, LqgError> {
    l.check()?;
    let na = l.f.nrows();
    let mut composed: Option<RiccatiMap> = None;
    for phase in 0..period {
        let (h, r) = phase_measurement(l, phase);
        let g = if r.is_empty() {
            DMatrix::zeros(na, na)
        } else {
            let rinv =
                DMatrix::from_diagonal(&DVector::from_iterator(r.len(), r.iter().map(|v| 1.0 / v)));
            h.transpose() * rinv * &h
        };
        let map = RiccatiMap {
            a: l.f.transpose(),
            g,
            h: l.q.clone(),
        };
        composed = Some(match composed {
            None => map,
            Some(c) => c.then(&map).ok_or(LqgError::Innovation { phase })?,
        });
    }
    let mut t = composed.ok_or(LqgError::Innovation { phase: 0 })?;
    let mut iterations = 0;
    loop {
        let next = t.then(&t).ok_or(LqgError::Innovation { phase: 0 })?;
        iterations += 1;
        let change = (&next.h - &t.h).amax() / next.h.amax().max(f64::MIN_POSITIVE);
        t = next;
        if change < 1e-14 || t.a.amax() < 1e-300 {
            break;
        }
        if iterations > 200 || t.h.iter().any(|v| !v.is_finite()) {
            return Err(LqgError::FilterNotSettling { iterations });
        }
    }
    let mut prior = t.h;
    let mut gains = Vec::with_capacity(period);
    for phase in 0..period {
        let (h, r) = phase_measurement(l, phase);
        let posterior = if r.is_empty() {
            gains.push(DMatrix::zeros(na, 0));
            prior.clone()
        } else {
            let pht = &prior * h.transpose();
            let s = &h * &pht + DMatrix::from_diagonal(&DVector::from_vec(r));
            let chol = s.cholesky().ok_or(LqgError::Innovation { phase })?;
            let k = chol.solve(&pht.transpose()).transpose();
            let post = &prior - &k * &h * &prior;
            gains.push(k);
            (&post + post.transpose()) * 0.5
        };
        let next = &l.f * posterior * l.f.transpose() + &l.q;
        prior = (&next + next.transpose()) * 0.5;
    }
    Ok(gains)
}

/// The closed loop of a [`LinearLoop`] over each tick of its hyperperiod, in the state
/// s = [δp; b; x̂; z; u_prev] (δp the plant's state, which may extend the physical δx by
/// actuator states) and the noise n = [v; w_b]: s⁺ = Φ_k s + Γ_k n.
#[derive(Clone, Debug)]
pub struct ClosedLoop {
    /// Per phase: Φ_k, the noise covariance Γ_k W Γ_kᵀ, and the estimate map
    /// x̂_k = M_k s + Mn_k n with the noise variances.
    phis: Vec<DMatrix<f64>>,
    noises: Vec<DMatrix<f64>>,
    est_maps: Vec<(DMatrix<f64>, DMatrix<f64>, Vec<f64>)>,
    /// Per phase: the command u_k = U_k s (what the controller outputs, held or new).
    commands: Vec<DMatrix<f64>>,
    /// ns × nu: where the plant's input enters s (the rows of δp).
    plant_input: DMatrix<f64>,
    /// The physical states (the leading rows of δp the controller and the filter see).
    physical: usize,
}

impl ClosedLoop {
    /// Builds the phases of `l` (the filter's periodic steady-state gains included).
    pub fn new(l: &LinearLoop) -> Result<Self, LqgError> {
        let gains = periodic_kalman_gains(l, hyperperiod(l))?;
        Self::with_gains(l, &gains)
    }

    /// Builds the phases of `l` with the filter's gains given (they depend on the filter's
    /// model and tuning only, not on the plant: loops that differ in the plant share them).
    pub fn with_gains(l: &LinearLoop, gains: &[DMatrix<f64>]) -> Result<Self, LqgError> {
        l.check()?;
        let np = l.a.nrows();
        let nxp = l.k_x.ncols();
        let nu = l.b.ncols();
        let na = l.f.nrows();
        let nb = l.bias_walk.len();
        let nz = l.integrated.len();
        let period = hyperperiod(l);
        if gains.len() != period {
            return Err(LqgError::Innovation { phase: gains.len() });
        }
        let (ox, ob, oa, oz, ou) = (0, np, np + nb, np + nb + na, np + nb + na + nz);
        let ns = ou + nu;
        let mut out = Self {
            phis: Vec::with_capacity(period),
            noises: Vec::with_capacity(period),
            est_maps: Vec::with_capacity(period),
            commands: Vec::with_capacity(period),
            plant_input: DMatrix::zeros(ns, nu),
            physical: nxp,
        };
        out.plant_input.view_mut((ox, 0), (np, nu)).copy_from(&l.b);
        for (phase, gain) in gains.iter().enumerate() {
            let sensors = due(l, phase);
            let pick = |f: &dyn Fn(&LinearSensor) -> &DMatrix<f64>, cols: usize| {
                stack(
                    &sensors
                        .iter()
                        .map(|&s| f(&l.sensors[s]))
                        .collect::<Vec<_>>(),
                    cols,
                )
            };
            let cx = pick(&|s| &s.c_x, np);
            let cb = pick(&|s| &s.c_b, nb);
            let h = pick(&|s| &s.h, na);
            let v: Vec<f64> = sensors
                .iter()
                .flat_map(|&s| l.sensors[s].noise.iter().copied())
                .collect();
            let nv = v.len();
            let nn = nv + nb;
            // x̂_k = M s + Mn n.
            let ilh = DMatrix::<f64>::identity(na, na) - gain * &h;
            let mut m = DMatrix::zeros(na, ns);
            m.view_mut((0, ox), (na, np)).copy_from(&(gain * &cx));
            m.view_mut((0, ob), (na, nb)).copy_from(&(gain * &cb));
            m.view_mut((0, oa), (na, na)).copy_from(&(&ilh * &l.f));
            m.view_mut((0, ou), (na, nu)).copy_from(&(&ilh * &l.g));
            let mut mn = DMatrix::zeros(na, nn);
            mn.view_mut((0, 0), (na, nv)).copy_from(gain);
            // u_k and z_{k+1}.
            let control = phase % l.control_ticks == 0;
            let (mut u_s, mut u_n) = (DMatrix::zeros(nu, ns), DMatrix::zeros(nu, nn));
            let (mut z_s, mut z_n) = (DMatrix::zeros(nz, ns), DMatrix::zeros(nz, nn));
            for i in 0..nz {
                z_s[(i, oz + i)] = 1.0;
            }
            if control {
                let mut kfull = DMatrix::zeros(nu, na);
                kfull.view_mut((0, 0), (nu, nxp)).copy_from(&l.k_x);
                let d = &l.disturbance_states;
                if !d.is_empty() {
                    kfull
                        .view_mut((0, d.start), (nu, d.len()))
                        .copy_from(&l.k_d);
                }
                u_s = -(&kfull * &m);
                u_n = -(&kfull * &mn);
                let kz = u_s.view((0, oz), (nu, nz)).into_owned() - &l.k_z;
                u_s.view_mut((0, oz), (nu, nz)).copy_from(&kz);
                for (i, &row) in l.integrated.iter().enumerate() {
                    for c in 0..ns {
                        z_s[(i, c)] += l.control_dt * m[(row, c)];
                    }
                    for c in 0..nn {
                        z_n[(i, c)] += l.control_dt * mn[(row, c)];
                    }
                }
            } else {
                for i in 0..nu {
                    u_s[(i, ou + i)] = 1.0;
                }
            }
            let mut phi = DMatrix::zeros(ns, ns);
            let mut gamma = DMatrix::zeros(ns, nn);
            let mut plant = &l.b * &u_s;
            let with_a = plant.view((0, ox), (np, np)).into_owned() + &l.a;
            plant.view_mut((0, ox), (np, np)).copy_from(&with_a);
            phi.view_mut((ox, 0), (np, ns)).copy_from(&plant);
            gamma.view_mut((ox, 0), (np, nn)).copy_from(&(&l.b * &u_n));
            for i in 0..nb {
                phi[(ob + i, ob + i)] = l.bias_decay[i];
                gamma[(ob + i, nv + i)] = 1.0;
            }
            phi.view_mut((oa, 0), (na, ns)).copy_from(&m);
            gamma.view_mut((oa, 0), (na, nn)).copy_from(&mn);
            phi.view_mut((oz, 0), (nz, ns)).copy_from(&z_s);
            gamma.view_mut((oz, 0), (nz, nn)).copy_from(&z_n);
            phi.view_mut((ou, 0), (nu, ns)).copy_from(&u_s);
            gamma.view_mut((ou, 0), (nu, nn)).copy_from(&u_n);
            let n_cov: Vec<f64> = v
                .iter()
                .copied()
                .chain(l.bias_walk.iter().copied())
                .collect();
            let w = &gamma
                * DMatrix::from_diagonal(&DVector::from_vec(n_cov.clone()))
                * gamma.transpose();
            out.phis.push(phi);
            out.noises.push(w);
            out.est_maps.push((m, mn, n_cov));
            out.commands.push(u_s);
        }
        Ok(out)
    }

    /// Ticks of the hyperperiod.
    pub fn period(&self) -> usize {
        self.phis.len()
    }

    /// The closed loop over one hyperperiod, Φ_{P−1} ⋯ Φ_0.
    pub fn monodromy(&self) -> DMatrix<f64> {
        let ns = self.plant_input.nrows();
        self.phis
            .iter()
            .fold(DMatrix::identity(ns, ns), |mono, phi| phi * mono)
    }

    /// For a single-rate loop (hyperperiod one tick): (Φ, the plant-input matrix, the command
    /// map U), the pieces of the loop transfer at the plant input.
    pub fn single_rate(&self) -> Option<(&DMatrix<f64>, &DMatrix<f64>, &DMatrix<f64>)> {
        (self.phis.len() == 1).then(|| (&self.phis[0], &self.plant_input, &self.commands[0]))
    }
}

/// The noise floor of `l` (see the module documentation).
pub fn noise_floor(l: &LinearLoop) -> Result<NoiseFloor, LqgError> {
    let cl = ClosedLoop::new(l)?;
    let nxp = cl.physical;
    let ns = cl.plant_input.nrows();
    let period = cl.period();
    // Monodromy and accumulated noise over one hyperperiod.
    let mut mono = DMatrix::<f64>::identity(ns, ns);
    let mut acc = DMatrix::<f64>::zeros(ns, ns);
    for (phi, w) in cl.phis.iter().zip(&cl.noises) {
        acc = phi * acc * phi.transpose() + w;
        mono = phi * mono;
    }
    // Doubling: Σ = Σ_j A^j W A^jᵀ with A the monodromy; ‖A^(2^i)‖^(1/2^i) estimates its
    // spectral radius (an eigen-decomposition of the monodromy is avoided: it is the slowest
    // and least robust step at this size). The series converges iff the radius is below 1.
    let mut sigma = acc.clone();
    let mut a = mono.clone();
    let mut rho = a.norm().max(f64::MIN_POSITIVE);
    let mut converged = false;
    for i in 0..64 {
        let next = &sigma + &a * &sigma * a.transpose();
        a = &a * &a;
        let norm = a.norm();
        if norm > 0.0 && norm.is_finite() {
            rho = norm.powf(1.0 / 2f64.powi(i + 1));
        }
        let done = (&next - &sigma).amax() <= 1e-15 * next.amax();
        sigma = next;
        if !sigma.amax().is_finite() || norm > 1e200 {
            break;
        }
        if done || norm < 1e-300 {
            converged = true;
            break;
        }
    }
    if !converged || rho >= 1.0 {
        return Err(LqgError::Unstable(rho));
    }
    // Propagate through the phases and average the output variances (δx is the leading
    // block of s).
    let (mut ctrl, mut est) = (vec![0.0; nxp], vec![0.0; nxp]);
    for (phase, phi) in cl.phis.iter().enumerate() {
        let (m, mn, n_cov) = &cl.est_maps[phase];
        for (i, c) in ctrl.iter_mut().enumerate() {
            *c += sigma[(i, i)];
        }
        // e = x̂ − δx = (M_x − E) s + Mn_x n.
        let mut e = m.view((0, 0), (nxp, ns)).into_owned();
        for i in 0..nxp {
            e[(i, i)] -= 1.0;
        }
        let en = mn.view((0, 0), (nxp, mn.ncols())).into_owned();
        let cov = &e * &sigma * e.transpose()
            + &en * DMatrix::from_diagonal(&DVector::from_vec(n_cov.clone())) * en.transpose();
        for (i, v) in est.iter_mut().enumerate() {
            *v += cov[(i, i)];
        }
        sigma = phi * &sigma * phi.transpose() + &cl.noises[phase];
    }
    let p = period as f64;
    Ok(NoiseFloor {
        control_rms: ctrl.iter().map(|v| (v / p).max(0.0).sqrt()).collect(),
        estimation_rms: est.iter().map(|v| (v / p).max(0.0).sqrt()).collect(),
        hyperperiod: period,
        spectral_radius: rho,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scalar_loop(a: f64, k: f64, q: f64, r: f64, noise: f64) -> LinearLoop {
        let m = |v: f64| DMatrix::from_element(1, 1, v);
        LinearLoop {
            a: m(a),
            b: m(1.0),
            f: m(a),
            g: m(1.0),
            q: m(q),
            sensors: vec![LinearSensor {
                h: m(1.0),
                c_x: m(1.0),
                c_b: DMatrix::zeros(1, 0),
                r_star: vec![r],
                noise: vec![noise],
                ticks: 1,
            }],
            bias_walk: vec![],
            bias_decay: vec![],
            k_x: m(k),
            k_z: DMatrix::zeros(1, 0),
            k_d: DMatrix::zeros(1, 0),
            integrated: vec![],
            control_ticks: 1,
            control_dt: 1.0,
            disturbance_states: 0..0,
        }
    }

    /// A single-rate filter's gain equals the one from the dual DARE (the prior P⁻ solves
    /// P = F (P − P Hᵀ (H P Hᵀ + R)⁻¹ H P) Fᵀ + Q).
    #[test]
    fn single_rate_gain_matches_the_dual_dare() {
        let l = scalar_loop(1.0, 0.5, 0.01, 0.1, 0.1);
        let gains = periodic_kalman_gains(&l, 1).unwrap();
        let sol = crate::control::riccati::solve_dare(
            &l.f.transpose(),
            &l.sensors[0].h.transpose(),
            &l.q,
            &DMatrix::from_element(1, 1, 0.1),
        )
        .unwrap();
        let p = sol.p[(0, 0)];
        let gain = p / (p + 0.1);
        assert!(
            (gains[0][(0, 0)] - gain).abs() < 1e-12,
            "{} vs {gain}",
            gains[0][(0, 0)]
        );
    }

    /// Closed form of the scalar loop x⁺ = a x − k x̂, x̂ = (1 − L) a_f x̂⁻ … reduced: with a
    /// filter that trusts the measurement completely (R* → 0, L = 1), x̂ = x + v and
    /// x⁺ = (a − k) x − k v, so Var x = k² σ² / (1 − (a − k)²) and the estimation error is v.
    #[test]
    fn a_filter_that_trusts_its_sensor_passes_the_noise_through_the_gain() {
        let (a, k, sigma2) = (1.0, 0.4, 0.01);
        let l = scalar_loop(a, k, 1.0, 1e-12, sigma2);
        let f = noise_floor(&l).unwrap();
        let expected = (k * k * sigma2 / (1.0 - (a - k) * (a - k))).sqrt();
        assert!(
            (f.control_rms[0] - expected).abs() < 1e-6 * expected,
            "{:?} vs {expected}",
            f
        );
        assert!(
            (f.estimation_rms[0] - sigma2.sqrt()).abs() < 1e-6,
            "{:?}",
            f
        );
    }

    /// The composed map is the composition of the two maps (checked on a random SPD point).
    #[test]
    fn a_composed_riccati_map_applies_both() {
        let n = 3;
        let m = |seed: usize| {
            DMatrix::from_fn(n, n, |i, j| {
                (((i * 7 + j * 3 + seed * 5) % 11) as f64 - 5.0) * 0.1
            })
        };
        let spd = |seed: usize| &m(seed) * m(seed).transpose() + DMatrix::identity(n, n) * 0.1;
        let t1 = RiccatiMap {
            a: m(1),
            g: spd(2),
            h: spd(3),
        };
        let t2 = RiccatiMap {
            a: m(4),
            g: spd(5),
            h: spd(6),
        };
        let x = spd(7);
        let direct = t2.apply(&t1.apply(&x).unwrap()).unwrap();
        let composed = t1.then(&t2).unwrap().apply(&x).unwrap();
        assert!(
            (&direct - &composed).amax() < 1e-10 * direct.amax(),
            "{direct} vs {composed}"
        );
    }

    /// A loop assembled by hand with a piece of the wrong size is refused, naming the piece,
    /// at both entries (the gains and the closed loop), instead of panicking in the solve.
    #[test]
    fn a_loop_whose_pieces_do_not_fit_is_refused_with_the_piece_named() {
        let ok = scalar_loop(1.0, 0.4, 1.0, 0.1, 0.01);
        assert!(ok.check().is_ok());
        // A true bias without its decay factor (the sensor sees it through c_b).
        let mut short = ok.clone();
        short.bias_walk = vec![1e-6];
        short.sensors[0].c_b = DMatrix::zeros(1, 1);
        let refused = |l: &LinearLoop, piece: &str| {
            for err in [
                noise_floor(l).err(),
                periodic_kalman_gains(l, 1).err(),
                ClosedLoop::with_gains(l, &[DMatrix::zeros(1, 1)]).err(),
            ] {
                let text = err.map(|e| e.to_string()).unwrap_or_default();
                assert!(text.contains(piece), "{piece}: {text:?}");
            }
        };
        refused(&short, "bias decay factors");
        let mut sensor = ok.clone();
        sensor.sensors[0].h = DMatrix::zeros(1, 2);
        refused(&sensor, "sensor Jacobian h");
        let mut noise = ok.clone();
        noise.sensors[0].noise = vec![];
        refused(&noise, "sensor noise variances");
        let mut gain = ok.clone();
        gain.k_z = DMatrix::zeros(1, 1);
        refused(&gain, "integral gain k_z");
        let mut row = ok.clone();
        row.integrated = vec![1];
        row.k_z = DMatrix::zeros(1, 1);
        refused(&row, "integrated row");
        let mut period = ok.clone();
        period.control_ticks = 0;
        refused(&period, "control period");
        let mut sensor_period = ok;
        sensor_period.sensors[0].ticks = 0;
        refused(&sensor_period, "sensor period");
    }

    /// An unstable loop has no floor.
    #[test]
    fn an_unstable_loop_is_refused() {
        let l = scalar_loop(1.5, 0.01, 1.0, 1e-12, 0.01);
        assert!(matches!(noise_floor(&l), Err(LqgError::Unstable(_))));
    }
}
