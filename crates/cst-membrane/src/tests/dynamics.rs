//! Dynamics: energy conservation and decay, stability, blow-up detection, extremes,
//! determinism, prescribed motion, reference reset, mass and mass scaling.

use nalgebra::Vector3;

use crate::geometry::ClosingCaps;
use crate::membrane::kinetic_energy;
use crate::tests::max_norm;
use crate::{
    cylinder, rectangle, CylinderSpec, Membrane, MembraneConfig, MembraneError, MembraneMaterial,
    Wrinkling,
};

const PI: f64 = std::f64::consts::PI;

/// A square drum `L x L`, prestretched equally by `stretch`, edges held, plucked in its
/// fundamental mode with out-of-plane amplitude `amp` \[m\]. Returns the membrane and the
/// analytic angular frequency `w = pi sqrt(2) sqrt(S / rho) / L` (S: prestress).
fn drum(n: usize, stretch: f64, amp: f64, damping: f64) -> (Membrane, f64) {
    let l = 0.1;
    let mat = MembraneMaterial::default();
    let mesh = rectangle(l, l, n, n).unwrap();
    let reference = mesh.positions().to_vec();
    let cfg = MembraneConfig {
        damping,
        ..MembraneConfig::default()
    };
    let mut m = Membrane::new(mesh, cfg).unwrap();
    let eg = 0.5 * (stretch * stretch - 1.0);
    let s = mat.young_modulus / (1.0 - mat.poisson_ratio) * eg;
    let w = PI * 2f64.sqrt() * (s / mat.density).sqrt() / l;
    let tol = 1e-12;
    let mut edge = Vec::new();
    let mut x = Vec::new();
    let mut v = Vec::new();
    for (i, p) in reference.iter().enumerate() {
        x.push(p * stretch);
        let on_edge = p.x < tol || p.y < tol || p.x > l - tol || p.y > l - tol;
        if on_edge {
            edge.push(i);
            v.push(Vector3::zeros());
        } else {
            let shape = (PI * p.x / l).sin() * (PI * p.y / l).sin();
            v.push(Vector3::new(0.0, 0.0, amp * w * shape));
        }
    }
    m.set_positions(&x).unwrap();
    m.set_velocities(&v).unwrap();
    m.prescribe_velocity(&edge, Vector3::zeros()).unwrap();
    (m, w)
}

/// Steps `m` `steps` times at `dt`, returning the central-difference energy
/// `H_n = U(x_n) + 1/2 sum m v_{n-1/2} . v_{n+1/2}` at every step (the quantity the
/// scheme conserves exactly for a linear undamped system) and the trace of `probe`'s z.
fn run_energy(m: &mut Membrane, dt: f64, steps: usize, probe: usize) -> (Vec<f64>, Vec<f64>) {
    let mut h = Vec::with_capacity(steps);
    let mut z = Vec::with_capacity(steps);
    let masses = m.lumped_masses().to_vec();
    for _ in 0..steps {
        let u = m.strain_energy();
        let v_old = m.velocities().to_vec();
        z.push(m.positions()[probe].z);
        m.step(dt, &[]).unwrap();
        let k: f64 = masses
            .iter()
            .zip(v_old.iter().zip(m.velocities()))
            .map(|(mi, (a, b))| 0.5 * mi * a.dot(b))
            .sum();
        h.push(u + k);
    }
    (h, z)
}

#[test]
fn undamped_drum_conserves_energy_and_vibrates_at_the_analytic_frequency() {
    let n = 12;
    let (mut m, w) = drum(n, 1.01, 1e-4, 0.0);
    let u_static = m.strain_energy();
    let centre = (n / 2) * (n + 1) + n / 2;
    let dt = 0.9 * m.critical_time_step().dt;
    let period = 2.0 * PI / w;
    let steps = (10.0 * period / dt) as usize;
    let (h, z) = run_energy(&mut m, dt, steps, centre);
    let e_vib = h[0] - u_static;
    assert!(e_vib > 0.0);
    let (hmin, hmax) = h
        .iter()
        .fold((f64::MAX, f64::MIN), |(a, b), &x| (a.min(x), b.max(x)));
    let drift = (hmax - hmin) / e_vib;
    eprintln!("drum: {steps} steps over 10 periods, energy fluctuation {drift:.3e} of the vibration energy");
    assert!(drift < 1e-4, "energy fluctuation {drift}");
    // Period from the zero up-crossings of the centre node's z (linear interpolation).
    let mut crossings = Vec::new();
    for k in 1..z.len() {
        if z[k - 1] < 0.0 && z[k] >= 0.0 {
            crossings.push((k - 1) as f64 + z[k - 1] / (z[k - 1] - z[k]));
        }
    }
    assert!(crossings.len() >= 8);
    let measured =
        (crossings[crossings.len() - 1] - crossings[0]) / (crossings.len() - 1) as f64 * dt;
    let err = (measured - period).abs() / period;
    eprintln!("drum period {measured:.6e} s vs analytic {period:.6e} s: error {err:.3e}");
    assert!(err < 0.03, "period error {err}");
}

#[test]
fn damped_drum_energy_decays_at_the_mass_proportional_rate() {
    let n = 12;
    let alpha = 30.0;
    let (mut m, w) = drum(n, 1.01, 1e-4, alpha);
    let u_static = m.strain_energy();
    let dt = 0.9 * m.critical_time_step().dt;
    let period = 2.0 * PI / w;
    let per = (period / dt).round() as usize;
    let (h, _) = run_energy(&mut m, dt, 8 * per, 0);
    let e: Vec<f64> = h.iter().map(|x| x - u_static).collect();
    // Sampled once per period the vibration energy strictly decreases ...
    for k in 1..8 {
        assert!(e[k * per] < e[(k - 1) * per], "no decay in period {k}");
    }
    // ... at the modal rate alpha: E(t) = E0 exp(-alpha t).
    let t = (7 * per) as f64 * dt;
    let ratio = e[7 * per] / e[0];
    let expected = (-alpha * t).exp();
    eprintln!("damped drum: E/E0 = {ratio:.4} vs exp(-alpha t) = {expected:.4}");
    assert!(
        (ratio - expected).abs() < 0.05 * expected,
        "{ratio} vs {expected}"
    );
}

/// A capped tube inflated by internal pressure, undamped, from rest.
fn inflated_tube(mat: MembraneMaterial, n_circ: usize) -> (Membrane, ClosingCaps) {
    let (r, h) = (0.1, 0.2);
    let c = cylinder(&CylinderSpec::square_cells(r, h, 0.0, n_circ)).unwrap();
    let cfg = MembraneConfig {
        material: mat,
        ..MembraneConfig::default()
    };
    let mut m = Membrane::new(c.mesh, cfg).unwrap();
    let rings = vec![c.bottom_ring, c.top_ring];
    m.set_pressure_caps(rings.clone()).unwrap();
    let caps = m.closing_caps(rings).unwrap();
    // Hoop strain of order 1e-3.
    m.set_pressure(-1e-3 * mat.young_modulus * mat.thickness / r)
        .unwrap();
    (m, caps)
}

/// Runs at `factor` times the current critical step; returns the relative variation of
/// the total energy `K + U + p V` (the follower pressure on the closed surface derives
/// from the potential `p V`) over the run, relative to the largest strain energy.
fn run_tube(
    m: &mut Membrane,
    caps: &ClosingCaps,
    factor: f64,
    steps: usize,
) -> Result<f64, MembraneError> {
    let masses = m.lumped_masses().to_vec();
    let p = m.pressure();
    let (mut hmin, mut hmax, mut umax) = (f64::MAX, f64::MIN, 0.0f64);
    for _ in 0..steps {
        let u = m.strain_energy() + p * m.enclosed_volume(caps);
        umax = umax.max(m.strain_energy());
        let v_old = m.velocities().to_vec();
        let dt = factor * m.critical_time_step().dt;
        m.step(dt, &[])?;
        let k: f64 = masses
            .iter()
            .zip(v_old.iter().zip(m.velocities()))
            .map(|(mi, (a, b))| 0.5 * mi * a.dot(b))
            .sum();
        hmin = hmin.min(u + k);
        hmax = hmax.max(u + k);
    }
    Ok((hmax - hmin) / umax)
}

#[test]
fn pressurised_membrane_is_bounded_at_0_9_of_critical_step_and_conserves_energy() {
    let (mut m, caps) = inflated_tube(MembraneMaterial::default(), 24);
    let v0 = m.enclosed_volume(&caps);
    let drift = run_tube(&mut m, &caps, 0.9, 3000).unwrap();
    eprintln!("inflated tube at 0.9 dt_crit: energy variation {drift:.3e} of max strain energy");
    assert!(drift < 2e-3, "energy variation {drift}");
    let v = m.enclosed_volume(&caps);
    assert!(v > v0 && v < v0 * 1.01, "volume {v} vs {v0}");
    assert!(max_norm(m.velocities()) < 1.0);
}

#[test]
fn step_above_critical_is_refused_and_forced_blow_up_is_reported() {
    let (mut m, _) = inflated_tube(MembraneMaterial::default(), 16);
    let crit = m.critical_time_step();
    let before = m.positions().to_vec();
    match m.step(1.5 * crit.dt, &[]) {
        Err(MembraneError::TimeStepTooLarge {
            dt,
            critical,
            element,
        }) => {
            assert_eq!(dt, 1.5 * crit.dt);
            assert_eq!(critical, crit.dt);
            assert_eq!(element, crit.element);
        }
        other => panic!("expected refusal, got {other:?}"),
    }
    assert_eq!(
        m.positions(),
        &before[..],
        "a refused step must not change the state"
    );
    // Forced, the scheme goes unstable; the crate must report it, never return NaN.
    let mut outcome = None;
    for _ in 0..2000 {
        match m.step_forced(1.5 * crit.dt, &[]) {
            Ok(_) => {}
            Err(e) => {
                outcome = Some(e);
                break;
            }
        }
    }
    match outcome {
        Some(MembraneError::Diverged { speed, bound, .. }) => {
            assert!(speed > bound || speed.is_nan());
        }
        other => panic!("blow-up not detected: {other:?}"),
    }
    assert!(m
        .positions()
        .iter()
        .all(|p| p.iter().all(|c| c.is_finite())));
    assert!(m
        .velocities()
        .iter()
        .all(|p| p.iter().all(|c| c.is_finite())));
}

#[test]
fn bad_step_inputs_are_rejected_with_the_value() {
    let (mut m, _) = inflated_tube(MembraneMaterial::default(), 8);
    assert!(matches!(
        m.step(-1e-6, &[]),
        Err(MembraneError::InvalidParameter { name: "dt", .. })
    ));
    assert!(matches!(
        m.step(f64::NAN, &[]),
        Err(MembraneError::InvalidParameter { name: "dt", .. })
    ));
    let mut f = vec![Vector3::zeros(); m.n_nodes()];
    f[3].x = f64::INFINITY;
    assert_eq!(
        m.step(1e-6, &f).unwrap_err(),
        MembraneError::NonFinite {
            what: "external_forces",
            node: 3
        }
    );
    assert!(matches!(
        m.step(1e-6, &f[..5]),
        Err(MembraneError::LengthMismatch { got: 5, .. })
    ));
    assert!(matches!(
        m.set_pressure(f64::NAN),
        Err(MembraneError::InvalidParameter {
            name: "pressure",
            ..
        })
    ));
    assert!(matches!(
        m.prescribe_velocity(&[0, 10_000], Vector3::zeros()),
        Err(MembraneError::NodeIndexOutOfRange { node: 10_000, .. })
    ));
}

#[test]
fn extreme_moduli_and_poisson_ratios_are_stable_at_their_own_critical_step() {
    let mut dts = Vec::new();
    for e in [1e4, 1e6, 1e9] {
        for nu in [0.0, 0.3, 0.49, 0.499] {
            let mat = MembraneMaterial {
                young_modulus: e,
                poisson_ratio: nu,
                ..MembraneMaterial::default()
            };
            let (mut m, caps) = inflated_tube(mat, 16);
            let dt = m.critical_time_step().dt;
            if nu == 0.3 {
                dts.push(dt);
            }
            // Four windows of 1000 steps: the energy beats between modes (observed
            // 3e-4 .. 3e-3) but stays bounded; an instability grows exponentially and
            // would leave any bound within a few hundred steps.
            let windows: Vec<f64> = (0..4)
                .map(|_| {
                    run_tube(&mut m, &caps, 1.0, 1000)
                        .unwrap_or_else(|err| panic!("E = {e}, nu = {nu}: {err}"))
                })
                .collect();
            eprintln!("extremes: E = {e:e} Pa, nu = {nu}: dt {dt:.3e} s, energy variation per 1000 steps {:?}",
                windows.iter().map(|w| format!("{w:.1e}")).collect::<Vec<_>>());
            assert!(
                windows.iter().all(|&w| w < 1e-2),
                "E = {e}, nu = {nu}: energy variation {windows:?}"
            );
        }
    }
    // The step scales as 1 / sqrt(E).
    assert!((dts[0] / dts[1] - 10.0).abs() < 1e-9 * 10.0);
    assert!((dts[1] / dts[2] - (1e3f64).sqrt()).abs() < 1e-9 * 31.7);
}

/// The same inflation pressure (3 Pa: hoop strain 1e-3 at E = 1 MPa) on membranes of
/// E = 1e4 .. 1e9 Pa, damped (alpha = 2 c / R) and stepped at 1.0 x the current estimate
/// every step: the soft membrane reaches its static state at large strain (Green
/// strain ~0.07, where the stretch stiffening of the estimate matters), the stiff one at
/// ~1e-6. Undamped, the soft tube at this strain goes into a large-amplitude irregular
/// motion at any step size (0.5 x included), which is physics of a membrane without bending
/// stiffness, not a time-step effect; hence damping here.
#[test]
fn soft_and_stiff_membranes_under_the_same_pressure_settle_at_their_critical_step() {
    for e in [1e4, 1e6, 1e9] {
        for nu in [0.0, 0.49, 0.499] {
            let mat = MembraneMaterial {
                young_modulus: e,
                poisson_ratio: nu,
                ..MembraneMaterial::default()
            };
            let c = cylinder(&CylinderSpec::square_cells(0.1, 0.2, 0.0, 16)).unwrap();
            let cfg = MembraneConfig {
                material: mat,
                damping: 2.0 * mat.wave_speed() / 0.1,
                ..MembraneConfig::default()
            };
            let mut m = Membrane::new(c.mesh, cfg).unwrap();
            m.set_pressure_caps(vec![c.bottom_ring, c.top_ring])
                .unwrap();
            m.set_pressure(-3.0).unwrap();
            let mut steps = 0;
            for _ in 0..4000 {
                let dt = m.critical_time_step().dt;
                m.step(dt, &[])
                    .unwrap_or_else(|err| panic!("E = {e}, nu = {nu}: {err}"));
                steps += 1;
            }
            let e1 = m
                .triangle_resultants()
                .iter()
                .map(|t| -t.principal_strains[1])
                .fold(0.0, f64::max);
            let (ke, u) = (m.kinetic_energy(), m.strain_energy());
            eprintln!("same pressure: E = {e:e}, nu = {nu}: {steps} steps, max Green strain {e1:.3e}, KE/U {:.1e}", ke / u);
            assert!(
                ke < 1e-12 * u,
                "E = {e}, nu = {nu}: not settled, KE {ke} U {u}"
            );
            if e == 1e4 {
                assert!(e1 > 0.05, "soft membrane must be at large strain: {e1}");
            }
        }
    }
}

#[test]
fn results_are_bitwise_identical_with_1_and_2_threads() {
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let c = cylinder(&CylinderSpec::square_cells(0.1, 0.2, 0.0, 64)).unwrap();
            assert!(c.mesh.n_triangles() > 2000);
            let cfg = MembraneConfig {
                wrinkling: Wrinkling::TensionField,
                damping: 50.0,
                ..MembraneConfig::default()
            };
            let mut m = Membrane::new(c.mesh, cfg).unwrap();
            m.set_pressure(3.0).unwrap();
            m.prescribe_velocity(&c.bottom_ring, Vector3::zeros())
                .unwrap();
            m.prescribe_velocity(&c.top_ring, Vector3::new(0.0, 0.0, -1e-3))
                .unwrap();
            let ext: Vec<Vector3<f64>> = (0..m.n_nodes())
                .map(|i| {
                    let s = i as f64;
                    Vector3::new((1.3 * s).sin(), (0.7 * s).cos(), (2.1 * s).sin()) * 1e-4
                })
                .collect();
            let dt = 0.9 * m.critical_time_step().dt;
            for _ in 0..40 {
                m.step(dt, &ext).unwrap();
            }
            (
                m.positions().to_vec(),
                m.velocities().to_vec(),
                m.strain_energy(),
                m.critical_time_step(),
            )
        })
    };
    let a = run(1);
    let b = run(2);
    let bits = |v: &[Vector3<f64>]| -> Vec<u64> {
        v.iter()
            .flat_map(|p| p.iter().map(|c| c.to_bits()).collect::<Vec<_>>())
            .collect()
    };
    assert_eq!(bits(&a.0), bits(&b.0));
    assert_eq!(bits(&a.1), bits(&b.1));
    assert_eq!(a.2.to_bits(), b.2.to_bits());
    assert_eq!(a.3, b.3);
    assert!(a.2 > 0.0, "the run must actually deform the membrane");
}

#[test]
fn clamped_rings_follow_the_platen_and_react_equal_and_opposite() {
    let (r, h) = (0.1, 0.2);
    let mat = MembraneMaterial::default();
    let c = cylinder(&CylinderSpec::square_cells(r, h, 0.0, 24)).unwrap();
    let cfg = MembraneConfig {
        damping: 2.0 * mat.wave_speed() / r,
        ..MembraneConfig::default()
    };
    let mut m = Membrane::new(c.mesh.clone(), cfg).unwrap();
    m.prescribe_velocity(&c.bottom_ring, Vector3::zeros())
        .unwrap();
    let speed = 1e-3;
    m.prescribe_velocity(&c.top_ring, Vector3::new(0.0, 0.0, speed))
        .unwrap();
    let dt = 0.9 * m.critical_time_step().dt;
    let pull_steps = (2e-4 * h / speed / dt).round() as usize; // axial strain 2e-4
    for _ in 0..pull_steps {
        m.step(dt, &[]).unwrap();
    }
    let moved = pull_steps as f64 * dt * speed;
    m.prescribe_velocity(&c.top_ring, Vector3::zeros()).unwrap();
    for _ in 0..3000 {
        m.step(dt, &[]).unwrap();
    }
    for &i in &c.top_ring {
        let d = m.positions()[i] - c.mesh.positions()[i];
        assert!((d.z - moved).abs() < 1e-15 && d.xy().norm() == 0.0);
    }
    for &i in &c.bottom_ring {
        assert_eq!(m.positions()[i], c.mesh.positions()[i]);
    }
    let f = m.nodal_forces();
    let top: Vector3<f64> = c.top_ring.iter().map(|&i| f[i]).sum();
    let bottom: Vector3<f64> = c.bottom_ring.iter().map(|&i| f[i]).sum();
    // The membrane pulls the top ring down and the bottom ring up, equally.
    assert!(top.z < 0.0 && bottom.z > 0.0);
    assert!((top + bottom).norm() < 1e-6 * top.norm());
    // Between free-contraction (uniaxial) and fully restrained hoop stiffness.
    let eps = moved / h;
    let uniaxial = mat.young_modulus * mat.thickness * eps * 2.0 * PI * r;
    let restrained = uniaxial / (1.0 - mat.poisson_ratio.powi(2));
    assert!(
        -top.z > 0.98 * uniaxial && -top.z < 1.02 * restrained,
        "{} vs [{uniaxial}, {restrained}]",
        -top.z
    );
}

#[test]
fn reset_reference_makes_the_current_shape_stress_free() {
    let (mut m, caps) = inflated_tube(MembraneMaterial::default(), 16);
    let mat = m.config().material;
    let dt = 0.9 * m.critical_time_step().dt;
    for _ in 0..300 {
        m.step(dt, &[]).unwrap();
    }
    assert!(m.strain_energy() > 0.0);
    let area_before: f64 = m.element_references().iter().map(|r| r.area).sum();
    m.reset_reference().unwrap();
    assert_eq!(m.strain_energy(), 0.0_f64.max(m.strain_energy()));
    assert!(m.strain_energy() < 1e-28);
    assert!(max_norm(&m.internal_forces()) < 1e-14);
    let area_now: f64 = m.triangle_geometry().iter().map(|g| g.area).sum();
    let mass: f64 = m.lumped_masses().iter().sum();
    assert!((mass - mat.density * mat.thickness * area_now).abs() < 1e-12 * mass);
    assert!(area_now > area_before);
    assert!(m.enclosed_volume(&caps) > 0.0);
}

#[test]
fn lumped_mass_totals_rho_t_a_and_mass_scaling_lengthens_the_step_by_its_root() {
    let mat = MembraneMaterial::default();
    let mesh = cylinder(&CylinderSpec::square_cells(0.1, 0.3, 0.0, 32))
        .unwrap()
        .mesh;
    let area: f64 = crate::geometry::triangle_geometry(mesh.positions(), mesh.triangles())
        .iter()
        .map(|g| g.area)
        .sum();
    let m1 = Membrane::new(mesh.clone(), MembraneConfig::default()).unwrap();
    let total: f64 = m1.lumped_masses().iter().sum();
    assert!((total - mat.density * mat.thickness * area).abs() < 1e-13 * total);
    let m100 = Membrane::new(
        mesh,
        MembraneConfig {
            mass_scale: 100.0,
            ..MembraneConfig::default()
        },
    )
    .unwrap();
    let total100: f64 = m100.lumped_masses().iter().sum();
    assert!((total100 / total - 100.0).abs() < 1e-12);
    let ratio = m100.critical_time_step().dt / m1.critical_time_step().dt;
    assert!((ratio - 10.0).abs() < 1e-12, "ratio {ratio}");
    assert_eq!(kinetic_energy(m1.lumped_masses(), m1.velocities()), 0.0);
}

#[test]
fn resumed_checkpoint_continues_bitwise() {
    let (mut a, _) = inflated_tube(MembraneMaterial::default(), 16);
    let dt = 0.9 * a.critical_time_step().dt;
    for _ in 0..50 {
        a.step(dt, &[]).unwrap();
    }
    a.reset_reference().unwrap();
    a.prescribe_velocity(&[0, 1], Vector3::new(0.0, 0.0, 1e-3))
        .unwrap();
    let json = serde_json::to_string(&a.checkpoint()).unwrap();
    let mut b = Membrane::from_checkpoint(serde_json::from_str(&json).unwrap()).unwrap();
    for _ in 0..50 {
        a.step(dt, &[]).unwrap();
        b.step(dt, &[]).unwrap();
    }
    assert_eq!(a.checkpoint(), b.checkpoint());
    assert!(a.strain_energy() > 0.0);
}

/// Period \[s\] of `z` (sampled every `dt`) from its zero up-crossings.
fn period_of(z: &[f64], dt: f64) -> f64 {
    let mut crossings = Vec::new();
    for k in 1..z.len() {
        if z[k - 1] < 0.0 && z[k] >= 0.0 {
            crossings.push((k - 1) as f64 + z[k - 1] / (z[k - 1] - z[k]));
        }
    }
    assert!(crossings.len() >= 4, "{} crossings", crossings.len());
    (crossings[crossings.len() - 1] - crossings[0]) / (crossings.len() - 1) as f64 * dt
}

#[test]
fn a_node_mass_floor_of_four_times_the_mass_doubles_the_period_and_keeps_the_damping_force() {
    let n = 12;
    let centre = (n / 2) * (n + 1) + n / 2;
    for alpha in [0.0, 30.0] {
        let (mut m, w) = drum(n, 1.01, 1e-4, alpha);
        let floor: Vec<f64> = m.lumped_masses().iter().map(|x| 4.0 * x).collect();
        m.set_node_mass_floor(&floor).unwrap();
        assert_eq!(m.node_masses(), floor);
        let dt = 0.9 * m.critical_time_step().dt;
        // Four times the mass: half the frequency (the element estimate ignores the floor,
        // so it stays conservative).
        let period = 2.0 * 2.0 * PI / w;
        let steps = (6.0 * period / dt) as usize;
        let u_static = m.strain_energy();
        let (mut z, mut e) = (Vec::new(), Vec::new());
        for _ in 0..steps {
            z.push(m.positions()[centre].z);
            e.push(m.strain_energy() - u_static + m.kinetic_energy());
            m.step(dt, &[]).unwrap();
        }
        let measured = period_of(&z, dt);
        let err = (measured - period).abs() / period;
        eprintln!("alpha {alpha}: period {measured:.5e} s vs 2 x the analytic {period:.5e} s");
        assert!(err < 0.03, "period error {err}");
        if alpha > 0.0 {
            // The damping force is that of the lumped mass, alpha m v: on four times the
            // mass the vibration energy decays at alpha / 4.
            let per = (period / dt).round() as usize;
            let t = (4 * per) as f64 * dt;
            let ratio = e[4 * per] / e[0];
            let expected = (-0.25 * alpha * t).exp();
            eprintln!("decay over 4 periods {ratio:.4} vs exp(-alpha t / 4) = {expected:.4}");
            assert!(
                (ratio - expected).abs() < 0.05 * expected,
                "{ratio} vs {expected}"
            );
        }
    }
}

#[test]
fn a_node_mass_floor_below_the_lumped_masses_changes_nothing_and_a_bad_one_is_refused() {
    let (mut a, _) = drum(8, 1.01, 1e-4, 30.0);
    let mut b = a.clone();
    let half: Vec<f64> = b.lumped_masses().iter().map(|x| 0.5 * x).collect();
    b.set_node_mass_floor(&half).unwrap();
    let dt = 0.9 * a.critical_time_step().dt;
    for _ in 0..200 {
        a.step(dt, &[]).unwrap();
        b.step(dt, &[]).unwrap();
    }
    assert_eq!(a.positions(), b.positions());
    assert_eq!(a.velocities(), b.velocities());
    let mut bad = half.clone();
    bad[3] = f64::NAN;
    assert!(matches!(
        b.set_node_mass_floor(&bad),
        Err(MembraneError::InvalidParameter {
            name: "node mass floor",
            ..
        })
    ));
    bad[3] = -1.0;
    assert!(matches!(
        b.set_node_mass_floor(&bad),
        Err(MembraneError::InvalidParameter { value, .. }) if value == -1.0
    ));
    assert!(matches!(
        b.set_node_mass_floor(&half[1..]),
        Err(MembraneError::LengthMismatch { .. })
    ));
    b.set_node_mass_floor(&[]).unwrap();
    assert_eq!(b.node_masses(), b.lumped_masses());
}

#[test]
fn a_step_prepared_ahead_gives_the_same_bits_even_when_the_pressure_changes_in_between() {
    let (mut a, _) = drum(10, 1.01, 1e-4, 30.0);
    let mut b = a.clone();
    let dt = 0.5 * a.critical_time_step().dt;
    for k in 0..300 {
        let c = b.prepare_step();
        assert_eq!(c, b.critical_time_step());
        if k == 150 {
            // After the pass was run ahead: the step must not reuse it.
            a.set_pressure(50.0).unwrap();
            b.set_pressure(50.0).unwrap();
        }
        let ra = a.step(dt, &[]).unwrap();
        let rb = b.step(dt, &[]).unwrap();
        assert_eq!(ra, rb, "step {k}");
    }
    assert_eq!(a.positions(), b.positions());
    assert_eq!(a.nodal_forces(), b.nodal_forces());
}
