//! The constant-strain triangle: material, reference geometry and the force kernel.
//!
//! Formulation: total-Lagrangian St Venant–Kirchhoff membrane in plane stress. Each
//! triangle keeps an orthonormal 2-D frame of its *reference* (stress-free) shape. The
//! deformation gradient `F` (3x2) maps that reference plane to the current 3-D triangle;
//! the Green–Lagrange strain `E = (F^T F - I) / 2` is exactly invariant under any rigid
//! rotation of the current triangle, so rigid motions of any size give zero force with no
//! frame tracking. With `S = C : E` (plane-stress isotropic `C`, Eq. 5) the nodal internal
//! forces are `r_a = A0 t F S grad N_a`, the exact gradient of the strain energy
//! `A0 t W(E)`. For small strain `F S ≈ R (C : eps)` and this is `B^T E_m B d A t` (Eq. 6)
//! evaluated in the rotated local frame.

use nalgebra::{Matrix2, Matrix3, Matrix3x2, Vector2, Vector3};
use serde::{Deserialize, Serialize};

use crate::error::{positive, MembraneError, Result};

/// Isotropic elastic membrane material (SI units).
///
/// Defaults (latex, design §11): `E = 1.4e6 Pa`, `nu = 0.49`, `t = 0.3e-3 m`,
/// `rho = 950 kg/m^3`. E and t are **assumptions** (the paper's Table 1 lost them): typical
/// published values for triaxial latex membranes; nu and rho are from Table 1.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MembraneMaterial {
    /// Young's modulus E \[Pa\], > 0.
    pub young_modulus: f64,
    /// Poisson's ratio nu, in (-1, 0.5).
    pub poisson_ratio: f64,
    /// Thickness t \[m\], > 0.
    pub thickness: f64,
    /// Density rho \[kg/m^3\], > 0.
    pub density: f64,
}

impl Default for MembraneMaterial {
    fn default() -> Self {
        Self {
            young_modulus: 1.4e6,
            poisson_ratio: 0.49,
            thickness: 0.3e-3,
            density: 950.0,
        }
    }
}

impl MembraneMaterial {
    /// Checks every field. Errors: [`MembraneError::InvalidParameter`] naming the field.
    pub fn validate(&self) -> Result<()> {
        positive("young_modulus", self.young_modulus)?;
        positive("thickness", self.thickness)?;
        positive("density", self.density)?;
        let nu = self.poisson_ratio;
        if !(nu.is_finite() && nu > -1.0 && nu < 0.5) {
            return Err(MembraneError::InvalidParameter {
                name: "poisson_ratio",
                value: nu,
                reason: "must be in (-1, 0.5)",
            });
        }
        Ok(())
    }

    /// Dilatational (plate) wave speed `c = sqrt(E / (rho (1 - nu^2)))` \[m/s\].
    pub fn wave_speed(&self) -> f64 {
        (self.young_modulus / (self.density * (1.0 - self.poisson_ratio * self.poisson_ratio)))
            .sqrt()
    }

    /// Plane-stress second Piola–Kirchhoff stress \[Pa\] (tension positive, internal
    /// convention) from the Green strain (tension positive).
    fn svk_stress(&self, e: &Matrix2<f64>) -> Matrix2<f64> {
        let (y, nu) = (self.young_modulus, self.poisson_ratio);
        let lam = y * nu / (1.0 - nu * nu);
        let mu2 = y / (1.0 + nu);
        Matrix2::identity() * (lam * e.trace()) + e * mu2
    }
}

/// Wrinkling model.
///
/// Default: [`Wrinkling::Elastic`], the paper's model (Flac3D CST shells are linear
/// elastic in tension and compression). It keeps the element linear at small strain (patch
/// test, analytic checks) and smooth (energy-conserving integration). In the triaxial cell
/// the membrane is pressed between the cell fluid and the grains, which restrain the
/// out-of-plane buckling that would make compression meaningless. Choose
/// [`Wrinkling::TensionField`] for a free membrane (balloon, loose sleeve) where
/// compressive stresses must relax by wrinkling.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum Wrinkling {
    /// Linear elastic (St Venant–Kirchhoff) in tension and compression.
    #[default]
    Elastic,
    /// Tension-field theory with the mixed stress/strain criterion: taut if the smaller
    /// elastic principal stress is > 0 (elastic response); slack if the larger principal
    /// Green strain is <= 0 (zero stress); wrinkled otherwise, with uniaxial tension
    /// `S = E E1 n1 n1^T` along the major principal strain direction `n1`. The stress is
    /// continuous across the three states and derives from an energy.
    TensionField,
}

/// Reference (stress-free) data of one triangle, computed once.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ElementReference {
    /// Reference area A0 \[m^2\].
    pub area: f64,
    /// Inverse of the reference edge matrix `[X2 - X1, X3 - X1]` in the local frame \[1/m\].
    pub dm_inv: Matrix2<f64>,
    /// Reference local frame axes (unit vectors, global coordinates): column 0 along
    /// `X2 - X1`, column 1 completing a right-handed frame with the reference normal.
    pub frame: Matrix3x2<f64>,
    /// Smallest altitude of the reference triangle \[m\].
    pub min_altitude: f64,
}

impl ElementReference {
    /// Builds the reference data from the three reference node positions \[m\].
    /// Returns `None` for a degenerate triangle (the mesh validation excludes it).
    pub fn new(x: &[Vector3<f64>; 3]) -> Option<Self> {
        let a = x[1] - x[0];
        let b = x[2] - x[0];
        let c = a.cross(&b);
        let twice_area = c.norm();
        let la = a.norm();
        if !(twice_area > 0.0 && la > 0.0) {
            return None;
        }
        let e1 = a / la;
        let n = c / twice_area;
        let e2 = n.cross(&e1);
        let dm = Matrix2::new(la, b.dot(&e1), 0.0, b.dot(&e2));
        let dm_inv = dm.try_inverse()?;
        let longest = la.max(b.norm()).max((x[2] - x[1]).norm());
        Some(Self {
            area: 0.5 * twice_area,
            dm_inv,
            frame: Matrix3x2::from_columns(&[e1, e2]),
            min_altitude: twice_area / longest,
        })
    }

    /// Reference gradients of the three shape functions (local 2-D frame) \[1/m\].
    #[inline]
    pub fn shape_gradients(&self) -> [Vector2<f64>; 3] {
        let g2 = Vector2::new(self.dm_inv[(0, 0)], self.dm_inv[(0, 1)]);
        let g3 = Vector2::new(self.dm_inv[(1, 0)], self.dm_inv[(1, 1)]);
        [-(g2 + g3), g2, g3]
    }

    /// Deformation gradient (3x2) from the reference local frame to current positions.
    #[inline]
    pub fn deformation_gradient(&self, x: &[Vector3<f64>; 3]) -> Matrix3x2<f64> {
        Matrix3x2::from_columns(&[x[1] - x[0], x[2] - x[0]]) * self.dm_inv
    }
}

/// Kinematic and stress state of one triangle (internal tension-positive convention).
#[derive(Debug, Clone, Copy)]
pub(crate) struct ElementState {
    pub f: Matrix3x2<f64>,
    pub green: Matrix2<f64>,
    pub pk2: Matrix2<f64>,
    pub energy_density: f64,
}

/// Principal values (larger first) and the angle of the major axis of a symmetric 2x2.
#[inline]
pub(crate) fn principal2(m: &Matrix2<f64>) -> (f64, f64, f64) {
    let (a, b, c) = (m[(0, 0)], 0.5 * (m[(0, 1)] + m[(1, 0)]), m[(1, 1)]);
    let mean = 0.5 * (a + c);
    let r = (0.25 * (a - c) * (a - c) + b * b).sqrt();
    let angle = 0.5 * (2.0 * b).atan2(a - c);
    (mean + r, mean - r, angle)
}

#[inline]
pub(crate) fn element_state(
    reference: &ElementReference,
    x: &[Vector3<f64>; 3],
    material: &MembraneMaterial,
    wrinkling: Wrinkling,
) -> ElementState {
    element_state_from(&reference.dm_inv, x, material, wrinkling)
}

/// The element state from the inverse reference edge matrix alone (the hot-loop form;
/// forced inline so the unused energy density is optimised away in the step loop).
#[inline(always)]
pub(crate) fn element_state_from(
    dm_inv: &Matrix2<f64>,
    x: &[Vector3<f64>; 3],
    material: &MembraneMaterial,
    wrinkling: Wrinkling,
) -> ElementState {
    let f = Matrix3x2::from_columns(&[x[1] - x[0], x[2] - x[0]]) * dm_inv;
    let green = (f.transpose() * f - Matrix2::identity()) * 0.5;
    let elastic = material.svk_stress(&green);
    let (pk2, energy_density) = match wrinkling {
        Wrinkling::Elastic => (elastic, 0.5 * elastic.component_mul(&green).sum()),
        Wrinkling::TensionField => {
            let (_, s2, _) = principal2(&elastic);
            if s2 > 0.0 {
                (elastic, 0.5 * elastic.component_mul(&green).sum())
            } else {
                let (e1, _, ang) = principal2(&green);
                if e1 <= 0.0 {
                    (Matrix2::zeros(), 0.0)
                } else {
                    let n1 = Vector2::new(ang.cos(), ang.sin());
                    let s = material.young_modulus * e1;
                    (n1 * n1.transpose() * s, 0.5 * s * e1)
                }
            }
        }
    };
    ElementState {
        f,
        green,
        pk2,
        energy_density,
    }
}

/// Corner forces `A0 t F S grad N_a` from a state; the first is minus the sum of the other
/// two, so the three sum to zero exactly in floating point. Also returns `P = A0 t F S`.
#[inline]
pub(crate) fn corner_forces(
    st: &ElementState,
    dm_inv: &Matrix2<f64>,
    area_t: f64,
) -> ([Vector3<f64>; 3], Matrix3x2<f64>) {
    let p = st.f * st.pk2 * area_t;
    // grad N2 and grad N3 are the rows of dm_inv.
    let f1 = p * Vector2::new(dm_inv[(0, 0)], dm_inv[(0, 1)]);
    let f2 = p * Vector2::new(dm_inv[(1, 0)], dm_inv[(1, 1)]);
    ([-(f1 + f2), f1, f2], p)
}

/// Internal nodal forces `r^int` \[N\] of one triangle (Eq. 6, the vector subtracted in
/// Eq. 7: `M a = R_ext - R_int`) at current node positions `x` \[m\], and its strain energy \[J\].
///
/// They sum to zero and carry no net moment about any point, for any `x`.
pub fn element_internal_forces(
    reference: &ElementReference,
    x: &[Vector3<f64>; 3],
    material: &MembraneMaterial,
    wrinkling: Wrinkling,
) -> ([Vector3<f64>; 3], f64) {
    let st = element_state(reference, x, material, wrinkling);
    let scale = reference.area * material.thickness;
    let p = st.f * st.pk2 * scale;
    let g = reference.shape_gradients();
    ([p * g[0], p * g[1], p * g[2]], scale * st.energy_density)
}

/// Exact central-difference stability limit `2 / w_max` \[s\] of one linear (small-strain)
/// triangle with its own lumped mass `rho t A0 / 3` per node, no mass scaling, no damping.
///
/// With `K_e = A t B^T C B` and `M_e = (rho t A / 3) I`, the non-zero eigenvalues of
/// `M_e^-1 K_e` are `3 / rho` times those of the 3x3 product `C (B B^T)`, computed here as
/// the symmetric `L^T (B B^T) L` with `C = L L^T`. By the element eigenvalue theorem the
/// assembled mesh's `w_max` is at most the largest element `w_max`, so the minimum of this
/// over the triangles is a safe step for the mesh. (The popular `h_min / c` is *not* safe
/// for CSTs: it exceeds this limit by 8.7 % for a right triangle with legs 0.50 and 0.71 at
/// nu = 0.)
pub fn linear_critical_step(reference: &ElementReference, material: &MembraneMaterial) -> f64 {
    let (y, nu) = (material.young_modulus, material.poisson_ratio);
    let d = y / (1.0 - nu * nu);
    let c = Matrix3::new(
        d,
        d * nu,
        0.0,
        d * nu,
        d,
        0.0,
        0.0,
        0.0,
        0.5 * d * (1.0 - nu),
    );
    let mut g = Matrix3::zeros();
    for gr in reference.shape_gradients() {
        let (gx, gy) = (gr.x, gr.y);
        g += Matrix3::new(
            gx * gx,
            0.0,
            gx * gy,
            0.0,
            gy * gy,
            gx * gy,
            gx * gy,
            gx * gy,
            gx * gx + gy * gy,
        );
    }
    let lambda_max = match c.cholesky() {
        Some(ch) => {
            let l = ch.l();
            let sym = l.transpose() * g * l;
            sym.symmetric_eigenvalues().max()
        }
        // C is SPD for every validated Poisson ratio; keep a safe fallback anyway.
        None => (c * g).trace(),
    };
    let w2 = 3.0 * lambda_max / material.density;
    2.0 / w2.sqrt()
}

/// Stiffening factor `k >= 1` of one triangle in its current state: how much a stretched
/// St Venant–Kirchhoff triangle's highest frequency squared exceeds the linear one. In
/// uniaxial stretch the tangent is `dP/dlambda = E (3 lambda^2 - 1) / 2 = E (1 + 3 E1)`
/// (`E1` the major principal Green strain); in equibiaxial stretch the material part
/// scales with `lambda^2 = 1 + 2 E1` and the geometric (stress) stiffness adds about
/// `S / C11 = (1 + nu) E1`, so `k ≈ 1 + (3 + nu) E1`. `k = 1 + 4 E1` covers both. `E1` is
/// bounded from above by Gershgorin (`max(E11, E22) + |E12|`: no square root on the hot
/// path, errs on the safe side by at most `|E12|`). The property test
/// `stretched_critical_step_estimate_is_below_the_tangent_limit` checks the estimate
/// against the exact tangent limit for stretches up to 1.3; with `1 + 3 E1` it finds a
/// near-equibiaxial counterexample (stretches 1.053 and 1.048, kept in
/// `proptest-regressions/`).
#[inline]
pub(crate) fn stiffening(green: &Matrix2<f64>) -> f64 {
    let b = (0.5 * (green[(0, 1)] + green[(1, 0)])).abs();
    let e1 = green[(0, 0)].max(green[(1, 1)]) + b;
    1.0 + 4.0 * e1.max(0.0)
}

/// Critical step \[s\] from the largest element score `k / base_dt^2` \[1/s^2\] (`base_dt` from
/// [`linear_critical_step`], `k` from the stiffening): `dt0 = sqrt(m_s / score)` with the
/// mass scaling `m_s`, then the central-difference limit with mass-proportional damping
/// `alpha`, `dt = (2/w)(sqrt(1 + xi^2) - xi)`, `w = 2/dt0`, `xi = alpha / (2 w)`. The estimate
/// ignores the geometric stiffness of pressure and prestress, of relative size
/// strain x (element size / radius of curvature), negligible for a membrane.
pub(crate) fn critical_step_from_score(score: f64, mass_scale: f64, alpha: f64) -> f64 {
    let dt0 = (mass_scale / score).sqrt();
    let w = 2.0 / dt0;
    let xi = alpha / (2.0 * w);
    (2.0 / w) * ((1.0 + xi * xi).sqrt() - xi)
}

/// Output state of one triangle. Sign convention of the public values: **compression
/// positive** (design §1), so a stretched membrane has negative strains and forces.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TriangleResultants {
    /// Current area A \[m^2\].
    pub area: f64,
    /// Current unit normal (orientation from the node order).
    pub normal: Vector3<f64>,
    /// Current centroid \[m\].
    pub centroid: Vector3<f64>,
    /// Green–Lagrange strain tensor \[-\], compression positive, in global axes of the
    /// *reference* configuration (tangent to the reference triangle): `-R0 E R0^T`.
    pub green_strain: Matrix3<f64>,
    /// Principal in-plane Green strains \[-\], compression positive, larger first.
    pub principal_strains: [f64; 2],
    /// Membrane force tensor (Cauchy stress times reference thickness, force per unit
    /// *current* length) \[N/m\], compression positive, in global axes, tangent to the
    /// current triangle: `-(t / J) F S F^T` with `J = A / A0`.
    pub membrane_force: Matrix3<f64>,
    /// Principal membrane forces \[N/m\], compression positive, larger first.
    pub principal_forces: [f64; 2],
    /// Strain energy of the triangle \[J\].
    pub strain_energy: f64,
}

pub(crate) fn element_resultants(
    reference: &ElementReference,
    x: &[Vector3<f64>; 3],
    material: &MembraneMaterial,
    wrinkling: Wrinkling,
) -> TriangleResultants {
    let st = element_state(reference, x, material, wrinkling);
    let c = (x[1] - x[0]).cross(&(x[2] - x[0]));
    let area = 0.5 * c.norm();
    let normal = c / (2.0 * area);
    let j = area / reference.area;
    let green_strain = -(reference.frame * st.green * reference.frame.transpose());
    let (e1, e2, _) = principal2(&st.green);
    let membrane_force = -(st.f * st.pk2 * st.f.transpose()) * (material.thickness / j);
    // Principal values of the tangent tensor: those of the 2x2 in the current local frame.
    let t1 = (x[1] - x[0]).normalize();
    let t2 = normal.cross(&t1);
    let basis = Matrix3x2::from_columns(&[t1, t2]);
    let n2 = basis.transpose() * membrane_force * basis;
    let (n_1, n_2, _) = principal2(&n2);
    TriangleResultants {
        area,
        normal,
        centroid: (x[0] + x[1] + x[2]) / 3.0,
        green_strain,
        principal_strains: [-e2, -e1],
        membrane_force,
        principal_forces: [n_1, n_2],
        strain_energy: st.energy_density * reference.area * material.thickness,
    }
}
