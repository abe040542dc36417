//! PeriodicBoundary behaviour on a shared 250-sphere sample consolidated at 100 kPa.

mod common;
use boundary_conditions::*;
use common::*;
use dem_core::{Domain, PeriodicCell, Vec3, World, WorldConfig};

#[test]
fn isotropic_compaction_reaches_100_kpa_within_1_percent_and_unbalanced_below_1_percent() {
    let p = periodic();
    for r in [&p.first, &p.second] {
        let s = r.state;
        for v in [s.lateral_stress[0], s.lateral_stress[1], s.axial_stress_top] {
            assert!(rel(v, P0) < 0.01, "stress {v} Pa vs {P0}");
        }
        assert!(
            r.unbalanced < 0.01,
            "unbalanced force ratio {}",
            r.unbalanced
        );
    }
    let s = p.first.state;
    assert!(s.volumetric_strain > 0.3 && s.mean_stress() > 0.0);
    // The reported stress is the Love-Weber stress of the contacts over the cell volume.
    let lw = specimen_stress(&p.world, &p.boundary).unwrap();
    let st = p.boundary.stress_tensor();
    assert!((lw - st).norm() < 1e-6 * st.norm());
    println!(
        "periodic compaction: {} + {} steps, errors {:.2e} / {:.2e}, unbalanced {:.2e} / {:.2e}",
        p.first.steps,
        p.second.steps,
        p.first.stress_error,
        p.second.stress_error,
        p.first.unbalanced,
        p.second.unbalanced
    );
}

#[test]
fn drained_compression_holds_lateral_stress_within_2_percent_and_deviator_rises() {
    let p = periodic();
    let mut world = p.world.clone();
    let mut b = p.boundary.clone();
    b.reset_reference();
    b.set_axial_control(AxialControl::StrainRate {
        rate: 0.2,
        allow_dynamic: true,
    })
    .unwrap();
    let mut worst: f64 = 0.0;
    let mut q_at = Vec::new();
    run_to_strain(&mut b, &mut world, 0.003, 100, 60_000, |b, world| {
        let s = b.state();
        for v in s.lateral_stress {
            worst = worst.max(rel(v, P0));
        }
        q_at.push((s.axial_strain, s.deviator()));
        // Volume from the cell lengths is the world's cell volume, to round-off.
        let Domain::Periodic(c) = world.domain() else {
            panic!("periodic")
        };
        assert!((s.volume - c.volume()).abs() <= 1e-12 * s.volume);
        let ev = 1.0
            - (1.0 - s.lateral_strain[0]) * (1.0 - s.lateral_strain[1]) * (1.0 - s.axial_strain);
        assert!((ev - s.volumetric_strain).abs() < 1e-12);
    });
    assert!(worst < 0.02, "lateral stress off target by {worst}");
    let q = |e: f64| q_at.iter().find(|(ea, _)| *ea >= e).unwrap().1;
    let (q0, q1, q3) = (q(0.0002), q(0.001), q(0.0029));
    assert!(
        q0 > 0.0 && q1 > q0,
        "deviator {q0} Pa at 0.02 %, {q1} Pa at 0.1 %"
    );
    println!("periodic drained: worst lateral {worst:.4}, q(0.02%) = {q0:.0}, q(0.1%) = {q1:.0}, q(0.29%) = {q3:.0}");
}

#[test]
fn constant_volume_keeps_volume_within_1e_4_up_to_5_percent_axial_strain() {
    let p = periodic();
    let mut world = p.world.clone();
    let mut b = p.boundary.clone();
    b.reset_reference();
    b.set_lateral_control(LateralControl::ConstantVolume)
        .unwrap();
    b.set_axial_control(AxialControl::StrainRate {
        rate: 2.0,
        allow_dynamic: true,
    })
    .unwrap();
    let v0 = b.state().volume;
    let mut worst: f64 = 0.0;
    run_to_strain(&mut b, &mut world, 0.05, 100, 100_000, |_, world| {
        let Domain::Periodic(c) = world.domain() else {
            panic!("periodic")
        };
        worst = worst.max(rel(c.volume(), v0));
    });
    let s = b.state();
    assert!(s.axial_strain >= 0.05);
    assert!(worst < 1e-4, "volume drift {worst}");
    println!(
        "periodic constant volume: drift {worst:e}, lateral stress {:?}",
        s.lateral_stress
    );
}

#[test]
fn axial_stress_servo_tracks_a_sinusoidal_deviator() {
    let p = periodic();
    let mut world = p.world.clone();
    let mut b = p.boundary.clone();
    let amp = 30e3;
    let period = 0.01;
    let t0 = world.time();
    let mut worst: f64 = 0.0;
    while world.time() - t0 < period {
        let t = world.time() - t0;
        let target = P0 + amp * (2.0 * std::f64::consts::PI * t / period).sin();
        b.set_axial_control(AxialControl::Stress { target })
            .unwrap();
        b.step(&mut world).unwrap();
        if t > 0.1 * period {
            worst = worst.max((b.state().axial_stress_top - target).abs() / amp);
        }
    }
    assert!(worst < 0.1, "tracking error {worst} of the amplitude");
    println!("periodic sine servo: worst error {worst:.4} x amplitude");
}

#[test]
fn drained_run_is_bitwise_identical_with_1_and_2_threads() {
    let p = periodic();
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let mut world = p.world.clone();
            let mut b = p.boundary.clone();
            b.set_axial_control(AxialControl::StrainRate {
                rate: 0.2,
                allow_dynamic: true,
            })
            .unwrap();
            for _ in 0..500 {
                b.step(&mut world).unwrap();
            }
            (world.particles().position.clone(), b.state())
        })
    };
    let (x1, s1) = run(1);
    let (x2, s2) = run(2);
    assert_eq!(x1, x2);
    assert_eq!(s1, s2);
}

/// Two grains pressed together and sheared, drifting across the x face of a fixed cell:
/// the pair keeps one contact and its shear spring through the wrap.
#[test]
fn a_grain_crossing_the_periodic_face_keeps_its_contact_and_shear_history() {
    let r = 3e-3;
    let l = 0.03;
    let x0 = l - 2.0 * r; // pair straddles nothing yet; drifts towards x = l
    let particles = dem_core::Particles::new(
        vec![
            Vec3::new(x0, 0.015, 0.015),
            Vec3::new(x0 + 1.99 * r, 0.015, 0.015),
        ],
        vec![r, r],
        2650.0,
    )
    .unwrap();
    let cell = PeriodicCell::orthorhombic(Vec3::zeros(), Vec3::new(l, l, l)).unwrap();
    let cfg = WorldConfig {
        local_damping: 0.0,
        ..Default::default()
    };
    let mut world = World::new(particles, Domain::Periodic(cell), shear_law(), cfg).unwrap();
    // Both drift +x at 1 m/s; grain 1 also slides in y relative to grain 0 (sticking contact).
    world
        .particles_mut()
        .set_velocity(0, Vec3::new(1.0, 0.0, 0.0))
        .unwrap();
    world
        .particles_mut()
        .set_velocity(1, Vec3::new(1.0, 1e-3, 0.0))
        .unwrap();
    world
        .set_prescribed_velocity(0, Some(Vec3::new(1.0, 0.0, 0.0)))
        .unwrap();
    world
        .set_prescribed_velocity(1, Some(Vec3::new(1.0, 1e-3, 0.0)))
        .unwrap();
    let mut b = PeriodicBoundary::new(&world, PeriodicConfig::default()).unwrap();
    let mut shear = Vec::new();
    let mut wrapped = [false; 2];
    let start = world.particles().position.clone();
    for _ in 0..4000 {
        b.step(&mut world).unwrap();
        let c: Vec<_> = world.contacts().collect();
        assert_eq!(c.len(), 1, "exactly one contact at every step");
        shear.push(c[0].shear_force.norm());
        for k in 0..2 {
            if world.particles().position[k].x < start[k].x {
                wrapped[k] = true;
            }
        }
    }
    assert!(wrapped[0] && wrapped[1], "both grains crossed the face");
    // Sticking contact, constant relative velocity: the shear force grows linearly, with no
    // reset at the wrap (a reset would drop it to ~0).
    for w in shear.windows(2).skip(1) {
        assert!(
            w[1] >= w[0] * (1.0 - 1e-9),
            "shear force fell {} -> {}",
            w[0],
            w[1]
        );
    }
    assert!(shear[shear.len() - 1] > 100.0 * shear[1]);
}

#[test]
fn a_checkpointed_cell_and_world_resume_bitwise() {
    let p = periodic();
    let mut world = p.world.clone();
    let mut b = p.boundary.clone();
    b.set_axial_control(AxialControl::StrainRate {
        rate: 0.2,
        allow_dynamic: true,
    })
    .unwrap();
    for _ in 0..210 {
        b.step(&mut world).unwrap();
    }
    let ws = serde_json::to_string(&world).unwrap();
    let bs = serde_json::to_string(&b).unwrap();
    let mut world2: World<Law> = serde_json::from_str(&ws).unwrap();
    let mut b2: PeriodicBoundary<Law> = serde_json::from_str(&bs).unwrap();
    for _ in 0..300 {
        b.step(&mut world).unwrap();
        b2.step(&mut world2).unwrap();
    }
    assert_eq!(world.particles().position, world2.particles().position);
    assert_eq!(b.state(), b2.state());
}

#[test]
fn extension_gives_negative_axial_strain_and_compression_positive() {
    let p = periodic();
    for (rate, sign) in [(0.5, 1.0), (-0.5, -1.0)] {
        let mut world = p.world.clone();
        let mut b = p.boundary.clone();
        b.reset_reference();
        b.set_axial_control(AxialControl::StrainRate {
            rate,
            allow_dynamic: true,
        })
        .unwrap();
        for _ in 0..2000 {
            b.step(&mut world).unwrap();
        }
        let s = b.state();
        assert!(s.axial_strain * sign > 0.0, "eps_a {}", s.axial_strain);
        // Engineering rate: eps_a = rate x t up to the first step, where the previous
        // (consolidation) gradient was still applied.
        let expected = rate * (world.time() - p.world.time());
        assert!((s.axial_strain - expected).abs() < 0.01 * expected.abs());
        assert!(
            (s.axial_stress_top - P0) * sign > 0.0,
            "s_a {}",
            s.axial_stress_top
        );
        // The lateral servo keeps the confinement in both cases.
        assert!(rel(s.lateral_stress_mean(), P0) < 0.02);
    }
}

#[test]
fn a_20_percent_step_of_the_isotropic_target_settles_without_overshoot() {
    let p = periodic();
    let mut world = p.world.clone();
    let mut b = p.boundary.clone();
    let target = 1.2 * P0;
    b.set_isotropic_target(target).unwrap();
    let mut peak: f64 = 0.0;
    let mut reached = None;
    for k in 0..3000 {
        b.step(&mut world).unwrap();
        let s = b.state();
        let m = s.lateral_stress[0]
            .max(s.lateral_stress[1])
            .max(s.axial_stress_top);
        peak = peak.max(m);
        if reached.is_none() && s.lateral_stress_mean() > 0.98 * target {
            reached = Some(k);
        }
    }
    let s = b.state();
    assert!(
        peak < 1.01 * target,
        "overshoot: peak {peak} Pa for {target} Pa"
    );
    assert!(reached.unwrap() < 200, "98 % reached at step {reached:?}");
    assert!(rel(s.lateral_stress_mean(), target) < 0.01);
    println!(
        "step response: peak {:.4} x target, 98 % at step {reached:?}",
        peak / target
    );
}

#[test]
fn a_true_strain_rate_is_the_cells_axial_velocity_gradient() {
    let p = periodic();
    let mut world = p.world.clone();
    let mut b = p.boundary.clone();
    b.reset_reference();
    let rate = 2.0;
    b.set_axial_control(AxialControl::TrueStrainRate {
        rate,
        allow_dynamic: true,
    })
    .unwrap();
    let t0 = world.time();
    for _ in 0..3000 {
        b.step(&mut world).unwrap();
    }
    let log_strain = -(1.0 - b.state().axial_strain).ln();
    let expected = rate * (world.time() - t0);
    assert!(
        (log_strain / expected - 1.0).abs() < 1e-3,
        "ln(H0/H) {log_strain} vs {expected}"
    );
}
