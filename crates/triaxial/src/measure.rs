//! Where the specimen is and how dense it is: the paper's 95 % measurement sphere of any
//! [`Boundary`] and the porosity inside it, and the porosity from a boundary's volume.

use crate::error::{Result, TriaxialError};
use boundary_conditions::Boundary;
use dem_core::{ContactLaw, Domain, Particles, World};
use granular_stats::{porosity_in_sphere, MeasurementSphere, PorosityMeasurement};

/// Porosity \[-\] of the specimen from its boundary volume \[m^3\] (rigid box and periodic cell:
/// grains are inside, or counted once across periodic faces).
pub fn boundary_porosity(p: &Particles, volume: f64) -> f64 {
    1.0 - p.solid_volume() / volume
}

/// The specimen's 95 % measurement sphere (design §8, paper Section 3.1): centred at the
/// specimen's centre, with a diameter of 0.95 times the specimen's smallest width \[m\]
/// (rigid box: wall to wall in x, y and z; periodic cell: the smallest distance between
/// opposite cell faces; membrane: the diameter of the deformed membrane, centred on its
/// axis half-way between the platens).
///
/// Errors: [`TriaxialError::Stats`] for a degenerate specimen (a non-positive width).
pub fn specimen_measurement_sphere<L: ContactLaw, B: Boundary<L> + ?Sized>(
    world: &World<L>,
    boundary: &B,
) -> Result<MeasurementSphere> {
    let Some((centre, width)) = boundary.specimen_extent(world) else {
        return Err(TriaxialError::Unsupported {
            what: "a measurement sphere for a boundary that does not report its specimen's extent (Boundary::specimen_extent), or a periodic cell on an open domain",
            alternative: "implement Boundary::specimen_extent for the boundary; prepare periodic samples with triaxial::prepare, which builds the periodic domain",
        });
    };
    Ok(MeasurementSphere::paper(centre, width)?)
}

/// Porosity and void ratio inside [`specimen_measurement_sphere`], with exact sphere–sphere
/// intersection volumes (granular-stats). In a periodic cell every periodic image of a
/// grain that reaches the sphere counts: the sphere's diameter is 95 % of the cell width, so
/// a grain straddling a face can reach it through two images.
///
/// Errors: those of [`specimen_measurement_sphere`] and of
/// [`granular_stats::porosity_in_sphere`] (no grain in the sphere, bad particle data).
pub fn porosity_in_measurement_sphere<L: ContactLaw, B: Boundary<L> + ?Sized>(
    world: &World<L>,
    boundary: &B,
) -> Result<PorosityMeasurement> {
    let sphere = specimen_measurement_sphere(world, boundary)?;
    let p = world.particles();
    match world.domain() {
        Domain::Open => Ok(porosity_in_sphere(&p.position, &p.radius, &sphere)?),
        Domain::Periodic(cell) => {
            let (mut x, mut r) = (Vec::new(), Vec::new());
            for (xi, &ri) in p.position.iter().zip(&p.radius) {
                // The grain's image nearest the centre, then its neighbours in the lattice.
                let near = sphere.centre + cell.minimum_image(&sphere.centre, xi);
                for k in 0..27i32 {
                    let shift = cell.shift([k % 3 - 1, (k / 3) % 3 - 1, k / 9 - 1]);
                    let xk = near + shift;
                    if (xk - sphere.centre).norm() < sphere.radius + ri {
                        x.push(xk);
                        r.push(ri);
                    }
                }
            }
            Ok(porosity_in_sphere(&x, &r, &sphere)?)
        }
    }
}
