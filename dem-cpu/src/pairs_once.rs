//! Pair-once force evaluation (`CpuOptions::pairs_once`): each pair is
//! evaluated once, by a parallel pass over the pairs, into a buffer; then
//! each particle sums its row of the neighbour list in the same order as the
//! gather does, taking each pair's result from the buffer. The sums are the
//! same numbers in the same order, so the results are bitwise those of the
//! gather (tested) and still independent of the thread count. It trades
//! 80 bytes per listed pair (513 to 719 B of state per sphere, against 240)
//! for evaluating each contact once instead of twice (about 20 % faster).
//! Stick-slip friction only: a Cundall-Strack scene runs the gather.

use crate::checks::Deepest;
use crate::forces::{pair_contact, Gathered, Laws, Scratch};
use crate::neighbours::NeighbourList;
use crate::particles::Particle;
use crate::shapes::Shapes;
use crate::walls::add_walls;
use crate::walls::Walls;
use dem_core::physics::polyhedron_contact::SatHint;
use dem_core::real::Real;
use nalgebra::Vector3;
use rayon::prelude::*;

/// What one pair does to its two particles (a is the lower id).
#[derive(Clone, Copy, Debug)]
pub struct PairResult<R: Real> {
    pub touching: bool,
    pub force_on_a: Vector3<R>,
    pub torque_on_a: Vector3<R>,
    pub torque_on_b: Vector3<R>,
}

impl<R: Real> Default for PairResult<R> {
    fn default() -> Self {
        Self {
            touching: false,
            force_on_a: Vector3::zeros(),
            torque_on_a: Vector3::zeros(),
            torque_on_b: Vector3::zeros(),
        }
    }
}

/// One slot per listed pair, grouped by the particle that owns it (the one
/// with the lower id) in the order of that particle's row.
#[derive(Clone, Debug)]
pub struct PairBuffer<R: Real> {
    /// Slots of particle i: `start[i]..start[i + 1]`.
    start: Vec<u32>,
    /// (owner, partner) of each slot, by index into the particle array.
    pairs: Vec<(u32, u32)>,
    results: Vec<PairResult<R>>,
    /// Each slot's separating axis from the last step (polyhedra; reset at a
    /// rebuild, which costs one full test per pair: rebuilds are rare).
    hints: Vec<SatHint>,
}

impl<R: Real> Default for PairBuffer<R> {
    fn default() -> Self {
        Self {
            start: Vec::new(),
            pairs: Vec::new(),
            results: Vec::new(),
            hints: Vec::new(),
        }
    }
}

impl<R: Real> PairBuffer<R> {
    /// Bytes held (for the memory report).
    pub fn bytes(&self) -> usize {
        4 * self.start.capacity()
            + std::mem::size_of::<(u32, u32)>() * self.pairs.capacity()
            + std::mem::size_of::<PairResult<R>>() * self.results.capacity()
            + std::mem::size_of::<SatHint>() * self.hints.capacity()
    }

    /// Slots holding a separating axis from the last step (for the tests).
    pub fn hinted(&self) -> usize {
        self.hints.iter().filter(|h| **h != SatHint::None).count()
    }

    /// Lays out the slots after a list rebuild.
    pub fn rebuild(&mut self, particles: &[Particle<R>], lists: &NeighbourList<R>) {
        self.start.clear();
        self.pairs.clear();
        self.start.push(0);
        for (i, me) in particles.iter().enumerate() {
            for &j in lists.particles.of(i) {
                if me.id < particles[j as usize].id {
                    self.pairs.push((i as u32, j));
                }
            }
            self.start.push(self.pairs.len() as u32);
        }
        self.results.resize(self.pairs.len(), PairResult::default());
        self.hints.clear();
        self.hints.resize(self.pairs.len(), SatHint::None);
    }

    /// Pass 1: every pair once. Returns the pair contacts and the deepest overlap.
    pub fn evaluate(
        &mut self,
        particles: &[Particle<R>],
        laws: &Laws<R>,
        shapes: &Shapes<R>,
    ) -> (usize, Deepest) {
        self.results
            .par_iter_mut()
            .zip(self.hints.par_iter_mut())
            .zip(self.pairs.par_iter())
            .map(|((slot, hint), &(i, j))| {
                let (a, b) = (&particles[i as usize], &particles[j as usize]);
                let Some((f, deepest)) = pair_contact(a, b, laws, shapes, None, Some(hint)) else {
                    slot.touching = false;
                    return (0, Deepest::NONE);
                };
                *slot = PairResult {
                    touching: true,
                    force_on_a: f.force_on_a,
                    torque_on_a: f.torque_on_a,
                    torque_on_b: f.torque_on_b,
                };
                (1, deepest)
            })
            .reduce(|| (0, Deepest::NONE), |x, y| (x.0 + y.0, x.1.max(y.1)))
    }

    /// Pass 2 for particle i: gravity, then its row in order, then its walls,
    /// exactly as `forces::gather` adds them.
    #[allow(clippy::too_many_arguments)]
    pub fn sum(
        &self,
        i: usize,
        particles: &[Particle<R>],
        lists: &NeighbourList<R>,
        walls: &Walls<R>,
        laws: &Laws<R>,
        shapes: &Shapes<R>,
        time: f64,
        scratch: &mut Scratch<R>,
    ) -> Gathered<R> {
        let me = &particles[i];
        let mut sum = Gathered {
            force: laws.gravity * me.mass,
            torque: Vector3::zeros(),
            contacts: 0,
            deepest: Deepest::NONE,
        };
        let mut own = self.start[i] as usize;
        for &j in lists.particles.of(i) {
            let other = &particles[j as usize];
            if me.id < other.id {
                let r = &self.results[own];
                own += 1;
                if r.touching {
                    sum.force += r.force_on_a;
                    sum.torque += r.torque_on_a;
                }
            } else {
                // The partner owns the pair: find it among the partner's slots.
                let from = self.start[j as usize] as usize;
                let to = self.start[j as usize + 1] as usize;
                let k = from
                    + self.pairs[from..to]
                        .iter()
                        .position(|&(_, p)| p as usize == i)
                        .expect("a listed pair has a slot");
                let r = &self.results[k];
                if r.touching {
                    sum.force -= r.force_on_a;
                    sum.torque += r.torque_on_b;
                }
            }
        }
        // Pair contacts and the deepest pair overlap come from `evaluate`.
        add_walls(
            &mut sum,
            me,
            lists.walls.of(i),
            walls,
            laws,
            shapes,
            time,
            None,
            scratch,
        );
        sum
    }
}

impl<R: Real> crate::CpuBackend<R> {
    /// Listed pairs that hold last step's separating axis (pair-once mode;
    /// 0 otherwise): how the tests see that the hints are in use.
    #[doc(hidden)]
    pub fn separating_axes_held(&self) -> usize {
        self.pairs.as_ref().map_or(0, PairBuffer::hinted)
    }
}
