//! The state layout, in the paper's order (eqs. 33–34): x = [ξ; ξ̇], ξ = [p_b; Φ_b; q] with
//! p_b = [X Y Z] (world, m), Φ_b = [φ θ ψ] (ZYX Euler, rad), q = [q₁ … q_n] (rad).
//! Named ranges here are the only place where state indices are spelled out.

use std::ops::Range;

/// The named groups of the state, in the paper's order.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Group {
    /// Base position X, Y, Z (m).
    Position,
    /// Base attitude roll φ, pitch θ, yaw ψ (rad).
    Attitude,
    /// Arm joint angles q (rad).
    Joints,
    /// Base linear velocity Ẋ, Ẏ, Ż (world, m/s).
    Velocity,
    /// Euler-angle rates φ̇, θ̇, ψ̇ (rad/s).
    AttitudeRate,
    /// Arm joint rates q̇ (rad/s).
    JointRates,
}

impl Group {
    /// Every group, in state order.
    pub const ALL: [Group; 6] = [
        Group::Position,
        Group::Attitude,
        Group::Joints,
        Group::Velocity,
        Group::AttitudeRate,
        Group::JointRates,
    ];
    /// Whether the group's channels are angles or angular rates.
    pub fn is_angular(self) -> bool {
        !matches!(self, Group::Position | Group::Velocity)
    }
}

/// Index layout of the state and the inputs for a vehicle with `n_rotors` rotors and
/// `n_joints` arm joints.
/// Every index method is `#[inline]`: they are called in the model's inner loops, across
/// codegen units, and must cost nothing beyond the constant they return.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct StateLayout {
    /// Number of rotors n_r (0 in a layout made from a state length alone, [`Self::from_nq`]).
    pub n_rotors: usize,
    /// Number of arm joints n.
    pub n_joints: usize,
    /// Bit j set: joint j is prismatic, its coordinate a length (m) and its rate m/s.
    pub prismatic: u64,
}

/// The most arm joints a layout describes (one bit each in [`StateLayout::prismatic`]).
pub const MAX_JOINTS: usize = 64;

impl StateLayout {
    /// The layout for `n_rotors` rotors and `n_joints` arm joints.
    #[inline]
    pub fn new(n_rotors: usize, n_joints: usize) -> Self {
        Self {
            n_rotors,
            n_joints,
            prismatic: 0,
        }
    }
    /// The same layout with the joints whose bits are set in `mask` prismatic.
    #[inline]
    pub fn with_prismatic(self, mask: u64) -> Self {
        Self {
            prismatic: mask,
            ..self
        }
    }
    /// The state layout with `nq` = 6 + n generalized coordinates, for code handed only a state
    /// (a state of length nx has `from_nq(nx / 2)`). `nq` must be at least 6. It knows no
    /// rotors: its input indices ([`Self::nu`], [`Self::joint_input`]) are not to be used.
    #[inline]
    pub fn from_nq(nq: usize) -> Self {
        debug_assert!(nq >= 6, "a state has at least the base's 6 coordinates");
        Self::new(0, nq.wrapping_sub(6))
    }
    /// Generalized coordinates: 6 + n.
    #[inline]
    pub fn nq(&self) -> usize {
        6 + self.n_joints
    }
    /// State dimension: 12 + 2n.
    #[inline]
    pub fn nx(&self) -> usize {
        2 * self.nq()
    }
    /// Inputs F = [T₁ … T_{n_r} τ₁ … τ_n]: n_r + n.
    #[inline]
    pub fn nu(&self) -> usize {
        debug_assert!(self.n_rotors > 0, "a state-only layout has no inputs");
        self.n_rotors + self.n_joints
    }
    /// The rotor thrusts' indices in F (0..n_r).
    #[inline]
    pub fn rotor_inputs(&self) -> Range<usize> {
        0..self.n_rotors
    }
    /// Index of the input of arm joint `j` in F.
    #[inline]
    pub fn joint_input(&self, j: usize) -> usize {
        debug_assert!(self.n_rotors > 0, "a state-only layout has no inputs");
        self.n_rotors + j
    }
    /// Base position X, Y, Z (0..3).
    #[inline]
    pub fn position(&self) -> Range<usize> {
        0..3
    }
    /// Base attitude φ, θ, ψ (3..6).
    #[inline]
    pub fn attitude(&self) -> Range<usize> {
        3..6
    }
    /// Joint angles (6..nq).
    #[inline]
    pub fn joints(&self) -> Range<usize> {
        6..self.nq()
    }
    /// All generalized coordinates ξ (0..nq).
    #[inline]
    pub fn coordinates(&self) -> Range<usize> {
        0..self.nq()
    }
    /// The base's six pose coordinates, position then attitude (0..6); the joints follow.
    #[inline]
    pub fn base(&self) -> Range<usize> {
        self.position().start..self.attitude().end
    }
    /// Attitude and joints (3..nq): the coordinates that rotate bodies, all but the position.
    #[inline]
    pub fn rotational(&self) -> Range<usize> {
        self.attitude().start..self.nq()
    }
    /// All generalized velocities ξ̇ (nq..nx).
    #[inline]
    pub fn velocities(&self) -> Range<usize> {
        self.nq()..self.nx()
    }
    /// Base linear velocity (nq..nq + 3).
    #[inline]
    pub fn linear_velocity(&self) -> Range<usize> {
        self.nq()..self.nq() + 3
    }
    /// Euler-angle rates (nq + 3..nq + 6).
    #[inline]
    pub fn attitude_rate(&self) -> Range<usize> {
        self.nq() + 3..self.nq() + 6
    }
    /// Joint rates (nq + 6..nx).
    #[inline]
    pub fn joint_rates(&self) -> Range<usize> {
        self.nq() + 6..self.nx()
    }
    /// Indices of the position coordinates X, Y, Z, one per Cartesian axis.
    #[inline]
    pub fn position_axes(&self) -> [usize; 3] {
        [0, 1, 2]
    }
    /// Index of the roll angle φ.
    #[inline]
    pub fn roll(&self) -> usize {
        3
    }
    /// Index of the pitch angle θ.
    #[inline]
    pub fn pitch(&self) -> usize {
        4
    }
    /// Index of the yaw angle ψ.
    #[inline]
    pub fn yaw(&self) -> usize {
        5
    }
    /// Roll and pitch, the angles the divergence bound and the tilt limits act on.
    #[inline]
    pub fn tilt(&self) -> [usize; 2] {
        [self.roll(), self.pitch()]
    }
    /// Index of arm joint `j` (0-based).
    #[inline]
    pub fn joint(&self, j: usize) -> usize {
        6 + j
    }
    /// Index of the rate of coordinate `i` (i < nq).
    #[inline]
    pub fn rate_of(&self, i: usize) -> usize {
        self.nq() + i
    }
    /// Index of the yaw rate ψ̇.
    #[inline]
    pub fn yaw_rate(&self) -> usize {
        self.rate_of(self.yaw())
    }
    /// The group channel `i` belongs to.
    #[inline]
    pub fn group_of(&self, i: usize) -> Group {
        let rate = i >= self.nq();
        let k = i % self.nq();
        match (k, rate) {
            (0..=2, false) => Group::Position,
            (3..=5, false) => Group::Attitude,
            (_, false) => Group::Joints,
            (0..=2, true) => Group::Velocity,
            (3..=5, true) => Group::AttitudeRate,
            (_, true) => Group::JointRates,
        }
    }
    /// The indices of group `g`.
    #[inline]
    pub fn group(&self, g: Group) -> Range<usize> {
        match g {
            Group::Position => self.position(),
            Group::Attitude => self.attitude(),
            Group::Joints => self.joints(),
            Group::Velocity => self.linear_velocity(),
            Group::AttitudeRate => self.attitude_rate(),
            Group::JointRates => self.joint_rates(),
        }
    }
    /// The channels of group `g` in the group's own unit: for the joints and their rates the
    /// revolute ones (rad, rad/s; a prismatic joint's are m, m/s), every channel otherwise.
    /// The criteria on a group judge these, so that no figure mixes radians and metres.
    pub fn group_in_unit(&self, g: Group) -> impl Iterator<Item = usize> + '_ {
        self.group(g)
            .filter(move |&i| self.is_angular(i) == g.is_angular())
    }
    /// Whether channel `i` is an angle or angular rate (rad, rad/s) rather than m, m/s.
    #[inline]
    pub fn is_angular(&self, i: usize) -> bool {
        let k = i % self.nq();
        k >= 3 && !(k >= 6 && self.prismatic >> (k - 6) & 1 == 1)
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
        let l = StateLayout::new(4, 2);
        assert_eq!((l.nq(), l.nx(), l.nu()), (8, 16, 6));
        assert_eq!(StateLayout::new(6, 3).nu(), 9);
        assert_eq!(l.joints(), 6..8);
        assert_eq!(l.joint_rates(), 14..16);
        assert_eq!((l.base(), l.rotational()), (0..6, 3..8));
        assert_eq!(StateLayout::from_nq(8).nq(), l.nq());
        assert!(l.position().eq(l.position_axes()));
        assert_eq!(l.channel_name(7), "q2");
        assert_eq!(l.channel_name(13), "dpsi");
        assert_eq!(l.channel_unit(8), "m/s");
        assert_eq!(l.channel_unit(6), "rad");
    }
}
