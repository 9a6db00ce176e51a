//! When a run has nothing left to simulate before its end time: every
//! particle has left (the driver sees `Summary.particles == 0`), or nothing
//! moves any more ([`StillWatch`], the scene's `end_when_still`).

use crate::backend::{Backend, Fields};
use crate::model::{Model, StillRule};

/// Watches a run for "nothing moves any more". Ask it at the driver's output
/// times; it reads only the summary until the kinetic energy says that the
/// particles could all be still, and only then the velocities.
#[derive(Clone, Debug)]
pub struct StillWatch {
    rule: StillRule,
    /// Mass of all particles, those poured in later included, kg.
    mass: f64,
    /// All particles, those poured in later included.
    count: usize,
    /// Largest bounding radius, m: a spin w counts as the speed |w| r_max.
    max_radius: f64,
    /// Since when every particle has been still, s.
    since: Option<f64>,
}

impl StillWatch {
    /// A watch for `model` (with its particles), or `None` where the scene
    /// turns the rule off or it cannot apply.
    pub fn new(model: &Model) -> Option<Self> {
        Some(Self {
            rule: model.end_when_still?,
            mass: model.total_mass(),
            count: model.particle_count(),
            max_radius: model.max_radius(),
            since: None,
        })
    }

    pub fn rule(&self) -> &StillRule {
        &self.rule
    }

    /// Since when everything has been still (what a checkpoint keeps).
    pub fn since(&self) -> Option<f64> {
        self.since
    }

    /// Carries on from a checkpoint's `since`.
    pub fn resume(&mut self, since: Option<f64>) {
        self.since = since;
    }

    /// Whether nothing has moved for the rule's duration, as of now.
    pub fn still(&mut self, backend: &dyn Backend) -> bool {
        let s = backend.query(Fields::NONE).summary;
        // A pour still to come (or waiting for room) is something still to happen.
        let all_in = s.particles + s.discharged_count >= self.count;
        if s.particles == 0 || !all_in || s.time < self.rule.after || !self.all_slow(backend, &s) {
            self.since = None;
            return false;
        }
        let since = *self.since.get_or_insert(s.time);
        s.time - since >= self.rule.duration - 1e-12
    }

    fn all_slow(&self, backend: &dyn Backend, s: &crate::backend::Summary) -> bool {
        let v = self.rule.speed;
        // Kinetic energy at least half the mass times the mean square speed: with
        // more than this, some particle moves faster than v (no array read).
        let mass_left = self.mass - s.discharged_mass;
        if s.kinetic_energy > 0.5 * mass_left * v * v * (1.0 + 1e-9) {
            return false;
        }
        let state = backend.query(Fields {
            velocities: true,
            angular_velocities: true,
            ..Fields::NONE
        });
        let (v2, w2) = (v * v, (v / self.max_radius).powi(2));
        let square = |a: &[f64; 3]| a[0] * a[0] + a[1] * a[1] + a[2] * a[2];
        state.velocities.iter().all(|u| square(u) < v2)
            && state.angular_velocities.iter().all(|w| square(w) < w2)
    }
}
