//! The reference a run flies: poses at waypoints, held (step) or interpolated (linear), and
//! the setpoint state x*(t) they stand for (level attitude; at rest, or moving at a linear
//! segment's rates). One home for both the controller's setpoint and the harness's judge.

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
}

/// Waypoints sorted by time; the first at t = 0.
#[derive(Clone, Debug, PartialEq)]
pub struct ReferenceSchedule {
    /// The waypoints, sorted by time, the first at t = 0.
    pub waypoints: Vec<Waypoint>,
    /// How the reference moves between waypoints.
    pub interpolation: Interpolation,
}

impl ReferenceSchedule {
    /// One fixed pose.
    pub fn constant(pose: ReferencePose) -> Self {
        Self {
            waypoints: vec![Waypoint { time: 0.0, pose }],
            interpolation: Interpolation::Step,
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
        for (k, wp) in w.iter().enumerate() {
            match (self.interpolation, w.get(k + 1)) {
                (Interpolation::Linear, Some(next)) => {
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

    /// Whether the reference moves at `t` (inside a linear segment).
    pub fn is_moving(&self, t: f64) -> bool {
        self.interpolation == Interpolation::Linear && self.segment(t) + 1 < self.waypoints.len()
    }

    /// The pose at `t`.
    pub fn pose_at(&self, t: f64) -> ReferencePose {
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
}
