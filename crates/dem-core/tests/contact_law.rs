//! Analytic checks of the contact laws: collision duration, Coulomb sticking/sliding,
//! rolling resistance, objectivity under large rigid rotations.

mod common;
// Only the vector strategies are used here.
#[allow(dead_code)]
#[path = "../src/strategies.rs"]
mod strategies;

use common::{LoadBody, PlaneBody};
use dem_core::law::{
    plane_contact, plane_geometry, release_history, rolling_radius, SphereState, SurfaceContact,
};
use dem_core::{
    ContactGeometry, ContactHistory, ContactLaw, ContactLawModel, Domain, ExternalBody,
    LinearSpring, Mat3, Particles, RollingResistanceLinear, Vec3, World, WorldConfig,
};
use proptest::prelude::*;
use std::f64::consts::PI;

const R: f64 = 0.005;
const RHO: f64 = 2650.0;

fn no_damping() -> WorldConfig {
    WorldConfig {
        local_damping: 0.0,
        ..Default::default()
    }
}

/// Head-on collision: returns (measured contact duration, relative energy change, T theory).
fn collide<L: ContactLaw + Clone>(law: L, kn: f64) -> (f64, f64, f64) {
    let v0 = 0.2;
    let p = Particles::new(
        vec![Vec3::zeros(), Vec3::new(0.0, 0.0, 2.0 * R + 1e-6)],
        vec![R, R],
        RHO,
    )
    .unwrap();
    let m = p.mass[0];
    let m_star = 0.5 * m;
    let t_theory = PI * (m_star / kn).sqrt();
    let dt = t_theory / 10_000.0;
    let mut p = p;
    p.set_velocity(0, Vec3::new(0.0, 0.0, v0)).unwrap();
    let mut w = World::new(p, Domain::Open, law, no_damping()).unwrap();
    w.set_time_step(dt).unwrap();
    let e0 = w.energy().balance();
    let mut in_contact = 0u64;
    let mut started = false;
    for _ in 0..100_000 {
        w.step().unwrap();
        let touching = w.particles().force[0].norm() > 0.0;
        if touching {
            in_contact += 1;
            started = true;
        } else if started {
            break;
        }
    }
    assert!(started, "spheres never touched");
    let e1 = w.energy();
    // After separation all energy is kinetic again.
    assert_eq!(e1.elastic, 0.0);
    let v = w.particles().velocity.clone();
    assert!(
        (v[1].z - v0).abs() < 1e-5 * v0 && v[0].z.abs() < 1e-5 * v0,
        "{v:?}"
    );
    (in_contact as f64 * dt, (e1.balance() - e0) / e0, t_theory)
}

#[test]
fn collision_duration_is_pi_sqrt_mstar_over_kn_and_energy_is_conserved_rolling_law() {
    let law = RollingResistanceLinear::default();
    let kn = law.normal_stiffness(R, R);
    assert!(
        (kn - 450e6 * PI * 2.0 * R).abs() < 1e-6 * kn,
        "Eq. A2: K_n = E pi (R1+R2)"
    );
    let (t, de, t_th) = collide(law, kn);
    assert!((t - t_th).abs() / t_th < 2e-4, "duration {t} vs {t_th}");
    assert!(de.abs() < 1e-6, "relative energy change {de}");
}

#[test]
fn collision_duration_and_energy_linear_spring_without_damping() {
    let law = LinearSpring {
        k_n: 1e6,
        k_t: 2.857e5,
        mu: 0.5,
        mu_r: 0.1,
        gamma_n: 0.0,
        gamma_t: 0.0,
    };
    let (t, de, t_th) = collide(law, 1e6);
    assert!((t - t_th).abs() / t_th < 2e-4, "duration {t} vs {t_th}");
    assert!(de.abs() < 1e-6, "relative energy change {de}");
}

#[test]
fn viscous_normal_damping_dissipates_what_the_spheres_lose() {
    let law = LinearSpring {
        gamma_n: 2e4,
        gamma_t: 1e4,
        ..LinearSpring::liggghts_benchmark()
    };
    let mut p = Particles::new(
        vec![Vec3::zeros(), Vec3::new(0.0, 0.0, 2.0 * R + 1e-6)],
        vec![R, R],
        RHO,
    )
    .unwrap();
    p.set_velocity(0, Vec3::new(0.0, 0.0, 0.2)).unwrap();
    let mut w = World::new(p, Domain::Open, law, no_damping()).unwrap();
    w.set_time_step(1e-7).unwrap();
    let e0 = w.energy().balance();
    w.run(20_000).unwrap();
    let e = w.energy();
    assert!(
        e.ledger.viscous > 0.05 * e0,
        "damping must dissipate: {:?}",
        e.ledger
    );
    // The viscous work is booked with the start-of-step velocity while the leapfrog
    // work uses the mid-step average: the mismatch is O(gamma_n dt) = 2e-3 of the
    // dissipated part.
    assert!(
        ((e.balance() - e0) / e0).abs() < 1e-3,
        "balance {} vs {e0}",
        e.balance()
    );
}

/// Sphere pressed on a plane by a 1 N load, then loaded tangentially with a slow ramp.
#[test]
fn sphere_on_wall_sticks_below_mu_fn_and_slides_at_it_dissipating_mu_fn_slip() {
    let law = RollingResistanceLinear::default();
    let n_load = 1.0;
    let kn = law.normal_stiffness(R, 0.0);
    assert!(
        (kn - 450e6 * PI * R).abs() < 1e-6 * kn,
        "wall: r = R1, K_n = E pi R1"
    );
    let ks = kn / law.kn_ks;
    let d0 = n_load / kn;
    let mut p = Particles::new(vec![Vec3::new(0.0, 0.0, R - d0)], vec![R], RHO).unwrap();
    // Rotation suppressed: the test is about sliding, not rolling.
    p.inertia[0] = 1e9;
    let m = p.mass[0];
    let mut w = World::new(p, Domain::Open, law, no_damping()).unwrap();
    let dt = w.time_step();
    let omega_s = (ks / m).sqrt();
    let ramp_time = 100.0 * 2.0 * PI / omega_s;
    let cap = law.mu * n_load;
    let rate = cap / ramp_time;
    let mut plane = PlaneBody::new(Vec3::zeros(), Vec3::z(), 1);
    let mut load = LoadBody {
        particles: vec![0],
        load: move |t: f64| Vec3::new(rate * t, 0.0, -n_load),
        time: 0.0,
        current: Vec3::zeros(),
    };
    let x0 = w.particles().position[0].x;
    let mut max_stick_err: f64 = 0.0;
    let mut max_slide_err: f64 = 0.0;
    let mut slipping = false;
    let steps = (1.5 * ramp_time / dt) as usize;
    // Forces of a step are evaluated at the positions before it moves the sphere.
    let mut x_force = x0;
    for _ in 0..steps {
        x_force = w.particles().position[0].x;
        {
            let bodies: &mut [&mut dyn ExternalBody<RollingResistanceLinear>] =
                &mut [&mut plane, &mut load];
            w.step_with(bodies).unwrap();
        }
        let c = plane.last[0].expect("sphere stays on the wall");
        let fs = c.force - c.force.dot(&c.normal) * c.normal;
        let fnn = c.output.normal_force;
        let t = load.current.x;
        if t < 0.9 * law.mu * fnn {
            assert_eq!(plane.friction, 0.0, "no slip below mu f_n (T = {t})");
            max_stick_err = max_stick_err.max((fs.norm() - t).abs() / cap);
        }
        if t > 1.05 * law.mu * fnn {
            slipping = true;
            max_slide_err = max_slide_err.max((fs.norm() - law.mu * fnn).abs() / cap);
        }
    }
    assert!(slipping);
    assert!(
        max_stick_err < 1e-2,
        "sticking: |f_s| tracks the load, err {max_stick_err}"
    );
    assert!(
        max_slide_err < 1e-9,
        "sliding: |f_s| = mu f_n, err {max_slide_err}"
    );
    let c = plane.last[0].unwrap();
    let fs = c.force - c.force.dot(&c.normal) * c.normal;
    let travel = x_force - x0;
    let slip = travel - fs.norm() / ks;
    let expected = law.mu * c.output.normal_force * slip;
    assert!(
        slip > 10.0 * cap / ks,
        "sphere must slide well beyond the elastic range"
    );
    let rel = (plane.friction - expected).abs() / expected;
    assert!(
        rel < 1e-3,
        "dissipated {} vs mu f_n slip {expected}: {rel}",
        plane.friction
    );
}

fn rolling_world(
    law: RollingResistanceLinear,
    v0: f64,
    w0: Vec3,
) -> World<RollingResistanceLinear> {
    let kn = law.normal_stiffness(R, 0.0);
    let d0 = 1.0 / kn;
    let mut p = Particles::new(vec![Vec3::new(0.0, 0.0, R - d0)], vec![R], RHO).unwrap();
    p.set_velocity(0, Vec3::new(v0, 0.0, 0.0)).unwrap();
    p.set_angular_velocity(0, w0).unwrap();
    World::new(p, Domain::Open, law, no_damping()).unwrap()
}

#[test]
fn rolling_sphere_stops_with_moment_capped_at_mu_r_fn_rm() {
    let law = RollingResistanceLinear {
        mu_r: 0.1,
        ..Default::default()
    };
    let v0 = 0.5;
    let arm = R - 0.5 / law.normal_stiffness(R, 0.0);
    let mut w = rolling_world(law, v0, Vec3::new(0.0, v0 / arm, 0.0));
    let m = w.particles().mass[0];
    let ke0 = w.energy().kinetic_translational + w.energy().kinetic_rotational;
    let mut plane = PlaneBody::new(Vec3::zeros(), Vec3::z(), 1);
    let mut load = LoadBody {
        particles: vec![0],
        load: |_t: f64| Vec3::new(0.0, 0.0, -1.0),
        time: 0.0,
        current: Vec3::zeros(),
    };
    let rm = rolling_radius(R, 0.0);
    assert_eq!(rm, R, "R_m = R1 against a wall");
    let mut max_ratio: f64 = 0.0;
    // Theory: 0.7 m v0^2 = mu_r N R_m theta, theta = s / R.
    let s_theory = 0.7 * m * v0 * v0 / (law.mu_r * 1.0);
    let t_stop = 1.4 * m * v0 / law.mu_r;
    let steps = (2.0 * t_stop / w.time_step()) as usize;
    for _ in 0..steps {
        let bodies: &mut [&mut dyn ExternalBody<RollingResistanceLinear>] =
            &mut [&mut plane, &mut load];
        w.step_with(bodies).unwrap();
        let c = plane.last[0].expect("stays in contact");
        let mr = plane.history[0].rolling_moment.norm();
        max_ratio = max_ratio.max(mr / (law.mu_r * c.output.normal_force * rm));
    }
    assert!(
        max_ratio <= 1.0 + 1e-12,
        "|M_r| / (mu_r f_n R_m) = {max_ratio}"
    );
    assert!(
        max_ratio > 0.999,
        "the cap must be reached while rolling: {max_ratio}"
    );
    let p = w.particles();
    assert!(
        p.velocity[0].norm() < 1e-3 * v0,
        "stopped: v = {}",
        p.velocity[0]
    );
    let s = p.position[0].x;
    assert!(
        (s - s_theory).abs() / s_theory < 1e-2,
        "distance {s} vs {s_theory}"
    );
    let rel = (plane.rolling - ke0).abs() / ke0;
    assert!(
        rel < 1e-2,
        "rolling dissipation {} vs initial KE {ke0}",
        plane.rolling
    );
}

#[test]
fn twisting_rotation_produces_no_rolling_moment() {
    let law = RollingResistanceLinear::default();
    let mut w = rolling_world(law, 0.0, Vec3::new(0.0, 0.0, 50.0));
    let mut plane = PlaneBody::new(Vec3::zeros(), Vec3::z(), 1);
    let mut load = LoadBody {
        particles: vec![0],
        load: |_t: f64| Vec3::new(0.0, 0.0, -1.0),
        time: 0.0,
        current: Vec3::zeros(),
    };
    for _ in 0..2000 {
        let bodies: &mut [&mut dyn ExternalBody<RollingResistanceLinear>] =
            &mut [&mut plane, &mut load];
        w.step_with(bodies).unwrap();
        assert!(plane.last[0].is_some());
        assert_eq!(plane.history[0].rolling_moment.norm(), 0.0);
    }
    assert!((w.particles().angular_velocity[0].z - 50.0).abs() < 1e-12);
    assert_eq!(plane.rolling, 0.0);
}

#[test]
fn zero_rolling_friction_gives_no_moment_and_no_rolling_history() {
    for law in [RollingResistanceLinear {
        mu_r: 0.0,
        ..Default::default()
    }] {
        let g = ContactGeometry {
            normal: Vec3::x(),
            overlap: 1e-5,
            rel_velocity: Vec3::new(0.0, 1e-3, 0.0),
            rel_rotation: Vec3::new(0.0, 1e-2, 1e-2),
            mean_spin_normal: 0.0,
            r1: R,
            r2: R,
            m_eff: 1e-3,
            dt: 1e-6,
        };
        let mut h = ContactHistory::default();
        for _ in 0..10 {
            let o = law.contact(&g, &mut h);
            assert_eq!(o.moment, Vec3::zeros());
            assert_eq!(o.rolling_dissipation, 0.0);
        }
        assert_eq!(h.rolling_moment, Vec3::zeros());
        assert_eq!(law.stiffness(R, R).rolling, 0.0);
    }
    let ls = LinearSpring {
        mu_r: 0.0,
        ..LinearSpring::liggghts_benchmark()
    };
    assert_eq!(ls.stiffness(R, R).rolling, 0.0);
}

fn rotation(axis: Vec3, angle: f64) -> Mat3 {
    *nalgebra::Rotation3::from_axis_angle(&nalgebra::Unit::new_normalize(axis), angle).matrix()
}

/// Two touching spheres turned rigidly through 90 degrees in 2000 steps, about an axis
/// perpendicular to the normal and about a skew axis (twist included).
#[test]
fn rigid_rotation_keeps_shear_and_rolling_magnitude_and_turns_them_with_the_pair() {
    let law = RollingResistanceLinear {
        mu: 10.0,
        mu_r: 10.0,
        ..Default::default()
    };
    let overlap = 1e-5;
    let dist = 2.0 * R - overlap;
    let (l1, l2) = (R - 0.5 * overlap, R - 0.5 * overlap);
    for axis in [Vec3::z(), Vec3::new(1.0, 1.0, 1.0).normalize()] {
        let n0 = Vec3::x();
        let fs0 = Vec3::new(0.0, 0.3, 0.1);
        let m0 = Vec3::new(0.0, -1e-4, 2e-4);
        let mut h = ContactHistory {
            shear_force: fs0,
            rolling_moment: m0,
        };
        let steps = 2000;
        let total = 0.5 * PI;
        let dt = 1e-6;
        let omega = axis * (total / (steps as f64 * dt));
        let mut o = Default::default();
        for k in 1..=steps {
            let rot = rotation(axis, total * k as f64 / steps as f64);
            let n = rot * n0;
            // Rigid body velocities about the pair centre c = 0.
            let (x1, x2) = (-0.5 * dist * n, 0.5 * dist * n);
            let (v1, v2) = (omega.cross(&x1), omega.cross(&x2));
            let rel = v1 - v2 + (l1 * omega + l2 * omega).cross(&n);
            let g = ContactGeometry {
                normal: n,
                overlap,
                rel_velocity: rel,
                rel_rotation: Vec3::zeros(),
                mean_spin_normal: omega.dot(&n) * dt,
                r1: R,
                r2: R,
                m_eff: 1e-3,
                dt,
            };
            o = law.contact(&g, &mut h);
        }
        let _: dem_core::ContactOutput = o;
        let rot = rotation(axis, total);
        let rel_mag = (h.shear_force.norm() - fs0.norm()).abs() / fs0.norm();
        assert!(rel_mag < 1e-9, "shear magnitude drift {rel_mag}");
        let rel_mr = (h.rolling_moment.norm() - m0.norm()).abs() / m0.norm();
        assert!(rel_mr < 1e-9, "rolling magnitude drift {rel_mr}");
        let dir = (h.shear_force - rot * fs0).norm() / fs0.norm();
        assert!(dir < 2e-3, "shear force must turn with the pair: {dir}");
        let dirm = (h.rolling_moment - rot * m0).norm() / m0.norm();
        assert!(
            dirm < 2e-3,
            "rolling moment must turn with the pair: {dirm}"
        );
        assert!(
            h.shear_force.dot(&(rot * n0)).abs() < 1e-12,
            "stays tangential"
        );
    }
}

#[test]
fn rigid_rotation_of_a_fresh_contact_creates_no_shear_force() {
    let law = RollingResistanceLinear::default();
    let overlap = 1e-5;
    let dist = 2.0 * R - overlap;
    let l = R - 0.5 * overlap;
    let axis = Vec3::new(0.3, 1.0, -0.2).normalize();
    let mut h = ContactHistory::default();
    let dt = 1e-6;
    let omega = axis * 1000.0;
    let mut fn_mag = 0.0;
    for k in 0..3000 {
        let rot = rotation(axis, 1000.0 * dt * k as f64);
        let n = rot * Vec3::x();
        let (x1, x2) = (-0.5 * dist * n, 0.5 * dist * n);
        let rel = omega.cross(&x1) - omega.cross(&x2) + (2.0 * l * omega).cross(&n);
        let g = ContactGeometry {
            normal: n,
            overlap,
            rel_velocity: rel,
            rel_rotation: Vec3::zeros(),
            mean_spin_normal: omega.dot(&n) * dt,
            r1: R,
            r2: R,
            m_eff: 1e-3,
            dt,
        };
        fn_mag = law.contact(&g, &mut h).normal_force;
    }
    assert!(
        h.shear_force.norm() < 1e-12 * fn_mag,
        "spurious shear {}",
        h.shear_force
    );
}

/// The friction coefficient can be changed mid-run (preparation then shearing friction):
/// a sphere held by mu = 0.6 under a tangential load of 0.4 mu_0 f_n starts sliding when
/// mu drops to 0.2, and the stored shear force is capped at the new limit.
#[test]
fn lowering_friction_mid_run_releases_a_sticking_sphere_at_the_new_cap() {
    let law = RollingResistanceLinear::default();
    let n_load = 1.0;
    let d0 = n_load / law.normal_stiffness(R, 0.0);
    let mut p = Particles::new(vec![Vec3::new(0.0, 0.0, R - d0)], vec![R], RHO).unwrap();
    p.inertia[0] = 1e9;
    let mut w = World::new(p, Domain::Open, law, WorldConfig::default()).unwrap();
    let mut plane = PlaneBody::new(Vec3::zeros(), Vec3::z(), 1);
    let t_load = 0.4 * law.mu * n_load;
    let mut load = LoadBody {
        particles: vec![0],
        load: move |_t: f64| Vec3::new(t_load, 0.0, -n_load),
        time: 0.0,
        current: Vec3::zeros(),
    };
    let mut run = |w: &mut World<RollingResistanceLinear>, plane: &mut PlaneBody, steps| {
        for _ in 0..steps {
            let bodies: &mut [&mut dyn ExternalBody<RollingResistanceLinear>] =
                &mut [&mut *plane, &mut load];
            w.step_with(bodies).unwrap();
        }
    };
    run(&mut w, &mut plane, 3000);
    let x_stuck = w.particles().position[0].x;
    assert_eq!(plane.friction, 0.0, "sticks at 0.4 mu f_n");
    let shear = plane.history[0].shear_force.norm();
    assert!(
        (shear - t_load).abs() < 1e-3 * t_load,
        "|f_s| = {shear} carries the load"
    );
    w.set_law(RollingResistanceLinear { mu: 0.2, ..law })
        .unwrap();
    run(&mut w, &mut plane, 3000);
    assert!(
        w.particles().position[0].x > x_stuck + 1e-4,
        "slides after the change"
    );
    let c = plane.last[0].unwrap();
    let shear = plane.history[0].shear_force.norm();
    assert!(
        (shear - 0.2 * c.output.normal_force).abs() < 1e-9,
        "capped at the new mu"
    );
    assert!(plane.friction > 0.0);
    assert!(w
        .set_law(RollingResistanceLinear { mu: -1.0, ..law })
        .is_err());
    assert!(w.set_local_damping(1.0).is_err());
}

#[test]
fn the_step_estimate_scales_with_the_safety_factor_and_factors_past_the_measured_edge_are_refused()
{
    let p = Particles::new(
        vec![Vec3::new(0.0, 0.0, 0.0), Vec3::new(1.9e-3, 0.0, 0.0)],
        vec![1e-3, 1e-3],
        2650.0,
    )
    .unwrap();
    let mut w = World::new(
        p,
        Domain::Open,
        RollingResistanceLinear::default(),
        WorldConfig::default(),
    )
    .unwrap();
    let base = w.stable_time_step();
    w.set_safety_factor(2.0 * w.config().safety_factor).unwrap();
    let doubled = w.stable_time_step();
    assert!(
        (doubled / base - 2.0).abs() < 1e-12,
        "estimate {doubled} is twice {base}"
    );
    w.set_safety_factor(dem_core::MAX_SAFETY_FACTOR).unwrap();
    for bad in [dem_core::MAX_SAFETY_FACTOR * 1.001, 0.0, -0.5, f64::NAN] {
        match w.set_safety_factor(bad) {
            Err(dem_core::Error::InvalidParameter { name, reason, .. }) => {
                assert_eq!(name, "safety_factor");
                assert!(reason.contains("2.8"), "{reason}");
            }
            other => panic!("{bad}: {other:?}"),
        }
    }
    assert_eq!(w.config().safety_factor, dem_core::MAX_SAFETY_FACTOR);
}

/// `contact` against its two halves, `carry_history` then `contact_carried` (what the force
/// kernel calls, in two passes over a block of pairs), as bits.
fn split_matches_whole<L: ContactLaw>(law: &L, g: &ContactGeometry, h0: ContactHistory) {
    let (mut whole, mut split) = (h0, h0);
    let a = law.contact(g, &mut whole);
    law.carry_history(g, &mut split);
    let b = law.contact_carried(g, &mut split);
    assert_eq!(format!("{a:?} {whole:?}"), format!("{b:?} {split:?}"));
}

proptest! {
    /// Over random geometries and histories, sticking and sliding, with and without
    /// rolling resistance: the split law gives the whole law's bits, for both laws and
    /// for the enum a configuration names.
    #[test]
    fn carry_history_then_contact_carried_gives_the_bits_of_contact(
        n in strategies::unit_vector(),
        overlap in 1e-7f64..1e-4,
        v in strategies::vector(0.5),
        w in strategies::vector(1e-3),
        spin in -1e-3f64..1e-3,
        (r1, r2) in (1e-3f64..1e-2, 1e-3f64..1e-2),
        fs in strategies::vector(50.0),
        mr in strategies::vector(0.1),
        mu_r in prop_oneof![Just(0.0), 0.01f64..0.5],
    ) {
        let g = ContactGeometry {
            normal: n,
            overlap,
            rel_velocity: v,
            rel_rotation: w,
            mean_spin_normal: spin,
            r1,
            r2,
            m_eff: 1e-3,
            dt: 1e-6,
        };
        let h = ContactHistory { shear_force: fs, rolling_moment: mr };
        let paper = RollingResistanceLinear { mu_r, ..Default::default() };
        let hooke = LinearSpring { mu_r, ..LinearSpring::liggghts_benchmark() };
        for h0 in [h, ContactHistory::default()] {
            split_matches_whole(&paper, &g, h0);
            split_matches_whole(&hooke, &g, h0);
            split_matches_whole(&ContactLawModel::from(paper), &g, h0);
            split_matches_whole(&ContactLawModel::from(hooke), &g, h0);
        }
    }
}

/// A sphere against a plane through the two-pass route a boundary takes for a block of
/// candidates (`plane_geometry`, the carry, the carried law, `SurfaceContact::from_output`,
/// or `release_history` when clear), against `plane_contact`: the same contact, lost
/// energy and history, bit for bit.
fn two_passes_match_plane_contact<L: ContactLaw>(
    law: &L,
    s: &SphereState,
    plane: (Vec3, Vec3, Vec3),
    h0: ContactHistory,
) {
    let (point, normal, velocity) = plane;
    let dt = 1e-6;
    let (mut whole, mut split) = (h0, h0);
    let a = plane_contact(law, s, point, normal, velocity, &mut whole, dt);
    let b = match plane_geometry(s, point, normal, velocity, dt) {
        Some(g) => {
            law.carry_history(&g, &mut split);
            let out = law.contact_carried(&g, &mut split);
            (Some(SurfaceContact::from_output(s.position, &g, out)), 0.0)
        }
        None => (None, release_history(law, s.radius, &mut split)),
    };
    assert_eq!(format!("{a:?} {whole:?}"), format!("{b:?} {split:?}"));
}

proptest! {
    /// Over random spheres touching or clear of a random plane, fresh and loaded
    /// histories, with and without rolling resistance: the rigid box's two-pass wall
    /// contacts give `plane_contact`'s bits (and release a clear contact's history the
    /// same way, booking the same lost energy).
    #[test]
    fn a_plane_contact_in_two_passes_gives_the_bits_of_plane_contact(
        normal in strategies::unit_vector(),
        depth in -1e-4f64..1e-4,
        v in strategies::vector(0.5),
        w in strategies::vector(100.0),
        plane_v in strategies::vector(0.1),
        r in 1e-3f64..1e-2,
        fs in strategies::vector(50.0),
        mr in strategies::vector(0.1),
        mu_r in prop_oneof![Just(0.0), 0.01f64..0.5],
    ) {
        let point = Vec3::new(0.01, -0.02, 0.03);
        let s = SphereState {
            position: point + (r - depth) * normal,
            velocity: v,
            angular_velocity: w,
            radius: r,
            mass: 2650.0 * 4.0 / 3.0 * PI * r * r * r,
        };
        let h = ContactHistory { shear_force: fs, rolling_moment: mr };
        let paper = RollingResistanceLinear { mu_r, ..Default::default() };
        let hooke = LinearSpring { mu_r, ..LinearSpring::liggghts_benchmark() };
        for h0 in [h, ContactHistory::default()] {
            two_passes_match_plane_contact(&paper, &s, (point, normal, plane_v), h0);
            two_passes_match_plane_contact(&hooke, &s, (point, normal, plane_v), h0);
            two_passes_match_plane_contact(&ContactLawModel::from(paper), &s, (point, normal, plane_v), h0);
        }
    }
}

/// `steps` geometries through `law` twice: once carrying the history from step to step,
/// once with a fresh history each step. Returns whether the forces, moments and normal
/// forces were equal at every step (`==`: a zero's sign aside) and the carried history
/// stayed fresh.
fn history_free_over<L: ContactLaw>(law: &L, steps: &[ContactGeometry]) -> bool {
    let mut carried = ContactHistory::default();
    steps.iter().all(|g| {
        let a = law.contact(g, &mut carried);
        let b = law.contact(g, &mut ContactHistory::default());
        a.force == b.force
            && a.moment == b.moment
            && a.normal_force == b.normal_force
            && carried.is_fresh()
    })
}

proptest! {
    /// A law without sliding friction or rolling resistance says it carries no history,
    /// and over a random sequence of contact steps (sliding in every direction, spinning)
    /// a fresh history each step gives the forces of the carried one; with friction or
    /// rolling resistance it says it carries one, and the shear spring does remember.
    #[test]
    fn a_law_carries_history_exactly_when_it_has_friction_or_rolling_resistance(
        steps in proptest::collection::vec(
            (strategies::unit_vector(), 1e-7f64..1e-4, strategies::vector(0.5),
             strategies::vector(1e-3), -1e-3f64..1e-3),
            2..12,
        ),
        (r1, r2) in (1e-3f64..1e-2, 0.0f64..1e-2),
        mu in prop_oneof![Just(0.0), 0.05f64..0.8],
        mu_r in prop_oneof![Just(0.0), 0.01f64..0.5],
    ) {
        let geoms: Vec<ContactGeometry> = steps
            .iter()
            .map(|&(normal, overlap, rel_velocity, rel_rotation, mean_spin_normal)| {
                ContactGeometry {
                    normal,
                    overlap,
                    rel_velocity,
                    rel_rotation,
                    mean_spin_normal,
                    r1,
                    r2,
                    m_eff: 1e-3,
                    dt: 1e-6,
                }
            })
            .collect();
        let paper = RollingResistanceLinear { mu, mu_r, ..Default::default() };
        let hooke = LinearSpring { mu, mu_r, ..LinearSpring::liggghts_benchmark() };
        let keeps = mu > 0.0 || mu_r > 0.0;
        prop_assert_eq!(paper.carries_history(), keeps);
        prop_assert_eq!(hooke.carries_history(), keeps);
        prop_assert_eq!(ContactLawModel::from(paper).carries_history(), keeps);
        prop_assert_eq!(ContactLawModel::from(hooke).carries_history(), keeps);
        if !keeps {
            prop_assert!(history_free_over(&paper, &geoms));
            prop_assert!(history_free_over(&hooke, &geoms));
            prop_assert!(history_free_over(&ContactLawModel::from(paper), &geoms));
        } else if mu > 0.0 {
            // Sticking friction: the second step's shear force includes the first's.
            let mut h = ContactHistory::default();
            paper.contact(&geoms[0], &mut h);
            prop_assert!(!h.is_fresh());
        }
    }
}
