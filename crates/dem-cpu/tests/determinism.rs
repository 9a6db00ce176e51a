//! The reference backend gives the same bits for any number of threads, and
//! the f32 path follows the f64 reference to single-precision accuracy.

mod common;
use common::*;
use dem_core::contact_law::TangentialModel;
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
        },
        plane([0.0; 3], [1.0, 0.0, 0.0]),
        plane([side, 0.0, 0.0], [-1.0, 0.0, 0.0]),
        plane([0.0; 3], [0.0, 1.0, 0.0]),
        plane([0.0, side, 0.0], [0.0, -1.0, 0.0]),
    ];
    s.particles = vec![ParticleSource::Random {
        count: 400,
        shape: Shape::Sphere { radius: R },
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
            one.summary.contacts > 300,
            "{model:?}: the pile should be in contact: {}",
            one.summary.contacts
        );
        assert_eq!(one, two, "{model:?}: thread count changed the result");
    }
}

#[test]
fn a_sphere_resting_on_the_shared_edge_of_two_triangles_feels_one_contact() {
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
    }];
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
    }];
    let v0 = 0.2;
    s.particles.push(sphere(
        [-0.03, 0.0, R - mass() * 9.81 / K],
        [v0, 0.0, 0.0],
        [0.0, v0 / R, 0.0],
    ));
    let mut b = s.backend();
    let mut max_vz = 0.0f64;
    for _ in 0..300 {
        b.step(10).unwrap(); // 0.03 s: crosses the diagonal at x = 0
        let st = b.query(Fields::MOTION);
        max_vz = max_vz.max(st.velocities[0][2].abs());
    }
    let st = b.query(Fields::MOTION);
    assert!(st.positions[0][0] > 0.02, "crossed the seam");
    assert!(
        (st.velocities[0][0] - v0).abs() < 1e-4 * v0,
        "speed changed to {}",
        st.velocities[0][0]
    );
    assert!(max_vz < 1e-5, "vertical kick {max_vz:e} m/s");
}

#[test]
fn the_f32_path_follows_the_f64_reference() {
    // A bead bouncing on a floor for 0.2 s (three impacts). f32 keeps 7 digits; rounding of
    // positions of order 1e-2 m is 1e-9 m per step against overlaps of 1e-5 m, and the
    // trajectory is not chaotic, so the two agree to about 1e-5 relative in position.
    let mut s = Setup::new(1e-5, material(0.45, 0.3));
    s.gravity = [0.0, 0.0, -9.81];
    s.walls.push(floor());
    s.particles
        .push(sphere([0.0, 0.0, 0.03], [0.1, 0.0, 0.0], [0.0; 3]));
    let model = s.model();
    let options = CpuOptions {
        threads: 1,
        ..Default::default()
    };
    let mut a = CpuBackend::<f64>::new(&model, options).unwrap();
    let mut b = CpuBackend::<f32>::new(&model, options).unwrap();
    for _ in 0..20 {
        a.step(1000).unwrap();
        b.step(1000).unwrap();
        let (sa, sb) = (a.query(Fields::MOTION), b.query(Fields::MOTION));
        for k in 0..3 {
            let (pa, pb) = (sa.positions[0][k], sb.positions[0][k]);
            assert!(
                (pa - pb).abs() < 1e-5 * 0.03 + 1e-7,
                "t = {}: axis {k}: {pa} vs {pb}",
                sa.summary.time
            );
        }
        let (va, vb) = (sa.velocities[0][2], sb.velocities[0][2]);
        assert!(
            (va - vb).abs() < 1e-3 * va.abs().max(0.1),
            "t = {}: vz {va} vs {vb}",
            sa.summary.time
        );
    }
}
