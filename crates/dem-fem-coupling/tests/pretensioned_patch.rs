//! A grain pressed into a flat pre-tensioned circular membrane, through the binding,
//! against the static membrane solution.
//!
//! Model: a circular membrane of radius `a` under uniform isotropic tension T (N/m),
//! clamped at its rim, loaded by a point force F at its centre: for small slopes
//! `T (1/r) d/dr (r dw/dr) = 0` away from the load, so `w(r) = F ln(a/r) / (2 pi T)`.
//! The grain is one contact patch (a point load spread on one triangle's nodes), so the
//! comparison is made on the nodes away from the load (a/4 <= r <= 3a/4), where the
//! discrete load's core does not matter. T comes from the St Venant–Kirchhoff law of
//! cst-membrane under an equibiaxial pre-stretch `lambda`: Green strain
//! `E = (lambda^2 - 1)/2`, `T = t E_mod E / (1 - nu)` (force per current length).
//! The grain is held in place (never integrated); tolerance 5 % (measured 2.8 %).

use cst_membrane::{Membrane, MembraneConfig, Mesh};
use dem_core::{Domain, Particles, RollingResistanceLinear, World, WorldConfig};
use dem_fem_coupling::binding::{CoupledMembrane, CouplingConfig, GrainSide};
use nalgebra::Vector3;
use std::f64::consts::PI;

/// Polar disc of `rings` rings of spacing `a / rings`, ring k with 6k nodes.
fn disc(a: f64, rings: usize) -> (Vec<Vector3<f64>>, Vec<[usize; 3]>, Vec<usize>) {
    let h = a / rings as f64;
    let mut x = vec![Vector3::zeros()];
    let mut start = vec![0usize];
    for k in 1..=rings {
        start.push(x.len());
        for j in 0..6 * k {
            let t = 2.0 * PI * j as f64 / (6 * k) as f64;
            x.push(Vector3::new(
                k as f64 * h * t.cos(),
                k as f64 * h * t.sin(),
                0.0,
            ));
        }
    }
    let mut tris = Vec::new();
    for j in 0..6 {
        tris.push([0, 1 + j, 1 + (j + 1) % 6]);
    }
    for k in 1..rings {
        let (ni, no) = (6 * k, 6 * (k + 1));
        let (si, so) = (start[k], start[k + 1]);
        let (mut i, mut o) = (0usize, 0usize);
        // Walk both rings by angle, always advancing the one whose next node comes first.
        while i < ni || o < no {
            let ti = (i + 1) as f64 / ni as f64;
            let to = (o + 1) as f64 / no as f64;
            let (a0, b0) = (si + i % ni, so + o % no);
            if o < no && (i >= ni || to <= ti) {
                tris.push([a0, b0, so + (o + 1) % no]);
                o += 1;
            } else {
                tris.push([a0, b0, si + (i + 1) % ni]);
                i += 1;
            }
        }
    }
    let rim: Vec<usize> = (start[rings]..x.len()).collect();
    // Counter-clockwise seen from +z: normals point up.
    for t in &mut tris {
        let n = (x[t[1]] - x[t[0]]).cross(&(x[t[2]] - x[t[0]]));
        if n.z < 0.0 {
            t.swap(1, 2);
        }
    }
    (x, tris, rim)
}

#[test]
fn grain_pressed_into_a_pretensioned_disc_matches_the_log_membrane_solution() {
    let (a, rings) = (0.05, 16);
    let lambda: f64 = 1.05;
    let (x0, tris, rim) = disc(a / lambda, rings);
    let mut cfg = MembraneConfig {
        mass_scale: 1e4,
        ..Default::default()
    };
    let mat = cfg.material;
    let tension = mat.thickness * mat.young_modulus * 0.5 * (lambda * lambda - 1.0)
        / (1.0 - mat.poisson_ratio);
    // Near-critical damping of the fundamental drum mode, w = 2.405 c_T / a.
    let c_t = (tension / (mat.density * mat.thickness * cfg.mass_scale)).sqrt();
    cfg.damping = 2.0 * 2.405 * c_t / a;
    let mut m = Membrane::new(Mesh::new(x0.clone(), tris).unwrap(), cfg).unwrap();
    let stretched: Vec<Vector3<f64>> = x0.iter().map(|p| p * lambda).collect();
    m.set_positions(&stretched).unwrap();
    m.prescribe_velocity(&rim, Vector3::zeros()).unwrap();
    // A soft grain law (the static answer does not depend on the contact stiffness).
    let law = RollingResistanceLinear {
        e_mod: 1e6,
        mu: 0.3,
        mu_r: 0.0,
        ..Default::default()
    };
    let rs = 0.004;
    let depth = 0.5e-3;
    let p = Particles::new(vec![Vector3::new(1e-4, 2e-4, rs - depth)], vec![rs], 2650.0).unwrap();
    let mut world = World::new(p, Domain::Open, law, WorldConfig::default()).unwrap();
    let coupling = CouplingConfig {
        grain_side: GrainSide::Positive,
        ..Default::default()
    };
    let mut body = CoupledMembrane::new(m, law, coupling).unwrap();
    let k = 2.0 * dem_core::ContactLaw::stiffness(&law, rs, 0.0).normal;
    let m_min = body
        .membrane()
        .lumped_masses()
        .iter()
        .cloned()
        .fold(f64::INFINITY, f64::min);
    let dt = 0.5
        * body
            .membrane()
            .critical_time_step()
            .dt
            .min((m_min / k).sqrt());
    let period = 2.0 * PI / (2.405 * c_t / a);
    let steps = (6.0 * period / dt) as usize;
    world.compute_forces().unwrap();
    let mut force = 0.0;
    for _ in 0..steps {
        {
            let (parts, _, _, mut sink) = world.force_sink();
            body.compute_contacts(parts, dt, &mut sink).unwrap();
        }
        body.step_membrane(dt).unwrap();
        force = body
            .contacts()
            .contacts()
            .iter()
            .map(|c| c.force_on_sphere.z)
            .sum::<f64>();
    }
    assert!(force > 0.0, "no contact force");
    let mut worst: f64 = 0.0;
    let mut count = 0;
    for (q, q0) in body.membrane().positions().iter().zip(&stretched) {
        let r = q0.xy().norm();
        if r < 0.25 * a || r > 0.75 * a {
            continue;
        }
        let w = -q.z;
        let w_exact = force * (a / r).ln() / (2.0 * PI * tension);
        worst = worst.max((w - w_exact).abs() / w_exact);
        count += 1;
    }
    eprintln!(
        "F {force:.4e} N, T {tension:.3} N/m, {steps} steps of {dt:.2e} s, {count} nodes: worst error {worst:.4}"
    );
    assert!(count > 100);
    assert!(worst < 0.05, "worst relative deflection error {worst}");
}
