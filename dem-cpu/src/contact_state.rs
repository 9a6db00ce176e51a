//! What the force stage's two parts share (forces.rs sums a particle's
//! pair contacts, walls.rs its wall contacts): the scene's law coefficients
//! in the backend's type, the tangential springs a contact carries from step
//! to step, and what a particle has gathered.

use crate::checks::Deepest;
use dem_core::physics::contact_law::{ContactLaw, TangentialModel};
use dem_core::physics::material::MaterialTable;
use dem_core::physics::pair_law::{pair_laws, PairLaw};
use dem_core::real::Real;
use nalgebra::Vector3;

/// Key of a spring in a particle's history: the partner's id, or a wall element.
pub type SpringKey = u64;
pub(crate) const WALL_KEY: u64 = 1 << 63;

/// Tangential springs of one particle's contacts, from the last step.
pub type Springs<R> = Vec<(SpringKey, Vector3<R>)>;

/// All coefficients of the force law for one scene.
#[derive(Clone, Debug)]
pub struct Laws<R: Real> {
    materials: usize,
    /// dem-core's flattened table: pairs, then each material against walls.
    laws: Vec<PairLaw<R>>,
    tangential: TangentialModel,
    dt: R,
    inv_dt: R,
    pub gravity: Vector3<R>,
    /// No contact of the scene can exert a torque (frictionless spheres without
    /// rolling resistance: `dem_core::model::rotation_matters`): contacts take
    /// the normal force alone.
    pub torque_free: bool,
}

impl<R: Real> Laws<R> {
    pub fn new(
        table: &MaterialTable,
        tangential: TangentialModel,
        rolling: bool,
        dt: f64,
        gravity: Vector3<R>,
    ) -> Self {
        Self {
            materials: table.len(),
            laws: pair_laws(table, rolling),
            tangential,
            dt: R::of(dt),
            inv_dt: R::of(1.0 / dt),
            gravity,
            torque_free: false,
        }
    }

    pub fn has_springs(&self) -> bool {
        matches!(self.tangential, TangentialModel::CundallStrack { .. })
    }

    /// Coefficients of a particle-particle pair of these materials.
    #[inline(always)]
    pub fn pair(&self, a: u16, b: u16) -> &PairLaw<R> {
        &self.laws[a as usize * self.materials + b as usize]
    }

    /// Coefficients of a particle of material `a` against a wall.
    #[inline(always)]
    pub fn wall(&self, a: u16) -> &PairLaw<R> {
        &self.laws[self.materials * self.materials + a as usize]
    }

    /// The table's law at `index` (`dem_core::physics::pair_law::wall_law_index`).
    #[inline(always)]
    pub fn by_index(&self, index: usize) -> &PairLaw<R> {
        &self.laws[index]
    }

    /// The scene's number of materials.
    #[inline(always)]
    pub fn materials(&self) -> usize {
        self.materials
    }

    #[inline(always)]
    pub fn resolve(&self, p: &PairLaw<R>, m_eff: R) -> ContactLaw<R> {
        p.resolve(m_eff, self.tangential, self.dt, self.inv_dt)
    }
}

/// Each particle's pair contacts where it is body a, as the gather records
/// them for fields: the partner's index and the force on the particle.
pub type PairHits<R> = Vec<Vec<(u32, Vector3<R>)>>;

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
    pub(crate) new: Springs<R>,
}

impl<R: Real> SpringSwap<R> {
    pub(crate) fn take(springs: &mut Springs<R>) -> Self {
        let old = std::mem::take(springs);
        let new = Vec::with_capacity(old.len() + 2);
        Self { old, new }
    }

    /// The spring of contact `key`: last step's, or a new one at zero.
    pub(crate) fn slot(&mut self, key: SpringKey) -> &mut Vector3<R> {
        let xi = self
            .old
            .iter()
            .find(|(k, _)| *k == key)
            .map_or(Vector3::zeros(), |s| s.1);
        self.new.push((key, xi));
        &mut self.new.last_mut().expect("just pushed").1
    }
}
