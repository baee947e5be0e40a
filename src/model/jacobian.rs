//! Exact Jacobians A = ∂f/∂x and B = ∂f/∂F by forward-mode automatic differentiation
//! (one dual-number evaluation of f per column). Finite differences appear only in tests.

use super::{Model, ModelData, ModelError};
use nalgebra::DMatrix;
use num_dual::Dual64;

/// Scratch space for [`Jacobians::evaluate`].
#[derive(Clone, Debug)]
pub struct Jacobians {
    data: ModelData<Dual64>,
    x: Vec<Dual64>,
    u: Vec<Dual64>,
    out: Vec<Dual64>,
    /// ∂f/∂x (nx × nx).
    pub a: DMatrix<f64>,
    /// ∂f/∂F (nx × nu).
    pub b: DMatrix<f64>,
    /// f(x, F).
    pub f: Vec<f64>,
}

impl Jacobians {
    pub fn new(model: &Model) -> Self {
        let l = model.layout();
        Self {
            data: model.data(),
            x: vec![Dual64::from_re(0.0); l.nx()],
            u: vec![Dual64::from_re(0.0); l.nu()],
            out: vec![Dual64::from_re(0.0); l.nx()],
            a: DMatrix::zeros(l.nx(), l.nx()),
            b: DMatrix::zeros(l.nx(), l.nu()),
            f: vec![0.0; l.nx()],
        }
    }

    /// Evaluates f, A and B at (x, F).
    pub fn evaluate(&mut self, model: &Model, x: &[f64], inputs: &[f64]) -> Result<(), ModelError> {
        let nx = x.len();
        let nu = inputs.len();
        for (d, &v) in self.x.iter_mut().zip(x) {
            *d = Dual64::from_re(v);
        }
        for (d, &v) in self.u.iter_mut().zip(inputs) {
            *d = Dual64::from_re(v);
        }
        for col in 0..nx + nu {
            if col < nx {
                self.x[col].eps = 1.0;
            } else {
                self.u[col - nx].eps = 1.0;
            }
            model.derivative(&self.x, &self.u, &mut self.data, &mut self.out)?;
            for (row, o) in self.out.iter().enumerate() {
                if col < nx {
                    self.a[(row, col)] = o.eps;
                } else {
                    self.b[(row, col - nx)] = o.eps;
                }
            }
            if col == 0 {
                for (f, o) in self.f.iter_mut().zip(&self.out) {
                    *f = o.re;
                }
            }
            if col < nx {
                self.x[col].eps = 0.0;
            } else {
                self.u[col - nx].eps = 0.0;
            }
        }
        Ok(())
    }
}
