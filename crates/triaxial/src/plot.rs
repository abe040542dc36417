//! SVG line charts of records (feature `plots`, plotters' SVG backend).
//!
//! [`record_plots`] writes the standard figures of a set of runs (one series per run):
//! `q`–`eps_a`, `eps_v`–`eps_a`, `u`–`eps_a`, the effective stress path `q`–`p'`, and the
//! top and bottom platen deviators `q_top`, `q_bottom`–`eps_a` (paper Fig. 9). Axes in kPa
//! and percent, compression positive. Each series is one `<polyline>` in the file with one
//! point per record (tested).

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
    if let Some(dir) = path.parent() {
        if !dir.as_os_str().is_empty() {
            std::fs::create_dir_all(dir).map_err(|e| io_err(dir, e))?;
        }
    }
    let root = SVGBackend::new(path, (800, 560)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| plot_err(path, e))?;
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

/// Writes the standard figures (module docs) of `runs` (label, records) into `dir` as
/// `{prefix}_q_eps_a.svg`, `{prefix}_eps_v_eps_a.svg`, `{prefix}_u_eps_a.svg`,
/// `{prefix}_q_p.svg`, `{prefix}_q_top_bottom.svg`, and returns their paths.
///
/// Errors: as [`line_chart`].
pub fn record_plots(dir: &Path, prefix: &str, runs: &[(&str, &[Record])]) -> Result<Vec<PathBuf>> {
    type Get = fn(&Record) -> f64;
    /// File name, title, x label, y label, x, (series suffix, y) per run.
    type Figure = (
        &'static str,
        &'static str,
        &'static str,
        &'static str,
        Get,
        Vec<(&'static str, Get)>,
    );
    let pct: Get = |r| 100.0 * r.eps_a;
    let figures: [Figure; 5] = [
        (
            "q_eps_a",
            "deviator",
            "eps_a [%]",
            "q [kPa]",
            pct,
            vec![("", |r| r.q / 1e3)],
        ),
        (
            "eps_v_eps_a",
            "volumetric strain (contraction > 0)",
            "eps_a [%]",
            "eps_v [%]",
            pct,
            vec![("", |r| 100.0 * r.eps_v)],
        ),
        (
            "u_eps_a",
            "excess pore pressure",
            "eps_a [%]",
            "u [kPa]",
            pct,
            vec![("", |r| r.u / 1e3)],
        ),
        (
            "q_p",
            "effective stress path",
            "p' [kPa]",
            "q [kPa]",
            |r| r.p_eff / 1e3,
            vec![("", |r| r.q / 1e3)],
        ),
        (
            "q_top_bottom",
            "deviator on the top and bottom platens",
            "eps_a [%]",
            "q [kPa]",
            pct,
            vec![
                (" top", |r| r.q_top / 1e3),
                (" bottom", |r| r.q_bottom / 1e3),
            ],
        ),
    ];
    let mut paths = Vec::new();
    for (name, title, xl, yl, fx, ys) in figures {
        let mut series = Vec::new();
        for (label, recs) in runs {
            for (suffix, fy) in &ys {
                series.push(Series {
                    label: format!("{label}{suffix}"),
                    points: recs.iter().map(|r| (fx(r), fy(r))).collect(),
                });
            }
        }
        let path = dir.join(format!("{prefix}_{name}.svg"));
        line_chart(&path, title, xl, yl, &series)?;
        paths.push(path);
    }
    Ok(paths)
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
}
