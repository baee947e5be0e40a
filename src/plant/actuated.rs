//! The engine plant as the loop flies it: its actuators (each input clipped to the plant
//! vehicle's own limits, the transport delay, the rotors' dynamics), the gust pulses, and the
//! aerodynamics and ground effect of [`super::effects`], all applied as inputs, forces and
//! torques on the engine. The model, the controller and the estimator know nothing of them.
//! With no effect configured the plant is exactly the engine with clipped inputs and gusts.

use super::effects::{
    body_drag, ground_effect_factor, rotor_drag, rotor_speed, DelayLine, Dryden, DrydenSpec,
    RotorDynamics,
};
use super::EnginePlant;
use crate::vehicle::limits::InputLimits;
use crate::vehicle::Vehicle;
use nalgebra::Vector3;
use serde::Serialize;

/// A world-frame force (N, at the base CoM) and torque (N·m) on the base during
/// [start, start + duration).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Disturbance {
    /// s: when the pulse starts.
    pub start: f64,
    /// s: how long it lasts.
    pub duration: f64,
    /// N: the force, world frame, at the base CoM.
    pub force: [f64; 3],
    /// N·m: the torque, world frame.
    pub torque: [f64; 3],
}

/// Rotor drag coefficients: H = −k ω v per rotor, ω from T = k_T ω².
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RotorDragSpec {
    /// N per (m/s · rad/s), in the rotor plane.
    pub in_plane: f64,
    /// N per (m/s · rad/s), along the rotor axis.
    pub axial: f64,
    /// N per (rad/s)²: T = k_T ω².
    pub thrust_coefficient: f64,
}

/// What the plant has beyond the engine; everything off by default.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct PlantEffects {
    /// First-order lag of each rotor's thrust; none for the thrust as commanded.
    pub rotor_dynamics: Option<RotorDynamics>,
    /// Engine steps from a controller output to the actuators.
    pub actuator_delay_steps: usize,
    /// Engine steps from a measurement to the estimator, per sensor name.
    pub sensor_latency_steps: Vec<(String, usize)>,
    /// Rotor drag; none for no rotor drag.
    pub rotor_drag: Option<RotorDragSpec>,
    /// N/(m/s)² per body axis.
    pub body_drag: Option<[f64; 3]>,
    /// m/s, world frame: the mean wind.
    pub wind: [f64; 3],
    /// Dryden turbulence added to the mean wind; none for a steady wind.
    pub turbulence: Option<DrydenSpec>,
    /// Whether each rotor's thrust is scaled by the ground-effect factor at its height.
    pub ground_effect: bool,
    /// Per joint: viscous (N·m·s/rad) and Coulomb (N·m) friction.
    pub joint_viscous_friction: Vec<f64>,
    /// Per joint: Coulomb friction (N·m).
    pub joint_coulomb_friction: Vec<f64>,
    /// Rotors that stop in flight: from its time on, a failed rotor gives no thrust and no
    /// reaction torque (its column of the allocation matrix drops out).
    pub rotor_failures: Vec<RotorFailure>,
}

/// One rotor stopping at a time: a motor or propeller failure.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct RotorFailure {
    /// The rotor's position in the vehicle's rotor list (0 for rotor 1).
    pub rotor: usize,
    /// s: when it stops.
    pub time: f64,
}

impl PlantEffects {
    /// Whether anything beyond the engine is configured.
    pub fn is_none(&self) -> bool {
        *self == Self::default()
    }

    /// The latency of sensor `name` (engine steps).
    pub fn latency_of(&self, name: &str) -> usize {
        self.sensor_latency_steps
            .iter()
            .find(|(n, _)| n == name)
            .map_or(0, |(_, k)| *k)
    }

    fn aerodynamic(&self) -> bool {
        self.rotor_drag.is_some()
            || self.body_drag.is_some()
            || self.wind != [0.0; 3]
            || self.turbulence.is_some()
    }
}

/// The actuators' state of one sample: the thrust each rotor delivers (after lag, delay and
/// ground effect, N) and the wind at the vehicle (m/s, world).
#[derive(Clone, Debug, PartialEq)]
pub struct ActuatorSample {
    /// N: the thrust each rotor delivers, one per rotor.
    pub thrust: Vec<f64>,
    /// m/s, world frame: the wind at the vehicle.
    pub wind: [f64; 3],
}

struct RotorGeometry {
    position: Vector3<f64>,
    axis: Vector3<f64>,
    radius: f64,
}

/// The engine with its actuators and environment (module documentation).
pub struct ActuatedPlant<'a> {
    /// The engine the actuators drive.
    pub plant: &'a mut EnginePlant,
    disturbances: &'a [Disturbance],
    limits: InputLimits,
    effects: PlantEffects,
    rotors: Vec<RotorGeometry>,
    delay: Option<DelayLine>,
    turbulence: Option<Dryden>,
    /// Scratch: clipped and delayed inputs, and what the engine is given.
    clipped: Vec<f64>,
    delayed: Vec<f64>,
    applied: Vec<f64>,
    /// The rotors' delivered thrust (their lag's state), one per rotor.
    thrust: Vec<f64>,
    wind: Vector3<f64>,
}

impl<'a> ActuatedPlant<'a> {
    /// `vehicle` is the plant's (its limits and rotor geometry); the rotors start delivering
    /// `initial_inputs` (a plant at rest at its trim).
    pub fn new(
        plant: &'a mut EnginePlant,
        vehicle: &Vehicle,
        disturbances: &'a [Disturbance],
        effects: &PlantEffects,
        initial_inputs: &[f64],
    ) -> Self {
        let limits = InputLimits::from_vehicle(vehicle);
        let dt = plant.config().dt;
        if !effects.joint_viscous_friction.is_empty() || !effects.joint_coulomb_friction.is_empty()
        {
            plant.set_joint_friction(
                &effects.joint_viscous_friction,
                &effects.joint_coulomb_friction,
            );
        }
        let nu = limits.lower.len();
        Self {
            disturbances,
            rotors: vehicle
                .rotors
                .iter()
                .map(|r| RotorGeometry {
                    position: r.position,
                    axis: r.axis,
                    radius: r.radius,
                })
                .collect(),
            delay: (effects.actuator_delay_steps > 0)
                .then(|| DelayLine::new(effects.actuator_delay_steps, initial_inputs)),
            turbulence: effects.turbulence.as_ref().map(|s| Dryden::new(s, dt)),
            clipped: Vec::with_capacity(nu),
            delayed: vec![0.0; nu],
            applied: vec![0.0; nu],
            thrust: (0..vehicle.n_rotors())
                .map(|i| initial_inputs.get(i).copied().unwrap_or(0.0))
                .collect(),
            wind: Vector3::from(effects.wind),
            effects: effects.clone(),
            limits,
            plant,
        }
    }

    /// Gusts, then the aerodynamic forces at the current state, as one wrench on the base.
    fn external_wrench(&mut self) -> (Vector3<f64>, Vector3<f64>) {
        let t = self.plant.time() + 0.5 * self.plant.config().dt;
        let (mut f, mut m) = (Vector3::zeros(), Vector3::zeros());
        for d in self.disturbances {
            if t >= d.start && t < d.start + d.duration {
                f += Vector3::from(d.force);
                m += Vector3::from(d.torque);
            }
        }
        if !self.effects.aerodynamic() {
            return (f, m);
        }
        self.wind = Vector3::from(self.effects.wind);
        if let Some(turbulence) = self.turbulence.as_mut() {
            self.wind += turbulence.sample();
        }
        let k = self.plant.base_kinematics();
        if let Some(drag) = &self.effects.rotor_drag {
            for (r, thrust) in self.rotors.iter().zip(&self.thrust) {
                let arm = k.rotation * r.position;
                let v_air = k.velocity + k.angular_velocity.cross(&arm) - self.wind;
                let omega = rotor_speed(*thrust, drag.thrust_coefficient);
                let force = rotor_drag(
                    &v_air,
                    &(k.rotation * r.axis),
                    omega,
                    drag.in_plane,
                    drag.axial,
                );
                f += force;
                m += (arm - k.rotation * k.com_offset).cross(&force);
            }
        }
        if let Some(c) = &self.effects.body_drag {
            let v_com = k.velocity + k.angular_velocity.cross(&(k.rotation * k.com_offset));
            let v_body = k.rotation.transpose() * (v_com - self.wind);
            f += k.rotation * body_drag(&v_body, c);
        }
        (f, m)
    }

    /// The actuators over one step: delay, rotor dynamics, ground effect; into `applied`.
    fn actuate(&mut self) {
        let dt = self.plant.config().dt;
        match self.delay.as_mut() {
            Some(d) => d.push(&self.clipped, &mut self.delayed),
            None => self.delayed.copy_from_slice(&self.clipped),
        }
        self.applied.copy_from_slice(&self.delayed);
        for i in 0..self.thrust.len() {
            self.thrust[i] = match &self.effects.rotor_dynamics {
                Some(r) => r.step(self.thrust[i], self.delayed[i], dt),
                None => self.delayed[i],
            };
            self.applied[i] = self.thrust[i];
        }
        // A stopped rotor, from the step that starts at or after its failure time.
        let now = self.plant.time() + 0.5 * dt;
        for f in &self.effects.rotor_failures {
            if now >= f.time && f.rotor < self.thrust.len() {
                self.thrust[f.rotor] = 0.0;
                self.applied[f.rotor] = 0.0;
            }
        }
        if self.effects.ground_effect {
            let k = self.plant.base_kinematics();
            for (i, r) in self.rotors.iter().enumerate() {
                let z = (k.position + k.rotation * r.position).z;
                self.applied[i] *= ground_effect_factor(z, r.radius);
            }
        }
    }

    /// One engine step with the commanded `inputs`.
    pub fn step(&mut self, inputs: &[f64]) -> Result<(), super::PlantError> {
        let (f, m) = self.external_wrench();
        self.plant.set_external_wrench(f, m);
        self.clipped.clear();
        self.clipped.extend(
            inputs
                .iter()
                .zip(self.limits.lower.iter().zip(&self.limits.upper))
                .map(|(u, (lo, hi))| u.clamp(*lo, *hi)),
        );
        if self.effects.is_none() {
            return self.plant.step(&self.clipped);
        }
        self.actuate();
        let applied = std::mem::take(&mut self.applied);
        let result = self.plant.step(&applied);
        self.applied = applied;
        result
    }

    /// The delivered thrust and the wind, when any effect is configured.
    pub fn actuator_sample(&self) -> Option<ActuatorSample> {
        (!self.effects.is_none()).then(|| ActuatorSample {
            thrust: self.applied[..self.thrust.len()].to_vec(),
            wind: [self.wind.x, self.wind.y, self.wind.z],
        })
    }
}
