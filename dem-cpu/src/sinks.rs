//! Sinks stage: particles behind a sink plane leave the run; each is logged
//! as a discharge and its energy is taken off the energy ceiling.

use crate::particles::Particle;
use crate::CpuBackend;
use dem_core::backend::Discharge;
use dem_core::position::Position;
use dem_core::real::{vec_of, Real};
use nalgebra::Vector3;
use rayon::prelude::*;

impl<R: Real> CpuBackend<R> {
    /// Removes the particles behind a sink; true if any went.
    pub(crate) fn apply_sinks(&mut self) -> bool {
        if self.model.sinks.is_empty() {
            return false;
        }
        let sinks: Vec<(Vector3<R>, Vector3<R>)> = self
            .model
            .sinks
            .iter()
            .map(|s| (vec_of(s.point), vec_of(s.normal)))
            .collect();
        let behind = |p: &Particle<R>| {
            sinks
                .iter()
                .any(|(pt, n)| (p.pos.approx() - pt).dot(n) < R::zero())
        };
        if !self.pool.install(|| self.particles.par_iter().any(behind)) {
            return false;
        }
        let time = self.time();
        let mut keep = Vec::with_capacity(self.particles.len());
        for p in &self.particles {
            let gone = behind(p);
            if gone {
                self.discharges.push(Discharge {
                    time,
                    id: p.id,
                    mass: p.mass.to_f64(),
                });
                self.energy_ceiling -= p.kinetic_energy(&self.shapes) + self.potential_energy(p);
            }
            keep.push(!gone);
        }
        // This step's discharges in id order, whatever order the particles are in.
        let logged = self.discharges.len() - keep.iter().filter(|k| !**k).count();
        self.discharges[logged..].sort_unstable_by_key(|d| d.id);
        let mut k = keep.iter();
        self.particles.retain(|_| *k.next().unwrap());
        // Forces are recomputed for the survivors before they are used again.
        self.force.truncate(self.particles.len());
        self.torque.truncate(self.particles.len());
        if let Some(s) = &mut self.springs {
            let mut k = keep.iter();
            s.retain(|_| *k.next().unwrap());
        }
        true
    }
}
