//! Force stage: each particle gathers the forces of its own contacts (no
//! atomics, no locks), so the result is the same bits for any thread count.
//! A pair is always evaluated with the lower id as body `a`, so its two
//! particles compute exactly opposite forces and the same spring history.

use crate::neighbors::NeighborList;
use crate::particles::Particle;
use crate::walls::{WallTouch, Walls};
use dem_core::contact_law::{
    contact_force, effective_mass, sphere_sphere, ContactForce, ContactLaw, TangentialLaw,
    TangentialModel,
};
use dem_core::material::{MaterialTable, PairCoefficients, PairStiffness};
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
    pub fn pair(&self, a: u32, b: u32) -> &PairLaw<R> {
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

/// Sums the forces and torques on particle `i` at `time`.
#[allow(clippy::too_many_arguments)]
#[inline]
pub fn gather<R: Real>(
    i: usize,
    particles: &[Particle<R>],
    lists: &NeighborList<R>,
    walls: &Walls<R>,
    laws: &Laws<R>,
    time: f64,
    mut springs: Option<&mut Springs<R>>,
    touches: &mut Vec<WallTouch<R>>,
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
        let Some((f, deepest)) = pair_contact(a, b, laws, spring) else {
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
        time,
        swap.as_mut(),
        touches,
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
    spring: Option<(&mut SpringSwap<R>, SpringKey)>,
) -> Option<(ContactForce<R>, Deepest)> {
    let geo = sphere_sphere(&a.pos, a.radius, &b.pos, b.radius)?;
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
    time: f64,
    mut swap: Option<&mut SpringSwap<R>>,
    touches: &mut Vec<WallTouch<R>>,
) {
    walls.contacts(&me.pos, me.radius, near, time, touches);
    let body = me.body();
    for t in touches.iter() {
        let law = laws.resolve(&laws.walls[me.material as usize], me.mass);
        let spring = swap.as_mut().map(|w| w.slot(WALL_KEY | t.element as u64));
        let f = contact_force(&t.geo, &body, None, me.mass, &law, spring);
        sum.force += f.force_on_a;
        sum.torque += f.torque_on_a;
        sum.contacts += 1;
        sum.deepest = sum.deepest.max(Deepest {
            ratio: (t.geo.overlap / me.radius).to_f64(),
            a: me.id,
            b: None,
            element: t.element,
        });
    }
}
