//! Seeded contact-free clouds: the loose starting state of every preparation, for each
//! boundary's region (a box, a periodic cell, a cylinder).

use crate::error::{BoundaryError, Result};
use dem_core::Vec3;
use rand::Rng;

/// Where the spheres of a cloud go. Lengths in m.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum CloudRegion {
    /// The box `[lo, hi]`: every sphere fully inside it, or, when `periodic`, its centre
    /// anywhere in it and overlaps measured by the minimum image (a periodic cell).
    Box {
        /// Lower corner \[m\].
        lo: Vec3,
        /// Upper corner \[m\].
        hi: Vec3,
        /// Periodic along every axis.
        periodic: bool,
    },
    /// A cylinder on the Z axis from `z = 0` to `height`: every sphere fully inside it.
    Cylinder {
        /// Diameter \[m\].
        diameter: f64,
        /// Height \[m\].
        height: f64,
    },
}

impl CloudRegion {
    /// The region's bounding box `(lo, hi)` \[m\] (the cylinder's: `[-D/2, D/2]^2 x [0, H]`).
    pub fn bounds(&self) -> (Vec3, Vec3) {
        match *self {
            CloudRegion::Box { lo, hi, .. } => (lo, hi),
            CloudRegion::Cylinder { diameter, height } => (
                Vec3::new(-0.5 * diameter, -0.5 * diameter, 0.0),
                Vec3::new(0.5 * diameter, 0.5 * diameter, height),
            ),
        }
    }

    fn periodic(&self) -> bool {
        matches!(self, CloudRegion::Box { periodic: true, .. })
    }
}

/// Places spheres of `radii` \[m\] (in the order given; largest first fills best) one after
/// the other at uniformly random free places of `region` (random sequential addition):
/// each is tried at up to `max_tries` places drawn from `rng` until it overlaps no sphere
/// placed before it. A cell grid of twice the largest radius makes the cost linear in the
/// count; the overlap test is exact (touching counts as overlap), so the cloud depends only
/// on the radii, the region and the generator's stream, not on the grid.
///
/// Each try draws, from `rng`: in a box three uniform coordinates (x, y, z, within `r` of
/// no wall unless periodic); in a cylinder x and y uniform in the square until they fall in
/// the disc of radius `D/2 - r`, then z in `[r, H - r]`.
///
/// Errors:
/// - [`BoundaryError::ZeroSize`] for a region with no room along an axis for the largest
///   sphere (fix: a larger region or smaller spheres);
/// - [`BoundaryError::CloudTooDense`] when a sphere found no free place in `max_tries`
///   tries (fix: a looser cloud, i.e. a larger region, or more tries);
/// - [`BoundaryError::InvalidParameter`] for a radius that is not finite and > 0.
pub fn place_spheres<R: Rng>(
    radii: &[f64],
    region: &CloudRegion,
    max_tries: usize,
    rng: &mut R,
) -> Result<Vec<Vec3>> {
    if let Some(&r) = radii.iter().find(|r| !(r.is_finite() && **r > 0.0)) {
        return Err(BoundaryError::InvalidParameter {
            name: "radius",
            value: r,
            reason: "must be finite and > 0 [m]",
        });
    }
    let Some(r_max) = radii.iter().copied().reduce(f64::max) else {
        return Ok(Vec::new());
    };
    let periodic = region.periodic();
    let (lo, hi) = region.bounds();
    let size = hi - lo;
    for a in 0..3 {
        let room = if periodic {
            size[a]
        } else {
            size[a] - 2.0 * r_max
        };
        if !(room.is_finite() && room > 0.0) {
            return Err(BoundaryError::ZeroSize {
                axis: a,
                value: room,
            });
        }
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
    let mut pos: Vec<Vec3> = Vec::with_capacity(radii.len());
    for (k, &r) in radii.iter().enumerate() {
        let mut placed = false;
        for _ in 0..max_tries {
            let x = match *region {
                CloudRegion::Cylinder { diameter, height } => {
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
                CloudRegion::Box { .. } => Vec3::from_fn(|a, _| {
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
                !neighbour_cells(c, dims, periodic)
                    .any(|g| grid[g].iter().any(|&j| overlaps(j as usize)))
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
            return Err(BoundaryError::CloudTooDense {
                index: k,
                radius: r,
                tries: max_tries,
            });
        }
    }
    Ok(pos)
}

/// The flat indices of the cells around `c` (itself included): wrapped when periodic,
/// cut at the region's faces otherwise.
fn neighbour_cells(c: [usize; 3], dims: [usize; 3], periodic: bool) -> impl Iterator<Item = usize> {
    (0..27).filter_map(move |k| {
        let d = [k % 3, (k / 3) % 3, k / 9].map(|t| t as isize - 1);
        let mut idx = [0usize; 3];
        for a in 0..3 {
            let t = c[a] as isize + d[a];
            let m = dims[a] as isize;
            if periodic {
                idx[a] = t.rem_euclid(m) as usize;
            } else if t < 0 || t >= m {
                return None;
            } else {
                idx[a] = t as usize;
            }
        }
        Some((idx[2] * dims[1] + idx[1]) * dims[0] + idx[0])
    })
}
