//! Sample preparation (design §10, paper Section 3.1): a seeded contact-free cloud with a
//! scaled grading, isotropic compaction with a preparation friction, then the shearing
//! contact law; a target void ratio in one pass (the preparation friction steered down
//! during one compaction, [`prepare_one_pass`]) or by a search on the preparation friction
//! ([`prepare_to_void_ratio`]); save and reload (serde JSON).

use crate::error::{check, io_err, Result, TriaxialError};
pub use crate::measure::{
    boundary_porosity, porosity_in_measurement_sphere, specimen_measurement_sphere,
};
use crate::membrane::MembraneSettings;
use boundary_conditions::{
    compact_isotropic, Boundary, BoundaryKind, CompactionConfig, FlexibleMembrane,
    PeriodicBoundary, PeriodicConfig, RigidBox, RigidBoxConfig, ServoConfig,
};
use dem_core::{
    Domain, Particles, PeriodicCell, RollingResistanceLinear, Vec3, World, WorldConfig,
};
use granular_stats::{PorosityMeasurement, Psd, PsdTable};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The contact law of the prepared samples (paper Appendix A).
pub type Law = RollingResistanceLinear;

/// Specimen geometry after consolidation (approximately: a rigid box or periodic cell
/// shrinks from the loose cloud to about this size; the exact size depends on the void
/// ratio reached). Lengths in m.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "shape", rename_all = "snake_case")]
pub enum SpecimenShape {
    /// A rectangular box or periodic cell (paper: 0.2 x 0.2 x 0.3 m).
    Box {
        /// Width along X \[m\].
        width_x: f64,
        /// Width along Y \[m\].
        width_y: f64,
        /// Height along Z \[m\].
        height: f64,
    },
    /// A cylinder with its axis along Z (the membrane specimen, paper: 0.2 x 0.3 m).
    Cylinder {
        /// Diameter \[m\].
        diameter: f64,
        /// Height \[m\].
        height: f64,
    },
}

impl SpecimenShape {
    /// Volume \[m^3\].
    pub fn volume(&self) -> f64 {
        match *self {
            SpecimenShape::Box {
                width_x,
                width_y,
                height,
            } => width_x * width_y * height,
            SpecimenShape::Cylinder { diameter, height } => {
                std::f64::consts::PI * 0.25 * diameter * diameter * height
            }
        }
    }

    /// The same shape with every length multiplied by `f`.
    pub fn scaled(&self, f: f64) -> Self {
        match *self {
            SpecimenShape::Box {
                width_x,
                width_y,
                height,
            } => SpecimenShape::Box {
                width_x: f * width_x,
                width_y: f * width_y,
                height: f * height,
            },
            SpecimenShape::Cylinder { diameter, height } => SpecimenShape::Cylinder {
                diameter: f * diameter,
                height: f * height,
            },
        }
    }

    fn validate(&self) -> Result<()> {
        let dims: Vec<(&'static str, f64)> = match *self {
            SpecimenShape::Box {
                width_x,
                width_y,
                height,
            } => vec![
                ("width_x", width_x),
                ("width_y", width_y),
                ("height", height),
            ],
            SpecimenShape::Cylinder { diameter, height } => {
                vec![("diameter", diameter), ("height", height)]
            }
        };
        for (n, v) in dims {
            check(n, v, v > 0.0, "specimen size must be finite and > 0 [m]")?;
        }
        Ok(())
    }
}

/// Which grading.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "psd", rename_all = "snake_case")]
pub enum PsdChoice {
    /// Toyoura sand ([`granular_stats::Psd::toyoura`]), shape kept, sizes scaled.
    Toyoura,
    /// A user table (diameters \[m\] and percent passing by mass); shape kept, sizes scaled.
    Table(PsdTable),
}

impl PsdChoice {
    /// The validated PSD. Errors: [`TriaxialError::Stats`] for a bad table.
    pub fn psd(&self) -> Result<Psd> {
        Ok(match self {
            PsdChoice::Toyoura => Psd::toyoura(),
            PsdChoice::Table(t) => Psd::try_from(t.clone())?,
        })
    }
}

/// How the grain sizes are fixed (paper Section 3.1: "the real PSD of the sand is scaled to
/// fit this specified number of particles and the size of the specimen").
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "sizing", rename_all = "snake_case")]
pub enum Sizing {
    /// `n` grains: the grading is scaled (shape unchanged) so that they fill the specimen
    /// volume at `expected_solid_fraction`.
    Count {
        /// Number of grains (>= 10).
        n: usize,
    },
    /// Diameters mapped onto `[d_min, d_max]` \[m\] (log-affinely, see
    /// [`granular_stats::Psd::scaled_to_range`]); the count follows from the specimen
    /// volume and `expected_solid_fraction`. The paper's 4–20 mm in 0.2 x 0.3 m gives about
    /// 24,000 grains (granular-stats documents the paper's inconsistency with "7500+").
    Range {
        /// Smallest diameter \[m\].
        d_min: f64,
        /// Largest diameter \[m\].
        d_max: f64,
    },
}

/// Which porosity a preparation reports as *the* porosity of the sample (and so which one
/// [`prepare_to_void_ratio`] aims at). Both are always in the [`PreparationReport`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum PorosityMeasure {
    /// The paper's choice (Section 3.1): rigid box and periodic cell from the boundary
    /// volume, membrane from the 95 % measurement sphere.
    #[default]
    Paper,
    /// Always from the boundary volume (membrane: the Eq. 8 volume enclosed by the mesh).
    BoundaryVolume,
    /// Always from the 95 % measurement sphere at the specimen's centre (design §8; see
    /// [`specimen_measurement_sphere`]). On a small rigid-box sample this leaves out most of
    /// the loose layer of grains along the walls, which the boundary volume counts; use it to
    /// give the three boundaries the same interior void ratio.
    MeasurementSphere,
}

/// Everything that defines a prepared sample, as plain data (serde; one JSON file).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SampleSpec {
    /// Boundary that prepares and later shears the sample.
    pub boundary: BoundaryKind,
    /// Specimen geometry after consolidation (approximate) \[m\].
    pub shape: SpecimenShape,
    /// Grading.
    pub psd: PsdChoice,
    /// Grain count or size range.
    pub sizing: Sizing,
    /// Grain density \[kg/m^3\] (default 2650, Toyoura Gs = 2.65).
    pub grain_density: f64,
    /// Seed of the radii and the cloud positions.
    pub seed: u64,
    /// Solid fraction of the loose cloud (its region is the specimen scaled by
    /// `(expected / cloud)^(1/3)`) \[-\], in (0, 0.35]. Default 0.3.
    pub cloud_solid_fraction: f64,
    /// Solid fraction expected after consolidation, used to size grains and cloud \[-\], in
    /// (0, 0.74). Default 0.6 (e = 0.667, the paper's dense sample).
    pub expected_solid_fraction: f64,
    /// Isotropic consolidation stress \[Pa\] (paper: 400 kPa).
    pub confining_stress: f64,
    /// Sliding friction during compaction \[-\] (lower = denser).
    pub preparation_friction: f64,
    /// Rolling friction coefficient mu_r during compaction \[-\] (default 0: off). The paper
    /// regulates the porosity with both coefficients (Section 3.1); rolling resistance
    /// reaches looser packings than sliding friction alone (at 400 kPa and 400 grains,
    /// friction up to 1 alone stops near e = 0.71 in the membrane). Absent in a file: 0.
    #[serde(default)]
    pub preparation_rolling_friction: f64,
    /// Contact law for shearing (paper Table 1; see dem-core for the kn/ks assumption).
    pub shear_law: Law,
    /// Sliding friction particle–platen for a rigid box \[-\] (default 0: the paper's
    /// frictionless rigid walls; lateral walls are always frictionless).
    pub platen_friction: f64,
    /// Engine settings (damping, safety factor, skin).
    pub world: WorldConfig,
    /// Boundary servo settings (default: boundary-conditions' defaults with the speed caps
    /// raised to 2 m/s, so the faces close the loose cloud quickly; shearing servo speeds
    /// stay far below the caps). Below 100 kPa [`SampleSpec::new`] lowers the caps to
    /// `2 m/s sqrt(p / 100 kPa)`, see [`preparation_speed_cap`].
    pub servo: ServoConfig,
    /// Relative tolerance on every boundary stress at the end of consolidation \[-\]
    /// (default 0.01). The first (preparation-friction) stage stops at five times this
    /// tolerance and five times `unbalanced_tolerance`, one check passing; the second stage
    /// (shearing law) must meet both, three checks in a row.
    pub stress_tolerance: f64,
    /// Bound on the unbalanced force ratio at the end of consolidation \[-\] (default 0.01).
    pub unbalanced_tolerance: f64,
    /// Step budget of each of the two consolidation stages (default 400 000).
    pub max_steps: u64,
    /// Membrane settings (FlexibleMembrane only; ignored by the other boundaries). Absent
    /// in a file: the defaults.
    #[serde(default)]
    pub membrane: MembraneSettings,
    /// Which porosity is the sample's (default [`PorosityMeasure::Paper`]). Absent in a file:
    /// the default.
    #[serde(default)]
    pub porosity_measure: PorosityMeasure,
}

impl SampleSpec {
    /// A spec with the paper's material (Table 1, Toyoura grading, 2650 kg/m^3) for `n`
    /// grains in `shape`, consolidated to `confining_stress` \[Pa\] in `boundary`.
    pub fn new(
        boundary: BoundaryKind,
        shape: SpecimenShape,
        n: usize,
        confining_stress: f64,
    ) -> Self {
        Self {
            boundary,
            shape,
            psd: PsdChoice::Toyoura,
            sizing: Sizing::Count { n },
            grain_density: granular_stats::TOYOURA_GRAIN_DENSITY,
            seed: 1,
            cloud_solid_fraction: 0.3,
            expected_solid_fraction: 0.6,
            confining_stress,
            preparation_friction: 0.1,
            preparation_rolling_friction: 0.0,
            shear_law: Law::default(),
            platen_friction: 0.0,
            world: WorldConfig {
                assumed_contacts: 6,
                ..Default::default()
            },
            servo: ServoConfig {
                max_lateral_speed: preparation_speed_cap(confining_stress),
                max_platen_speed: preparation_speed_cap(confining_stress),
                ..Default::default()
            },
            stress_tolerance: 0.01,
            unbalanced_tolerance: 0.01,
            max_steps: 400_000,
            membrane: MembraneSettings::default(),
            porosity_measure: PorosityMeasure::Paper,
        }
    }

    /// Checks every number. Errors: [`TriaxialError::InvalidParameter`] naming the field;
    /// the shape must match the boundary (a cylinder for the membrane, a box otherwise).
    pub fn validate(&self) -> Result<()> {
        self.shape.validate()?;
        check(
            "grain_density",
            self.grain_density,
            self.grain_density > 0.0,
            "must be > 0 [kg/m^3]",
        )?;
        check(
            "cloud_solid_fraction",
            self.cloud_solid_fraction,
            self.cloud_solid_fraction > 0.0 && self.cloud_solid_fraction <= 0.35,
            "must be in (0, 0.35] (random addition jams above)",
        )?;
        check(
            "expected_solid_fraction",
            self.expected_solid_fraction,
            self.expected_solid_fraction > 0.0 && self.expected_solid_fraction < 0.74,
            "must be in (0, 0.74)",
        )?;
        check(
            "confining_stress",
            self.confining_stress,
            self.confining_stress > 0.0,
            "must be > 0 [Pa]",
        )?;
        check(
            "preparation_friction",
            self.preparation_friction,
            self.preparation_friction >= 0.0,
            "must be >= 0",
        )?;
        check(
            "preparation_rolling_friction",
            self.preparation_rolling_friction,
            self.preparation_rolling_friction >= 0.0,
            "must be >= 0",
        )?;
        check(
            "platen_friction",
            self.platen_friction,
            self.platen_friction >= 0.0,
            "must be >= 0",
        )?;
        check(
            "stress_tolerance",
            self.stress_tolerance,
            self.stress_tolerance > 0.0,
            "must be > 0",
        )?;
        check(
            "unbalanced_tolerance",
            self.unbalanced_tolerance,
            self.unbalanced_tolerance > 0.0,
            "must be > 0",
        )?;
        if let Sizing::Count { n } = self.sizing {
            if n < 10 {
                return Err(TriaxialError::InvalidParameter {
                    name: "sizing.n",
                    value: n as f64,
                    reason: "need at least 10 grains",
                });
            }
        }
        if let (
            BoundaryKind::PeriodicCell,
            SpecimenShape::Box {
                width_x,
                width_y,
                height,
            },
        ) = (self.boundary, self.shape)
        {
            // The engine's minimum-image limit, checked on the grains this spec draws.
            let (psd, n) = self.grading()?;
            let radii = psd.generate_radii(n, self.seed)?;
            let r_max = radii.iter().copied().fold(0.0, f64::max);
            let r_min = radii.iter().copied().fold(f64::INFINITY, f64::min);
            let skin = self.world.skin.unwrap_or(0.5 * r_min);
            let width = width_x.min(width_y).min(height);
            if width < 2.0 * (2.0 * r_max + skin) {
                return Err(TriaxialError::InvalidParameter {
                    name: "shape (periodic cell width)",
                    value: width,
                    reason: "below 2 (2 r_max + skin), the periodic cell's minimum-image limit: use more grains (smaller ones for the same cell), a narrower grading or a smaller world.skin",
                });
            }
        }
        match (self.boundary, self.shape) {
            (BoundaryKind::FlexibleMembrane, SpecimenShape::Cylinder { .. }) => {
                self.membrane.validate()
            }
            (BoundaryKind::FlexibleMembrane, SpecimenShape::Box { .. }) => {
                Err(TriaxialError::InvalidParameter {
                    name: "shape (box)",
                    value: f64::NAN,
                    reason: "the FlexibleMembrane boundary needs a cylinder shape",
                })
            }
            (_, SpecimenShape::Cylinder { .. }) => Err(TriaxialError::InvalidParameter {
                name: "shape (cylinder)",
                value: f64::NAN,
                reason: "a cylinder needs the FlexibleMembrane boundary; use a box shape",
            }),
            _ => Ok(()),
        }
    }

    /// A rough upper estimate of the memory a run of this sample needs \[bytes\]: 4 kB per
    /// grain (state, neighbour list, contact histories) and, on the membrane, 1 kB per
    /// triangle of the mesh its `edge_diameters` and `row_diameters` give (the mean
    /// diameter estimated from the shape, the grain count and a solid fraction of 0.6).
    /// The examples compare it with the machine's available memory before any work, so a
    /// size that cannot fit fails in a second instead of aborting on an allocation.
    ///
    /// Errors: those of [`SampleSpec::grading`].
    pub fn memory_estimate(&self) -> Result<f64> {
        let n = match self.sizing {
            Sizing::Count { n } => n,
            _ => self.grading()?.1,
        } as f64;
        let mut bytes = 4096.0 * n;
        if let (BoundaryKind::FlexibleMembrane, SpecimenShape::Cylinder { diameter, height }) =
            (self.boundary, self.shape)
        {
            let d = (6.0 * 0.6 * self.shape.volume() / (std::f64::consts::PI * n)).cbrt();
            let around = std::f64::consts::PI * diameter / (self.membrane.edge_diameters * d);
            let rows = height / (self.membrane.row_diameters * d);
            bytes += 1024.0 * 2.0 * around.max(1.0) * rows.max(1.0);
        }
        Ok(bytes)
    }

    /// The scaled PSD and the number of grains.
    ///
    /// Errors: [`TriaxialError::Stats`] for a bad grading or size range,
    /// [`TriaxialError::InvalidParameter`] for a range that gives fewer than 10 grains.
    pub fn grading(&self) -> Result<(Psd, usize)> {
        let base = self.psd.psd()?;
        let v = self.shape.volume();
        match self.sizing {
            Sizing::Count { n } => {
                Ok((base.scaled_to_fill(n, v, self.expected_solid_fraction)?, n))
            }
            Sizing::Range { d_min, d_max } => {
                let psd = base.scaled_to_range(d_min, d_max)?;
                let per = std::f64::consts::PI / 6.0 * psd.mean_cube_diameter();
                let n = (self.expected_solid_fraction * v / per).round();
                if n.is_nan() || n < 10.0 {
                    return Err(TriaxialError::InvalidParameter {
                        name: "sizing (grains that fit the specimen)",
                        value: n,
                        reason: "the size range gives fewer than 10 grains: use smaller grains or a larger specimen",
                    });
                }
                Ok((psd, n as usize))
            }
        }
    }
}

/// A contact-free cloud: positions \[m\] and radii \[m\], plus the region `[lo, hi]` it fills.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Cloud {
    /// Sphere centres \[m\].
    pub positions: Vec<Vec3>,
    /// Radii \[m\].
    pub radii: Vec<f64>,
    /// Lower corner of the region \[m\].
    pub lo: Vec3,
    /// Upper corner of the region \[m\].
    pub hi: Vec3,
    /// True for a periodic region (no overlap across faces, minimum image).
    pub periodic: bool,
}

/// Generates the seeded contact-free cloud of `spec` (random sequential addition, largest
/// grains first, with a cell grid so the cost grows linearly with the count). The region is
/// the specimen shape scaled to `cloud_solid_fraction`; a box lies in `[0, W] x [0, W] x [0, H]`,
/// a cylinder is centred on the Z axis with its base at z = 0.
///
/// Bitwise reproducible for a given spec (ChaCha8 generator seeded from `spec.seed`).
///
/// Errors: as [`SampleSpec::grading`]; [`TriaxialError::CloudTooDense`] when a sphere finds
/// no free place in 20,000 tries; invalid numbers in the spec.
pub fn generate_cloud(spec: &SampleSpec) -> Result<Cloud> {
    spec.shape.validate()?;
    check(
        "cloud_solid_fraction",
        spec.cloud_solid_fraction,
        spec.cloud_solid_fraction > 0.0 && spec.cloud_solid_fraction <= 0.35,
        "must be in (0, 0.35]",
    )?;
    let (psd, n) = spec.grading()?;
    let mut radii = psd.generate_radii(n, spec.seed)?;
    radii.sort_by(|a, b| b.total_cmp(a));
    let f = (spec.expected_solid_fraction / spec.cloud_solid_fraction).cbrt();
    let shape = spec.shape.scaled(f);
    let periodic = spec.boundary == BoundaryKind::PeriodicCell;
    let (lo, hi) = bounding_region(spec)?;
    let r_max = radii[0];
    let size = hi - lo;
    for a in 0..3 {
        let room = if periodic {
            size[a]
        } else {
            size[a] - 2.0 * r_max
        };
        check(
            "cloud region (size minus largest diameter)",
            room,
            room > 0.0,
            "grains too large for the specimen",
        )?;
    }
    let cell = 2.0 * r_max;
    let dims: [usize; 3] = std::array::from_fn(|a| ((size[a] / cell).floor() as usize).max(1));
    // With fewer than 3 cells along an axis of a periodic region the +-1 neighbourhood would
    // visit a cell twice; checking every placed sphere is exact and cheap at that size.
    let brute = periodic && dims.iter().any(|&d| d < 3);
    let mut grid: Vec<Vec<u32>> = vec![Vec::new(); dims[0] * dims[1] * dims[2]];
    let cell_of = |x: &Vec3| -> [usize; 3] {
        std::array::from_fn(|a| {
            let t = ((x[a] - lo[a]) / size[a] * dims[a] as f64).floor() as isize;
            t.clamp(0, dims[a] as isize - 1) as usize
        })
    };
    let min_image = |mut d: Vec3| {
        if periodic {
            for a in 0..3 {
                d[a] -= size[a] * (d[a] / size[a]).round();
            }
        }
        d
    };
    let mut rng = ChaCha8Rng::seed_from_u64(spec.seed ^ 0x5EED_C10D_0000_0001);
    let mut pos: Vec<Vec3> = Vec::with_capacity(n);
    const TRIES: usize = 20_000;
    for (k, &r) in radii.iter().enumerate() {
        let mut placed = false;
        for _ in 0..TRIES {
            let x = match shape {
                SpecimenShape::Cylinder { diameter, height } => {
                    let rr = 0.5 * diameter - r;
                    let mut p;
                    loop {
                        p = Vec3::new(rng.gen_range(-rr..rr), rng.gen_range(-rr..rr), 0.0);
                        if p.x * p.x + p.y * p.y <= rr * rr {
                            break;
                        }
                    }
                    p.z = rng.gen_range(r..height - r);
                    p
                }
                SpecimenShape::Box { .. } => Vec3::from_fn(|a, _| {
                    if periodic {
                        rng.gen_range(lo[a]..hi[a])
                    } else {
                        rng.gen_range(lo[a] + r..hi[a] - r)
                    }
                }),
            };
            let overlaps = |j: usize| {
                let d = min_image(x - pos[j]);
                let s = r + radii[j];
                d.norm_squared() <= s * s
            };
            let free = if brute {
                !(0..pos.len()).any(overlaps)
            } else {
                let c = cell_of(&x);
                let mut free = true;
                'outer: for dx in -1isize..=1 {
                    for dy in -1isize..=1 {
                        for dz in -1isize..=1 {
                            let mut idx = [0usize; 3];
                            let mut skip = false;
                            for (a, dd) in [dx, dy, dz].into_iter().enumerate() {
                                let t = c[a] as isize + dd;
                                let m = dims[a] as isize;
                                if periodic {
                                    idx[a] = t.rem_euclid(m) as usize;
                                } else if t < 0 || t >= m {
                                    skip = true;
                                } else {
                                    idx[a] = t as usize;
                                }
                            }
                            if skip {
                                continue;
                            }
                            let g = (idx[2] * dims[1] + idx[1]) * dims[0] + idx[0];
                            if grid[g].iter().any(|&j| overlaps(j as usize)) {
                                free = false;
                                break 'outer;
                            }
                        }
                    }
                }
                free
            };
            if free {
                let c = cell_of(&x);
                grid[(c[2] * dims[1] + c[1]) * dims[0] + c[0]].push(pos.len() as u32);
                pos.push(x);
                placed = true;
                break;
            }
        }
        if !placed {
            return Err(TriaxialError::CloudTooDense {
                index: k,
                radius: r,
                tries: TRIES,
                solid_fraction: spec.cloud_solid_fraction,
            });
        }
    }
    Ok(Cloud {
        positions: pos,
        radii,
        lo,
        hi,
        periodic,
    })
}

/// The boundary of a prepared sample, as concrete serialisable data.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(tag = "kind")]
#[allow(clippy::large_enum_variant)] // one per sample; boxing would only add an indirection
pub enum SampleBoundary {
    /// Six rigid walls.
    RigidBox(RigidBox<Law>),
    /// Periodic cell.
    PeriodicCell(PeriodicBoundary<Law>),
    /// CST membrane between two platens (membrane nodes, grain–membrane contact histories
    /// and servo state are all saved; a reloaded sample continues bitwise).
    FlexibleMembrane(FlexibleMembrane<Law>),
}

impl SampleBoundary {
    /// The boundary behind the trait.
    pub fn as_dyn_mut(&mut self) -> &mut dyn Boundary<Law> {
        match self {
            SampleBoundary::RigidBox(b) => b,
            SampleBoundary::PeriodicCell(b) => b,
            SampleBoundary::FlexibleMembrane(b) => b,
        }
    }
    /// The boundary behind the trait (shared).
    pub fn as_dyn(&self) -> &dyn Boundary<Law> {
        match self {
            SampleBoundary::RigidBox(b) => b,
            SampleBoundary::PeriodicCell(b) => b,
            SampleBoundary::FlexibleMembrane(b) => b,
        }
    }
    /// The membrane boundary, if this is one.
    pub fn membrane(&self) -> Option<&FlexibleMembrane<Law>> {
        match self {
            SampleBoundary::FlexibleMembrane(b) => Some(b),
            _ => None,
        }
    }
}

/// The enum is itself a boundary: every method goes to the boundary it holds, so the
/// protocols drive a prepared sample's boundary (and can save it in a checkpoint) with no
/// knowledge of which one it is.
impl Boundary<Law> for SampleBoundary {
    fn kind(&self) -> BoundaryKind {
        self.as_dyn().kind()
    }
    fn name(&self) -> &'static str {
        self.as_dyn().name()
    }
    fn set_lateral_control(
        &mut self,
        control: boundary_conditions::LateralControl,
    ) -> boundary_conditions::Result<()> {
        self.as_dyn_mut().set_lateral_control(control)
    }
    fn set_axial_control(
        &mut self,
        control: boundary_conditions::AxialControl,
    ) -> boundary_conditions::Result<()> {
        self.as_dyn_mut().set_axial_control(control)
    }
    fn lateral_control(&self) -> boundary_conditions::LateralControl {
        self.as_dyn().lateral_control()
    }
    fn axial_control(&self) -> boundary_conditions::AxialControl {
        self.as_dyn().axial_control()
    }
    fn set_isotropic_target(&mut self, target: f64) -> boundary_conditions::Result<()> {
        self.as_dyn_mut().set_isotropic_target(target)
    }
    fn step(&mut self, world: &mut World<Law>) -> boundary_conditions::Result<()> {
        self.as_dyn_mut().step(world)
    }
    fn state(&self) -> boundary_conditions::BoundaryState {
        self.as_dyn().state()
    }
    fn lateral_stress_on_grains(&self) -> f64 {
        self.as_dyn().lateral_stress_on_grains()
    }
    fn reset_reference(&mut self) {
        self.as_dyn_mut().reset_reference()
    }
    fn stable_time_step(&self, world: &World<Law>) -> f64 {
        self.as_dyn().stable_time_step(world)
    }
    fn boundary_contacts(&self) -> Vec<granular_stats::Contact> {
        self.as_dyn().boundary_contacts()
    }
    fn energy(&self) -> dem_core::BodyEnergy {
        self.as_dyn().energy()
    }
    fn specimen_extent(&self, world: &World<Law>) -> Option<(Vec3, f64)> {
        self.as_dyn().specimen_extent(world)
    }
    fn servo_compliance(&self, world: &World<Law>) -> [f64; 2] {
        self.as_dyn().servo_compliance(world)
    }
    fn surface_mesh(&self) -> Option<boundary_conditions::SurfaceMesh> {
        self.as_dyn().surface_mesh()
    }
}

/// What preparation reached.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PreparationReport {
    /// Number of grains.
    pub n_particles: usize,
    /// Smallest and largest diameter \[m\].
    pub diameter_range: [f64; 2],
    /// Steps of the compaction with the preparation friction.
    pub compaction_steps: u64,
    /// Steps of the re-consolidation with the shearing law.
    pub consolidation_steps: u64,
    /// Boundary stresses at the end \[Pa\]: lateral x, lateral y, top, bottom.
    pub stresses: [f64; 4],
    /// Largest relative deviation of those from the target \[-\].
    pub stress_error: f64,
    /// Unbalanced force ratio at the end \[-\].
    pub unbalanced: f64,
    /// Porosity of the sample \[-\] as chosen by [`SampleSpec::porosity_measure`]: by
    /// default rigid box and periodic cell from the boundary volume and the grain volume,
    /// membrane from the 95 % measurement sphere (design §8, see `measurement_sphere`).
    /// This is what [`prepare_to_void_ratio`] aims at.
    pub porosity: f64,
    /// Void ratio `porosity / (1 - porosity)` \[-\].
    pub void_ratio: f64,
    /// Porosity from the boundary volume (membrane: Eq. 8) and the grain volume \[-\].
    #[serde(default)]
    pub boundary_porosity: f64,
    /// Porosity in the 95 % measurement sphere at the specimen's centre (exact
    /// sphere–sphere intersection volumes, granular-stats; see
    /// [`porosity_in_measurement_sphere`]), for every boundary. `None` only in files written
    /// before it was measured for all boundaries.
    #[serde(default)]
    pub measurement_sphere: Option<PorosityMeasurement>,
}

/// A consolidated sample ready for shearing: the world (shearing law), its boundary (strain
/// reference reset at the end of consolidation, controls holding the confining stress), the
/// spec it came from and what preparation reached. Serde: save it once, shear it many times.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct PreparedSample {
    /// The spec.
    pub spec: SampleSpec,
    /// The engine state.
    pub world: World<Law>,
    /// The boundary state.
    pub boundary: SampleBoundary,
    /// What preparation reached.
    pub report: PreparationReport,
}

/// The servo speed cap \[m/s\] of a preparation at `confining_stress` \[Pa\]:
/// `2 m/s min(1, sqrt(p / 100 kPa))`. Grains thrown by a face closing at speed `v` carry a
/// dynamic stress of order `rho v^2` (10.6 kPa at 2 m/s in quartz): a tenth of 100 kPa, but
/// as large as a 10 kPa target, where the periodic cell's servo then never settled
/// (measured on 250 grains: stresses 11–21 kPa, unbalanced ratio 0.14 after 400,000 steps;
/// with the scaled cap, 0.63 m/s, it settles in 118,000). At 100 kPa and above the cap is
/// 2 m/s exactly, as before.
pub fn preparation_speed_cap(confining_stress: f64) -> f64 {
    2.0 * (confining_stress / 100e3).sqrt().min(1.0)
}

/// The world and boundary of a file (sample or checkpoint) checked before use.
pub(crate) fn validate_state(world: &World<Law>, boundary: &SampleBoundary) -> Result<()> {
    world.validate()?;
    let n = world.particles().len();
    if let Some(c) = boundary
        .as_dyn()
        .boundary_contacts()
        .iter()
        .find(|c| c.i >= n)
    {
        return Err(TriaxialError::InvalidParameter {
            name: "boundary contact grain index",
            value: c.i as f64,
            reason: "must name one of the world's grains (the file is inconsistent)",
        });
    }
    Ok(())
}

/// Prepares `spec`: cloud, compaction with the preparation friction and rolling friction
/// (default none) to `confining_stress`, switch to `shear_law` (shear springs restart from
/// zero), re-consolidation, strain reference reset.
///
/// Errors: [`SampleSpec::validate`]; cloud generation; [`TriaxialError::Boundary`] for a
/// compaction that does not converge within `max_steps` (raise it or loosen the tolerances).
pub fn prepare(spec: &SampleSpec) -> Result<PreparedSample> {
    spec.validate()?;
    let cloud = generate_cloud(spec)?;
    if spec.boundary == BoundaryKind::FlexibleMembrane {
        return prepare_membrane(spec, &cloud);
    }
    let (mut world, mut boundary) = walls_first_stage(spec, &cloud, spec.preparation_friction)?;
    // The first stage only has to bring the cloud to the target; equilibrium to the full
    // tolerances is reached in the second stage, with the shearing law.
    let loose = loose_compaction(spec);
    let first = compact_isotropic(boundary.as_dyn_mut(), &mut world, &loose)?;
    walls_second_stage(spec, &cloud, &world, boundary, first.steps)
}

/// The consolidation settings of the second stage (full tolerances).
fn full_compaction(spec: &SampleSpec) -> CompactionConfig {
    CompactionConfig {
        stress_tolerance: spec.stress_tolerance,
        unbalanced_tolerance: spec.unbalanced_tolerance,
        max_steps: spec.max_steps,
        ..CompactionConfig::new(spec.confining_stress)
    }
}

/// The first (preparation-friction) stage of the rigid box and the periodic cell: five
/// times the tolerances, one check passing.
fn loose_compaction(spec: &SampleSpec) -> CompactionConfig {
    let cfg = full_compaction(spec);
    CompactionConfig {
        stress_tolerance: 5.0 * cfg.stress_tolerance,
        unbalanced_tolerance: 5.0 * cfg.unbalanced_tolerance,
        checks_in_a_row: 1,
        ..cfg
    }
}

/// The world (preparation law with friction `mu`) and boundary of the cloud, rigid box or
/// periodic cell.
fn walls_first_stage(
    spec: &SampleSpec,
    cloud: &Cloud,
    mu: f64,
) -> Result<(World<Law>, SampleBoundary)> {
    let particles = Particles::new(
        cloud.positions.clone(),
        cloud.radii.clone(),
        spec.grain_density,
    )?;
    let prep_law = Law {
        mu,
        mu_r: spec.preparation_rolling_friction,
        ..spec.shear_law
    };
    let domain = match spec.boundary {
        BoundaryKind::PeriodicCell => {
            Domain::Periodic(PeriodicCell::orthorhombic(cloud.lo, cloud.hi)?)
        }
        _ => Domain::Open,
    };
    let world = World::new(particles, domain, prep_law, spec.world.clone())?;
    let boundary = new_boundary(spec, &world)?;
    Ok((world, boundary))
}

/// The second stage of the rigid box and the periodic cell: the shearing law in a world and
/// boundary rebuilt at the compacted geometry, consolidation to the full tolerances, strain
/// reference reset, the report.
fn walls_second_stage(
    spec: &SampleSpec,
    cloud: &Cloud,
    world: &World<Law>,
    boundary: SampleBoundary,
    compaction_steps: u64,
) -> Result<PreparedSample> {
    let cfg = full_compaction(spec);
    // Second stage from rest with the shearing law, in a boundary
    // rebuilt at the compacted geometry (its grain density and contact springs restart;
    // normal forces follow from the geometry and are unchanged).
    let p = world.particles();
    let true_p = Particles::new(p.position.clone(), p.radius.clone(), spec.grain_density)?;
    let mut domain = world.domain().clone();
    if let Domain::Periodic(c) = &mut domain {
        c.set_velocity_gradient(dem_core::Mat3::zeros())?;
    }
    let mut world = World::new(true_p, domain, spec.shear_law, spec.world.clone())?;
    let mut boundary = match boundary {
        SampleBoundary::RigidBox(b) => {
            let w = b.wall_positions();
            let mut c = *b.config();
            c.lo = Vec3::new(w[0], w[2], w[4]);
            c.hi = Vec3::new(w[1], w[3], w[5]);
            SampleBoundary::RigidBox(RigidBox::new(&world, c)?)
        }
        SampleBoundary::PeriodicCell(b) => {
            SampleBoundary::PeriodicCell(PeriodicBoundary::new(&world, *b.config())?)
        }
        SampleBoundary::FlexibleMembrane(_) => {
            return Err(TriaxialError::Unsupported {
                what: "the rigid-box / periodic second stage on a membrane",
                alternative: "prepare the membrane sample with triaxial::prepare",
            })
        }
    };
    let second = compact_isotropic(boundary.as_dyn_mut(), &mut world, &cfg)?;
    boundary.as_dyn_mut().reset_reference();
    let s = second.state;
    let by_volume = boundary_porosity(world.particles(), s.volume);
    let sphere = porosity_in_measurement_sphere(&world, &boundary)?;
    let porosity = match spec.porosity_measure {
        PorosityMeasure::MeasurementSphere => sphere.porosity,
        PorosityMeasure::Paper | PorosityMeasure::BoundaryVolume => by_volume,
    };
    let report = PreparationReport {
        n_particles: world.particles().len(),
        diameter_range: [
            2.0 * cloud.radii.iter().copied().fold(f64::INFINITY, f64::min),
            2.0 * cloud.radii[0],
        ],
        compaction_steps,
        consolidation_steps: second.steps,
        stresses: [
            s.lateral_stress[0],
            s.lateral_stress[1],
            s.axial_stress_top,
            s.axial_stress_bottom,
        ],
        stress_error: second.stress_error,
        unbalanced: second.unbalanced,
        porosity,
        void_ratio: porosity / (1.0 - porosity),
        boundary_porosity: by_volume,
        measurement_sphere: Some(sphere),
    };
    Ok(PreparedSample {
        spec: spec.clone(),
        world,
        boundary,
        report,
    })
}

/// The membrane path of [`prepare`] (design §4): compaction of the cloud inside the rigid
/// cylinder with the preparation friction (grains and platens), then the shearing law, the
/// membrane installed at the compacted radius and height (stress-free there) and the sample
/// consolidated again under the cell pressure; strain reference reset. The porosity is
/// measured in the 95 % measurement sphere.
fn prepare_membrane(spec: &SampleSpec, cloud: &Cloud) -> Result<PreparedSample> {
    let (mut world, mut rigid) = membrane_first_stage(spec, cloud, spec.preparation_friction)?;
    // Full tolerances here (not the loose first stage of the walls): the membrane is made
    // stress-free at this geometry, so it should be the consolidated one.
    let first = compact_isotropic(&mut rigid, &mut world, &full_compaction(spec))?;
    membrane_second_stage(spec, cloud, &world, &rigid, first.steps)
}

/// The world (preparation law with friction `mu`) and the rigid cylinder of the membrane
/// path's first stage (its platens with friction `mu` too).
fn membrane_first_stage(
    spec: &SampleSpec,
    cloud: &Cloud,
    mu: f64,
) -> Result<(World<Law>, FlexibleMembrane<Law>)> {
    let set = &spec.membrane;
    let particles = Particles::new(
        cloud.positions.clone(),
        cloud.radii.clone(),
        spec.grain_density,
    )?;
    let prep_law = Law {
        mu,
        mu_r: spec.preparation_rolling_friction,
        ..spec.shear_law
    };
    let world = World::new(particles, Domain::Open, prep_law, spec.world.clone())?;
    let cfg0 = set.boundary_config(
        &world,
        0.5 * (cloud.hi.x - cloud.lo.x),
        cloud.lo.z,
        cloud.hi.z,
        dem_core::particles::mean_diameter(&cloud.radii),
        mu,
        spec.servo,
    )?;
    let rigid = FlexibleMembrane::new(&world, cfg0)?;
    Ok((world, rigid))
}

/// The membrane path's second stage: the shearing law, the membrane installed at the
/// compacted radius and height, consolidation under the cell pressure, the report.
fn membrane_second_stage(
    spec: &SampleSpec,
    cloud: &Cloud,
    world: &World<Law>,
    rigid: &FlexibleMembrane<Law>,
    compaction_steps: u64,
) -> Result<PreparedSample> {
    let set = &spec.membrane;
    let cfg = full_compaction(spec);
    let d_mean = dem_core::particles::mean_diameter(&cloud.radii);
    let p = world.particles();
    let true_p = Particles::new(p.position.clone(), p.radius.clone(), spec.grain_density)?;
    let mut world = World::new(true_p, Domain::Open, spec.shear_law, spec.world.clone())?;
    let [z_bottom, z_top] = rigid.platens();
    let mcfg = set.boundary_config(
        &world,
        rigid.radius(),
        z_bottom,
        z_top,
        d_mean,
        set.platen_friction.unwrap_or(spec.shear_law.mu),
        spec.servo,
    )?;
    let mut b = FlexibleMembrane::new(&world, mcfg)?;
    b.set_isotropic_target(spec.confining_stress)?;
    b.install_membrane()?;
    // With a volume criterion, checks 1000 steps apart: it needs a window longer than the
    // membrane's oscillations.
    let c2 = CompactionConfig {
        stress_tolerance: set.stress_tolerance,
        max_steps: set.max_steps,
        check_interval: if set.volume_tolerance.is_some() {
            1000
        } else {
            cfg.check_interval
        },
        volume_tolerance: set.volume_tolerance,
        ..cfg
    };
    let second = compact_isotropic(&mut b, &mut world, &c2)?;
    b.reset_reference();
    let s = b.state();
    let boundary = SampleBoundary::FlexibleMembrane(b);
    let measured = porosity_in_measurement_sphere(&world, &boundary)?;
    let p = world.particles();
    let by_volume = boundary_porosity(p, s.volume);
    let porosity = match spec.porosity_measure {
        PorosityMeasure::BoundaryVolume => by_volume,
        PorosityMeasure::Paper | PorosityMeasure::MeasurementSphere => measured.porosity,
    };
    let report = PreparationReport {
        n_particles: p.len(),
        diameter_range: [
            2.0 * cloud.radii.iter().copied().fold(f64::INFINITY, f64::min),
            2.0 * cloud.radii[0],
        ],
        compaction_steps,
        consolidation_steps: second.steps,
        stresses: [
            s.lateral_stress[0],
            s.lateral_stress[1],
            s.axial_stress_top,
            s.axial_stress_bottom,
        ],
        stress_error: second.stress_error,
        unbalanced: second.unbalanced,
        porosity,
        void_ratio: porosity / (1.0 - porosity),
        boundary_porosity: by_volume,
        measurement_sphere: Some(measured),
    };
    Ok(PreparedSample {
        spec: spec.clone(),
        world,
        boundary,
        report,
    })
}

fn new_boundary(spec: &SampleSpec, world: &World<Law>) -> Result<SampleBoundary> {
    Ok(match world.domain() {
        Domain::Open => {
            let mut c = RigidBoxConfig::new(Vec3::zeros(), Vec3::zeros());
            let (lo, hi) = bounding_region(spec)?;
            c.lo = lo;
            c.hi = hi;
            c.servo = spec.servo;
            c.platen_friction = spec.platen_friction;
            SampleBoundary::RigidBox(RigidBox::new(world, c)?)
        }
        Domain::Periodic(_) => {
            let cfg = PeriodicConfig {
                servo: spec.servo,
                ..Default::default()
            };
            SampleBoundary::PeriodicCell(PeriodicBoundary::new(world, cfg)?)
        }
    })
}

/// The cloud region `[lo, hi]` of `spec` \[m\] (see [`generate_cloud`]).
fn bounding_region(spec: &SampleSpec) -> Result<(Vec3, Vec3)> {
    let f = (spec.expected_solid_fraction / spec.cloud_solid_fraction).cbrt();
    Ok(match spec.shape.scaled(f) {
        SpecimenShape::Box {
            width_x,
            width_y,
            height,
        } => (Vec3::zeros(), Vec3::new(width_x, width_y, height)),
        SpecimenShape::Cylinder { diameter, height } => (
            Vec3::new(-0.5 * diameter, -0.5 * diameter, 0.0),
            Vec3::new(0.5 * diameter, 0.5 * diameter, height),
        ),
    })
}

impl PreparedSample {
    /// Saves as JSON (exact floats: serde_json's `float_roundtrip` is enabled in the
    /// workspace), for every boundary: a test on the reloaded sample gives the same bits as
    /// on this one. Errors: [`TriaxialError::Io`], [`TriaxialError::Parse`].
    pub fn save(&self, path: &Path) -> Result<()> {
        let text = serde_json::to_string(self).map_err(|e| TriaxialError::Parse {
            line: 0,
            reason: e.to_string(),
        })?;
        crate::files::write_atomic(path, text.as_bytes())
    }

    /// Loads a sample saved by [`PreparedSample::save`] and checks it
    /// ([`PreparedSample::validate`]). Errors: [`TriaxialError::Io`],
    /// [`TriaxialError::Parse`] (with serde's line), the errors of
    /// [`PreparedSample::validate`].
    pub fn load(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|e| io_err(path, e))?;
        let s: Self = serde_json::from_str(&text).map_err(|e| TriaxialError::Parse {
            line: e.line(),
            reason: e.to_string(),
        })?;
        s.validate()?;
        Ok(s)
    }

    /// Checks the consistency of a sample read from a file: the world
    /// ([`dem_core::World::validate`]: array lengths, pair indices, finite state), the
    /// spec, and the boundary's contacts naming existing grains.
    ///
    /// Errors: [`TriaxialError::Engine`] for the world, [`TriaxialError::InvalidParameter`]
    /// for the spec or a boundary contact's grain index.
    pub fn validate(&self) -> Result<()> {
        self.spec.validate()?;
        validate_state(&self.world, &self.boundary)
    }
}

/// One trial of [`prepare_to_void_ratio`] (a full preparation at this friction), or one
/// friction level of [`prepare_one_pass`] (the void ratio it settled at, was extrapolated
/// to when left early, or fell to when it overshot).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FrictionTrial {
    /// Preparation friction \[-\].
    pub friction: f64,
    /// Void ratio reached \[-\].
    pub void_ratio: f64,
}

/// What [`prepare_to_void_ratio`] or [`prepare_one_pass`] reached.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct VoidRatioSearch {
    /// Target void ratio \[-\].
    pub target: f64,
    /// Void ratio reached by the returned sample \[-\].
    pub reached: f64,
    /// Its preparation friction \[-\].
    pub friction: f64,
    /// Every trial in order (regula falsi: the bracket ends first, the second only when the
    /// first missed the target), or every friction level of the one pass.
    pub trials: Vec<FrictionTrial>,
    /// True if `|reached - target| <= tolerance`.
    pub converged: bool,
}

/// Prepares `spec` with the preparation friction chosen in `[mu_low, mu_high]` so that the
/// void ratio is within `tolerance` of `target` (regula falsi with the Illinois
/// modification on `e(mu) - target`; the void ratio grows with the friction). Each trial is
/// a full preparation of the same cloud, so the result is reproducible. After `max_trials`
/// the trial closest to the target is returned with `converged = false`.
///
/// Errors: [`TriaxialError::VoidRatioUnreachable`] when the target is outside the void
/// ratios of the two bracket ends; invalid bracket; errors of [`prepare`].
pub fn prepare_to_void_ratio(
    spec: &SampleSpec,
    target: f64,
    tolerance: f64,
    mu_low: f64,
    mu_high: f64,
    max_trials: usize,
) -> Result<(PreparedSample, VoidRatioSearch)> {
    prepare_to_void_ratio_reporting(spec, target, tolerance, mu_low, mu_high, max_trials, |_| {})
}

/// [`prepare_to_void_ratio`], calling `on_trial` with each trial as it ends: a search on
/// thousands of grains runs for tens of minutes per trial, and this is where a caller can
/// show how it goes (the examples print each trial on stderr).
///
/// Errors: those of [`prepare_to_void_ratio`].
pub fn prepare_to_void_ratio_reporting(
    spec: &SampleSpec,
    target: f64,
    tolerance: f64,
    mu_low: f64,
    mu_high: f64,
    max_trials: usize,
    mut on_trial: impl FnMut(&FrictionTrial),
) -> Result<(PreparedSample, VoidRatioSearch)> {
    check("target void ratio", target, target > 0.0, "must be > 0")?;
    check("tolerance", tolerance, tolerance > 0.0, "must be > 0")?;
    check("mu_low", mu_low, mu_low >= 0.0, "must be >= 0")?;
    check("mu_high", mu_high, mu_high > mu_low, "must be > mu_low")?;
    let mut run = |mu: f64| -> Result<PreparedSample> {
        let mut s = spec.clone();
        s.preparation_friction = mu;
        let s = prepare(&s)?;
        on_trial(&FrictionTrial {
            friction: mu,
            void_ratio: s.report.void_ratio,
        });
        Ok(s)
    };
    let mut trials = Vec::new();
    let mut best: Option<PreparedSample> = None;
    let keep =
        |s: PreparedSample, trials: &mut Vec<FrictionTrial>, best: &mut Option<PreparedSample>| {
            trials.push(FrictionTrial {
                friction: s.spec.preparation_friction,
                void_ratio: s.report.void_ratio,
            });
            let better = best.as_ref().is_none_or(|b| {
                (s.report.void_ratio - target).abs() < (b.report.void_ratio - target).abs()
            });
            if better {
                *best = Some(s);
            }
        };
    let close = |b: &Option<PreparedSample>| {
        b.as_ref()
            .is_some_and(|s| (s.report.void_ratio - target).abs() <= tolerance)
    };
    let lo = run(mu_low)?;
    let (mut a, mut fa) = (mu_low, lo.report.void_ratio - target);
    keep(lo, &mut trials, &mut best);
    // A bracket end that already meets the target ends the search (it used to run on).
    if close(&best) {
        return Ok(finish_search(best, trials, target, true));
    }
    let hi = run(mu_high)?;
    let (mut b, mut fb) = (mu_high, hi.report.void_ratio - target);
    keep(hi, &mut trials, &mut best);
    if fa * fb > 0.0 {
        return Err(TriaxialError::VoidRatioUnreachable {
            target,
            e_low: trials[0].void_ratio,
            e_high: trials[1].void_ratio,
            mu_low,
            mu_high,
        });
    }
    if close(&best) {
        return Ok(finish_search(best, trials, target, true));
    }
    let mut side = 0i32;
    while !close(&best) && trials.len() < max_trials.max(2) {
        let mut c = (a * fb - b * fa) / (fb - fa);
        if !(c > a.min(b) && c < a.max(b)) {
            c = 0.5 * (a + b);
        }
        let s = run(c)?;
        let fc = s.report.void_ratio - target;
        keep(s, &mut trials, &mut best);
        if fc * fb > 0.0 {
            b = c;
            fb = fc;
            if side == -1 {
                fa *= 0.5;
            }
            side = -1;
        } else {
            a = c;
            fa = fc;
            if side == 1 {
                fb *= 0.5;
            }
            side = 1;
        }
    }
    let converged = close(&best);
    Ok(finish_search(best, trials, target, converged))
}

fn finish_search(
    best: Option<PreparedSample>,
    trials: Vec<FrictionTrial>,
    target: f64,
    converged: bool,
) -> (PreparedSample, VoidRatioSearch) {
    let sample = best.expect("a trial was kept");
    let search = VoidRatioSearch {
        target,
        reached: sample.report.void_ratio,
        friction: sample.spec.preparation_friction,
        trials,
        converged,
    };
    (sample, search)
}

impl PreparedSample {
    /// The membrane penetration number `p d50 / (E t)` \[-\] of a FlexibleMembrane sample
    /// ([`crate::MembraneSettings::penetration_number`]) with the spec's confining stress
    /// and the grains' mass-median diameter; `None` on the other boundaries. 16 on the
    /// 400-grain `drained_compare` sample in the default latex, 0.19 in the laboratory.
    ///
    /// Errors: [`TriaxialError::Stats`] if the grading of the grains cannot be formed.
    pub fn membrane_penetration_number(&self) -> Result<Option<f64>> {
        if self.spec.boundary != BoundaryKind::FlexibleMembrane {
            return Ok(None);
        }
        let d50 = Psd::from_radii(&self.world.particles().radius)?.diameter_at_percent(50.0)?;
        Ok(Some(
            self.spec
                .membrane
                .penetration_number(self.spec.confining_stress, d50),
        ))
    }
}

/// Settings of [`prepare_one_pass`]: the preparation friction is steered down during one
/// compaction of the cloud until the void ratio reaches the target (the YADE triaxial
/// recipe of lowering the friction under the confining stress, with a controller instead of
/// a fixed schedule).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct OnePassConfig {
    /// Target void ratio \[-\], > 0, measured as the spec's
    /// [`SampleSpec::porosity_measure`] says.
    pub target: f64,
    /// Accepted `|e - target|` of the prepared sample \[-\], > 0. Default 0.01.
    pub tolerance: f64,
    /// Sliding friction of the compaction from the cloud \[-\] (default 0.5): the loosest
    /// void ratio the pass can give is the one this friction gives. Must be > `mu_min`.
    pub mu_start: f64,
    /// Lowest sliding friction the pass may lower to \[-\], >= 0 (default 0.02): the densest
    /// void ratio it can give.
    pub mu_min: f64,
    /// Factor of the first friction reduction, in (0, 1) (default 0.5); later reductions
    /// follow the slope of the void ratio against `ln(mu)` measured on the way, each by a
    /// factor in \[0.25, 0.9\].
    pub first_factor: f64,
    /// Steps between two measurements of the void ratio, >= 1 (default 1000).
    pub check_interval: u64,
    /// A friction level has settled when the void ratio changed by at most this over the
    /// last two measurements \[-\], > 0 (default 0.001), every boundary stress is within
    /// `stress_tolerance` of the target and the unbalanced force ratio is below
    /// `unbalanced_tolerance` (the spec's full tolerances, not the five times looser ones of
    /// the first stage of [`prepare`]: a packing that just meets those still creeps, by
    /// several hundredths of void ratio in a small periodic cell).
    pub settle_change: f64,
    /// A level is left before it has settled when the largest relative stress error is at
    /// most this \[-\] (the sample carries the load) and two void ratios in a row
    /// extrapolated from the last three measurements (Aitken) are above
    /// `target + tolerance` and within `tolerance` of each other (default 0.25).
    pub early_stress_error: f64,
    /// Most friction levels, restarts after an overshoot included, >= 1 (default 24).
    pub max_levels: usize,
    /// How often the pass aims again when the consolidation with the shearing law moved the
    /// void ratio out of the tolerance (default 2; each costs a second stage).
    pub max_corrections: usize,
}

impl Default for OnePassConfig {
    fn default() -> Self {
        Self {
            target: 0.668,
            tolerance: 0.01,
            mu_start: 0.5,
            mu_min: 0.02,
            first_factor: 0.5,
            check_interval: 1000,
            settle_change: 0.001,
            early_stress_error: 0.25,
            max_levels: 24,
            max_corrections: 2,
        }
    }
}

impl OnePassConfig {
    /// The defaults for `target` \[-\] within `tolerance` \[-\], friction in
    /// `[mu_min, mu_start]`.
    pub fn new(target: f64, tolerance: f64, mu_min: f64, mu_start: f64) -> Self {
        Self {
            target,
            tolerance,
            mu_start,
            mu_min,
            ..Default::default()
        }
    }

    /// Checks every field. Errors: [`TriaxialError::InvalidParameter`] naming it.
    pub fn validate(&self) -> Result<()> {
        check(
            "target void ratio",
            self.target,
            self.target > 0.0,
            "must be > 0",
        )?;
        check(
            "tolerance",
            self.tolerance,
            self.tolerance > 0.0,
            "must be > 0",
        )?;
        check("mu_min", self.mu_min, self.mu_min >= 0.0, "must be >= 0")?;
        check(
            "mu_start",
            self.mu_start,
            self.mu_start > self.mu_min,
            "must be > mu_min",
        )?;
        check(
            "first_factor",
            self.first_factor,
            self.first_factor > 0.0 && self.first_factor < 1.0,
            "must be in (0, 1)",
        )?;
        check(
            "settle_change",
            self.settle_change,
            self.settle_change > 0.0,
            "must be > 0",
        )?;
        check(
            "early_stress_error",
            self.early_stress_error,
            self.early_stress_error > 0.0,
            "must be > 0",
        )?;
        if self.check_interval == 0 || self.max_levels == 0 {
            return Err(TriaxialError::InvalidParameter {
                name: "check_interval / max_levels",
                value: 0.0,
                reason: "must be >= 1",
            });
        }
        Ok(())
    }
}

/// The void ratio of a sample under preparation, as `spec.porosity_measure` says (the
/// membrane's rigid first stage: the measurement sphere, or the cylinder's volume).
fn current_void_ratio(
    spec: &SampleSpec,
    world: &World<Law>,
    boundary: &SampleBoundary,
) -> Result<f64> {
    let by_volume =
        |b: &SampleBoundary| boundary_porosity(world.particles(), b.as_dyn().state().volume);
    let sphere = matches!(
        (spec.porosity_measure, boundary),
        (PorosityMeasure::MeasurementSphere, _)
            | (PorosityMeasure::Paper, SampleBoundary::FlexibleMembrane(_))
    );
    let n = if sphere {
        porosity_in_measurement_sphere(world, boundary)?.porosity
    } else {
        by_volume(boundary)
    };
    Ok(n / (1.0 - n))
}

/// How one friction level of the one pass ended.
enum LevelEnd {
    /// Settled at this void ratio.
    Settled(f64),
    /// Left early: this void ratio was extrapolated for the level, above the band.
    Early(f64),
    /// The void ratio fell below the band.
    Overshoot(f64),
}

/// Runs the current level (friction already set in `world`) until it ends.
#[allow(clippy::too_many_arguments)]
fn run_level(
    spec: &SampleSpec,
    cfg: &OnePassConfig,
    aim: f64,
    first: bool,
    accept: bool,
    world: &mut World<Law>,
    boundary: &mut SampleBoundary,
    steps: &mut u64,
    levels: usize,
) -> Result<LevelEnd> {
    let p0 = spec.confining_stress;
    let mut es: Vec<f64> = Vec::new();
    let mut last_inf: Option<f64> = None;
    loop {
        if *steps >= spec.max_steps {
            return Err(TriaxialError::PreparationBudget {
                steps: *steps,
                levels,
                void_ratio: es.last().copied().unwrap_or(f64::NAN),
                target: cfg.target,
            });
        }
        for _ in 0..cfg.check_interval {
            boundary.as_dyn_mut().step(world)?;
        }
        *steps += cfg.check_interval;
        let e = current_void_ratio(spec, world, boundary)?;
        if !first && !accept && e < aim - cfg.tolerance {
            return Ok(LevelEnd::Overshoot(e));
        }
        let b = boundary.as_dyn();
        let s = b.state();
        let err = [
            s.lateral_stress[0],
            s.lateral_stress[1],
            s.axial_stress_top,
            s.axial_stress_bottom,
        ]
        .iter()
        .map(|v| ((v - p0) / p0).abs())
        .fold(0.0, f64::max);
        let ub = boundary_conditions::unbalanced_force_ratio(world, b);
        // Over the last two checks: a slow creep must have faded too.
        let change = (es.len() >= 2).then(|| (es[es.len() - 2] - e).abs());
        es.push(e);
        if err <= spec.stress_tolerance
            && ub <= spec.unbalanced_tolerance
            && change.is_some_and(|c| c <= cfg.settle_change)
        {
            return Ok(LevelEnd::Settled(e));
        }
        let e_inf = aitken(&es);
        if !accept && err <= cfg.early_stress_error {
            // Two extrapolations in a row above the band and within the tolerance of each
            // other: one alone is often far off while the packing still rearranges.
            if let (Some(a), Some(b)) = (e_inf, last_inf) {
                let band = aim + cfg.tolerance;
                if a > band && b > band && (a - b).abs() <= cfg.tolerance {
                    return Ok(LevelEnd::Early(a));
                }
            }
        }
        last_inf = e_inf;
    }
}

/// Aitken's extrapolation of the last three void ratios, when they fall at a slowing rate.
fn aitken(es: &[f64]) -> Option<f64> {
    let [.., a, b, c] = es else { return None };
    let (d1, d2) = (b - a, c - b);
    (d1 < 0.0 && d2 < 0.0 && d2 / d1 < 0.9).then(|| {
        let r = d2 / d1;
        c + d2 * r / (1.0 - r)
    })
}

/// After an overshoot (or a consolidation denser than the new aim): the friction of the
/// next run of the level, half-way (geometric mean) back to the level before; after two
/// restarts from the same start, that start is dropped when an older one (not the cloud's)
/// is left, and the level that began there is run again half-way between its friction and
/// the one before it: the state a level was left early at can carry more creep than its
/// extrapolation said.
fn restart(
    starts: &mut Vec<(World<Law>, SampleBoundary, f64)>,
    restarts: &mut usize,
    mu: &mut f64,
) {
    *restarts += 1;
    if *restarts >= 3 && starts.len() > 2 {
        if let Some((_, _, popped)) = starts.pop() {
            *mu = popped;
        }
        *restarts = 0;
    }
    if let Some((_, _, prev)) = starts.last() {
        *mu = (prev * *mu).sqrt();
    }
}

/// The next, lower friction: along the slope of `e` against `ln(mu)` of the last two
/// levels when it is positive, else `first_factor`; by a factor in \[0.25, 0.9\]; not
/// below `mu_min`.
fn next_friction(cfg: &OnePassConfig, hist: &[(f64, f64)], mu: f64, aim: f64) -> f64 {
    let l = mu.ln();
    let mut step = cfg.first_factor.ln();
    if let [.., (l0, e0), (l1, e1)] = hist {
        let slope = (e1 - e0) / (l1 - l0);
        if slope.is_finite() && slope > 0.0 {
            step = (aim + 0.25 * cfg.tolerance - e1) / slope;
        }
    }
    let step = step.clamp(0.25f64.ln(), 0.9f64.ln());
    (l + step).exp().max(cfg.mu_min)
}

/// One-pass preparation of `spec` to `cfg.target`: one compaction of the cloud, its
/// sliding friction steered down from `cfg.mu_start` (rolling friction kept at
/// `spec.preparation_rolling_friction`) under the confining stress until the void ratio
/// (`spec.porosity_measure`) is within `cfg.tolerance` of the target; then, as in
/// [`prepare`], the shearing law and a consolidation to the full tolerances. When that
/// consolidation moves the void ratio out of the tolerance the pass aims again, by the
/// amount it moved, from the state it had reached (at most `cfg.max_corrections` times).
///
/// Each friction level runs until its void ratio settles, or is left early when the sample
/// carries the load and its extrapolated void ratio stays above the band. A level that
/// goes below the band is run again from its start (the world and boundary are cloned at
/// every level) with the friction half-way (geometric mean) to the level before: lowering
/// the friction only densifies a packing, so the pass never has to loosen one. After two
/// restarts from the same start the pass goes one level further back (the state a level
/// was left early at can carry more creep than its extrapolation said); back at the end of
/// the first level, the third run is accepted wherever it settles (a small packing can
/// creep through the band at any friction near the last one), and `converged` says
/// whether it is within the tolerance.
///
/// The returned [`VoidRatioSearch`] lists every level in order (its friction and the void
/// ratio it reached or was extrapolated to); `friction` is the last level's, also written
/// into the sample's `spec.preparation_friction`. A target looser than `mu_start` gives or
/// denser than `mu_min` gives returns the closest sample with `converged = false`.
/// Deterministic: the same spec and settings give the same bits, with any thread count.
///
/// The membrane's rigid cylinder keeps platen friction `mu_start` while the grains' is
/// lowered (the first stage of [`prepare`] uses the preparation friction for both), and its
/// last level is consolidated to the full tolerances before the membrane is installed, as
/// in [`prepare`]. The report's `compaction_steps` counts every step of the first stage,
/// levels run again after an overshoot included.
///
/// Errors: [`OnePassConfig::validate`], [`SampleSpec::validate`], cloud generation;
/// [`TriaxialError::PreparationBudget`] when the first stage used `spec.max_steps` steps or
/// `cfg.max_levels` levels (raise them, or widen the tolerance); the errors of the second
/// stage of [`prepare`].
pub fn prepare_one_pass(
    spec: &SampleSpec,
    cfg: &OnePassConfig,
) -> Result<(PreparedSample, VoidRatioSearch)> {
    prepare_one_pass_reporting(spec, cfg, |_| {})
}

/// [`prepare_one_pass`], calling `on_level` with each friction level as it ends.
///
/// Errors: those of [`prepare_one_pass`].
pub fn prepare_one_pass_reporting(
    spec: &SampleSpec,
    cfg: &OnePassConfig,
    mut on_level: impl FnMut(&FrictionTrial),
) -> Result<(PreparedSample, VoidRatioSearch)> {
    cfg.validate()?;
    let mut spec = spec.clone();
    spec.preparation_friction = cfg.mu_start;
    spec.validate()?;
    let cloud = generate_cloud(&spec)?;
    let membrane = spec.boundary == BoundaryKind::FlexibleMembrane;
    let (mut world, mut boundary) = if membrane {
        let (w, b) = membrane_first_stage(&spec, &cloud, cfg.mu_start)?;
        (w, SampleBoundary::FlexibleMembrane(b))
    } else {
        walls_first_stage(&spec, &cloud, cfg.mu_start)?
    };
    boundary
        .as_dyn_mut()
        .set_isotropic_target(spec.confining_stress)?;
    let second = |spec: &SampleSpec, world: &World<Law>, b: &SampleBoundary, steps: u64| match b {
        SampleBoundary::FlexibleMembrane(r) => {
            // The membrane is installed stress-free at the rigid cylinder's geometry, so
            // that geometry is consolidated to the full tolerances first, as in prepare().
            let (mut w, mut r) = (world.clone(), r.clone());
            let c = compact_isotropic(&mut r, &mut w, &full_compaction(spec))?;
            membrane_second_stage(spec, &cloud, &w, &r, steps + c.steps)
        }
        other => walls_second_stage(spec, &cloud, world, other.clone(), steps),
    };
    let target = cfg.target;
    let mut aim = target;
    let mut mu = cfg.mu_start;
    let mut steps = 0u64;
    let mut trials: Vec<FrictionTrial> = Vec::new();
    // (ln mu, void ratio) of the levels passed on the way down, for the slope.
    let mut hist: Vec<(f64, f64)> = Vec::new();
    // The states at the start of the levels on the way down (the last: the current level's),
    // each with the friction of the level before it; the first is the cloud.
    let mut starts = vec![(world.clone(), boundary.clone(), mu)];
    let mut corrections = 0usize;
    let mut best: Option<PreparedSample> = None;
    let set_mu = |world: &mut World<Law>, mu: f64| -> Result<()> {
        Ok(world.set_law(Law { mu, ..*world.law() })?)
    };
    let mut first = true;
    let mut restarts = 0usize;
    loop {
        if trials.len() >= cfg.max_levels {
            return Err(TriaxialError::PreparationBudget {
                steps,
                levels: trials.len(),
                void_ratio: trials.last().map_or(f64::NAN, |t| t.void_ratio),
                target,
            });
        }
        // Two restarts from the first level's end and the third run is accepted as it
        // settles (a packing that creeps through the band at any friction near the last).
        let accept = restarts >= 2 && starts.len() <= 2;
        let end = run_level(
            &spec,
            cfg,
            aim,
            first,
            accept,
            &mut world,
            &mut boundary,
            &mut steps,
            trials.len(),
        )?;
        let e = match end {
            LevelEnd::Settled(e) | LevelEnd::Early(e) | LevelEnd::Overshoot(e) => e,
        };
        let t = FrictionTrial {
            friction: mu,
            void_ratio: e,
        };
        on_level(&t);
        trials.push(t);
        let was_first = first;
        first = false;
        let descend = |world: &mut World<Law>,
                       boundary: &SampleBoundary,
                       mu: &mut f64,
                       starts: &mut Vec<(World<Law>, SampleBoundary, f64)>,
                       hist: &mut Vec<(f64, f64)>,
                       e: f64,
                       aim: f64,
                       restarts: &mut usize|
         -> Result<()> {
            hist.push((mu.ln(), e));
            starts.push((world.clone(), boundary.clone(), *mu));
            *restarts = 0;
            *mu = next_friction(cfg, hist, *mu, aim);
            set_mu(world, *mu)
        };
        match end {
            LevelEnd::Overshoot(_) => {
                restart(&mut starts, &mut restarts, &mut mu);
                let top = starts.last().expect("the cloud's start is never removed");
                (world, boundary) = (top.0.clone(), top.1.clone());
                set_mu(&mut world, mu)?;
            }
            LevelEnd::Early(e) => descend(
                &mut world,
                &boundary,
                &mut mu,
                &mut starts,
                &mut hist,
                e,
                aim,
                &mut restarts,
            )?,
            LevelEnd::Settled(e) => {
                let within = (e - aim).abs() <= cfg.tolerance || accept;
                let floor = mu <= cfg.mu_min;
                let too_loose_target = was_first && e < aim - cfg.tolerance;
                if within || floor || too_loose_target {
                    spec.preparation_friction = mu;
                    let sample = second(&spec, &world, &boundary, steps)?;
                    let e2 = sample.report.void_ratio;
                    let better = best
                        .as_ref()
                        .is_none_or(|b| (e2 - target).abs() < (b.report.void_ratio - target).abs());
                    if better {
                        best = Some(sample);
                    }
                    let done = (e2 - target).abs() <= cfg.tolerance;
                    if done || !within || corrections >= cfg.max_corrections {
                        return Ok(finish_search(best, trials, target, done));
                    }
                    corrections += 1;
                    aim -= e2 - e;
                    if e > aim + cfg.tolerance {
                        descend(
                            &mut world,
                            &boundary,
                            &mut mu,
                            &mut starts,
                            &mut hist,
                            e,
                            aim,
                            &mut restarts,
                        )?;
                    } else if was_first {
                        // Looser than the start friction gives: out of reach.
                        return Ok(finish_search(best, trials, target, false));
                    } else {
                        // Denser than the new aim: the level again from its start, with the
                        // friction half-way to the level before.
                        restart(&mut starts, &mut restarts, &mut mu);
                        let top = starts.last().expect("the cloud's start is never removed");
                        (world, boundary) = (top.0.clone(), top.1.clone());
                        set_mu(&mut world, mu)?;
                    }
                } else {
                    descend(
                        &mut world,
                        &boundary,
                        &mut mu,
                        &mut starts,
                        &mut hist,
                        e,
                        aim,
                        &mut restarts,
                    )?;
                }
            }
        }
    }
}
