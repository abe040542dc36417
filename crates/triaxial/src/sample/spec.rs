//! What a sample is: the specimen shape, the grading, the boundary and the preparation
//! settings ([`SampleSpec`]).

use super::{preparation_speed_cap, Law};
use crate::error::{check, Result, TriaxialError};
use crate::membrane::MembraneSettings;
use boundary_conditions::{BoundaryKind, ServoConfig};
use dem_core::{ContactLaw, WorldConfig};
use granular_stats::{Psd, PsdTable};
use serde::{Deserialize, Serialize};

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

    pub(crate) fn validate(&self) -> Result<()> {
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
/// [`prepare_to_void_ratio`](crate::prepare_to_void_ratio) aims at). Both are always in the [`PreparationReport`](crate::PreparationReport).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum PorosityMeasure {
    /// The paper's choice (Section 3.1): rigid box and periodic cell from the boundary
    /// volume, membrane from the 95 % measurement sphere.
    #[default]
    Paper,
    /// Always from the boundary volume (membrane: the Eq. 8 volume enclosed by the mesh).
    BoundaryVolume,
    /// Always from the 95 % measurement sphere at the specimen's centre (design §8; see
    /// [`specimen_measurement_sphere`](crate::specimen_measurement_sphere)). On a small rigid-box sample this leaves out most of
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
    /// Cell pressure \[Pa\] (paper: 400 kPa): the isotropic stress the sample is
    /// consolidated to, and the one every test of it runs at unless it asks for another
    /// (`other_cell_pressure` in [`crate::MonotonicConfig`] and [`crate::CyclicConfig`]).
    /// Written as `confining_stress` in sample files, its name before it took the one the
    /// tests use, so that saved samples and the sample cache's keys stay as they were.
    #[serde(rename = "confining_stress")]
    pub cell_pressure: f64,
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
    /// grains in `shape`, consolidated to `cell_pressure` \[Pa\] in `boundary`.
    pub fn new(boundary: BoundaryKind, shape: SpecimenShape, n: usize, cell_pressure: f64) -> Self {
        Self {
            boundary,
            shape,
            psd: PsdChoice::Toyoura,
            sizing: Sizing::Count { n },
            grain_density: granular_stats::TOYOURA_GRAIN_DENSITY,
            seed: 1,
            cloud_solid_fraction: 0.3,
            expected_solid_fraction: 0.6,
            cell_pressure,
            preparation_friction: 0.1,
            preparation_rolling_friction: 0.0,
            shear_law: Law::default(),
            platen_friction: 0.0,
            world: WorldConfig {
                assumed_contacts: 6,
                ..Default::default()
            },
            servo: ServoConfig {
                max_lateral_speed: preparation_speed_cap(cell_pressure),
                max_platen_speed: preparation_speed_cap(cell_pressure),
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
            "cell_pressure",
            self.cell_pressure,
            self.cell_pressure > 0.0,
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
        // The law's own checks name the parameter (dem_core::Error::InvalidParameter).
        self.shear_law.validate()?;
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
