//! What the host reads back from the device, and what it makes of it: the
//! 32-byte status (clock, failure bits), the discharge log, a failed step
//! decoded into the `RunError` the CPU backend would give, the energy sums
//! and their check, and the fields a `query` asks for.

use crate::device::Gpu;
use crate::layout::WallHit;
use crate::layout::{
    Discharge as GpuDischarge, Force, Info, Particle, Status, FAILED_LEFT_DOMAIN,
    FAILED_NON_FINITE, FAILED_OVERLAP, FAILED_SPRINGS, FAILED_TOO_FAST, FAILED_WALL_TOUCHES,
    MAX_WALL_HITS, NONE, WALL_KEY,
};
use crate::upload::{element_walls, workgroup_count, Run, SPRING_SLOTS};
use dem_core::backend::{check_energy, energy_scale, Discharge, Fields, State};
use dem_core::error::{Guard, Partner, RunError, RunWarning};
use dem_core::model::{Model, ParticleInit};
use dem_core::wall_loads::WallLoads;

/// The device's status after the last submission (waits for it).
pub(crate) fn status(gpu: &Gpu, run: &Run) -> Status {
    gpu.read::<Status>(&run.buffers.status, 1)[0]
}

/// Sums of the last energy-sums kernel: kinetic, potential, contacts, particles.
pub(crate) fn sums(gpu: &Gpu, run: &Run) -> [f64; 4] {
    let partials: Vec<[f32; 4]> =
        gpu.read(&run.buffers.partials, workgroup_count(run.slots) as usize);
    partials.iter().fold([0.0; 4], |mut acc, p| {
        for c in 0..4 {
            acc[c] += p[c] as f64;
        }
        acc
    })
}

/// The discharges logged after the first `have`, in the CPU's order (by
/// step, then id), each with its mechanical energy as it left (J).
pub(crate) fn new_discharges(
    gpu: &Gpu,
    run: &Run,
    have: usize,
    status: &Status,
    dt: f64,
) -> Vec<(Discharge, f64)> {
    let now = status.discharged as usize;
    if now <= have {
        return Vec::new();
    }
    let mut new: Vec<GpuDischarge> = gpu.read(&run.buffers.discharges, now)[have..].to_vec();
    new.sort_by_key(|d| (d.step, d.id));
    new.into_iter()
        .map(|d| {
            (
                Discharge {
                    time: d.step as f64 * dt,
                    id: d.id,
                    mass: d.mass as f64,
                },
                d.energy as f64,
            )
        })
        .collect()
}

/// The error of a failed step, worded as the CPU backend words it.
pub(crate) fn failure(gpu: &Gpu, run: &Run, model: &Model, status: &Status, step: u64) -> RunError {
    let dt = model.time_step;
    let time = step as f64 * dt;
    if status.failed & FAILED_NON_FINITE != 0 {
        return RunError::non_finite(time, step, status.nan_id, dt);
    }
    if status.failed & FAILED_SPRINGS != 0 {
        return RunError {
            time,
            step,
            problem: format!(
                "particle {} has more than {SPRING_SLOTS} contacts with tangential springs, the GPU backend's capacity",
                status.capacity_id
            ),
            fix: "use the stick-slip tangential law, or run this scene on the CPU backend".into(),
        };
    }
    if status.failed & FAILED_WALL_TOUCHES != 0 {
        return RunError {
            time,
            step,
            problem: format!(
                "particle {} touches more wall elements at once than the GPU backend holds (8 after merging)",
                status.capacity_id
            ),
            fix: "use coarser wall meshes (fewer triangles meeting where particles rest), or run this scene on the CPU backend".into(),
        };
    }
    if status.failed & FAILED_LEFT_DOMAIN != 0 {
        return guard_error(gpu, run, model, Guard::LeftDomain, status.domain_id, step);
    }
    if status.failed & FAILED_TOO_FAST != 0 {
        return guard_error(gpu, run, model, Guard::TooFast, status.speed_id, step);
    }
    debug_assert!(status.failed & FAILED_OVERLAP != 0);
    let forces: Vec<Force> = gpu.read(&run.buffers.forces, run.slots as usize);
    let infos: Vec<Info> = gpu.read(&run.buffers.info, run.slots as usize);
    // The deepest, ties to the lower id: the CPU's choice.
    let (f, i) = forces
        .iter()
        .zip(&infos)
        .filter(|(_, i)| i.alive != 0)
        .max_by(|(a, ia), (b, ib)| a.ratio.total_cmp(&b.ratio).then(ib.id.cmp(&ia.id)))
        .expect("a failing particle");
    let partner = if f.partner & WALL_KEY != 0 && f.partner != NONE {
        let element = (f.partner & !WALL_KEY) as usize;
        Partner::Wall(model.walls[element_walls(model)[element]].name.clone())
    } else {
        Partner::Particle(f.partner)
    };
    RunError::overlap(
        time,
        step,
        i.id,
        &partner,
        f.ratio as f64,
        model.limits.max_overlap,
        dt,
    )
}

/// The error of guard `guard` tripped by particle `id` at step `step`,
/// worded by dem-core from the particle as the device holds it now.
fn guard_error(gpu: &Gpu, run: &Run, model: &Model, guard: Guard, id: u32, step: u64) -> RunError {
    let infos: Vec<Info> = gpu.read(&run.buffers.info, run.slots as usize);
    let slot = infos
        .iter()
        .position(|i| i.id == id)
        .expect("a particle of this run");
    let p = gpu.read::<Particle>(&run.buffers.particles, run.slots as usize)[slot];
    let time = step as f64 * model.time_step;
    let v = |a: [f32; 4]| [a[0] as f64, a[1] as f64, a[2] as f64];
    match guard {
        Guard::LeftDomain => RunError::left_domain(model, time, step, id, p.position()),
        Guard::TooFast => {
            let speed = v(p.vel_mass).iter().map(|c| c * c).sum::<f64>().sqrt();
            RunError::too_fast(model, time, step, id, speed, p.vel_mass[3] as f64)
        }
    }
}

/// The guards that tripped in a run told to go on and are not in `have` yet
/// (each kind once, at the first step it tripped; the particle as it is at
/// the end of the batch).
pub(crate) fn new_warnings(
    gpu: &Gpu,
    run: &Run,
    model: &Model,
    status: &Status,
    have: &[RunWarning],
) -> Vec<RunWarning> {
    let mut new: Vec<(u32, Guard, u32)> = [
        (status.domain_step, Guard::LeftDomain, status.domain_id),
        (status.speed_step, Guard::TooFast, status.speed_id),
    ]
    .into_iter()
    .filter(|&(step, guard, _)| step != NONE && !have.iter().any(|w| w.guard == guard))
    .collect();
    new.sort_by_key(|&(step, _, _)| step);
    new.into_iter()
        .map(|(step, guard, id)| {
            RunWarning::of(guard, guard_error(gpu, run, model, guard, id, step as u64))
        })
        .collect()
}

/// The energy check's reference: mechanical energy at the start, what the
/// sinks took out since, and the scale the growth is measured in.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct EnergyBudget {
    pub start: f64,
    /// Energy of the particles that left, J (lowers the ceiling, as on the CPU).
    pub out: f64,
    pub scale: f64,
}

impl EnergyBudget {
    /// The budget of `particles` whose energy the device summed as `sums`.
    pub(crate) fn new(model: &Model, particles: &[ParticleInit], sums: [f64; 4]) -> Self {
        let (potential, kinetic) = (sums[1], sums[0]);
        let g = model.gravity.norm();
        let scale = energy_scale(
            g,
            particles.iter().map(|p| {
                let (pe, ke) = energies(model, p);
                (p.mass, pe, ke, p.radius)
            }),
        );
        EnergyBudget {
            start: potential + kinetic,
            out: 0.0,
            scale,
        }
    }

    /// A poured particle entered: its energy raises the ceiling, as on the CPU.
    pub(crate) fn enter(&mut self, model: &Model, p: &ParticleInit) {
        let (pe, ke) = energies(model, p);
        self.start += pe + ke;
    }

    /// Whether the energy summed as `sums` at step `step` has grown beyond the limit.
    pub(crate) fn check(&self, sums: [f64; 4], model: &Model, step: u64) -> Result<(), RunError> {
        check_energy(
            sums[0] + sums[1],
            self.start - self.out,
            self.scale,
            model,
            step,
        )
    }
}

/// The potential and kinetic energy of a particle as the model gives it, J.
fn energies(model: &Model, p: &ParticleInit) -> (f64, f64) {
    let ke = 0.5 * p.mass * p.velocity.norm_squared()
        + 0.5
            * p.inertia
                .component_mul(&(p.orientation.inverse() * p.angular_velocity).map(|w| w * w))
                .sum();
    (-p.mass * model.gravity.dot(&p.position), ke)
}

/// The fields of the particles still in the simulation that `fields` asks for
/// (read from the device), into `state`.
pub(crate) fn fill_state(gpu: &Gpu, run: &Run, fields: Fields, state: &mut State) {
    let motion =
        fields.positions || fields.velocities || fields.angular_velocities || fields.orientations;
    let any = motion || fields.forces || fields.torques || fields.contacts;
    if !any {
        return;
    }
    let slots = run.slots as usize;
    let infos: Vec<Info> = gpu.read(&run.buffers.info, slots);
    let alive: Vec<usize> = (0..slots).filter(|&i| infos[i].alive != 0).collect();
    state.ids = alive.iter().map(|&i| infos[i].id).collect();
    let v3 = |v: [f32; 4]| [v[0] as f64, v[1] as f64, v[2] as f64];
    if motion {
        let ps: Vec<Particle> = gpu.read(&run.buffers.particles, slots);
        let pick = |on: bool, f: &dyn Fn(&Particle) -> [f64; 3]| {
            if on {
                alive.iter().map(|&i| f(&ps[i])).collect()
            } else {
                Vec::new()
            }
        };
        state.positions = pick(fields.positions, &|p| p.position());
        state.velocities = pick(fields.velocities, &|p| v3(p.vel_mass));
        state.angular_velocities = pick(fields.angular_velocities, &|p| v3(p.omega_inertia));
        if fields.orientations {
            state.orientations = alive
                .iter()
                .map(|&i| {
                    let q = ps[i].orient;
                    [q[3] as f64, q[0] as f64, q[1] as f64, q[2] as f64]
                })
                .collect();
        }
    }
    if fields.forces || fields.torques || fields.contacts {
        let fs: Vec<Force> = gpu.read(&run.buffers.forces, slots);
        let f3 = |v: [f32; 3]| [v[0] as f64, v[1] as f64, v[2] as f64];
        if fields.forces {
            state.forces = alive.iter().map(|&i| f3(fs[i].force)).collect();
        }
        if fields.torques {
            state.torques = alive.iter().map(|&i| f3(fs[i].torque)).collect();
        }
        if fields.contacts {
            state.contact_counts = alive
                .iter()
                .map(|&i| fs[i].contacts + fs[i].others)
                .collect();
        }
    }
}

/// The walls' loads from the last force evaluation's wall contacts (the
/// gather's `MAX_WALL_HITS` slots per particle), summed by dem-core's
/// `wall_loads::sum` over the live particles in id order (a piece of a
/// polygon split at upload counted as its polygon); contacts beyond a
/// particle's slots are counted as missed.
pub(crate) fn wall_loads(gpu: &Gpu, run: &Run, model: &Model) -> WallLoads {
    let slots = run.slots as usize;
    let infos: Vec<Info> = gpu.read(&run.buffers.info, slots);
    let ps: Vec<Particle> = gpu.read(&run.buffers.particles, slots);
    let hits: Vec<WallHit> = gpu.read(&run.buffers.wall_hits, slots * MAX_WALL_HITS);
    let mut alive: Vec<usize> = (0..slots).filter(|&i| infos[i].alive != 0).collect();
    alive.sort_unstable_by_key(|&i| infos[i].id);
    let wide = |v: [f32; 3]| v.map(|x| x as f64);
    let model_element = crate::upload::model_elements(model);
    let mut missed = 0;
    let per_particle: Vec<([f64; 3], Vec<dem_core::wall_loads::WallHit>)> = alive
        .iter()
        .map(|&i| {
            let mine = &hits[i * MAX_WALL_HITS..(i + 1) * MAX_WALL_HITS];
            let count = mine[0].count as usize;
            missed += count.saturating_sub(MAX_WALL_HITS) as u32;
            let recorded = mine[..count.min(MAX_WALL_HITS)]
                .iter()
                .map(|h| dem_core::wall_loads::WallHit {
                    element: model_element[h.element as usize],
                    force: wide(h.force),
                    torque: wide(h.torque),
                })
                .collect();
            (ps[i].position(), recorded)
        })
        .collect();
    let mut loads = dem_core::wall_loads::sum(
        &model.walls,
        model.wall_bands.as_ref(),
        per_particle.iter().map(|(x, h)| (*x, h.as_slice())),
    );
    loads.missed = missed;
    loads
}
