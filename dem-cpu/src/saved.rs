//! Save and restore: the backend's whole state as a [`Saved`] record, and a
//! restore that continues the run to the same bits as if it had never
//! stopped (tested in tests/saved.rs).
//!
//! What is saved is what a step reads: the particles in the backend's own
//! order (space order, order.rs) with their motion in `R`'s exact bits, the
//! forces of the last step (the next first kick uses them), the tangential
//! springs, the positions and time of the last neighbour-list build, and the
//! checks' memory, how many poured particles have entered, and the last
//! force pass's wall contacts when the wall loads are recorded. The lists themselves are not saved: they are rebuilt from
//! those positions, in that order, which gives them back entry for entry.
//! The pair buffer's separating-axis hints start afresh, which changes no bit
//! (dem-core's hint tests).

use crate::checks::Deepest;
use crate::particles::Particle;
use crate::CpuBackend;
use dem_core::backend::Saved;
use dem_core::error::{MachineError, SceneError};
use dem_core::model::Model;
use dem_core::position::Position;
use dem_core::real::{vec_of, vec_to_f64, Real};
use dem_core::wall_loads::WallHit;
use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

/// The CPU backend's part of a [`Saved`]; values of `R` widened to f64, which
/// is exact, and narrowed back on restore.
#[derive(Serialize, Deserialize)]
struct Record {
    steps: u64,
    contacts: u64,
    /// The last step's deepest contact: ratio, a, b, element.
    deepest: (f64, u32, Option<u32>, u32),
    peak_overlap: f64,
    energy_ceiling: f64,
    energy_scale: f64,
    builds: u64,
    built_time: f64,
    /// The Verlet skin, m: a restore with another would list other pairs.
    skin: f64,
    /// Per particle in the backend's order: id, then position, velocity,
    /// angular velocity, orientation (w, x, y, z). The position is the first of
    /// its two exact parts (dem-core `Position::to_parts`: in f32 the voxel's
    /// centre), and `offsets` holds the second (none where all are zero: f64).
    ids: Vec<u32>,
    motion: Vec<[f64; 13]>,
    offsets: Vec<[f64; 3]>,
    anchor: Vec<[f64; 3]>,
    force: Vec<[f64; 3]>,
    torque: Vec<[f64; 3]>,
    springs: Option<Vec<SavedSprings>>,
    /// How many of the model's poured particles have entered.
    poured: u64,
    /// The last force pass's wall contacts per particle, when the scene asks
    /// for wall loads: a query right after the restore gives the same loads.
    wall_hits: Option<Vec<Vec<WallHit>>>,
}

/// One particle's springs: each partner's key and the spring.
type SavedSprings = Vec<(u64, [f64; 3])>;

fn arrays<R: Real>(v: &[Vector3<R>]) -> Vec<[f64; 3]> {
    v.iter().map(vec_to_f64).collect()
}

impl<R: Real> CpuBackend<R> {
    /// "cpu-f64" or "cpu-f32".
    pub(crate) fn kind_name() -> String {
        format!("cpu-{}", std::any::type_name::<R>())
    }

    pub(crate) fn save_record(&self) -> Result<Saved, MachineError> {
        let parts: Vec<([f64; 3], [f64; 3])> =
            self.particles.iter().map(|p| p.pos.to_parts()).collect();
        let offsets = if parts.iter().all(|(_, o)| *o == [0.0; 3]) {
            Vec::new()
        } else {
            parts.iter().map(|(_, o)| *o).collect()
        };
        let record = Record {
            steps: self.steps,
            contacts: self.contacts as u64,
            deepest: (
                self.deepest.ratio,
                self.deepest.a,
                self.deepest.b,
                self.deepest.element,
            ),
            peak_overlap: self.peak_overlap,
            energy_ceiling: self.energy_ceiling,
            energy_scale: self.energy_scale,
            builds: self.lists.builds,
            built_time: self.lists.built_time,
            skin: self.lists.skin.to_f64(),
            ids: self.particles.iter().map(|p| p.id).collect(),
            offsets,
            motion: self
                .particles
                .iter()
                .zip(&parts)
                .map(|(p, (centre, _))| {
                    let q = p.orient.quaternion();
                    let mut m = [0.0; 13];
                    m[0..3].copy_from_slice(centre);
                    m[3..6].copy_from_slice(&vec_to_f64(&p.vel));
                    m[6..9].copy_from_slice(&vec_to_f64(&p.omega));
                    m[9..13].copy_from_slice(&[q.w, q.i, q.j, q.k].map(|c| c.to_f64()));
                    m
                })
                .collect(),
            anchor: arrays(&self.lists.anchor),
            force: arrays(&self.force),
            torque: arrays(&self.torque),
            springs: self.springs.as_ref().map(|all| {
                all.iter()
                    .map(|s| s.iter().map(|(k, v)| (*k, vec_to_f64(v))).collect())
                    .collect()
            }),
            poured: self.pour_next as u64,
            wall_hits: self.wall_hits.clone(),
        };
        let summary = dem_core::Backend::query(self, dem_core::Fields::NONE).summary;
        Saved::new(
            &Self::kind_name(),
            summary,
            self.discharges.clone(),
            self.warnings.clone(),
            &record,
        )
    }

    /// Continues the run of `saved`; `model` holds the particles (their
    /// constants come from it). Nothing changes unless the whole record is good.
    pub(crate) fn restore_record(
        &mut self,
        model: &Model,
        saved: &Saved,
    ) -> Result<(), SceneError> {
        let r: Record = saved.record(&Self::kind_name())?;
        if r.skin != self.lists.skin.to_f64() {
            return Err(SceneError::new(
                "saved run",
                format!(
                    "was run with a Verlet skin of {:e} m; this backend's is {:e} m",
                    r.skin,
                    self.lists.skin.to_f64()
                ),
                "resume with the skin the run started with (CpuOptions::skin)",
            ));
        }
        let n = r.ids.len();
        let lengths = [
            r.motion.len(),
            r.anchor.len(),
            r.force.len(),
            r.torque.len(),
        ];
        let elements = model.walls.iter().map(|w| w.elements.len()).sum::<usize>();
        if lengths.iter().any(|&l| l != n)
            || !(r.offsets.is_empty() || r.offsets.len() == n)
            || r.springs.as_ref().is_some_and(|s| s.len() != n)
            || r.springs.is_some() != self.laws.has_springs()
            || r.wall_hits.is_some() != self.wall_hits.is_some()
            || r.wall_hits.as_ref().is_some_and(|h| {
                h.len() != n || h.iter().flatten().any(|e| e.element as usize >= elements)
            })
        {
            return Err(saved.unreadable("its arrays do not match each other or the scene"));
        }
        if r.poured > model.pour.len() as u64 {
            return Err(saved.unreadable(format!(
                "{} particles have been poured in; the scene pours {}",
                r.poured,
                model.pour.len()
            )));
        }
        let mut seen = vec![false; model.particle_count()];
        let mut particles = Vec::with_capacity(n);
        for (k, (&id, m)) in r.ids.iter().zip(&r.motion).enumerate() {
            let Some(init) = model.init_of(id) else {
                return Err(SceneError::new(
                    "saved run",
                    format!(
                        "has particle id {id}; the scene has {}",
                        model.particle_count()
                    ),
                    "resume with the scene the run was saved from (with its particles)",
                ));
            };
            if std::mem::replace(&mut seen[id as usize], true) {
                return Err(saved.unreadable(format!("particle id {id} appears twice")));
            }
            let v = |k: usize| vec_of::<R>([m[k], m[k + 1], m[k + 2]]);
            let mut p = Particle::from_init(init, &self.shapes, self.voxel.to_f64());
            let offset = r.offsets.get(k).copied().unwrap_or([0.0; 3]);
            p.pos = R::Pos::from_parts([m[0], m[1], m[2]], offset, self.voxel.to_f64());
            p.vel = v(3);
            p.omega = v(6);
            p.orient = UnitQuaternion::new_unchecked(Quaternion::new(
                R::of(m[9]),
                R::of(m[10]),
                R::of(m[11]),
                R::of(m[12]),
            ));
            particles.push(p);
        }
        let vectors = |a: &[[f64; 3]]| a.iter().map(|&x| vec_of::<R>(x)).collect::<Vec<_>>();
        // The lists as they were built: from the particles where they were then.
        let voxel = self.voxel.to_f64();
        let anchored: Vec<Particle<R>> = particles
            .iter()
            .zip(&r.anchor)
            .map(|(p, a)| Particle {
                pos: R::Pos::from_f64(*a, voxel),
                ..*p
            })
            .collect();
        let pool = self.pool.clone();
        // Moving walls where they were then too (a pure function of time).
        self.walls.place(r.built_time);
        pool.install(|| self.lists.rebuild(&anchored, &self.walls, r.built_time));
        self.lists.builds = r.builds;
        self.particles = particles;
        if let Some(pairs) = &mut self.pairs {
            pairs.rebuild(&self.particles, &self.lists);
        }
        self.force = vectors(&r.force);
        self.torque = vectors(&r.torque);
        self.springs = r.springs.map(|all| {
            all.into_iter()
                .map(|s| s.into_iter().map(|(k, v)| (k, vec_of::<R>(v))).collect())
                .collect()
        });
        self.steps = r.steps;
        self.contacts = r.contacts as usize;
        let (ratio, a, b, element) = r.deepest;
        self.deepest = Deepest {
            ratio,
            a,
            b,
            element,
        };
        self.peak_overlap = r.peak_overlap;
        self.energy_ceiling = r.energy_ceiling;
        self.energy_scale = r.energy_scale;
        self.pour_next = r.poured as usize;
        self.wall_hits = r.wall_hits;
        self.discharges = saved.discharges.clone();
        self.warnings = saved.warnings.clone();
        self.times = Default::default();
        Ok(())
    }
}
