//! The rotor layout as one matrix, and what it can do.
//!
//! Every rotor pushes with thrust T_i along its unit axis a_i at its position r_i and reacts
//! on the base with σ_i c_i T_i about a_i, so the body wrench (force in the base frame, moment
//! about the base origin) is w = A T with the 6 × n_r allocation matrix
//!
//! A = [ a_1 … a_{n_r} ; r_1 × a_1 + σ_1 c_1 a_1 … ],
//!
//! the form of crocoddyl's floating-base thrusters and of PX4's control allocation. Its rank
//! says what the layout actuates: 4 (thrust and the three moments, a coplanar multirotor),
//! 5, or 6 (fully actuated: tilted rotors push sideways without tilting the base).
//!
//! [`Actuation::of`] also asks the question a rank cannot answer: with the rotors' thrust
//! limits, is the hover wrench an interior point of the attainable set (so that every
//! direction of thrust and moment can still be commanded), with all rotors and with each
//! single rotor stopped? A standard alternating hexacopter keeps rank 4 after losing a rotor
//! but cannot then hold yaw with positive thrusts; the check finds this.

use super::Vehicle;
use crate::math::qp::{self, BoxQp, QpError};
use nalgebra::{DMatrix, Vector3};

/// The wrench axes in the order of the allocation matrix's rows.
pub const WRENCH_AXES: [&str; 6] = ["Fx", "Fy", "Fz", "Mx", "My", "Mz"];

/// Rows of the wrench a hovering multirotor must command: thrust along the base Z and the
/// three moments.
pub const HOVER_ROWS: [usize; 4] = [2, 3, 4, 5];

impl Vehicle {
    /// The 6 × n_r allocation matrix A: body wrench [F; M] = A T, the force in the base frame
    /// and the moment about the base origin, per newton of each rotor's thrust.
    pub fn allocation_matrix(&self) -> DMatrix<f64> {
        let mut a = DMatrix::zeros(6, self.n_rotors());
        for (c, r) in self.rotors.iter().enumerate() {
            let m = r.moment_per_thrust();
            for k in 0..3 {
                a[(k, c)] = r.axis[k];
                a[(3 + k, c)] = m[k];
            }
        }
        a
    }

    /// The wrench that holds the vehicle level at rest with its joints at `q`: thrust m g along
    /// the base Z and the moment c × (m g ẑ) about the base origin (c the composite centre of
    /// mass), rows as [`WRENCH_AXES`].
    pub fn hover_wrench(&self, q: &[f64], gravity: f64) -> [f64; 6] {
        let cm = self.composite_mass(q);
        let f = Vector3::z() * (cm.mass * gravity);
        let m = cm.com.cross(&f);
        [f.x, f.y, f.z, m.x, m.y, m.z]
    }

    /// Joint angles of the vehicle's reference pose: zero, or the nearest limit.
    pub fn reference_joint_angles(&self) -> Vec<f64> {
        self.joints
            .iter()
            .map(|j| 0.0f64.clamp(j.limits.lower, j.limits.upper))
            .collect()
    }
}

/// Numerical rank of `m` (singular values above 1e-9 of the largest).
pub fn rank(m: &DMatrix<f64>) -> usize {
    let sv = m.clone().svd(false, false).singular_values;
    let tol = 1e-9 * sv.max().max(f64::MIN_POSITIVE);
    sv.iter().filter(|&&s| s > tol).count()
}

/// How far the hover wrench can move along each direction of thrust and moment.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct HoverMargins {
    /// For each of the rows in [`HOVER_ROWS`], the fraction (0..1) of a probe step — 10 % of
    /// the weight in thrust, 10 % of the weight times the rotor radius of gyration in moment —
    /// that the rotors can add (`[k][0]`) and take away (`[k][1]`) with the others held.
    pub fraction: [[f64; 2]; 4],
    /// The same for thrust, roll and pitch with the yaw moment left free (yaw given up);
    /// computed only when `fraction` leaves some direction without margin.
    pub fraction_yaw_free: Option<[[f64; 2]; 3]>,
}

impl HoverMargins {
    /// Every direction can be commanded (the hover wrench is interior to the attainable set).
    pub fn controllable(&self) -> bool {
        self.fraction.iter().flatten().all(|&f| f > MARGIN_FLOOR)
    }

    /// Thrust, roll and pitch can be commanded with the yaw moment left free.
    pub fn controllable_without_yaw(&self) -> bool {
        match &self.fraction_yaw_free {
            Some(f) => f.iter().flatten().all(|&f| f > MARGIN_FLOOR),
            None => self.controllable(),
        }
    }

    /// The hover wrench can be held at all.
    pub fn can_hover(&self) -> bool {
        self.fraction.iter().flatten().all(|&f| f >= 0.0)
    }
}

/// A fraction of the probe step this small counts as no margin: the interior-point solver's
/// tolerance (1e-10 in the programme's units) over a probe of order one is far below it.
const MARGIN_FLOOR: f64 = 1e-6;

/// What the layout actuates, and whether it survives a stopped rotor.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Actuation {
    /// Rank of A (4, 5 or 6 for a vehicle that loads).
    pub rank: usize,
    /// Rank of A's thrust and moment rows ([`HOVER_ROWS`]); below 4 the vehicle is refused.
    pub hover_rank: usize,
    /// Singular values of A, largest first.
    pub singular_values: Vec<f64>,
    /// An orthonormal basis of the wrenches A actuates (rows as [`WRENCH_AXES`]).
    pub directions: Vec<[f64; 6]>,
    /// Margins at hover with every rotor (None if the hover wrench is not attainable).
    pub hover: Option<HoverMargins>,
    /// Per rotor: the margins with that rotor stopped (None: it cannot hover without it).
    pub single_failure: Vec<(String, Option<HoverMargins>)>,
}

impl Actuation {
    /// The analysis of `vehicle` at its reference pose under `gravity`.
    pub fn of(vehicle: &Vehicle, gravity: f64) -> Self {
        let a = vehicle.allocation_matrix();
        let svd = a.clone().svd(true, false);
        let tol = 1e-9 * svd.singular_values.max().max(f64::MIN_POSITIVE);
        let u = svd.u.as_ref().expect("SVD computed with U");
        let mut order: Vec<usize> = (0..svd.singular_values.len()).collect();
        order.sort_by(|&i, &j| svd.singular_values[j].total_cmp(&svd.singular_values[i]));
        let directions = order
            .iter()
            .filter(|&&i| svd.singular_values[i] > tol)
            .map(|&i| std::array::from_fn(|k| clean(u[(k, i)])))
            .collect::<Vec<[f64; 6]>>();
        let hover_rank = rank(&a.select_rows(&HOVER_ROWS));
        let q = vehicle.reference_joint_angles();
        let wrench = vehicle.hover_wrench(&q, gravity);
        let (lo, hi) = thrust_bounds(vehicle);
        let hover = hover_margins(vehicle, &a, &wrench, &lo, &hi);
        let single_failure = (0..vehicle.n_rotors())
            .map(|i| {
                // A stopped rotor gives no thrust: its column leaves the programme.
                let (mut lo, mut hi) = (lo.clone(), hi.clone());
                lo.remove(i);
                hi.remove(i);
                let m = hover_margins(vehicle, &a.clone().remove_column(i), &wrench, &lo, &hi);
                (vehicle.rotors[i].name.clone(), m)
            })
            .collect();
        Self {
            rank: directions.len(),
            hover_rank,
            singular_values: order.iter().map(|&i| svd.singular_values[i]).collect(),
            directions,
            hover,
            single_failure,
        }
    }

    /// "under-actuated", "rank 5" or "fully actuated".
    pub fn class(&self) -> &'static str {
        match self.rank {
            6 => "fully actuated",
            5 => "rank 5",
            _ => "under-actuated",
        }
    }
}

/// Rounds entries that are zero but for rounding to zero, for printing a basis.
fn clean(v: f64) -> f64 {
    if v.abs() < 1e-12 {
        0.0
    } else {
        v
    }
}

/// The margins of the hover wrench with every rotor, at the reference pose (None: the
/// weight cannot be held level within the limits).
pub fn hover_margins_of(vehicle: &Vehicle, gravity: f64) -> Option<HoverMargins> {
    let a = vehicle.allocation_matrix();
    let wrench = vehicle.hover_wrench(&vehicle.reference_joint_angles(), gravity);
    let (lo, hi) = thrust_bounds(vehicle);
    hover_margins(vehicle, &a, &wrench, &lo, &hi)
}

/// Each rotor's thrust limits.
pub fn thrust_bounds(vehicle: &Vehicle) -> (Vec<f64>, Vec<f64>) {
    vehicle
        .rotors
        .iter()
        .map(|r| (r.thrust_min, r.thrust_max))
        .unzip()
}

/// The margins of the hover wrench `wrench` in the attainable set of `a` under the bounds:
/// for each hover row and sign, the largest s in [0, 1] with A T = wrench + s·probe·e_k for
/// some T in the bounds (the other rows of [`HOVER_ROWS`] held). None if `wrench` itself is
/// not attainable.
fn hover_margins(
    vehicle: &Vehicle,
    a: &DMatrix<f64>,
    wrench: &[f64; 6],
    lo: &[f64],
    hi: &[f64],
) -> Option<HoverMargins> {
    // Thrust along the base Z and the three moments are held; a lateral force (which only
    // tilted rotors make) is left free: the base tilts to take it up, as any multirotor does.
    let rows = HOVER_ROWS.to_vec();
    let weight = wrench[2].abs().max(1e-9);
    let gyration = (vehicle
        .rotors
        .iter()
        .map(|r| r.position.norm_squared())
        .sum::<f64>()
        / vehicle.n_rotors() as f64)
        .sqrt()
        .max(1e-3);
    let probe = |row: usize| 0.1 * weight * if row == 2 { 1.0 } else { gyration };
    let margins = |rows: &[usize], k: usize| -> Option<[f64; 2]> {
        let row = HOVER_ROWS[k];
        let mut out = [0.0; 2];
        for (side, sign) in [1.0, -1.0].into_iter().enumerate() {
            let mut dir = [0.0; 6];
            dir[row] = sign * probe(row);
            out[side] = largest_step(a, rows, wrench, &dir, lo, hi)?;
        }
        Some(out)
    };
    let mut fraction = [[0.0; 2]; 4];
    for (k, f) in fraction.iter_mut().enumerate() {
        *f = margins(&rows, k)?;
    }
    let mut m = HoverMargins {
        fraction,
        fraction_yaw_free: None,
    };
    if !m.controllable() {
        let yaw_free: Vec<usize> = rows.iter().copied().filter(|&r| r != 5).collect();
        let mut f = [[0.0; 2]; 3];
        for (k, fk) in f.iter_mut().enumerate() {
            *fk = margins(&yaw_free, k).unwrap_or([0.0; 2]);
        }
        m.fraction_yaw_free = Some(f);
    }
    Some(m)
}

/// The largest s in [0, 1] with A T = base + s·dir on `rows`, lo ≤ T ≤ hi (None if even s = 0
/// is out of reach): the linear programme of prioritised allocation.
pub fn largest_step(
    a: &DMatrix<f64>,
    rows: &[usize],
    base: &[f64; 6],
    dir: &[f64; 6],
    lo: &[f64],
    hi: &[f64],
) -> Option<f64> {
    let n = a.ncols();
    let mut e = DMatrix::zeros(rows.len(), n + 1);
    let mut rhs = vec![0.0; rows.len()];
    for (i, &r) in rows.iter().enumerate() {
        for c in 0..n {
            e[(i, c)] = a[(r, c)];
        }
        e[(i, n)] = -dir[r];
        rhs[i] = base[r];
    }
    let mut linear = vec![0.0; n + 1];
    linear[n] = -1.0;
    let (mut lower, mut upper) = (lo.to_vec(), hi.to_vec());
    lower.push(0.0);
    upper.push(1.0);
    match qp::solve(&BoxQp {
        hessian_diagonal: &vec![0.0; n + 1],
        linear: &linear,
        eq_matrix: &e,
        eq_rhs: &rhs,
        lower: &lower,
        upper: &upper,
    }) {
        Ok(x) => Some(x[n].clamp(0.0, 1.0)),
        Err(QpError::Infeasible) => None,
        Err(_) => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vehicle::{load_urdf, Spin};

    fn paper() -> Vehicle {
        load_urdf(&std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("urdf/muav.urdf")).unwrap()
    }

    #[test]
    fn the_quadcopter_matrix_is_the_papers_mixer() {
        let v = paper();
        let a = v.allocation_matrix();
        // Rows Fx, Fy are zero (every axis along the base Z); Fz is all ones; the moment rows
        // hold ±l in roll and pitch and the alternating ∓c in yaw (eq. 28's rows 3–6).
        assert!(a.rows(0, 2).amax() < 1e-15);
        assert!(a.row(2).iter().all(|&v| (v - 1.0).abs() < 1e-15));
        for (c, r) in v.rotors.iter().enumerate() {
            let yaw = r.spin.reaction_sign() * r.yaw_moment_coefficient;
            assert!((a[(5, c)] - yaw).abs() < 1e-15);
        }
        let act = Actuation::of(&v, 9.81);
        assert_eq!(
            (act.rank, act.hover_rank, act.class()),
            (4, 4, "under-actuated")
        );
        assert!(act.hover.as_ref().unwrap().controllable());
        // A quadcopter loses a direction with any rotor.
        for (name, m) in &act.single_failure {
            assert!(m.as_ref().is_none_or(|m| !m.controllable()), "{name}");
        }
    }

    #[test]
    fn one_spin_sense_leaves_yaw_unactuated() {
        let mut v = paper();
        for r in &mut v.rotors {
            r.spin = Spin::Ccw;
        }
        let a = v.allocation_matrix();
        assert_eq!(rank(&a.select_rows(&HOVER_ROWS)), 3);
    }
}
