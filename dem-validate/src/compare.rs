//! `dem-validate compare`: cross-checks a candidate backend (the GPU, or the CPU
//! backend in f32) against the reference, the CPU backend in f64, in three
//! checks (docs/COMPARE.md derives every tolerance):
//!
//! 1. forces and torques on identical states: snapshots of a reference run are
//!    loaded into both backends and their forces compared particle by particle,
//!    against a bound of what rounding the state to f32 can change;
//! 2. trajectories of small scenes (at most 32 particles) run from the scene,
//!    against a bound of accumulated f32 rounding;
//! 3. bulk behaviour of scenes with a sink: the candidate's discharge figures
//!    must lie in the 99 % prediction interval of the reference's over several
//!    packings (fill seeds).
//!
//! Exit codes: 0 every check passed, 1 a check is out of tolerance (the message
//! names it), 2 bad input.

use crate::discharge::{figures, FlowFigures};
use crate::{backends, default_out, io_failure, BackendChoice, Failure};
use clap::{Args, ValueEnum};
use dem_core::model::ParticleInit;
use dem_core::physics::material::{damping_coefficient, MaterialTable, Stiffness};
use dem_core::physics::polyhedron_contact::{
    polyhedron_polyhedron, polyhedron_sphere, polyhedron_wall, Pose,
};
use dem_core::physics::shape::ParticleShape;
use dem_core::scene::{ParticleSource, Scene};
use dem_core::{Backend, Discharge, Fields, Model, SceneError, Start, State, Summary};
use dem_cpu::{CpuBackend, CpuOptions};
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// dem-validate does not depend on nalgebra itself: its vector type is reached
/// through dem-core's public alias `generate::Placed = (V3, V3)`.
trait FirstOf {
    type T;
}
impl<A, B> FirstOf for (A, B) {
    type T = A;
}
type V3 = <dem_core::scene::generate::Placed as FirstOf>::T;

fn v3(a: [f64; 3]) -> V3 {
    dem_core::real::vec_of::<f64>(a)
}

/// Machine epsilon of f32 (the spacing of f32 numbers just above 1).
const EPS32: f64 = f32::EPSILON as f64;
/// Scenes with at most this many particles get the trajectory check.
const SMALL_SCENE: usize = 32;

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum, Serialize)]
pub enum Candidate {
    /// The GPU backend (f32).
    Gpu,
    /// The CPU backend in f32 (no GPU needed).
    CpuF32,
}

#[derive(Args, Debug)]
pub struct CompareArgs {
    /// Scene file (.ron).
    pub scene: PathBuf,
    /// Output folder [default: out/<scene name>-compare].
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// The backend checked against the CPU reference in f64.
    #[arg(long, value_enum, default_value_t = Candidate::Gpu)]
    pub candidate: Candidate,
    /// Stop at this simulated time, s (overrides the scene's end time).
    #[arg(long)]
    pub until: Option<f64>,
    /// Keep only the first N particles of the scene's list (a reduced run).
    #[arg(long)]
    pub particles: Option<usize>,
    /// Packings (fill seeds) of the reference for the bulk check [default: 3, 2 with --quick].
    #[arg(long)]
    pub seeds: Option<usize>,
    /// Run the candidate at every packing too (default: the first only).
    #[arg(long)]
    pub candidate_all_seeds: bool,
    /// The reduced form for CI: 2 packings, 2 force snapshots.
    #[arg(long)]
    pub quick: bool,
    /// Only check 1 (forces on identical states): no candidate run from the
    /// start, for candidates too slow to run the whole scene (a software GPU).
    #[arg(long)]
    pub forces_only: bool,
    /// Worker threads of the CPU backends [default: one per core].
    #[arg(long, default_value_t = 0)]
    pub threads: usize,
    /// Self-test of the checker: multiply the candidate's contact stiffness by this
    /// factor. The force check must then fail (exit code 1).
    #[arg(long, hide = true)]
    pub perturb_stiffness: Option<f64>,
}

// ---------------------------------------------------------------- report types

#[derive(Serialize, Default, Clone)]
struct ErrorStats {
    /// Particles compared.
    count: usize,
    /// max and median of |candidate - reference| / tolerance (pass: max <= 1).
    max_ratio: f64,
    median_ratio: f64,
    /// max and median of |candidate - reference| / scale, scale = max(|reference|, m g)
    /// for forces and that times the radius for torques.
    max_relative: f64,
    median_relative: f64,
    /// The particle with the largest ratio, its error and tolerance.
    worst_id: Option<u32>,
    worst_error: f64,
    worst_tolerance: f64,
    worst_reference: f64,
    out_of_tolerance: usize,
}

#[derive(Serialize)]
struct SnapshotResult {
    label: String,
    time_s: f64,
    particles_reference: usize,
    particles_candidate: usize,
    same_ids: bool,
    contacts_reference: usize,
    contacts_candidate: usize,
    /// Pairs (and particle-wall element contacts) within 2 delta_d of touching: the
    /// most by which the two contact counts may differ.
    marginal_contacts: usize,
    /// The contacts the geometric pass of the tolerance found (a cross-check).
    contacts_geometric: usize,
    force: ErrorStats,
    torque: ErrorStats,
    passed: bool,
    problems: Vec<String>,
}

#[derive(Serialize)]
struct ForceCheck {
    passed: bool,
    rule: &'static str,
    snapshots: Vec<SnapshotResult>,
}

#[derive(Serialize, Default)]
struct TrajectoryCheck {
    /// "passed", "failed" or "skipped".
    status: String,
    note: String,
    samples: usize,
    sample_interval_s: f64,
    /// Largest |x_c - x_r| / r over particles and samples.
    max_position_deviation_over_radius: f64,
    max_position_deviation_m: f64,
    /// Largest |v_c - v_r| + r |w_c - w_r|, m/s.
    max_velocity_deviation_m_s: f64,
    /// Largest deviation / bound (position and velocity); pass: <= 1 throughout.
    max_ratio: f64,
    /// First sample time at which they parted by more than the bound.
    parted_at_s: Option<f64>,
    position_bound_at_end_m: f64,
    velocity_bound_at_end_m_s: f64,
    candidate_status: String,
}

#[derive(Serialize, Clone)]
struct RunFigures {
    seed: u64,
    status: String,
    fill_mass_kg: f64,
    discharged_count: usize,
    flow: FlowFigures,
    wall_time_s: f64,
}

#[derive(Serialize)]
struct FigureCheck {
    name: &'static str,
    reference: Vec<Option<f64>>,
    mean: Option<f64>,
    sd: Option<f64>,
    /// Student t quantile (two-sided 99 %, K - 1 degrees of freedom).
    t: f64,
    /// 2.576 times the counting (Poisson) sd of the figure, added to the interval.
    resolution: Option<f64>,
    low: Option<f64>,
    high: Option<f64>,
    candidate: Vec<Option<f64>>,
    /// "passed", "failed" or "not comparable" (some run did not reach the figure).
    status: String,
}

#[derive(Serialize, Default)]
struct BulkCheck {
    status: String,
    note: String,
    rule: &'static str,
    reference: Vec<RunFigures>,
    candidate: Vec<RunFigures>,
    figures: Vec<FigureCheck>,
}

#[derive(Serialize)]
struct Report {
    scene: String,
    source: String,
    reference: String,
    candidate: String,
    particles: usize,
    end_time_s: f64,
    time_step_s: f64,
    perturb_stiffness: Option<f64>,
    forces: ForceCheck,
    trajectories: TrajectoryCheck,
    bulk: BulkCheck,
    passed: bool,
    failed: Vec<String>,
    wall_time_s: f64,
}

// ---------------------------------------------------------------- set-up

fn bad(msg: String) -> Failure {
    Failure::BadInput(msg)
}

/// The scene, checked; `seed_shift` is added to every generator seed (other packings).
fn build_model(
    scene: &Scene,
    file: &str,
    seed_shift: u64,
    args: &CompareArgs,
) -> Result<Model, Failure> {
    let mut scene = scene.clone();
    if seed_shift > 0 {
        if let Some(h) = &mut scene.hopper {
            h.fill.seed = h.fill.seed.wrapping_add(seed_shift);
        }
        for p in &mut scene.particles {
            match p {
                ParticleSource::Lattice { seed, .. } | ParticleSource::Random { seed, .. } => {
                    *seed = seed.wrapping_add(seed_shift)
                }
                ParticleSource::Particle { .. } => {}
            }
        }
    }
    let mut model = Model::from_scene(&scene, file)?;
    model.source = file.to_string();
    if let Some(t) = args.until {
        model.end_time = t;
    }
    if let Some(n) = args.particles {
        if n > model.particles.len() {
            return Err(bad(format!(
                "--particles {n}: {file} has only {} particles\n  fix: give at most {}",
                model.particles.len(),
                model.particles.len()
            )));
        }
        model.particles.truncate(n);
        // Ids are the places in the list; keep them 0..N-1 whatever the list was.
        for (k, p) in model.particles.iter_mut().enumerate() {
            p.id = k as u32;
        }
    }
    Ok(model)
}

/// The model with every material's stiffness multiplied by `f` (the checker's self-test).
fn perturbed(model: &Model, f: f64) -> Model {
    let mut m = model.clone();
    let mut mats = m.materials.materials.clone();
    for mat in &mut mats {
        mat.stiffness = match mat.stiffness {
            Stiffness::Normal(k) => Stiffness::Normal(k * f),
            Stiffness::ContactTime(t) => Stiffness::ContactTime(t / f.sqrt()),
        };
    }
    m.materials = MaterialTable::new(mats).expect("the same kinds of stiffness mix as before");
    m
}

struct Engines {
    candidate_kind: Candidate,
    options: CpuOptions,
}

impl Engines {
    fn reference(&self, model: &Model) -> Result<Box<dyn Backend>, Failure> {
        Ok(Box::new(CpuBackend::<f64>::new(model, self.options)?))
    }

    fn candidate(&self, model: &Model) -> Result<Box<dyn Backend>, Failure> {
        match self.candidate_kind {
            Candidate::CpuF32 => Ok(Box::new(CpuBackend::<f32>::new(model, self.options)?)),
            Candidate::Gpu => backends::open(BackendChoice::Gpu, None, model.clone(), self.options)
                .map_err(|e| match e {
                    Failure::BadInput(m) => bad(format!(
                        "--candidate gpu: {m}\n  fix: run on a machine with a GPU, or use --candidate cpu-f32"
                    )),
                    other => other,
                }),
        }
    }
}

// ---------------------------------------------------------------- driving a run

struct Plan {
    /// Sample every this many steps (also the densest-moment search).
    every: u64,
    /// Keep every sample's motion (trajectory check).
    keep_samples: bool,
    /// Fixed snapshots (label, step) of the motion.
    snapshots: Vec<(String, u64)>,
    /// Track the sample with the most contacts up to this step.
    densest_until: Option<u64>,
}

#[derive(Default)]
struct RunLog {
    samples: Vec<State>,
    snapshots: Vec<(String, State)>,
    discharges: Vec<Discharge>,
    end: Summary,
    stopped: Option<String>,
    wall_time_s: f64,
}

fn total_steps(model: &Model) -> u64 {
    (model.end_time / model.time_step).round() as u64
}

fn drive(backend: &mut dyn Backend, model: &Model, plan: &Plan) -> RunLog {
    let started = Instant::now();
    let total = total_steps(model);
    let mut log = RunLog {
        samples: Vec::new(),
        snapshots: Vec::new(),
        discharges: Vec::new(),
        end: Summary::default(),
        stopped: None,
        wall_time_s: 0.0,
    };
    let mut densest: Option<State> = None;
    let mut step = 0u64;
    loop {
        let sample_due = step.is_multiple_of(plan.every) || step == total;
        if sample_due && plan.keep_samples {
            log.samples.push(backend.query(Fields::MOTION));
        }
        for (label, s) in &plan.snapshots {
            if *s == step {
                log.snapshots
                    .push((label.clone(), backend.query(Fields::MOTION)));
            }
        }
        if let Some(until) = plan.densest_until {
            if sample_due && step <= until {
                let c = backend.query(Fields::NONE).summary.contacts;
                if densest.as_ref().is_none_or(|d| c > d.summary.contacts) {
                    densest = Some(backend.query(Fields::MOTION));
                }
            }
        }
        if step >= total {
            break;
        }
        let mut next = ((step / plan.every + 1) * plan.every).min(total);
        for (_, s) in &plan.snapshots {
            if *s > step && *s < next {
                next = *s;
            }
        }
        if let Err(e) = backend.step(next - step) {
            log.stopped = Some(e.to_string());
            break;
        }
        step = backend.query(Fields::NONE).summary.steps;
    }
    if let Some(d) = densest {
        let label = format!("most contacts ({})", d.summary.contacts);
        log.snapshots.push((label, d));
    }
    log.snapshots
        .sort_by(|a, b| a.1.summary.time.total_cmp(&b.1.summary.time));
    log.snapshots
        .dedup_by(|a, b| a.1.summary.steps == b.1.summary.steps);
    log.discharges = backend.discharges();
    log.end = backend.query(Fields::NONE).summary;
    log.wall_time_s = started.elapsed().as_secs_f64();
    log
}

// ---------------------------------------------------------------- check 1: forces

/// Spacing of f32 numbers at |x|.
fn ulp32(x: f64) -> f64 {
    let a = (x.abs() as f32).max(f32::MIN_POSITIVE);
    (f32::from_bits(a.to_bits() + 1) - a) as f64
}

fn norm(v: [f64; 3]) -> f64 {
    v3(v).norm()
}

struct Dyn<'a> {
    init: &'a ParticleInit,
    pos: V3,
    vel: V3,
    omega: V3,
    /// Orientation (w, x, y, z).
    q: [f64; 4],
    /// f32 spacing at the largest coordinate.
    u: f64,
}

/// Per-particle tolerances of force and torque on one state, from the contacts
/// the state has (docs/COMPARE.md, "Check 1").
struct Bounds {
    force: Vec<f64>,
    torque: Vec<f64>,
    marginal: usize,
    contacts: usize,
}

/// The pose of a body for dem-core's contact functions.
fn pose(d: &Dyn) -> Pose<f64> {
    // The particle's own orientation, overwritten: the quaternion type is reached through it.
    let mut u = d.init.orientation;
    let c = &mut u.as_mut_unchecked().coords;
    (c.x, c.y, c.z, c.w) = (d.q[1], d.q[2], d.q[3], d.q[0]);
    u.renormalize();
    Pose::new(d.pos, &u)
}

/// The overlap of a pair in the reference geometry (None: apart).
fn pair_overlap(model: &Model, a: &Dyn, b: &Dyn) -> Option<f64> {
    match (model.shape_of(a.init), model.shape_of(b.init)) {
        (ParticleShape::Sphere { radius: ra }, ParticleShape::Sphere { radius: rb }) => {
            let o = ra + rb - (a.pos - b.pos).norm();
            (o > 0.0).then_some(o)
        }
        (ParticleShape::Polyhedron(pa), ParticleShape::Polyhedron(pb)) => {
            polyhedron_polyhedron(&pa.geometry, &pose(a), &pb.geometry, &pose(b)).map(|m| m.overlap)
        }
        (ParticleShape::Polyhedron(pa), ParticleShape::Sphere { radius }) => {
            polyhedron_sphere(&pa.geometry, &pose(a), &b.pos, *radius).map(|m| m.overlap)
        }
        (ParticleShape::Sphere { radius }, ParticleShape::Polyhedron(pb)) => {
            polyhedron_sphere(&pb.geometry, &pose(b), &a.pos, *radius).map(|m| m.overlap)
        }
    }
    .filter(|o| *o > 0.0)
}

fn wall_overlap(
    model: &Model,
    a: &Dyn,
    e: &dem_core::physics::geometry::WallElement<f64>,
) -> Option<f64> {
    match model.shape_of(a.init) {
        ParticleShape::Sphere { radius } => e.contact(&a.pos, *radius).map(|(g, _)| g.overlap),
        ParticleShape::Polyhedron(p) => {
            polyhedron_wall(&p.geometry, &pose(a), e).map(|m| m.overlap)
        }
    }
    .filter(|o| *o > 0.0)
}

/// One contact's share of the tolerances of its particle(s).
struct ContactBound {
    /// Bound of the error of the contact force, N.
    df: f64,
    /// Bound of the error of its torque on a, and on b, N m.
    dt_a: f64,
    dt_b: f64,
}

#[allow(clippy::too_many_arguments)]
fn contact_bound(
    model: &Model,
    a: &Dyn,
    b: Option<&Dyn>,
    overlap: f64,
    dd: f64,
    k: f64,
    damping_ratio: f64,
    friction: f64,
    rolling: f64,
    marginal: bool,
) -> ContactBound {
    let dt = model.time_step;
    let ma = a.init.mass;
    let m_eff = match b {
        Some(b) => ma * b.init.mass / (ma + b.init.mass),
        None => ma,
    };
    let ia = a.init.inertia.max();
    let i_eff = match b {
        Some(b) => ia * b.init.inertia.max() / (ia + b.init.inertia.max()),
        None => ia,
    };
    let cn = damping_coefficient(k, m_eff, damping_ratio);
    let (rb, vb, wb) = match b {
        Some(b) => (b.init.radius, b.vel, b.omega),
        None => (f64::INFINITY, v3([0.0; 3]), v3([0.0; 3])),
    };
    let ra = a.init.radius;
    let r_min = ra.min(rb);
    let v_rel = (a.vel - vb).norm() + a.omega.norm() * ra + wb.norm() * rb.min(1e300);
    let w_rel = (a.omega - wb).norm();
    // Direction error of the normal.
    let dn = dd / r_min;
    // Rounding of the velocities and the tilt of the normal.
    let dv = EPS32 * (a.vel.norm() + vb.norm() + a.omega.norm() * ra + wb.norm() * rb.min(1e300))
        + v_rel * dn;
    let dw = EPS32 * (a.omega.norm() + wb.norm()) + w_rel * dn;
    let f = k * overlap.max(0.0) + cn * v_rel;
    // Normal force: spring on the overlap error, dashpot on the velocity error,
    // relative rounding of the arithmetic.
    let dfn = k * dd + cn * dv + 8.0 * EPS32 * f;
    // Tangential: Coulomb part mu dF_N; the velocity-capped part moves with the
    // velocity error times m_eff / dt (stick-slip) or (K_t dt + C_t) (a spring
    // that starts at zero after a reset); the whole force turns with the normal.
    let g_t = match model.contact.tangential {
        dem_core::physics::contact_law::TangentialModel::StickSlip => m_eff / dt,
        dem_core::physics::contact_law::TangentialModel::CundallStrack {
            stiffness_ratio,
            damping_ratio,
        } => stiffness_ratio * k * dt + damping_ratio * cn,
    };
    let mut df = (1.0 + friction) * (dfn + f * dn) + 2.0 * g_t * dv;
    if marginal {
        // At the edge of contact the whole force may be there in one backend only:
        // the spring on at most 2 delta_d plus the dashpot and its friction.
        df += (1.0 + friction) * (k * (overlap.max(0.0) + 2.0 * dd) + cn * v_rel);
    }
    // Torque: lever times the force error, force times the error of its point
    // (spheres: a few delta_d; polyhedra: the depth-weighted patch centroid moves by up to
    // its size times delta_d / overlap), rolling and patch torques (mu_r R dF_N, and
    // their spin caps I_eff / dt times the spin error).
    let point_error = |r: f64, poly: bool| {
        if poly {
            2.0 * r * (dd / overlap.max(dd)).min(1.0) + 2.0 * dd
        } else {
            2.0 * dd
        }
    };
    let poly_a = model.shape_of(a.init).polyhedron().is_some();
    let spin = (rolling + friction) * r_min.min(ra) * dfn + 3.0 * i_eff / dt * dw;
    let dt_a = ra * df + f * (1.0 + friction) * point_error(ra, poly_a) + spin;
    let dt_b = match b {
        Some(b) => {
            let poly_b = model.shape_of(b.init).polyhedron().is_some();
            rb * df + f * (1.0 + friction) * point_error(rb, poly_b) + spin
        }
        None => 0.0,
    };
    ContactBound { df, dt_a, dt_b }
}

fn bounds(model: &Model, state: &State) -> Bounds {
    let n = state.ids.len();
    let dyns: Vec<Dyn> = (0..n)
        .map(|k| {
            let p = state.positions[k];
            let q = state.orientations[k];
            Dyn {
                init: &model.particles[state.ids[k] as usize],
                pos: v3(p),
                vel: v3(state.velocities[k]),
                omega: v3(state.angular_velocities[k]),
                q,
                u: ulp32(p.iter().fold(0.0f64, |m, c| m.max(c.abs()))),
            }
        })
        .collect();
    let g = model.gravity.norm();
    let mut force: Vec<f64> = dyns
        .iter()
        .map(|d| 8.0 * EPS32 * d.init.mass * g + 1e-300)
        .collect();
    let mut torque = vec![1e-300; n];
    let (mut marginal, mut contacts) = (0, 0);
    let rolling_on = model.contact.rolling_resistance;
    // Position error of a contact's overlap (docs/COMPARE.md): both bodies' coordinates
    // rounded, then the polyhedron corners transformed in f32 again.
    let delta_d = |a: &Dyn, ub: f64, rb: f64| {
        let poly = model.shape_of(a.init).polyhedron().is_some();
        3f64.sqrt() * (a.u + ub)
            + if poly {
                4.0 * EPS32 * (a.init.radius + rb)
            } else {
                0.0
            }
    };
    // Pairs: sweep along x.
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&i, &j| dyns[i].pos.x.total_cmp(&dyns[j].pos.x));
    let r_max = dyns.iter().map(|d| d.init.radius).fold(0.0, f64::max);
    let u_max = dyns.iter().map(|d| d.u).fold(0.0, f64::max);
    for (s, &i) in order.iter().enumerate() {
        for &j in &order[s + 1..] {
            let (a, b) = (&dyns[i], &dyns[j]);
            if b.pos.x - a.pos.x > 2.0 * r_max + 20.0 * u_max {
                break;
            }
            let dd = delta_d(a, b.u, b.init.radius).max(delta_d(b, a.u, a.init.radius));
            let reach = a.init.radius + b.init.radius + 2.0 * dd;
            if (a.pos - b.pos).norm_squared() >= reach * reach {
                continue;
            }
            let overlap = pair_overlap(model, a, b);
            // Edge of contact: within 2 delta_d of touching (for a near miss, try b moved
            // 2 delta_d towards a along the centre line).
            let near_miss = overlap.is_none() && {
                let shift = (a.pos - b.pos).normalize() * (2.0 * dd);
                let moved = Dyn {
                    pos: b.pos + shift,
                    ..*b
                };
                pair_overlap(model, a, &moved).is_some()
            };
            let is_marginal = near_miss || overlap.is_some_and(|o| o <= 2.0 * dd);
            if overlap.is_none() && !near_miss {
                continue;
            }
            if overlap.is_some() {
                contacts += 1;
            }
            if is_marginal {
                marginal += 1;
            }
            let pair = model.materials.pair(a.init.material, b.init.material);
            let m_eff = a.init.mass * b.init.mass / (a.init.mass + b.init.mass);
            let cb = contact_bound(
                model,
                a,
                Some(b),
                overlap.unwrap_or(0.0),
                dd,
                pair.normal_stiffness(m_eff),
                pair.damping_ratio,
                pair.friction,
                if rolling_on {
                    pair.rolling_friction
                } else {
                    0.0
                },
                is_marginal,
            );
            force[i] += cb.df;
            force[j] += cb.df;
            torque[i] += cb.dt_a;
            torque[j] += cb.dt_b;
        }
    }
    // Walls in place at this time.
    let time = state.summary.time;
    for (i, a) in dyns.iter().enumerate() {
        let dd = delta_d(a, a.u, 0.0);
        for w in model
            .walls
            .iter()
            .filter(|w| w.removed_at.is_none_or(|t| time < t))
        {
            for e in &w.elements {
                let (q, _) = e.closest_point(&a.pos);
                let gap_centre = (a.pos - q).norm();
                if gap_centre > a.init.radius + 2.0 * dd && e.distance(&a.pos) > 0.0 {
                    continue;
                }
                let overlap = wall_overlap(model, a, e);
                let near_miss = overlap.is_none() && {
                    let towards = q - a.pos;
                    let dir = if towards.norm() > 0.0 {
                        towards.normalize()
                    } else {
                        v3([0.0; 3])
                    };
                    let moved = Dyn {
                        pos: a.pos + dir * (2.0 * dd),
                        ..*a
                    };
                    wall_overlap(model, &moved, e).is_some()
                };
                if overlap.is_none() && !near_miss {
                    continue;
                }
                if overlap.is_some() {
                    contacts += 1;
                }
                let is_marginal = near_miss || overlap.is_some_and(|o| o <= 2.0 * dd);
                if is_marginal {
                    marginal += 1;
                }
                let law = model.materials.wall(a.init.material);
                let cb = contact_bound(
                    model,
                    a,
                    None,
                    overlap.unwrap_or(0.0),
                    dd,
                    law.normal_stiffness(a.init.mass),
                    law.damping_ratio,
                    law.friction,
                    if rolling_on {
                        law.rolling_friction
                    } else {
                        0.0
                    },
                    is_marginal,
                );
                force[i] += cb.df;
                torque[i] += cb.dt_a;
            }
        }
    }
    Bounds {
        force,
        torque,
        marginal,
        contacts,
    }
}

fn median(v: &mut [f64]) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn compare_snapshot(
    label: &str,
    snap: &State,
    model: &Model,
    cand_model: &Model,
    reference: &mut dyn Backend,
    candidate: &mut dyn Backend,
) -> Result<SnapshotResult, Failure> {
    reference.reset(Start::Saved(model, snap))?;
    candidate.reset(Start::Saved(cand_model, snap))?;
    let r = reference.query(Fields::ALL);
    let c = candidate.query(Fields::ALL);
    let b = bounds(model, &r);
    let mut problems = Vec::new();
    let mut by_id = vec![usize::MAX; model.particles.len()];
    for (k, id) in c.ids.iter().enumerate() {
        if let Some(slot) = by_id.get_mut(*id as usize) {
            *slot = k;
        }
    }
    let mut same_ids = r.ids.len() == c.ids.len();
    let g = model.gravity.norm();
    let (mut fr, mut fe, mut tr, mut te) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let mut fs = ErrorStats::default();
    let mut ts = ErrorStats::default();
    for (k, id) in r.ids.iter().enumerate() {
        let Some(&kc) = by_id.get(*id as usize).filter(|k| **k != usize::MAX) else {
            same_ids = false;
            continue;
        };
        let p = &model.particles[*id as usize];
        let scale = norm(r.forces[k]).max(p.mass * g).max(1e-300);
        let df = norm(sub(c.forces[kc], r.forces[k]));
        let dtq = norm(sub(c.torques[kc], r.torques[k]));
        let tscale = (norm(r.torques[k])).max(p.mass * g * p.radius).max(1e-300);
        for (stats, err, tol, sc, rv, ratios, rels) in [
            (
                &mut fs,
                df,
                b.force[k],
                scale,
                norm(r.forces[k]),
                &mut fr,
                &mut fe,
            ),
            (
                &mut ts,
                dtq,
                b.torque[k],
                tscale,
                norm(r.torques[k]),
                &mut tr,
                &mut te,
            ),
        ] {
            let ratio = err / tol;
            // NaN counts as out of tolerance.
            if ratio.is_nan() || ratio > 1.0 {
                stats.out_of_tolerance += 1;
            }
            if stats.worst_id.is_none() || ratio.is_nan() || ratio > stats.max_ratio {
                stats.max_ratio = ratio;
                stats.worst_id = Some(*id);
                stats.worst_error = err;
                stats.worst_tolerance = tol;
                stats.worst_reference = rv;
            }
            ratios.push(ratio);
            rels.push(err / sc);
        }
    }
    for (stats, ratios, rels) in [(&mut fs, &mut fr, &mut fe), (&mut ts, &mut tr, &mut te)] {
        stats.count = ratios.len();
        stats.median_ratio = median(ratios);
        stats.max_relative = rels.iter().copied().fold(0.0, f64::max);
        stats.median_relative = median(rels);
    }
    if !same_ids || r.summary.particles != c.summary.particles {
        problems.push(format!(
            "particles differ: reference {} ({} ids), candidate {} ({} ids)",
            r.summary.particles,
            r.ids.len(),
            c.summary.particles,
            c.ids.len()
        ));
    }
    let dc = r.summary.contacts.abs_diff(c.summary.contacts);
    if dc > b.marginal {
        problems.push(format!(
            "contacts differ by {dc} (reference {}, candidate {}), more than the {} at the edge of contact",
            r.summary.contacts, c.summary.contacts, b.marginal
        ));
    }
    if fs.out_of_tolerance > 0 {
        problems.push(format!(
            "{} particles' forces out of tolerance (worst: particle {}, |dF| = {:.3e} N, tolerance {:.3e} N)",
            fs.out_of_tolerance,
            fs.worst_id.unwrap_or(0),
            fs.worst_error,
            fs.worst_tolerance
        ));
    }
    if ts.out_of_tolerance > 0 {
        problems.push(format!(
            "{} particles' torques out of tolerance (worst: particle {}, |dT| = {:.3e} N m, tolerance {:.3e} N m)",
            ts.out_of_tolerance,
            ts.worst_id.unwrap_or(0),
            ts.worst_error,
            ts.worst_tolerance
        ));
    }
    Ok(SnapshotResult {
        label: label.to_string(),
        time_s: snap.summary.time,
        particles_reference: r.summary.particles,
        particles_candidate: c.summary.particles,
        same_ids,
        contacts_reference: r.summary.contacts,
        contacts_candidate: c.summary.contacts,
        marginal_contacts: b.marginal,
        contacts_geometric: b.contacts,
        force: fs,
        torque: ts,
        passed: problems.is_empty(),
        problems,
    })
}

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

// ---------------------------------------------------------------- check 2: trajectories

/// Largest sqrt(K_n / m_eff) of the scene's contacts (pairs and walls).
fn max_omega0(model: &Model) -> f64 {
    let mut w: f64 = 0.0;
    for a in &model.particles {
        let wall = model.materials.wall(a.material);
        w = w.max((wall.normal_stiffness(a.mass) / a.mass).sqrt());
        for b in &model.particles {
            let m_eff = a.mass * b.mass / (a.mass + b.mass);
            let k = model
                .materials
                .pair(a.material, b.material)
                .normal_stiffness(m_eff);
            w = w.max((k / m_eff).sqrt());
        }
    }
    w
}

fn trajectories(
    model: &Model,
    reference: &RunLog,
    candidate: &RunLog,
    every: u64,
) -> TrajectoryCheck {
    let dt = model.time_step;
    let g = model.gravity.norm();
    let w0 = max_omega0(model);
    // Worst-case f32 drift along the reference trajectory (docs/COMPARE.md, "Check 2"):
    // every step's position and velocity increments rounded the same way (a constant
    // increment does exactly that), at the f32 spacing of the largest coordinate and
    // speed of the sample interval; the velocity error integrates into the position.
    let (mut ex, mut ev) = (0.0f64, 0.0f64);
    let mut bounds = Vec::with_capacity(reference.samples.len());
    let mut last_step = 0u64;
    for s in &reference.samples {
        let (mut x_max, mut v_max) = (0.0f64, 0.0f64);
        for (k, p) in s.positions.iter().enumerate() {
            x_max = x_max.max(p.iter().fold(0.0, |m, c| m.max(c.abs())));
            let r = model.particles[s.ids[k] as usize].radius;
            v_max = v_max.max(norm(s.velocities[k]) + r * norm(s.angular_velocities[k]));
        }
        let steps = (s.summary.steps - last_step) as f64;
        last_step = s.summary.steps;
        // The interval's largest speed is not known between samples: use the larger end.
        let (ux, uv) = (ulp32(x_max), ulp32(v_max.max(ev)));
        ex += steps * (0.5 * ux + dt * (ev + 0.25 * steps * uv));
        ev += steps * 0.5 * uv;
        // A contact maps an error on its way in to at most (1 + e) <= 2 times it.
        let bx = 2.0 * ex + ux;
        bounds.push((bx, 2.0 * ev + uv, ux));
    }
    let _ = every;
    let bound = |k: usize, r: &State, c: &State| {
        let (bx, bv, _) = bounds[k];
        // Velocities parted by a timing difference dt' <= bx / v (or sqrt(2 bx / g) near
        // the top of a flight): g dt' in free flight, w0 bx inside a contact.
        let v = r.velocities.iter().map(|v| norm(*v)).fold(0.0, f64::max);
        let timing = if r.summary.contacts > 0 || c.summary.contacts > 0 {
            w0 * bx
        } else if g > 0.0 {
            (g * bx / v.max(1e-300)).min((2.0 * g * bx).sqrt())
        } else {
            0.0
        };
        (bx, bv + timing)
    };
    let mut out = TrajectoryCheck {
        samples: reference.samples.len().min(candidate.samples.len()),
        sample_interval_s: every as f64 * dt,
        candidate_status: candidate
            .stopped
            .clone()
            .unwrap_or_else(|| "finished".into()),
        ..Default::default()
    };
    let mut failed_msg = None;
    for (k, (r, c)) in reference.samples.iter().zip(&candidate.samples).enumerate() {
        let (bx, bv) = bound(k, r, c);
        out.position_bound_at_end_m = bx;
        out.velocity_bound_at_end_m_s = bv;
        let mut ratio: f64 = 0.0;
        if r.ids != c.ids || r.summary.steps != c.summary.steps {
            failed_msg.get_or_insert(format!(
                "at t = {:.6} s the particles differ (reference {}, candidate {})",
                r.summary.time,
                r.ids.len(),
                c.ids.len()
            ));
            out.parted_at_s.get_or_insert(r.summary.time);
            continue;
        }
        for k in 0..r.ids.len() {
            let rad = model.particles[r.ids[k] as usize].radius;
            let dx = norm(sub(c.positions[k], r.positions[k]));
            let dv = norm(sub(c.velocities[k], r.velocities[k]))
                + rad * norm(sub(c.angular_velocities[k], r.angular_velocities[k]));
            out.max_position_deviation_m = out.max_position_deviation_m.max(dx);
            out.max_position_deviation_over_radius =
                out.max_position_deviation_over_radius.max(dx / rad);
            out.max_velocity_deviation_m_s = out.max_velocity_deviation_m_s.max(dv);
            ratio = ratio.max(dx / bx).max(dv / bv);
        }
        out.max_ratio = out.max_ratio.max(ratio);
        if ratio > 1.0 && out.parted_at_s.is_none() {
            out.parted_at_s = Some(r.summary.time);
        }
    }
    let short = candidate.samples.len() < reference.samples.len();
    out.status = if out.parted_at_s.is_none() && !short && candidate.stopped.is_none() {
        "passed".into()
    } else {
        "failed".into()
    };
    out.note = match (failed_msg, out.parted_at_s) {
        (Some(m), _) => m,
        (None, Some(t)) => format!("the trajectories part at t = {t:.6} s"),
        (None, None) if short => "the candidate stopped early".into(),
        _ => format!(
            "bound: twice the worst-case f32 drift of the position and velocity increments along the reference trajectory (w0 = {w0:.3e} 1/s)"
        ),
    };
    out
}

// ---------------------------------------------------------------- check 3: bulk

/// Two-sided 99 % quantile of the normal distribution.
const Z995: f64 = 2.576;

/// Two-sided 99 % quantiles of Student's t, for 1..=30 degrees of freedom.
const T995_TABLE: [f64; 30] = [
    63.657, 9.925, 5.841, 4.604, 4.032, 3.707, 3.499, 3.355, 3.250, 3.169, 3.106, 3.055, 3.012,
    2.977, 2.947, 2.921, 2.898, 2.878, 2.861, 2.845, 2.831, 2.819, 2.807, 2.797, 2.787, 2.779,
    2.771, 2.763, 2.756, 2.750,
];

fn t995(df: usize) -> f64 {
    if df == 0 {
        f64::INFINITY
    } else if df <= 30 {
        T995_TABLE[df - 1]
    } else {
        2.576
    }
}

fn run_figures(seed: u64, log: &RunLog, model: &Model) -> RunFigures {
    let fill = model.total_mass();
    RunFigures {
        seed,
        status: log.stopped.clone().unwrap_or_else(|| "finished".into()),
        fill_mass_kg: fill,
        discharged_count: log.discharges.len(),
        flow: figures(&log.discharges, fill, model.gate_open_time.unwrap_or(0.0)),
        wall_time_s: log.wall_time_s,
    }
}

/// Reads one figure of a run.
type FigureOf = fn(&RunFigures) -> Option<f64>;

fn bulk_figures(reference: &[RunFigures], candidate: &[RunFigures], n: usize) -> Vec<FigureCheck> {
    let mean_mass = reference[0].fill_mass_kg / n.max(1) as f64;
    let pick: [(&'static str, FigureOf); 4] = [
        ("steady_rate_kg_s", |r| r.flow.steady_rate_kg_s),
        ("t50_s", |r| r.flow.t50_s),
        ("t90_s", |r| r.flow.t90_s),
        ("residual_fraction", |r| Some(r.flow.residual_fraction)),
    ];
    let k = reference.len();
    let mut out = Vec::new();
    for (name, f) in pick {
        let refs: Vec<Option<f64>> = reference.iter().map(f).collect();
        let cands: Vec<Option<f64>> = candidate.iter().map(f).collect();
        // Counting (Poisson) noise of the figure, the floor of the spread that 2 or 3
        // packings may by chance not show: a discharge count c has sd sqrt(c) particles;
        // the time of the k-th discharge of a stream of lambda particles/s has sd
        // sqrt(k) / lambda; a rate fitted over n discharges has sd rate / sqrt(n).
        let rates: Vec<f64> = reference
            .iter()
            .filter_map(|r| r.flow.steady_rate_particles_s)
            .collect();
        let lambda = (!rates.is_empty()).then(|| rates.iter().sum::<f64>() / rates.len() as f64);
        let mean_count = reference
            .iter()
            .map(|r| r.discharged_count as f64)
            .sum::<f64>()
            / k as f64;
        let resolution = match name {
            "steady_rate_kg_s" => reference
                .iter()
                .filter_map(|r| r.flow.steady_rate_kg_s)
                .next()
                .map(|r| r / (0.6 * mean_count).max(1.0).sqrt()),
            "t50_s" => lambda.map(|l| (0.5 * n as f64).sqrt() / l),
            "t90_s" => lambda.map(|l| (0.9 * n as f64).sqrt() / l),
            _ => {
                Some(mean_count.max(1.0).sqrt() * mean_mass / reference[0].fill_mass_kg.max(1e-300))
            }
        }
        .map(|sd| Z995 * sd);
        let t = t995(k.saturating_sub(1));
        let mut fc = FigureCheck {
            name,
            reference: refs.clone(),
            mean: None,
            sd: None,
            t,
            resolution,
            low: None,
            high: None,
            candidate: cands.clone(),
            status: "not comparable".into(),
        };
        let all: Option<Vec<f64>> = refs.iter().copied().collect();
        match all {
            Some(v) if k >= 2 => {
                let mean = v.iter().sum::<f64>() / k as f64;
                let var = v.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / (k - 1) as f64;
                let sd = var.sqrt();
                let w = t * sd * (1.0 + 1.0 / k as f64).sqrt() + resolution.unwrap_or(0.0);
                fc.mean = Some(mean);
                fc.sd = Some(sd);
                fc.low = Some(mean - w);
                fc.high = Some(mean + w);
                let inside = cands
                    .iter()
                    .all(|c| c.is_some_and(|c| c >= mean - w && c <= mean + w));
                fc.status = if inside { "passed" } else { "failed" }.into();
            }
            _ => {
                // Some reference run did not reach the figure: it cannot be compared.
                if refs.iter().all(|r| r.is_none()) && cands.iter().any(|c| c.is_some()) {
                    fc.status = "failed".into();
                }
            }
        }
        out.push(fc);
    }
    out
}

// ---------------------------------------------------------------- the command

pub fn compare(args: CompareArgs) -> Result<(), Failure> {
    let started = Instant::now();
    let file = args.scene.display().to_string();
    let text = std::fs::read_to_string(&args.scene).map_err(|e| {
        Failure::from(
            SceneError::new(
                "the file",
                format!("cannot be read: {e}"),
                "check the path and permissions",
            )
            .in_file(&file),
        )
    })?;
    if let Some(t) = args.until {
        if !(t.is_finite() && t > 0.0) {
            return Err(bad(format!(
                "--until {t}: give a positive simulated time in s\n  fix: e.g. --until 0.5"
            )));
        }
    }
    if args.particles == Some(0) {
        return Err(bad(
            "--particles 0: keep at least one particle\n  fix: e.g. --particles 300".into(),
        ));
    }
    let seeds = args.seeds.unwrap_or(if args.quick { 2 } else { 3 });
    if seeds < 2 {
        return Err(bad(format!(
            "--seeds {seeds}: the spread of the reference needs at least 2 packings\n  fix: --seeds 2 or more"
        )));
    }
    if let Some(f) = args.perturb_stiffness {
        if !(f.is_finite() && f > 0.0) {
            return Err(bad(format!(
                "--perturb-stiffness {f}: give a positive factor\n  fix: e.g. 1.5"
            )));
        }
    }
    let scene = Scene::from_ron(&text, &file)?;
    let model = build_model(&scene, &file, 0, &args)?;
    let cand_model = match args.perturb_stiffness {
        Some(f) => perturbed(&model, f),
        None => model.clone(),
    };
    let engines = Engines {
        candidate_kind: args.candidate,
        options: CpuOptions {
            threads: args.threads,
            ..CpuOptions::default()
        },
    };
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| default_out(&format!("{}-compare", model.name)));
    std::fs::create_dir_all(&out).map_err(|e| io_failure(&out, e))?;
    let _ = std::fs::remove_file(out.join("compare.json"));

    let dt = model.time_step;
    let total = total_steps(&model);
    let n = model.particles.len();
    let small = n <= SMALL_SCENE;
    let has_sink = !model.sinks.is_empty();
    let gate_step = model
        .gate_open_time
        .map(|t| (t / dt).round() as u64)
        .filter(|s| *s <= total);
    let every = ((model.output.interval / dt).round() as u64).max(1);
    let mut snaps = Vec::new();
    if !args.quick {
        snaps.push(("start".to_string(), 0));
    }
    match gate_step {
        Some(g) => {
            if !args.quick {
                snaps.push(("gate opening".into(), g));
            }
            if g < total {
                snaps.push(("mid-discharge".into(), (g + total) / 2));
            }
        }
        None => snaps.push(("middle".into(), total / 2)),
    }
    if !args.quick {
        snaps.push(("end".into(), total));
    }
    let plan = Plan {
        every,
        keep_samples: small,
        snapshots: snaps,
        densest_until: Some(gate_step.unwrap_or(total)),
    };

    let mut reference = engines.reference(&model)?;
    let mut candidate = engines.candidate(&cand_model)?;
    let (ref_name, cand_name) = (reference.describe(), candidate.describe());
    eprintln!(
        "comparing '{}' ({} particles, {} s): reference {} against candidate {}{}",
        model.name,
        n,
        model.end_time,
        ref_name,
        cand_name,
        args.perturb_stiffness
            .map_or(String::new(), |f| format!(" (self-test: stiffness x {f})"))
    );
    let ref_log = drive(reference.as_mut(), &model, &plan);
    if let Some(e) = &ref_log.stopped {
        return Err(Failure::Stopped(format!(
            "the reference run stopped at t = {:.4} s: {e}",
            ref_log.end.time
        )));
    }

    // Check 1.
    let mut results = Vec::new();
    for (label, snap) in &ref_log.snapshots {
        results.push(compare_snapshot(
            label,
            snap,
            &model,
            &cand_model,
            reference.as_mut(),
            candidate.as_mut(),
        )?);
    }
    let forces = ForceCheck {
        passed: results.iter().all(|r| r.passed),
        rule: "every particle: |F_c - F_r| <= tol_F and |T_c - T_r| <= tol_T (sums over its contacts of the f32 error bound); particle ids equal; |contacts_c - contacts_r| <= contacts within 2 delta_d of touching",
        snapshots: results,
    };

    // Check 2 (and the candidate run at the scene's own packing, which check 3 uses).
    let run_plan = Plan {
        every,
        keep_samples: small,
        snapshots: Vec::new(),
        densest_until: None,
    };
    let cand_log = if args.forces_only {
        RunLog::default()
    } else {
        candidate.reset(Start::Scene(&cand_model))?;
        drive(candidate.as_mut(), &cand_model, &run_plan)
    };
    let traj = if args.forces_only {
        TrajectoryCheck {
            status: "skipped".into(),
            note: "--forces-only".into(),
            ..Default::default()
        }
    } else if small {
        trajectories(&model, &ref_log, &cand_log, every)
    } else {
        TrajectoryCheck {
            status: "skipped".into(),
            note: format!(
                "{n} particles: a bulk flow is chaotic (f32 and f64 trajectories part within a few collisions); check 3 compares its statistics instead"
            ),
            candidate_status: cand_log.stopped.clone().unwrap_or_else(|| "finished".into()),
            ..Default::default()
        }
    };

    // Check 3.
    let bulk = if args.forces_only {
        BulkCheck {
            status: "skipped".into(),
            note: "--forces-only".into(),
            ..Default::default()
        }
    } else if has_sink && !small {
        let mut refs = vec![run_figures(0, &ref_log, &model)];
        let mut cands = vec![run_figures(0, &cand_log, &cand_model)];
        for s in 1..seeds as u64 {
            let m = build_model(&scene, &file, s, &args)?;
            eprintln!("  reference at packing {} of {seeds}", s + 1);
            reference.reset(Start::Scene(&m))?;
            let log = drive(reference.as_mut(), &m, &run_plan);
            if let Some(e) = &log.stopped {
                return Err(Failure::Stopped(format!(
                    "the reference run at fill seed shift {s} stopped at t = {:.4} s: {e}",
                    log.end.time
                )));
            }
            refs.push(run_figures(s, &log, &m));
            if args.candidate_all_seeds {
                let cm = match args.perturb_stiffness {
                    Some(f) => perturbed(&m, f),
                    None => m.clone(),
                };
                eprintln!("  candidate at packing {} of {seeds}", s + 1);
                candidate.reset(Start::Scene(&cm))?;
                let log = drive(candidate.as_mut(), &cm, &run_plan);
                cands.push(run_figures(s, &log, &cm));
            }
        }
        let figs = bulk_figures(&refs, &cands, n);
        let stopped = cands.iter().any(|c| c.status != "finished");
        let failed = stopped || figs.iter().any(|f| f.status == "failed");
        let comparable = figs.iter().filter(|f| f.status != "not comparable").count();
        BulkCheck {
            status: if failed { "failed" } else { "passed" }.into(),
            note: format!(
                "{} reference packings, candidate at {}; {comparable} of {} figures comparable{}",
                refs.len(),
                cands.len(),
                figs.len(),
                if stopped { "; the candidate run stopped" } else { "" }
            ),
            rule: "each candidate figure in mean +- (t_{K-1, 0.995} sd sqrt(1 + 1/K) + 2.576 sd_count) of the K reference packings: the 99 % prediction interval of one more packing, plus the 99 % range of the figure's counting (Poisson) noise, which 2 or 3 packings may by chance not show",
            reference: refs,
            candidate: cands,
            figures: figs,
        }
    } else {
        BulkCheck {
            status: "skipped".into(),
            note: if has_sink {
                "a small scene: its trajectories are compared instead".into()
            } else {
                "the scene has no sink: no discharge to compare".into()
            },
            ..Default::default()
        }
    };

    let mut failed = Vec::new();
    if !forces.passed {
        failed.push("check 1 (forces on identical states)".to_string());
    }
    if traj.status == "failed" {
        failed.push("check 2 (trajectories)".into());
    }
    if bulk.status == "failed" {
        failed.push("check 3 (bulk discharge)".into());
    }
    let report = Report {
        scene: model.name.clone(),
        source: file.clone(),
        reference: ref_name,
        candidate: cand_name,
        particles: n,
        end_time_s: model.end_time,
        time_step_s: dt,
        perturb_stiffness: args.perturb_stiffness,
        passed: failed.is_empty(),
        failed: failed.clone(),
        forces,
        trajectories: traj,
        bulk,
        wall_time_s: started.elapsed().as_secs_f64(),
    };
    let path = out.join("compare.json");
    let json = serde_json::to_string_pretty(&report).expect("the report serialises");
    std::fs::write(&path, json).map_err(|e| io_failure(&path, e))?;
    print_report(&report, &path);
    if failed.is_empty() {
        Ok(())
    } else {
        let mut msg = format!("out of tolerance: {}", failed.join(", "));
        for s in &report.forces.snapshots {
            for p in &s.problems {
                msg.push_str(&format!(
                    "\n  check 1 at {} (t = {:.4} s): {p}",
                    s.label, s.time_s
                ));
            }
        }
        if report.trajectories.status == "failed" {
            msg.push_str(&format!("\n  check 2: {}", report.trajectories.note));
        }
        for f in &report.bulk.figures {
            if f.status == "failed" {
                msg.push_str(&format!(
                    "\n  check 3: {} = {:?} outside [{}, {}]",
                    f.name,
                    f.candidate,
                    fmt_opt(f.low),
                    fmt_opt(f.high)
                ));
            }
        }
        msg.push_str(&format!("\n  details in {}", path.display()));
        Err(Failure::Stopped(msg))
    }
}

fn fmt_opt(v: Option<f64>) -> String {
    v.map_or("-".into(), |v| format!("{v:.4e}"))
}

fn print_report(r: &Report, path: &Path) {
    println!(
        "scene      {} ({}), {} particles, {} s",
        r.scene, r.source, r.particles, r.end_time_s
    );
    println!("reference  {}", r.reference);
    println!("candidate  {}", r.candidate);
    if let Some(f) = r.perturb_stiffness {
        println!("self-test  candidate stiffness x {f}: the checks should fail");
    }
    println!();
    println!("check 1: forces and torques on identical states");
    println!(
        "  {:<22} {:>8} {:>6} {:>15} {:>9} {:>10} {:>10} {:>10} {:>10}  result",
        "snapshot",
        "t (s)",
        "parts",
        "contacts r/c",
        "marginal",
        "F max/tol",
        "F med/tol",
        "T max/tol",
        "F max rel"
    );
    for s in &r.forces.snapshots {
        println!(
            "  {:<22} {:>8.4} {:>6} {:>15} {:>9} {:>10.3e} {:>10.3e} {:>10.3e} {:>10.3e}  {}",
            s.label,
            s.time_s,
            s.particles_reference,
            format!("{}/{}", s.contacts_reference, s.contacts_candidate),
            s.marginal_contacts,
            s.force.max_ratio,
            s.force.median_ratio,
            s.torque.max_ratio,
            s.force.max_relative,
            if s.passed { "pass" } else { "FAIL" }
        );
        for p in &s.problems {
            println!("      {p}");
        }
    }
    let t = &r.trajectories;
    println!();
    println!("check 2: trajectories   {}", t.status);
    if t.status != "skipped" {
        println!(
            "  {} samples every {:.3e} s; max |dx| = {:.3e} m ({:.3e} r), max |dv| = {:.3e} m/s; max deviation/bound {:.3e}",
            t.samples,
            t.sample_interval_s,
            t.max_position_deviation_m,
            t.max_position_deviation_over_radius,
            t.max_velocity_deviation_m_s,
            t.max_ratio
        );
        println!(
            "  bound at the end: {:.3e} m, {:.3e} m/s; parted: {}",
            t.position_bound_at_end_m,
            t.velocity_bound_at_end_m_s,
            t.parted_at_s
                .map_or("no".into(), |t| format!("at {t:.6} s"))
        );
    }
    println!("  {}", t.note);
    let b = &r.bulk;
    println!();
    println!("check 3: bulk discharge   {}", b.status);
    println!("  {}", b.note);
    if !b.figures.is_empty() {
        println!(
            "  {:<18} {:>34} {:>23} {:>23}  result",
            "figure", "reference packings", "allowed", "candidate"
        );
        let list = |v: &[Option<f64>]| {
            v.iter()
                .map(|x| x.map_or("-".into(), |x| format!("{x:.4}")))
                .collect::<Vec<_>>()
                .join(" ")
        };
        for f in &b.figures {
            println!(
                "  {:<18} {:>34} {:>23} {:>23}  {}",
                f.name,
                list(&f.reference),
                match (f.low, f.high) {
                    (Some(l), Some(h)) => format!("[{l:.4}, {h:.4}]"),
                    _ => "-".into(),
                },
                list(&f.candidate),
                f.status
            );
        }
    }
    println!();
    println!(
        "{} in {:.1} s; wrote {}",
        if r.passed {
            "all checks passed"
        } else {
            "FAILED"
        },
        r.wall_time_s,
        path.display()
    );
}
