//! Pressure–volume curve of a capped latex tube (R = 25 mm, H = 100 mm), each point reached
//! by dynamic relaxation, against the small-strain thin-wall solution.
//!
//! Run: `cargo run --release -p cst-membrane --example inflated_tube`

use cst_membrane::{cylinder, CylinderSpec, Membrane, MembraneConfig, MembraneError};

fn main() -> Result<(), MembraneError> {
    let (r, h) = (0.025, 0.1);
    let tube = cylinder(&CylinderSpec::square_cells(r, h, 0.0, 48))?;
    let mut config = MembraneConfig::default();
    let mat = config.material;
    config.damping = 2.0 * mat.wave_speed() / r; // near-critical for the breathing mode
    let mut m = Membrane::new(tube.mesh, config)?;
    let rings = vec![tube.bottom_ring, tube.top_ring];
    m.set_pressure_caps(rings.clone())?;
    let caps = m.closing_caps(rings)?;
    let v0 = m.enclosed_volume(&caps);
    println!(
        "# {} triangles, latex E = {} Pa, nu = {}, t = {} m",
        m.n_triangles(),
        mat.young_modulus,
        mat.poisson_ratio,
        mat.thickness
    );
    println!("# p [Pa]   V/V0     hoop strain (FE, Green)   hoop strain (linear theory)");
    for k in 1..=8 {
        let p = 25.0 * k as f64;
        m.set_pressure(-p)?; // outward normals: inflation is a negative pressure
        for _ in 0..4000 {
            let dt = 0.9 * m.critical_time_step().dt;
            m.step(dt, &[])?;
        }
        let res = m.triangle_resultants();
        // Hoop = the larger principal stretch here; compression-positive output, so negate.
        let hoop = -res.iter().map(|t| t.principal_strains[1]).sum::<f64>() / res.len() as f64;
        let linear = p * r * (1.0 - mat.poisson_ratio / 2.0) / (mat.young_modulus * mat.thickness);
        println!(
            "{p:8.1}  {:.5}  {hoop:.5e}               {linear:.5e}",
            m.enclosed_volume(&caps) / v0
        );
    }
    Ok(())
}
