//! Contact laws: the [`ContactLaw`] trait and its two implementations.
//!
//! # Sign conventions (all laws)
//! - `normal` is the unit vector from the centre of body 1 towards body 2 (for a
//!   wall/shell, from the sphere centre towards the surface).
//! - `overlap` > 0 is the interpenetration depth \[m\]; no force is computed for overlap <= 0.
//! - `rel_velocity` is the velocity of body 1's material at the contact point minus that of
//!   body 2 \[m/s\]; `rel_rotation` is `(omega_1 - omega_2) dt` \[rad\].
//! - The returned force and rolling moment act on body 1; body 2 receives the opposite
//!   force and moment (action = reaction). The stored shear force and rolling moment in
//!   [`ContactHistory`] are those acting on body 1.
//!
//! # A law of your own
//! Implement [`ContactLaw`]; the engine is generic over it. The pieces an incremental
//! law needs are public: [`objective_history`] carries the stored vectors onto the current
//! contact plane, [`spring_with_cap`] is the elastic-plastic (Coulomb) spring update with
//! its dissipation, [`rolling_radius`] the effective rolling radius, and
//! [`ContactGeometry::is_surface`] tells a wall or membrane contact from a grain pair.
//!
//! ```
//! use dem_core::law::{
//!     objective_history, spring_with_cap, ContactGeometry, ContactHistory, ContactLaw,
//!     ContactOutput, Stiffness,
//! };
//! use dem_core::Error;
//!
//! /// Constant normal and tangential stiffness, Coulomb friction, no damping.
//! #[derive(Clone)]
//! struct Frictional {
//!     k: f64,
//!     mu: f64,
//! }
//!
//! impl ContactLaw for Frictional {
//!     fn contact(&self, g: &ContactGeometry, h: &mut ContactHistory) -> ContactOutput {
//!         let fn_mag = self.k * g.overlap;
//!         objective_history(h, g, false);
//!         let vt = g.rel_velocity - g.rel_velocity.dot(&g.normal) * g.normal;
//!         let trial = h.shear_force - self.k * g.dt * vt;
//!         let (fs, lost, _slid) = spring_with_cap(h.shear_force, trial, self.k, self.mu * fn_mag);
//!         h.shear_force = fs;
//!         ContactOutput {
//!             force: fs - fn_mag * g.normal,
//!             normal_force: fn_mag,
//!             friction_dissipation: lost,
//!             ..Default::default()
//!         }
//!     }
//!     fn surface_law(&self, mu: f64) -> Self {
//!         Frictional { mu, ..*self }
//!     }
//!     fn stiffness(&self, _r1: f64, _r2: f64) -> Stiffness {
//!         Stiffness { normal: self.k, tangential: self.k, rolling: 0.0 }
//!     }
//!     fn validate(&self) -> Result<(), Error> {
//!         if self.k > 0.0 && self.mu >= 0.0 {
//!             Ok(())
//!         } else {
//!             Err(Error::InvalidParameter { name: "k / mu", value: self.k, reason: "k > 0, mu >= 0" })
//!         }
//!     }
//! }
//!
//! // Two unit spheres pressed 1 um together and sheared: the shear force stops at mu N.
//! let law = Frictional { k: 1e6, mu: 0.5 };
//! let mut h = ContactHistory::default();
//! let g = ContactGeometry {
//!     normal: dem_core::Vec3::z(),
//!     overlap: 1e-6,
//!     rel_velocity: dem_core::Vec3::new(1.0, 0.0, 0.0),
//!     rel_rotation: dem_core::Vec3::zeros(),
//!     mean_spin_normal: 0.0,
//!     r1: 1.0,
//!     r2: 1.0,
//!     m_eff: 1.0,
//!     dt: 1e-3,
//! };
//! let out = law.contact(&g, &mut h);
//! assert!((out.force.x + 0.5).abs() < 1e-12, "capped at mu N = 0.5 N");
//! assert!(!g.is_surface());
//! ```

use crate::{Error, Vec3};
use serde::{Deserialize, Serialize};

mod linear_spring;
mod model;
mod rolling_resistance;
pub use linear_spring::LinearSpring;
pub use model::ContactLawModel;
pub use rolling_resistance::{ContactRadius, RollingResistanceLinear};

/// Per-contact memory carried from step to step (and across neighbour rebuilds).
///
/// All zeros = a fresh contact. A contact that opens (overlap <= 0) is reset to zero.
/// The previous normal is not stored: the vectors are carried onto the current tangent
/// plane by projection and magnitude restoration, which is the rotation by the change of
/// normal to second order in the step (see [`ContactLaw`] implementations).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct ContactHistory {
    /// Elastic shear force on body 1 \[N\], in the tangent plane of the contact.
    pub shear_force: Vec3,
    /// Elastic rolling (bending) moment on body 1 \[N m\], in the tangent plane.
    pub rolling_moment: Vec3,
}

impl ContactHistory {
    /// `true` when nothing is stored (fresh or reset contact).
    #[inline(always)]
    pub fn is_fresh(&self) -> bool {
        self.shear_force == Vec3::zeros() && self.rolling_moment == Vec3::zeros()
    }
}

/// Plain contact geometry and kinematics handed to a law (see module docs for signs).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ContactGeometry {
    /// Unit normal from body 1 towards body 2.
    pub normal: Vec3,
    /// Overlap \[m\], > 0.
    pub overlap: f64,
    /// Relative velocity of body 1 w.r.t. body 2 at the contact point \[m/s\].
    pub rel_velocity: Vec3,
    /// Relative rotation increment `(omega_1 - omega_2) dt` \[rad\].
    pub rel_rotation: Vec3,
    /// Spin of the contact about its normal during the step, `0.5 (omega_1 + omega_2) . n dt`
    /// \[rad\]: the rigid-body twist removed from the stored vectors.
    pub mean_spin_normal: f64,
    /// Radius of body 1 \[m\].
    pub r1: f64,
    /// Radius of body 2 \[m\]; 0 means a wall or shell element.
    pub r2: f64,
    /// Effective mass `m1 m2 / (m1 + m2)` \[kg\] (`m1` against a wall); used by viscous damping.
    pub m_eff: f64,
    /// Time step \[s\].
    pub dt: f64,
}

impl ContactGeometry {
    /// `true` for a contact with a surface (wall, platen, membrane facet: `r2 == 0`),
    /// `false` for a grain pair. A law that treats surfaces apart (no rolling resistance,
    /// `R_m = R1`) asks this rather than comparing `r2` itself.
    #[inline(always)]
    pub fn is_surface(&self) -> bool {
        self.r2 == 0.0
    }
}

/// What a law returns for one contact and one step.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct ContactOutput {
    /// Total contact force on body 1 \[N\] (normal + shear + damping).
    pub force: Vec3,
    /// Pure couple on body 1 \[N m\] (rolling resistance), in addition to the moment of
    /// `force` about the centre which the caller adds.
    pub moment: Vec3,
    /// Magnitude of the normal force \[N\], >= 0 (compression positive).
    pub normal_force: f64,
    /// Energy dissipated by Coulomb sliding during this step \[J\], >= 0.
    pub friction_dissipation: f64,
    /// Energy dissipated by plastic rolling during this step \[J\], >= 0.
    pub rolling_dissipation: f64,
    /// Energy dissipated by viscous contact damping during this step \[J\].
    pub viscous_dissipation: f64,
}

/// Stiffnesses of a contact, used for the critical time step and energy.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Stiffness {
    /// Normal stiffness \[N/m\].
    pub normal: f64,
    /// Tangential stiffness \[N/m\].
    pub tangential: f64,
    /// Rolling stiffness \[N m / rad\] (0 when the law has no rolling resistance).
    pub rolling: f64,
}

/// A contact law. Implementations must be pure functions of their arguments and of the
/// history (so that results are deterministic) and `Send + Sync` (called from rayon).
///
/// The engine is generic over the law (monomorphised), so `contact` is inlined into the
/// force kernel.
pub trait ContactLaw: Send + Sync + Clone {
    /// Force and moment on body 1 for one step; updates `history` (already known to be
    /// this pair's). Called only for `geom.overlap > 0`.
    fn contact(&self, geom: &ContactGeometry, history: &mut ContactHistory) -> ContactOutput;

    /// The first half of [`ContactLaw::contact`]: carries `history` onto the current
    /// contact frame (for the workspace's laws, [`objective_history`]). The force kernel
    /// calls it for a block of a particle's pairs before [`ContactLaw::contact_carried`]
    /// on each, so that the divisions and square roots of the carry of consecutive pairs
    /// overlap in the processor instead of each waiting at the head of its pair's law.
    ///
    /// A law that overrides it must override `contact_carried` too, with `contact` giving
    /// the bits of `carry_history` followed by `contact_carried`. The default carries
    /// nothing (the whole law stays in `contact`).
    #[inline(always)]
    fn carry_history(&self, geom: &ContactGeometry, history: &mut ContactHistory) {
        let _ = (geom, history);
    }

    /// The second half of [`ContactLaw::contact`], for a history already carried by
    /// [`ContactLaw::carry_history`]. The default is `contact` itself.
    #[inline(always)]
    fn contact_carried(
        &self,
        geom: &ContactGeometry,
        history: &mut ContactHistory,
    ) -> ContactOutput {
        self.contact(geom, history)
    }

    /// The law of a grain against a surface (rigid wall, platen, membrane facet) with
    /// sliding friction `mu` \[-\] (0 = frictionless): the same stiffness definition with
    /// `R2 = 0` and no rolling resistance (the paper, section 3.1: none against walls,
    /// platens or the membrane). Boundaries build their surfaces' laws with it.
    fn surface_law(&self, mu: f64) -> Self;

    /// Whether the law keeps anything in the history it is handed from one step to the
    /// next. `false` for a law with neither sliding friction nor rolling resistance (a
    /// frictionless surface law): its shear and rolling springs are capped at zero every
    /// step, so its forces do not depend on the history (up to the sign of a zero force
    /// component), and a boundary may hand it a fresh history each step instead of
    /// carrying one from contact to contact (the grain–membrane patch tracking is then
    /// skipped: a scene pays only for what it uses). The default, `true`, is always safe.
    fn carries_history(&self) -> bool {
        true
    }

    /// Stiffnesses for radii `r1`, `r2` \[m\] (`r2 = 0`: wall/shell).
    fn stiffness(&self, r1: f64, r2: f64) -> Stiffness;

    /// Elastic energy stored in a contact \[J\]: normal spring at `overlap` plus the shear
    /// and rolling springs in `history`. With `overlap = 0` this is the energy lost when
    /// a contact opens and its history is dropped.
    fn stored_energy(&self, r1: f64, r2: f64, overlap: f64, history: &ContactHistory) -> f64 {
        let k = self.stiffness(r1, r2);
        let o = overlap.max(0.0);
        let mut e = 0.5 * k.normal * (o * o);
        if k.tangential > 0.0 {
            e += history.shear_force.norm_squared() / (2.0 * k.tangential);
        }
        if k.rolling > 0.0 {
            e += history.rolling_moment.norm_squared() / (2.0 * k.rolling);
        }
        e
    }

    /// Checks the parameters. Errors: [`Error::InvalidParameter`] naming the bad one.
    fn validate(&self) -> Result<(), Error>;
}

/// Effective rolling radius R_m \[m\]: 1/R_m = 1/R1 + 1/R2, and R_m = R1 against a wall (R2 = 0).
#[inline(always)]
pub fn rolling_radius(r1: f64, r2: f64) -> f64 {
    if r2 > 0.0 {
        r1 * r2 / (r1 + r2)
    } else {
        r1
    }
}

/// Carries a stored tangential vector of the previous step onto the current contact frame
/// (objectivity): spin it by `spin` \[rad\] about `n` (the rigid twist of the pair), project
/// it onto the plane normal to `n`, and restore its magnitude. For a normal that turned by
/// a small angle `a` the projection plus rescaling equals the rotation by the change of
/// normal up to O(a^2) per step, without storing the old normal; restoring the magnitude
/// means rigid rotations, however large in total, neither create nor destroy force.
#[inline(always)]
pub fn rotate_tangential(v: Vec3, n: &Vec3, spin: f64) -> Vec3 {
    let mag2 = v.norm_squared();
    if mag2 == 0.0 {
        return v;
    }
    let mut w = v + spin * n.cross(&v);
    w -= w.dot(n) * n;
    let m2 = w.norm_squared();
    if m2 > 0.0 {
        w * (mag2 / m2).sqrt()
    } else {
        w
    }
}

/// Elastic-perfectly-plastic update of a tangential spring vector from `old` (already
/// rotated onto the current plane): `trial = old - k * increment`, capped at `cap`.
///
/// Returns the new value, the dissipated energy and whether it slid. The dissipation is
/// `(new + old) . (trial - new) / (2 k)`: the leapfrog work of the spring force
/// (trapezoidal in the force, as the integrator does it) minus the change of its elastic
/// energy `|f|^2 / (2 k)`. It is zero while sticking, equals `cap x plastic slip` in
/// steady sliding, and equals the elastic energy released when the cap shrinks (falling
/// normal force), so the energy balance closes to second order in the step.
#[inline(always)]
pub fn spring_with_cap(old: Vec3, trial: Vec3, k: f64, cap: f64) -> (Vec3, f64, bool) {
    let t2 = trial.norm_squared();
    if t2 > cap * cap {
        let t = t2.sqrt();
        let capped = if t > 0.0 { trial * (cap / t) } else { trial };
        let diss = if k > 0.0 {
            (capped + old).dot(&(trial - capped)) / (2.0 * k)
        } else {
            0.0
        };
        (capped, diss, true)
    } else {
        (trial, 0.0, false)
    }
}

/// The bend-only elastic-plastic rolling spring of the paper's law (Appendix A): stiffness
/// `k_r = k_t R_m^2` on the bending part of the relative rotation, capped at
/// `mu_r f_n R_m` (`R_m` from [`rolling_radius`]). Updates `h.rolling_moment` (already
/// carried onto the current plane by [`objective_history`]) and returns the moment on
/// body 1 \[N m\] and the energy it dissipated this step \[J\].
#[inline(always)]
pub fn rolling_spring(
    h: &mut ContactHistory,
    g: &ContactGeometry,
    k_t: f64,
    mu_r: f64,
    fn_mag: f64,
) -> (Vec3, f64) {
    let n = g.normal;
    let rm = rolling_radius(g.r1, g.r2);
    let kr = k_t * rm * rm;
    let bend = g.rel_rotation - g.rel_rotation.dot(&n) * n;
    let (m, rdiss, _) = spring_with_cap(
        h.rolling_moment,
        h.rolling_moment - kr * bend,
        kr,
        mu_r * fn_mag * rm,
    );
    h.rolling_moment = m;
    (m, rdiss)
}

/// Brings a history from the previous step onto the current contact frame
/// ([`rotate_tangential`] of its shear force, and of its rolling moment when `rolling`).
/// The first thing an incremental law does with the history it is handed.
#[inline(always)]
pub fn objective_history(h: &mut ContactHistory, g: &ContactGeometry, rolling: bool) {
    h.shear_force = rotate_tangential(h.shear_force, &g.normal, g.mean_spin_normal);
    if rolling {
        h.rolling_moment = rotate_tangential(h.rolling_moment, &g.normal, g.mean_spin_normal);
    }
}

/// State of one sphere as seen by a surface contact helper.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SphereState {
    /// Centre \[m\].
    pub position: Vec3,
    /// Velocity \[m/s\].
    pub velocity: Vec3,
    /// Angular velocity \[rad/s\].
    pub angular_velocity: Vec3,
    /// Radius \[m\].
    pub radius: f64,
    /// Mass \[kg\].
    pub mass: f64,
}

/// Result of a sphere–surface contact ([`surface_contact`], [`plane_contact`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SurfaceContact {
    /// Force on the sphere \[N\].
    pub force: Vec3,
    /// Moment on the sphere about its centre \[N m\] (lever arm of `force` plus rolling couple).
    pub torque: Vec3,
    /// Contact point \[m\] (middle of the overlap, on the line centre–surface point).
    pub point: Vec3,
    /// Unit normal from the sphere centre towards the surface.
    pub normal: Vec3,
    /// Overlap \[m\].
    pub overlap: f64,
    /// The law's output (dissipation increments, normal force magnitude).
    pub output: ContactOutput,
}

/// Contact of a sphere with a surface (wall, shell element, platen) through `law` with
/// `R2 = 0`. `closest` is the surface point nearest to the sphere centre, `surface_velocity`
/// the surface's velocity there \[m/s\], `surface_spin` its angular velocity \[rad/s\].
/// The caller keeps `history` per (surface element, particle).
///
/// Returns `(Some(contact), 0)` when touching. When not touching (overlap <= 0) it
/// returns `(None, lost)` and resets `history`; `lost` \[J\] is the elastic energy of the
/// dropped history, which the caller books as dissipated.
pub fn surface_contact<L: ContactLaw>(
    law: &L,
    sphere: &SphereState,
    closest: Vec3,
    surface_velocity: Vec3,
    surface_spin: Vec3,
    history: &mut ContactHistory,
    dt: f64,
) -> (Option<SurfaceContact>, f64) {
    let d = closest - sphere.position;
    let dist = d.norm();
    let overlap = sphere.radius - dist;
    if overlap.is_nan() || overlap <= 0.0 || dist == 0.0 {
        return (None, release_history(law, sphere.radius, history));
    }
    let n = d / dist;
    let arm = sphere.radius - 0.5 * overlap;
    let v1 = sphere.velocity + sphere.angular_velocity.cross(&(arm * n));
    let geom = ContactGeometry {
        normal: n,
        overlap,
        rel_velocity: v1 - surface_velocity,
        rel_rotation: (sphere.angular_velocity - surface_spin) * dt,
        mean_spin_normal: 0.5 * (sphere.angular_velocity + surface_spin).dot(&n) * dt,
        r1: sphere.radius,
        r2: 0.0,
        m_eff: sphere.mass,
        dt,
    };
    let out = law.contact(&geom, history);
    (
        Some(SurfaceContact::from_output(sphere.position, &geom, out)),
        0.0,
    )
}

/// Resets the history of a surface contact that no longer touches and returns the elastic
/// energy it held \[J\] (zero for a fresh history), which the caller books as dissipated:
/// what [`surface_contact`] and [`plane_contact`] do when the sphere is clear of the surface.
/// `radius` is the sphere's \[m\].
pub fn release_history<L: ContactLaw>(law: &L, radius: f64, history: &mut ContactHistory) -> f64 {
    let lost = if history.is_fresh() {
        0.0
    } else {
        law.stored_energy(radius, 0.0, 0.0, history)
    };
    *history = ContactHistory::default();
    lost
}

impl SurfaceContact {
    /// The contact of a sphere centred at `centre` \[m\] whose law returned `out` on the
    /// surface contact `geom` (body 1 the sphere, `r2 = 0`): the contact point at the middle
    /// of the overlap and the moment about the centre, as [`surface_contact`] and
    /// [`plane_contact`] build them. For a caller that runs the law's two halves itself
    /// ([`ContactLaw::carry_history`], then [`ContactLaw::contact_carried`]) on a block of
    /// contacts, with [`plane_geometry`].
    #[inline(always)]
    pub fn from_output(centre: Vec3, geom: &ContactGeometry, out: ContactOutput) -> Self {
        let arm = geom.r1 - 0.5 * geom.overlap;
        let lever = arm * geom.normal;
        Self {
            force: out.force,
            torque: lever.cross(&out.force) + out.moment,
            point: centre + lever,
            normal: geom.normal,
            overlap: geom.overlap,
            output: out,
        }
    }
}

/// The contact geometry of a sphere on the plane through `plane_point` \[m\] with unit
/// normal `plane_normal` (towards the sphere's side) moving at `plane_velocity` \[m/s\],
/// for a step `dt` \[s\]; `None` when the sphere does not touch it (overlap <= 0 or NaN).
/// [`plane_contact`] is this, the law, and [`SurfaceContact::from_output`].
#[inline(always)]
pub fn plane_geometry(
    sphere: &SphereState,
    plane_point: Vec3,
    plane_normal: Vec3,
    plane_velocity: Vec3,
    dt: f64,
) -> Option<ContactGeometry> {
    let s = (sphere.position - plane_point).dot(&plane_normal);
    let overlap = sphere.radius - s;
    if overlap.is_nan() || overlap <= 0.0 {
        return None;
    }
    let n = -plane_normal;
    let arm = sphere.radius - 0.5 * overlap;
    let v1 = sphere.velocity + sphere.angular_velocity.cross(&(arm * n));
    Some(ContactGeometry {
        normal: n,
        overlap,
        rel_velocity: v1 - plane_velocity,
        rel_rotation: sphere.angular_velocity * dt,
        mean_spin_normal: 0.5 * sphere.angular_velocity.dot(&n) * dt,
        r1: sphere.radius,
        r2: 0.0,
        m_eff: sphere.mass,
        dt,
    })
}

/// Contact of a sphere with an infinite plane through `plane_point` with unit normal
/// `plane_normal` pointing to the side where the sphere should be. Works for any depth
/// (the centre may be behind the plane). See [`surface_contact`] for the rest.
pub fn plane_contact<L: ContactLaw>(
    law: &L,
    sphere: &SphereState,
    plane_point: Vec3,
    plane_normal: Vec3,
    plane_velocity: Vec3,
    history: &mut ContactHistory,
    dt: f64,
) -> (Option<SurfaceContact>, f64) {
    match plane_geometry(sphere, plane_point, plane_normal, plane_velocity, dt) {
        None => (None, release_history(law, sphere.radius, history)),
        Some(geom) => {
            let out = law.contact(&geom, history);
            (
                Some(SurfaceContact::from_output(sphere.position, &geom, out)),
                0.0,
            )
        }
    }
}

pub(super) fn check(name: &'static str, v: f64, positive: bool) -> Result<(), Error> {
    let ok = v.is_finite() && if positive { v > 0.0 } else { v >= 0.0 };
    if ok {
        Ok(())
    } else {
        Err(Error::InvalidParameter {
            name,
            value: v,
            reason: if positive {
                "must be finite and > 0"
            } else {
                "must be finite and >= 0"
            },
        })
    }
}
