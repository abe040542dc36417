//! Legacy ASCII VTK output (`.vtk`, POLYDATA) for ParaView: particles as points with
//! radius, velocity and displacement; a triangle mesh given as plain nodes and triangles
//! (the membrane's, once it exists) with optional nodal vectors.
//!
//! In ParaView: open the `.vtk` file, apply *Glyph* with glyph type *Sphere*, scale array
//! `radius`, scale factor 2 (the sphere glyph has diameter 1), colour by `displacement`
//! magnitude to see shear bands (paper Fig. 6). Numbers are written with shortest
//! round-trip formatting, so [`parse_polydata`] reads back the same values.

use crate::error::{Result, TriaxialError};
use std::fmt::Write as _;
use std::path::Path;

/// A point data array of a POLYDATA file.
#[derive(Debug, Clone, PartialEq)]
pub enum PointArray {
    /// One value per point.
    Scalars(String, Vec<f64>),
    /// Three values per point.
    Vectors(String, Vec<[f64; 3]>),
}

/// A POLYDATA data set as plain data: points, vertex cells or triangles, point arrays.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct PolyData {
    /// Point coordinates \[m\].
    pub points: Vec<[f64; 3]>,
    /// Triangles (indices into `points`); empty for a particle file (then every point is a
    /// vertex cell).
    pub triangles: Vec<[usize; 3]>,
    /// Point data arrays.
    pub arrays: Vec<PointArray>,
}

impl PolyData {
    /// Looks up a scalar array by name.
    pub fn scalars(&self, name: &str) -> Option<&[f64]> {
        self.arrays.iter().find_map(|a| match a {
            PointArray::Scalars(n, v) if n == name => Some(v.as_slice()),
            _ => None,
        })
    }
    /// Looks up a vector array by name.
    pub fn vectors(&self, name: &str) -> Option<&[[f64; 3]]> {
        self.arrays.iter().find_map(|a| match a {
            PointArray::Vectors(n, v) if n == name => Some(v.as_slice()),
            _ => None,
        })
    }
}

fn check_len(name: &str, got: usize, n: usize) -> Result<()> {
    if got == n {
        Ok(())
    } else {
        Err(TriaxialError::Parse {
            line: 0,
            reason: format!("array {name} has {got} entries for {n} points"),
        })
    }
}

fn check_name(name: &str) -> Result<()> {
    if name.is_empty() || name.chars().any(|c| c.is_whitespace()) {
        return Err(TriaxialError::Parse {
            line: 0,
            reason: format!("array name `{name}` must be non-empty without whitespace"),
        });
    }
    Ok(())
}

/// Writes `data` as legacy ASCII VTK text with `title` on the second line.
///
/// Errors: [`TriaxialError::Parse`] when an array length differs from the point count, a
/// triangle index is out of range, or an array name is empty or has whitespace.
pub fn write_polydata(title: &str, data: &PolyData) -> Result<String> {
    let n = data.points.len();
    let mut s = String::new();
    s.push_str("# vtk DataFile Version 3.0\n");
    s.push_str(&title.replace('\n', " "));
    s.push_str("\nASCII\nDATASET POLYDATA\n");
    let _ = writeln!(s, "POINTS {n} double");
    for p in &data.points {
        let _ = writeln!(s, "{:?} {:?} {:?}", p[0], p[1], p[2]);
    }
    if data.triangles.is_empty() {
        let _ = writeln!(s, "VERTICES {n} {}", 2 * n);
        for i in 0..n {
            let _ = writeln!(s, "1 {i}");
        }
    } else {
        let m = data.triangles.len();
        let _ = writeln!(s, "POLYGONS {m} {}", 4 * m);
        for (k, t) in data.triangles.iter().enumerate() {
            if t.iter().any(|&i| i >= n) {
                return Err(TriaxialError::Parse {
                    line: 0,
                    reason: format!("triangle {k} {t:?} indexes beyond {n} points"),
                });
            }
            let _ = writeln!(s, "3 {} {} {}", t[0], t[1], t[2]);
        }
    }
    if !data.arrays.is_empty() {
        let _ = writeln!(s, "POINT_DATA {n}");
    }
    for a in &data.arrays {
        match a {
            PointArray::Scalars(name, v) => {
                check_name(name)?;
                check_len(name, v.len(), n)?;
                let _ = writeln!(s, "SCALARS {name} double 1\nLOOKUP_TABLE default");
                for x in v {
                    let _ = writeln!(s, "{x:?}");
                }
            }
            PointArray::Vectors(name, v) => {
                check_name(name)?;
                check_len(name, v.len(), n)?;
                let _ = writeln!(s, "VECTORS {name} double");
                for x in v {
                    let _ = writeln!(s, "{:?} {:?} {:?}", x[0], x[1], x[2]);
                }
            }
        }
    }
    Ok(s)
}

/// Particles as a point cloud: centres \[m\] with `radius` \[m\], `velocity` \[m/s\] and
/// `displacement` \[m\] (from a reference configuration, e.g. the start of shearing).
///
/// Errors: as [`write_polydata`] (slices of different lengths).
pub fn particles_vtk(
    title: &str,
    positions: &[[f64; 3]],
    radii: &[f64],
    velocities: &[[f64; 3]],
    displacements: &[[f64; 3]],
) -> Result<String> {
    write_polydata(
        title,
        &PolyData {
            points: positions.to_vec(),
            triangles: Vec::new(),
            arrays: vec![
                PointArray::Scalars("radius".into(), radii.to_vec()),
                PointArray::Vectors("velocity".into(), velocities.to_vec()),
                PointArray::Vectors("displacement".into(), displacements.to_vec()),
            ],
        },
    )
}

/// A triangle mesh: `nodes` \[m\], `triangles` (node indices), optional nodal vectors such as
/// `("displacement", ..)` \[m\] or `("velocity", ..)` \[m/s\].
///
/// Errors: as [`write_polydata`]; an empty triangle list is an error too (it would be read
/// back as a point cloud).
pub fn mesh_vtk(
    title: &str,
    nodes: &[[f64; 3]],
    triangles: &[[usize; 3]],
    node_vectors: &[(&str, &[[f64; 3]])],
) -> Result<String> {
    if triangles.is_empty() {
        return Err(TriaxialError::Parse {
            line: 0,
            reason: "a mesh needs at least one triangle".into(),
        });
    }
    write_polydata(
        title,
        &PolyData {
            points: nodes.to_vec(),
            triangles: triangles.to_vec(),
            arrays: node_vectors
                .iter()
                .map(|(n, v)| PointArray::Vectors((*n).to_string(), v.to_vec()))
                .collect(),
        },
    )
}

/// Writes VTK text to `path` (creating parent folders; a temporary file renamed into place).
/// Errors: [`TriaxialError::Io`].
pub fn write_file(path: &Path, text: &str) -> Result<()> {
    crate::files::write_atomic(path, text.as_bytes())
}

/// Parses the legacy ASCII POLYDATA subset that [`write_polydata`] writes (POINTS,
/// VERTICES, POLYGONS of triangles, POINT_DATA with SCALARS and VECTORS).
///
/// Errors: [`TriaxialError::Parse`] naming the line of the first unexpected token.
pub fn parse_polydata(text: &str) -> Result<PolyData> {
    let lines: Vec<&str> = text.lines().collect();
    let perr = |line: usize, reason: String| TriaxialError::Parse {
        line: line + 1,
        reason,
    };
    if lines.len() < 4 || !lines[0].starts_with("# vtk DataFile") {
        return Err(perr(0, "not a legacy VTK file".into()));
    }
    if lines[2].trim() != "ASCII" || lines[3].trim() != "DATASET POLYDATA" {
        return Err(perr(2, "expected ASCII POLYDATA".into()));
    }
    let num = |l: usize, tok: &str| -> Result<f64> {
        tok.parse::<f64>()
            .map_err(|_| perr(l, format!("`{tok}` is not a number")))
    };
    let int = |l: usize, tok: &str| -> Result<usize> {
        tok.parse::<usize>()
            .map_err(|_| perr(l, format!("`{tok}` is not an index")))
    };
    let mut d = PolyData::default();
    let mut k = 4;
    let mut n_points = 0usize;
    let row = |k: usize| -> Result<Vec<&str>> {
        lines
            .get(k)
            .map(|l| l.split_whitespace().collect())
            .ok_or_else(|| perr(k, "unexpected end of file".into()))
    };
    while k < lines.len() {
        let t: Vec<&str> = lines[k].split_whitespace().collect();
        if t.is_empty() {
            k += 1;
            continue;
        }
        match t[0] {
            "POINTS" if t.len() == 3 => {
                n_points = int(k, t[1])?;
                for i in 0..n_points {
                    let r = row(k + 1 + i)?;
                    if r.len() != 3 {
                        return Err(perr(k + 1 + i, "point needs 3 coordinates".into()));
                    }
                    d.points.push([
                        num(k + 1 + i, r[0])?,
                        num(k + 1 + i, r[1])?,
                        num(k + 1 + i, r[2])?,
                    ]);
                }
                k += 1 + n_points;
            }
            "VERTICES" if t.len() == 3 => {
                let m = int(k, t[1])?;
                k += 1 + m;
            }
            "POLYGONS" if t.len() == 3 => {
                let m = int(k, t[1])?;
                for i in 0..m {
                    let r = row(k + 1 + i)?;
                    if r.len() != 4 || r[0] != "3" {
                        return Err(perr(k + 1 + i, "only triangles are supported".into()));
                    }
                    d.triangles.push([
                        int(k + 1 + i, r[1])?,
                        int(k + 1 + i, r[2])?,
                        int(k + 1 + i, r[3])?,
                    ]);
                }
                k += 1 + m;
            }
            "POINT_DATA" if t.len() == 2 => {
                if int(k, t[1])? != n_points {
                    return Err(perr(k, "POINT_DATA count differs from POINTS".into()));
                }
                k += 1;
            }
            "SCALARS" if t.len() >= 3 => {
                let name = t[1].to_string();
                // Skip the LOOKUP_TABLE line.
                let mut v = Vec::with_capacity(n_points);
                for i in 0..n_points {
                    let r = row(k + 2 + i)?;
                    v.push(num(k + 2 + i, r.first().copied().unwrap_or(""))?);
                }
                d.arrays.push(PointArray::Scalars(name, v));
                k += 2 + n_points;
            }
            "VECTORS" if t.len() == 3 => {
                let name = t[1].to_string();
                let mut v = Vec::with_capacity(n_points);
                for i in 0..n_points {
                    let r = row(k + 1 + i)?;
                    if r.len() != 3 {
                        return Err(perr(k + 1 + i, "vector needs 3 components".into()));
                    }
                    v.push([
                        num(k + 1 + i, r[0])?,
                        num(k + 1 + i, r[1])?,
                        num(k + 1 + i, r[2])?,
                    ]);
                }
                d.arrays.push(PointArray::Vectors(name, v));
                k += 1 + n_points;
            }
            other => return Err(perr(k, format!("unexpected keyword `{other}`"))),
        }
    }
    Ok(d)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn particle_file_parses_back_with_the_same_counts_and_values() {
        let x = [[0.0, 1e-3, -2.5], [1.0 / 3.0, 7e-300, 4.0]];
        let r = [0.002, 0.0035];
        let v = [[1.0, 2.0, 3.0], [-0.1, 0.2, f64::MIN_POSITIVE]];
        let u = [[1e-5, 0.0, -1e-5], [0.0, 0.0, 2.0 / 7.0]];
        let text = particles_vtk("step 10", &x, &r, &v, &u).unwrap();
        let d = parse_polydata(&text).unwrap();
        assert_eq!(d.points, x.to_vec());
        assert!(d.triangles.is_empty());
        assert_eq!(d.scalars("radius").unwrap(), &r);
        assert_eq!(d.vectors("velocity").unwrap(), &v);
        assert_eq!(d.vectors("displacement").unwrap(), &u);
    }

    #[test]
    fn mesh_file_parses_back_with_triangles_and_node_vectors() {
        let nodes = [
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [1.0, 1.0, 0.5],
        ];
        let tris = [[0, 1, 2], [1, 3, 2]];
        let disp = [[0.1, 0.0, 0.0]; 4];
        let text = mesh_vtk("membrane", &nodes, &tris, &[("displacement", &disp)]).unwrap();
        let d = parse_polydata(&text).unwrap();
        assert_eq!(d.points.len(), 4);
        assert_eq!(d.triangles, tris.to_vec());
        assert_eq!(d.vectors("displacement").unwrap(), &disp);
    }

    #[test]
    fn inconsistent_input_is_rejected_with_a_reason() {
        let e = particles_vtk("t", &[[0.0; 3]], &[1.0, 2.0], &[[0.0; 3]], &[[0.0; 3]]);
        assert!(matches!(e, Err(TriaxialError::Parse { reason, .. }) if reason.contains("radius")));
        let e = mesh_vtk("t", &[[0.0; 3]; 3], &[[0, 1, 3]], &[]);
        assert!(
            matches!(e, Err(TriaxialError::Parse { reason, .. }) if reason.contains("triangle 0"))
        );
        assert!(mesh_vtk("t", &[[0.0; 3]; 3], &[], &[]).is_err());
        assert!(parse_polydata("hello").is_err());
    }
}
