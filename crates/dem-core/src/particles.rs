//! Structure-of-arrays particle store.

use crate::{Error, Vec3};
use serde::{Deserialize, Serialize};

/// All spheres of a simulation, one array per quantity (structure of arrays).
///
/// Indices are stable for the lifetime of a [`crate::World`]: the engine never reorders
/// particles. Use [`Particles::sorted_spatially`] once, before building the world, for a
/// cache-friendly order; `id` keeps the caller's identifiers.
///
/// Velocities are the *total* velocities \[m/s\] (in a periodic cell they include the affine
/// part of the cell deformation, see [`crate::Domain`]). With the leapfrog integrator,
/// `velocity` and `angular_velocity` are the mid-step values `v(t - dt/2)`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Particles {
    /// Caller's identifier of each particle (e.g. the id column of a dump file).
    pub id: Vec<u64>,
    /// Centre positions \[m\].
    pub position: Vec<Vec3>,
    /// Velocities \[m/s\] (mid-step, total).
    pub velocity: Vec<Vec3>,
    /// Angular velocities \[rad/s\] (mid-step).
    pub angular_velocity: Vec<Vec3>,
    /// Accumulated force of the current step \[N\].
    pub force: Vec<Vec3>,
    /// Accumulated moment about the centre of the current step \[N m\].
    pub torque: Vec<Vec3>,
    /// Radii \[m\], finite and > 0.
    pub radius: Vec<f64>,
    /// Masses \[kg\], finite and > 0.
    pub mass: Vec<f64>,
    /// Moments of inertia \[kg m^2\] (solid sphere: 2/5 m r^2).
    pub inertia: Vec<f64>,
    /// `true` = the particle does not move (velocity and spin held at zero unless prescribed).
    pub fixed: Vec<bool>,
    /// Prescribed velocity \[m/s\]: when `Some(v)`, the particle moves with `v` whatever the
    /// forces and does not rotate (a boundary-controlled particle).
    pub prescribed_velocity: Vec<Option<Vec3>>,
}

fn finite(v: &Vec3) -> bool {
    v.iter().all(|c| c.is_finite())
}

impl Particles {
    /// Solid spheres of uniform `density` \[kg/m^3\], at rest.
    ///
    /// Errors: [`Error::LengthMismatch`], [`Error::InvalidRadius`], [`Error::InvalidMass`]
    /// (density), [`Error::NonFiniteVector`] (position).
    pub fn new(positions: Vec<Vec3>, radii: Vec<f64>, density: f64) -> Result<Self, Error> {
        if !(density.is_finite() && density > 0.0) {
            return Err(Error::InvalidMass {
                index: 0,
                value: density,
            });
        }
        if radii.len() != positions.len() {
            return Err(Error::LengthMismatch {
                what: "radii",
                got: radii.len(),
                expected: positions.len(),
            });
        }
        let masses: Vec<f64> = radii
            .iter()
            .map(|r| density * 4.0 / 3.0 * std::f64::consts::PI * r * r * r)
            .collect();
        Self::with_masses(positions, radii, masses)
    }

    /// Spheres with given masses \[kg\] (inertia 2/5 m r^2), at rest. Ids are `0..n`.
    ///
    /// Errors as [`Particles::new`]; a zero, negative or non-finite mass gives
    /// [`Error::InvalidMass`] naming the index.
    pub fn with_masses(
        positions: Vec<Vec3>,
        radii: Vec<f64>,
        masses: Vec<f64>,
    ) -> Result<Self, Error> {
        let n = positions.len();
        if radii.len() != n {
            return Err(Error::LengthMismatch {
                what: "radii",
                got: radii.len(),
                expected: n,
            });
        }
        if masses.len() != n {
            return Err(Error::LengthMismatch {
                what: "masses",
                got: masses.len(),
                expected: n,
            });
        }
        for i in 0..n {
            let r = radii[i];
            if !(r.is_finite() && r > 0.0) {
                return Err(Error::InvalidRadius { index: i, value: r });
            }
            let m = masses[i];
            if !(m.is_finite() && m > 0.0) {
                return Err(Error::InvalidMass { index: i, value: m });
            }
            if !finite(&positions[i]) {
                return Err(Error::NonFiniteVector {
                    index: i,
                    what: "position",
                    value: positions[i].into(),
                });
            }
        }
        let inertia = (0..n)
            .map(|i| 0.4 * masses[i] * radii[i] * radii[i])
            .collect();
        Ok(Self {
            id: (0..n as u64).collect(),
            position: positions,
            velocity: vec![Vec3::zeros(); n],
            angular_velocity: vec![Vec3::zeros(); n],
            force: vec![Vec3::zeros(); n],
            torque: vec![Vec3::zeros(); n],
            radius: radii,
            mass: masses,
            inertia,
            fixed: vec![false; n],
            prescribed_velocity: vec![None; n],
        })
    }

    /// Number of particles.
    pub fn len(&self) -> usize {
        self.position.len()
    }

    /// `true` when there are no particles.
    pub fn is_empty(&self) -> bool {
        self.position.is_empty()
    }

    /// Largest radius \[m\] (0 when empty).
    pub fn max_radius(&self) -> f64 {
        self.radius.iter().fold(0.0, |a, &b| a.max(b))
    }

    /// Smallest radius \[m\] (infinity when empty).
    pub fn min_radius(&self) -> f64 {
        self.radius.iter().fold(f64::INFINITY, |a, &b| a.min(b))
    }

    fn check(&self, index: usize) -> Result<(), Error> {
        if index >= self.len() {
            Err(Error::IndexOutOfRange {
                index,
                len: self.len(),
            })
        } else {
            Ok(())
        }
    }

    /// Sets the velocity \[m/s\] of particle `index`. Errors on a bad index or non-finite value.
    pub fn set_velocity(&mut self, index: usize, v: Vec3) -> Result<(), Error> {
        self.check(index)?;
        if !finite(&v) {
            return Err(Error::NonFiniteVector {
                index,
                what: "velocity",
                value: v.into(),
            });
        }
        self.velocity[index] = v;
        Ok(())
    }

    /// Sets the angular velocity \[rad/s\] of particle `index`.
    pub fn set_angular_velocity(&mut self, index: usize, w: Vec3) -> Result<(), Error> {
        self.check(index)?;
        if !finite(&w) {
            return Err(Error::NonFiniteVector {
                index,
                what: "angular velocity",
                value: w.into(),
            });
        }
        self.angular_velocity[index] = w;
        Ok(())
    }

    /// Sets the position \[m\] of particle `index` (moving a particle by more than half the
    /// skin between steps is detected by the neighbour search through the displacement
    /// check, so this is safe at any time).
    pub fn set_position(&mut self, index: usize, x: Vec3) -> Result<(), Error> {
        self.check(index)?;
        if !finite(&x) {
            return Err(Error::NonFiniteVector {
                index,
                what: "position",
                value: x.into(),
            });
        }
        self.position[index] = x;
        Ok(())
    }

    /// Fixes (or releases) particle `index`: a fixed particle keeps zero velocity and spin.
    pub fn set_fixed(&mut self, index: usize, fixed: bool) -> Result<(), Error> {
        self.check(index)?;
        self.fixed[index] = fixed;
        Ok(())
    }

    /// Prescribes the velocity \[m/s\] of particle `index` (`None` releases it).
    pub fn set_prescribed_velocity(&mut self, index: usize, v: Option<Vec3>) -> Result<(), Error> {
        self.check(index)?;
        if let Some(vv) = v {
            if !finite(&vv) {
                return Err(Error::NonFiniteVector {
                    index,
                    what: "prescribed velocity",
                    value: vv.into(),
                });
            }
        }
        self.prescribed_velocity[index] = v;
        Ok(())
    }

    /// Reordered copy along a space-filling curve (Morton / Z-order of grid cells of size
    /// `cell` \[m\]), which keeps neighbours close in memory in all three directions. Returns the copy and `perm` with `new[k] = old[perm[k]]`. Ties keep the
    /// input order, so the result is deterministic. Ids travel with the particles.
    pub fn sorted_spatially(&self, cell: f64) -> (Self, Vec<usize>) {
        let n = self.len();
        if n == 0 || !(cell.is_finite() && cell > 0.0) {
            return (self.clone(), (0..n).collect());
        }
        let mut lo = Vec3::repeat(f64::INFINITY);
        for x in &self.position {
            lo = lo.inf(x);
        }
        // Interleave the bits of the three cell indices (21 bits each).
        let spread = |v: u64| -> u64 {
            let mut x = v & 0x1f_ffff;
            x = (x | x << 32) & 0x1f00000000ffff;
            x = (x | x << 16) & 0x1f0000ff0000ff;
            x = (x | x << 8) & 0x100f00f00f00f00f;
            x = (x | x << 4) & 0x10c30c30c30c30c3;
            (x | x << 2) & 0x1249249249249249
        };
        let key = |x: &Vec3| -> u64 {
            let c = (x - lo) / cell;
            let idx = |v: f64| (v.max(0.0) as u64).min(0x1f_ffff);
            spread(idx(c.x)) | spread(idx(c.y)) << 1 | spread(idx(c.z)) << 2
        };
        let mut perm: Vec<usize> = (0..n).collect();
        perm.sort_by_key(|&i| key(&self.position[i]));
        let p = |v: &Vec<Vec3>| perm.iter().map(|&i| v[i]).collect::<Vec<_>>();
        let s = |v: &Vec<f64>| perm.iter().map(|&i| v[i]).collect::<Vec<_>>();
        let out = Self {
            id: perm.iter().map(|&i| self.id[i]).collect(),
            position: p(&self.position),
            velocity: p(&self.velocity),
            angular_velocity: p(&self.angular_velocity),
            force: p(&self.force),
            torque: p(&self.torque),
            radius: s(&self.radius),
            mass: s(&self.mass),
            inertia: s(&self.inertia),
            fixed: perm.iter().map(|&i| self.fixed[i]).collect(),
            prescribed_velocity: perm.iter().map(|&i| self.prescribed_velocity[i]).collect(),
        };
        (out, perm)
    }

    /// Mean grain diameter \[m\]: `2 sum(r) / n` (0 for no particles). The length the
    /// inertia number, the membrane's mesh size and the step estimates are scaled with.
    pub fn mean_diameter(&self) -> f64 {
        mean_diameter(&self.radius)
    }

    /// Total volume of the spheres \[m^3\]: `sum(4/3 pi r^3)`, overlaps not removed.
    pub fn solid_volume(&self) -> f64 {
        self.radius
            .iter()
            .map(|r| 4.0 / 3.0 * std::f64::consts::PI * r * r * r)
            .sum()
    }

    /// Translational kinetic energy \[J\] (from the stored mid-step velocities).
    pub fn kinetic_energy_translational(&self) -> f64 {
        (0..self.len())
            .map(|i| 0.5 * self.mass[i] * self.velocity[i].norm_squared())
            .sum()
    }

    /// Rotational kinetic energy \[J\].
    pub fn kinetic_energy_rotational(&self) -> f64 {
        (0..self.len())
            .map(|i| 0.5 * self.inertia[i] * self.angular_velocity[i].norm_squared())
            .sum()
    }
}

/// Mean diameter \[m\] of spheres of radii `radii` \[m\]: `2 sum(r) / n` (0 for none);
/// [`Particles::mean_diameter`] for a world's particles.
pub fn mean_diameter(radii: &[f64]) -> f64 {
    2.0 * radii.iter().sum::<f64>() / radii.len().max(1) as f64
}
