//! Exact Jacobians A = ∂f/∂x and B = ∂f/∂F of ẋ = f(x, F) = [ξ̇; ξ̈(x, F)].
//!
//! Structure is used where it is exact, automatic differentiation everywhere else:
//! - ∂ξ̇/∂x = [0 I] and ∂ξ̇/∂F = 0;
//! - ∂ξ̈/∂p = 0: nothing in B, C ξ̇, g or u depends on the position (uniform gravity);
//! - ∂ξ̈/∂F = B⁻¹ G, since ξ̈ is affine in F;
//! - ∂ξ̈/∂(Φ, q, ξ̇) by forward-mode AD, one dual-number evaluation per column.
//!
//! Finite differences appear only in tests, as a cross-check.

use super::{Model, ModelData, ModelError};
use nalgebra::DMatrix;
use num_dual::Dual64;

/// Scratch space and results of [`Jacobians::evaluate`].
#[derive(Clone, Debug)]
pub struct Jacobians {
    data: ModelData<Dual64>,
    data_f64: ModelData<f64>,
    x: Vec<Dual64>,
    u: Vec<Dual64>,
    out: Vec<Dual64>,
    g_scratch: DMatrix<f64>,
    column: Vec<f64>,
    accel_input: DMatrix<f64>,
    /// ∂f/∂x (nx × nx).
    pub a: DMatrix<f64>,
    /// ∂f/∂F (nx × nu).
    pub b: DMatrix<f64>,
    /// f(x, F).
    pub f: Vec<f64>,
}

impl Jacobians {
    /// Scratch space and zeroed results sized for `model`'s state and inputs.
    pub fn new(model: &Model) -> Self {
        let l = model.layout();
        Self {
            data: model.data(),
            data_f64: model.data(),
            x: vec![Dual64::from_re(0.0); l.nx()],
            u: vec![Dual64::from_re(0.0); l.nu()],
            out: vec![Dual64::from_re(0.0); l.nx()],
            g_scratch: DMatrix::zeros(l.nq(), l.nu()),
            column: vec![0.0; l.nq()],
            accel_input: DMatrix::zeros(l.nq(), l.nu()),
            a: DMatrix::zeros(l.nx(), l.nx()),
            b: DMatrix::zeros(l.nx(), l.nu()),
            f: vec![0.0; l.nx()],
        }
    }

    /// Evaluates f, A and B at (x, F).
    pub fn evaluate(&mut self, model: &Model, x: &[f64], inputs: &[f64]) -> Result<(), ModelError> {
        let l = model.layout();
        let (nq, nx) = (l.nq(), l.nx());
        if x.len() != nx || inputs.len() != l.nu() {
            return Err(ModelError::Dimension {
                what: "state or input",
                got: x.len() + inputs.len(),
                expected: nx + l.nu(),
            });
        }
        model.derivative(x, inputs, &mut self.data_f64, &mut self.f)?;
        for (d, &v) in self.x.iter_mut().zip(x) {
            *d = Dual64::from_re(v);
        }
        for (d, &v) in self.u.iter_mut().zip(inputs) {
            *d = Dual64::from_re(v);
        }
        self.a.fill(0.0);
        for i in l.coordinates() {
            self.a[(i, l.rate_of(i))] = 1.0;
        }
        // The position columns stay zero; AD for attitude, joints and all velocities.
        for col in l.rotational().start..nx {
            self.x[col].eps = 1.0;
            model.derivative(&self.x, &self.u, &mut self.data, &mut self.out)?;
            for row in l.velocities() {
                self.a[(row, col)] = self.out[row].eps;
            }
            self.x[col].eps = 0.0;
        }
        model.acceleration_input_jacobian(
            &x[l.coordinates()],
            &mut self.data_f64,
            &mut self.g_scratch,
            &mut self.column,
            &mut self.accel_input,
        )?;
        self.b.fill(0.0);
        self.b
            .view_mut((nq, 0), (nq, l.nu()))
            .copy_from(&self.accel_input);
        Ok(())
    }
}
