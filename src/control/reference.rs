//! The reference a run flies: poses at waypoints, held (step), interpolated (linear) or
//! joined by a smooth spline (minimum jerk or minimum snap), or a parametric path for the
//! base (circle, lemniscate, helix; [`crate::control::trajectory`]); and the setpoint state
//! x*(t) they stand for (level attitude; at rest, or moving at the reference's rates). One
//! home for both the controller's setpoint and the harness's judge.

use crate::control::trajectory::{Jet, ParametricPath, Spline, SplineOrder, TrajectoryError};
use crate::vehicle::state::StateLayout;

/// A reference pose: position (m), yaw (rad), joint angles (rad); level attitude, at rest.
#[derive(Clone, Debug, PartialEq)]
pub struct ReferencePose {
    /// m: base position X, Y, Z (world).
    pub position: [f64; 3],
    /// rad: yaw ψ.
    pub yaw: f64,
    /// rad: one angle per arm joint.
    pub joints: Vec<f64>,
}

/// A reference pose from time `time` (s) on.
#[derive(Clone, Debug, PartialEq)]
pub struct Waypoint {
    /// s: from when the pose holds.
    pub time: f64,
    /// The pose.
    pub pose: ReferencePose,
}

/// How the reference moves between waypoints.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Deserialize, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Interpolation {
    /// Held until the next waypoint.
    Step,
    /// Linear in every coordinate between waypoints, with the segment's rates as the setpoint
    /// velocities.
    Linear,
    /// A minimum-jerk spline through the waypoints in every coordinate (C⁴ across them, at
    /// rest at the first and the last).
    MinimumJerk,
    /// A minimum-snap spline through the waypoints in every coordinate (C⁶ across them, at
    /// rest at the first and the last).
    MinimumSnap,
}

impl Interpolation {
    /// The spline's order, for the smooth kinds.
    pub fn spline_order(self) -> Option<SplineOrder> {
        match self {
            Self::MinimumJerk => Some(SplineOrder::MinimumJerk),
            Self::MinimumSnap => Some(SplineOrder::MinimumSnap),
            Self::Step | Self::Linear => None,
        }
    }
}

/// The splines of a smooth schedule, one per coordinate: position X, Y, Z, yaw, then each
/// joint; built once from the waypoints ([`ReferenceSchedule::with_splines`]).
#[derive(Clone, Debug, PartialEq)]
pub struct ReferenceSplines {
    order: SplineOrder,
    /// The waypoints they were built for.
    waypoints: Vec<Waypoint>,
    coordinates: Vec<Spline>,
}

/// The reference's value and derivatives at one time: the base position up to the fourth
/// derivative, yaw and each joint up to the second (higher ones zero where not smooth).
#[derive(Clone, Debug, PartialEq)]
pub struct ReferenceJets {
    /// Per axis X, Y, Z: [p, ṗ, p̈, p⃛, p⁗] (m, m/s, …).
    pub position: [Jet; 3],
    /// [ψ, ψ̇, ψ̈, …] (rad, rad/s, …).
    pub yaw: Jet,
    /// Per joint: [q, q̇, q̈, …].
    pub joints: Vec<Jet>,
}

impl ReferenceJets {
    /// All zero, for `n_joints` joints (a buffer for [`ReferenceSchedule::jets_into`]).
    pub fn zeros(n_joints: usize) -> Self {
        Self {
            position: [[0.0; 5]; 3],
            yaw: [0.0; 5],
            joints: vec![[0.0; 5]; n_joints],
        }
    }
}

/// Waypoints sorted by time; the first at t = 0.
#[derive(Clone, Debug, PartialEq)]
pub struct ReferenceSchedule {
    /// The waypoints, sorted by time, the first at t = 0.
    pub waypoints: Vec<Waypoint>,
    /// How the reference moves between waypoints.
    pub interpolation: Interpolation,
    /// The base's parametric path, when it flies one: it replaces the waypoints' positions
    /// (their yaw and joints still hold).
    pub path: Option<ParametricPath>,
    /// The splines of a smooth interpolation (built by [`Self::with_splines`]; without them a
    /// smooth schedule builds them at every call).
    pub splines: Option<ReferenceSplines>,
}

impl ReferenceSchedule {
    /// One fixed pose.
    pub fn constant(pose: ReferencePose) -> Self {
        Self {
            waypoints: vec![Waypoint { time: 0.0, pose }],
            interpolation: Interpolation::Step,
            path: None,
            splines: None,
        }
    }

    /// `waypoints` joined by `interpolation`, its splines built when it is a smooth one.
    pub fn new(
        waypoints: Vec<Waypoint>,
        interpolation: Interpolation,
    ) -> Result<Self, TrajectoryError> {
        Self {
            waypoints,
            interpolation,
            path: None,
            splines: None,
        }
        .with_splines()
    }

    /// The same schedule with the splines of its (smooth) interpolation built; unchanged for
    /// step and linear ones.
    pub fn with_splines(mut self) -> Result<Self, TrajectoryError> {
        self.splines = self.build_splines()?;
        Ok(self)
    }

    fn build_splines(&self) -> Result<Option<ReferenceSplines>, TrajectoryError> {
        let Some(order) = self.interpolation.spline_order() else {
            return Ok(None);
        };
        let times: Vec<f64> = self.waypoints.iter().map(|w| w.time).collect();
        if times.len() < 2 {
            return Ok(None);
        }
        let n_joints = self.waypoints[0].pose.joints.len();
        let column = |c: usize| -> Vec<f64> {
            self.waypoints
                .iter()
                .map(|w| match c {
                    0..=2 => w.pose.position[c],
                    3 => w.pose.yaw,
                    j => w.pose.joints[j - 4],
                })
                .collect()
        };
        let coordinates = (0..4 + n_joints)
            .map(|c| Spline::new(&times, &column(c), order))
            .collect::<Result<_, _>>()?;
        Ok(Some(ReferenceSplines {
            order,
            waypoints: self.waypoints.clone(),
            coordinates,
        }))
    }

    /// The splines for this schedule's waypoints and order: the kept ones when they match,
    /// else built now (None for step and linear schedules).
    fn current_splines(&self) -> Option<std::borrow::Cow<'_, ReferenceSplines>> {
        let order = self.interpolation.spline_order()?;
        let matches = |s: &&ReferenceSplines| s.order == order && s.waypoints == self.waypoints;
        match self.splines.as_ref().filter(matches) {
            Some(s) => Some(std::borrow::Cow::Borrowed(s)),
            None => self
                .build_splines()
                .ok()
                .flatten()
                .map(std::borrow::Cow::Owned),
        }
    }

    /// The reference's value and derivatives at `t` (see [`ReferenceJets`]).
    pub fn jets(&self, t: f64) -> ReferenceJets {
        let mut out = ReferenceJets::zeros(self.waypoints[0].pose.joints.len());
        self.jets_into(t, &mut out);
        out
    }

    /// [`Self::jets`] into `out`, without allocating once `out` has the schedule's joints
    /// (and the splines are built, see [`Self::with_splines`]).
    pub fn jets_into(&self, t: f64, out: &mut ReferenceJets) {
        let still = |v: f64| -> Jet { [v, 0.0, 0.0, 0.0, 0.0] };
        out.joints
            .resize(self.waypoints[0].pose.joints.len(), still(0.0));
        if let Some(splines) = self.current_splines() {
            let c = &splines.coordinates;
            for (axis, jet) in out.position.iter_mut().enumerate() {
                *jet = c[axis].jet(t);
            }
            out.yaw = c[3].jet(t);
            for (jet, s) in out.joints.iter_mut().zip(&c[4..]) {
                *jet = s.jet(t);
            }
        } else {
            let k = self.segment(t);
            let a = &self.waypoints[k];
            match (self.interpolation, self.waypoints.get(k + 1)) {
                (Interpolation::Linear, Some(b)) => {
                    let span = b.time - a.time;
                    let s = ((t - a.time) / span).clamp(0.0, 1.0);
                    let moving = |x: f64, y: f64| -> Jet {
                        [x + s * (y - x), (y - x) / span, 0.0, 0.0, 0.0]
                    };
                    for (axis, jet) in out.position.iter_mut().enumerate() {
                        *jet = moving(a.pose.position[axis], b.pose.position[axis]);
                    }
                    out.yaw = moving(a.pose.yaw, b.pose.yaw);
                    for (jet, (x, y)) in out
                        .joints
                        .iter_mut()
                        .zip(a.pose.joints.iter().zip(&b.pose.joints))
                    {
                        *jet = moving(*x, *y);
                    }
                }
                _ => {
                    for (jet, p) in out.position.iter_mut().zip(&a.pose.position) {
                        *jet = still(*p);
                    }
                    out.yaw = still(a.pose.yaw);
                    for (jet, q) in out.joints.iter_mut().zip(&a.pose.joints) {
                        *jet = still(*q);
                    }
                }
            }
        }
        if let Some(path) = &self.path {
            out.position = path.position_jets(t);
        }
    }

    /// Index of the waypoint in force at `t`.
    pub fn segment(&self, t: f64) -> usize {
        self.waypoints
            .iter()
            .rposition(|w| w.time <= t + 1e-12)
            .unwrap_or(0)
    }

    /// The times at which a check along the reference looks at it: every waypoint and, inside
    /// each linear segment, `per_segment` evenly spaced times between its ends; each as
    /// (waypoint index, sample index within its segment (0 at the waypoint), time).
    pub fn checkpoints(&self, per_segment: usize) -> Vec<(usize, usize, f64)> {
        let w = &self.waypoints;
        let mut out = Vec::new();
        if let Some(path) = &self.path {
            // The ramp and one lap, at four times the segment's density (a path's height and
            // attitude repeat each lap; a helix's height does not, and is checked over its
            // first lap only).
            let span = path.ramp + path.period.abs();
            let samples = 4 * (per_segment + 1);
            for s in 0..=samples {
                out.push((0, s, span * s as f64 / samples as f64));
            }
            return out;
        }
        for (k, wp) in w.iter().enumerate() {
            match (self.interpolation, w.get(k + 1)) {
                (
                    Interpolation::Linear | Interpolation::MinimumJerk | Interpolation::MinimumSnap,
                    Some(next),
                ) => {
                    for s in 0..=per_segment {
                        let f = s as f64 / (per_segment + 1) as f64;
                        out.push((k, s, wp.time + (next.time - wp.time) * f));
                    }
                }
                _ => out.push((k, 0, wp.time)),
            }
        }
        out
    }

    /// Whether the reference moves at `t`: inside a linear or smooth segment, or anywhere on
    /// a parametric path.
    pub fn is_moving(&self, t: f64) -> bool {
        self.path.is_some()
            || (self.interpolation != Interpolation::Step
                && self.segment(t) + 1 < self.waypoints.len())
    }

    /// The pose at `t`.
    pub fn pose_at(&self, t: f64) -> ReferencePose {
        let mut pose = self.waypoint_pose_at(t);
        if let Some(path) = &self.path {
            pose.position = path.position_jets(t).map(|j| j[0]);
        }
        pose
    }

    /// The pose the waypoints give at `t`.
    fn waypoint_pose_at(&self, t: f64) -> ReferencePose {
        if let Some(splines) = self.current_splines() {
            let c = &splines.coordinates;
            return ReferencePose {
                position: std::array::from_fn(|i| c[i].jet(t)[0]),
                yaw: c[3].jet(t)[0],
                joints: c[4..].iter().map(|s| s.jet(t)[0]).collect(),
            };
        }
        let k = self.segment(t);
        let a = &self.waypoints[k];
        match (self.interpolation, self.waypoints.get(k + 1)) {
            (Interpolation::Linear, Some(b)) => {
                let s = ((t - a.time) / (b.time - a.time)).clamp(0.0, 1.0);
                let lerp = |x: f64, y: f64| x + s * (y - x);
                ReferencePose {
                    position: std::array::from_fn(|i| lerp(a.pose.position[i], b.pose.position[i])),
                    yaw: lerp(a.pose.yaw, b.pose.yaw),
                    joints: a
                        .pose
                        .joints
                        .iter()
                        .zip(&b.pose.joints)
                        .map(|(x, y)| lerp(*x, *y))
                        .collect(),
                }
            }
            _ => a.pose.clone(),
        }
    }

    /// The setpoint state x*(t) into `out` (nx values): the pose at `t` with level attitude,
    /// and as velocities the segment's rates while the reference moves (zero otherwise), so
    /// that a state feedback does not brake the motion it is asked to follow.
    pub fn setpoint_into(&self, layout: &StateLayout, t: f64, out: &mut [f64]) {
        if self.path.is_some() || self.interpolation.spline_order().is_some() {
            let jets = self.jets(t);
            let pose = ReferencePose {
                position: jets.position.map(|j| j[0]),
                yaw: jets.yaw[0],
                joints: jets.joints.iter().map(|j| j[0]).collect(),
            };
            pose_state_into(layout, &pose, out);
            for (i, jet) in layout.linear_velocity().zip(&jets.position) {
                out[i] = jet[1];
            }
            out[layout.yaw_rate()] = jets.yaw[1];
            for (i, jet) in layout.joint_rates().zip(&jets.joints) {
                out[i] = jet[1];
            }
            return;
        }
        let pose = self.pose_at(t);
        pose_state_into(layout, &pose, out);
        if self.is_moving(t) {
            let k = self.segment(t);
            let (a, b) = (&self.waypoints[k], &self.waypoints[k + 1]);
            let span = b.time - a.time;
            let v = layout.linear_velocity();
            for (o, i) in v.enumerate() {
                out[i] = (b.pose.position[o] - a.pose.position[o]) / span;
            }
            out[layout.yaw_rate()] = (b.pose.yaw - a.pose.yaw) / span;
            for (i, (qa, qb)) in layout
                .joint_rates()
                .zip(a.pose.joints.iter().zip(&b.pose.joints))
            {
                out[i] = (qb - qa) / span;
            }
        }
    }

    /// x*(t) (see [`Self::setpoint_into`]).
    pub fn setpoint(&self, layout: &StateLayout, t: f64) -> Vec<f64> {
        let mut x = vec![0.0; layout.nx()];
        self.setpoint_into(layout, t, &mut x);
        x
    }
}

/// The state of `pose` held at rest, level: [p, 0, 0, ψ, q, 0 …].
pub fn pose_state_into(layout: &StateLayout, pose: &ReferencePose, out: &mut [f64]) {
    out.fill(0.0);
    for (i, p) in layout.position().zip(&pose.position) {
        out[i] = *p;
    }
    out[layout.yaw()] = pose.yaw;
    for (i, q) in layout.joints().zip(&pose.joints) {
        out[i] = *q;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pose(x: f64, yaw: f64, q: [f64; 2]) -> ReferencePose {
        ReferencePose {
            position: [x, 0.0, 1.0],
            yaw,
            joints: q.to_vec(),
        }
    }

    #[test]
    fn a_linear_segment_moves_at_its_rate_and_rests_at_the_last_waypoint() {
        let l = StateLayout::new(4, 2);
        let s = ReferenceSchedule {
            path: None,
            splines: None,
            waypoints: vec![
                Waypoint {
                    time: 0.0,
                    pose: pose(0.0, 0.0, [0.0, 0.0]),
                },
                Waypoint {
                    time: 2.0,
                    pose: pose(1.0, 0.5, [0.2, -0.4]),
                },
            ],
            interpolation: Interpolation::Linear,
        };
        let x = s.setpoint(&l, 1.0);
        assert_eq!(x[l.position().start], 0.5);
        assert_eq!(x[l.yaw()], 0.25);
        assert_eq!(x[l.linear_velocity().start], 0.5);
        assert_eq!(x[l.yaw_rate()], 0.25);
        assert_eq!(x[l.joint_rates().start + 1], -0.2);
        let end = s.setpoint(&l, 3.0);
        assert_eq!(end[l.position().start], 1.0);
        assert!(l.velocities().all(|i| end[i] == 0.0));
        assert!(l.tilt().into_iter().all(|i| end[i] == 0.0));
    }

    fn three_waypoints(interpolation: Interpolation) -> ReferenceSchedule {
        let w = |time: f64, x: f64, yaw: f64, q: [f64; 2]| Waypoint {
            time,
            pose: pose(x, yaw, q),
        };
        ReferenceSchedule::new(
            vec![
                w(0.0, 0.0, 0.0, [0.0, 0.0]),
                w(2.0, 1.0, 0.5, [0.2, -0.4]),
                w(5.0, -1.0, 0.0, [0.0, 0.3]),
            ],
            interpolation,
        )
        .unwrap()
    }

    /// A smooth schedule's setpoint is its splines' value and first derivative, passes the
    /// waypoints, and rests at the last; its jets' derivatives are those of the splines
    /// (checked against differences of the setpoint).
    #[test]
    fn a_smooth_schedule_follows_its_splines_and_rests_at_the_end() {
        let l = StateLayout::new(4, 2);
        for kind in [Interpolation::MinimumJerk, Interpolation::MinimumSnap] {
            let s = three_waypoints(kind);
            assert!(s.splines.is_some());
            let at = s.setpoint(&l, 2.0);
            assert!((at[l.position().start] - 1.0).abs() < 1e-12);
            assert!((at[l.yaw()] - 0.5).abs() < 1e-12);
            let h = 1e-6;
            for t in [0.7, 2.9, 4.4] {
                let (p, m) = (s.setpoint(&l, t + h), s.setpoint(&l, t - h));
                let x = s.setpoint(&l, t);
                for (pos, vel) in l.coordinates().zip(l.velocities()) {
                    let fd = (p[pos] - m[pos]) / (2.0 * h);
                    assert!((fd - x[vel]).abs() < 1e-6, "{kind:?} channel {pos} at {t}");
                }
                let jets = s.jets(t);
                let fd = (s.jets(t + h).position[0][2] - s.jets(t - h).position[0][2]) / (2.0 * h);
                assert!((fd - jets.position[0][3]).abs() < 1e-5 * (1.0 + fd.abs()));
            }
            assert!(s.is_moving(4.9) && !s.is_moving(5.0));
            let end = s.setpoint(&l, 6.0);
            assert!(l.velocities().all(|i| end[i].abs() < 1e-12));
            // A schedule whose waypoints changed after its splines were built uses the new
            // ones (built at the call), not the kept splines.
            let mut moved = s.clone();
            moved.waypoints[1].pose.position[0] = 2.0;
            assert!((moved.setpoint(&l, 2.0)[l.position().start] - 2.0).abs() < 1e-12);
        }
    }

    /// A linear schedule's jets carry the segment's rates, as its setpoint does.
    #[test]
    fn linear_jets_are_the_segment_rates() {
        let l = StateLayout::new(4, 2);
        let s = three_waypoints(Interpolation::Linear);
        let jets = s.jets(3.0);
        let x = s.setpoint(&l, 3.0);
        assert_eq!(jets.position[0][1], x[l.linear_velocity().start]);
        assert_eq!(jets.yaw[1], x[l.yaw_rate()]);
        assert_eq!(jets.joints[1][1], x[l.joint_rates().start + 1]);
        assert_eq!(jets.position[0][2], 0.0);
    }

    /// A parametric path gives the base's position and velocity; yaw and joints hold.
    #[test]
    fn a_path_moves_the_base_and_holds_yaw_and_joints() {
        use crate::control::trajectory::Curve;
        let l = StateLayout::new(4, 2);
        let path = ParametricPath {
            curve: Curve::Circle,
            center: [0.0, 0.0, 2.0],
            radius: 1.0,
            period: 10.0,
            phase: 0.0,
            ramp: 2.0,
        };
        let mut s = ReferenceSchedule::constant(pose(1.0, 0.3, [0.1, 0.2]));
        s.path = Some(path.clone());
        let x = s.setpoint(&l, 6.0);
        let p = path.position_jets(6.0);
        for (k, i) in l.position().enumerate() {
            assert_eq!(x[i], p[k][0]);
        }
        assert_eq!(x[l.linear_velocity().start], p[0][1]);
        assert_eq!(x[l.yaw()], 0.3);
        assert_eq!(x[l.joints().start + 1], 0.2);
        assert!(s.is_moving(100.0));
        assert_eq!(s.checkpoints(3).last().unwrap().2, 12.0);
    }
}
