//! Static trim: for a pose ξ* = [p, 0, 0, ψ, q] at rest, the inputs F* with f(x*, F*) = 0,
//! i.e. u(ξ*, F*) = g(ξ*) (ξ̇ = 0 removes C ξ̇). u is linear in F, so F* solves
//! G(ξ*) F = g(ξ*) with G = ∂u/∂F, by least squares; a pose that cannot be held (a residual
//! left over) or that needs inputs beyond their limits is an error naming the input.

use crate::model::Model;
use crate::vehicle::state::StateLayout;
use nalgebra::{DMatrix, DVector};

pub use crate::vehicle::limits::InputLimits;

/// The equilibrium: state x*, inputs F* and the residual |f(x*, F*)|∞.
#[derive(Clone, Debug, PartialEq)]
pub struct Trim {
    /// The equilibrium state x* (at rest).
    pub state: Vec<f64>,
    /// The equilibrium inputs F*.
    pub inputs: Vec<f64>,
    /// The residual |f(x*, F*)|∞ at the trim.
    pub residual: f64,
}

/// Why a pose cannot be trimmed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TrimError {
    /// An input of the least-squares trim is outside its limits.
    #[error("infeasible trim: {input} needs {value:.6} but its limits are [{lower}, {upper}] ({excess:.6} beyond)")]
    InputOutOfRange {
        /// The input's name.
        input: String,
        /// The value the trim needs (N or N·m).
        value: f64,
        /// Its lower limit.
        lower: f64,
        /// Its upper limit.
        upper: f64,
        /// How far the value is beyond the limit.
        excess: f64,
    },
    /// The least-squares inputs leave an unbalanced generalized force on some coordinate.
    #[error("infeasible trim: the pose cannot be held level at rest (unbalanced generalized force {residual:.3e} on {channel})")]
    Unbalanced {
        /// The coordinate where the unbalanced force is largest.
        channel: String,
        /// That unbalanced generalized force (N or N·m).
        residual: f64,
    },
    /// The input map G(ξ*) has rank below the number of inputs.
    #[error("infeasible trim: the input map is singular (rank {rank} of {needed})")]
    SingularInputMap {
        /// Rank of G(ξ*).
        rank: usize,
        /// The number of inputs, 4 + n.
        needed: usize,
    },
    /// The pose has a different number of joint angles than the vehicle has joints.
    #[error("trim pose has {got} joint angles, the vehicle has {expected} joints")]
    Dimension {
        /// Joint angles given.
        got: usize,
        /// Joints of the vehicle.
        expected: usize,
    },
    /// An entry of the pose ξ* is not finite (holds its index).
    #[error("trim pose entry {0} is not finite")]
    NonFinite(usize),
    /// The model could not be evaluated at the trim.
    #[error("model evaluation failed: {0}")]
    Model(#[from] crate::model::ModelError),
}

/// Trims the vehicle at rest, level, at position `p` (m), yaw `psi` (rad) and joint angles `q`.
pub fn static_trim(
    model: &Model,
    limits: &InputLimits,
    p: [f64; 3],
    psi: f64,
    q: &[f64],
) -> Result<Trim, TrimError> {
    let layout: StateLayout = model.layout();
    if q.len() != layout.n_joints {
        return Err(TrimError::Dimension {
            got: q.len(),
            expected: layout.n_joints,
        });
    }
    let mut xi = vec![0.0; layout.nq()];
    xi[layout.position()].copy_from_slice(&p);
    xi[layout.yaw()] = psi;
    xi[layout.joints()].copy_from_slice(q);
    if let Some(i) = xi.iter().position(|v| !v.is_finite()) {
        return Err(TrimError::NonFinite(i));
    }
    let mut data = model.data::<f64>();
    let g = DVector::from_vec(model.gravity_vector(&xi, &mut data));
    let gmap: DMatrix<f64> = model.input_matrix(&xi);
    let svd = gmap.clone().svd(true, true);
    let tol = 1e-12 * svd.singular_values.max();
    let rank = svd.rank(tol);
    if rank < layout.nu() {
        return Err(TrimError::SingularInputMap {
            rank,
            needed: layout.nu(),
        });
    }
    let f = svd
        .solve(&g, tol)
        .map_err(|_| TrimError::SingularInputMap {
            rank,
            needed: layout.nu(),
        })?;
    let residual_vec = &gmap * &f - &g;
    // Relative tolerance: rounding of an O(50 N) balance is ~1e-14 N; 1e-9 relative leaves room
    // and still rejects any physically unbalanced pose.
    let scale = g.amax().max(1.0);
    if let Some((i, r)) = residual_vec
        .iter()
        .enumerate()
        .max_by(|a, b| a.1.abs().total_cmp(&b.1.abs()))
    {
        if r.abs() > 1e-9 * scale {
            return Err(TrimError::Unbalanced {
                channel: layout.channel_name(i),
                residual: *r,
            });
        }
    }
    for (i, &value) in f.iter().enumerate() {
        let (lo, hi) = (limits.lower[i], limits.upper[i]);
        if value < lo || value > hi {
            return Err(TrimError::InputOutOfRange {
                input: limits.names[i].clone(),
                value,
                lower: lo,
                upper: hi,
                excess: if value < lo { lo - value } else { value - hi },
            });
        }
    }
    let mut state = xi.clone();
    state.extend(std::iter::repeat_n(0.0, layout.nq()));
    let inputs: Vec<f64> = f.iter().copied().collect();
    let mut xdot = vec![0.0; layout.nx()];
    model.derivative(&state, &inputs, &mut data, &mut xdot)?;
    let residual = xdot.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    Ok(Trim {
        state,
        inputs,
        residual,
    })
}
