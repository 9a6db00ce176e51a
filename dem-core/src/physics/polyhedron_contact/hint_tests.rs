//! The separating-axis hint (`polyhedron_polyhedron_hinted`): whatever hint
//! is passed, the result is bitwise that of the full test; along
//! trajectories through near miss, touch and separation the hint carried
//! from step to step turns most misses into one projection.

use super::*;
use crate::physics::polyhedron::{PlatonicSolid, PolyhedronShape};
use crate::rng::SplitMix64;

const SOLIDS: [PlatonicSolid; 5] = [
    PlatonicSolid::Tetrahedron,
    PlatonicSolid::Cube,
    PlatonicSolid::Octahedron,
    PlatonicSolid::Dodecahedron,
    PlatonicSolid::Icosahedron,
];

fn solid(s: PlatonicSolid) -> ConvexPolyhedron<f64> {
    PolyhedronShape::platonic(s, 1.0).unwrap().geometry
}

/// Every number of a manifold as bits, so that equality is bitwise (the
/// sign of a zero included).
fn bits(m: &Option<Manifold<f64>>) -> Option<Vec<u64>> {
    m.map(|m| {
        let mut v: Vec<u64> = [m.overlap, m.weight, m.patch_weight, m.patch_area]
            .iter()
            .map(|x| x.to_bits())
            .collect();
        for w in [m.normal, m.weighted_sum, m.patch_moment] {
            v.extend(w.iter().map(|x| x.to_bits()));
        }
        v
    })
}

/// Every hint a pair of these bodies can be given.
fn all_hints(a: &ConvexPolyhedron<f64>, b: &ConvexPolyhedron<f64>) -> Vec<SatHint> {
    let mut hints = vec![SatHint::None];
    hints.extend((0..a.faces.len()).map(|f| SatHint::FaceA(f as u8)));
    hints.extend((0..b.faces.len()).map(|f| SatHint::FaceB(f as u8)));
    for ea in 0..a.edges.len() {
        hints.extend((0..b.edges.len()).map(|eb| SatHint::Edges(ea as u8, eb as u8)));
    }
    hints
}

/// Whether the hint's own axis separates the pair (the edge pair's only
/// where its Gauss arcs cross, the case in which it is a true axis), with
/// no regard to whether the full test would visit it.
fn axis_separates(
    a: &ConvexPolyhedron<f64>,
    pa: &Pose<f64>,
    b: &ConvexPolyhedron<f64>,
    pb: &Pose<f64>,
    hint: SatHint,
) -> bool {
    let b_to_a = RigidMap::between(pa, pb);
    let a_to_b = b_to_a.inverse();
    let lowest =
        |p: &ConvexPolyhedron<f64>, q: &ConvexPolyhedron<f64>, map: &RigidMap<f64>, f: usize| {
            let face = &p.faces[f];
            let n = map.vector(&face.normal);
            let offset = face.offset + n.dot(&map.shift);
            q.vertices
                .iter()
                .map(|v| n.dot(v) - offset)
                .fold(huge(), min_of)
        };
    match hint {
        SatHint::None => false,
        SatHint::FaceA(f) => lowest(a, b, &a_to_b, f as usize) >= 0.0,
        SatHint::FaceB(f) => lowest(b, a, &b_to_a, f as usize) >= 0.0,
        SatHint::Edges(ea, eb) => {
            // Trusting the edge alone: the test with pruning switched off.
            edges_separate(a, b, &b_to_a, &a_to_b, huge::<f64>(), ea, eb)
        }
    }
}

/// The distance along `u` at which b (turned by `qb`) starts to touch a,
/// by bisection on the rule itself.
fn touching_distance(
    a: &ConvexPolyhedron<f64>,
    pa: &Pose<f64>,
    b: &ConvexPolyhedron<f64>,
    qb: &UnitQuaternion<f64>,
    u: &Vector3<f64>,
) -> f64 {
    let (mut lo, mut hi) = (0.0, a.bounding_radius + b.bounding_radius);
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if polyhedron_polyhedron(a, pa, b, &Pose::new(u * mid, qb)).is_some() {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    hi
}

#[test]
fn any_hint_gives_the_bits_of_the_full_test_near_touching() {
    // Poses within 1e-9..1e-4 of first touch, in and out, where the pruning
    // and the witness decide (the tie tolerance is 2e-6 here): every face of
    // a and of b and every edge pair as the hint, against the full test.
    let mut rng = SplitMix64::new(21);
    let (mut trusted, mut refused_contact) = (0usize, 0usize);
    for s in SOLIDS {
        let (a, b) = (solid(s), solid(s));
        let hints = all_hints(&a, &b);
        for _ in 0..12 {
            let pa = Pose::new(Vector3::zeros(), &rng.unit_quaternion());
            let qb = rng.unit_quaternion();
            let u = rng.unit_vector();
            let d0 = touching_distance(&a, &pa, &b, &qb, &u);
            for k in 0..8 {
                let gap = 10f64.powf(rng.range(-9.0, -4.0)) * if k % 2 == 0 { 1.0 } else { -1.0 };
                let pb = Pose::new(u * (d0 + gap), &qb);
                let full = polyhedron_polyhedron(&a, &pa, &b, &pb);
                let want = bits(&full);
                for &h in &hints {
                    let (got, next) = polyhedron_polyhedron_hinted(&a, &pa, &b, &pb, h);
                    assert_eq!(bits(&got), want, "{s:?} gap {gap:e} hint {h:?}");
                    if got.is_some() {
                        assert_eq!(next, SatHint::None);
                    }
                    let b_to_a = RigidMap::between(&pa, &pb);
                    let tol = TIE_TOLERANCE * 2.0;
                    if hint_separates(&a, &b, &b_to_a, &b_to_a.inverse(), tol, h) {
                        trusted += 1;
                    }
                    // The case the pruning check is for: the axis separates,
                    // yet the full test (pruned, with a witness) finds contact.
                    if full.is_some() && axis_separates(&a, &pa, &b, &pb, h) {
                        refused_contact += 1;
                    }
                }
            }
        }
    }
    assert!(trusted > 100, "hints trusted: {trusted}");
    println!("trusted {trusted}, separating axes the full test overrules {refused_contact}");
}

/// Steps along which b passes a: from apart (5 % beyond the bounding
/// spheres), closest at 30 % of the way from the inspheres' touching to the
/// bounding spheres' (most pass through contact, some only near), and out
/// again, both bodies turning.
fn trajectory(
    body: &ConvexPolyhedron<f64>,
    rng: &mut SplitMix64,
    steps: usize,
) -> Vec<(Pose<f64>, Pose<f64>)> {
    let inradius = body.faces.iter().map(|f| f.offset).fold(huge(), min_of);
    let far = 2.1 * body.bounding_radius;
    let near = 2.0 * inradius + 0.3 * 2.0 * (body.bounding_radius - inradius);
    let (qa0, qb0) = (rng.unit_quaternion(), rng.unit_quaternion());
    let (wa, wb) = (rng.unit_vector() * 0.5, rng.unit_vector() * 0.5);
    let u = rng.unit_vector();
    let side = u.cross(&rng.unit_vector()).normalize() * rng.range(0.0, 0.4);
    (0..steps)
        .map(|k| {
            let t = k as f64 / (steps - 1) as f64;
            let qa = UnitQuaternion::from_scaled_axis(wa * t) * qa0;
            let qb = UnitQuaternion::from_scaled_axis(wb * t) * qb0;
            let d = far - (far - near) * (std::f64::consts::PI * t).sin();
            (
                Pose::new(Vector3::zeros(), &qa),
                Pose::new(u * d + side * (t - 0.5), &qb),
            )
        })
        .collect()
}

fn cast(p: &Pose<f64>) -> Pose<f32> {
    Pose {
        position: p.position.cast(),
        rotation: p.rotation.cast(),
    }
}

#[test]
fn a_hint_carried_along_a_trajectory_gives_the_full_bits_and_skips_most_misses() {
    let mut rng = SplitMix64::new(5);
    for s in SOLIDS {
        let (a, b) = (solid(s), solid(s));
        // The f32 path (the CPU backend in f32, the shader's twin) carries its own.
        let (a32, b32): (ConvexPolyhedron<f32>, ConvexPolyhedron<f32>) = (a.cast(), b.cast());
        // Misses inside the bounding spheres, and those a hint settled, by kind.
        let (mut misses, mut touching) = (0usize, 0usize);
        let mut settled = [0usize; 3];
        let mut hinted32 = 0usize;
        for _ in 0..24 {
            let (mut hint, mut hint32) = (SatHint::None, SatHint::None);
            for (pa, pb) in trajectory(&a, &mut rng, 500) {
                let (pa32, pb32) = (cast(&pa), cast(&pb));
                let full32 = polyhedron_polyhedron(&a32, &pa32, &b32, &pb32);
                let (got32, next32) =
                    polyhedron_polyhedron_hinted(&a32, &pa32, &b32, &pb32, hint32);
                // Debug prints each float so that it reads back to the same bits.
                assert_eq!(
                    format!("{got32:?}"),
                    format!("{full32:?}"),
                    "{s:?} f32 hint {hint32:?}"
                );
                hinted32 += (next32 != SatHint::None) as usize;
                hint32 = next32;
                let full = polyhedron_polyhedron(&a, &pa, &b, &pb);
                let b_to_a = RigidMap::between(&pa, &pb);
                let reach = a.bounding_radius + b.bounding_radius;
                let near = b_to_a.shift.norm() < reach;
                let tol = TIE_TOLERANCE * reach;
                if near && hint_separates(&a, &b, &b_to_a, &b_to_a.inverse(), tol, hint) {
                    let kind = match hint {
                        SatHint::FaceA(_) => 0,
                        SatHint::FaceB(_) => 1,
                        _ => 2,
                    };
                    settled[kind] += 1;
                }
                let (got, next) = polyhedron_polyhedron_hinted(&a, &pa, &b, &pb, hint);
                assert_eq!(bits(&got), bits(&full), "{s:?} hint {hint:?}");
                misses += (near && full.is_none()) as usize;
                touching += full.is_some() as usize;
                hint = next;
            }
        }
        assert!(
            hinted32 > misses / 2,
            "{s:?}: f32 steps with a hint {hinted32}"
        );
        let total: usize = settled.iter().sum();
        println!("{s:?}: {touching} touching, {misses} misses, settled by a hint {settled:?}");
        assert!(touching > 500, "{s:?}: touching steps {touching}");
        // Steps are large here (1e-3 of the radius): the axis changes
        // often, but most misses still keep last step's.
        assert!(
            total * 10 > misses * 7,
            "{s:?}: {total} of {misses} misses by a hint"
        );
        assert!(settled.iter().all(|&n| n > 0), "{s:?}: {settled:?}");
    }
}

#[test]
fn an_edge_pair_the_pruning_would_hide_is_not_trusted() {
    // Cubes 1.5 apart, b slightly turned: every edge of a has both ends at
    // least 0.25 outside b's face towards a, so the first edge search skips
    // it. Edge pairs whose axis separates are then not trusted as hints (the
    // full test would not look at them first); faces that separate are.
    let c = solid(PlatonicSolid::Cube);
    let pa = Pose::new(Vector3::zeros(), &UnitQuaternion::identity());
    let pb = Pose::new(
        Vector3::new(1.5, 0.0, 0.0),
        &UnitQuaternion::from_scaled_axis(Vector3::new(0.1, 0.2, 0.3)),
    );
    let b_to_a = RigidMap::between(&pa, &pb);
    let a_to_b = b_to_a.inverse();
    let tol = TIE_TOLERANCE * 2.0 * c.bounding_radius;
    let mut separating_edges = 0;
    for h in all_hints(&c, &c) {
        if !axis_separates(&c, &pa, &c, &pb, h) {
            continue;
        }
        let trusted = hint_separates(&c, &c, &b_to_a, &a_to_b, tol, h);
        match h {
            SatHint::Edges(ea, _) => {
                assert!(may_be_pruned(&c, &c.edges[ea as usize], &c, &b_to_a, tol));
                assert!(!trusted, "{h:?}");
                separating_edges += 1;
            }
            _ => assert!(trusted, "{h:?}"),
        }
    }
    assert!(separating_edges > 0);
    // The full test still finds the pair apart, and says by which face.
    let (m, hint) = polyhedron_polyhedron_hinted(&c, &pa, &c, &pb, SatHint::None);
    assert!(m.is_none());
    assert!(
        matches!(hint, SatHint::FaceA(_) | SatHint::FaceB(_)),
        "{hint:?}"
    );
}
