//! The parametric diagnosis: which few parameters, changed, explain the residual. Greedy
//! forward selection over the URDF's parameters p (`parameters`): at each step the candidate
//! whose joint refit with those already chosen lowers the residual most is refitted by
//! Gauss–Newton (π is quadratic in a centre of mass) and kept if its change is both
//! significant (beyond 3σ) and material (beyond the parameter's floor, `parameters::floor`),
//! and the body stays physical. A sparse explanation is what a user can act on; when none
//! reaches the full fit's residual, the report says so.

use super::fit::{least_squares, Stack};
use super::parameters::{body_is_physical, floor, jacobian, physical_of, standard_of};
use crate::model::regressor::BODY_PARAMETERS;
use crate::vehicle::Vehicle;
use nalgebra::{DMatrix, DVector};

/// The most parameters a diagnosis names.
pub const MAX_FINDINGS: usize = 6;
/// Gauss–Newton iterations per refit.
const ITERATIONS: usize = 4;

/// The result of the search.
#[derive(Clone, Debug)]
pub struct Search {
    /// The chosen parameters (indices into p), in the order chosen.
    pub chosen: Vec<usize>,
    /// p after the refit.
    pub estimate: Vec<f64>,
    /// The chosen parameters' standard errors (same order).
    pub sigma: Vec<f64>,
    /// Residual RMS before and after.
    pub rms_before: f64,
    /// After the chosen corrections.
    pub rms_after: f64,
    /// Candidates the data cannot tell from a chosen one, per choice.
    pub rivals: Vec<Vec<usize>>,
}

/// The columns W Y ∂π/∂p of the parameters `set` at p.
fn columns(stack: &Stack, p: &[f64], bodies: usize, set: &[usize]) -> DMatrix<f64> {
    let g = jacobian(p, bodies);
    let mut sub = DMatrix::zeros(g.nrows(), set.len());
    for (c, &j) in set.iter().enumerate() {
        sub.set_column(c, &g.column(j));
    }
    &stack.a * sub
}

/// Gauss–Newton on the parameters `set` from p; returns p and the set's standard errors.
fn refit(stack: &Stack, p: &[f64], bodies: usize, set: &[usize]) -> (Vec<f64>, Vec<f64>) {
    let mut p = p.to_vec();
    let mut sigma = vec![0.0; set.len()];
    for _ in 0..ITERATIONS {
        let r = stack.residual(&standard_of(&p, bodies));
        let j = columns(stack, &p, bodies, set);
        let (delta, cov) = least_squares(&j, &r, stack.rows_per_sample);
        for (c, &k) in set.iter().enumerate() {
            p[k] += delta[c];
            sigma[c] = cov[(c, c)].max(0.0).sqrt();
        }
    }
    (p, sigma)
}

/// The predicted residual sum of squares of each candidate added to `chosen`, from the
/// normal equations at p (a ranking; the chosen one is refitted exactly).
fn rank_candidates(stack: &Stack, p: &[f64], bodies: usize, chosen: &[usize]) -> Vec<(usize, f64)> {
    let n = p.len();
    let all: Vec<usize> = (0..n).collect();
    let ag = columns(stack, p, bodies, &all);
    let r = stack.residual(&standard_of(p, bodies));
    let m = ag.transpose() * &ag;
    let v = ag.transpose() * &r;
    let rr = r.norm_squared();
    let biggest = (0..n).map(|j| m[(j, j)]).fold(0.0f64, f64::max);
    let mut out = Vec::new();
    for j in 0..n {
        if chosen.contains(&j) || m[(j, j)] <= 1e-20 * biggest {
            continue;
        }
        let set: Vec<usize> = chosen.iter().cloned().chain([j]).collect();
        let ms = DMatrix::from_fn(set.len(), set.len(), |a, b| m[(set[a], set[b])]);
        let vs = DVector::from_fn(set.len(), |a, _| v[set[a]]);
        let Some(chol) = ms.clone().cholesky() else {
            continue;
        };
        let d = chol.solve(&(-&vs));
        let predicted = rr + 2.0 * d.dot(&vs) + d.dot(&(&ms * &d));
        out.push((j, predicted.max(0.0)));
    }
    out.sort_by(|a, b| a.1.total_cmp(&b.1));
    out
}

/// Runner-ups refitted jointly with the leading candidate (see [`search`]).
const CONTESTED: usize = 5;

/// The candidate to keep of `first` and the next [`CONTESTED`] of `ranked`, and its rivals.
fn contest(
    stack: &Stack,
    p: &[f64],
    bodies: usize,
    chosen: &[usize],
    first: usize,
    ranked: &[(usize, f64)],
    floor_rms: f64,
) -> (usize, Vec<usize>) {
    let mut rivals = Vec::new();
    for &(j, _) in ranked.iter().skip(1).take(CONTESTED) {
        let set: Vec<usize> = chosen.iter().cloned().chain([first, j]).collect();
        let (q, sigma) = refit(stack, p, bodies, &set);
        let k = set.len();
        let (db, sb) = ((q[first] - p[first]).abs(), sigma[k - 2]);
        let (dj, sj) = ((q[j] - p[j]).abs(), sigma[k - 1]);
        if db < 2.0 * sb {
            if dj > 3.0 * sj {
                return (j, Vec::new());
            }
            // Rivals only where the joint fit leaves no more than the noise: elsewhere the
            // standard errors carry the error still unexplained, and nothing is significant.
            if dj < 2.0 * sj && stack.rms(&standard_of(&q, bodies)) <= 2.0 * floor_rms {
                rivals.push(j);
            }
        }
    }
    (first, rivals)
}

/// Whether the bodies that the parameters `set` touch stay physical at p.
fn physical(p: &[f64], bodies: usize, set: &[usize]) -> bool {
    set.iter()
        .filter(|&&i| i < BODY_PARAMETERS * bodies)
        .all(|&i| body_is_physical(p, i / BODY_PARAMETERS))
}

/// The greedy search on `stack` from `vehicle`'s parameters.
///
/// Before a candidate is kept, the next few by rank are refitted jointly with it: one that
/// stays significant (3σ) where the candidate does not (2σ) replaces it (two nearly collinear
/// parameters, such as opposite rotors' coefficients, are told apart by the joint fit, not by
/// the ranking); one where neither is significant is a rival (the data cannot tell them apart).
///
/// `floor_rms` is the full fit's residual RMS: what no parameter correction goes below.
pub fn search(stack: &Stack, vehicle: &Vehicle, floor_rms: f64) -> Search {
    let bodies = vehicle.bodies.len();
    let p0 = physical_of(vehicle);
    let rms_before = stack.rms(&standard_of(&p0, bodies));
    let (mut chosen, mut p, mut sigma, mut rivals) =
        (Vec::new(), p0.clone(), Vec::new(), Vec::new());
    while chosen.len() < MAX_FINDINGS {
        let ranked = rank_candidates(stack, &p, bodies, &chosen);
        let Some(&(first, _)) = ranked.first() else {
            break;
        };
        let (best, rival) = contest(stack, &p, bodies, &chosen, first, &ranked, floor_rms);
        let set: Vec<usize> = chosen.iter().cloned().chain([best]).collect();
        let (p_new, s_new) = refit(stack, &p, bodies, &set);
        let k = set.len() - 1;
        let change = (p_new[best] - p0[best]).abs();
        if change <= 3.0 * s_new[k]
            || change <= floor(vehicle, best)
            || !physical(&p_new, bodies, &set)
        {
            break;
        }
        rivals.push(rival);
        chosen = set;
        p = p_new;
        sigma = s_new;
    }
    Search {
        rms_after: stack.rms(&standard_of(&p, bodies)),
        chosen,
        estimate: p,
        sigma,
        rms_before,
        rivals,
    }
}
