//! Save and restore: the GPU run's whole state as a [`Saved`] record, and a
//! restore that continues it to the same bits as if it had never stopped
//! (tested in tests/saved.rs).
//!
//! What carries state from one step to the next, and is saved as the raw
//! bytes of its buffer (upload/mod.rs, `Run`):
//! - `particles`: motion, and radius, mass and inertia in the fourth lanes
//!   (slots never move on the GPU; particles that left keep theirs);
//! - `info`: ids, materials, shapes and whether each is still alive;
//! - `forces`: the last evaluation's, which the next first kick uses (and
//!   the contact counts and deepest overlaps the summary and errors read);
//! - `status`: the clock, failure bits, the discharge counter, the peak
//!   overlap, the guards' first steps and ids, how many poured particles
//!   have entered (the poured particles still to come wait in the last
//!   slots, not alive: checked in place at a restore);
//! - `discharges`: the device's log, which the counter indexes;
//! - the springs the next force evaluation reads (Cundall-Strack scenes
//!   only), with the count of evaluations whose parity says which of the two
//!   spring buffers that is; the other is written before it is read;
//! - the grid's origin and cell width, fixed at upload from where the
//!   particles were then: another origin puts particles in other cells, so
//!   a gather would sum their contacts in another order.
//!
//! And on the host: the step count, the discharge log, the warnings and the
//! energy check's budget (start, energy out, scale).
//!
//! Not saved, because every step rebuilds them before reading them: the grid
//! (`cell_of`, `cell_count`, `cell_start`, `cell_fill`, `sorted`,
//! `block_sums`) and the energy sums' `partials` (written by the sums kernel
//! just before each read). Not saved either, because upload builds them from
//! the model: the step's other constants (`params`), the walls, their
//! vertices, the sinks, the pair laws and the polyhedron tables. The record
//! keeps a digest of those, so that a record is refused by the model of
//! another scene rather than run on its walls.

use crate::backend::{GpuBackend, KIND};
use crate::layout::{
    Discharge, Force, Info, Particle, Spring, Status, WallHit, MAX_WALL_HITS, NONE, WALL_KEY,
};
use crate::poly_table::PolyTable;
use crate::readback::EnergyBudget;
use crate::upload::{self, cells_for, check_slots, spring_slots, Contents, Grid};
use bytemuck::Pod;
use dem_core::backend::{Backend, Fields, Saved};
use dem_core::error::{MachineError, SceneError, StartError};
use dem_core::model::Model;
use serde::{Deserialize, Serialize};
use std::mem::size_of;

/// The GPU backend's part of a [`Saved`]: the state buffers as their bytes,
/// f32s as their bits.
#[derive(Serialize, Deserialize)]
struct Record {
    /// FNV-1a of the model's constant buffers (`constants_digest`).
    constants: u64,
    /// The grid: buckets, 1 / cell width (bits), origin (bits).
    cells: u32,
    inv_cell: u32,
    origin: [u32; 3],
    steps: u64,
    evaluations: u64,
    /// The energy check's start, energy out and scale, J.
    energy: [f64; 3],
    particles: Vec<u8>,
    info: Vec<u8>,
    forces: Vec<u8>,
    status: Vec<u8>,
    discharges: Vec<u8>,
    /// Empty in scenes without a spring history.
    springs: Vec<u8>,
    /// The last force evaluation's wall contacts; empty without wall loads.
    wall_hits: Vec<u8>,
}

/// 64-bit FNV-1a: enough to tell one scene's constants from another's (not
/// a defence against a forged record).
fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| {
        (h ^ b as u64).wrapping_mul(0x0100_0000_01b3)
    })
}

/// The digest of everything upload builds from the model alone: the step's
/// constants less the particles' part, walls, sinks, pair laws, polyhedra.
fn constants_digest(model: &Model) -> Result<u64, SceneError> {
    let mut bytes = upload::constant_bytes(model);
    if model.has_polyhedra() {
        let table = PolyTable::new(&model.shapes)?;
        bytes.extend_from_slice(bytemuck::cast_slice(&table.shapes));
        bytes.extend_from_slice(bytemuck::cast_slice(&table.data));
        bytes.extend_from_slice(bytemuck::cast_slice(&table.index_of_shape));
    }
    Ok(fnv1a(&bytes))
}

/// `bytes` as `count` elements of `T`, or `None` if the length differs.
fn elements<T: Pod>(bytes: &[u8], count: usize) -> Option<Vec<T>> {
    (bytes.len() == count * size_of::<T>()).then(|| bytemuck::pod_collect_to_vec(bytes))
}

/// A record's buffers decoded and checked against each other.
struct Checked {
    contents: Contents,
    steps: u64,
    energy: EnergyBudget,
}

impl GpuBackend {
    /// The run as it stands: every state buffer read back (waits for the
    /// device) and the host's state.
    pub(crate) fn save_record(&self) -> Result<Saved, MachineError> {
        let run = self.run.as_ref().expect("loaded");
        let gpu = &self.gpu;
        let slots = run.slots as usize;
        let bytes = |buffer: &wgpu::Buffer, size: usize| gpu.read::<u8>(buffer, slots * size);
        let springs = match spring_slots(&self.model) as usize {
            0 => Vec::new(),
            per => bytes(run.current_springs(), per * size_of::<Spring>()),
        };
        let b = &run.buffers;
        let record = Record {
            constants: constants_digest(&self.model).map_err(|e| MachineError {
                resource: "the saved state".into(),
                problem: format!("the scene's constants cannot be read back: {e}"),
                fix: "save on the CPU backend".into(),
            })?,
            cells: run.grid.cells,
            inv_cell: run.grid.inv_cell.to_bits(),
            origin: run.grid.origin.map(f32::to_bits),
            steps: self.steps,
            evaluations: run.evaluations,
            energy: [self.energy.start, self.energy.out, self.energy.scale],
            particles: bytes(&b.particles, size_of::<Particle>()),
            info: bytes(&b.info, size_of::<Info>()),
            forces: bytes(&b.forces, size_of::<Force>()),
            status: gpu.read::<u8>(&b.status, size_of::<Status>()),
            discharges: bytes(&b.discharges, size_of::<Discharge>()),
            springs,
            wall_hits: match self.model.output.wall_loads {
                Some(_) => bytes(&b.wall_hits, MAX_WALL_HITS * size_of::<WallHit>()),
                None => Vec::new(),
            },
        };
        Saved::new(
            KIND,
            self.query(Fields::NONE).summary,
            self.discharges.clone(),
            self.warnings.clone(),
            &record,
        )
    }

    /// Continues the run of `saved` on `model`'s constants (its particles, if
    /// it has them, must be those the run started from). Nothing changes
    /// unless the whole record is good.
    pub(crate) fn restore_record(
        &mut self,
        model: &Model,
        saved: &Saved,
    ) -> Result<(), StartError> {
        let r: Record = saved.record(KIND)?;
        if r.constants != constants_digest(model)? {
            return Err(SceneError::new(
                "saved run",
                format!(
                    "was saved from another scene: the step's constants, walls, sinks, \
                     materials or shapes of {} differ from the saved run's",
                    model.name
                ),
                "resume with the scene the run was saved from",
            )
            .in_file(&model.source)
            .into());
        }
        let checked = check(&r, model, saved)?;
        check_slots(model, checked.contents.infos.len() as u64, &self.gpu)?;
        // Every check passed. Only a backend for another model can still fail
        // to open, and `self` is replaced only once it has.
        if model.without_particles() != self.model {
            *self = GpuBackend::bare(model, self.gpu.clone())?;
        }
        let status_pour_next = checked.contents.status.pour_next as usize;
        self.run = Some(upload::upload_contents(
            &self.gpu,
            &self.model,
            &self.layouts[0],
            checked.contents,
        ));
        self.steps = checked.steps;
        self.energy = checked.energy;
        self.poured = status_pour_next;
        self.discharges = saved.discharges.clone();
        self.warnings = saved.warnings.clone();
        self.clear_times();
        Ok(())
    }
}

/// The record's buffers decoded, each of the length its particle slots give
/// and its indices in range, against `model` (and its particles, if it has
/// them: the record must hold the same ones).
fn check(r: &Record, model: &Model, saved: &Saved) -> Result<Checked, SceneError> {
    let mismatch = || saved.unreadable("its buffers do not match each other or the scene");
    let slots = r.particles.len() / size_of::<Particle>();
    if slots == 0 || slots >= WALL_KEY as usize || r.cells != cells_for(slots as u32) {
        return Err(mismatch());
    }
    let springs = slots * spring_slots(model) as usize;
    let hits = slots * MAX_WALL_HITS * model.output.wall_loads.is_some() as usize;
    let (
        Some(particles),
        Some(infos),
        Some(forces),
        Some(status),
        Some(discharges),
        Some(springs),
        Some(wall_hits),
    ) = (
        elements::<Particle>(&r.particles, slots),
        elements::<Info>(&r.info, slots),
        elements::<Force>(&r.forces, slots),
        elements::<Status>(&r.status, 1),
        elements::<Discharge>(&r.discharges, slots),
        elements::<Spring>(&r.springs, springs),
        elements::<WallHit>(&r.wall_hits, hits),
    )
    else {
        return Err(mismatch());
    };
    let elements = upload::model_elements(model).len();
    if wall_hits
        .iter()
        .any(|h| h.element as usize >= elements.max(1))
    {
        return Err(mismatch());
    }
    let status = status[0];
    if status.step as u64 != r.steps
        || status.discharged as usize != saved.discharges.len()
        || status.discharged as usize > slots
    {
        return Err(mismatch());
    }
    // The poured particles still to enter fill the last slots, in order, not alive.
    let poured = status.pour_next as usize;
    let Some(pending) = model.pour.len().checked_sub(poured) else {
        return Err(mismatch());
    };
    let Some(base) = slots.checked_sub(pending) else {
        return Err(mismatch());
    };
    let in_place = model.pour[poured..]
        .iter()
        .zip(&infos[base..])
        .all(|(p, i)| p.particle.id == i.id && i.alive == 0);
    if !in_place || (pending > 0 && status.pour_blocked != NONE) {
        return Err(mismatch());
    }
    let shapes = match model.has_polyhedra() {
        true => PolyTable::new(&model.shapes)?,
        false => PolyTable::default(),
    };
    for (k, i) in infos.iter().enumerate() {
        let shape_known = i.shape == NONE || (i.shape as usize) < shapes.shapes.len();
        if i.material as usize >= model.materials.len() || !shape_known {
            return Err(mismatch());
        }
        // A run reset from a motion holds some of the model's particles.
        if !model.particles.is_empty() {
            same_particle(model, &shapes.index_of_shape, k, i, &particles[k])?;
        }
    }
    let mut ids: Vec<u32> = infos.iter().map(|i| i.id).collect();
    ids.sort_unstable();
    if let Some(w) = ids.windows(2).find(|w| w[0] == w[1]) {
        return Err(saved.unreadable(format!("particle id {} appears twice", w[0])));
    }
    let grid = Grid {
        cells: r.cells,
        inv_cell: f32::from_bits(r.inv_cell),
        origin: r.origin.map(f32::from_bits),
    };
    let [start, out, scale] = r.energy;
    Ok(Checked {
        contents: Contents {
            particles,
            infos,
            grid,
            status,
            forces: Some(forces),
            discharges: Some(discharges),
            springs: (!springs.is_empty()).then_some(springs),
            evaluations: r.evaluations,
            wall_hits: (!wall_hits.is_empty()).then_some(wall_hits),
        },
        steps: r.steps,
        energy: EnergyBudget { start, out, scale },
    })
}

/// Whether slot `k` of the record holds the model's particle of its id (same
/// material, shape, radius and mass); `shape_index` gives each model shape's
/// polyhedron (none: spheres only).
fn same_particle(
    model: &Model,
    shape_index: &[u32],
    k: usize,
    i: &Info,
    p: &Particle,
) -> Result<(), SceneError> {
    let Some(init) = model.init_of(i.id) else {
        return Err(another_scene(
            model,
            format!(
                "has particle id {}; the scene has {}",
                i.id,
                model.particle_count()
            ),
        ));
    };
    let shape = shape_index
        .get(init.shape as usize)
        .copied()
        .unwrap_or(NONE);
    let same = init.material as u32 == i.material
        && shape == i.shape
        && init.radius as f32 == p.centre_radius[3]
        && init.mass as f32 == p.vel_mass[3];
    if !same {
        return Err(another_scene(
            model,
            format!(
                "slot {k} holds particle {} of another material, shape, radius or mass than the scene's",
                i.id
            ),
        ));
    }
    Ok(())
}

fn another_scene(model: &Model, problem: String) -> SceneError {
    SceneError::new(
        "saved run",
        problem,
        "resume with the scene the run was saved from (with its particles), or with its model \
         without particles",
    )
    .in_file(&model.source)
}
