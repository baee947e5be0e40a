//! Clearance on the URDF's collision shapes (parry3d-f64, the only module that touches
//! parry): the smallest distance between any arm link and the base (hub and rotor disks),
//! and the height of the lowest point of the vehicle above the ground plane Z = 0. An arm that
//! sweeps through a propeller disk has zero arm clearance, whatever the controller does.

use crate::vehicle::world_poses;
use crate::vehicle::{Geometry, Vehicle};
use nalgebra::{Isometry3, UnitQuaternion, Vector3};
use parry3d_f64::glamx::{DQuat, DVec3};
use parry3d_f64::math::Pose;
use parry3d_f64::shape::{Ball, Capsule, Cuboid, Cylinder, SupportMap};

enum Primitive {
    Cuboid(Cuboid),
    Cylinder(Cylinder),
    Capsule(Capsule),
    Ball(Ball),
}

impl Primitive {
    fn shape(&self) -> &dyn parry3d_f64::shape::Shape {
        match self {
            Primitive::Cuboid(s) => s,
            Primitive::Cylinder(s) => s,
            Primitive::Capsule(s) => s,
            Primitive::Ball(s) => s,
        }
    }
    fn support(&self) -> &dyn SupportMap {
        match self {
            Primitive::Cuboid(s) => s,
            Primitive::Cylinder(s) => s,
            Primitive::Capsule(s) => s,
            Primitive::Ball(s) => s,
        }
    }
}

struct BodyShape {
    body: usize,
    /// Shape pose in the body frame (URDF cylinders and capsules along Z; parry's along Y).
    local: Isometry3<f64>,
    primitive: Primitive,
    /// The shape's bounding sphere in its own frame: centre (m) and radius (m).
    sphere: (Vector3<f64>, f64),
}

/// A pair of shapes is skipped when the gap between their bounding spheres exceeds the
/// closest distance found so far by more than this, relative to 1 m plus that distance. The
/// gap is a lower bound on the pair's distance (exact to rounding, ~1e-15 m), and parry's GJK
/// stops once its bounds agree to √(10 ε) ≈ 4.7e-8 of the distance, so a skipped pair's
/// distance, as GJK would report it, is above the closest one by at least 1e-6 − 5e-8 of it:
/// it could not have been the minimum, and the clearance is the exhaustive one to the bit
/// (`tests::skipping_far_pairs_gives_the_exhaustive_clearance_to_the_bit`).
const SKIP_MARGIN: f64 = 1e-6;

/// The collision shapes of a vehicle, ready for distance queries.
pub struct ClearanceModel {
    vehicle: Vehicle,
    shapes: Vec<BodyShape>,
}

fn pose(iso: &Isometry3<f64>) -> Pose {
    let t = iso.translation.vector;
    let q = iso.rotation;
    Pose::from_parts(
        DVec3::new(t.x, t.y, t.z),
        DQuat::from_xyzw(q.i, q.j, q.k, q.w),
    )
}

/// Both clearances at one state (m).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Clearance {
    /// Smallest distance between an arm link and the base or a rotor disk (0 when touching).
    pub arm_to_base: f64,
    /// Height of the vehicle's lowest point above Z = 0.
    pub ground: f64,
}

impl ClearanceModel {
    /// Collects the collision shapes of every body of `vehicle` (a copy of the vehicle is kept).
    pub fn new(vehicle: &Vehicle) -> Self {
        // parry's cylinders and capsules run along Y; the URDF's along Z: turn Y onto Z.
        let y_to_z = Isometry3::from_parts(
            nalgebra::Translation3::identity(),
            UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::FRAC_PI_2),
        );
        let mut shapes = Vec::new();
        for (body, b) in vehicle.bodies.iter().enumerate() {
            for s in &b.collisions {
                let (primitive, local) = match &s.geometry {
                    Geometry::Box { size } => (
                        Primitive::Cuboid(Cuboid::new(DVec3::new(
                            size.x / 2.0,
                            size.y / 2.0,
                            size.z / 2.0,
                        ))),
                        s.origin,
                    ),
                    Geometry::Cylinder { radius, length } => (
                        Primitive::Cylinder(Cylinder::new(length / 2.0, *radius)),
                        s.origin * y_to_z,
                    ),
                    Geometry::Capsule { radius, length } => (
                        Primitive::Capsule(Capsule::new_y(length / 2.0, *radius)),
                        s.origin * y_to_z,
                    ),
                    Geometry::Sphere { radius } => (Primitive::Ball(Ball::new(*radius)), s.origin),
                };
                let sphere = primitive.shape().compute_local_bounding_sphere();
                let c = sphere.center();
                shapes.push(BodyShape {
                    body,
                    local,
                    primitive,
                    sphere: (Vector3::new(c.x, c.y, c.z), sphere.radius()),
                });
            }
        }
        Self {
            vehicle: vehicle.clone(),
            shapes,
        }
    }

    /// Whether the vehicle has collision shapes on the base and on the arm.
    pub fn has_arm_and_base_shapes(&self) -> bool {
        self.shapes.iter().any(|s| s.body == 0) && self.shapes.iter().any(|s| s.body > 0)
    }

    /// Clearances at state x.
    pub fn at(&self, x: &[f64]) -> Clearance {
        self.at_with(x, 1.0)
    }

    /// [`Self::at`] with the bounding spheres' radii scaled by `radius_scale` (1: their true
    /// size; below 1 a planted defect, whose pruning can skip the closest pair).
    fn at_with(&self, x: &[f64], radius_scale: f64) -> Clearance {
        let bodies = world_poses(&self.vehicle, x);
        let placed: Vec<Isometry3<f64>> = self
            .shapes
            .iter()
            .map(|s| bodies[s.body] * s.local)
            .collect();
        // Every arm-to-base pair with the gap between its bounding spheres, nearest first: the
        // nearest pairs set the minimum early, and a pair whose gap exceeds it cannot be the
        // closest (see [`SKIP_MARGIN`]).
        let centre = |i: usize| placed[i] * nalgebra::Point3::from(self.shapes[i].sphere.0);
        let mut pairs: Vec<(f64, usize, usize)> = Vec::new();
        for (i, a) in self.shapes.iter().enumerate().filter(|(_, s)| s.body > 0) {
            for (j, b) in self.shapes.iter().enumerate().filter(|(_, s)| s.body == 0) {
                let gap = (centre(i) - centre(j)).norm() - radius_scale * (a.sphere.1 + b.sphere.1);
                pairs.push((gap, i, j));
            }
        }
        pairs.sort_by(|p, q| p.0.total_cmp(&q.0));
        let mut arm_to_base = f64::INFINITY;
        for &(gap, i, j) in &pairs {
            // Not `break`: a NaN gap (a non-finite pose) sorts last and is never skipped, so
            // such a pair gives the exhaustive loop's result too.
            if gap > arm_to_base + SKIP_MARGIN * (1.0 + arm_to_base) {
                continue;
            }
            if let Ok(d) = parry3d_f64::query::distance(
                &pose(&placed[i]),
                self.shapes[i].primitive.shape(),
                &pose(&placed[j]),
                self.shapes[j].primitive.shape(),
            ) {
                arm_to_base = arm_to_base.min(d.distance.max(0.0));
            }
        }
        let ground = self
            .shapes
            .iter()
            .zip(&placed)
            .map(|(s, p)| {
                s.primitive
                    .support()
                    .support_point(&pose(p), DVec3::new(0.0, 0.0, -1.0))
                    .z
            })
            .fold(f64::INFINITY, f64::min);
        Clearance {
            arm_to_base,
            ground,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vehicle::load_urdf;
    use crate::vehicle::state::StateLayout;

    fn model() -> ClearanceModel {
        ClearanceModel::new(
            &load_urdf(&std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("urdf/muav.urdf"))
                .unwrap(),
        )
    }

    fn state(z: f64, q: [f64; 2]) -> Vec<f64> {
        let l = StateLayout::new(4, q.len());
        let mut x = vec![0.0; l.nx()];
        x[l.position()].copy_from_slice(&[0.0, 0.0, z]);
        x[l.joints()].copy_from_slice(&q);
        x
    }

    /// Arm hanging down: link 1's top face (radius 10 mm) sits at the shoulder, 50 mm below the
    /// CoM, the hub's bottom at −30 mm: 20 mm of clearance; the vehicle's lowest point is
    /// link 2's tip, 0.45 m below the base (z = 2 − 0.05 − 0.4).
    #[test]
    fn arm_down_clearances_are_the_geometric_ones() {
        let c = model().at(&state(2.0, [0.0, 0.0]));
        assert!((c.arm_to_base - 0.02).abs() < 1e-9, "{c:?}");
        assert!((c.ground - 1.55).abs() < 1e-9, "{c:?}");
    }

    /// Shoulder at 120°, elbow straight: link 2 passes through rotor 3's disk (−0.33 m, 0, 0.03).
    #[test]
    fn arm_through_a_propeller_has_zero_clearance() {
        let m = model();
        assert_eq!(
            m.at(&state(2.0, [120f64.to_radians(), 0.0])).arm_to_base,
            0.0
        );
        assert!(
            m.at(&state(2.0, [60f64.to_radians(), 30f64.to_radians()]))
                .arm_to_base
                > 0.01
        );
    }

    /// The arm-to-base clearance by every pair, without skipping any.
    fn exhaustive_arm_to_base(m: &ClearanceModel, x: &[f64]) -> f64 {
        let bodies = world_poses(&m.vehicle, x);
        let placed: Vec<Pose> = m
            .shapes
            .iter()
            .map(|s| pose(&(bodies[s.body] * s.local)))
            .collect();
        let mut arm_to_base = f64::INFINITY;
        for (i, a) in m.shapes.iter().enumerate().filter(|(_, s)| s.body > 0) {
            for (j, b) in m.shapes.iter().enumerate().filter(|(_, s)| s.body == 0) {
                if let Ok(d) = parry3d_f64::query::distance(
                    &placed[i],
                    a.primitive.shape(),
                    &placed[j],
                    b.primitive.shape(),
                ) {
                    arm_to_base = arm_to_base.min(d.distance.max(0.0));
                }
            }
        }
        arm_to_base
    }

    /// Seeded states over the whole joint range (the arm through the hub and the rotor disks
    /// included) and tilted attitudes, plus states within a millimetre of contact.
    fn random_states() -> Vec<Vec<f64>> {
        let mut u = crate::test_rng::xorshift_uniform(0x5eed_c1ea);
        let l = StateLayout::new(4, 2);
        let mut states = Vec::new();
        for k in 0..2000 {
            let mut x = vec![0.0; l.nx()];
            x[l.position()].copy_from_slice(&[u(), u(), 2.0 + u()]);
            x[l.roll()] = 0.5 * u();
            x[l.pitch()] = 0.5 * u();
            x[l.yaw()] = 3.0 * u();
            // Every fourth state sweeps the shoulder near the 120° at which link 2 meets rotor
            // 3's disk, so that some clearances are a fraction of a millimetre.
            x[l.joint(0)] = if k % 4 == 0 {
                (112.0 + 6.0 * u()).to_radians()
            } else {
                std::f64::consts::PI * u()
            };
            x[l.joint(1)] = std::f64::consts::PI * u();
            states.push(x);
        }
        states
    }

    /// Skipping the pairs whose bounding spheres are farther apart than the closest pair so
    /// far gives the exhaustive clearance to the bit, touching states (0) included; and it
    /// does skip (otherwise this would test nothing).
    #[test]
    fn skipping_far_pairs_gives_the_exhaustive_clearance_to_the_bit() {
        let m = model();
        let pairs = m.shapes.iter().filter(|s| s.body > 0).count()
            * m.shapes.iter().filter(|s| s.body == 0).count();
        assert!(pairs >= 4, "{pairs} pairs");
        let (mut touching, mut close) = (0, 0);
        for x in random_states() {
            let exhaustive = exhaustive_arm_to_base(&m, &x);
            let c = m.at(&x).arm_to_base;
            assert_eq!(
                c.to_bits(),
                exhaustive.to_bits(),
                "{x:?}: {c} vs {exhaustive}"
            );
            touching += usize::from(c == 0.0);
            close += usize::from(c > 0.0 && c < 1e-3);
        }
        assert!(
            touching > 10 && close > 5,
            "{touching} touching, {close} within 1 mm"
        );
    }

    /// The comparison above can fail: spheres shrunk to a third of their size skip pairs that
    /// can be the closest, and some clearances come out too large.
    #[test]
    fn undersized_bounding_spheres_skip_the_closest_pair() {
        let m = model();
        let wrong = random_states()
            .iter()
            .filter(|x| m.at_with(x, 1.0 / 3.0).arm_to_base > exhaustive_arm_to_base(&m, x))
            .count();
        assert!(wrong > 10, "{wrong} states");
    }
}
