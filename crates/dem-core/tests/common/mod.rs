//! Test-only external bodies: an infinite plane wall and a prescribed load. They show the
//! external-body interface exactly as another crate would use it.
#![allow(dead_code)]

use dem_core::law::{plane_contact, SphereState, SurfaceContact};
use dem_core::{
    BodyEnergy, ContactHistory, ContactLaw, Error, ExternalBody, ForceSink, Particles, Vec3,
};

/// A fixed plane wall through `point` with unit `normal` pointing to the particle side,
/// using the world's law with R2 = 0 and one history per particle.
#[derive(Clone)]
pub struct PlaneBody {
    pub point: Vec3,
    pub normal: Vec3,
    pub history: Vec<ContactHistory>,
    pub last: Vec<Option<SurfaceContact>>,
    pub friction: f64,
    pub rolling: f64,
    pub viscous: f64,
    pub lost: f64,
}

impl PlaneBody {
    pub fn new(point: Vec3, normal: Vec3, n: usize) -> Self {
        Self {
            point,
            normal,
            history: vec![ContactHistory::default(); n],
            last: vec![None; n],
            friction: 0.0,
            rolling: 0.0,
            viscous: 0.0,
            lost: 0.0,
        }
    }
}

pub fn sphere(p: &Particles, i: usize) -> SphereState {
    SphereState {
        position: p.position[i],
        velocity: p.velocity[i],
        angular_velocity: p.angular_velocity[i],
        radius: p.radius[i],
        mass: p.mass[i],
    }
}

impl<L: ContactLaw> ExternalBody<L> for PlaneBody {
    fn add_forces(
        &mut self,
        particles: &Particles,
        law: &L,
        dt: f64,
        sink: &mut ForceSink<'_>,
    ) -> Result<(), Error> {
        for i in 0..particles.len() {
            let s = sphere(particles, i);
            let (c, lost) = plane_contact(
                law,
                &s,
                self.point,
                self.normal,
                Vec3::zeros(),
                &mut self.history[i],
                dt,
            );
            self.lost += lost;
            if let Some(c) = c {
                sink.add(i, c.force, c.torque)?;
                self.friction += c.output.friction_dissipation;
                self.rolling += c.output.rolling_dissipation;
                self.viscous += c.output.viscous_dissipation;
            }
            self.last[i] = c;
        }
        Ok(())
    }

    /// Stored energy needs the law: tests call [`PlaneBody::stored_energy`].
    fn energy(&self) -> BodyEnergy {
        BodyEnergy {
            stored_elastic: 0.0,
            dissipated: self.friction + self.rolling + self.viscous + self.lost,
            work_input: 0.0,
        }
    }
}

impl PlaneBody {
    /// Elastic energy stored in the wall contacts at the current positions.
    pub fn stored_energy<L: ContactLaw>(&self, law: &L, p: &Particles) -> f64 {
        (0..p.len())
            .map(|i| {
                let s = (p.position[i] - self.point).dot(&self.normal);
                let d = (p.radius[i] - s).max(0.0);
                if d == 0.0 && self.history[i].is_fresh() {
                    0.0
                } else {
                    law.stored_energy(p.radius[i], 0.0, d, &self.history[i])
                }
            })
            .sum()
    }
}

/// Adds a force `f(t)` at the centre of every listed particle and books its work
/// (force times mid-step displacement, the integrator's own rule).
pub struct LoadBody<F: FnMut(f64) -> Vec3> {
    pub particles: Vec<usize>,
    pub load: F,
    pub time: f64,
    pub current: Vec3,
}

impl<L: ContactLaw, F: FnMut(f64) -> Vec3> ExternalBody<L> for LoadBody<F> {
    fn add_forces(
        &mut self,
        _particles: &Particles,
        _law: &L,
        _dt: f64,
        sink: &mut ForceSink<'_>,
    ) -> Result<(), Error> {
        self.current = (self.load)(self.time);
        for &i in &self.particles {
            sink.add(i, self.current, Vec3::zeros())?;
        }
        Ok(())
    }
    fn after_integration(&mut self, _p: &Particles, dt: f64) -> Result<(), Error> {
        self.time += dt;
        Ok(())
    }
}
