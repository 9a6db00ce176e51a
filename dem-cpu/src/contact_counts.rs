//! Each particle's contact count, for `query` with `Fields::contacts`: not
//! kept by the force stage (which counts each pair once, for the summary),
//! but found again when asked, from the same neighbour lists with the same
//! contact functions the force stage calls (`pair_contact`, `add_walls`), so
//! that a run that never asks pays nothing and the count is the force pass's.

use crate::checks::Deepest;
use crate::contact_state::{Gathered, SpringSwap};
use crate::forces::pair_contact;
use crate::walls::add_walls;
use crate::walls::{Pass, Scratch};
use crate::CpuBackend;
use dem_core::real::Real;
use nalgebra::Vector3;
use rayon::prelude::*;

impl<R: Real> CpuBackend<R> {
    /// Per particle, in the backend's order: its particle contacts (each pair
    /// counted at both particles) plus its wall contacts, at the positions and
    /// time of the last force evaluation.
    pub(crate) fn contact_counts(&self) -> Vec<u32> {
        let (particles, lists, laws, shapes) =
            (&self.particles, &self.lists, &self.laws, &self.shapes);
        let pass = Pass {
            walls: &self.walls,
            laws,
            shapes,
            time: self.time(),
        };
        self.pool.install(|| {
            (0..particles.len())
                .into_par_iter()
                .map_init(Scratch::default, |scratch, i| {
                    let me = &particles[i];
                    // Cundall-Strack contacts need a spring to evaluate: a
                    // throwaway one from zero (the count does not depend on it).
                    let mut none = Vec::new();
                    let mut swap = laws.has_springs().then(|| SpringSwap::take(&mut none));
                    let pairs = lists
                        .particles
                        .of(i)
                        .iter()
                        .filter(|&&j| {
                            let other = &particles[j as usize];
                            // The force pass's order: the lower id is body a.
                            let (a, b) = if me.id < other.id {
                                (me, other)
                            } else {
                                (other, me)
                            };
                            let spring = swap.as_mut().map(|w| (w, other.id as u64));
                            pair_contact(a, b, laws, shapes, spring, None).is_some()
                        })
                        .count() as u32;
                    let mut sum = Gathered {
                        force: Vector3::zeros(),
                        torque: Vector3::zeros(),
                        contacts: 0,
                        deepest: Deepest::NONE,
                    };
                    add_walls(
                        &mut sum,
                        me,
                        lists.walls.of(i),
                        &pass,
                        swap.as_mut(),
                        scratch,
                    );
                    pairs + sum.contacts
                })
                .collect()
        })
    }
}
