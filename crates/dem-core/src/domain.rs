//! Simulation domain: open space or a (deformable) periodic cell.

use crate::{Error, Mat3, Vec3};
use serde::{Deserialize, Serialize};

/// A periodic parallelepiped cell.
///
/// `h` holds the cell vectors as columns \[m\]; the cell is `origin + h s` for fractional
/// coordinates `s` in `[0,1)^3`. Wrapping and the minimum image are done in fractional
/// coordinates, so a sheared or stretched cell works as well as an orthorhombic one.
///
/// The cell deforms with the velocity gradient `l` \[1/s\]: `dH/dt = L H`
/// ([`PeriodicCell::advance`]). Extension positive (this is a kinematic rate, not a
/// stress); Z is the axial direction.
///
/// # Velocity convention: total velocity
/// Particle velocities are *total* velocities (affine part `L x` included), not
/// fluctuations. Consequences:
/// - the image of particle `j` shifted by `h k` (integer `k`) has position `x_j + h k` and
///   velocity `v_j + L h k`; contacts across the boundary use both;
/// - when a particle is wrapped back into the cell by `-h k`, its velocity changes by
///   `-L h k`, so its velocity relative to its neighbours is unchanged;
/// - changing `L` does not change particle velocities by itself: a boundary controller that
///   starts a deformation should add the affine velocity `dL x` to the particles (or let
///   the contacts accelerate them).
///
/// Total velocity keeps the integrator, the damping and the contact laws identical to the
/// open case (no SLLOD-like terms) and makes local damping act on what it sees; its cost is
/// the image-velocity term and the wrap correction, both cheap.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PeriodicCell {
    origin: Vec3,
    h: Mat3,
    h_inv: Mat3,
    l: Mat3,
}

impl PeriodicCell {
    /// Orthorhombic cell from its lower and upper corners \[m\] (e.g. a LAMMPS box).
    pub fn orthorhombic(lo: Vec3, hi: Vec3) -> Result<Self, Error> {
        let d = hi - lo;
        Self::new(lo, Mat3::from_diagonal(&d))
    }

    /// General cell: `origin` \[m\] and cell matrix `h` (columns = cell vectors) \[m\].
    ///
    /// Errors: [`Error::InvalidCell`] when `h` or `origin` is non-finite or `det h <= 0`.
    pub fn new(origin: Vec3, h: Mat3) -> Result<Self, Error> {
        if !origin.iter().chain(h.iter()).all(|v| v.is_finite()) {
            return Err(Error::InvalidCell {
                reason: "non-finite origin or cell matrix",
                value: f64::NAN,
            });
        }
        let det = h.determinant();
        if det.is_nan() || det <= 0.0 {
            return Err(Error::InvalidCell {
                reason: "cell matrix determinant must be > 0",
                value: det,
            });
        }
        let h_inv = h.try_inverse().ok_or(Error::InvalidCell {
            reason: "singular cell matrix",
            value: det,
        })?;
        Ok(Self {
            origin,
            h,
            h_inv,
            l: Mat3::zeros(),
        })
    }

    /// Cell matrix \[m\] (columns = cell vectors).
    pub fn h(&self) -> &Mat3 {
        &self.h
    }

    /// Inverse cell matrix \[1/m\].
    pub fn h_inv(&self) -> &Mat3 {
        &self.h_inv
    }

    /// Lower corner \[m\].
    pub fn origin(&self) -> Vec3 {
        self.origin
    }

    /// Velocity gradient L \[1/s\].
    pub fn velocity_gradient(&self) -> &Mat3 {
        &self.l
    }

    /// Cell volume \[m^3\].
    pub fn volume(&self) -> f64 {
        self.h.determinant()
    }

    /// Distances between opposite faces \[m\] (perpendicular widths): `1 / |row_k(H^-1)|`.
    pub fn widths(&self) -> Vec3 {
        Vec3::new(
            1.0 / self.h_inv.row(0).norm(),
            1.0 / self.h_inv.row(1).norm(),
            1.0 / self.h_inv.row(2).norm(),
        )
    }

    /// Sets the velocity gradient L \[1/s\]. Errors on non-finite entries.
    pub fn set_velocity_gradient(&mut self, l: Mat3) -> Result<(), Error> {
        if !l.iter().all(|v| v.is_finite()) {
            return Err(Error::InvalidCell {
                reason: "non-finite velocity gradient",
                value: f64::NAN,
            });
        }
        self.l = l;
        Ok(())
    }

    /// Replaces the cell matrix \[m\], keeping the origin (for servo control of lengths).
    pub fn set_h(&mut self, h: Mat3) -> Result<(), Error> {
        let c = Self::new(self.origin, h)?;
        self.h = c.h;
        self.h_inv = c.h_inv;
        Ok(())
    }

    /// Advances the cell by `dt` \[s\] with `H <- (I + L dt) H` (first order, exact for a
    /// constant `L` to O(dt^2); a servo changes `L` every step anyway).
    pub fn advance(&mut self, dt: f64) -> Result<(), Error> {
        let h = (Mat3::identity() + self.l * dt) * self.h;
        self.set_h(h)
    }

    /// Fractional coordinates of a point.
    #[inline]
    pub fn fractional(&self, x: &Vec3) -> Vec3 {
        self.h_inv * (x - self.origin)
    }

    /// Integer image `k` such that `x - h k` lies in the cell.
    #[inline]
    pub fn wrap_image(&self, x: &Vec3) -> [i32; 3] {
        let s = self.fractional(x);
        [s.x.floor() as i32, s.y.floor() as i32, s.z.floor() as i32]
    }

    /// Translation `h k` \[m\] of image `k`.
    #[inline]
    pub fn shift(&self, k: [i32; 3]) -> Vec3 {
        self.h * Vec3::new(k[0] as f64, k[1] as f64, k[2] as f64)
    }

    /// Minimum-image separation `x_j - x_i` \[m\] (fractional rounding; exact for an
    /// orthorhombic cell, and for a sheared one whenever the pair is closer than half the
    /// smallest width).
    pub fn minimum_image(&self, xi: &Vec3, xj: &Vec3) -> Vec3 {
        let mut s = self.h_inv * (xj - xi);
        s.x -= s.x.round();
        s.y -= s.y.round();
        s.z -= s.z.round();
        self.h * s
    }
}

/// Where particles live.
// One Domain per world: the size difference between variants costs nothing.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Domain {
    /// Unbounded space: no walls (walls are external bodies, e.g. in `boundary-conditions`).
    Open,
    /// Fully periodic cell.
    Periodic(PeriodicCell),
}
