//! Variants of an experiment that analyses and campaigns fly: a plant-side effect set to a
//! value ([`Effect`]) and an estimator configuration ([`EstimatorVariant`]).

use crate::estimate::EstimatorKind;
use crate::plant::actuated::RotorDragSpec;
use crate::plant::effects::{DrydenSpec, RotorDynamics};
use serde::Serialize;

use super::Experiment;

/// The reference drag wind and turbulence act through when the experiment has none.
pub const REFERENCE_ROTOR_DRAG: RotorDragSpec = RotorDragSpec {
    in_plane: 1.19e-4,
    axial: 2.32e-4,
    thrust_coefficient: crate::experiment::DEFAULT_THRUST_COEFFICIENT,
};
/// N/(m/s)² per body axis.
pub const REFERENCE_BODY_DRAG: [f64; 3] = [5e-3, 5e-3, 1e-2];

/// Hz: the IMU a `+imu` configuration adds when the experiment has none (a whole number of
/// 1 kHz engine steps and of the 100 Hz control period).
pub const DEFAULT_IMU_RATE: f64 = 200.0;

/// An effect `margins` searches (and a campaign can draw, `[campaign.effects]`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Effect {
    /// s: the rotors' first-order lag, spin-up and spin-down alike.
    RotorTimeConstant,
    /// s: transport delay from the controller to every actuator (whole engine steps).
    ActuatorDelay,
    /// m/s: constant wind along +X.
    WindSpeed,
    /// m/s: Dryden turbulence intensity σ, every component (the low-altitude scale lengths
    /// at the first reference's height).
    TurbulenceIntensity,
    /// ×: a factor on every drag coefficient (rotor and body).
    DragScale,
    /// N·m·s/rad: viscous friction of every arm joint.
    JointViscousFriction,
    /// N·m: Coulomb friction of every arm joint.
    JointCoulombFriction,
}

impl Effect {
    /// Every plant-side effect, in a fixed order.
    pub const ALL: [Effect; 7] = [
        Effect::RotorTimeConstant,
        Effect::ActuatorDelay,
        Effect::WindSpeed,
        Effect::TurbulenceIntensity,
        Effect::DragScale,
        Effect::JointViscousFriction,
        Effect::JointCoulombFriction,
    ];

    /// Its name in reports, e.g. "rotor time constant".
    pub fn name(self) -> &'static str {
        match self {
            Effect::RotorTimeConstant => "rotor time constant",
            Effect::ActuatorDelay => "actuator delay",
            Effect::WindSpeed => "wind speed",
            Effect::TurbulenceIntensity => "turbulence intensity",
            Effect::DragScale => "drag scale",
            Effect::JointViscousFriction => "joint viscous friction",
            Effect::JointCoulombFriction => "joint Coulomb friction",
        }
    }

    /// Its name on the command line and in JSON.
    pub fn key(self) -> &'static str {
        match self {
            Effect::RotorTimeConstant => "rotor_time_constant",
            Effect::ActuatorDelay => "actuator_delay",
            Effect::WindSpeed => "wind_speed",
            Effect::TurbulenceIntensity => "turbulence_intensity",
            Effect::DragScale => "drag_scale",
            Effect::JointViscousFriction => "joint_viscous_friction",
            Effect::JointCoulombFriction => "joint_coulomb_friction",
        }
    }

    /// The unit of its values: s, m/s, × (a factor), N·m·s/rad or N·m.
    pub fn unit(self) -> &'static str {
        match self {
            Effect::RotorTimeConstant | Effect::ActuatorDelay => "s",
            Effect::WindSpeed | Effect::TurbulenceIntensity => "m/s",
            Effect::DragScale => "×",
            Effect::JointViscousFriction => "N·m·s/rad",
            Effect::JointCoulombFriction => "N·m",
        }
    }

    /// (first value tried, cap): the search doubles from the first up to the cap.
    pub(crate) fn range(self) -> (f64, f64) {
        match self {
            Effect::RotorTimeConstant => (0.01, 1.0),
            Effect::ActuatorDelay => (0.004, 1.0),
            Effect::WindSpeed => (2.0, 64.0),
            Effect::TurbulenceIntensity => (0.5, 32.0),
            Effect::DragScale => (4.0, 1024.0),
            Effect::JointViscousFriction => (0.01, 16.0),
            Effect::JointCoulombFriction => (0.02, 16.0),
        }
    }

    /// Whether this effect's flights of `base` carry the reference drag (wind, turbulence and
    /// the drag scale on an experiment without drag).
    pub fn uses_reference_drag(self, base: &Experiment) -> bool {
        matches!(
            self,
            Effect::WindSpeed | Effect::TurbulenceIntensity | Effect::DragScale
        ) && base.plant_effects.rotor_drag.is_none()
            && base.plant_effects.body_drag.is_none()
    }

    /// `base` with this effect at `value` (the rest of its plant effects as configured).
    pub fn apply(self, base: &Experiment, value: f64) -> Experiment {
        let mut e = base.clone();
        let p = &mut e.plant_effects;
        let with_drag = |p: &mut crate::plant::actuated::PlantEffects| {
            if p.rotor_drag.is_none() && p.body_drag.is_none() {
                p.rotor_drag = Some(REFERENCE_ROTOR_DRAG);
                p.body_drag = Some(REFERENCE_BODY_DRAG);
            }
        };
        match self {
            Effect::RotorTimeConstant => {
                let rate_limit = p.rotor_dynamics.and_then(|r| r.rate_limit);
                p.rotor_dynamics = (value > 0.0 || rate_limit.is_some()).then_some(RotorDynamics {
                    tau_up: value,
                    tau_down: value,
                    rate_limit,
                });
            }
            Effect::ActuatorDelay => {
                p.actuator_delay_steps = (value / base.plant.dt).round() as usize;
            }
            Effect::WindSpeed => {
                with_drag(p);
                p.wind = [value, 0.0, 0.0];
            }
            Effect::TurbulenceIntensity => {
                with_drag(p);
                let height = base
                    .reference
                    .waypoints
                    .first()
                    .map_or(1.0, |w| w.pose.position[2]);
                let mean = p.wind.iter().map(|w| w * w).sum::<f64>().sqrt();
                let mut spec = p.turbulence.unwrap_or_else(|| {
                    DrydenSpec::low_altitude(height.max(0.1), 1.0, mean.max(1.0), 1)
                });
                spec.intensity = [value; 3];
                p.turbulence = (value > 0.0).then_some(spec);
            }
            Effect::DragScale => {
                with_drag(p);
                if let Some(r) = p.rotor_drag.as_mut() {
                    r.in_plane *= value;
                    r.axial *= value;
                }
                if let Some(b) = p.body_drag.as_mut() {
                    for c in b.iter_mut() {
                        *c *= value;
                    }
                }
            }
            Effect::JointViscousFriction => {
                p.joint_viscous_friction = vec![value; base.plant_vehicle.n_joints()];
            }
            Effect::JointCoulombFriction => {
                p.joint_coulomb_friction = vec![value; base.plant_vehicle.n_joints()];
            }
        }
        e
    }
}

impl std::str::FromStr for Effect {
    type Err = String;
    fn from_str(text: &str) -> Result<Self, String> {
        Effect::ALL
            .into_iter()
            .find(|e| e.key() == text)
            .ok_or_else(|| {
                format!(
                    "\"{text}\" is not an effect ({})",
                    Effect::ALL.map(Effect::key).join(", ")
                )
            })
    }
}

/// An estimator of a campaign configuration: a filter kind, optionally with disturbance
/// states (the experiment's selection, or the observable ones), offset-free control (the
/// controller cancels the estimated disturbance; needs the disturbance states) and the IMU
/// (the experiment's `[imu]`, or the default one at 200 Hz). Written
/// `kind[+disturbance][+offset_free][+imu]`, e.g. `"ukf+disturbance+imu"`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct EstimatorVariant {
    /// The filter kind.
    pub kind: EstimatorKind,
    /// With disturbance states (the experiment's selection, or the observable ones).
    pub disturbance: bool,
    /// With offset-free control (needs the disturbance states).
    pub offset_free: bool,
    /// With the IMU (the experiment's `[imu]`, or the default one at 200 Hz).
    pub imu: bool,
}

impl EstimatorVariant {
    /// The filter kind alone (the paper's sensors, no disturbance states).
    pub fn plain(kind: EstimatorKind) -> Self {
        Self {
            kind,
            disturbance: false,
            offset_free: false,
            imu: false,
        }
    }
    /// Sets the filter kind, the disturbance states, offset-free control and the IMU of
    /// this variant, on or off, on an experiment's estimator, IMU and controller.
    pub fn apply(
        self,
        est: &mut crate::experiment::EstimatorSpec,
        imu: &mut Option<crate::experiment::ImuSetup>,
        controller: &mut crate::experiment::ControllerSpec,
    ) {
        use crate::experiment::DisturbanceSelection;
        est.config.kind = self.kind;
        if self.disturbance {
            if est.disturbance.selection == DisturbanceSelection::None {
                est.disturbance.selection = DisturbanceSelection::Observable;
            }
        } else {
            est.disturbance.selection = DisturbanceSelection::None;
        }
        controller.offset_free = self.offset_free;
        if self.imu {
            let setup = imu
                .get_or_insert_with(|| crate::experiment::ImuSetup::default_at(DEFAULT_IMU_RATE));
            // The estimator runs at the IMU's rate; the paper's sensors keep theirs.
            if est.config.dt > 1.0 / setup.spec.rate {
                est.config.dt = 1.0 / setup.spec.rate;
            }
        } else {
            *imu = None;
        }
    }
}

impl std::fmt::Display for EstimatorVariant {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}", estimator_name(self.kind))?;
        if self.disturbance {
            write!(f, "+disturbance")?;
        }
        if self.offset_free {
            write!(f, "+offset_free")?;
        }
        if self.imu {
            write!(f, "+imu")?;
        }
        Ok(())
    }
}

impl std::str::FromStr for EstimatorVariant {
    type Err = String;
    fn from_str(text: &str) -> Result<Self, String> {
        let mut parts = text.split('+');
        let kind_name = parts.next().unwrap_or_default();
        let kind = [
            EstimatorKind::Ukf,
            EstimatorKind::UkfSimplex,
            EstimatorKind::SrUkf,
            EstimatorKind::Ekf,
        ]
        .into_iter()
        .find(|k| estimator_name(*k) == kind_name)
        .ok_or_else(|| {
            format!("\"{text}\": unknown filter \"{kind_name}\" (ukf, ukf_simplex, sr_ukf, ekf)")
        })?;
        let mut v = Self::plain(kind);
        for p in parts {
            match p {
                "disturbance" if !v.disturbance => v.disturbance = true,
                "offset_free" if !v.offset_free => v.offset_free = true,
                "imu" if !v.imu => v.imu = true,
                _ => {
                    return Err(format!(
                        "\"{text}\": \"{p}\" is not an option (+disturbance, +offset_free, +imu, each once)"
                    ))
                }
            }
        }
        if v.offset_free && !v.disturbance {
            return Err(format!(
                "\"{text}\": +offset_free cancels the estimated disturbance: it needs +disturbance"
            ));
        }
        Ok(v)
    }
}

impl serde::Serialize for EstimatorVariant {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_str(self)
    }
}

impl<'de> serde::Deserialize<'de> for EstimatorVariant {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let text = String::deserialize(d)?;
        text.parse().map_err(serde::de::Error::custom)
    }
}

/// The file name of an estimator kind.
pub fn estimator_name(kind: EstimatorKind) -> &'static str {
    match kind {
        EstimatorKind::Ukf => "ukf",
        EstimatorKind::UkfSimplex => "ukf_simplex",
        EstimatorKind::SrUkf => "sr_ukf",
        EstimatorKind::Ekf => "ekf",
    }
}
