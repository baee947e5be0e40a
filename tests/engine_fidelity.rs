//! Engine fidelity: the rapier plant conserves what physics conserves, holds a trimmed hover,
//! falls at exactly g, and carries the URDF's mass properties.

use muav_validate::control::trim::{static_trim, InputLimits};
use muav_validate::model::Model;
use muav_validate::plant::{EnginePlant, LinkState, PlantConfig};
use muav_validate::vehicle::{load_urdf, Vehicle};
use nalgebra::Vector3;
use std::path::Path;

fn vehicle() -> Vehicle {
    load_urdf(Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/urdf/muav.urdf"
    )))
    .unwrap()
}

/// `v` with its joints' stops removed: a torque-free motion conserves energy and momenta only
/// away from the stops, and these spin the joints through several radians.
fn without_stops(mut v: Vehicle) -> Vehicle {
    for j in &mut v.joints {
        j.limits.lower = f64::NEG_INFINITY;
        j.limits.upper = f64::INFINITY;
    }
    v
}

/// Kinetic energy, linear momentum and angular momentum about the system CoM.
fn invariants(links: &[LinkState]) -> (f64, Vector3<f64>, Vector3<f64>) {
    let mass: f64 = links.iter().map(|l| l.mass).sum();
    let com = links.iter().map(|l| l.com * l.mass).sum::<Vector3<f64>>() / mass;
    let mut ke = 0.0;
    let mut p = Vector3::zeros();
    let mut h = Vector3::zeros();
    for l in links {
        ke += 0.5 * l.mass * l.velocity.norm_squared()
            + 0.5 * l.angular_velocity.dot(&(l.inertia * l.angular_velocity));
        p += l.velocity * l.mass;
        h += (l.com - com).cross(&(l.velocity * l.mass)) + l.inertia * l.angular_velocity;
    }
    (ke, p, h)
}

/// A generic state: base translating and spinning about all axes, arm swinging.
fn generic_state() -> Vec<f64> {
    vec![
        0.1, -0.2, 1.0, 0.2, -0.1, 0.3, 0.4, -0.6, // ξ
        0.3, -0.2, 0.1, 0.8, -0.5, 1.2, 2.0, -3.0, // ξ̇
    ]
}

/// Largest relative drift of (KE, |P|, |H|) over `seconds` of torque-free motion.
fn torque_free_drift(dt: f64, seconds: f64, keep_default_damping: bool) -> [f64; 3] {
    let v = without_stops(vehicle());
    let config = PlantConfig {
        dt,
        substeps: 1,
        gravity: 0.0,
    };
    let mut plant = if keep_default_damping {
        EnginePlant::new_with_default_damping_for_tests(&v, config).unwrap()
    } else {
        EnginePlant::new(&v, config).unwrap()
    };
    plant.set_state(&generic_state()).unwrap();
    let (ke0, p0, h0) = invariants(&plant.link_states());
    let steps = (seconds / dt).round() as usize;
    let zero = vec![0.0; 6];
    let mut worst = [0.0f64; 3];
    for _ in 0..steps {
        plant.step(&zero).unwrap();
    }
    let (ke, p, h) = invariants(&plant.link_states());
    worst[0] = worst[0].max(((ke - ke0) / ke0).abs());
    worst[1] = worst[1].max((p - p0).norm() / p0.norm());
    worst[2] = worst[2].max((h - h0).norm() / h0.norm());
    worst
}

// The engine integrates with a first-order scheme (semi-implicit Euler, linearly implicit
// gyroscopic terms): the drift of the invariants is O(dt). The bound is 2e-3 at
// dt = 1e-3 over 10 s; at dt = 1e-4 the drift must shrink about tenfold (we require ≥ 5×, which
// still rejects any scheme of order < 0.7).
#[test]
fn torque_free_motion_conserves_energy_and_momenta() {
    let coarse = torque_free_drift(1e-3, 10.0, false);
    let fine = torque_free_drift(1e-4, 10.0, false);
    println!(
        "drift dt=1e-3: KE {:.3e}  P {:.3e}  H {:.3e}",
        coarse[0], coarse[1], coarse[2]
    );
    println!(
        "drift dt=1e-4: KE {:.3e}  P {:.3e}  H {:.3e}",
        fine[0], fine[1], fine[2]
    );
    for (i, name) in ["kinetic energy", "linear momentum", "angular momentum"]
        .iter()
        .enumerate()
    {
        assert!(
            coarse[i] < 2e-3,
            "{name} drift {:.3e} at dt = 1e-3",
            coarse[i]
        );
        // Linear momentum is conserved to rounding by construction (no external force); it
        // cannot shrink tenfold from 1e-15, so only require the bound there.
        if coarse[i] > 1e-10 {
            assert!(
                fine[i] < coarse[i] / 5.0,
                "{name}: {:.3e} at 1e-4 vs {:.3e} at 1e-3",
                fine[i],
                coarse[i]
            );
        }
    }
}

/// Planted defect: rapier's default multibody damping (0.1 on every free angular DOF) left on
/// must make the torque-free check fail.
#[test]
fn default_joint_damping_is_caught_by_the_torque_free_check() {
    let drift = torque_free_drift(1e-3, 10.0, true);
    println!(
        "drift with default damping: KE {:.3e}  H {:.3e}",
        drift[0], drift[2]
    );
    assert!(
        drift[0] > 2e-3 || drift[2] > 2e-3,
        "the planted damping went unnoticed: {drift:?}"
    );
}

fn hover_holds(q: [f64; 2]) {
    let v = vehicle();
    let model = Model::new(&v, 9.81);
    let trim = static_trim(
        &model,
        &InputLimits::from_vehicle(&v),
        [0.3, -0.2, 2.0],
        0.4,
        &q,
    )
    .unwrap();
    let mut plant = EnginePlant::new(&v, PlantConfig::default()).unwrap();
    plant.set_state(&trim.state).unwrap();
    let mut worst_pos = 0.0f64;
    let mut worst_ang = 0.0f64;
    for _ in 0..10_000 {
        plant.step(&trim.inputs).unwrap();
        let x = plant.state();
        for (i, (xi, ti)) in x.iter().zip(&trim.state).take(8).enumerate() {
            if i < 3 {
                worst_pos = worst_pos.max((xi - ti).abs());
            } else {
                worst_ang = worst_ang.max((xi - ti).abs());
            }
        }
    }
    println!("hover q = {q:?}: max position error {worst_pos:.3e} m, max angle error {worst_ang:.3e} rad");
    // At an exact equilibrium the engine's accelerations are rounding (~1e-16 relative), which
    // integrate to ~1e-12 over 10 s; 1e-9 is the bound and leaves margin.
    assert!(worst_pos < 1e-9 && worst_ang < 1e-9);
}

#[test]
fn hover_with_arm_down_stays_put() {
    hover_holds([0.0, 0.0]);
}

#[test]
fn hover_with_elbow_bent_stays_put() {
    hover_holds([0.0, std::f64::consts::FRAC_PI_2]);
}

/// Mean CoM acceleration over 1 s of free fall from `x0` at dt = 1e-3.
fn free_fall_acceleration(x0: &[f64]) -> Vector3<f64> {
    let v = vehicle();
    let dt = 1e-3;
    let mut plant = EnginePlant::new(
        &v,
        PlantConfig {
            dt,
            substeps: 1,
            gravity: 9.81,
        },
    )
    .unwrap();
    plant.set_state(x0).unwrap();
    let com_velocity = |links: &[LinkState]| {
        let m: f64 = links.iter().map(|l| l.mass).sum();
        links
            .iter()
            .map(|l| l.velocity * l.mass)
            .sum::<Vector3<f64>>()
            / m
    };
    let v0 = com_velocity(&plant.link_states());
    let steps = 1000;
    for _ in 0..steps {
        plant.step(&[0.0; 6]).unwrap();
    }
    let v1 = com_velocity(&plant.link_states());
    (v1 - v0) / (steps as f64 * dt)
}

#[test]
fn free_fall_accelerates_the_centre_of_mass_at_g() {
    let g = Vector3::new(0.0, 0.0, -9.81);
    // From rest with the arm bent: gravity is the only force and nothing rotates, so the CoM
    // acceleration is g to rounding (1e-9 m/s² allows 1000 steps of accumulated rounding).
    let mut at_rest = vec![0.0; 16];
    at_rest[2] = 5.0;
    at_rest[6] = 0.7;
    at_rest[7] = -1.1;
    let a = free_fall_acceleration(&at_rest);
    println!(
        "free fall from rest: CoM acceleration error {:.3e} m/s²",
        (a - g).norm()
    );
    assert!((a - g).norm() < 1e-9);
    // Spinning and swinging: the engine's first-order treatment of the gyroscopic terms does not
    // conserve linear momentum exactly (2.4e-4 relative drift in 10 s at dt = 1e-3, see the
    // torque-free test), so the mean CoM acceleration deviates by O(dt); 1e-4 m/s² bounds it.
    let a = free_fall_acceleration(&generic_state());
    println!(
        "free fall while spinning: CoM acceleration error {:.3e} m/s²",
        (a - g).norm()
    );
    assert!((a - g).norm() < 1e-4);
}

#[test]
fn engine_mass_properties_equal_the_urdf() {
    let v = vehicle();
    let mut plant = EnginePlant::new(&v, PlantConfig::default()).unwrap();
    for q in [
        [0.0, 0.0],
        [0.0, std::f64::consts::FRAC_PI_2],
        [-1.2, 2.1],
        [2.5, -0.7],
    ] {
        let mut x = vec![0.0; 16];
        x[3] = 0.1;
        x[5] = -0.4;
        x[6] = q[0];
        x[7] = q[1];
        plant.set_state(&x).unwrap();
        let links = plant.link_states();
        let mass: f64 = links.iter().map(|l| l.mass).sum();
        let com = links.iter().map(|l| l.com * l.mass).sum::<Vector3<f64>>() / mass;
        let mut inertia = nalgebra::Matrix3::zeros();
        for l in &links {
            let d = l.com - com;
            inertia += l.inertia
                + (nalgebra::Matrix3::identity() * d.norm_squared() - d * d.transpose()) * l.mass;
        }
        // URDF reference, rotated into the world by the base attitude.
        let reference = v.composite_mass(&q);
        let r = muav_validate::math::rotation::rotation_zyx(x[3], x[4], x[5]);
        let com_ref = r * reference.com;
        let inertia_ref = r * reference.inertia * r.transpose();
        // Rounding only (an eigen-decomposition and an inversion of each inertia in the engine).
        assert!((mass - reference.mass).abs() < 1e-12);
        assert!((com - com_ref).norm() < 1e-12, "CoM {com} vs {com_ref}");
        assert!(
            (inertia - inertia_ref).norm() < 1e-12,
            "inertia off by {:.3e}",
            (inertia - inertia_ref).norm()
        );
    }
}

/// The plant is generic in the number of joints: the 1- and 3-joint fixtures build, hold a
/// trimmed hover and keep their energy in torque-free motion like the paper vehicle.
#[test]
fn other_arm_lengths_hover_and_conserve_energy() {
    for (file, n) in [("arm_1dof.urdf", 1usize), ("arm_3dof.urdf", 3)] {
        let v = load_urdf(
            &Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("tests/data")
                .join(file),
        )
        .unwrap();
        assert_eq!(v.n_joints(), n);
        let model = Model::new(&v, 9.81);
        let q: Vec<f64> = (0..n).map(|j| 0.3 * (j as f64 + 1.0)).collect();
        let trim = static_trim(
            &model,
            &InputLimits::from_vehicle(&v),
            [0.0, 0.0, 1.0],
            0.2,
            &q,
        )
        .unwrap();
        let mut plant = EnginePlant::new(&v, PlantConfig::default()).unwrap();
        plant.set_state(&trim.state).unwrap();
        for _ in 0..2000 {
            plant.step(&trim.inputs).unwrap();
        }
        let x = plant.state();
        let err = x
            .iter()
            .zip(&trim.state)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(err < 1e-9, "{file}: hover drift {err:.3e}");

        let free_vehicle = without_stops(v.clone());
        let mut free = EnginePlant::new(
            &free_vehicle,
            PlantConfig {
                dt: 1e-3,
                substeps: 1,
                gravity: 0.0,
            },
        )
        .unwrap();
        let mut x0 = trim.state.clone();
        let nq = 6 + n;
        for (i, xi) in x0[nq..].iter_mut().enumerate() {
            *xi = 0.5 - 0.2 * i as f64;
        }
        free.set_state(&x0).unwrap();
        let (ke0, _, _) = invariants(&free.link_states());
        for _ in 0..5000 {
            free.step(&vec![0.0; 4 + n]).unwrap();
        }
        let (ke, _, _) = invariants(&free.link_states());
        // Same first-order bound as the paper vehicle (2e-3 over 10 s at dt = 1e-3).
        assert!(
            ((ke - ke0) / ke0).abs() < 2e-3,
            "{file}: energy drift {:.3e}",
            (ke - ke0) / ke0
        );
    }
}
