//! Static trim: for a pose ξ* = [p, 0, 0, ψ, q] at rest, the inputs F* with f(x*, F*) = 0,
//! i.e. u(ξ*, F*) = g(ξ*) (ξ̇ = 0 removes C ξ̇). u is linear in F, so F* solves
//! G(ξ*) F = g(ξ*) with G = ∂u/∂F. With more rotors than the wrench needs (a hexacopter)
//! the solutions form an affine set, and the trim is the one of least thrust: minimise
//! ½ |F|² subject to G F = g within the limits. The minimum-norm least-squares solution is
//! that minimiser whenever it is within the limits (for four rotors it is the only solution);
//! otherwise the quadratic programme is solved ([`crate::math::qp`]). A pose that cannot be
//! held (a residual left over) or that no inputs within the limits hold is an error naming
//! the input.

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
    /// The input map G(ξ*) has rank below 4 + n: the rotors do not actuate thrust and the
    /// three moments.
    #[error("infeasible trim: the input map is singular (rank {rank} of {needed})")]
    SingularInputMap {
        /// Rank of G(ξ*).
        rank: usize,
        /// The rank needed, 4 + n.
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
    let needed = 4 + layout.n_joints;
    if rank < needed {
        return Err(TrimError::SingularInputMap { rank, needed });
    }
    let f = svd
        .solve(&g, tol)
        .map_err(|_| TrimError::SingularInputMap { rank, needed })?;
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
    let mut f: Vec<f64> = f.iter().copied().collect();
    if let Some(err) = out_of_range(&f, limits) {
        // With a null space (rank below the inputs) other solutions exist: the least-thrust
        // one within the limits, if any. Otherwise the least-squares one's excess is the error.
        if rank == layout.nu() {
            return Err(err);
        }
        f = least_thrust_within_limits(&gmap, &g, limits, &svd, tol).ok_or(err)?;
    }
    let mut state = xi.clone();
    state.extend(std::iter::repeat_n(0.0, layout.nq()));
    let inputs = f;
    let mut xdot = vec![0.0; layout.nx()];
    model.derivative(&state, &inputs, &mut data, &mut xdot)?;
    let residual = xdot.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    Ok(Trim {
        state,
        inputs,
        residual,
    })
}

/// The first input beyond its limits, as the error, if any is.
pub(crate) fn out_of_range(f: &[f64], limits: &InputLimits) -> Option<TrimError> {
    let excess = |i: usize| (limits.lower[i] - f[i]).max(f[i] - limits.upper[i]);
    let i = (0..f.len()).find(|&i| excess(i) > 0.0)?;
    Some(TrimError::InputOutOfRange {
        input: limits.names[i].clone(),
        value: f[i],
        lower: limits.lower[i],
        upper: limits.upper[i],
        excess: excess(i),
    })
}

/// min ½ |F|² subject to G F = g, lower ≤ F ≤ upper, with the equalities on an orthonormal
/// basis of G's range (independent rows for the solver). The result is checked against the
/// balance to 1e-9 relative, as the least-squares trim is.
pub(crate) fn least_thrust_within_limits(
    gmap: &DMatrix<f64>,
    g: &DVector<f64>,
    limits: &InputLimits,
    svd: &nalgebra::SVD<f64, nalgebra::Dyn, nalgebra::Dyn>,
    tol: f64,
) -> Option<Vec<f64>> {
    let u = svd.u.as_ref()?;
    let keep: Vec<usize> = (0..svd.singular_values.len())
        .filter(|&i| svd.singular_values[i] > tol)
        .collect();
    let basis = u.select_columns(&keep).transpose();
    let e = &basis * gmap;
    let rhs: Vec<f64> = (&basis * g).iter().copied().collect();
    let n = gmap.ncols();
    let f = crate::math::qp::solve(&crate::math::qp::BoxQp {
        hessian_diagonal: &vec![1.0; n],
        linear: &vec![0.0; n],
        eq_matrix: &e,
        eq_rhs: &rhs,
        lower: &limits.lower,
        upper: &limits.upper,
    })
    .ok()?;
    let f = polish(gmap, g, limits, &f).unwrap_or(f);
    let residual = gmap * DVector::from_column_slice(&f) - g;
    (residual.amax() <= 1e-9 * g.amax().max(1.0)).then_some(f)
}

/// The interior-point solution made exact: the inputs it put on a limit (within 1e-6 of the
/// limits' span) are fixed there, and the others are the minimum-norm solution of the
/// balance that remains. None if that leaves a limit (then the solver's point stands).
fn polish(
    gmap: &DMatrix<f64>,
    g: &DVector<f64>,
    limits: &InputLimits,
    f: &[f64],
) -> Option<Vec<f64>> {
    let n = f.len();
    let mut out = f.to_vec();
    let mut free = Vec::new();
    for i in 0..n {
        let (lo, hi) = (limits.lower[i], limits.upper[i]);
        let near = 1e-6 * (hi - lo).abs().max(1.0);
        if (f[i] - lo).abs() < near {
            out[i] = lo;
        } else if (f[i] - hi).abs() < near {
            out[i] = hi;
        } else {
            free.push(i);
        }
    }
    let mut rhs = g.clone();
    for i in (0..n).filter(|i| !free.contains(i)) {
        rhs -= gmap.column(i) * out[i];
    }
    let sub = gmap.select_columns(&free);
    let svd = sub.svd(true, true);
    let tol = 1e-12 * svd.singular_values.max().max(f64::MIN_POSITIVE);
    let x = svd.solve(&rhs, tol).ok()?;
    for (k, &i) in free.iter().enumerate() {
        out[i] = x[k];
    }
    out_of_range(&out, limits).is_none().then_some(out)
}
