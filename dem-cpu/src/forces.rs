//! Force stage: each particle gathers the forces of its own contacts (no
//! atomics, no locks), so the result is the same bits for any thread count.
//! A pair is always evaluated with the lower id as body `a`, so its two
//! particles compute exactly opposite forces and the same spring history.

use crate::neighbors::NeighborList;
use crate::particles::Particle;
use crate::shapes::Shapes;
use crate::walls::{WallTouch, Walls};
use dem_core::contact_law::{
    contact_force, effective_mass, sphere_sphere, ContactForce, ContactGeometry, ContactLaw,
    TangentialLaw, TangentialModel,
};
use dem_core::material::{MaterialTable, PairCoefficients, PairStiffness};
use dem_core::polyhedron_contact::Manifold;
use dem_core::real::Real;
use nalgebra::Vector3;

/// Key of a spring in a particle's history: the partner's id, or a wall element.
pub type SpringKey = u64;
const WALL_KEY: u64 = 1 << 63;

/// Tangential springs of one particle's contacts, from the last step.
pub type Springs<R> = Vec<(SpringKey, Vector3<R>)>;

/// Pair coefficients in the backend's type, with K_n = fixed + per_mass * m_eff.
#[derive(Clone, Copy, Debug)]
pub struct PairLaw<R: Real> {
    kn_fixed: R,
    kn_per_mass: R,
    two_zeta: R,
    friction: R,
    rolling_friction: R,
}

impl<R: Real> PairLaw<R> {
    fn new(c: &PairCoefficients, rolling: bool) -> Self {
        let (fixed, per_mass) = match c.stiffness {
            PairStiffness::Fixed(k) => (k, 0.0),
            PairStiffness::PerEffectiveMass(f) => (0.0, f),
        };
        Self {
            kn_fixed: R::of(fixed),
            kn_per_mass: R::of(per_mass),
            two_zeta: R::of(2.0 * c.damping_ratio),
            friction: R::of(c.friction),
            rolling_friction: R::of(if rolling { c.rolling_friction } else { 0.0 }),
        }
    }
}

/// All coefficients of the force law for one scene.
#[derive(Clone, Debug)]
pub struct Laws<R: Real> {
    materials: usize,
    pairs: Vec<PairLaw<R>>,
    walls: Vec<PairLaw<R>>,
    tangential: TangentialModel,
    dt: R,
    inv_dt: R,
    pub gravity: Vector3<R>,
}

impl<R: Real> Laws<R> {
    pub fn new(
        table: &MaterialTable,
        tangential: TangentialModel,
        rolling: bool,
        dt: f64,
        gravity: Vector3<R>,
    ) -> Self {
        let n = table.len();
        let mut pairs = Vec::with_capacity(n * n);
        for a in 0..n {
            for b in 0..n {
                pairs.push(PairLaw::new(table.pair(a, b), rolling));
            }
        }
        Self {
            materials: n,
            pairs,
            walls: (0..n)
                .map(|a| PairLaw::new(table.wall(a), rolling))
                .collect(),
            tangential,
            dt: R::of(dt),
            inv_dt: R::of(1.0 / dt),
            gravity,
        }
    }

    pub fn has_springs(&self) -> bool {
        matches!(self.tangential, TangentialModel::CundallStrack { .. })
    }

    /// Coefficients of a particle-particle pair of these materials.
    #[inline(always)]
    pub fn pair(&self, a: u16, b: u16) -> &PairLaw<R> {
        &self.pairs[a as usize * self.materials + b as usize]
    }

    #[inline(always)]
    pub fn resolve(&self, p: &PairLaw<R>, m_eff: R) -> ContactLaw<R> {
        let kn = p.kn_fixed + p.kn_per_mass * m_eff;
        let cn = p.two_zeta * (kn * m_eff).sqrt();
        let tangential = match self.tangential {
            TangentialModel::StickSlip => TangentialLaw::StickSlip,
            TangentialModel::CundallStrack {
                stiffness_ratio,
                damping_ratio,
            } => TangentialLaw::CundallStrack {
                kt: kn * R::of(stiffness_ratio),
                ct: cn * R::of(damping_ratio),
            },
        };
        ContactLaw {
            kn,
            cn,
            friction: p.friction,
            tangential,
            rolling_friction: p.rolling_friction,
            dt: self.dt,
            inv_dt: self.inv_dt,
        }
    }
}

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
}

/// What the force stage found for one particle.
#[derive(Clone, Copy, Debug)]
pub struct Gathered<R: Real> {
    pub force: Vector3<R>,
    pub torque: Vector3<R>,
    /// Contacts counted once: pairs where this particle is `a`, plus walls.
    pub contacts: u32,
    pub deepest: Deepest,
}

/// A particle's springs while its force is summed: those of the last step,
/// and this step's as they are built (written back at the end).
pub struct SpringSwap<R: Real> {
    old: Springs<R>,
    new: Springs<R>,
}

impl<R: Real> SpringSwap<R> {
    fn take(springs: &mut Springs<R>) -> Self {
        let old = std::mem::take(springs);
        let new = Vec::with_capacity(old.len() + 2);
        Self { old, new }
    }

    /// The spring of contact `key`: last step's, or a new one at zero.
    fn slot(&mut self, key: SpringKey) -> &mut Vector3<R> {
        let xi = self
            .old
            .iter()
            .find(|(k, _)| *k == key)
            .map_or(Vector3::zeros(), |s| s.1);
        self.new.push((key, xi));
        &mut self.new.last_mut().expect("just pushed").1
    }
}

/// Reusable buffers of one worker thread's wall contacts.
pub struct Scratch<R: Real> {
    touches: Vec<WallTouch<R>>,
    /// A polyhedron's wall contacts: first element and the merged manifold.
    manifolds: Vec<(u32, Manifold<R>)>,
}

impl<R: Real> Default for Scratch<R> {
    fn default() -> Self {
        Self {
            touches: Vec::new(),
            manifolds: Vec::new(),
        }
    }
}

/// Sums the forces and torques on particle `i` at `time`.
#[allow(clippy::too_many_arguments)]
#[inline]
pub fn gather<R: Real>(
    i: usize,
    particles: &[Particle<R>],
    lists: &NeighborList<R>,
    walls: &Walls<R>,
    laws: &Laws<R>,
    shapes: &Shapes<R>,
    time: f64,
    mut springs: Option<&mut Springs<R>>,
    scratch: &mut Scratch<R>,
) -> Gathered<R> {
    let me = &particles[i];
    let mut swap = springs.as_deref_mut().map(SpringSwap::take);
    let mut sum = Gathered {
        force: laws.gravity * me.mass,
        torque: Vector3::zeros(),
        contacts: 0,
        deepest: Deepest::NONE,
    };

    for &j in lists.particles.of(i) {
        let other = &particles[j as usize];
        // Canonical order: the lower id is body a.
        let (a, b, mine) = if me.id < other.id {
            (me, other, true)
        } else {
            (other, me, false)
        };
        let spring = swap.as_mut().map(|w| (w, other.id as u64));
        let Some((f, deepest)) = pair_contact(a, b, laws, shapes, spring) else {
            continue;
        };
        if mine {
            sum.force += f.force_on_a;
            sum.torque += f.torque_on_a;
            sum.contacts += 1;
            sum.deepest = sum.deepest.max(deepest);
        } else {
            sum.force -= f.force_on_a;
            sum.torque += f.torque_on_b;
        }
    }

    add_walls(
        &mut sum,
        me,
        lists.walls.of(i),
        walls,
        laws,
        shapes,
        time,
        swap.as_mut(),
        scratch,
    );
    if let (Some(s), Some(w)) = (springs, swap) {
        *s = w.new;
    }
    sum
}

/// The contact of two particles, `a` the lower id, if they touch: its force and
/// its overlap relative to the smaller radius. The one place a particle pair is
/// evaluated, by the gather and by the pair-once pass alike. `spring` is the
/// pair's spring store and key (Cundall-Strack only), looked up only on contact.
#[inline(always)]
pub fn pair_contact<R: Real>(
    a: &Particle<R>,
    b: &Particle<R>,
    laws: &Laws<R>,
    shapes: &Shapes<R>,
    spring: Option<(&mut SpringSwap<R>, SpringKey)>,
) -> Option<(ContactForce<R>, Deepest)> {
    let geo = if a.is_sphere() && b.is_sphere() {
        sphere_sphere(&a.pos, a.radius, &b.pos, b.radius)?
    } else {
        shaped_contact(a, b, shapes)?
    };
    let m_eff = effective_mass(a.mass, Some(b.mass));
    let law = laws.resolve(laws.pair(a.material, b.material), m_eff);
    let spring = spring.map(|(w, key)| w.slot(key));
    let f = contact_force(&geo, &a.body(), Some(&b.body()), m_eff, &law, spring);
    let deepest = Deepest {
        ratio: (geo.overlap / a.radius.min(b.radius)).to_f64(),
        a: a.id,
        b: Some(b.id),
        element: 0,
    };
    Some((f, deepest))
}

/// The contact of two particles of which at least one is a polyhedron, behind
/// the bounding-sphere test (most listed pairs of polyhedra do not touch).
/// Kept out of line so that the sphere path's loop stays small.
#[inline(never)]
fn shaped_contact<R: Real>(
    a: &Particle<R>,
    b: &Particle<R>,
    shapes: &Shapes<R>,
) -> Option<ContactGeometry<R>> {
    let reach = a.radius + b.radius;
    if (a.pos - b.pos).norm_squared() >= reach * reach {
        return None;
    }
    let m = if a.is_sphere() {
        // The rule gives the normal from the sphere (a) to the polyhedron (b): flip it.
        let mut m = shapes.polyhedron_sphere(b.poly, (&b.pos, &b.orient), &a.pos, a.radius)?;
        m.normal = -m.normal;
        m
    } else if b.is_sphere() {
        shapes.polyhedron_sphere(a.poly, (&a.pos, &a.orient), &b.pos, b.radius)?
    } else {
        shapes.polyhedron_polyhedron(a.poly, (&a.pos, &a.orient), b.poly, (&b.pos, &b.orient))?
    };
    Some(m.geometry())
}

/// Adds particle `me`'s wall contacts to `sum`, one by one after its particle
/// contacts (the gather and the pair-once sum both call this, so the two add
/// the same numbers in the same order).
#[allow(clippy::too_many_arguments)]
#[inline]
pub fn add_walls<R: Real>(
    sum: &mut Gathered<R>,
    me: &Particle<R>,
    near: &[u32],
    walls: &Walls<R>,
    laws: &Laws<R>,
    shapes: &Shapes<R>,
    time: f64,
    mut swap: Option<&mut SpringSwap<R>>,
    scratch: &mut Scratch<R>,
) {
    if !me.is_sphere() {
        return add_polyhedron_walls(sum, me, near, walls, laws, shapes, time, swap, scratch);
    }
    let touches = &mut scratch.touches;
    walls.contacts(&me.pos, me.radius, near, time, touches);
    for t in touches.iter() {
        add_wall_contact(sum, me, t.element, &t.geo, laws, swap.as_deref_mut());
    }
}

/// A polyhedron's wall contacts. A face lying across two coplanar elements
/// (two triangles of a mesh, or a floor and the gate beside it) touches both
/// with the same normal: the two pieces are one contact, merged (deepest
/// overlap, depth-weighted point over all the pieces' points), so the
/// particle does not feel its weight twice (docs/PHYSICS.md, "Polyhedra").
#[allow(clippy::too_many_arguments)]
#[inline(never)]
fn add_polyhedron_walls<R: Real>(
    sum: &mut Gathered<R>,
    me: &Particle<R>,
    near: &[u32],
    walls: &Walls<R>,
    laws: &Laws<R>,
    shapes: &Shapes<R>,
    time: f64,
    mut swap: Option<&mut SpringSwap<R>>,
    scratch: &mut Scratch<R>,
) {
    let merged = &mut scratch.manifolds;
    merged.clear();
    // Normals closer than this (about 0.08 degrees) are the same plane.
    let parallel = R::one() - R::of(1e-6);
    for &e in near {
        if !walls.present(walls.wall_of[e as usize] as usize, time) {
            continue;
        }
        let Some(m) =
            shapes.polyhedron_wall(me.poly, (&me.pos, &me.orient), &walls.elements[e as usize])
        else {
            continue;
        };
        match merged
            .iter_mut()
            .find(|(_, k)| k.normal.dot(&m.normal) > parallel)
        {
            Some((_, k)) => k.merge(&m),
            None => merged.push((e, m)),
        }
    }
    for (e, m) in merged.iter() {
        add_wall_contact(sum, me, *e, &m.geometry(), laws, swap.as_deref_mut());
    }
}

/// Adds one wall contact of particle `me` with element `element` to `sum`.
#[inline(always)]
fn add_wall_contact<R: Real>(
    sum: &mut Gathered<R>,
    me: &Particle<R>,
    element: u32,
    geo: &ContactGeometry<R>,
    laws: &Laws<R>,
    swap: Option<&mut SpringSwap<R>>,
) {
    let law = laws.resolve(&laws.walls[me.material as usize], me.mass);
    let spring = swap.map(|w| w.slot(WALL_KEY | element as u64));
    let f = contact_force(geo, &me.body(), None, me.mass, &law, spring);
    sum.force += f.force_on_a;
    sum.torque += f.torque_on_a;
    sum.contacts += 1;
    sum.deepest = sum.deepest.max(Deepest {
        ratio: (geo.overlap / me.radius).to_f64(),
        a: me.id,
        b: None,
        element,
    });
}
