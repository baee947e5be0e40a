//! The model's equation of motion term by term at a given (x, F, ξ̈): B ξ̈, C ξ̇, g and u, as
//! the model's own evaluation uses them (planted defects included), so that a diagnosis can
//! say which term of a model departs from the rigid-body equations of its parameters.

use super::{Model, ModelData};

/// B ξ̈, C ξ̇, g and u at one state (nq each); the model claims B ξ̈ + C ξ̇ + g − u = 0.
#[derive(Clone, Debug, PartialEq)]
pub struct EquationTerms {
    /// B(ξ) ξ̈.
    pub inertial: Vec<f64>,
    /// C(ξ, ξ̇) ξ̇ (zero where the model leaves it out).
    pub velocity: Vec<f64>,
    /// g(ξ).
    pub gravity: Vec<f64>,
    /// u(ξ, F).
    pub input: Vec<f64>,
}

impl EquationTerms {
    /// Zeroed terms for `nq` coordinates.
    pub fn new(nq: usize) -> Self {
        Self {
            inertial: vec![0.0; nq],
            velocity: vec![0.0; nq],
            gravity: vec![0.0; nq],
            input: vec![0.0; nq],
        }
    }

    /// B ξ̈ + C ξ̇ + g − u in coordinate `i`.
    pub fn residual(&self, i: usize) -> f64 {
        self.inertial[i] + self.velocity[i] + self.gravity[i] - self.input[i]
    }

    /// The sum of the terms' magnitudes in coordinate `i` (a scale for relative errors).
    pub fn scale(&self, i: usize) -> f64 {
        self.inertial[i].abs()
            + self.velocity[i].abs()
            + self.gravity[i].abs()
            + self.input[i].abs()
    }

    /// The terms in the order B ξ̈, C ξ̇, g, u.
    pub fn all(&self) -> [&[f64]; 4] {
        [&self.inertial, &self.velocity, &self.gravity, &self.input]
    }
}

/// The terms' names in the order of [`EquationTerms::all`].
pub const TERM_NAMES: [&str; 4] = ["B ξ̈", "C ξ̇", "g", "u"];

impl Model {
    /// The model's terms at x = [ξ; ξ̇], inputs F and accelerations `xi_ddot` into `out`.
    pub fn equation_terms(
        &self,
        x: &[f64],
        inputs: &[f64],
        xi_ddot: &[f64],
        d: &mut ModelData<f64>,
        out: &mut EquationTerms,
    ) {
        let nq = self.layout.nq();
        self.kinematics(&x[..nq], &x[nq..2 * nq], d);
        self.assemble_mass_matrix(d);
        for i in 0..nq {
            out.inertial[i] = (0..nq).map(|j| d.mass_matrix[(i, j)] * xi_ddot[j]).sum();
        }
        self.bias_and_gravity(d, !self.defects.no_coriolis, false, &mut out.velocity);
        self.bias_and_gravity(d, false, true, &mut out.gravity);
        out.input.iter_mut().for_each(|v| *v = 0.0);
        self.add_generalized_input(d, inputs, &mut out.input);
    }
}
