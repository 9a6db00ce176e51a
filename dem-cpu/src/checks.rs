//! Checks stage: runaway numerics stop the run with a message that says what
//! to change: a non-finite state (caught in the integrate stage), an overlap
//! beyond the scene's bound (the deepest contact of the force stage), and
//! mechanical energy above its ceiling (every `ENERGY_CHECK_EVERY` steps),
//! and the guards the second half kick found tripped (a particle outside the
//! domain, one faster than the scene's energy allows), which stop the run or,
//! with `limits.on_breach: Warn`, are recorded once per kind.

use crate::integrate::Breaches;
use crate::particles::Particle;
use crate::CpuBackend;
use dem_core::backend::check_energy;
use dem_core::error::{Guard, Partner, RunError, RunWarning};
use dem_core::position::Position;
use dem_core::real::Real;
use dem_core::scene::OnBreach;

/// The deepest overlap seen, relative to the smaller radius.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Deepest {
    pub ratio: f64,
    /// Particle ids; `b` is `None` for a wall, with the wall element.
    pub a: u32,
    pub b: Option<u32>,
    pub element: u32,
}

impl Deepest {
    pub const NONE: Deepest = Deepest {
        ratio: 0.0,
        a: u32::MAX,
        b: None,
        element: 0,
    };

    /// The deeper of two, ties to the lower id: independent of evaluation order.
    pub fn max(self, other: Deepest) -> Deepest {
        if other.ratio > self.ratio || (other.ratio == self.ratio && other.a < self.a) {
            other
        } else {
            self
        }
    }

    /// Raises this to a contact's overlap relative to its smaller radius if
    /// that is deeper: `max` of the contact's ratio, with the division paid only
    /// by a contact that may win. The product test skips only ratios that are
    /// surely lower: its margin of 4 epsilon of `R` exceeds the roundings of the
    /// ratio and of the two products.
    #[inline(always)]
    pub fn raise<R: Real>(&mut self, overlap: R, r_min: R, a: u32, b: Option<u32>, element: u32) {
        let margin = 1.0 + 4.0 * R::default_epsilon().to_f64();
        if overlap.to_f64() * margin < self.ratio * r_min.to_f64() {
            return;
        }
        *self = self.max(Deepest {
            ratio: (overlap / r_min).to_f64(),
            a,
            b,
            element,
        });
    }
}

impl<R: Real> CpuBackend<R> {
    pub(crate) fn mechanical_energy(&self) -> f64 {
        // Sequential sum: the same bits for any thread count.
        self.particles
            .iter()
            .map(|p| p.kinetic_energy(&self.shapes) + self.potential_energy(p))
            .sum()
    }

    pub(crate) fn potential_energy(&self, p: &Particle<R>) -> f64 {
        -(p.mass * self.laws.gravity.dot(&p.pos.approx())).to_f64()
    }

    pub(crate) fn non_finite(&self, id: u32) -> RunError {
        RunError::non_finite(self.time(), self.steps, id, self.model.time_step)
    }

    /// The guards' breaches of this step: an error to stop on, or a warning kept once.
    pub(crate) fn check_guards(&mut self, b: &Breaches) -> Result<(), RunError> {
        for (guard, id) in [(Guard::LeftDomain, b.outside), (Guard::TooFast, b.fast)] {
            if id == u32::MAX {
                continue;
            }
            let p = self
                .particles
                .iter()
                .find(|p| p.id == id)
                .expect("a particle of this run");
            let (time, step) = (self.time(), self.steps);
            let e = match guard {
                Guard::LeftDomain => {
                    RunError::left_domain(&self.model, time, step, id, p.pos.to_f64())
                }
                Guard::TooFast => RunError::too_fast(
                    &self.model,
                    time,
                    step,
                    id,
                    p.vel.norm().to_f64(),
                    p.mass.to_f64(),
                ),
            };
            match self.model.guards.on_breach {
                OnBreach::Stop => return Err(e),
                OnBreach::Warn => {
                    if !self.warnings.iter().any(|w| w.guard == guard) {
                        self.warnings.push(RunWarning::of(guard, e));
                    }
                }
            }
        }
        Ok(())
    }

    pub(crate) fn check_overlap(&mut self) -> Result<(), RunError> {
        let d = self.deepest;
        self.peak_overlap = self.peak_overlap.max(d.ratio);
        if d.ratio <= self.model.limits.max_overlap {
            return Ok(());
        }
        let partner = match d.b {
            Some(b) => Partner::Particle(b),
            None => Partner::Wall(
                self.model.walls[self.walls.wall_of[d.element as usize] as usize]
                    .name
                    .clone(),
            ),
        };
        Err(RunError::overlap(
            self.time(),
            self.steps,
            d.a,
            &partner,
            d.ratio,
            self.model.limits.max_overlap,
            self.model.time_step,
        ))
    }

    pub(crate) fn check_energy(&self) -> Result<(), RunError> {
        check_energy(
            self.mechanical_energy(),
            self.energy_ceiling,
            self.energy_scale,
            &self.model,
            self.steps,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::Deepest;

    /// `raise` must pick exactly what `max` of every contact's ratio picks,
    /// ties (to the lower id) and near-ties included, in f64 and f32.
    fn raise_matches_max<R: dem_core::real::Real>() {
        let mut rng = dem_core::rng::SplitMix64::new(12345);
        let mut next = || rng.uniform();
        let (mut raised, mut exact) = (Deepest::NONE, Deepest::NONE);
        for k in 0..20_000u32 {
            let r_min = R::of(0.003 + 0.002 * next());
            // Overlaps clustered on a few values so that ratios tie and nearly tie.
            let overlap =
                R::of((1e-5 * (1.0 + (k % 7) as f64)).min(next() * 1e-4)) * r_min / R::of(0.004);
            let id = 1000 - (k % 1000);
            raised.raise(overlap, r_min, id, Some(id + 1), 0);
            exact = exact.max(Deepest {
                ratio: (overlap / r_min).to_f64(),
                a: id,
                b: Some(id + 1),
                element: 0,
            });
            assert_eq!(raised, exact, "contact {k}");
        }
    }

    #[test]
    fn raise_keeps_the_deepest_exactly_as_max_does() {
        raise_matches_max::<f64>();
        raise_matches_max::<f32>();
    }
}
