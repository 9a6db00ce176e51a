//! Pair-once force evaluation (`CpuOptions::pairs_once`): each pair is
//! evaluated once, by a parallel pass over the pairs, into a buffer; then
//! each particle sums its row of the neighbour list in the same order as the
//! gather does, taking each pair's result from the buffer. The sums are the
//! same numbers in the same order, so the results are bitwise those of the
//! gather (tested) and still independent of the thread count. It trades
//! 83 bytes per listed pair and 4 per row entry (about 740 B of state per
//! sphere in a settled bed, against 244) for evaluating each contact once
//! instead of twice (1.5 times faster for spheres: docs/BENCHMARKS.md).
//! Stick-slip friction only: a Cundall-Strack scene runs the gather.

use crate::checks::Deepest;
use crate::contact_state::{Gathered, Laws};
use crate::forces::pair_contact;
use crate::neighbours::NeighbourList;
use crate::particles::Particle;
use crate::shapes::Shapes;
use crate::walls::add_walls;
use crate::walls::{Pass, Scratch};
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
    /// (owner, partner) of each slot, by index into the particle array.
    pairs: Vec<(u32, u32)>,
    /// For each entry of the neighbour list's rows, the slot of its pair, with
    /// `PARTNER_OWNS` set where the partner owns it: the sum finds a pair's
    /// result without searching.
    row_slots: Vec<u32>,
    results: Vec<PairResult<R>>,
    /// Each slot's separating axis from the last step (polyhedra; reset at a
    /// rebuild, which costs one full test per pair: rebuilds are rare).
    hints: Vec<SatHint>,
}

/// Marks a row entry whose pair is owned by the partner.
const PARTNER_OWNS: u32 = 1 << 31;

impl<R: Real> Default for PairBuffer<R> {
    fn default() -> Self {
        Self {
            pairs: Vec::new(),
            row_slots: Vec::new(),
            results: Vec::new(),
            hints: Vec::new(),
        }
    }
}

impl<R: Real> PairBuffer<R> {
    /// Bytes held (for the memory report).
    pub fn bytes(&self) -> usize {
        std::mem::size_of::<(u32, u32)>() * self.pairs.capacity()
            + 4 * self.row_slots.capacity()
            + std::mem::size_of::<PairResult<R>>() * self.results.capacity()
            + std::mem::size_of::<SatHint>() * self.hints.capacity()
    }

    /// Slots holding a separating axis from the last step (for the tests).
    pub fn hinted(&self) -> usize {
        self.hints.iter().filter(|h| **h != SatHint::None).count()
    }

    /// Lays out the slots after a list rebuild.
    pub fn rebuild(&mut self, particles: &[Particle<R>], lists: &NeighbourList<R>) {
        let n = particles.len();
        let owned = |i: usize, j: u32| particles[i].id < particles[j as usize].id;
        let mut start = Vec::with_capacity(n + 1);
        start.push(0u32);
        self.pairs.clear();
        for i in 0..n {
            let row = lists.particles.of(i);
            self.pairs
                .extend(row.iter().filter(|&&j| owned(i, j)).map(|&j| (i as u32, j)));
            start.push(self.pairs.len() as u32);
        }
        assert!(
            self.pairs.len() < PARTNER_OWNS as usize,
            "fewer than 2^31 listed pairs"
        );
        let pairs = &self.pairs;
        // Freed first: a large run never holds the old and the new.
        self.row_slots = Vec::new();
        self.row_slots = (0..n)
            .into_par_iter()
            .flat_map_iter(|i| {
                let mut own = start[i];
                let start = &start;
                lists.particles.of(i).iter().map(move |&j| {
                    if owned(i, j) {
                        own += 1;
                        own - 1
                    } else {
                        // The partner's slot for this pair, in the partner's range.
                        let (from, to) = (start[j as usize], start[j as usize + 1]);
                        let k = (from..to)
                            .find(|&k| pairs[k as usize].1 as usize == i)
                            .expect("a listed pair has a slot");
                        k | PARTNER_OWNS
                    }
                })
            })
            .collect();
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
            .fold(
                || (0, Deepest::NONE),
                |(contacts, mut deepest), ((slot, hint), &(i, j))| {
                    let (a, b) = (&particles[i as usize], &particles[j as usize]);
                    let Some((f, overlap)) = pair_contact(a, b, laws, shapes, None, Some(hint))
                    else {
                        slot.touching = false;
                        return (contacts, deepest);
                    };
                    *slot = PairResult {
                        touching: true,
                        force_on_a: f.force_on_a,
                        torque_on_a: f.torque_on_a,
                        torque_on_b: f.torque_on_b,
                    };
                    deepest.raise(overlap, a.radius.min(b.radius), a.id, Some(b.id), 0);
                    (contacts + 1, deepest)
                },
            )
            .reduce(|| (0, Deepest::NONE), |x, y| (x.0 + y.0, x.1.max(y.1)))
    }

    /// Pass 2 for particle i: gravity, then its row in order, then its walls,
    /// exactly as `forces::gather` adds them.
    pub fn sum(
        &self,
        i: usize,
        particles: &[Particle<R>],
        lists: &NeighbourList<R>,
        pass: &Pass<R>,
        scratch: &mut Scratch<R>,
    ) -> Gathered<R> {
        let laws = pass.laws;
        let me = &particles[i];
        let mut sum = Gathered {
            force: laws.gravity * me.mass,
            torque: Vector3::zeros(),
            contacts: 0,
            deepest: Deepest::NONE,
        };
        let row = lists.particles.start[i] as usize..lists.particles.start[i + 1] as usize;
        for &slot in &self.row_slots[row] {
            let r = &self.results[(slot & !PARTNER_OWNS) as usize];
            if !r.touching {
                continue;
            }
            if slot & PARTNER_OWNS == 0 {
                sum.force += r.force_on_a;
                sum.torque += r.torque_on_a;
            } else {
                sum.force -= r.force_on_a;
                sum.torque += r.torque_on_b;
            }
        }
        // Pair contacts and the deepest pair overlap come from `evaluate`.
        add_walls(&mut sum, me, lists.walls.of(i), pass, None, scratch);
        sum
    }
}

impl<R: Real> PairBuffer<R> {
    /// The touching pairs of the last evaluation: the owner's index (body a,
    /// the lower id), the partner's, and the force on the owner.
    pub fn touching(&self) -> impl Iterator<Item = (u32, u32, Vector3<R>)> + '_ {
        self.pairs
            .iter()
            .zip(&self.results)
            .filter(|(_, r)| r.touching)
            .map(|(&(i, j), r)| (i, j, r.force_on_a))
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
