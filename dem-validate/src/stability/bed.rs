//! The critical step of dense beds, measured against the single contact's.
//! Two frictionless lattices of beads at their static equilibrium under
//! gravity, so that every contact is pressed and the bed is a linear system
//! of springs: a column of 10 on a floor (coordination 2) and a 4 x 4 x 4
//! cubic bed squeezed between side walls (coordination 6 inside). A small
//! velocity pattern (alternating signs, the highest mode's shape) seeds the
//! modes; the step is bisected between one that keeps the energy bounded
//! and one that lets it grow.
//!
//! The formula: the highest eigenfrequency of the bed's springs, a chain of
//! n masses along each axis, w_max = 2 sqrt(K/m) sin((2n - 1) pi / (2 (2n + 1)))
//! with one end on a wall, 2 sqrt(K/m) sin(n pi / (2 (n + 1))) with both;
//! leapfrog (Verlet, symplectic Euler) is stable for w_max dt < 2 without
//! damping. The single contact's w0 = sqrt(2 K / m) (a pair): the bed's
//! limit is w0 / w_max of it, whatever the number of contacts as such.
//!
//! A third bed is random: 216 beads poured into a box and settled
//! (frictionless, e = 0.05), then restarted. Its
//! w_max is the largest eigenvalue of the settled contact network's
//! stiffness matrix (K n n^T blocks, translations only: frictionless
//! spheres feel no torque; the preload's transverse stiffness, F / L, is
//! some 1e-5 of K and left out).

use super::scenes::{self, Body, K, R};
use super::{poured, Method};
use dem_core::model::time_step::critical_step;
use dem_core::physics::material::damping_ratio;
use dem_core::scene::{ParticleSource, Wall};
use dem_core::Fields;
use nalgebra::UnitQuaternion;

const G: f64 = 9.81;
/// The seed's speed, m/s: its amplitude v / w_max ~ 2e-11 m is far below
/// the top contact's static overlap (~1.3e-8 m), so no contact opens.
const SEED: f64 = 1e-6;
/// Lateral overlap of the cubic bed's squeeze, m.
const SQUEEZE: f64 = 1e-8;
/// Steps of each trial, and the growth of the positions' second difference
/// that calls it unstable (a stable bed's stays within a few times its start).
const STEPS: u64 = 20_000;
const GROWTH: f64 = 1e4;
pub const BISECTIONS: u32 = 14;
/// A settled bed's trial: short, since its slow creep (~1e-5 m/s) changes
/// its network over a long one.
const SETTLED_STEPS: u64 = 4_000;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Bed {
    Column,
    Cubic,
    Poured,
}

impl Bed {
    pub const ALL: [Bed; 3] = [Bed::Column, Bed::Cubic, Bed::Poured];
    /// Particles along each axis.
    const COLUMN: usize = 10;
    const SIDE: usize = 4;

    pub fn label(self) -> &'static str {
        match self {
            Bed::Column => "column of 10 on a floor",
            Bed::Cubic => "cubic bed 4 x 4 x 4 between walls",
            Bed::Poured => "216 beads poured into a box",
        }
    }

    /// w_max / sqrt(K / m) of a lattice: the largest over its chains.
    pub fn omega_max(self) -> f64 {
        use std::f64::consts::PI;
        let one_end = |n: f64| 2.0 * ((2.0 * n - 1.0) * PI / (2.0 * (2.0 * n + 1.0))).sin();
        let both_ends = |n: f64| 2.0 * (n * PI / (2.0 * (n + 1.0))).sin();
        match self {
            Bed::Column => one_end(Self::COLUMN as f64),
            Bed::Cubic => both_ends(Self::SIDE as f64).max(one_end(Self::SIDE as f64)),
            Bed::Poured => unreachable!("a poured bed's w_max is its packing's"),
        }
    }
}

/// One bed's measured critical step beside its formula.
#[derive(Clone, Debug)]
pub struct Critical {
    pub bed: Bed,
    pub method: Method,
    pub e: f64,
    /// dt / t_c (t_c: the pair's contact time at this e).
    pub formula: f64,
    /// The single contact's limit, dt / t_c.
    pub single: f64,
    /// The bracket: the largest stable and the smallest unstable ratio
    /// found; `None` when the ends did not bracket the limit.
    pub measured: Option<(f64, f64)>,
    /// Contacts in force at the start (pairs once, wall contacts).
    pub contacts: usize,
    /// Contacts per bead (a pair counts at both), from the network.
    pub mean_contacts: f64,
}

/// A bed ready to run: its beads (seeded), its walls, and its network's
/// w_max / sqrt(K / m), the formula's for a lattice.
struct Packing {
    particles: Vec<ParticleSource>,
    walls: Vec<Wall>,
    omega_max: f64,
    mean_contacts: f64,
    /// Settled by a run rather than placed at its equilibrium: it creeps,
    /// so its trials are short.
    settled: bool,
}

fn packing(bed: Bed, m: f64) -> Option<Packing> {
    if bed == Bed::Poured {
        let positions = poured::settle()?;
        let walls = poured::walls();
        let net = poured::network(&positions, &walls);
        return Some(Packing {
            particles: poured::restart(&positions, SEED),
            walls,
            omega_max: net.omega_max,
            mean_contacts: net.mean_contacts,
            settled: true,
        });
    }
    let (particles, walls) = lattice(bed, m);
    let net = poured::network(&positions_of(&particles), &walls);
    Some(Packing {
        particles,
        walls,
        omega_max: bed.omega_max(),
        mean_contacts: net.mean_contacts,
        settled: false,
    })
}

fn positions_of(particles: &[ParticleSource]) -> Vec<[f64; 3]> {
    particles
        .iter()
        .filter_map(|p| match p {
            ParticleSource::Particle { position, .. } => Some(*position),
            _ => None,
        })
        .collect()
}

pub fn study(quick: bool) -> Vec<Critical> {
    let methods: Vec<Method> = Method::ALL.into_iter().filter(|m| !m.f32).collect();
    let restitutions: &[f64] = if quick { &[1.0] } else { &[1.0, 0.4] };
    let (m, _) = Body::Sphere.mass_and_half_width();
    let mut out = Vec::new();
    for bed in Bed::ALL {
        let Some(packing) = packing(bed, m) else {
            continue;
        };
        for &method in &methods {
            for &e in restitutions {
                out.push(critical(bed, &packing, method, e));
            }
        }
    }
    out
}

fn critical(bed: Bed, packing: &Packing, method: Method, e: f64) -> Critical {
    let (m, _) = Body::Sphere.mass_and_half_width();
    let tc = scenes::contact_time(m / 2.0, e);
    let w0 = (2.0 * K / m).sqrt();
    let w_max = packing.omega_max * (K / m).sqrt();
    // Central differences with a dashpot on the half-step velocity: w dt <
    // 2 (sqrt(1 + z^2) - z), z the mode's damping ratio. Every pair's dashpot
    // is the same multiple of its spring (C / K = 2 z sqrt(m / 2K)), so a mode
    // of the pairs has z sqrt(lambda / 2) (lambda = (w / sqrt(K/m))^2); the
    // wall contacts' dashpots (m_eff = m) break that a little.
    let z = damping_ratio(e);
    let z_bed = z * (packing.omega_max.powi(2) / 2.0).sqrt();
    let limit = |w: f64, z: f64| critical_step(w, z) / tc;
    let mut c = Critical {
        bed,
        method,
        e,
        formula: limit(w_max, z_bed),
        single: limit(w0, z),
        measured: None,
        contacts: 0,
        mean_contacts: packing.mean_contacts,
    };
    let (mut lo, mut hi) = (0.1, 1.2);
    match (
        grows(packing, method, e, lo * tc),
        grows(packing, method, e, hi * tc),
    ) {
        (Some((false, n)), Some((true, _))) => c.contacts = n,
        _ => return c,
    }
    for _ in 0..BISECTIONS {
        let mid = 0.5 * (lo + hi);
        match grows(packing, method, e, mid * tc) {
            Some((true, _)) => hi = mid,
            Some((false, _)) => lo = mid,
            None => return c,
        }
    }
    c.measured = Some((lo, hi));
    c
}

/// Whether the bed's oscillation grows at step `dt` (a stopped run grows),
/// with the contacts in force after the first step; `None` when the model
/// cannot be built.
///
/// The measure is the positions' second difference from step to step,
/// sum |x_n+1 - 2 x_n + x_n-1|^2: a mode beyond the limit flips sign every
/// step (leapfrog's eigenvalue below -1), which this weighs most, while a
/// settled bed's slow creep hardly feeds it. Positions, not velocities: once
/// such a mode has grown until lightly pressed contacts open, it flips with
/// a steady amplitude, and velocity Verlet's velocity, reported at whole
/// steps, is the mean of two opposite half steps, nearly zero (its energy
/// then called the damped cubic bed stable 13 % past its limit).
fn grows(packing: &Packing, method: Method, e: f64, dt: f64) -> Option<(bool, usize)> {
    let (m, _) = Body::Sphere.mass_and_half_width();
    let tc = scenes::contact_time(m / 2.0, e);
    let scene = scenes::scene(
        dt,
        [0.0, 0.0, -G],
        scenes::material(e, 0.0),
        packing.particles.clone(),
        packing.walls.clone(),
    );
    let model = scenes::model_at(&scene, dt, tc, method.integrator).ok()?;
    let mut b = method.open(&model).ok()?;
    let steps = if packing.settled {
        SETTLED_STEPS
    } else {
        STEPS
    };
    let Some((base, contacts)) = flips(&mut *b) else {
        return Some((true, 0));
    };
    for _ in 0..20 {
        if b.step(steps / 20 - 2).is_err() {
            return Some((true, contacts));
        }
        match flips(&mut *b) {
            Some((a, _)) if a <= GROWTH * base => {}
            _ => return Some((true, contacts)),
        }
    }
    Some((false, contacts))
}

/// The second difference of the positions over the next two steps, summed
/// over the beads, and the contacts in force; `None` when a step fails.
fn flips(b: &mut dyn dem_core::Backend) -> Option<(f64, usize)> {
    let fields = Fields {
        positions: true,
        ..Fields::NONE
    };
    // In id order: a neighbour rebuild may re-sort the backend's own.
    let by_id = |st: &dem_core::State| {
        let mut x = vec![[0.0; 3]; st.ids.len()];
        for (i, &id) in st.ids.iter().enumerate() {
            x[id as usize] = st.positions[i];
        }
        x
    };
    let x0 = by_id(&b.query(fields));
    b.step(1).ok()?;
    let st = b.query(fields);
    let x1 = by_id(&st);
    b.step(1).ok()?;
    let x2 = by_id(&b.query(fields));
    let a: f64 = (0..x0.len())
        .map(|i| {
            (0..3)
                .map(|k| (x2[i][k] - 2.0 * x1[i][k] + x0[i][k]).powi(2))
                .sum::<f64>()
        })
        .sum();
    Some((
        if a.is_finite() { a } else { f64::INFINITY },
        st.summary.contacts,
    ))
}

/// The bed's beads at static equilibrium (each contact pressed by the weight
/// above it, K_n d = w) and its walls.
fn lattice(bed: Bed, m: f64) -> (Vec<ParticleSource>, Vec<Wall>) {
    let (n_side, n_up) = match bed {
        Bed::Column => (1, Bed::COLUMN),
        Bed::Cubic => (Bed::SIDE, Bed::SIDE),
        Bed::Poured => unreachable!("a poured bed is settled, not placed"),
    };
    let squeeze = if n_side > 1 { SQUEEZE } else { 0.0 };
    let pitch = 2.0 * R - squeeze;
    let half = (n_side as f64 - 1.0) * pitch / 2.0;
    let heights: Vec<f64> = (0..n_up)
        .scan(0.0, |top, k| {
            // The contact below bead k carries the n_up - k beads from k up.
            let overlap = (n_up - k) as f64 * m * G / K;
            let z = if k == 0 {
                R - overlap
            } else {
                *top + 2.0 * R - overlap
            };
            *top = z;
            Some(z)
        })
        .collect();
    let mut particles = Vec::new();
    for i in 0..n_side {
        for j in 0..n_side {
            for (k, &z) in heights.iter().enumerate() {
                let sign = if (i + j + k) % 2 == 0 { 1.0 } else { -1.0 };
                let v = if n_side > 1 {
                    [sign * SEED, -sign * SEED, sign * SEED]
                } else {
                    [0.0, 0.0, sign * SEED]
                };
                let p = [i as f64 * pitch - half, j as f64 * pitch - half, z];
                particles.push(scenes::particle(
                    Body::Sphere,
                    p,
                    v,
                    UnitQuaternion::identity(),
                ));
            }
        }
    }
    let walls = if n_side > 1 {
        scenes::open_box(half + R - squeeze)
    } else {
        vec![scenes::floor()]
    };
    (particles, walls)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_chains_highest_frequency_tends_to_twice_the_single_spring() {
        // A long chain's top mode: neighbours in antiphase, w -> 2 sqrt(K/m);
        // ten on a floor: 2 sin(19 pi / 42) = 1.97766.
        assert!((Bed::Column.omega_max() - 1.977_662).abs() < 1e-6);
        assert!(Bed::Column.omega_max() < 2.0);
        // Four between two walls: 2 sin(2 pi / 5) = 1.9021.
        assert!((Bed::Cubic.omega_max() - 1.902_113).abs() < 1e-6);
        assert!(damping_ratio(1.0).abs() < 1e-15);
    }

    #[test]
    fn the_lattices_networks_have_the_chains_highest_frequency() {
        // The stiffness matrix of a lattice's springs separates into its
        // chains: its largest eigenvalue is the chain formula's, to rounding.
        let (m, _) = Body::Sphere.mass_and_half_width();
        for bed in [Bed::Column, Bed::Cubic] {
            let (particles, walls) = lattice(bed, m);
            let net = poured::network(&positions_of(&particles), &walls);
            assert!(
                (net.omega_max / bed.omega_max() - 1.0).abs() < 1e-12,
                "{}: {} against {}",
                bed.label(),
                net.omega_max,
                bed.omega_max()
            );
        }
    }
}
