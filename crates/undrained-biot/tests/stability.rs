//! Time-step limit of the fluid coupling: the eigenvalue formula against a direct
//! computation, and explicit integration of a coupled sample just below and above the
//! predicted limit.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use undrained_biot::stability::{critical_time_step_with_fluid, fluid_coupling_eigenvalue};
use undrained_biot::{skempton_b, BiotError, ConstantModulus, PorePressure, PorePressureConfig};

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(f64::MIN_POSITIVE)
}

/// Largest eigenvalue of a symmetric positive semi-definite matrix by power iteration.
fn largest_eigenvalue(a: &[Vec<f64>]) -> f64 {
    let n = a.len();
    let mut v: Vec<f64> = (0..n).map(|i| 1.0 + 0.1 * i as f64).collect();
    let mut lambda = 0.0;
    for _ in 0..5000 {
        let w: Vec<f64> = (0..n)
            .map(|i| (0..n).map(|j| a[i][j] * v[j]).sum())
            .collect();
        let norm = w.iter().map(|x| x * x).sum::<f64>().sqrt();
        lambda = v.iter().zip(&w).map(|(x, y)| x * y).sum::<f64>()
            / v.iter().map(|x| x * x).sum::<f64>();
        v = w.into_iter().map(|x| x / norm).collect();
    }
    lambda
}

#[test]
fn fluid_eigenvalue_matches_power_iteration_and_weyl_bound_holds() {
    let mut rng = ChaCha8Rng::seed_from_u64(42);
    for _ in 0..5 {
        let nodes = 6;
        let areas: Vec<[f64; 3]> = (0..nodes)
            .map(|_| {
                [
                    rng.gen_range(-1.0..1.0),
                    rng.gen_range(-1.0..1.0),
                    rng.gen_range(-1.0..1.0),
                ]
            })
            .map(|a: [f64; 3]| [a[0] * 1e-3, a[1] * 1e-3, a[2] * 1e-3])
            .collect();
        let masses: Vec<f64> = (0..nodes).map(|_| rng.gen_range(1e-4..1e-3)).collect();
        let (stiffness, volume) = (4.5e9, 1e-2);
        let lambda = fluid_coupling_eigenvalue(stiffness, volume, &areas, &masses).unwrap();
        // Mass-scaled fluid stiffness (alpha M / V) a_i a_j^T / sqrt(m_i m_j), 18 x 18.
        let dof = 3 * nodes;
        let mut fluid = vec![vec![0.0; dof]; dof];
        for i in 0..dof {
            for j in 0..dof {
                fluid[i][j] = stiffness / volume * areas[i / 3][i % 3] * areas[j / 3][j % 3]
                    / (masses[i / 3] * masses[j / 3]).sqrt();
            }
        }
        assert!(rel(lambda, largest_eigenvalue(&fluid)) < 1e-10);
        // A mechanical part: springs between consecutive nodes along random directions.
        let mut mech = vec![vec![0.0; dof]; dof];
        for e in 0..nodes - 1 {
            let k = rng.gen_range(1e4..1e6);
            let d: [f64; 3] = [
                rng.gen_range(-1.0..1.0),
                rng.gen_range(-1.0..1.0),
                rng.gen_range(-1.0..1.0),
            ];
            let len = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
            for a in 0..3 {
                for b in 0..3 {
                    let kab = k * d[a] * d[b] / (len * len);
                    for (ni, si) in [(e, 1.0), (e + 1, -1.0)] {
                        for (nj, sj) in [(e, 1.0), (e + 1, -1.0)] {
                            mech[3 * ni + a][3 * nj + b] +=
                                si * sj * kab / (masses[ni] * masses[nj]).sqrt();
                        }
                    }
                }
            }
        }
        let lambda_mech = largest_eigenvalue(&mech);
        let total: Vec<Vec<f64>> = (0..dof)
            .map(|i| (0..dof).map(|j| mech[i][j] + fluid[i][j]).collect())
            .collect();
        let lambda_total = largest_eigenvalue(&total);
        let dt_mech = 2.0 / lambda_mech.sqrt();
        let dt_safe = critical_time_step_with_fluid(dt_mech, lambda).unwrap();
        let dt_true = 2.0 / lambda_total.sqrt();
        assert!(
            dt_safe <= dt_true * (1.0 + 1e-9),
            "{dt_safe} > true limit {dt_true}"
        );
        assert!(
            dt_safe >= dt_true / 2f64.sqrt(),
            "bound is at worst a factor sqrt(2) tight"
        );
    }
}

/// A one-node "sample": a piston of area `area` on a skeleton spring `spring`, pushed by
/// the total cell pressure and resisted by the pore pressure from the fluid law. Returns
/// the excess pore pressure after `steps` central-difference steps and the largest
/// displacement seen (infinite if the run blew up into cavitation).
fn piston(
    dt: f64,
    steps: usize,
    damping: f64,
    kf: f64,
) -> (f64, f64, PorePressure<ConstantModulus>) {
    let (mass, area, volume, spring, n) = (0.5, 0.02, 1e-3, 2e6, 0.4);
    let cell = 1e5;
    // A large back pressure keeps the (physical) cavitation limit out of the way.
    let config = PorePressureConfig {
        back_pressure: 1e8,
        ..Default::default()
    };
    let mut pore = PorePressure::new(config, ConstantModulus::new(kf).unwrap()).unwrap();
    let (mut x, mut v) = (0.0f64, 0.0f64);
    let mut max_x = 0.0f64;
    for _ in 0..steps {
        // Inward displacement x compresses the sample: d(eps_v) = area dx / volume.
        let force = cell * area - pore.excess_pressure() * area - spring * x - damping * v;
        v += force / mass * dt;
        let dx = v * dt;
        x += dx;
        if pore.update(area * dx / volume, n).is_err() {
            // Only cavitation can fail here: a blow-up drove u below -p_atm.
            return (f64::NAN, f64::INFINITY, pore);
        }
        max_x = max_x.max(x.abs());
        if !x.is_finite() || max_x > 1.0 {
            break;
        }
    }
    (pore.excess_pressure(), max_x, pore)
}

#[test]
fn coupled_piston_is_stable_just_below_and_unstable_just_above_the_predicted_step() {
    let (mass, area, volume, spring, n, kf) = (0.5f64, 0.02, 1e-3, 2e6, 0.4, 1e10);
    let dt_mech = 2.0 * (mass / spring).sqrt();
    let pore = PorePressure::new(
        PorePressureConfig::default(),
        ConstantModulus::new(kf).unwrap(),
    )
    .unwrap();
    let lambda = fluid_coupling_eigenvalue(
        pore.volumetric_stiffness(n).unwrap(),
        volume,
        &[[area, 0.0, 0.0]],
        &[mass],
    )
    .unwrap();
    let dt_crit = critical_time_step_with_fluid(dt_mech, lambda).unwrap();
    assert!(
        dt_crit < 0.1 * dt_mech,
        "the stiff fluid dominates: {dt_crit} vs {dt_mech}"
    );
    let static_x = 1e5 * area / (spring + kf / n * area * area / volume);
    let (_, below, _) = piston(0.99 * dt_crit, 20_000, 0.0, kf);
    // Central differences near the limit oscillate with amplitude 1/sqrt(1 - (w dt/2)^2),
    // about 7 here, around the equilibrium: bounded, not growing.
    assert!(
        below < 9.0 * static_x,
        "bounded oscillation: {below} vs {static_x}"
    );
    assert!(
        below > 1.5 * static_x,
        "the scheme must have oscillated: {below}"
    );
    let (_, above, _) = piston(1.01 * dt_crit, 20_000, 0.0, kf);
    assert!(
        above > 1e3 * static_x,
        "must blow up above the limit: {above}"
    );
}

#[test]
fn damped_piston_settles_at_skempton_b() {
    let (area, volume, spring, n, kf) = (0.02, 1e-3, 2e6, 0.4, 8e8);
    // Drained bulk modulus of the skeleton seen through the piston: K_d = k V / a^2.
    let kd = spring * volume / (area * area);
    let b = skempton_b(kd, kf, n, 1.0, None).unwrap();
    let mass = 0.5;
    let omega = ((spring + kf / n * area * area / volume) / mass).sqrt();
    let dt = 0.2 * 2.0 / omega;
    let (u, _, pore) = piston(dt, 50_000, 0.4 * mass * omega, kf);
    assert!(rel(u, b * 1e5) < 1e-9, "u/sigma = {} vs B = {b}", u / 1e5);
    assert!(pore.volumetric_strain() > 0.0, "the sample contracted");
}

#[test]
fn stability_inputs_are_validated() {
    let a = [[1e-4, 0.0, 0.0]];
    assert!(matches!(
        fluid_coupling_eigenvalue(1e9, 1.0, &a, &[]),
        Err(BiotError::LengthMismatch { .. })
    ));
    assert!(matches!(
        fluid_coupling_eigenvalue(1e9, 1.0, &a, &[0.0]),
        Err(BiotError::InvalidInput { name: "masses", .. })
    ));
    assert!(fluid_coupling_eigenvalue(1e9, 0.0, &a, &[1.0]).is_err());
    assert!(fluid_coupling_eigenvalue(f64::NAN, 1.0, &a, &[1.0]).is_err());
    assert!(fluid_coupling_eigenvalue(1e9, 1.0, &[[f64::NAN, 0.0, 0.0]], &[1.0]).is_err());
    assert!(critical_time_step_with_fluid(0.0, 1.0).is_err());
    assert!(critical_time_step_with_fluid(1e-6, -1.0).is_err());
    // No fluid: the mechanical step is returned unchanged.
    assert_eq!(critical_time_step_with_fluid(1e-6, 0.0).unwrap(), 1e-6);
}

#[test]
fn paper_scale_membrane_estimate_from_module_docs() {
    // 200 x 300 mm cylinder, membrane 950 kg/m^3 x 0.3 mm, K_f = 2e9 Pa, n = 0.44:
    // lambda = 2 alpha M / (R rho t), dt = 3.5e-6 s (module docs).
    let (r, h, rho_t) = (0.1, 0.3, 950.0 * 3e-4);
    let segments = (64, 96);
    let mut areas = Vec::new();
    let mut masses = Vec::new();
    let da = 2.0 * std::f64::consts::PI * r * h / (segments.0 * segments.1) as f64;
    for i in 0..segments.0 {
        let t = 2.0 * std::f64::consts::PI * (i as f64 + 0.5) / segments.0 as f64;
        for _ in 0..segments.1 {
            areas.push([da * t.cos(), da * t.sin(), 0.0]);
            masses.push(rho_t * da);
        }
    }
    let volume = std::f64::consts::PI * r * r * h;
    let m = 2e9 / 0.44;
    let lambda = fluid_coupling_eigenvalue(m, volume, &areas, &masses).unwrap();
    assert!(rel(lambda, 2.0 * m / (r * rho_t)) < 1e-12);
    let dt = critical_time_step_with_fluid(1.0, lambda).unwrap();
    assert!((dt - 3.5e-6).abs() < 0.1e-6, "dt = {dt}");
}
