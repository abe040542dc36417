//! Plain input types shared by the measurements: the axial [`Axis`] and the
//! [`Contact`] record.

use nalgebra::Vector3;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::error::{Result, StatsError};

/// The axial (loading) direction of a triaxial test; the other two axes are the
/// lateral (radial) ones. The workspace convention (design §1) is [`Axis::Z`],
/// which is the default.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
pub enum Axis {
    /// x axis (index 0).
    X,
    /// y axis (index 1).
    Y,
    /// z axis (index 2), the workspace's axial direction.
    #[default]
    Z,
}

impl Axis {
    /// Component index of this axis (X = 0, Y = 1, Z = 2).
    pub fn index(self) -> usize {
        match self {
            Axis::X => 0,
            Axis::Y => 1,
            Axis::Z => 2,
        }
    }

    /// Component indices of the two lateral axes, in increasing order.
    pub fn lateral(self) -> [usize; 2] {
        match self {
            Axis::X => [1, 2],
            Axis::Y => [0, 2],
            Axis::Z => [0, 1],
        }
    }
}

/// One contact between particle `i` and particle `j`, as plain data.
///
/// Conventions (all measurements of this crate rely on them):
/// - `normal`: unit vector pointing from particle `i` towards particle `j`
///   (dimensionless).
/// - `branch`: vector from the centre of `i` to the centre of `j`, in m
///   (for a periodic cell, the minimum-image vector). For a particle–boundary
///   contact used in a stress average, `branch` is the vector from the particle
///   centre to the contact point.
/// - `force`: the force exerted **by `i` on `j`**, in N. A repulsive
///   (compressive) contact pushes `j` away from `i`, so `force · normal > 0` for
///   compression. For a particle–boundary contact, the force exerted by the
///   particle on the boundary.
///
/// Each physical contact appears once (not once per particle).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Contact {
    /// Index of the first particle.
    pub i: usize,
    /// Index of the second particle.
    pub j: usize,
    /// Unit contact normal from `i` towards `j` (dimensionless).
    pub normal: Vector3<f64>,
    /// Branch vector from the centre of `i` to the centre of `j`, m.
    pub branch: Vector3<f64>,
    /// Force exerted by `i` on `j`, N (compressive contact: `force · normal > 0`).
    pub force: Vector3<f64>,
}

impl Contact {
    /// Builds a particle–particle contact from the two centres (m) and the force
    /// exerted by `i` on `j` (N); the branch is `x_j - x_i` and the normal its
    /// direction.
    ///
    /// # Errors
    /// [`StatsError::NonFinite`] for a non-finite input,
    /// [`StatsError::SelfContact`] when `i == j`, and
    /// [`StatsError::NotUnitNormal`] (with norm 0) when the centres coincide.
    pub fn between(
        i: usize,
        j: usize,
        x_i: Vector3<f64>,
        x_j: Vector3<f64>,
        force: Vector3<f64>,
    ) -> Result<Self> {
        crate::error::check_vectors("contact centre x_i", &[x_i])?;
        crate::error::check_vectors("contact centre x_j", &[x_j])?;
        crate::error::check_vectors("contact force", &[force])?;
        if i == j {
            return Err(StatsError::SelfContact {
                contact: 0,
                index: i,
            });
        }
        let branch = x_j - x_i;
        let len = branch.norm();
        if len == 0.0 {
            return Err(StatsError::NotUnitNormal {
                index: 0,
                norm: 0.0,
            });
        }
        Ok(Self {
            i,
            j,
            normal: branch / len,
            branch,
            force,
        })
    }

    /// Normal component of the force, N: `force · normal`, positive when the
    /// contact is compressive.
    pub fn normal_force(&self) -> f64 {
        self.force.dot(&self.normal)
    }

    /// True when the contact carries load: `|force| > force_tol` (N).
    pub fn is_force_bearing(&self, force_tol: f64) -> bool {
        self.force.norm() > force_tol
    }
}

/// Number of items per parallel chunk in [`chunked_sum`].
///
/// Fixed, so that the set of partial sums, and hence the bits of the result, do
/// not depend on how many rayon threads run them.
pub(crate) const CHUNK: usize = 4096;

/// Sums `f(chunk)` over fixed-size chunks of `items` in parallel and adds the
/// partial results in chunk order: deterministic for any thread count.
pub(crate) fn chunked_sum<T, A, F>(items: &[T], zero: A, f: F) -> A
where
    T: Sync,
    A: Send + Copy + std::ops::Add<Output = A>,
    F: Fn(&[T]) -> A + Sync,
{
    if items.len() <= CHUNK {
        return zero + f(items);
    }
    let partials: Vec<A> = items.par_chunks(CHUNK).map(&f).collect();
    partials.into_iter().fold(zero, |acc, p| acc + p)
}

/// Like [`chunked_sum`] over two slices of equal length processed in lock-step.
pub(crate) fn chunked_sum2<T, U, A, F>(a: &[T], b: &[U], zero: A, f: F) -> A
where
    T: Sync,
    U: Sync,
    A: Send + Copy + std::ops::Add<Output = A>,
    F: Fn(&[T], &[U]) -> A + Sync,
{
    debug_assert_eq!(a.len(), b.len());
    if a.len() <= CHUNK {
        return zero + f(a, b);
    }
    let partials: Vec<A> = a
        .par_chunks(CHUNK)
        .zip(b.par_chunks(CHUNK))
        .map(|(x, y)| f(x, y))
        .collect();
    partials.into_iter().fold(zero, |acc, p| acc + p)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chunked_sum_matches_ordered_chunk_sum_for_any_thread_count() {
        let v: Vec<f64> = (0..50_000).map(|k| 1.0 / (1.0 + k as f64)).collect();
        let reference = v
            .chunks(CHUNK)
            .fold(0.0, |acc, c| acc + c.iter().sum::<f64>());
        for n in [1, 2, 4] {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(n)
                .build()
                .unwrap();
            let s = pool.install(|| chunked_sum(&v, 0.0, |c| c.iter().sum::<f64>()));
            assert_eq!(s.to_bits(), reference.to_bits(), "threads = {n}");
        }
    }

    #[test]
    fn contact_between_points_from_i_to_j() {
        let c = Contact::between(
            3,
            7,
            Vector3::new(1.0, 0.0, 0.0),
            Vector3::new(1.0, 2.0, 0.0),
            Vector3::new(0.0, 5.0, 0.0),
        )
        .unwrap();
        assert_eq!(c.normal, Vector3::new(0.0, 1.0, 0.0));
        assert_eq!(c.branch, Vector3::new(0.0, 2.0, 0.0));
        assert_eq!(c.normal_force(), 5.0);
        assert!(matches!(
            Contact::between(1, 1, Vector3::zeros(), Vector3::x(), Vector3::zeros()),
            Err(StatsError::SelfContact { index: 1, .. })
        ));
        assert!(matches!(
            Contact::between(0, 1, Vector3::x(), Vector3::x(), Vector3::zeros()),
            Err(StatsError::NotUnitNormal { .. })
        ));
    }
}
