//! Force stage: each particle gathers the forces of its own contacts (no
//! atomics, no locks), so the result is the same bits for any thread count.
//! A pair is always evaluated with the lower id as body `a`, so its two
//! particles compute exactly opposite forces and the same spring history.

use crate::checks::Deepest;
use crate::contact_state::{Gathered, Laws, SpringKey, SpringSwap, Springs};
use crate::neighbours::NeighbourList;
use crate::particles::Particle;
use crate::shapes::Shapes;
use crate::walls::add_walls;
use crate::walls::{Pass, Scratch};
use crate::CpuBackend;
use dem_core::physics::contact_law::{
    contact_force, effective_mass, normal_contact_force, sphere_sphere, ContactForce,
    ContactGeometry,
};
use dem_core::physics::narrow_phase::{contact, contact_hinted};
use dem_core::physics::polyhedron_contact::SatHint;
use dem_core::position::Position;
use dem_core::real::Real;
use nalgebra::Vector3;
use rayon::prelude::*;

/// Sums the forces and torques on particle `i` at `time`.
#[inline]
pub fn gather<R: Real>(
    i: usize,
    particles: &[Particle<R>],
    lists: &NeighbourList<R>,
    pass: &Pass<R>,
    mut springs: Option<&mut Springs<R>>,
    scratch: &mut Scratch<R>,
) -> Gathered<R> {
    let (laws, shapes) = (pass.laws, pass.shapes);
    let me = &particles[i];
    let mut swap = springs.as_deref_mut().map(SpringSwap::take);
    let mut sum = Gathered {
        force: laws.gravity * me.mass,
        torque: Vector3::zeros(),
        contacts: 0,
        deepest: Deepest::NONE,
    };
    scratch.pairs.clear();

    for &j in lists.particles.of(i) {
        let other = &particles[j as usize];
        // Canonical order: the lower id is body a.
        let (a, b, mine) = if me.id < other.id {
            (me, other, true)
        } else {
            (other, me, false)
        };
        let spring = swap.as_mut().map(|w| (w, other.id as u64));
        let Some((f, overlap)) = pair_contact(a, b, laws, shapes, spring, None) else {
            continue;
        };
        if mine {
            sum.force += f.force_on_a;
            sum.torque += f.torque_on_a;
            sum.contacts += 1;
            let r_min = a.radius.min(b.radius);
            sum.deepest.raise(overlap, r_min, a.id, Some(b.id), 0);
            if scratch.record_pairs {
                scratch.pairs.push((j, f.force_on_a));
            }
        } else {
            sum.force -= f.force_on_a;
            sum.torque += f.torque_on_b;
        }
    }

    add_walls(
        &mut sum,
        me,
        lists.walls.of(i),
        pass,
        swap.as_mut(),
        scratch,
    );
    if let (Some(s), Some(w)) = (springs, swap) {
        *s = w.new;
    }
    sum
}

/// The contact of two particles, `a` the lower id, if they touch: its force and
/// its overlap, found in the frame of `Position::pair_frame` (in f32 `a` at
/// the origin and `b` at the relative vector, dem-core `position`). The one
/// place a particle pair is
/// evaluated, by the gather and by the pair-once pass alike. `spring` is the
/// pair's spring store and key (Cundall-Strack only), looked up only on contact;
/// `hint` the pair's separating axis from the last step (pair-once mode).
#[inline(always)]
pub fn pair_contact<R: Real>(
    a: &Particle<R>,
    b: &Particle<R>,
    laws: &Laws<R>,
    shapes: &Shapes<R>,
    spring: Option<(&mut SpringSwap<R>, SpringKey)>,
    hint: Option<&mut SatHint>,
) -> Option<(ContactForce<R>, R)> {
    // f64 reads the positions in place (a copy per pair cost 1 % of a sphere step).
    let frame;
    let (at_a, at_b) = match (a.pos.as_vector(), b.pos.as_vector()) {
        (Some(x), Some(y)) => (x, y),
        _ => {
            frame = a.pos.pair_frame(&b.pos);
            (&frame.0, &frame.1)
        }
    };
    // Spheres straight to their rule: the hot loop of a sphere scene stays small.
    let geo = if a.is_sphere() && b.is_sphere() {
        sphere_sphere(at_a, a.radius, at_b, b.radius)?
    } else {
        shaped_contact(a, b, (at_a, at_b), shapes, hint)?
    };
    let m_eff = effective_mass(a.mass, Some(b.mass));
    let law = laws.resolve(laws.pair(a.material, b.material), m_eff);
    let f = if laws.torque_free {
        normal_contact_force(&geo, &a.vel, Some(&b.vel), &law)
    } else {
        let spring = spring.map(|(w, key)| w.slot(key));
        contact_force(
            &geo,
            &a.body_at(*at_a),
            Some(&b.body_at(*at_b)),
            m_eff,
            &law,
            spring,
        )
    };
    Some((f, geo.overlap))
}

/// The contact of two particles of which at least one is a polyhedron, by the
/// narrow phase, their centres at `centres` (`pair_contact`'s frame). Kept out
/// of line so that the sphere path's loop stays small.
#[inline(never)]
fn shaped_contact<R: Real>(
    a: &Particle<R>,
    b: &Particle<R>,
    centres: (&Vector3<R>, &Vector3<R>),
    shapes: &Shapes<R>,
    hint: Option<&mut SatHint>,
) -> Option<ContactGeometry<R>> {
    let (sa, sb) = (a.solid(shapes), b.solid(shapes));
    let (at_a, at_b) = ((centres.0, &a.orient), (centres.1, &b.orient));
    match hint {
        Some(hint) => contact_hinted(sa, at_a, sb, at_b, hint),
        None => contact(sa, at_a, sb, at_b),
    }
    .map(|m| m.geometry())
}

impl<R: Real> CpuBackend<R> {
    pub(crate) fn compute_forces(&mut self) {
        if self.pairs.is_some() {
            return self.compute_forces_pairs_once();
        }
        let time = self.time();
        self.walls.place(time);
        let (particles, lists) = (&self.particles, &self.lists);
        let pass = Pass {
            walls: &self.walls,
            laws: &self.laws,
            shapes: &self.shapes,
            time,
        };
        let gather = |scratch: &mut Scratch<R>, i, springs: Option<&mut Springs<R>>| {
            gather(i, particles, lists, &pass, springs, scratch)
        };
        let forces = self.force.par_iter_mut().zip(self.torque.par_iter_mut());
        let springs = self.springs.as_mut();
        let (contacts, deepest) = self.pool.install(|| match &mut self.wall_hits {
            // Without wall loads the pass zips no slot: not even a `None` each.
            None => each_particle(forces, springs, |scratch, i, (f, t), s| {
                let g = gather(scratch, i, s);
                (*f, *t) = (g.force, g.torque);
                (g.contacts as usize, g.deepest)
            }),
            Some(slots) => {
                slots.resize_with(particles.len(), Vec::new);
                let outputs = forces.zip(slots.par_iter_mut());
                match &mut self.pair_hits {
                    None => each_particle(outputs, springs, |scratch, i, ((f, t), h), s| {
                        let g = gather(scratch, i, s);
                        (*f, *t) = (g.force, g.torque);
                        std::mem::swap(h, &mut scratch.hits);
                        (g.contacts as usize, g.deepest)
                    }),
                    // Fields: the pair contacts too.
                    Some(pair_slots) => {
                        pair_slots.resize_with(particles.len(), Vec::new);
                        let outputs = outputs.zip(pair_slots.par_iter_mut());
                        each_particle(outputs, springs, |scratch, i, (((f, t), h), p), s| {
                            scratch.record_pairs = true;
                            let g = gather(scratch, i, s);
                            (*f, *t) = (g.force, g.torque);
                            std::mem::swap(h, &mut scratch.hits);
                            std::mem::swap(p, &mut scratch.pairs);
                            (g.contacts as usize, g.deepest)
                        })
                    }
                }
            }
        });
        self.contacts = contacts;
        self.deepest = deepest;
    }

    /// The force stage in pair-once mode: every pair once, then each particle's sum.
    pub(crate) fn compute_forces_pairs_once(&mut self) {
        let time = self.time();
        self.walls.place(time);
        let pairs = self.pairs.as_mut().expect("pair-once mode");
        let (particles, lists, laws, shapes) =
            (&self.particles, &self.lists, &self.laws, &self.shapes);
        let (pair_contacts, pair_deepest) = self
            .pool
            .install(|| pairs.evaluate(particles, laws, shapes));
        let pairs = &*pairs;
        let pass = Pass {
            walls: &self.walls,
            laws,
            shapes,
            time,
        };
        let sum = |scratch: &mut Scratch<R>, i| pairs.sum(i, particles, lists, &pass, scratch);
        let forces = self.force.par_iter_mut().zip(self.torque.par_iter_mut());
        let (wall_contacts, wall_deepest) = self.pool.install(|| match &mut self.wall_hits {
            None => each_particle(forces, None, |scratch, i, (f, t), _| {
                let g = sum(scratch, i);
                (*f, *t) = (g.force, g.torque);
                (g.contacts as usize, g.deepest)
            }),
            Some(slots) => {
                slots.resize_with(particles.len(), Vec::new);
                let outputs = forces.zip(slots.par_iter_mut());
                each_particle(outputs, None, |scratch, i, ((f, t), h), _| {
                    let g = sum(scratch, i);
                    (*f, *t) = (g.force, g.torque);
                    std::mem::swap(h, &mut scratch.hits);
                    (g.contacts as usize, g.deepest)
                })
            }
        });
        self.contacts = pair_contacts + wall_contacts;
        self.deepest = pair_deepest.max(wall_deepest);
    }
}

/// Runs `body` for each particle i in parallel with its output `O` (its
/// force and torque, and its wall-contact list when the wall loads are
/// recorded) and its springs, if the law has them, on a worker's scratch;
/// sums the contacts and keeps the deepest.
fn each_particle<R: Real, O: Send>(
    outputs: impl IndexedParallelIterator<Item = O>,
    springs: Option<&mut Vec<Springs<R>>>,
    body: impl Fn(&mut Scratch<R>, usize, O, Option<&mut Springs<R>>) -> (usize, Deepest) + Sync + Send,
) -> (usize, Deepest) {
    let combine = |a: (usize, Deepest), b: (usize, Deepest)| (a.0 + b.0, a.1.max(b.1));
    let none = || (0usize, Deepest::NONE);
    match springs {
        Some(springs) => outputs
            .zip(springs.par_iter_mut())
            .enumerate()
            .map_init(Scratch::default, |scratch, (i, (o, s))| {
                body(scratch, i, o, Some(s))
            })
            .reduce(none, combine),
        None => outputs
            .enumerate()
            .map_init(Scratch::default, |scratch, (i, o)| {
                body(scratch, i, o, None)
            })
            .reduce(none, combine),
    }
}
