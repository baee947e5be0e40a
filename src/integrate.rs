//! Fixed-step integrators over the analytic model's ẋ = f(x, F).

use crate::model::{Model, ModelData, ModelError};

/// Classical fourth-order Runge–Kutta, with its stage buffers (no allocation per step):
/// x⁺ = x + dt/6 (k₁ + 2k₂ + 2k₃ + k₄), with the inputs at t, t + dt/2, t + dt/2, t + dt.
#[derive(Clone, Debug)]
pub struct Rk4 {
    k: [Vec<f64>; 4],
    stage: Vec<f64>,
}

impl Rk4 {
    pub fn new(nx: usize) -> Self {
        Self {
            k: std::array::from_fn(|_| vec![0.0; nx]),
            stage: vec![0.0; nx],
        }
    }

    /// One step with the inputs held constant over it (zero-order hold).
    pub fn step(
        &mut self,
        model: &Model,
        data: &mut ModelData<f64>,
        x: &mut [f64],
        inputs: &[f64],
        dt: f64,
    ) -> Result<(), ModelError> {
        self.step_varying(model, data, x, [inputs, inputs, inputs], dt)
    }

    /// One step with the inputs and a disturbance (component form, see
    /// [`Model::add_disturbance`]) held constant over it.
    pub fn step_disturbed(
        &mut self,
        model: &Model,
        data: &mut ModelData<f64>,
        x: &mut [f64],
        inputs: &[f64],
        disturbance: &[f64],
        dt: f64,
    ) -> Result<(), ModelError> {
        self.step_with(
            model,
            data,
            x,
            [inputs, inputs, inputs],
            Some(disturbance),
            dt,
        )
    }

    /// One step with stage inputs `[F(t), F(t + dt/2), F(t + dt)]`.
    pub fn step_varying(
        &mut self,
        model: &Model,
        data: &mut ModelData<f64>,
        x: &mut [f64],
        inputs: [&[f64]; 3],
        dt: f64,
    ) -> Result<(), ModelError> {
        self.step_with(model, data, x, inputs, None, dt)
    }

    fn step_with(
        &mut self,
        model: &Model,
        data: &mut ModelData<f64>,
        x: &mut [f64],
        inputs: [&[f64]; 3],
        disturbance: Option<&[f64]>,
        dt: f64,
    ) -> Result<(), ModelError> {
        let f = |x: &[f64], u: &[f64], data: &mut ModelData<f64>, out: &mut [f64]| match disturbance
        {
            None => model.derivative(x, u, data, out),
            Some(dist) => model.derivative_disturbed(x, u, dist, data, out),
        };
        let [k1, k2, k3, k4] = &mut self.k;
        f(x, inputs[0], data, k1)?;
        for ((s, xi), ki) in self.stage.iter_mut().zip(x.iter()).zip(k1.iter()) {
            *s = xi + 0.5 * dt * ki;
        }
        f(&self.stage, inputs[1], data, k2)?;
        for ((s, xi), ki) in self.stage.iter_mut().zip(x.iter()).zip(k2.iter()) {
            *s = xi + 0.5 * dt * ki;
        }
        f(&self.stage, inputs[1], data, k3)?;
        for ((s, xi), ki) in self.stage.iter_mut().zip(x.iter()).zip(k3.iter()) {
            *s = xi + dt * ki;
        }
        f(&self.stage, inputs[2], data, k4)?;
        for (i, xi) in x.iter_mut().enumerate() {
            *xi += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vehicle::load_urdf;
    use std::path::Path;

    /// Free fall of the whole vehicle from rest: ξ̈ = −g e_Z exactly, so RK4 (exact for
    /// quadratics in t) reproduces Z(t) = Z₀ − g t²/2 to rounding.
    #[test]
    fn rk4_free_fall_is_exact() {
        let v = load_urdf(&Path::new(env!("CARGO_MANIFEST_DIR")).join("urdf/muav.urdf")).unwrap();
        let model = Model::new(&v, 9.81);
        let mut data = model.data::<f64>();
        let l = model.layout();
        let (z, vz) = (l.position().end - 1, l.linear_velocity().end - 1);
        let mut x = vec![0.0; l.nx()];
        x[z] = 10.0;
        let mut rk = Rk4::new(l.nx());
        for _ in 0..100 {
            rk.step(&model, &mut data, &mut x, &vec![0.0; l.nu()], 0.01)
                .unwrap();
        }
        assert!((x[z] - (10.0 - 0.5 * 9.81)).abs() < 1e-12, "{}", x[z]);
        assert!((x[vz] + 9.81).abs() < 1e-12);
    }
}
