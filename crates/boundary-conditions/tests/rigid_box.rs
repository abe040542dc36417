//! RigidBox behaviour on a shared 250-sphere sample consolidated at 100 kPa.

mod common;
use boundary_conditions::*;
use common::*;
use dem_core::{Domain, World};

#[test]
fn isotropic_compaction_reaches_100_kpa_within_1_percent_and_unbalanced_below_1_percent() {
    let p = rigid();
    for r in [&p.first, &p.second] {
        let s = r.state;
        for (what, v) in [
            ("x", s.lateral_stress[0]),
            ("y", s.lateral_stress[1]),
            ("top", s.axial_stress_top),
            ("bottom", s.axial_stress_bottom),
        ] {
            assert!(rel(v, P0) < 0.01, "{what} stress {v} Pa vs {P0}");
        }
        assert!(
            r.unbalanced < 0.01,
            "unbalanced force ratio {}",
            r.unbalanced
        );
    }
    // Compression positive: the loose cloud contracted and the packing pushes outwards.
    let s = p.first.state;
    assert!(s.volumetric_strain > 0.3, "eps_v = {}", s.volumetric_strain);
    assert!(s.axial_strain > 0.0 && s.lateral_strain[0] > 0.0 && s.lateral_strain[1] > 0.0);
    assert!(s.mean_stress() > 0.0);
    println!(
        "rigid compaction: {} + {} steps, errors {:.2e} / {:.2e}, unbalanced {:.2e} / {:.2e}",
        p.first.steps,
        p.second.steps,
        p.first.stress_error,
        p.second.stress_error,
        p.first.unbalanced,
        p.second.unbalanced
    );
}

#[test]
fn wall_stress_equals_love_weber_stress_with_wall_contacts_within_2_percent() {
    let p = rigid();
    let s = p.boundary.state();
    let lw = specimen_stress(&p.world, &p.boundary).unwrap();
    let pairs = [
        (lw[(0, 0)], s.lateral_stress[0]),
        (lw[(1, 1)], s.lateral_stress[1]),
        (lw[(2, 2)], s.axial_stress()),
    ];
    for (a, b) in pairs {
        assert!(rel(a, b) < 0.02, "Love-Weber {a} Pa vs wall {b} Pa");
    }
    // Moment balance of every grain makes the tensor symmetric in equilibrium (the
    // off-diagonal terms themselves need not vanish: wall resultants can be off-centre).
    let asym = (lw - lw.transpose()).abs().max();
    assert!(asym < 0.02 * P0, "antisymmetric part {asym} Pa");
    println!(
        "LW {:?} walls {:?}",
        [lw[(0, 0)], lw[(1, 1)], lw[(2, 2)]],
        pairs
    );
}

#[test]
fn drained_compression_holds_lateral_stress_within_2_percent_and_deviator_rises() {
    let p = rigid();
    let mut world = p.world.clone();
    let mut b = p.boundary.clone();
    b.reset_reference();
    // I = 0.2 * 6 mm * sqrt(2650 / 1e5) = 2e-4: twice the paper's cap, to keep the test short.
    b.set_axial_control(AxialControl::StrainRate {
        rate: 0.2,
        allow_dynamic: true,
    })
    .unwrap();
    let mut worst: f64 = 0.0;
    let mut q_at = Vec::new();
    run_to_strain(&mut b, &mut world, 0.003, 100, 60_000, |b, _| {
        let s = b.state();
        for v in s.lateral_stress {
            worst = worst.max(rel(v, P0));
        }
        q_at.push((s.axial_strain, s.deviator()));
        // Volume from the walls is exactly the product of the wall separations.
        let w = b.sizes();
        assert_eq!(s.volume, w[0] * w[1] * w[2]);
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
    println!("rigid drained: worst lateral {worst:.4}, q(0.02%) = {q0:.0}, q(0.1%) = {q1:.0}, q(0.29%) = {q3:.0}");
}

#[test]
#[ignore = "slow: a 5 % constant-volume shear"]
fn constant_volume_keeps_volume_within_1e_4_up_to_5_percent_axial_strain() {
    let p = rigid();
    let mut world = p.world.clone();
    let mut b = p.boundary.clone();
    b.reset_reference();
    b.set_lateral_control(LateralControl::ConstantVolume)
        .unwrap();
    // A geometric check: rate 2/s (I ~ 2e-3, dynamic on purpose) reaches 5 % quickly.
    b.set_axial_control(AxialControl::StrainRate {
        rate: 2.0,
        allow_dynamic: true,
    })
    .unwrap();
    let v0 = b.state().volume;
    let mut worst: f64 = 0.0;
    run_to_strain(&mut b, &mut world, 0.05, 100, 100_000, |b, _| {
        worst = worst.max(rel(b.state().volume, v0));
    });
    let s = b.state();
    assert!(s.axial_strain >= 0.05);
    assert!(worst < 1e-4, "volume drift {worst}");
    // The lateral walls moved out equally: eps_x = eps_y = -(eps_a)/2 to first order.
    assert!((s.lateral_strain[0] - s.lateral_strain[1]).abs() < 1e-12);
    assert!((s.lateral_strain[0] + 0.5 * s.axial_strain).abs() < 0.1 * s.axial_strain);
    println!(
        "rigid constant volume: drift {worst:e}, lateral stress {:?}",
        s.lateral_stress
    );
}

#[test]
fn axial_stress_servo_tracks_a_sinusoidal_deviator() {
    let p = rigid();
    let mut world = p.world.clone();
    let mut b = p.boundary.clone();
    let amp = 30e3;
    let period = 0.01;
    let t0 = world.time();
    let mut worst: f64 = 0.0;
    let mut n = 0;
    while world.time() - t0 < period {
        let t = world.time() - t0;
        let target = P0 + amp * (2.0 * std::f64::consts::PI * t / period).sin();
        b.set_axial_control(AxialControl::Stress { target })
            .unwrap();
        b.step(&mut world).unwrap();
        n += 1;
        if t > 0.1 * period {
            worst = worst.max((b.state().axial_stress_top - target).abs() / amp);
        }
    }
    assert!(worst < 0.1, "tracking error {worst} of the amplitude");
    println!("rigid sine servo: {n} steps, worst error {worst:.4} x amplitude");
}

#[test]
fn fast_grains_never_escape_a_closing_box() {
    let spec = testing::CloudSpec::for_solid_fraction(120, 2e-3, 4e-3, 0.15, 1.0, 5, false);
    let mut particles = testing::random_cloud(&spec).unwrap();
    for i in 0..particles.len() {
        let u = |k| 2.0 * testing::seeded_unit(9, (3 * i + k) as u64) - 1.0;
        let v = dem_core::Vec3::new(u(0), u(1), u(2)) * 3.0; // up to 3 m/s per component
        particles.set_velocity(i, v).unwrap();
    }
    let cfg = common::world_config();
    let mut world = World::new(particles, Domain::Open, common::prep_law(), cfg).unwrap();
    let mut b = RigidBox::new(&world, RigidBoxConfig::new(spec.lo, spec.hi)).unwrap();
    b.set_isotropic_target(1e6).unwrap(); // walls close at the speed cap
    for _ in 0..4000 {
        b.step(&mut world).unwrap();
    }
    let pos = b.wall_positions();
    let pr = world.particles();
    let mut inside = 0;
    for i in 0..pr.len() {
        let x = pr.position[i];
        if (0..3).all(|a| x[a] > pos[2 * a] && x[a] < pos[2 * a + 1]) {
            inside += 1;
        }
    }
    assert_eq!(inside, pr.len());
    assert!(b.state().volumetric_strain > 0.05, "the box closed in");
}

#[test]
fn drained_run_is_bitwise_identical_with_1_and_2_threads() {
    let p = rigid();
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
            (
                world.particles().position.clone(),
                b.wall_positions(),
                b.state(),
            )
        })
    };
    let (x1, w1, s1) = run(1);
    let (x2, w2, s2) = run(2);
    assert_eq!(x1, x2);
    assert_eq!(w1, w2);
    assert_eq!(s1, s2);
}

#[test]
fn extension_gives_negative_axial_strain_and_compression_positive() {
    let p = rigid();
    for (rate, sign) in [(0.5, 1.0), (-0.5, -1.0)] {
        let mut world = p.world.clone();
        let mut b = p.boundary.clone();
        b.set_axial_control(AxialControl::StrainRate {
            rate,
            allow_dynamic: true,
        })
        .unwrap();
        for _ in 0..2000 {
            b.step(&mut world).unwrap();
        }
        let s = b.state();
        let expected = rate * (world.time() - p.world.time());
        assert!(
            (s.axial_strain - expected).abs() < 1e-9,
            "eps_a {} vs rate x t {}",
            s.axial_strain,
            expected
        );
        assert!(s.axial_strain * sign > 0.0);
        // Loading raises the axial stress above the confinement, unloading lowers it.
        assert!(
            (s.axial_stress_top - P0) * sign > 0.0,
            "top {}",
            s.axial_stress_top
        );
    }
}

#[test]
fn energy_supplied_by_moving_walls_balances_the_world_and_wall_contacts() {
    let p = rigid();
    let mut world = p.world.clone();
    let mut b = p.boundary.clone();
    b.set_axial_control(AxialControl::StrainRate {
        rate: 0.5,
        allow_dynamic: true,
    })
    .unwrap();
    // KE + E_pp + D_pp + D_damping (world, which books the wall forces' work on the grains
    // as external work) + E_wall_contacts + D_wall_contacts = work of the moving walls.
    let total = |w: &World<Law>, b: &RigidBox<Law>| {
        let e = b.energy();
        let we = w.energy();
        we.balance() + we.ledger.external_work + e.stored_elastic + e.dissipated - e.work_input
    };
    let (t0, w0) = (total(&world, &b), b.energy().work_input);
    for _ in 0..3000 {
        b.step(&mut world).unwrap();
    }
    let work = b.energy().work_input - w0;
    let drift = total(&world, &b) - t0;
    assert!(work > 0.0, "compressing walls do positive work: {work}");
    assert!(
        drift.abs() < 1e-3 * work,
        "balance drift {drift} J for wall work {work} J"
    );
    println!("energy: wall work {work:e} J, drift {drift:e} J");
}

#[test]
fn lateral_walls_are_frictionless_and_platen_friction_caps_the_shear_force() {
    let r = 3e-3;
    let (lo, hi) = (
        dem_core::Vec3::zeros(),
        dem_core::Vec3::new(0.02, 0.02, 0.02),
    );
    // Grain 0 pressed into the bottom platen, grain 1 into the x- wall, both sliding.
    let pts = vec![
        dem_core::Vec3::new(0.01, 0.01, 0.99 * r),
        dem_core::Vec3::new(0.99 * r, 0.01, 0.012),
    ];
    let mut particles = dem_core::Particles::new(pts, vec![r, r], 2650.0).unwrap();
    particles
        .set_prescribed_velocity(0, Some(dem_core::Vec3::new(0.1, 0.0, 0.0)))
        .unwrap();
    particles
        .set_prescribed_velocity(1, Some(dem_core::Vec3::new(0.0, 0.1, 0.0)))
        .unwrap();
    let mut world = World::new(particles, Domain::Open, shear_law(), world_config()).unwrap();
    let mut cfg = RigidBoxConfig::new(lo, hi);
    cfg.platen_friction = 0.3;
    let mut b = RigidBox::new(&world, cfg).unwrap();
    for _ in 0..200 {
        b.step(&mut world).unwrap();
    }
    let c = b.wall_contacts();
    let bottom = c.iter().find(|c| c.wall == BOTTOM).unwrap();
    let side = c.iter().find(|c| c.wall == 0).unwrap();
    let (f0, f1) = (bottom.force_on_particle, side.force_on_particle);
    // Sliding on the platen: |f_t| = 0.3 f_n, opposing the motion (-x).
    assert!(
        (f0.x.abs() / f0.z - 0.3).abs() < 1e-9 && f0.x < 0.0,
        "{f0:?}"
    );
    // The lateral wall pushes along +x only.
    assert!(f1.x > 0.0 && f1.y == 0.0 && f1.z == 0.0, "{f1:?}");
}

#[test]
fn a_checkpointed_box_and_world_resume_bitwise() {
    let p = rigid();
    let mut world = p.world.clone();
    let mut b = p.boundary.clone();
    b.set_axial_control(AxialControl::StrainRate {
        rate: 0.2,
        allow_dynamic: true,
    })
    .unwrap();
    for _ in 0..200 {
        b.step(&mut world).unwrap();
    }
    let ws = serde_json::to_string(&world).unwrap();
    let bs = serde_json::to_string(&b).unwrap();
    let mut world2: World<Law> = serde_json::from_str(&ws).unwrap();
    let mut b2: RigidBox<Law> = serde_json::from_str(&bs).unwrap();
    for _ in 0..300 {
        b.step(&mut world).unwrap();
        b2.step(&mut world2).unwrap();
    }
    assert_eq!(world.particles().position, world2.particles().position);
    assert_eq!(b.wall_positions(), b2.wall_positions());
    assert_eq!(b.state(), b2.state());
}

#[test]
fn a_20_percent_step_of_the_isotropic_target_settles_without_overshoot() {
    let p = rigid();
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

/// A world and its rigid box.
type BoxedSample = (World<Law>, RigidBox<Law>);

/// Two copies of the rigid sample in a box rebuilt at its walls, drained at `rate` \[1/s\]
/// under the lateral stress P0 with a checked step of 0.9 times its limit: one to step as a
/// `Boundary`, one to step as a dem-core external body.
fn box_pair(rate: f64) -> (BoxedSample, BoxedSample) {
    let p = rigid();
    let pos = p.boundary.wall_positions();
    let mut cfg = *p.boundary.config();
    cfg.lo = dem_core::Vec3::new(pos[0], pos[2], pos[4]);
    cfg.hi = dem_core::Vec3::new(pos[1], pos[3], pos[5]);
    cfg.time_step = TimeStepPolicy::Check;
    let mut w1 = p.world.clone();
    let mut b1 = RigidBox::new(&w1, cfg).unwrap();
    let dt = 0.9 * b1.stable_time_step(&w1);
    w1.set_time_step(dt).unwrap();
    b1.set_lateral_control(LateralControl::Stress { target: P0 })
        .unwrap();
    b1.set_axial_control(AxialControl::StrainRate {
        rate,
        allow_dynamic: true,
    })
    .unwrap();
    ((w1.clone(), b1.clone()), (w1, b1))
}

#[test]
fn stepping_as_a_dem_core_external_body_gives_the_same_bits() {
    let ((mut w1, mut b1), (mut w2, mut b2)) = box_pair(0.2);
    for _ in 0..300 {
        b1.step(&mut w1).unwrap();
        w2.step_with(&mut [&mut b2]).unwrap();
    }
    assert_eq!(w1.particles().position, w2.particles().position);
    assert_eq!(b1.wall_positions(), b2.wall_positions());
    assert!(b1.state().axial_strain > 0.0);
}

/// The box's per-wall candidate lists (rebuilt at neighbour-list rebuilds and when a wall
/// has moved half a skin) against a box that visits every particle (stepped as a dem-core
/// external body, where it cannot see the rebuilds): the same bits over a run with
/// neighbour-list rebuilds and a platen travel of more than a skin.
#[test]
fn wall_candidate_lists_give_the_same_bits_as_visiting_every_particle() {
    let ((mut w1, mut b1), (mut w2, mut b2)) = box_pair(8.0);
    let (rebuilds0, top0) = (w1.rebuild_count(), b1.wall_positions()[5]);
    for _ in 0..6000 {
        b1.step(&mut w1).unwrap();
        w2.step_with(&mut [&mut b2]).unwrap();
    }
    let travel = top0 - b1.wall_positions()[5];
    eprintln!(
        "{} rebuilds, top platen travel {travel:.3e} m (skin {:.3e} m)",
        w1.rebuild_count() - rebuilds0,
        w1.skin()
    );
    assert!(w1.rebuild_count() >= rebuilds0 + 2);
    // Lists rebuilt for wall travel too (every half skin).
    assert!(travel > 1.5 * w1.skin());
    assert_eq!(w1.particles().position, w2.particles().position);
    assert_eq!(w1.particles().velocity, w2.particles().velocity);
    assert_eq!(b1.wall_positions(), b2.wall_positions());
    assert_eq!(b1.state(), b2.state());
}

#[test]
fn integral_action_removes_the_lateral_lag_of_a_fast_drained_shear() {
    // At 2 /s the lateral walls must keep moving as the sample bulges; a proportional
    // servo holds them there only with a standing stress error. Summed over the second
    // half of the run, the error with integral action is a fraction of it.
    let p = rigid();
    let lag = |beta: f64| {
        let mut world = p.world.clone();
        let mut b = p.boundary.clone();
        let servo = ServoConfig {
            integral_gain: beta,
            ..b.config().servo
        };
        b.set_servo(servo).unwrap();
        b.reset_reference();
        b.set_lateral_control(LateralControl::Stress { target: P0 })
            .unwrap();
        b.set_axial_control(AxialControl::StrainRate {
            rate: 2.0,
            allow_dynamic: true,
        })
        .unwrap();
        let mut errs = Vec::new();
        run_to_strain(&mut b, &mut world, 0.004, 20, 60_000, |b, _| {
            let s = b.state();
            errs.push((s.lateral_stress[0] + s.lateral_stress[1]) / (2.0 * P0) - 1.0);
        });
        let late = &errs[errs.len() / 2..];
        late.iter().sum::<f64>() / late.len() as f64
    };
    let (p_only, pi) = (lag(0.0), lag(0.005));
    println!("mean lateral error over the second half: P {p_only:+.5}, PI {pi:+.5}");
    assert!(p_only.abs() > 2e-3, "the proportional servo lags: {p_only}");
    assert!(pi.abs() < 0.3 * p_only.abs(), "P {p_only}, PI {pi}");
    // A bad integral gain is refused by name, and the box keeps its servo.
    let mut b = p.boundary.clone();
    let bad = ServoConfig {
        integral_gain: 1.5,
        ..ServoConfig::default()
    };
    let e = b.set_servo(bad).unwrap_err().to_string();
    assert!(e.contains("integral_gain"), "{e}");
}

#[test]
fn a_true_strain_rate_grows_the_logarithmic_strain_at_that_rate_and_the_engineering_rate_the_engineering_strain(
) {
    let p = rigid();
    let rate = 2.0;
    let run = |control: AxialControl| {
        let mut world = p.world.clone();
        let mut b = p.boundary.clone();
        b.reset_reference();
        let h0 = b.state().height;
        b.set_axial_control(control).unwrap();
        let t0 = world.time();
        for _ in 0..3000 {
            b.step(&mut world).unwrap();
        }
        (b.state().height / h0, world.time() - t0)
    };
    let (h, t) = run(AxialControl::TrueStrainRate {
        rate,
        allow_dynamic: true,
    });
    let log_strain = -h.ln();
    assert!(
        (log_strain / (rate * t) - 1.0).abs() < 1e-4,
        "ln(H0/H) {log_strain} vs {}",
        rate * t
    );
    let (h, t) = run(AxialControl::StrainRate {
        rate,
        allow_dynamic: true,
    });
    assert!(
        ((1.0 - h) / (rate * t) - 1.0).abs() < 1e-9,
        "1 - H/H0 {} vs {}",
        1.0 - h,
        rate * t
    );
}
