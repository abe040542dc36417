//! A FlexibleMembrane sample saved to JSON with its world during shearing, and read back,
//! continues bitwise as the saved one.
//!
//! The sample is small and only roughly consolidated (a fixed number of servo steps in the
//! rigid cylinder, then the membrane goes on and the platens start moving at once): what is
//! checked is the resume, not the physics, and it is checked at the hardest time, with the
//! membrane still settling onto the grains, its contacts frictional and sliding.
#![cfg(feature = "membrane")]

use boundary_conditions::testing::{self, CloudSpec};
use boundary_conditions::{
    AxialControl, Boundary, FlexibleMembrane, FlexibleMembraneConfig, LateralControl, RigidCylinder,
};
use dem_core::{Domain, Particles, RollingResistanceLinear, Vec3, World, WorldConfig};
use std::f64::consts::PI;

type Law = RollingResistanceLinear;
/// Cell pressure and compaction target [Pa].
const P0: f64 = 100e3;
/// Servo steps in the rigid cylinder before the membrane goes on.
const RIGID_STEPS: usize = 6000;
/// Axial strain rate of the shear [1/s] (dynamic on purpose: the platen reaches the
/// grains within the test).
const RATE: f64 = 10.0;

/// Grain friction 0.3, no rolling resistance (the membrane and platens get their own
/// sliding friction from the boundary).
fn law() -> Law {
    Law {
        mu: 0.3,
        mu_r: 0.0,
        ..Default::default()
    }
}

/// About 190 grains of radii 2–4 mm: a seeded contact-free cloud of solid fraction 0.3 in a
/// `W x W x W` box, the centres inside the inscribed cylinder kept and moved onto the Z
/// axis. Returns the particles and W [m].
fn cylinder_cloud() -> (Particles, f64) {
    let spec = CloudSpec::for_solid_fraction(280, 2e-3, 4e-3, 0.3, 1.0, 21, false);
    let p = testing::random_cloud(&spec).unwrap();
    let w = spec.hi.x;
    let c = Vec3::new(0.5 * w, 0.5 * w, 0.0);
    let keep: Vec<usize> = (0..p.len())
        .filter(|&i| (p.position[i] - c).xy().norm() + p.radius[i] <= 0.5 * w)
        .collect();
    let x = keep.iter().map(|&i| p.position[i] - c).collect();
    let r = keep.iter().map(|&i| p.radius[i]).collect();
    (Particles::new(x, r, 2650.0).unwrap(), w)
}

/// The sample right after the membrane went on: [`RIGID_STEPS`] servo steps towards 100 kPa
/// in the rigid cylinder, the membrane installed at that radius (frictional, 0.3; platens
/// 0.3) under 100 kPa cell pressure, the top platen then driven at [`RATE`].
fn membrane_sample_under_shear() -> (World<Law>, FlexibleMembrane<Law>) {
    let (p, w) = cylinder_cloud();
    let cfg_world = WorldConfig {
        assumed_contacts: 6,
        ..Default::default()
    };
    let mut world = World::new(p, Domain::Open, law(), cfg_world).unwrap();
    // Element edge about the mean grain diameter at the expected consolidated radius.
    let n_circ = ((2.0 * PI * 0.4 * w / 6e-3).round() as usize).max(3);
    let mut cfg = FlexibleMembraneConfig::new(0.5 * w, 0.0, w, n_circ);
    cfg.n_axial = Some(16);
    cfg.membrane = FlexibleMembrane::quasi_static_membrane(&world, &cfg, 0.025).unwrap();
    cfg.membrane_friction = 0.3;
    cfg.platen_friction = 0.3;
    cfg.servo.max_lateral_speed = 2.0;
    cfg.servo.max_platen_speed = 2.0;
    let mut r = RigidCylinder::new(&world, cfg).unwrap();
    r.set_isotropic_target(P0).unwrap();
    for _ in 0..RIGID_STEPS {
        r.step(&mut world).unwrap();
    }
    eprintln!("rigid phase: {:?}", r.state());
    let mut b = r.install_membrane().unwrap();
    b.set_lateral_control(LateralControl::Stress { target: P0 })
        .unwrap();
    b.reset_reference();
    b.set_axial_control(AxialControl::StrainRate {
        rate: RATE,
        allow_dynamic: true,
    })
    .unwrap();
    (world, b)
}

/// Asserts that two vector lists are equal bit for bit, naming the first difference.
fn assert_same_bits(what: &str, a: &[Vec3], b: &[Vec3]) {
    assert_eq!(a.len(), b.len(), "{what}: lengths");
    let bits = |x: &Vec3| x.map(f64::to_bits);
    if let Some(i) = (0..a.len()).find(|&i| bits(&a[i]) != bits(&b[i])) {
        panic!("{what} differ first at {i}: {:?} vs {:?}", a[i], b[i]);
    }
}

/// Number of grain–membrane contacts and how many of them carry a shear spring.
fn membrane_contacts(b: &FlexibleMembrane<Law>) -> (usize, usize) {
    let c = b.coupled_membrane().unwrap().contacts();
    let loaded = c
        .detector()
        .patches()
        .iter()
        .filter(|p| p.history.shear_force.norm() > 0.0)
        .count();
    (c.contacts().len(), loaded)
}

#[test]
fn a_membrane_sample_saved_during_shearing_resumes_bitwise() {
    let (mut world, mut b) = membrane_sample_under_shear();
    for _ in 0..600 {
        b.step(&mut world).unwrap();
    }
    let (n_contacts, n_loaded) = membrane_contacts(&b);
    eprintln!(
        "at the save: {} grains, {n_contacts} membrane contacts ({n_loaded} with shear), {:?}",
        world.particles().len(),
        b.state()
    );
    assert!(n_contacts > 20 && n_loaded > 10, "{n_contacts} {n_loaded}");
    let ws = serde_json::to_string(&world).unwrap();
    let bs = serde_json::to_string(&b).unwrap();
    let mut world2: World<Law> = serde_json::from_str(&ws).unwrap();
    let mut b2: FlexibleMembrane<Law> = serde_json::from_str(&bs).unwrap();
    // Read back, it reports what was saved, and saves to the same text.
    assert_eq!(b.state(), b2.state());
    assert_eq!(b.stable_time_step(&world), b2.stable_time_step(&world2));
    assert_eq!(serde_json::to_string(&b2).unwrap(), bs);

    let builds = |b: &FlexibleMembrane<Law>| {
        b.coupled_membrane()
            .unwrap()
            .contacts()
            .detector()
            .broad_phase()
            .builds()
    };
    let builds_at_save = builds(&b);
    let (z0, dt0) = (b.platens()[1], world.time_step());
    for _ in 0..600 {
        b.step(&mut world).unwrap();
        b2.step(&mut world2).unwrap();
    }
    // The run moved on: the platen came down, the broad phase rebuilt, contacts slide.
    assert!(b.platens()[1] < z0);
    assert!(builds(&b) > builds_at_save);
    let (n_contacts, n_loaded) = membrane_contacts(&b);
    assert!(n_contacts > 20 && n_loaded > 10, "{n_contacts} {n_loaded}");
    eprintln!(
        "time step {dt0:e} -> {:e}, builds {builds_at_save} -> {}",
        world.time_step(),
        builds(&b)
    );

    let (p1, p2) = (world.particles(), world2.particles());
    assert_same_bits("grain positions", &p1.position, &p2.position);
    assert_same_bits("grain velocities", &p1.velocity, &p2.velocity);
    assert_same_bits("grain spins", &p1.angular_velocity, &p2.angular_velocity);
    assert_eq!(world.time_step().to_bits(), world2.time_step().to_bits());
    let (m1, m2) = (b.membrane().unwrap(), b2.membrane().unwrap());
    assert_same_bits("membrane node positions", m1.positions(), m2.positions());
    assert_same_bits("membrane node velocities", m1.velocities(), m2.velocities());
    let f = |b: &FlexibleMembrane<Law>| b.platen_forces().map(f64::to_bits);
    assert_eq!(f(&b), f(&b2));
    let r = |b: &FlexibleMembrane<Law>| b.ring_forces().map(f64::to_bits);
    assert_eq!(r(&b), r(&b2));
    // Volume, strains and stresses, bit for bit (PartialEq on f64 fields; none is NaN).
    let (s1, s2) = (b.state(), b2.state());
    assert_eq!(s1.volume.to_bits(), s2.volume.to_bits());
    assert_eq!(s1, s2);
    assert_eq!(b.energy(), b2.energy());
    assert_eq!(
        b.coupled_membrane().unwrap().contacts().contacts(),
        b2.coupled_membrane().unwrap().contacts().contacts()
    );
    assert_eq!(b.boundary_contacts(), b2.boundary_contacts());
}
