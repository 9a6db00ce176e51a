//! A random dense bed for the critical-step study (bed.rs): beads poured
//! into a box and settled, and the highest eigenfrequency of the settled
//! contact network, from its stiffness matrix.

use super::scenes::{self, Body, R};
use dem_core::rng::SplitMix64;
use dem_core::scene::{ParticleSource, Wall, WallShape};
use dem_core::Fields;
use nalgebra::{DMatrix, Matrix3, UnitQuaternion, Vector3};

const G: f64 = 9.81;
/// Beads along each axis of the pour's lattice, and its pitch (in R).
const SIDE: usize = 6;
const PITCH: f64 = 2.5;
/// Settling: frictionless, this long (s) at a twentieth of t_c, at a low
/// restitution: beads that cannot rub come to rest only through their
/// dashpots (at e = 0.4 and 0.6 s they still moved at 1e-2 m/s; here at 1e-5).
const SETTLE: f64 = 2.0;
const SETTLE_E: f64 = 0.05;

/// The settled bed's network: w_max / sqrt(K / m) and contacts per bead.
#[derive(Clone, Copy, Debug)]
pub struct Network {
    pub omega_max: f64,
    pub mean_contacts: f64,
}

/// The box: a floor and four side walls, SIDE * PITCH radii across.
pub fn walls() -> Vec<Wall> {
    scenes::open_box(0.5 * SIDE as f64 * PITCH * R)
}

/// The beads after the pour has settled, in id order; `None` when a run fails.
pub fn settle() -> Option<Vec<[f64; 3]>> {
    let (m, _) = Body::Sphere.mass_and_half_width();
    let tc = scenes::contact_time(m / 2.0, SETTLE_E);
    let dt = 0.05 * tc;
    let mut rng = SplitMix64::new(2026);
    let half = 0.5 * (SIDE as f64 - 1.0) * PITCH * R;
    let mut particles = Vec::new();
    for k in 0..SIDE {
        for j in 0..SIDE {
            for i in 0..SIDE {
                let jitter = |rng: &mut SplitMix64| rng.range(-0.2, 0.2) * R;
                let p = [
                    i as f64 * PITCH * R - half + jitter(&mut rng),
                    j as f64 * PITCH * R - half + jitter(&mut rng),
                    (1.5 + k as f64 * PITCH) * R + jitter(&mut rng),
                ];
                particles.push(scenes::particle(
                    Body::Sphere,
                    p,
                    [0.0; 3],
                    UnitQuaternion::identity(),
                ));
            }
        }
    }
    let scene = scenes::scene(
        dt,
        [0.0, 0.0, -G],
        scenes::material(SETTLE_E, 0.0),
        particles,
        walls(),
    );
    let model = scenes::model_at(&scene, dt, tc, Default::default()).ok()?;
    let method = super::Method::ALL[0];
    let mut b = method.open(&model).ok()?;
    b.step((SETTLE / dt) as u64).ok()?;
    let st = b.query(Fields::MOTION);
    let mut out = vec![[0.0; 3]; st.ids.len()];
    for (i, &id) in st.ids.iter().enumerate() {
        out[id as usize] = st.positions[i];
    }
    Some(out)
}

/// The beads at `positions` as the restarted bed, each seeded with a random
/// velocity of `seed` m/s per axis.
pub fn restart(positions: &[[f64; 3]], seed: f64) -> Vec<ParticleSource> {
    let mut rng = SplitMix64::new(7);
    positions
        .iter()
        .map(|&p| {
            let mut v = [0.0; 3];
            for x in &mut v {
                *x = if rng.uniform() < 0.5 { -seed } else { seed };
            }
            scenes::particle(Body::Sphere, p, v, UnitQuaternion::identity())
        })
        .collect()
}

/// The contact network of beads at `positions` against plane `walls`: its
/// stiffness matrix (K n n^T for each touching pair and wall contact,
/// translations only), its largest eigenvalue as w_max / sqrt(K / m).
pub fn network(positions: &[[f64; 3]], walls: &[Wall]) -> Network {
    network_within(positions, walls, 0.0)
}

/// The network with gaps up to `reach` (m) counted as contacts.
pub fn network_within(positions: &[[f64; 3]], walls: &[Wall], reach: f64) -> Network {
    let n = positions.len();
    let mut k = DMatrix::<f64>::zeros(3 * n, 3 * n);
    let mut contacts = 0usize;
    let add = |k: &mut DMatrix<f64>, i: usize, j: Option<usize>, normal: Vector3<f64>| {
        let block: Matrix3<f64> = normal * normal.transpose();
        let mut at = |a: usize, b: usize, sign: f64| {
            let mut view = k.fixed_view_mut::<3, 3>(3 * a, 3 * b);
            view += block * sign;
        };
        at(i, i, 1.0);
        if let Some(j) = j {
            at(j, j, 1.0);
            at(i, j, -1.0);
            at(j, i, -1.0);
        }
    };
    for i in 0..n {
        let pi = Vector3::from(positions[i]);
        for (j, pj) in positions.iter().enumerate().skip(i + 1) {
            let d = Vector3::from(*pj) - pi;
            if d.norm() < 2.0 * R + reach {
                add(&mut k, i, Some(j), d.normalize());
                contacts += 2;
            }
        }
        for w in walls {
            if let WallShape::Plane { point, normal } = &w.shape {
                let nrm = Vector3::from(*normal).normalize();
                if (pi - Vector3::from(*point)).dot(&nrm) < R + reach {
                    add(&mut k, i, None, nrm);
                    contacts += 1;
                }
            }
        }
    }
    // Unit K: the eigenvalues are (w / sqrt(K / m))^2 for beads of mass m.
    let top = k
        .symmetric_eigenvalues()
        .iter()
        .fold(0.0f64, |a, &x| a.max(x));
    Network {
        omega_max: top.sqrt(),
        mean_contacts: contacts as f64 / n as f64,
    }
}
