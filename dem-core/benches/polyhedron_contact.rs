//! ns per call of the fast polyhedron contact (f64 and f32) against the
//! exact parry reference, for dodecahedra touching face to face and in
//! random poses, a near miss, a far pair, a dodecahedron on a plane and a
//! dodecahedron against a sphere; for the pairs, also with the hint the pair's
//! own test left (the separating axis of a miss).
//!
//! `cargo bench -p dem-core --bench polyhedron_contact -- --warm-up-time 1 --measurement-time 3`

use criterion::{criterion_group, criterion_main, Criterion};
use dem_core::physics::geometry::WallElement;
use dem_core::physics::polyhedron::{ConvexPolyhedron, PlatonicSolid, PolyhedronShape};
use dem_core::physics::polyhedron_contact::exact::{
    exact_distance, exact_polyhedron_polyhedron, exact_polyhedron_sphere, exact_polyhedron_wall,
    ExactShape,
};
use dem_core::physics::polyhedron_contact::{
    polyhedron_polyhedron, polyhedron_polyhedron_hinted, polyhedron_sphere, polyhedron_wall, Pose,
    SatHint,
};
use dem_core::rng::SplitMix64;
use nalgebra::{UnitQuaternion, Vector3};
use std::hint::black_box;

/// Poses per case: the timings are averages over them.
const POSES: usize = 256;

fn cast_pose(p: &Pose<f64>) -> Pose<f32> {
    Pose {
        position: p.position.cast(),
        rotation: p.rotation.cast(),
    }
}

/// The distance along `u` at which two bodies just touch (by parry).
fn touching(
    exact: &ExactShape,
    pa: &Pose<f64>,
    qb: &UnitQuaternion<f64>,
    u: &Vector3<f64>,
    reach: f64,
) -> f64 {
    let (mut lo, mut hi) = (0.0, reach);
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if exact_distance(exact, pa, exact, &Pose::new(pa.position + u * mid, qb)) > 0.0 {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    hi
}

/// Random pairs at a gap drawn by `gap` from touching (< 0: overlap).
fn random_pairs(
    d: &ConvexPolyhedron<f64>,
    exact: &ExactShape,
    seed: u64,
    gap: impl Fn(&mut SplitMix64) -> f64,
) -> Vec<(Pose<f64>, Pose<f64>)> {
    let mut rng = SplitMix64::new(seed);
    let reach = 2.0 * d.bounding_radius;
    (0..POSES)
        .map(|_| {
            let pa = Pose::new(Vector3::zeros(), &rng.unit_quaternion());
            let qb = rng.unit_quaternion();
            let u = rng.unit_vector();
            let s = touching(exact, &pa, &qb, &u, reach) + gap(&mut rng);
            (pa, Pose::new(u * s, &qb))
        })
        .collect()
}

fn log_uniform(rng: &mut SplitMix64, lo: f64, hi: f64) -> f64 {
    10f64.powf(rng.range(lo.log10(), hi.log10()))
}

fn bench_pairs(
    c: &mut Criterion,
    name: &str,
    d: &ConvexPolyhedron<f64>,
    exact: &ExactShape,
    pairs: &[(Pose<f64>, Pose<f64>)],
) {
    let d32: ConvexPolyhedron<f32> = d.cast();
    let pairs32: Vec<_> = pairs
        .iter()
        .map(|(a, b)| (cast_pose(a), cast_pose(b)))
        .collect();
    let mut group = c.benchmark_group(name);
    let mut i = 0;
    group.bench_function("fast f64", |bench| {
        bench.iter(|| {
            i = (i + 1) % pairs.len();
            let (pa, pb) = &pairs[i];
            black_box(polyhedron_polyhedron(d, black_box(pa), d, black_box(pb)))
        })
    });
    // With the hint each pair's own full test left (what the pair-once pass
    // carries from the last step): a separating axis for a miss, none for
    // a touching pair.
    let hints: Vec<SatHint> = pairs
        .iter()
        .map(|(pa, pb)| polyhedron_polyhedron_hinted(d, pa, d, pb, SatHint::None).1)
        .collect();
    group.bench_function("fast f64 hinted", |bench| {
        bench.iter(|| {
            i = (i + 1) % pairs.len();
            let (pa, pb) = &pairs[i];
            black_box(polyhedron_polyhedron_hinted(
                d,
                black_box(pa),
                d,
                black_box(pb),
                black_box(hints[i]),
            ))
        })
    });
    group.bench_function("fast f32", |bench| {
        bench.iter(|| {
            i = (i + 1) % pairs32.len();
            let (pa, pb) = &pairs32[i];
            black_box(polyhedron_polyhedron(
                &d32,
                black_box(pa),
                &d32,
                black_box(pb),
            ))
        })
    });
    group.bench_function("exact parry", |bench| {
        bench.iter(|| {
            i = (i + 1) % pairs.len();
            let (pa, pb) = &pairs[i];
            black_box(exact_polyhedron_polyhedron(
                exact,
                black_box(pa),
                exact,
                black_box(pb),
            ))
        })
    });
    group.finish();
}

fn contacts(c: &mut Criterion) {
    let d = PolyhedronShape::platonic(PlatonicSolid::Dodecahedron, 1.0)
        .unwrap()
        .geometry;
    let exact = ExactShape::new(&d).unwrap();

    // Face to face: a's face 0 on b's opposite face (b unrotated), overlap 1e-3.
    let n = d.faces[0].normal;
    let mut rng = SplitMix64::new(7);
    let face_face: Vec<_> = (0..POSES)
        .map(|_| {
            let q = rng.unit_quaternion();
            let pa = Pose::new(Vector3::zeros(), &q);
            let shift = q * (n * (2.0 * d.faces[0].offset - 1e-3));
            (pa, Pose::new(shift, &q))
        })
        .collect();
    bench_pairs(c, "dodecahedra face-face", &d, &exact, &face_face);

    let touching_pairs = random_pairs(&d, &exact, 11, |r| -log_uniform(r, 1e-6, 0.05));
    bench_pairs(
        c,
        "dodecahedra random touching",
        &d,
        &exact,
        &touching_pairs,
    );

    let near_miss = random_pairs(&d, &exact, 13, |r| log_uniform(r, 1e-4, 0.1));
    bench_pairs(c, "dodecahedra near miss", &d, &exact, &near_miss);

    let far: Vec<_> = (0..POSES)
        .map(|_| {
            let pa = Pose::new(Vector3::zeros(), &rng.unit_quaternion());
            let u = rng.unit_vector();
            (pa, Pose::new(u * 2.2, &rng.unit_quaternion()))
        })
        .collect();
    bench_pairs(c, "dodecahedra far", &d, &exact, &far);

    // On a plane (z = 0) in random orientations, overlap 1e-6..0.05.
    let d32: ConvexPolyhedron<f32> = d.cast();
    let floor = WallElement::Plane {
        point: Vector3::zeros(),
        normal: Vector3::z(),
    };
    let floor32 = WallElement::Plane {
        point: Vector3::<f32>::zeros(),
        normal: Vector3::z(),
    };
    let on_plane: Vec<_> = (0..POSES)
        .map(|_| {
            let q = rng.unit_quaternion();
            let lowest = d
                .vertices
                .iter()
                .map(|v| (q * v).z)
                .fold(f64::INFINITY, f64::min);
            let z = -lowest - log_uniform(&mut rng, 1e-6, 0.05);
            Pose::new(Vector3::new(0.0, 0.0, z), &q)
        })
        .collect();
    let on_plane32: Vec<_> = on_plane.iter().map(cast_pose).collect();
    let mut group = c.benchmark_group("dodecahedron-plane");
    let mut i = 0;
    group.bench_function("fast f64", |bench| {
        bench.iter(|| {
            i = (i + 1) % POSES;
            black_box(polyhedron_wall(&d, black_box(&on_plane[i]), &floor))
        })
    });
    group.bench_function("fast f32", |bench| {
        bench.iter(|| {
            i = (i + 1) % POSES;
            black_box(polyhedron_wall(&d32, black_box(&on_plane32[i]), &floor32))
        })
    });
    group.bench_function("exact parry", |bench| {
        bench.iter(|| {
            i = (i + 1) % POSES;
            black_box(exact_polyhedron_wall(
                &exact,
                black_box(&on_plane[i]),
                &floor,
            ))
        })
    });
    group.finish();

    // A sphere of radius 0.5 touching in random directions, overlap up to 0.05.
    let spheres: Vec<_> = (0..POSES)
        .map(|_| {
            let pa = Pose::new(Vector3::zeros(), &rng.unit_quaternion());
            let u = rng.unit_vector();
            let target = log_uniform(&mut rng, 1e-6, 0.05);
            let (mut lo, mut hi) = (0.0, 2.0);
            for _ in 0..60 {
                let mid = 0.5 * (lo + hi);
                let depth = polyhedron_sphere(&d, &pa, &(u * mid), 0.5).map_or(0.0, |m| m.overlap);
                if depth > target {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            (pa, u * hi)
        })
        .collect();
    let spheres32: Vec<_> = spheres
        .iter()
        .map(|(p, c)| (cast_pose(p), c.cast::<f32>()))
        .collect();
    let mut group = c.benchmark_group("dodecahedron-sphere");
    group.bench_function("fast f64", |bench| {
        bench.iter(|| {
            i = (i + 1) % POSES;
            let (pa, centre) = &spheres[i];
            black_box(polyhedron_sphere(&d, black_box(pa), black_box(centre), 0.5))
        })
    });
    group.bench_function("fast f32", |bench| {
        bench.iter(|| {
            i = (i + 1) % POSES;
            let (pa, centre) = &spheres32[i];
            black_box(polyhedron_sphere(
                &d32,
                black_box(pa),
                black_box(centre),
                0.5f32,
            ))
        })
    });
    group.bench_function("exact parry", |bench| {
        bench.iter(|| {
            i = (i + 1) % POSES;
            let (pa, centre) = &spheres[i];
            black_box(exact_polyhedron_sphere(
                &exact,
                black_box(pa),
                black_box(centre),
                0.5,
            ))
        })
    });
    group.finish();
}

criterion_group!(benches, contacts);
criterion_main!(benches);
