//! The state layout, in the paper's order (eqs. 33–34): x = [ξ; ξ̇], ξ = [p_b; Φ_b; q] with
//! p_b = [X Y Z] (world, m), Φ_b = [φ θ ψ] (ZYX Euler, rad), q = [q₁ … q_n] (rad).
//! Named ranges here are the only place where state indices are spelled out.

use std::ops::Range;

/// Index layout of the state for a vehicle with `n_joints` arm joints.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct StateLayout {
    pub n_joints: usize,
}

impl StateLayout {
    pub fn new(n_joints: usize) -> Self {
        Self { n_joints }
    }
    /// Generalized coordinates: 6 + n.
    pub fn nq(&self) -> usize {
        6 + self.n_joints
    }
    /// State dimension: 12 + 2n.
    pub fn nx(&self) -> usize {
        2 * self.nq()
    }
    /// Inputs F = [T₁ T₂ T₃ T₄ τ₁ … τ_n]: 4 + n.
    pub fn nu(&self) -> usize {
        4 + self.n_joints
    }
    pub fn position(&self) -> Range<usize> {
        0..3
    }
    pub fn attitude(&self) -> Range<usize> {
        3..6
    }
    pub fn joints(&self) -> Range<usize> {
        6..self.nq()
    }
    pub fn coordinates(&self) -> Range<usize> {
        0..self.nq()
    }
    pub fn velocities(&self) -> Range<usize> {
        self.nq()..self.nx()
    }
    pub fn linear_velocity(&self) -> Range<usize> {
        self.nq()..self.nq() + 3
    }
    pub fn attitude_rate(&self) -> Range<usize> {
        self.nq() + 3..self.nq() + 6
    }
    pub fn joint_rates(&self) -> Range<usize> {
        self.nq() + 6..self.nx()
    }
    /// Index of the yaw angle ψ.
    pub fn yaw(&self) -> usize {
        5
    }
    /// Whether channel `i` is an angle or angular rate (rad, rad/s) rather than m, m/s.
    pub fn is_angular(&self, i: usize) -> bool {
        let k = i % self.nq();
        k >= 3
    }
    /// Channel name: X Y Z phi theta psi q1.. then the same with a `d` prefix for rates.
    pub fn channel_name(&self, i: usize) -> String {
        let nq = self.nq();
        let base = |k: usize| match k {
            0 => "X".to_string(),
            1 => "Y".to_string(),
            2 => "Z".to_string(),
            3 => "phi".to_string(),
            4 => "theta".to_string(),
            5 => "psi".to_string(),
            j => format!("q{}", j - 5),
        };
        if i < nq {
            base(i)
        } else {
            format!("d{}", base(i - nq))
        }
    }
    /// Unit of channel `i` in SI.
    pub fn channel_unit(&self, i: usize) -> &'static str {
        match (i < self.nq(), self.is_angular(i)) {
            (true, false) => "m",
            (true, true) => "rad",
            (false, false) => "m/s",
            (false, true) => "rad/s",
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_layout_has_sixteen_states() {
        let l = StateLayout::new(2);
        assert_eq!((l.nq(), l.nx(), l.nu()), (8, 16, 6));
        assert_eq!(l.joints(), 6..8);
        assert_eq!(l.joint_rates(), 14..16);
        assert_eq!(l.channel_name(7), "q2");
        assert_eq!(l.channel_name(13), "dpsi");
        assert_eq!(l.channel_unit(8), "m/s");
        assert_eq!(l.channel_unit(6), "rad");
    }
}
