//! Pour stage (at the start of a step): the poured particles that are due
//! enter, in order, each unless its place is taken by a particle already
//! there; then it and all after it wait for a later step (docs/DESIGN.md,
//! "Pouring"). An entering particle has no contact, so its force is its
//! weight and its torque zero, exactly what the force pass would give it; the
//! lists, built for fewer particles, are stale and rebuilt after the drift.
//! Its energy is added to the energy ceiling.

use crate::particles::Particle;
use crate::CpuBackend;
use dem_core::position::Position;
use dem_core::real::Real;
use nalgebra::Vector3;

impl<R: Real> CpuBackend<R> {
    /// Lets in the poured particles due by now; true if any entered.
    pub(crate) fn pour_due(&mut self) -> bool {
        let pour = &self.model.pour;
        let first = self.pour_next;
        let due = pour[first.min(pour.len())..]
            .iter()
            .take_while(|p| p.step <= self.steps)
            .count();
        if due == 0 {
            return false;
        }
        let entering = &pour[first..first + due];
        // Only particles near the entering ones can be in their way.
        let reach = entering
            .iter()
            .map(|p| p.particle.radius)
            .fold(0.0, f64::max)
            + self.max_radius;
        let (mut lo, mut hi) = (
            Vector3::repeat(f64::INFINITY),
            Vector3::repeat(f64::NEG_INFINITY),
        );
        for p in entering {
            lo = lo.inf(&p.particle.position);
            hi = hi.sup(&p.particle.position);
        }
        let (lo, hi) = (lo.add_scalar(-reach), hi.add_scalar(reach));
        let mut near: Vec<(Vector3<f64>, f64)> = self
            .particles
            .iter()
            .map(|p| (Vector3::from(p.pos.to_f64()), p.radius.to_f64()))
            .filter(|(x, _)| (0..3).all(|k| x[k] >= lo[k] && x[k] <= hi[k]))
            .collect();
        let mut entered = 0;
        for p in entering {
            let init = &p.particle;
            let taken = near.iter().any(|(x, r)| {
                let d = r + init.radius;
                (x - init.position).norm_squared() < d * d
            });
            if taken {
                break;
            }
            near.push((init.position, init.radius));
            let q = Particle::from_init(init, &self.shapes, self.voxel.to_f64());
            self.energy_ceiling += q.kinetic_energy(&self.shapes) + self.potential_energy(&q);
            self.force.push(self.laws.gravity * q.mass);
            self.torque.push(Vector3::zeros());
            if let Some(s) = &mut self.springs {
                s.push(Vec::new());
            }
            self.particles.push(q);
            entered += 1;
        }
        self.pour_next = first + entered;
        entered > 0
    }
}
