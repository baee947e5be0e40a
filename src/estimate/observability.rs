//! Which disturbance components a set of sensors can tell apart, from the observability of
//! the filter's linearized, augmented model at an equilibrium:
//!
//! ż = [[A, B_d, 0], [0, 0, 0], [0, 0, 0]] z,  y = [C_x, C_d, C_b] z,  z = [δx; d; b],
//!
//! with A = ∂f/∂x, B_d = ∂f/∂d = [0; B⁻¹ D] exact (f is affine in d), and C the sensors'
//! measurement Jacobians (central differences of their measurement models at the point).
//! Observability of (A, C) is controllability of (Aᵀ, Cᵀ), decided by the same staircase
//! the controller design uses ([`Controllability`]). Components are taken greedily in their
//! order (force x, y, z, torque x, y, z, joints): one that would make the augmented model
//! unobservable is left out, so that it cannot drift along a direction no measurement sees.
//! With the paper's sensors (position, yaw, joints) a horizontal force is indistinguishable
//! from a tilt (a constant tilt and the force that balances it produce no motion), so force x
//! and y are left out; an accelerometer measures the force directly.
//!
//! A payload mass state (see [`crate::model::PointPayload`]) is one more column of the
//! augmented model, ∂f/∂m at m = 0 (exact, by a dual number), kept in every subset: the
//! selection leaves out the disturbance components it would make indistinguishable (at
//! hover a payload's weight is a vertical force and the torques its arm gives).

use super::{disturbance_component_name, AugmentationConfig, EstimateError, FilterLayout};
use crate::control::linearize::{linearize, Controllability};
use crate::model::{Model, PointPayload};
use crate::sensor::Sensor;
use nalgebra::DMatrix;
use serde::Serialize;

/// The outcome of the selection.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct DisturbanceObservability {
    /// Components kept (indices of the component form), in order.
    pub observable: Vec<usize>,
    /// Components left out: with them the augmented model would not be observable.
    pub left_out: Vec<usize>,
    /// Their names, for reports.
    pub observable_names: Vec<String>,
    /// Names of the components left out, for reports.
    pub left_out_names: Vec<String>,
}

/// Why the analysis could not be made.
#[derive(Debug, thiserror::Error)]
pub enum ObservabilityError {
    /// The equilibrium could not be linearized.
    #[error("linearization: {0}")]
    Linearize(#[from] crate::control::linearize::LinearizeError),
    /// The model could not be evaluated at the equilibrium.
    #[error("model: {0}")]
    Model(#[from] crate::model::ModelError),
    /// An error of the estimation layer.
    #[error("{0}")]
    Estimate(#[from] EstimateError),
    /// The staircase rank test failed.
    #[error("rank test: {0}")]
    Rank(#[from] crate::control::riccati::RiccatiError),
    /// The plant state (with the payload mass, if it is a state) is not observable with the
    /// sensors.
    #[error("the plant state (with the payload mass, if it is a state) is not observable with these sensors (rank {rank} of {states})")]
    PlantUnobservable {
        /// Dimension of the observable subspace.
        rank: usize,
        /// The number of states tested.
        states: usize,
    },
}

/// Central-difference Jacobian of every sensor's measurement model at the filter state `z`
/// (step 1e-6 relative: truncation ~1e-12, far below the rank tolerance).
fn measurement_jacobian(
    layout: &mut FilterLayout,
    sensors: &mut [Box<dyn Sensor>],
    z: &[f64],
    inputs: &[f64],
) -> DMatrix<f64> {
    let n = z.len();
    let ny: usize = sensors.iter().map(|s| s.channels().len()).sum();
    let mut c = DMatrix::zeros(ny, n);
    let mut zz = z.to_vec();
    let mut row = 0;
    for (index, sensor) in sensors.iter_mut().enumerate() {
        let m = sensor.channels().len();
        let (mut hp, mut hm) = (vec![0.0; m], vec![0.0; m]);
        for col in 0..n {
            let h = 1e-6 * z[col].abs().max(1.0);
            zz[col] = z[col] + h;
            layout.predict_measurement(&zz, sensor.as_mut(), index, inputs, &mut hp);
            zz[col] = z[col] - h;
            layout.predict_measurement(&zz, sensor.as_mut(), index, inputs, &mut hm);
            zz[col] = z[col];
            for r in 0..m {
                c[(row + r, col)] = (hp[r] - hm[r]) / (2.0 * h);
            }
        }
        row += m;
    }
    c
}

/// Selects the observable disturbance components among `candidates` at the equilibrium
/// (x*, F*), for `sensors` with the sensor biases of `biases` estimated too, and the mass of
/// `payload` a state when given.
pub fn observable_disturbances(
    model: &Model,
    x_star: &[f64],
    f_star: &[f64],
    sensors: &mut [Box<dyn Sensor>],
    biases: &[(usize, Vec<f64>)],
    payload: Option<PointPayload>,
    candidates: &[usize],
) -> Result<DisturbanceObservability, ObservabilityError> {
    let l = model.layout();
    let (nx, nq) = (l.nx(), l.nq());
    // The full augmentation: every component, the payload mass, then the estimated biases.
    let full = AugmentationConfig {
        disturbance: (0..nq).map(|c| (c, 0.0)).collect(),
        payload: payload.map(|point| super::PayloadState {
            point,
            random_walk: 0.0,
        }),
        sensor_bias: biases.to_vec(),
    };
    let nb: usize = biases.iter().map(|(_, b)| b.len()).sum();
    let np = usize::from(payload.is_some());
    let mut layout = FilterLayout::new(&l, &full).unprojected();
    let mut z = x_star.to_vec();
    z.resize(nx + nq + np + nb, 0.0);
    let c_full = measurement_jacobian(&mut layout, sensors, &z, f_star);
    let lin = linearize(model, x_star, f_star)?;
    let mut bd = DMatrix::zeros(nq, nq);
    model.acceleration_disturbance_jacobian(&x_star[..nq], &mut model.data(), &mut bd)?;
    let payload_column = match &payload {
        Some(point) => Some(payload_mass_column(model, x_star, f_star, point)?),
        None => None,
    };
    // Column indices of the reduced system for a component subset.
    let observable = |set: &[usize]| -> Result<(usize, usize), ObservabilityError> {
        let n = nx + set.len() + np + nb;
        let mut a = DMatrix::zeros(n, n);
        a.view_mut((0, 0), (nx, nx)).copy_from(&lin.a);
        for (k, &comp) in set.iter().enumerate() {
            for r in 0..nq {
                a[(nq + r, nx + k)] = bd[(r, comp)];
            }
        }
        if let Some(column) = &payload_column {
            for (r, v) in column.iter().enumerate() {
                a[(nq + r, nx + set.len())] = *v;
            }
        }
        let cols: Vec<usize> = (0..nx)
            .chain(set.iter().map(|c| nx + c))
            .chain(nx + nq..nx + nq + np + nb)
            .collect();
        let c = DMatrix::from_fn(c_full.nrows(), n, |r, k| c_full[(r, cols[k])]);
        let o = Controllability::of(&a.transpose(), &c.transpose())?;
        Ok((o.rank, o.states))
    };
    let (rank, states) = observable(&[])?;
    if rank < states {
        return Err(ObservabilityError::PlantUnobservable { rank, states });
    }
    let mut kept = Vec::new();
    let mut left_out = Vec::new();
    for &c in candidates {
        let mut trial = kept.clone();
        trial.push(c);
        let (rank, states) = observable(&trial)?;
        if rank == states {
            kept = trial;
        } else {
            left_out.push(c);
        }
    }
    let names = |v: &[usize]| {
        v.iter()
            .map(|c| disturbance_component_name(&l, *c))
            .collect()
    };
    Ok(DisturbanceObservability {
        observable_names: names(&kept),
        left_out_names: names(&left_out),
        observable: kept,
        left_out,
    })
}

/// ∂ξ̈/∂m of a point payload's mass m at m = 0 and (x*, F*), exact (one evaluation with a
/// dual mass): the payload state's column of the augmented model.
pub fn payload_mass_column(
    model: &Model,
    x_star: &[f64],
    f_star: &[f64],
    point: &PointPayload,
) -> Result<Vec<f64>, crate::model::ModelError> {
    use num_dual::Dual64;
    let lift = |v: &[f64]| v.iter().map(|&a| Dual64::from_re(a)).collect::<Vec<_>>();
    let nq = model.layout().nq();
    let mut out = vec![Dual64::from_re(0.0); nq];
    model.accelerations_forced(
        &lift(x_star),
        &lift(f_star),
        crate::model::Forcing::NONE.with_payload(point, Dual64::from_re(0.0).derivative()),
        &mut model.data(),
        &mut out,
    )?;
    Ok(out.iter().map(|v| v.eps).collect())
}
