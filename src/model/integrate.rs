//! Fixed-step integrators over the analytic model's ẋ = f(x, F).

use crate::math::scalar::{c, Real};
use crate::model::{Forcing, Model, ModelData, ModelError};

/// The inputs of a closed-loop RK4 stage: `(time, state, inputs)`, the inputs written.
pub type StageFeedback<'a, T> = dyn FnMut(f64, &[T], &mut [T]) + 'a;

/// Classical fourth-order Runge–Kutta, with its stage buffers (no allocation per step):
/// x⁺ = x + dt/6 (k₁ + 2k₂ + 2k₃ + k₄), with the inputs at t, t + dt/2, t + dt/2, t + dt.
/// Generic over the scalar: `Rk4<Batch<L>>` steps L states at once, each lane to the bit as
/// `Rk4<f64>` steps it (the same operations in the same order).
#[derive(Clone, Debug)]
pub struct Rk4<T: Real = f64> {
    k: [Vec<T>; 4],
    stage: Vec<T>,
    /// The inputs of a closed-loop step's stage ([`Rk4::step_closed_loop`]).
    u: Vec<T>,
}

impl<T: Real> Rk4<T> {
    /// Integrator with stage buffers for a state of dimension `nx`.
    pub fn new(nx: usize) -> Self {
        Self {
            k: std::array::from_fn(|_| vec![T::zero(); nx]),
            stage: vec![T::zero(); nx],
            u: Vec::new(),
        }
    }

    /// One step with the inputs held constant over it (zero-order hold).
    pub fn step(
        &mut self,
        model: &Model,
        data: &mut ModelData<T>,
        x: &mut [T],
        inputs: &[T],
        dt: f64,
    ) -> Result<(), ModelError> {
        self.step_varying(model, data, x, [inputs, inputs, inputs], dt)
    }

    /// One step with the inputs and a disturbance (component form, see
    /// [`Model::add_disturbance`]) held constant over it.
    pub fn step_disturbed(
        &mut self,
        model: &Model,
        data: &mut ModelData<T>,
        x: &mut [T],
        inputs: &[T],
        disturbance: &[T],
        dt: f64,
    ) -> Result<(), ModelError> {
        self.step_forced(model, data, x, inputs, Forcing::disturbed(disturbance), dt)
    }

    /// One step under `forcing` (a disturbance, a payload carried, both or neither; see
    /// [`Model::accelerations_forced`]), held constant over it with the inputs.
    pub fn step_forced(
        &mut self,
        model: &Model,
        data: &mut ModelData<T>,
        x: &mut [T],
        inputs: &[T],
        forcing: Forcing<'_, T>,
        dt: f64,
    ) -> Result<(), ModelError> {
        self.step_with(model, data, x, [inputs, inputs, inputs], forcing, dt)
    }

    /// One step with stage inputs `[F(t), F(t + dt/2), F(t + dt)]`.
    pub fn step_varying(
        &mut self,
        model: &Model,
        data: &mut ModelData<T>,
        x: &mut [T],
        inputs: [&[T]; 3],
        dt: f64,
    ) -> Result<(), ModelError> {
        self.step_with(model, data, x, inputs, Forcing::NONE, dt)
    }

    /// One step of the closed loop ẋ = f(x, F(t, x)) from time `t`: `feedback(time, state,
    /// inputs)` writes the inputs at every stage's time and state (t, t + dt/2 twice, t + dt),
    /// as a stabilising feedback needs; the agreement flies its profiles with it.
    pub fn step_closed_loop(
        &mut self,
        model: &Model,
        data: &mut ModelData<T>,
        x: &mut [T],
        t: f64,
        dt: f64,
        feedback: &mut StageFeedback<'_, T>,
    ) -> Result<(), ModelError> {
        let (half_dt, full_dt, sixth_dt, two): (T, T, T, T) =
            (c(0.5 * dt), c(dt), c(dt / 6.0), c(2.0));
        self.u.resize(model.layout().nu(), T::zero());
        let [k1, k2, k3, k4] = &mut self.k;
        feedback(t, x, &mut self.u);
        model.derivative(x, &self.u, data, k1)?;
        stage_point(&mut self.stage, x, k1, half_dt);
        feedback(t + 0.5 * dt, &self.stage, &mut self.u);
        model.derivative(&self.stage, &self.u, data, k2)?;
        stage_point(&mut self.stage, x, k2, half_dt);
        feedback(t + 0.5 * dt, &self.stage, &mut self.u);
        model.derivative(&self.stage, &self.u, data, k3)?;
        stage_point(&mut self.stage, x, k3, full_dt);
        feedback(t + dt, &self.stage, &mut self.u);
        model.derivative(&self.stage, &self.u, data, k4)?;
        combine_stages(x, [k1, k2, k3, k4], sixth_dt, two);
        Ok(())
    }

    // Always inlined, with the model's evaluation, so that a caller compiled for wider vector
    // instructions ([`Rk4::step_lanes`]) compiles all of it for them.
    #[inline(always)]
    fn step_with(
        &mut self,
        model: &Model,
        data: &mut ModelData<T>,
        x: &mut [T],
        inputs: [&[T]; 3],
        forcing: Forcing<'_, T>,
        dt: f64,
    ) -> Result<(), ModelError> {
        // The f64 expressions x + 0.5 dt k and x + dt/6 (k₁ + 2k₂ + 2k₃ + k₄), operation for
        // operation (constants folded the same way).
        let (half_dt, full_dt, sixth_dt, two): (T, T, T, T) =
            (c(0.5 * dt), c(dt), c(dt / 6.0), c(2.0));
        let [k1, k2, k3, k4] = &mut self.k;
        model.derivative_forced(x, inputs[0], forcing, data, k1)?;
        stage_point(&mut self.stage, x, k1, half_dt);
        model.derivative_forced(&self.stage, inputs[1], forcing, data, k2)?;
        stage_point(&mut self.stage, x, k2, half_dt);
        model.derivative_forced(&self.stage, inputs[1], forcing, data, k3)?;
        stage_point(&mut self.stage, x, k3, full_dt);
        model.derivative_forced(&self.stage, inputs[2], forcing, data, k4)?;
        combine_stages(x, [k1, k2, k3, k4], sixth_dt, two);
        Ok(())
    }
}

impl<T: Real> Rk4<T> {
    /// One step of a wide scalar's states ([`crate::math::batch::LANES`] sigma points as a
    /// `crate::math::batch::Batch`, or a value with its tangents for the EKF's Jacobian; inputs, disturbance and payload held, as in
    /// [`Rk4::step_disturbed`]; no disturbance: [`Rk4::step`]), compiled for AVX when the
    /// processor has it: four f64 lanes in one register instead of two. The arithmetic is
    /// IEEE lane by lane either way (no fused multiply-add: Rust does not contract), so the
    /// results are the same to the bit.
    pub fn step_lanes(
        &mut self,
        model: &Model,
        data: &mut ModelData<T>,
        x: &mut [T],
        inputs: &[T],
        forcing: Forcing<'_, T>,
        dt: f64,
    ) -> Result<(), ModelError> {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx") {
            // SAFETY: the processor has AVX (checked just above).
            return unsafe { self.step_lanes_avx(model, data, x, inputs, forcing, dt) };
        }
        self.step_forced(model, data, x, inputs, forcing, dt)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx")]
    fn step_lanes_avx(
        &mut self,
        model: &Model,
        data: &mut ModelData<T>,
        x: &mut [T],
        inputs: &[T],
        forcing: Forcing<'_, T>,
        dt: f64,
    ) -> Result<(), ModelError> {
        // `step_with` itself, not `step_forced`: only an always-inlined body is compiled
        // here with AVX.
        self.step_with(model, data, x, [inputs; 3], forcing, dt)
    }
}

/// An RK4 stage's point: `stage = x + h k`.
#[inline(always)]
fn stage_point<T: Real>(stage: &mut [T], x: &[T], k: &[T], h: T) {
    for ((s, xi), ki) in stage.iter_mut().zip(x).zip(k) {
        *s = *xi + h * *ki;
    }
}

/// The RK4 update `x += dt/6 (k₁ + 2k₂ + 2k₃ + k₄)`, in that order of operations.
#[inline(always)]
fn combine_stages<T: Real>(x: &mut [T], [k1, k2, k3, k4]: [&[T]; 4], sixth_dt: T, two: T) {
    for (i, xi) in x.iter_mut().enumerate() {
        *xi += sixth_dt * (k1[i] + two * k2[i] + two * k3[i] + k4[i]);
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
