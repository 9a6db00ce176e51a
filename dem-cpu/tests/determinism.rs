//! The reference backend gives the same bits for any number of threads, and
//! the f32 path follows the f64 reference to single-precision accuracy.

mod common;
use common::*;
use dem_core::physics::contact_law::TangentialModel;
use dem_core::scene::{ParticleSource, Region, Shape, Wall, WallShape};
use dem_core::{Backend, Fields};
use dem_cpu::{CpuBackend, CpuOptions};

/// 400 beads poured into a box whose floor is a two-triangle mesh.
fn pile(tangential: TangentialModel) -> Setup {
    let mut m = material(0.45, 0.3);
    m.rolling_friction = 0.01;
    let mut s = Setup::new(1e-5, m);
    s.gravity = [0.0, 0.0, -9.81];
    s.tangential = tangential;
    s.rolling = true;
    let side = 0.06;
    let plane = |point: [f64; 3], normal: [f64; 3]| Wall {
        name: String::new(),
        shape: WallShape::Plane { point, normal },
        removed_at: None,
        material: None,
        motion: None,
    };
    s.walls = vec![
        Wall {
            name: "mesh floor".into(),
            shape: WallShape::Mesh {
                vertices: vec![
                    [0.0, 0.0, 0.0],
                    [side, 0.0, 0.0],
                    [side, side, 0.0],
                    [0.0, side, 0.0],
                ],
                triangles: vec![[0, 1, 2], [0, 2, 3]],
            },
            removed_at: None,
            material: None,
            motion: None,
        },
        plane([0.0; 3], [1.0, 0.0, 0.0]),
        plane([side, 0.0, 0.0], [-1.0, 0.0, 0.0]),
        plane([0.0; 3], [0.0, 1.0, 0.0]),
        plane([0.0, side, 0.0], [0.0, -1.0, 0.0]),
    ];
    s.particles = vec![ParticleSource::Random {
        count: 400,
        shape: Some(Shape::Sphere { radius: R }),
        sizes: None,
        material: "bead".into(),
        region: Region {
            min: [0.0, 0.0, 0.0],
            max: [side, side, 0.12],
        },
        seed: 5,
    }];
    s
}

fn run(s: &Setup, threads: usize, steps: u64) -> dem_core::State {
    let mut b = CpuBackend::<f64>::new(
        &s.model(),
        CpuOptions {
            threads,
            ..Default::default()
        },
    )
    .unwrap();
    b.step(steps).unwrap();
    b.query(Fields::ALL)
}

#[test]
fn one_and_two_threads_give_the_same_bits() {
    for model in [
        TangentialModel::StickSlip,
        TangentialModel::CundallStrack {
            stiffness_ratio: 1.0,
            damping_ratio: 1.0,
        },
    ] {
        let s = pile(model);
        // 0.1 s: the pour lands and piles up, with many contacts and list rebuilds.
        let (one, two) = (run(&s, 1, 10_000), run(&s, 2, 10_000));
        assert!(
            one.summary.contacts > 200,
            "{model:?}: the pile should be in contact: {}",
            one.summary.contacts
        );
        assert_eq!(one, two, "{model:?}: thread count changed the result");
    }
}

/// A 20 cm square floor made of two triangles sharing the diagonal x = y, under gravity.
fn on_two_triangles() -> Setup {
    let mut s = Setup::new(1e-5, material(0.3, 0.3));
    s.gravity = [0.0, 0.0, -9.81];
    s.walls = vec![Wall {
        name: "mesh".into(),
        shape: WallShape::Mesh {
            vertices: vec![
                [-0.1, -0.1, 0.0],
                [0.1, -0.1, 0.0],
                [0.1, 0.1, 0.0],
                [-0.1, 0.1, 0.0],
            ],
            triangles: vec![[0, 1, 2], [0, 2, 3]],
        },
        removed_at: None,
        material: None,
        motion: None,
    }];
    s
}

#[test]
fn a_sphere_resting_on_the_shared_edge_of_two_triangles_feels_one_contact() {
    let mut s = on_two_triangles();
    // On the diagonal x = y, the shared edge.
    s.particles
        .push(sphere([0.02, 0.02, R], [0.0; 3], [0.0; 3]));
    let mut b = s.backend();
    b.step(20_000).unwrap();
    let st = b.query(Fields::ALL);
    assert_eq!(st.summary.contacts, 1);
    let delta = R - st.positions[0][2];
    let expected = mass() * 9.81 / K;
    // One contact carries the weight: the static overlap of a single spring (two would halve it).
    assert!(
        (delta - expected).abs() < 1e-6 * expected,
        "overlap {delta:e} vs {expected:e}"
    );
}

#[test]
fn a_sphere_rolls_across_a_mesh_seam_without_a_kick() {
    // Rolling straight over the shared diagonal must not change its speed (a doubled
    // contact would bounce it up and brake it).
    let mut s = on_two_triangles();
    let v0 = 0.2;
    s.particles.push(sphere(
        [-0.01, 0.0, R - mass() * 9.81 / K],
        [v0, 0.0, 0.0],
        [0.0, v0 / R, 0.0],
    ));
    let mut b = s.backend();
    let mut max_vz = 0.0f64;
    for _ in 0..1000 {
        b.step(10).unwrap(); // 0.1 s at 0.2 m/s: from x = -1 cm over the diagonal (x = 0 at y = 0) to +1 cm
        let st = b.query(Fields::MOTION);
        max_vz = max_vz.max(st.velocities[0][2].abs());
    }
    let st = b.query(Fields::MOTION);
    assert!(
        st.positions[0][0] > 0.009,
        "crossed the seam: x = {}",
        st.positions[0][0]
    );
    assert!(
        (st.velocities[0][0] - v0).abs() < 1e-4 * v0,
        "speed changed to {}",
        st.velocities[0][0]
    );
    assert!(max_vz < 1e-5, "vertical kick {max_vz:e} m/s");
}

fn f32_and_f64(s: &Setup) -> (CpuBackend<f64>, CpuBackend<f32>) {
    let model = s.model();
    let options = CpuOptions {
        threads: 1,
        ..Default::default()
    };
    (
        CpuBackend::new(&model, options).unwrap(),
        CpuBackend::new(&model, options).unwrap(),
    )
}

#[test]
fn the_f32_path_follows_the_f64_reference_in_free_fall() {
    // f32 keeps 24 bits (eps = 6e-8): over the 7,000 steps of a 2.6 cm fall each half-kick
    // rounds the speed by up to eps |v|, so speed and height may drift by up to
    // n eps ~ 4e-4 relative. They must agree to 1e-3.
    let mut s = Setup::new(1e-5, material(0.45, 0.3));
    s.gravity = [0.0, 0.0, -9.81];
    s.walls.push(floor());
    s.particles
        .push(sphere([0.0, 0.0, 0.03], [0.0; 3], [0.0; 3]));
    let (mut a, mut b) = f32_and_f64(&s);
    a.step(7000).unwrap();
    b.step(7000).unwrap();
    let (sa, sb) = (a.query(Fields::MOTION), b.query(Fields::MOTION));
    let (za, zb) = (sa.positions[0][2] - R, sb.positions[0][2] - R);
    assert!(
        (za - zb).abs() < 1e-3 * 0.026,
        "height above contact: {za} vs {zb}"
    );
    let (va, vb) = (sa.velocities[0][2], sb.velocities[0][2]);
    assert!(
        (va - vb).abs() < 1e-3 * va.abs(),
        "falling speed {va} vs {vb}"
    );
}

#[test]
fn the_f32_path_follows_the_f64_reference_through_an_impact() {
    // An impact that starts a quarter step's travel (1.25e-7 m) above touching, so that
    // both touch first at the same step and the same phase of it (a different phase
    // shifts the end-of-contact impulse, up to 2 z w0 dt of the rebound: a numerical,
    // not an f32, effect; f32 holds the start 1e-10 m off, far inside the quarter step,
    // but exactly touching it may count as touching one step earlier). The overlap
    // (1e-5 m) is formed as r - z with ulp(4 mm) = 5e-10 m, 5e-5 relative per step,
    // and each drift rounds the position at its offset's spacing (4.7e-10 m at 4 mm,
    // the offset itself here: the bead lies within V/2 = 7.8 mm of the origin; half of
    // it at most, 1.35e-10 m rms), which over the contact's 84 steps walks by about
    // sqrt(84) 1.35e-10 = 1.2e-9 m, 1.2e-4 of the overlap: the rebound speeds agree to
    // 3e-4 (measured 1.1e-4).
    let mut s = Setup::new(1e-6, material(0.45, 0.3));
    s.walls.push(floor());
    s.particles.push(sphere(
        [0.0, 0.0, R + 0.25 * 0.5 * 1e-6],
        [0.0, 0.0, -0.5],
        [0.0; 3],
    ));
    let (mut a, mut b) = f32_and_f64(&s);
    a.step(300).unwrap();
    b.step(300).unwrap();
    let (sa, sb) = (a.query(Fields::MOTION), b.query(Fields::MOTION));
    let (va, vb) = (sa.velocities[0][2], sb.velocities[0][2]);
    assert!(va > 0.2, "rebounding: {va}");
    assert!((va - vb).abs() < 3e-4 * va, "rebound speed {va} vs {vb}");
}

#[test]
fn a_backend_that_takes_the_particles_equals_one_that_copies_them() {
    let s = pile(TangentialModel::StickSlip);
    let model = s.model();
    let options = CpuOptions {
        threads: 1,
        ..Default::default()
    };
    let mut copied = CpuBackend::<f64>::new(&model, options).unwrap();
    let mut taken = CpuBackend::<f64>::from_model(model, options).unwrap();
    assert_eq!(copied.query(Fields::ALL), taken.query(Fields::ALL));
    copied.step(500).unwrap();
    taken.step(500).unwrap();
    assert_eq!(copied.query(Fields::ALL), taken.query(Fields::ALL));
    // Same skin, so the same list rebuilds (the skin changes speed, never results).
    assert!(
        copied.list_builds() < 100,
        "{} rebuilds in 500 steps",
        copied.list_builds()
    );
    assert_eq!(copied.list_builds(), taken.list_builds());
}

#[test]
fn pair_once_evaluation_gives_the_same_bits_as_the_gather() {
    // The same numbers added in the same order: bitwise equal, for 1 and 2 threads.
    let s = pile(TangentialModel::StickSlip);
    let model = s.model();
    let run = |pairs_once: bool, threads: usize| {
        let options = CpuOptions {
            threads,
            pairs_once: Some(pairs_once),
            ..Default::default()
        };
        let mut b = CpuBackend::<f64>::new(&model, options).unwrap();
        assert_eq!(b.describe().contains("pairs once"), pairs_once);
        b.step(10_000).unwrap(); // 0.1 s: the pour has landed and piled up
        (b.query(Fields::ALL), b.list_builds())
    };
    let gather = run(false, 1);
    assert!(
        gather.0.summary.contacts > 200,
        "the pile is in contact: {}",
        gather.0.summary.contacts
    );
    assert_eq!(gather, run(true, 1));
    assert_eq!(gather, run(true, 2));
}

#[test]
fn in_f32_a_sphere_on_a_mesh_seam_still_feels_one_contact() {
    // Rounding of f32 coordinates separates the two triangles' closest points on their
    // shared edge by ~1e-8 m; the de-duplication tolerance scales with epsilon.
    let mut s = on_two_triangles();
    s.particles
        .push(sphere([0.07, 0.07, R], [0.0; 3], [0.0; 3]));
    let options = CpuOptions {
        threads: 1,
        ..Default::default()
    };
    let mut b = CpuBackend::<f32>::new(&s.model(), options).unwrap();
    b.step(5_000).unwrap();
    assert_eq!(b.query(Fields::NONE).summary.contacts, 1);
}

#[test]
fn a_saved_state_with_a_repeated_particle_is_refused() {
    let s = pile(TangentialModel::StickSlip);
    let model = s.model();
    let mut b = CpuBackend::<f64>::new(
        &model,
        CpuOptions {
            threads: 1,
            ..Default::default()
        },
    )
    .unwrap();
    let mut state = b.query(Fields::MOTION);
    // A bad saved state is bad input (a scene error), not a machine's refusal.
    let scene_error = |e: dem_core::StartError| match e {
        dem_core::StartError::Scene(e) => e,
        other => panic!("expected a scene error, got {other}"),
    };
    state.ids[1] = state.ids[0];
    let err = scene_error(
        b.reset(dem_core::Start::Motion(&model, &state))
            .unwrap_err(),
    );
    assert!(err.problem.contains("appears twice"), "{err}");
    state.ids[1] = 1;
    state.positions[3][0] = f64::NAN;
    let err = scene_error(
        b.reset(dem_core::Start::Motion(&model, &state))
            .unwrap_err(),
    );
    assert!(err.problem.contains("non-finite"), "{err}");
}

/// The pile of `pile`, with a third of the beads replaced by dodecahedra of the
/// same bounding radius (spheres and polyhedra mixed, on the mesh floor).
fn mixed_pile(tangential: TangentialModel) -> Setup {
    let mut s = pile(tangential);
    let ParticleSource::Random { count, region, .. } = s.particles[0].clone() else {
        unreachable!("pile() pours a Random source")
    };
    s.particles = vec![
        ParticleSource::Random {
            count: count / 3,
            shape: Some(Shape::Platonic {
                solid: dem_core::scene::PlatonicSolid::Dodecahedron,
                size: dem_core::scene::PolyhedronSize::Circumradius(R),
            }),
            sizes: None,
            material: "bead".into(),
            region: Region {
                min: region.min,
                max: [region.max[0], region.max[1], region.max[2] / 2.0],
            },
            seed: 9,
        },
        ParticleSource::Random {
            count: count - count / 3,
            shape: Some(Shape::Sphere { radius: R }),
            sizes: None,
            material: "bead".into(),
            region: Region {
                min: [region.min[0], region.min[1], region.max[2] / 2.0],
                max: [region.max[0], region.max[1], region.max[2] * 1.5],
            },
            seed: 10,
        },
    ];
    s
}

#[test]
fn a_pile_of_spheres_and_dodecahedra_gives_the_same_bits_for_any_threads_and_either_sum() {
    for tangential in [
        TangentialModel::StickSlip,
        TangentialModel::CundallStrack {
            stiffness_ratio: 2.0 / 7.0,
            damping_ratio: 1.0,
        },
    ] {
        let model = mixed_pile(tangential).model();
        let run = |pairs_once: bool, threads: usize| {
            let options = CpuOptions {
                threads,
                pairs_once: Some(pairs_once),
                ..Default::default()
            };
            let mut b = CpuBackend::<f64>::new(&model, options).unwrap();
            b.step(20_000).unwrap(); // 0.2 s: both layers have landed
            b.query(Fields::ALL)
        };
        let one = run(false, 1);
        assert!(
            one.summary.contacts > 100,
            "in contact: {}",
            one.summary.contacts
        );
        assert_eq!(one, run(false, 2), "{tangential:?}: threads");
        if !tangential.has_history() {
            assert_eq!(one, run(true, 1), "pair-once sum");
            assert_eq!(one, run(true, 2), "pair-once sum, 2 threads");
        }
    }
}

#[test]
fn pair_once_with_separating_axis_hints_gives_the_bits_of_the_gather() {
    // 120 dodecahedra poured onto the mesh floor. The pair-once pass keeps
    // each pair's separating axis from the last step and tries it first; the
    // gather runs the full test every time. The same bits, while the hints are
    // in use (held by many pairs as the pile forms).
    let mut s = pile(TangentialModel::StickSlip);
    s.particles = vec![ParticleSource::Random {
        count: 120,
        shape: Some(Shape::Platonic {
            solid: dem_core::scene::PlatonicSolid::Dodecahedron,
            size: dem_core::scene::PolyhedronSize::Circumradius(R),
        }),
        sizes: None,
        material: "bead".into(),
        region: Region {
            min: [0.0, 0.0, 0.0],
            max: [0.06, 0.06, 0.04],
        },
        seed: 12,
    }];
    let model = s.model();
    let backend = |pairs_once: bool| {
        let options = CpuOptions {
            threads: 1,
            pairs_once: Some(pairs_once),
            ..Default::default()
        };
        CpuBackend::<f64>::new(&model, options).unwrap()
    };
    let (mut hinted, mut full) = (backend(true), backend(false));
    let mut held = 0;
    for _ in 0..8 {
        hinted.step(1_000).unwrap();
        full.step(1_000).unwrap();
        held = held.max(hinted.separating_axes_held());
        assert_eq!(hinted.query(Fields::ALL), full.query(Fields::ALL));
    }
    assert_eq!(full.separating_axes_held(), 0, "the gather keeps none");
    assert!(held > 100, "pairs holding an axis: {held}");
    let contacts = hinted.query(Fields::ALL).summary.contacts;
    assert!(contacts > 50, "in contact: {contacts}");
}
