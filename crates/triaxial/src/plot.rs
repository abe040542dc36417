//! SVG line charts of records (feature `plots`, plotters' SVG backend).
//!
//! [`record_plots`] writes the standard figures of a set of runs (one series per run):
//! `q`–`eps_a`, `eps_v`–`eps_a`, `u`–`eps_a`, the effective stress path `q`–`p'`, and the
//! top and bottom platen deviators `q_top`, `q_bottom`–`eps_a` (paper Fig. 9). Axes in kPa
//! and percent, compression positive. Each series is one `<polyline>` in the file with one
//! point per record (tested).
//!
//! [`PaperFigure`] draws the paper's result figures (Fig. 4, 5, 7–11) from the records of
//! their runs, with the paper's axes; `examples/paper_figures.rs` writes them for a set of
//! runs (docs/paper-reproduction.md).

use crate::error::{io_err, Result, TriaxialError};
use crate::record::Record;
use plotters::prelude::*;
use std::path::{Path, PathBuf};

/// One curve: a label and its points (x, y) in the chart's units.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// Legend text.
    pub label: String,
    /// Points in order.
    pub points: Vec<(f64, f64)>,
}

fn plot_err(path: &Path, e: impl std::fmt::Display) -> TriaxialError {
    TriaxialError::Io {
        path: path.display().to_string(),
        kind: std::io::ErrorKind::Other,
        source: dem_core::SharedError::msg(format!("plotting: {e}")),
    }
}

/// Axis range of the finite values, padded by 5 % (a flat range gets +-1).
fn range(v: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    let (lo, hi) = v
        .filter(|x| x.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
            (a.min(x), b.max(x))
        });
    if lo > hi {
        return None;
    }
    let pad = if hi > lo { 0.05 * (hi - lo) } else { 1.0 };
    Some((lo - pad, hi + pad))
}

/// The white 800 x 560 SVG canvas of a chart at `path`, its folder created.
fn svg_root(path: &Path) -> Result<DrawingArea<SVGBackend<'_>, plotters::coord::Shift>> {
    if let Some(dir) = path.parent() {
        if !dir.as_os_str().is_empty() {
            std::fs::create_dir_all(dir).map_err(|e| io_err(dir, e))?;
        }
    }
    let root = SVGBackend::new(path, (800, 560)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| plot_err(path, e))?;
    Ok(root)
}

/// Writes an SVG line chart of `series` to `path` (creating parent folders). Non-finite
/// points are dropped from their series.
///
/// Errors: [`TriaxialError::Parse`] when no series has a finite point;
/// [`TriaxialError::Io`] when the file cannot be written.
pub fn line_chart(
    path: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series],
) -> Result<()> {
    let finite = |s: &Series| -> Vec<(f64, f64)> {
        s.points
            .iter()
            .copied()
            .filter(|(x, y)| x.is_finite() && y.is_finite())
            .collect()
    };
    let pts: Vec<Vec<(f64, f64)>> = series.iter().map(finite).collect();
    let all = || pts.iter().flatten();
    let (Some(xr), Some(yr)) = (range(all().map(|p| p.0)), range(all().map(|p| p.1))) else {
        return Err(TriaxialError::Parse {
            line: 0,
            reason: format!("chart {title}: no finite point to plot"),
        });
    };
    let root = svg_root(path)?;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 22))
        .margin(12)
        .x_label_area_size(44)
        .y_label_area_size(64)
        .build_cartesian_2d(xr.0..xr.1, yr.0..yr.1)
        .map_err(|e| plot_err(path, e))?;
    chart
        .configure_mesh()
        .x_desc(x_label)
        .y_desc(y_label)
        .draw()
        .map_err(|e| plot_err(path, e))?;
    for (k, (s, p)) in series.iter().zip(pts).enumerate() {
        let color = Palette99::pick(k).to_rgba();
        chart
            .draw_series(LineSeries::new(p, color.stroke_width(2)))
            .map_err(|e| plot_err(path, e))?
            .label(s.label.clone())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color));
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()
        .map_err(|e| plot_err(path, e))?;
    root.present().map_err(|e| plot_err(path, e))?;
    Ok(())
}

/// Writes an SVG scatter chart of `series` to `path` (creating parent folders), x on a
/// logarithmic axis (a cost such as wall time), one colour of dots per series, and each
/// point of `marked` (label, x, y) circled in black with its label: the Pareto chart of the
/// speed–accuracy study. Non-finite points and points with x <= 0 are dropped.
///
/// Errors: [`TriaxialError::Parse`] when no point is left; [`TriaxialError::Io`] when the
/// file cannot be written.
pub fn scatter_chart(
    path: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series],
    marked: &[(String, f64, f64)],
) -> Result<()> {
    let ok = |x: f64, y: f64| x.is_finite() && x > 0.0 && y.is_finite();
    let pts: Vec<Vec<(f64, f64)>> = series
        .iter()
        .map(|s| {
            s.points
                .iter()
                .copied()
                .filter(|&(x, y)| ok(x, y))
                .collect()
        })
        .collect();
    let marks: Vec<&(String, f64, f64)> = marked.iter().filter(|m| ok(m.1, m.2)).collect();
    let xs = || {
        pts.iter()
            .flatten()
            .map(|p| p.0)
            .chain(marks.iter().map(|m| m.1))
    };
    let ys = || {
        pts.iter()
            .flatten()
            .map(|p| p.1)
            .chain(marks.iter().map(|m| m.2))
    };
    let (Some(_), Some(yr)) = (range(xs()), range(ys())) else {
        return Err(TriaxialError::Parse {
            line: 0,
            reason: format!("chart {title}: no finite point to plot"),
        });
    };
    // A log axis: pad by a factor instead of a fraction.
    let lo = xs().fold(f64::INFINITY, f64::min) / 1.3;
    // Room on the right for the labels of the marked points.
    let hi = xs().fold(0.0, f64::max) * 2.5;
    let root = svg_root(path)?;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 22))
        .margin(12)
        .x_label_area_size(44)
        .y_label_area_size(64)
        .build_cartesian_2d((lo..hi).log_scale(), yr.0..yr.1)
        .map_err(|e| plot_err(path, e))?;
    chart
        .configure_mesh()
        .x_labels(6)
        .x_label_formatter(&|x| format!("{x:.0}"))
        .x_desc(x_label)
        .y_desc(y_label)
        .draw()
        .map_err(|e| plot_err(path, e))?;
    for (k, (s, p)) in series.iter().zip(pts).enumerate() {
        let color = Palette99::pick(k).to_rgba();
        chart
            .draw_series(p.into_iter().map(|q| Circle::new(q, 4, color.filled())))
            .map_err(|e| plot_err(path, e))?
            .label(s.label.clone())
            .legend(move |(x, y)| Circle::new((x + 10, y), 4, color.filled()));
    }
    chart
        .draw_series(marks.iter().map(|m| {
            EmptyElement::at((m.1, m.2))
                + Circle::new((0, 0), 8, BLACK.stroke_width(2))
                + Text::new(m.0.clone(), (10, -14), ("sans-serif", 14))
        }))
        .map_err(|e| plot_err(path, e))?;
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()
        .map_err(|e| plot_err(path, e))?;
    root.present().map_err(|e| plot_err(path, e))?;
    Ok(())
}

/// A record's value on one axis of a chart, in the chart's units.
type Get = fn(&Record) -> f64;

/// One chart: its file stem, title, axis labels, the x value and, per run, the curves
/// (label suffix, y value) drawn for it.
struct Panel {
    file: &'static str,
    title: &'static str,
    x_label: &'static str,
    y_label: &'static str,
    x: Get,
    ys: &'static [(&'static str, Get)],
}

const EPS_A_PCT: Get = |r| 100.0 * r.eps_a;

/// Draws each panel of `panels` over every run of `runs` into `dir/{prefix}{file}.svg`.
fn draw_panels(
    dir: &Path,
    prefix: &str,
    panels: &[Panel],
    runs: &[(&str, &[Record])],
) -> Result<Vec<PathBuf>> {
    let mut paths = Vec::new();
    for panel in panels {
        let mut series = Vec::new();
        for (label, recs) in runs {
            for (suffix, fy) in panel.ys {
                series.push(Series {
                    label: format!("{label}{suffix}"),
                    points: recs.iter().map(|r| ((panel.x)(r), fy(r))).collect(),
                });
            }
        }
        let path = dir.join(format!("{prefix}{}.svg", panel.file));
        line_chart(&path, panel.title, panel.x_label, panel.y_label, &series)?;
        paths.push(path);
    }
    Ok(paths)
}

/// Writes the standard figures (module docs) of `runs` (label, records) into `dir` as
/// `{prefix}_q_eps_a.svg`, `{prefix}_eps_v_eps_a.svg`, `{prefix}_u_eps_a.svg`,
/// `{prefix}_q_p.svg`, `{prefix}_q_top_bottom.svg`, and returns their paths.
///
/// Errors: as [`line_chart`].
pub fn record_plots(dir: &Path, prefix: &str, runs: &[(&str, &[Record])]) -> Result<Vec<PathBuf>> {
    const PANELS: &[Panel] = &[
        Panel {
            file: "_q_eps_a",
            title: "deviator",
            x_label: "eps_a [%]",
            y_label: "q [kPa]",
            x: EPS_A_PCT,
            ys: &[("", |r| r.q / 1e3)],
        },
        Panel {
            file: "_eps_v_eps_a",
            title: "volumetric strain (contraction > 0)",
            x_label: "eps_a [%]",
            y_label: "eps_v [%]",
            x: EPS_A_PCT,
            ys: &[("", |r| 100.0 * r.eps_v)],
        },
        Panel {
            file: "_u_eps_a",
            title: "excess pore pressure",
            x_label: "eps_a [%]",
            y_label: "u [kPa]",
            x: EPS_A_PCT,
            ys: &[("", |r| r.u / 1e3)],
        },
        Panel {
            file: "_q_p",
            title: "effective stress path",
            x_label: "p' [kPa]",
            y_label: "q [kPa]",
            x: |r| r.p_eff / 1e3,
            ys: &[("", |r| r.q / 1e3)],
        },
        Panel {
            file: "_q_top_bottom",
            title: "deviator on the top and bottom platens",
            x_label: "eps_a [%]",
            y_label: "q [kPa]",
            x: EPS_A_PCT,
            ys: &[
                (" top", |r| r.q_top / 1e3),
                (" bottom", |r| r.q_bottom / 1e3),
            ],
        },
    ];
    draw_panels(dir, prefix, PANELS, runs)
}

/// One of the paper's figures that the records of its runs can draw, by the paper's
/// number. Each is a set of SVG charts, one curve per run (or several per run, named by a
/// suffix), axes in kPa and percent, compression positive, `eps_v > 0` contracting
/// (the paper plots dilation upwards: read the sign).
///
/// Fig. 6 (the velocity field of the shear band) is drawn from particle states, not
/// records, and is not one of these.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum PaperFigure {
    /// Fig. 4, drained: fabric anisotropy `A` and coordination number `Z` against `eps_a`.
    Fig4,
    /// Fig. 5, drained: `q` and the volumetric strain against `eps_a`, and the three
    /// volume measures of each run side by side (the boundary's volume, for the membrane
    /// the Eq. 8 volume; the trace of the strain fit, Eq. 9–11; the hull of the grain
    /// centres), which separate the skeleton's volume change from the membrane's creep
    /// into the surface voids.
    Fig5,
    /// Fig. 7, undrained monotonic: `q` against `eps_a` and the effective stress path `q`
    /// against `p'`.
    Fig7,
    /// Fig. 8, undrained monotonic: the excess pore pressure `u` and `p'` against `eps_a`,
    /// the strain-matrix components `xx`, `yy`, `zz` of the particle strain fit with its
    /// trace, and the three volume measures of each run (as in Fig. 5: how much of the
    /// volume change that drives `u` is the membrane's creep).
    Fig8,
    /// Fig. 9, undrained monotonic: the deviators `q_top` and `q_bottom` of the two
    /// platens against `eps_a`.
    Fig9,
    /// Fig. 10, undrained cyclic: the loops `q` against `eps_a`, the stress path `q`
    /// against `p'`, and the pore pressure ratio `r_u` against the cycle count.
    Fig10,
    /// Fig. 11, undrained cyclic at several fluid moduli: the same three charts as Fig. 10.
    Fig11,
}

impl PaperFigure {
    /// Every figure, in the paper's order.
    pub const ALL: [PaperFigure; 7] = [
        PaperFigure::Fig4,
        PaperFigure::Fig5,
        PaperFigure::Fig7,
        PaperFigure::Fig8,
        PaperFigure::Fig9,
        PaperFigure::Fig10,
        PaperFigure::Fig11,
    ];

    /// The figure's number in the paper.
    pub fn number(self) -> u32 {
        match self {
            PaperFigure::Fig4 => 4,
            PaperFigure::Fig5 => 5,
            PaperFigure::Fig7 => 7,
            PaperFigure::Fig8 => 8,
            PaperFigure::Fig9 => 9,
            PaperFigure::Fig10 => 10,
            PaperFigure::Fig11 => 11,
        }
    }

    /// The figure of the paper's number `n`.
    ///
    /// Errors: [`TriaxialError::Unsupported`] for 6 (drawn from particle states, not
    /// records) and [`TriaxialError::InvalidParameter`] for a number that is not one of
    /// the paper's result figures (1–3 are the set-up).
    pub fn from_number(n: u32) -> Result<Self> {
        if n == 6 {
            return Err(TriaxialError::Unsupported {
                what: "Fig. 6 (the velocity field of the shear band) from records",
                alternative: "the VTK snapshots of the drained membrane test (grain velocities)",
            });
        }
        Self::ALL
            .into_iter()
            .find(|f| f.number() == n)
            .ok_or(TriaxialError::InvalidParameter {
                name: "paper figure",
                value: n as f64,
                reason: "one of 4, 5, 7, 8, 9, 10, 11",
            })
    }

    /// What the figure's runs are, as the paper sets them up.
    pub fn runs(self) -> &'static str {
        match self {
            PaperFigure::Fig4 | PaperFigure::Fig5 => {
                "drained at 400 kPa in the rigid box, the periodic cell and the membrane"
            }
            PaperFigure::Fig7 | PaperFigure::Fig8 | PaperFigure::Fig9 => {
                "undrained monotonic at 400 kPa, e0 0.79, on the membrane, K_f = 8e8 and 2e9 Pa"
            }
            PaperFigure::Fig10 => {
                "undrained cyclic at 400 kPa, e0 0.79, on the membrane, K_f = 8e8 Pa"
            }
            PaperFigure::Fig11 => {
                "undrained cyclic at 400 kPa, e0 0.79, on the membrane, several K_f"
            }
        }
    }

    fn panels(self) -> &'static [Panel] {
        const CYCLIC: &[Panel] = &[
            Panel {
                file: "_deviator",
                title: "cyclic deviator against axial strain",
                x_label: "eps_a [%]",
                y_label: "q [kPa]",
                x: EPS_A_PCT,
                ys: &[("", |r| r.q / 1e3)],
            },
            Panel {
                file: "_stress_path",
                title: "effective stress path",
                x_label: "p' [kPa]",
                y_label: "q [kPa]",
                x: |r| r.p_eff / 1e3,
                ys: &[("", |r| r.q / 1e3)],
            },
            Panel {
                file: "_pore_pressure_ratio",
                title: "pore pressure ratio",
                x_label: "cycles [-]",
                y_label: "r_u [-]",
                x: |r| r.cycle,
                ys: &[("", |r| r.r_u)],
            },
        ];
        match self {
            PaperFigure::Fig4 => &[
                Panel {
                    file: "_fabric_anisotropy",
                    title: "Fig. 4: fabric anisotropy",
                    x_label: "eps_a [%]",
                    y_label: "A [-]",
                    x: EPS_A_PCT,
                    ys: &[("", |r| r.fabric_a)],
                },
                Panel {
                    file: "_coordination_number",
                    title: "Fig. 4: coordination number",
                    x_label: "eps_a [%]",
                    y_label: "Z [-]",
                    x: EPS_A_PCT,
                    ys: &[("", |r| r.z)],
                },
            ],
            PaperFigure::Fig5 => &[
                Panel {
                    file: "_deviator",
                    title: "Fig. 5: deviator",
                    x_label: "eps_a [%]",
                    y_label: "q [kPa]",
                    x: EPS_A_PCT,
                    ys: &[("", |r| r.q / 1e3)],
                },
                Panel {
                    file: "_volumetric_strain",
                    title: "Fig. 5: volumetric strain (contraction > 0)",
                    x_label: "eps_a [%]",
                    y_label: "eps_v [%]",
                    x: EPS_A_PCT,
                    ys: &[("", |r| 100.0 * r.eps_v)],
                },
                Panel {
                    file: "_volume_measures",
                    title: "Fig. 5: boundary volume, strain fit and hull (contraction > 0)",
                    x_label: "eps_a [%]",
                    y_label: "eps_v [%]",
                    x: EPS_A_PCT,
                    ys: &[
                        (" boundary", |r| 100.0 * r.eps_v),
                        (" strain fit", |r| 100.0 * r.eps_v_fit),
                        (" hull", |r| 100.0 * r.eps_v_hull),
                    ],
                },
            ],
            PaperFigure::Fig7 => &[
                Panel {
                    file: "_deviator",
                    title: "Fig. 7: undrained deviator",
                    x_label: "eps_a [%]",
                    y_label: "q [kPa]",
                    x: EPS_A_PCT,
                    ys: &[("", |r| r.q / 1e3)],
                },
                Panel {
                    file: "_stress_path",
                    title: "Fig. 7: effective stress path",
                    x_label: "p' [kPa]",
                    y_label: "q [kPa]",
                    x: |r| r.p_eff / 1e3,
                    ys: &[("", |r| r.q / 1e3)],
                },
            ],
            PaperFigure::Fig8 => &[
                Panel {
                    file: "_pore_pressure",
                    title: "Fig. 8: excess pore pressure",
                    x_label: "eps_a [%]",
                    y_label: "u [kPa]",
                    x: EPS_A_PCT,
                    ys: &[("", |r| r.u / 1e3)],
                },
                Panel {
                    file: "_mean_effective_stress",
                    title: "Fig. 8: mean effective stress",
                    x_label: "eps_a [%]",
                    y_label: "p' [kPa]",
                    x: EPS_A_PCT,
                    ys: &[("", |r| r.p_eff / 1e3)],
                },
                Panel {
                    file: "_strain_matrix",
                    title: "Fig. 8: strain matrix of the particle fit (compression > 0)",
                    x_label: "eps_a [%]",
                    y_label: "strain [%]",
                    x: EPS_A_PCT,
                    ys: &[
                        (" xx", |r| 100.0 * r.strain_xx),
                        (" yy", |r| 100.0 * r.strain_yy),
                        (" zz", |r| 100.0 * r.strain_zz),
                        (" trace", |r| 100.0 * r.eps_v_fit),
                    ],
                },
                Panel {
                    file: "_volume_measures",
                    title: "Fig. 8: boundary volume, strain fit and hull (contraction > 0)",
                    x_label: "eps_a [%]",
                    y_label: "eps_v [%]",
                    x: EPS_A_PCT,
                    ys: &[
                        (" boundary", |r| 100.0 * r.eps_v),
                        (" strain fit", |r| 100.0 * r.eps_v_fit),
                        (" hull", |r| 100.0 * r.eps_v_hull),
                    ],
                },
            ],
            PaperFigure::Fig9 => &[Panel {
                file: "_platen_deviators",
                title: "Fig. 9: deviator on the top and bottom platens",
                x_label: "eps_a [%]",
                y_label: "q [kPa]",
                x: EPS_A_PCT,
                ys: &[
                    (" top", |r| r.q_top / 1e3),
                    (" bottom", |r| r.q_bottom / 1e3),
                ],
            }],
            PaperFigure::Fig10 | PaperFigure::Fig11 => CYCLIC,
        }
    }

    /// Writes the figure's charts of `runs` (label, records) into `dir` as
    /// `fig{N}_{chart}.svg` (e.g. `fig4_fabric_anisotropy.svg`, `fig4_coordination_number.svg`)
    /// and returns their paths. Each curve is named in the chart's legend by its run's
    /// label (plus the suffix of the quantity, e.g. `" top"`, when a chart draws several
    /// per run).
    ///
    /// Errors: as [`line_chart`] (e.g. no run has a finite point for a chart).
    pub fn draw(self, dir: &Path, runs: &[(&str, &[Record])]) -> Result<Vec<PathBuf>> {
        draw_panels(dir, &format!("fig{}", self.number()), self.panels(), runs)
    }

    /// The file names [`Self::draw`] writes, in order.
    pub fn files(self) -> Vec<String> {
        self.panels()
            .iter()
            .map(|p| format!("fig{}{}.svg", self.number(), p.file))
            .collect()
    }
}

/// Draws the grains of a vertical slice through the specimen's axis, the paper's Fig. 6:
/// every grain whose centre lies within `half_width` \[m\] of the vertical plane through the
/// mean centre parallel to X, as a circle of its radius in the X–Z plane, coloured by the
/// in-plane magnitude of the point vector `field` of `snapshot` (blue: 0, red: the 95th
/// percentile of the slice's magnitudes or more, the value under the X axis) with an arrow along
/// it (one mean grain diameter long at that percentile, in proportion otherwise).
/// `snapshot` is a particle snapshot as [`crate::vtk::particles_vtk`] writes it (the
/// `radius` scalars and, e.g., the `velocity` \[m/s\] or `displacement` \[m\] vectors, the
/// latter from the start of shearing); axes in mm, X from the axis, Z up. Returns the number
/// of grains drawn.
///
/// Errors: [`TriaxialError::InvalidParameter`] for a `half_width` that is not positive and
/// finite; [`TriaxialError::Parse`] when the snapshot has no `radius` scalars or no `field`
/// vectors of one per point, or no grain lies in the slice; [`TriaxialError::Io`] when the
/// file cannot be written.
pub fn particle_slice(
    path: &Path,
    title: &str,
    snapshot: &crate::vtk::PolyData,
    field: &str,
    half_width: f64,
) -> Result<usize> {
    crate::error::check(
        "slice half width",
        half_width,
        half_width > 0.0,
        "must be > 0 [m]",
    )?;
    let n = snapshot.points.len();
    let missing = |what: String| TriaxialError::Parse {
        line: 0,
        reason: what,
    };
    let radius = snapshot
        .scalars("radius")
        .filter(|r| r.len() == n)
        .ok_or_else(|| missing("particle slice: no `radius` scalars of one per point".into()))?;
    let vec = snapshot
        .vectors(field)
        .filter(|v| v.len() == n)
        .ok_or_else(|| {
            missing(format!(
                "particle slice: no `{field}` vectors of one per point"
            ))
        })?;
    if n == 0 {
        return Err(missing("particle slice: no grain in the snapshot".into()));
    }
    let (cx, cy) = snapshot
        .points
        .iter()
        .fold((0.0, 0.0), |(a, b), p| (a + p[0], b + p[1]));
    let (cx, cy) = (cx / n as f64, cy / n as f64);
    // (x from the axis, z) in mm, radius in mm, in-plane vector (x, z).
    let grains: Vec<([f64; 2], f64, [f64; 2])> = (0..n)
        .filter(|&i| (snapshot.points[i][1] - cy).abs() <= half_width)
        .map(|i| {
            let p = snapshot.points[i];
            (
                [1e3 * (p[0] - cx), 1e3 * p[2]],
                1e3 * radius[i],
                [vec[i][0], vec[i][2]],
            )
        })
        .collect();
    if grains.is_empty() {
        return Err(missing(format!(
            "particle slice: no grain within {half_width} m of the plane y = {cy} m"
        )));
    }
    let mag = |v: &[f64; 2]| v[0].hypot(v[1]);
    // The colour scale's top is the 95th percentile of the slice's magnitudes, so that one
    // rattler does not paint every other grain blue; faster grains are red too.
    let mut mags: Vec<f64> = grains.iter().map(|g| mag(&g.2)).collect();
    mags.sort_by(f64::total_cmp);
    let vmax = mags[((0.95 * (mags.len() - 1) as f64).round() as usize).min(mags.len() - 1)];
    let d_mean = 2.0 * grains.iter().map(|g| g.1).sum::<f64>() / grains.len() as f64;
    let lo = |k: usize| {
        grains
            .iter()
            .map(|g| g.0[k] - g.1)
            .fold(f64::INFINITY, f64::min)
    };
    let hi = |k: usize| {
        grains
            .iter()
            .map(|g| g.0[k] + g.1)
            .fold(f64::NEG_INFINITY, f64::max)
    };
    let (x0, x1, z0, z1) = (lo(0), hi(0), lo(1), hi(1));
    // Equal scales on both axes: the picture's height follows the slice's.
    let plot_w = 560.0;
    let px_per_mm = plot_w / (x1 - x0);
    let plot_h = (z1 - z0) * px_per_mm;
    let (left, bottom, top) = (70.0, 50.0, 50.0);
    let size = (
        (plot_w + left + 20.0).round() as u32,
        (plot_h + bottom + top).round() as u32,
    );
    if let Some(dir) = path.parent() {
        if !dir.as_os_str().is_empty() {
            std::fs::create_dir_all(dir).map_err(|e| io_err(dir, e))?;
        }
    }
    let root = SVGBackend::new(path, size).into_drawing_area();
    root.fill(&WHITE).map_err(|e| plot_err(path, e))?;
    // The title's font shrinks to the canvas (about 0.55 em per character) so a long title
    // is not cut at both edges; the colour scale goes under the axis.
    let font =
        (f64::from(size.0 - 20) / (0.55 * title.chars().count().max(1) as f64)).clamp(10.0, 18.0);
    let x_desc = format!("x from the axis [mm]; colour: blue 0 to red {vmax:.3e} or more");
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", font))
        .margin(10)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(x0..x1, z0..z1)
        .map_err(|e| plot_err(path, e))?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc(x_desc)
        .y_desc("z [mm]")
        .draw()
        .map_err(|e| plot_err(path, e))?;
    let (w_px, _) = chart.plotting_area().dim_in_pixel();
    let scale = w_px as f64 / (x1 - x0);
    let arrow = if vmax > 0.0 { d_mean / vmax } else { 0.0 };
    let colour = |v: &[f64; 2]| {
        let t = if vmax > 0.0 {
            (mag(v) / vmax).min(1.0)
        } else {
            0.0
        };
        HSLColor(2.0 / 3.0 * (1.0 - t), 0.9, 0.5)
    };
    chart
        .draw_series(grains.iter().map(|(c, r, v)| {
            let px = ((r * scale).round() as i32).max(1);
            Circle::new((c[0], c[1]), px, colour(v).filled())
        }))
        .map_err(|e| plot_err(path, e))?;
    chart
        .draw_series(grains.iter().map(|(c, _, v)| {
            let tip = (c[0] + arrow * v[0], c[1] + arrow * v[1]);
            PathElement::new(vec![(c[0], c[1]), tip], BLACK.stroke_width(1))
        }))
        .map_err(|e| plot_err(path, e))?;
    root.present().map_err(|e| plot_err(path, e))?;
    Ok(grains.len())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn svg_has_one_polyline_per_series_with_one_point_per_record() {
        let recs: Vec<Record> = (0..7)
            .map(|k| Record {
                step: k,
                eps_a: 1e-3 * k as f64,
                q: 1e4 * k as f64,
                q_top: 1.1e4 * k as f64,
                q_bottom: 0.9e4 * k as f64,
                p_eff: 1e5 + 3e3 * k as f64,
                eps_v: -1e-4 * k as f64,
                ..Default::default()
            })
            .collect();
        let other: Vec<Record> = recs[..4].to_vec();
        let dir = std::env::temp_dir().join(format!("triaxial-plot-{}", std::process::id()));
        let paths = record_plots(&dir, "t", &[("a", &recs), ("b", &other)]).unwrap();
        assert_eq!(paths.len(), 5);
        for p in &paths {
            let text = std::fs::read_to_string(p).unwrap();
            let lines: Vec<&str> = text
                .match_indices("<polyline")
                .map(|(i, _)| {
                    let end = text[i..].find("/>").unwrap();
                    &text[i..i + end]
                })
                .collect();
            // The legend samples are paths of 2 points too; keep the data lines (points of
            // the whole series): count points per polyline.
            let counts: Vec<usize> = lines
                .iter()
                .map(|l| {
                    let s = l.find("points=\"").unwrap() + 8;
                    let e = s + l[s..].find('"').unwrap();
                    l[s..e].split_whitespace().count()
                })
                .filter(|&c| c != 2)
                .collect();
            let per_run = if p.to_string_lossy().contains("top_bottom") {
                2
            } else {
                1
            };
            let mut expect = vec![7; per_run];
            expect.extend(vec![4; per_run]);
            assert_eq!(counts, expect, "{}", p.display());
        }
        std::fs::remove_dir_all(&dir).ok();
    }

    /// Points of each data polyline of an SVG (legend samples, 2 points, left out).
    fn polyline_points(text: &str) -> Vec<usize> {
        text.match_indices("<polyline")
            .map(|(i, _)| {
                let l = &text[i..i + text[i..].find("/>").unwrap()];
                let s = l.find("points=\"").unwrap() + 8;
                let e = s + l[s..].find('"').unwrap();
                l[s..e].split_whitespace().count()
            })
            .filter(|&c| c != 2)
            .collect()
    }

    /// The trimmed contents of every `<text>` element of an SVG.
    fn texts(text: &str) -> Vec<String> {
        text.split("<text")
            .skip(1)
            .filter_map(|t| {
                let body = &t[t.find('>')? + 1..];
                Some(body[..body.find("</text>")?].trim().to_string())
            })
            .collect()
    }

    #[test]
    fn every_paper_figure_writes_its_charts_with_one_named_curve_per_run_and_quantity() {
        let run = |n: u64, scale: f64| -> Vec<Record> {
            (0..n)
                .map(|k| {
                    let x = k as f64;
                    Record {
                        step: k,
                        eps_a: 1e-3 * x,
                        q: scale * 1e4 * x,
                        q_top: scale * 1.1e4 * x,
                        q_bottom: scale * 0.9e4 * x,
                        p_eff: 4e5 - 1e3 * x,
                        u: 1e3 * x,
                        r_u: 2.5e-3 * x,
                        cycle: 0.25 * x,
                        eps_v: -1e-4 * x,
                        eps_v_fit: -0.8e-4 * x,
                        eps_v_hull: -1.2e-4 * x,
                        strain_xx: -4e-4 * x,
                        strain_yy: -5e-4 * x,
                        strain_zz: 1e-3 * x,
                        fabric_a: 0.01 * x,
                        z: 4.0 - 0.05 * x,
                        ..Default::default()
                    }
                })
                .collect()
        };
        let (a, b) = (run(9, 1.0), run(5, 1.3));
        let runs: [(&str, &[Record]); 2] = [("RigidBox", &a), ("FlexibleMembrane", &b)];
        let dir = std::env::temp_dir().join(format!("triaxial-paper-fig-{}", std::process::id()));
        let mut seen = std::collections::HashSet::new();
        for fig in PaperFigure::ALL {
            assert_eq!(PaperFigure::from_number(fig.number()).unwrap(), fig);
            let paths = fig.draw(&dir, &runs).unwrap();
            let names: Vec<String> = paths
                .iter()
                .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
                .collect();
            assert_eq!(names, fig.files());
            for (p, panel) in paths.iter().zip(fig.panels()) {
                assert!(seen.insert(p.clone()), "{} written twice", p.display());
                let text = std::fs::read_to_string(p).unwrap();
                let names = texts(&text);
                // One curve per run and quantity, each with every record, named in the legend.
                let per_run = panel.ys.len();
                let mut expect = vec![a.len(); per_run];
                expect.extend(vec![b.len(); per_run]);
                assert_eq!(polyline_points(&text), expect, "{}", p.display());
                for (label, _) in &runs {
                    for (suffix, _) in panel.ys {
                        let name = format!("{label}{suffix}");
                        assert!(names.contains(&name), "{name} not named in {}", p.display());
                    }
                }
            }
        }
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn paper_figure_numbers_outside_the_result_figures_are_named_errors() {
        assert!(matches!(
            PaperFigure::from_number(6),
            Err(TriaxialError::Unsupported { .. })
        ));
        for n in [0, 1, 3, 12] {
            match PaperFigure::from_number(n) {
                Err(TriaxialError::InvalidParameter { name, value, .. }) => {
                    assert_eq!((name, value), ("paper figure", n as f64));
                }
                other => panic!("{n}: {other:?}"),
            }
        }
    }

    /// A slab of grains on a grid in X–Z, some in the slice (y = 0) and some out of it
    /// (y = 0.05 m), the upper half moving at 1 m/s along X over a still lower half: a
    /// shear band at z = 0.05 m.
    fn sheared_slab() -> crate::vtk::PolyData {
        let (mut points, mut radii, mut vel, mut disp) = (vec![], vec![], vec![], vec![]);
        for y in [0.0, 0.05] {
            for i in 0..10 {
                for k in 0..10 {
                    let z = 0.005 + 0.01 * k as f64;
                    points.push([0.01 * i as f64, y, z]);
                    radii.push(0.004);
                    vel.push(if z > 0.05 { [1.0, 0.0, 0.0] } else { [0.0; 3] });
                    disp.push([0.0; 3]);
                }
            }
        }
        let text = crate::vtk::particles_vtk("slab", &points, &radii, &vel, &disp).unwrap();
        crate::vtk::parse_polydata(&text).unwrap()
    }

    #[test]
    fn scatter_chart_draws_a_dot_per_kept_point_and_names_the_marked_ones() {
        let dir = std::env::temp_dir().join(format!("scatter-{}", std::process::id()));
        let path = dir.join("pareto.svg");
        let series = [
            Series {
                label: "knob a".into(),
                // The zero and the NaN cannot sit on a log axis: dropped.
                points: vec![(10.0, 1.0), (100.0, 0.5), (0.0, 2.0), (f64::NAN, 1.0)],
            },
            Series {
                label: "knob b".into(),
                points: vec![(1000.0, 0.1)],
            },
        ];
        let marked = [("fast".to_string(), 10.0, 1.0)];
        scatter_chart(&path, "t", "x", "y", &series, &marked).unwrap();
        let svg = std::fs::read_to_string(&path).unwrap();
        // Three kept dots, one legend dot per series, one circle round the marked point.
        assert_eq!(svg.matches("<circle").count(), 3 + 2 + 1, "{svg}");
        for text in ["knob a", "knob b", "fast"] {
            assert!(svg.contains(text), "{text}");
        }
        let empty = [Series {
            label: "none".into(),
            points: vec![(0.0, 1.0)],
        }];
        assert!(matches!(
            scatter_chart(&path, "t", "x", "y", &empty, &[]),
            Err(TriaxialError::Parse { .. })
        ));
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn particle_slice_draws_the_grains_of_the_slice_coloured_by_their_speed() {
        let snap = sheared_slab();
        let dir = std::env::temp_dir().join(format!("triaxial-slice-{}", std::process::id()));
        let path = dir.join("slice.svg");
        // The slice through the mean centre (y = 0.025) half a width of 0.03 m takes both
        // layers; 0.02 takes neither.
        assert_eq!(
            particle_slice(&path, "t", &snap, "velocity", 0.03).unwrap(),
            200
        );
        assert!(matches!(
            particle_slice(&path, "t", &snap, "velocity", 0.02),
            Err(TriaxialError::Parse { .. })
        ));
        // The second layer split to y = +1 and -1 m: the mean plane is y = 0, the first layer.
        let mut one = snap.clone();
        for (k, p) in one.points.iter_mut().enumerate().skip(100) {
            p[1] = if k % 2 == 0 { 1.0 } else { -1.0 };
        }
        assert_eq!(
            particle_slice(&path, "t", &one, "velocity", 0.01).unwrap(),
            100
        );
        let svg = std::fs::read_to_string(&path).unwrap();
        let fills: Vec<&str> = svg
            .split("<circle")
            .skip(1)
            .map(|c| {
                let f = c.find("fill=\"").unwrap() + 6;
                &c[f..f + 7]
            })
            .collect();
        assert_eq!(fills.len(), 100);
        // Half of them move at the largest speed (red), half stand still (blue).
        let red = fills.iter().filter(|f| **f == "#F20D0D").count();
        let blue = fills.iter().filter(|f| **f == "#0D0DF2").count();
        assert_eq!((red, blue), (50, 50), "{fills:?}");
        assert!(svg.contains("colour: blue 0 to red"), "no colour scale");
        assert!(matches!(
            particle_slice(&path, "t", &snap, "spin", 0.03),
            Err(TriaxialError::Parse { .. })
        ));
        assert!(matches!(
            particle_slice(&path, "t", &snap, "velocity", f64::NAN),
            Err(TriaxialError::InvalidParameter { .. })
        ));
        std::fs::remove_dir_all(&dir).ok();
    }
}
