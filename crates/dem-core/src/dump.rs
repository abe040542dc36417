//! Reading packings: LAMMPS dump format (`ITEM: ATOMS id radius x y z`) and plain
//! `x y z r` text, one sphere per line (what most codes can write and most papers ship).

use crate::{Error, Vec3};
use serde::{Deserialize, Serialize};

/// A packing read from a dump file: ids, radii \[m\], centres \[m\] and the box.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Packing {
    /// Particle ids from the file.
    pub id: Vec<u64>,
    /// Radii \[m\].
    pub radius: Vec<f64>,
    /// Centres \[m\].
    pub position: Vec<Vec3>,
    /// Lower box corner \[m\].
    pub box_lo: Vec3,
    /// Upper box corner \[m\].
    pub box_hi: Vec3,
    /// Periodicity flags per axis (`pp` in the BOX BOUNDS line).
    pub periodic: [bool; 3],
}

/// Parses dump text. `path` is only used in error messages.
///
/// Errors: [`Error::Io`] with the line number for a malformed header or atom line, a
/// missing column, or an atom count that does not match.
pub fn parse_lammps_dump(text: &str, path: &str) -> Result<Packing, Error> {
    let err = |line: usize, reason: &str| Error::Io {
        path: path.to_string(),
        reason: format!("line {}: {}", line + 1, reason),
        source: None,
    };
    let lines: Vec<&str> = text.lines().collect();
    let mut k = 0;
    let mut natoms: Option<usize> = None;
    let mut lo = Vec3::zeros();
    let mut hi = Vec3::zeros();
    let mut periodic = [false; 3];
    let mut have_box = false;
    while k < lines.len() {
        let l = lines[k].trim();
        if l.starts_with("ITEM: NUMBER OF ATOMS") {
            let v = lines
                .get(k + 1)
                .ok_or_else(|| err(k, "missing atom count"))?;
            natoms = Some(
                v.trim()
                    .parse()
                    .map_err(|_| err(k + 1, "atom count is not an integer"))?,
            );
            k += 2;
        } else if let Some(rest) = l.strip_prefix("ITEM: BOX BOUNDS") {
            let flags: Vec<&str> = rest.split_whitespace().collect();
            for a in 0..3 {
                periodic[a] = flags.get(a).map(|f| *f == "pp").unwrap_or(false);
                let v = lines
                    .get(k + 1 + a)
                    .ok_or_else(|| err(k + a, "missing box bound line"))?;
                let b: Vec<f64> = v
                    .split_whitespace()
                    .map(|s| s.parse::<f64>())
                    .collect::<Result<_, _>>()
                    .map_err(|_| err(k + 1 + a, "box bound is not a number"))?;
                if b.len() < 2 || !b[0].is_finite() || !b[1].is_finite() || b[1] <= b[0] {
                    return Err(err(k + 1 + a, "box bound line needs lo < hi"));
                }
                lo[a] = b[0];
                hi[a] = b[1];
            }
            have_box = true;
            k += 4;
        } else if let Some(rest) = l.strip_prefix("ITEM: ATOMS") {
            let cols: Vec<&str> = rest.split_whitespace().collect();
            let col = |name: &str| {
                cols.iter()
                    .position(|c| *c == name)
                    .ok_or_else(|| err(k, &format!("column '{name}' missing")))
            };
            let (ci, cr, cx, cy, cz) =
                (col("id")?, col("radius")?, col("x")?, col("y")?, col("z")?);
            let n = natoms.ok_or_else(|| err(k, "ATOMS before NUMBER OF ATOMS"))?;
            if !have_box {
                return Err(err(k, "ATOMS before BOX BOUNDS"));
            }
            let mut p = Packing {
                id: Vec::with_capacity(n),
                radius: Vec::with_capacity(n),
                position: Vec::with_capacity(n),
                box_lo: lo,
                box_hi: hi,
                periodic,
            };
            for a in 0..n {
                let ln = k + 1 + a;
                let v = lines
                    .get(ln)
                    .ok_or_else(|| err(ln, "fewer atom lines than the count"))?;
                let f: Vec<&str> = v.split_whitespace().collect();
                let get = |c: usize| -> Result<f64, Error> {
                    f.get(c)
                        .and_then(|s| s.parse::<f64>().ok())
                        .ok_or_else(|| err(ln, "missing or non-numeric field"))
                };
                let id = f
                    .get(ci)
                    .and_then(|s| s.parse::<u64>().ok())
                    .ok_or_else(|| err(ln, "id is not an integer"))?;
                p.id.push(id);
                p.radius.push(get(cr)?);
                p.position.push(Vec3::new(get(cx)?, get(cy)?, get(cz)?));
            }
            return Ok(p);
        } else {
            k += 1;
        }
    }
    Err(err(lines.len().saturating_sub(1), "no ITEM: ATOMS section"))
}

/// Reads a dump file. Errors: [`Error::Io`] (unreadable file or see [`parse_lammps_dump`]).
pub fn read_lammps_dump(path: &std::path::Path) -> Result<Packing, Error> {
    parse_lammps_dump(&read_text(path)?, &path.display().to_string())
}

fn read_text(path: &std::path::Path) -> Result<String, Error> {
    std::fs::read_to_string(path).map_err(|e| Error::Io {
        path: path.display().to_string(),
        reason: "cannot read the file".to_string(),
        source: Some(crate::SharedError::new(e)),
    })
}

/// Parses plain packing text: one sphere per line as four numbers `x y z r` (centre and
/// radius, in the file's length unit: metres for a [`crate::World`]), separated by spaces,
/// tabs or commas. Blank lines and lines starting with `#` or `//` are skipped. Ids are the
/// sphere's order from 1; the box is the spheres' bounding box (centres plus and minus their
/// radii), not periodic. `path` is only used in error messages.
///
/// Errors: [`Error::Io`] naming the line for a line that is not four finite numbers, a
/// radius that is not > 0, or a text without spheres.
pub fn parse_xyzr(text: &str, path: &str) -> Result<Packing, Error> {
    let err = |line: usize, reason: String| Error::Io {
        path: path.to_string(),
        reason: format!("line {}: {}", line + 1, reason),
        source: None,
    };
    let mut p = Packing {
        id: Vec::new(),
        radius: Vec::new(),
        position: Vec::new(),
        box_lo: Vec3::repeat(f64::INFINITY),
        box_hi: Vec3::repeat(f64::NEG_INFINITY),
        periodic: [false; 3],
    };
    for (k, line) in text.lines().enumerate() {
        let l = line.trim();
        if l.is_empty() || l.starts_with('#') || l.starts_with("//") {
            continue;
        }
        let f: Vec<&str> = l
            .split(|c: char| c.is_whitespace() || c == ',')
            .filter(|s| !s.is_empty())
            .collect();
        if f.len() != 4 {
            return Err(err(
                k,
                format!("expected 4 numbers 'x y z r', found {} fields", f.len()),
            ));
        }
        let mut v = [0.0; 4];
        for (a, s) in f.iter().enumerate() {
            v[a] = s
                .parse::<f64>()
                .ok()
                .filter(|x| x.is_finite())
                .ok_or_else(|| err(k, format!("field {} ('{s}') is not a finite number", a + 1)))?;
        }
        if v[3] <= 0.0 {
            return Err(err(k, format!("radius {} must be > 0", v[3])));
        }
        let x = Vec3::new(v[0], v[1], v[2]);
        p.box_lo = p.box_lo.inf(&x.add_scalar(-v[3]));
        p.box_hi = p.box_hi.sup(&x.add_scalar(v[3]));
        p.id.push(p.id.len() as u64 + 1);
        p.radius.push(v[3]);
        p.position.push(x);
    }
    if p.id.is_empty() {
        return Err(err(
            text.lines().count().saturating_sub(1),
            "no sphere lines 'x y z r'".to_string(),
        ));
    }
    Ok(p)
}

/// Reads a plain `x y z r` packing file ([`parse_xyzr`]). Errors: [`Error::Io`].
pub fn read_xyzr(path: &std::path::Path) -> Result<Packing, Error> {
    parse_xyzr(&read_text(path)?, &path.display().to_string())
}

impl Packing {
    /// Replicates the periodic packing `nx x ny x nz` times along the box vectors (ids are
    /// renumbered `id + copy * (max_id + 1)`). A periodic packing tiled by its own period
    /// is still an equilibrated periodic packing of the larger box: every contact across a
    /// face of the small box becomes a contact between neighbouring copies.
    pub fn replicate(&self, nx: usize, ny: usize, nz: usize) -> Packing {
        let l = self.box_hi - self.box_lo;
        let max_id = self.id.iter().copied().max().unwrap_or(0) + 1;
        let mut p = Packing {
            id: Vec::new(),
            radius: Vec::new(),
            position: Vec::new(),
            box_lo: self.box_lo,
            box_hi: self.box_lo + Vec3::new(l.x * nx as f64, l.y * ny as f64, l.z * nz as f64),
            periodic: self.periodic,
        };
        let mut copy = 0u64;
        for z in 0..nz {
            for y in 0..ny {
                for x in 0..nx {
                    let s = Vec3::new(l.x * x as f64, l.y * y as f64, l.z * z as f64);
                    for i in 0..self.id.len() {
                        p.id.push(self.id[i] + copy * max_id);
                        p.radius.push(self.radius[i]);
                        p.position.push(self.position[i] + s);
                    }
                    copy += 1;
                }
            }
        }
        p
    }
}
