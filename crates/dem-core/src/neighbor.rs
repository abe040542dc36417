//! Cell-list construction of the Verlet pair list.

use crate::domain::Domain;
use crate::{Error, Vec3};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// One entry of the Verlet list: particles `i < j`, and the periodic image of `j`
/// (separation `x_j + H image - x_i`; all zeros in an open domain).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
pub struct Pair {
    /// First particle index (the smaller one).
    pub i: u32,
    /// Second particle index.
    pub j: u32,
    /// Integer image of `j` in cell vectors.
    pub image: [i8; 3],
}

impl Pair {
    /// `true` when `j` is taken in the primary cell (no shift).
    #[inline(always)]
    pub fn is_primary(&self) -> bool {
        self.image == [0, 0, 0]
    }
}

/// Largest number of grid cells per particle; beyond it the grid gets coarser (a sparse
/// open cloud must not allocate a huge grid).
const MAX_CELLS_PER_PARTICLE: usize = 4;

/// Checks that a periodic cell is wide enough for the pair reach `2 r_max + skin` \[m\]
/// (every width at least twice the reach, so the minimum image is unique); nothing to
/// check for an open domain.
///
/// Errors: [`Error::InvalidCell`] naming the narrowest offending width.
pub(crate) fn check_cell_reach(domain: &Domain, r_max: f64, skin: f64) -> Result<(), Error> {
    if let Domain::Periodic(cell) = domain {
        let reach = 2.0 * r_max + skin;
        for &w in cell.widths().iter() {
            if w < 2.0 * reach {
                return Err(Error::InvalidCell {
                    reason: "cell width below 2 (2 r_max + skin), the minimum-image limit: use more grains (smaller ones for the same cell), a narrower grading or a smaller skin",
                    value: w,
                });
            }
        }
    }
    Ok(())
}

/// Builds the sorted list of pairs `(i < j, image)` whose centre distance is below
/// `r_i + r_j + skin`. Positions must already be wrapped into the cell for a periodic
/// domain. The result is sorted by `(i, j, image)` and identical for any thread count.
///
/// Errors: [`Error::InvalidCell`] when a periodic width is below `2 (2 r_max + skin)`.
pub fn build_pairs(
    position: &[Vec3],
    radius: &[f64],
    domain: &Domain,
    skin: f64,
) -> Result<Vec<Pair>, Error> {
    let n = position.len();
    if n < 2 {
        return Ok(Vec::new());
    }
    let r_max = radius.iter().fold(0.0f64, |a, &b| a.max(b));
    let reach = 2.0 * r_max + skin;
    // Grid in "grid coordinates" g = A (x - o): cell c = floor(g), ncell per axis.
    let (o, a, ncell, periodic) = match domain {
        Domain::Periodic(cell) => {
            check_cell_reach(domain, r_max, skin)?;
            let w = cell.widths();
            let mut nc = [1usize; 3];
            for k in 0..3 {
                nc[k] = ((w[k] / reach).floor() as usize).max(1);
            }
            let scale = nalgebra::Matrix3::from_diagonal(&Vec3::new(
                nc[0] as f64,
                nc[1] as f64,
                nc[2] as f64,
            ));
            (cell.origin(), scale * cell.h_inv(), nc, true)
        }
        Domain::Open => {
            let mut lo = Vec3::repeat(f64::INFINITY);
            let mut hi = Vec3::repeat(f64::NEG_INFINITY);
            for x in position {
                lo = lo.inf(x);
                hi = hi.sup(x);
            }
            let ext = hi - lo;
            let mut c = reach;
            let cells = |c: f64| -> [usize; 3] {
                [
                    (ext.x / c).floor() as usize + 1,
                    (ext.y / c).floor() as usize + 1,
                    (ext.z / c).floor() as usize + 1,
                ]
            };
            let mut nc = cells(c);
            while (nc[0] as f64) * (nc[1] as f64) * (nc[2] as f64)
                > (MAX_CELLS_PER_PARTICLE * n + 64) as f64
            {
                c *= 1.25;
                nc = cells(c);
            }
            (
                lo,
                nalgebra::Matrix3::from_diagonal_element(1.0 / c),
                nc,
                false,
            )
        }
    };
    let total = ncell[0] * ncell[1] * ncell[2];
    let cell_of_axis = |g: f64, k: usize| -> usize {
        let c = g.floor();
        if c < 0.0 {
            0
        } else {
            (c as usize).min(ncell[k] - 1)
        }
    };
    let coords: Vec<[usize; 3]> = position
        .par_iter()
        .with_min_len(1024)
        .map(|x| {
            let g = a * (x - o);
            [
                cell_of_axis(g.x, 0),
                cell_of_axis(g.y, 1),
                cell_of_axis(g.z, 2),
            ]
        })
        .collect();
    let flat = |c: [usize; 3]| (c[2] * ncell[1] + c[1]) * ncell[0] + c[0];
    // Counting sort of particles into cells (stable: ascending index inside a cell).
    let mut start = vec![0u32; total + 1];
    for c in &coords {
        start[flat(*c) + 1] += 1;
    }
    for k in 0..total {
        start[k + 1] += start[k];
    }
    let mut fill = start.clone();
    let mut members = vec![0u32; n];
    for (p, c) in coords.iter().enumerate() {
        let f = flat(*c);
        members[fill[f] as usize] = p as u32;
        fill[f] += 1;
    }
    let h = match domain {
        Domain::Periodic(cell) => *cell.h(),
        Domain::Open => nalgebra::Matrix3::zeros(),
    };
    const CHUNK: usize = 256;
    let chunks: Vec<Vec<Pair>> = (0..n.div_ceil(CHUNK))
        .into_par_iter()
        .map(|ci| {
            let mut out = Vec::new();
            let mut local: Vec<Pair> = Vec::with_capacity(64);
            for i in ci * CHUNK..((ci + 1) * CHUNK).min(n) {
                local.clear();
                let xi = position[i];
                let ri = radius[i];
                let c = coords[i];
                for dz in -1i64..=1 {
                    for dy in -1i64..=1 {
                        for dx in -1i64..=1 {
                            let d = [dx, dy, dz];
                            let mut nb = [0usize; 3];
                            let mut img = [0i8; 3];
                            let mut skip = false;
                            for k in 0..3 {
                                let v = c[k] as i64 + d[k];
                                let m = ncell[k] as i64;
                                if periodic {
                                    img[k] = v.div_euclid(m) as i8;
                                    nb[k] = v.rem_euclid(m) as usize;
                                } else if v < 0 || v >= m {
                                    skip = true;
                                } else {
                                    nb[k] = v as usize;
                                }
                            }
                            if skip {
                                continue;
                            }
                            let shift = if img == [0, 0, 0] {
                                Vec3::zeros()
                            } else {
                                h * Vec3::new(img[0] as f64, img[1] as f64, img[2] as f64)
                            };
                            let f = flat(nb);
                            for &j in &members[start[f] as usize..start[f + 1] as usize] {
                                let j = j as usize;
                                if j <= i {
                                    continue;
                                }
                                let cut = ri + radius[j] + skin;
                                let dvec = position[j] + shift - xi;
                                if dvec.norm_squared() < cut * cut {
                                    local.push(Pair {
                                        i: i as u32,
                                        j: j as u32,
                                        image: img,
                                    });
                                }
                            }
                        }
                    }
                }
                local.sort_unstable();
                out.extend_from_slice(&local);
            }
            out
        })
        .collect();
    let mut pairs = Vec::with_capacity(chunks.iter().map(|c| c.len()).sum());
    for c in chunks {
        pairs.extend(c);
    }
    Ok(pairs)
}

/// Reference O(N^2) search: every `(i < j, image)` with distance below `r_i + r_j + skin`,
/// images in `{-1, 0, 1}^3` for a periodic domain. For tests and validation only.
pub fn brute_force_pairs(
    position: &[Vec3],
    radius: &[f64],
    domain: &Domain,
    skin: f64,
) -> Vec<Pair> {
    let mut out = Vec::new();
    let images: Vec<[i8; 3]> = match domain {
        Domain::Open => vec![[0, 0, 0]],
        Domain::Periodic(_) => {
            let mut v = Vec::new();
            for z in -1..=1 {
                for y in -1..=1 {
                    for x in -1..=1 {
                        v.push([x, y, z]);
                    }
                }
            }
            v
        }
    };
    for i in 0..position.len() {
        for j in i + 1..position.len() {
            for img in &images {
                let shift = match domain {
                    Domain::Open => Vec3::zeros(),
                    Domain::Periodic(c) => c.shift([img[0] as i32, img[1] as i32, img[2] as i32]),
                };
                let d = position[j] + shift - position[i];
                let cut = radius[i] + radius[j] + skin;
                if d.norm_squared() < cut * cut {
                    out.push(Pair {
                        i: i as u32,
                        j: j as u32,
                        image: *img,
                    });
                }
            }
        }
    }
    out.sort_unstable();
    out
}
