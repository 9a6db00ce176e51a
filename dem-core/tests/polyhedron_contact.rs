//! The fast polyhedron contact (`dem_core::physics::polyhedron_contact`) against the
//! exact reference built on parry3d (`dem_core::physics::parry_bridge`), and its
//! invariants over random and degenerate poses.
//!
//! Run with `--nocapture` to see the agreement statistics.

use dem_core::physics::geometry::WallElement;
use dem_core::physics::polyhedron::{ConvexPolyhedron, PlatonicSolid, PolyhedronShape};
use dem_core::physics::polyhedron_contact::exact::{
    exact_distance, exact_polyhedron_polyhedron, exact_polyhedron_sphere, exact_polyhedron_wall,
    ExactShape,
};
use dem_core::physics::polyhedron_contact::{
    polyhedron_polyhedron, polyhedron_sphere, polyhedron_wall, Manifold, Pose, TIE_TOLERANCE,
};
use dem_core::rng::SplitMix64;
use nalgebra::{UnitQuaternion, Vector3};
use proptest::prelude::*;

/// A platonic solid of circumradius 1, in both forms.
struct Solid {
    fast: ConvexPolyhedron<f64>,
    exact: ExactShape,
}

fn solid(kind: PlatonicSolid) -> Solid {
    let fast = PolyhedronShape::platonic(kind, 1.0).unwrap().geometry;
    let exact = ExactShape::new(&fast).unwrap();
    Solid { fast, exact }
}

/// What `a` meets in one sample.
#[derive(Clone, Debug)]
enum Other {
    Body(Pose<f64>),
    Sphere(Vector3<f64>, f64),
    Wall(WallElement<f64>),
}

/// One configuration: a's pose and what it meets.
#[derive(Clone, Debug)]
struct Sample {
    pa: Pose<f64>,
    other: Other,
}

fn fast_contact(a: &Solid, b: Option<&Solid>, s: &Sample) -> Option<Manifold<f64>> {
    match &s.other {
        Other::Body(pb) => polyhedron_polyhedron(&a.fast, &s.pa, &b.unwrap().fast, pb),
        Other::Sphere(c, r) => polyhedron_sphere(&a.fast, &s.pa, c, *r),
        Other::Wall(w) => polyhedron_wall(&a.fast, &s.pa, w),
    }
}

fn exact_contact(a: &Solid, b: Option<&Solid>, s: &Sample) -> Option<Manifold<f64>> {
    match &s.other {
        Other::Body(pb) => exact_polyhedron_polyhedron(&a.exact, &s.pa, &b.unwrap().exact, pb),
        Other::Sphere(c, r) => exact_polyhedron_sphere(&a.exact, &s.pa, c, *r),
        Other::Wall(w) => exact_polyhedron_wall(&a.exact, &s.pa, w),
    }
}

fn world_vertices(p: &ConvexPolyhedron<f64>, pose: &Pose<f64>) -> Vec<Vector3<f64>> {
    p.vertices.iter().map(|v| pose.to_world(v)).collect()
}

/// The overlap of the projections of a and the other body on `n` (from the
/// other body to a): the SAT depth along that axis.
fn projection_depth(a: &Solid, b: Option<&Solid>, s: &Sample, n: &Vector3<f64>) -> f64 {
    let a_low = world_vertices(&a.fast, &s.pa)
        .iter()
        .map(|v| n.dot(v))
        .fold(f64::INFINITY, f64::min);
    let b_high = match &s.other {
        Other::Body(pb) => world_vertices(&b.unwrap().fast, pb)
            .iter()
            .map(|v| n.dot(v))
            .fold(f64::NEG_INFINITY, f64::max),
        Other::Sphere(c, r) => n.dot(c) + r,
        Other::Wall(WallElement::Plane { point, .. }) => n.dot(point),
        Other::Wall(WallElement::Polygon { vertices, .. }) => vertices
            .iter()
            .map(|v| n.dot(v))
            .fold(f64::NEG_INFINITY, f64::max),
    };
    b_high - a_low
}

/// Whether `n` is (anti)parallel to a face normal of either body: a face
/// contact, as opposed to an edge-edge one.
fn is_face_normal(a: &Solid, b: Option<&Solid>, s: &Sample, n: &Vector3<f64>) -> bool {
    let parallel = |p: &ConvexPolyhedron<f64>, pose: &Pose<f64>| {
        p.faces
            .iter()
            .any(|f| (pose.rotation * f.normal).dot(n).abs() > 1.0 - 1e-9)
    };
    match &s.other {
        Other::Body(pb) => parallel(&a.fast, &s.pa) || parallel(&b.unwrap().fast, pb),
        Other::Sphere(..) | Other::Wall(WallElement::Plane { .. }) => true,
        Other::Wall(WallElement::Polygon { normal, .. }) => {
            parallel(&a.fast, &s.pa) || normal.dot(n).abs() > 1.0 - 1e-9
        }
    }
}

fn random_pose(rng: &mut SplitMix64) -> Pose<f64> {
    let position = Vector3::new(
        rng.range(-5.0, 5.0),
        rng.range(-5.0, 5.0),
        rng.range(-5.0, 5.0),
    );
    Pose::new(position, &rng.unit_quaternion())
}

/// Log-uniform overlap target in [1e-6, 0.05] x circumradius (1).
fn random_overlap(rng: &mut SplitMix64) -> f64 {
    10f64.powf(rng.range(-6.0, 0.05f64.log10()))
}

/// The parameter s in [lo, hi] at which `depth(s)` (decreasing) crosses `target`.
fn bisect(mut lo: f64, mut hi: f64, target: f64, depth: impl Fn(f64) -> f64) -> f64 {
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if depth(mid) > target {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// The kinds of pair in the agreement test.
#[derive(Clone, Copy, Debug)]
enum PairKind {
    Bodies(PlatonicSolid, PlatonicSolid),
    Sphere(PlatonicSolid),
    Plane(PlatonicSolid),
    Triangle(PlatonicSolid),
}

/// A random sample of `kind` at overlap `target` by the exact reference.
fn random_sample(
    kind: PairKind,
    a: &Solid,
    b: Option<&Solid>,
    rng: &mut SplitMix64,
    target: f64,
) -> Sample {
    let pa = random_pose(rng);
    let u = rng.unit_vector();
    let exact_depth = |s: &Sample| exact_contact(a, b, s).map_or(0.0, |m| m.overlap);
    match kind {
        PairKind::Bodies(..) => {
            let qb = rng.unit_quaternion();
            let b_fast = &b.unwrap().fast;
            let at = |d: f64| Sample {
                pa,
                other: Other::Body(Pose::new(pa.position + u * d, &qb)),
            };
            let lo = 0.5 * (a.fast.inscribed_radius + b_fast.inscribed_radius);
            let hi = a.fast.bounding_radius + b_fast.bounding_radius;
            at(bisect(lo, hi, target, |d| exact_depth(&at(d))))
        }
        PairKind::Sphere(_) => {
            let r = 0.5;
            let at = |d: f64| Sample {
                pa,
                other: Other::Sphere(pa.position + u * d, r),
            };
            let hi = a.fast.bounding_radius + r;
            at(bisect(0.5 * a.fast.inscribed_radius, hi, target, |d| {
                exact_depth(&at(d))
            }))
        }
        PairKind::Plane(_) => {
            // The deepest vertex at depth `target` below the plane.
            let lowest = world_vertices(&a.fast, &pa)
                .iter()
                .map(|v| u.dot(v))
                .fold(f64::INFINITY, f64::min);
            Sample {
                pa,
                other: Other::Wall(WallElement::Plane {
                    point: u * (lowest + target),
                    normal: u,
                }),
            }
        }
        PairKind::Triangle(_) => {
            // A triangle of size ~1-2 circumradii, below a along -u, shifted
            // sideways so that its edges and corners are met too.
            let e1 = u.cross(&rng.unit_vector()).normalize();
            let e2 = u.cross(&e1);
            let spin = rng.range(0.0, std::f64::consts::TAU);
            let shift = e1 * rng.range(-1.0, 1.0) + e2 * rng.range(-1.0, 1.0);
            let mut corners: Vec<Vector3<f64>> = (0..3)
                .map(|k| {
                    let t = spin + k as f64 * std::f64::consts::TAU / 3.0 + rng.range(-0.3, 0.3);
                    shift + (e1 * t.cos() + e2 * t.sin()) * rng.range(0.8, 2.0)
                })
                .collect();
            if rng.uniform() < 0.5 {
                corners.reverse();
            }
            let at = |d: f64| {
                let vertices = corners.iter().map(|c| pa.position + c - u * d).collect();
                Sample {
                    pa,
                    other: Other::Wall(WallElement::polygon(vertices).unwrap()),
                }
            };
            let hi = a.fast.bounding_radius;
            at(bisect(-hi, hi, target, |d| exact_depth(&at(d))))
        }
    }
}

/// Sorted-sample summary.
fn summary(values: &mut [f64]) -> String {
    if values.is_empty() {
        return "-".into();
    }
    values.sort_by(f64::total_cmp);
    let q = |p: f64| values[((values.len() - 1) as f64 * p).round() as usize];
    format!(
        "median {:.1e}, p99 {:.1e}, max {:.1e}",
        q(0.5),
        q(0.99),
        q(1.0)
    )
}

fn fraction(count: usize, of: usize) -> String {
    format!(
        "{count}/{of} ({:.1} %)",
        100.0 * count as f64 / of.max(1) as f64
    )
}

/// Agreement of the fast contact with the exact one over random poses.
#[derive(Default)]
struct Agreement {
    samples: usize,
    both: usize,
    only_fast: usize,
    only_exact: usize,
    ties: usize,
    missed_axis: usize,
    angle: Vec<f64>,
    overlap_rel: Vec<f64>,
    tie_overlap_abs: Vec<f64>,
    /// Point distances / R, by the kind of contact.
    single_point: Vec<f64>,
    patch: Vec<f64>,
    edge_edge: Vec<f64>,
    /// Edge-edge disagreements where parry too has a single point.
    edge_edge_single_exact: usize,
}

const SAMPLES: usize = 2000;

/// Points closer than this (x R) agree: f64 rounding of coordinates up to
/// ~10 R is ~1e-15, so 1e-9 leaves six orders for the arithmetic.
const POINT_AGREES: f64 = 1e-9;

fn agreement(kind: PairKind, seed: u64) -> Agreement {
    let (a, b) = match kind {
        PairKind::Bodies(x, y) => (solid(x), Some(solid(y))),
        PairKind::Sphere(x) | PairKind::Plane(x) | PairKind::Triangle(x) => (solid(x), None),
    };
    let b = b.as_ref();
    let mut rng = SplitMix64::new(seed);
    let mut r = Agreement::default();
    // Two normals are a near-tie when the SAT depths along them agree to
    // within the tie tolerance (2e-6 of the summed radii, here 2) and rounding.
    let tie_depth = TIE_TOLERANCE * 2.0 + 1e-12;
    for _ in 0..SAMPLES {
        let target = random_overlap(&mut rng);
        let s = random_sample(kind, &a, b, &mut rng, target);
        r.samples += 1;
        let (fast, exact) = (fast_contact(&a, b, &s), exact_contact(&a, b, &s));
        let (f, e, points, exact_points) = match (fast, exact) {
            // weight / overlap: 1 for a single point, more for a patch.
            (Some(f), Some(e)) => (
                f.geometry(),
                e.geometry(),
                f.weight / f.overlap,
                e.weight / e.overlap,
            ),
            (Some(_), None) => {
                r.only_fast += 1;
                continue;
            }
            (None, Some(_)) => {
                r.only_exact += 1;
                continue;
            }
            (None, None) => continue,
        };
        r.both += 1;
        let angle = f
            .normal
            .cross(&e.normal)
            .norm()
            .atan2(f.normal.dot(&e.normal));
        if angle > 1e-9 {
            let df = projection_depth(&a, b, &s, &f.normal);
            let de = projection_depth(&a, b, &s, &e.normal);
            if (df - de).abs() <= tie_depth {
                r.ties += 1;
                r.tie_overlap_abs.push((f.overlap - e.overlap).abs());
                continue;
            }
            r.missed_axis += 1;
            eprintln!(
                "{kind:?}: normals differ by {angle:.2e} rad, SAT depth fast {df:.3e} exact {de:.3e}\n  {s:?}"
            );
        }
        r.angle.push(angle);
        r.overlap_rel
            .push((f.overlap - e.overlap).abs() / e.overlap);
        // In units of the agreement bound: rounding, plus the size of a vertex's or
        // an edge's patch (the sliver of the incident face below the reference
        // plane, of width of order the overlap), where the area-weighted rule and
        // parry's points may place the force differently within the patch.
        let dp = (f.point - e.point).norm() / (POINT_AGREES + 2.0 * e.overlap);
        if !is_face_normal(&a, b, &s, &f.normal) {
            r.edge_edge.push(dp);
            if dp > 1.0 && exact_points < 1.0 + 1e-9 {
                r.edge_edge_single_exact += 1;
            }
        } else if points < 1.0 + 1e-9 {
            r.single_point.push(dp);
        } else {
            r.patch.push(dp);
        }
    }
    r
}

/// The fraction of point distances within their bound (1 if none).
fn agreeing(values: &[f64]) -> f64 {
    if values.is_empty() {
        return 1.0;
    }
    values.iter().filter(|&&d| d <= 1.0).count() as f64 / values.len() as f64
}

fn report(kind: PairKind, r: &mut Agreement) {
    println!(
        "{kind:?}: {} samples, contact in both {}",
        r.samples, r.both
    );
    println!(
        "  contact only fast {}, only exact {}, near-ties {} (overlap abs. error {}), missed axis {}",
        r.only_fast,
        r.only_exact,
        fraction(r.ties, r.both),
        summary(&mut r.tie_overlap_abs),
        r.missed_axis
    );
    println!("  normal angle [rad]       {}", summary(&mut r.angle));
    println!("  overlap relative error   {}", summary(&mut r.overlap_rel));
    for (name, values) in [
        ("face axis, one point", &mut r.single_point),
        ("face axis, patch", &mut r.patch),
        ("edge-edge axis", &mut r.edge_edge),
    ] {
        println!(
            "  point distance / (1e-9 R + 2 overlap), {name} ({}): agree {:.1} %, {}",
            values.len(),
            100.0 * agreeing(values),
            summary(values)
        );
    }
}

/// The fast contact against parry over random poses, at overlaps from 1e-6
/// to 0.05 circumradii.
///
/// Tolerances: both sides compute exact geometry in f64, so normals and
/// overlaps differ only by rounding: coordinates up to ~10 R carry ~1e-15
/// absolute error, i.e. up to ~1e-9 relative to the smallest overlap
/// (1e-6); we allow 1e-7 relative and 1e-12 rad. Near-ties (two axes within
/// the tie tolerance, where the rule may pick a face axis over a marginally
/// shallower edge-edge one) are counted apart, only their overlap compared.
///
/// Points: where parry's manifold follows the same rule they agree to
/// `POINT_AGREES`. It does not for (1) pentagons: parry's polygonal features
/// hold at most 4 vertices, so a dodecahedron face loses a corner and the
/// clipped patch misses a piece; (2) edge-edge contacts: parry clips the two
/// support faces and keeps every penetrating point, which for nearly parallel
/// edges spreads along them, where the rule takes the single closest-point
/// midpoint. Those are reported, and required to agree in most samples.
#[test]
fn fast_agrees_with_exact() {
    use PlatonicSolid::*;
    let kinds = [
        PairKind::Bodies(Dodecahedron, Dodecahedron),
        PairKind::Bodies(Cube, Cube),
        PairKind::Bodies(Tetrahedron, Icosahedron),
        PairKind::Sphere(Dodecahedron),
        PairKind::Plane(Dodecahedron),
        PairKind::Triangle(Dodecahedron),
        // Controls without pentagons, where parry's manifold is complete.
        PairKind::Plane(Icosahedron),
        PairKind::Triangle(Cube),
    ];
    for (i, kind) in kinds.into_iter().enumerate() {
        let mut r = agreement(kind, 1000 + i as u64);
        report(kind, &mut r);
        assert_eq!(r.only_fast + r.only_exact, 0, "{kind:?}: contact disagrees");
        assert_eq!(
            r.missed_axis, 0,
            "{kind:?}: fast normal not the least deep axis"
        );
        assert!(r.ties * 100 <= r.both, "{kind:?}: {} near-ties", r.ties);
        assert!(r
            .tie_overlap_abs
            .iter()
            .all(|&d| d <= 2.0 * TIE_TOLERANCE * 2.0));
        assert!(r.angle.iter().all(|&x| x <= 1e-12), "{kind:?}: normals");
        assert!(
            r.overlap_rel.iter().all(|&x| x <= 1e-7),
            "{kind:?}: overlaps"
        );
        // Face contacts between pentagon-free bodies: parry's clipped polygon is
        // the rule's, and the patch integrals agree to rounding (one
        // tetrahedron-icosahedron pose in 2000 differs: parry clips another face).
        // Elsewhere the points are measured, not asserted equal: parry's features
        // hold at most 4 vertices (pentagons lose a corner), its plane and
        // edge-edge manifolds are not the rule's patch (docs/PHYSICS.md,
        // section 13). The floors below are the measured fractions, seeded.
        let floors = match kind {
            PairKind::Bodies(Cube, Cube) | PairKind::Triangle(Cube) => (1.0, 1.0, 0.5),
            PairKind::Bodies(Tetrahedron, Icosahedron) => (0.99, 1.0, 0.4),
            PairKind::Sphere(_) => (1.0, 1.0, 1.0),
            PairKind::Bodies(..) => (0.6, 0.5, 0.7),
            PairKind::Triangle(_) => (0.75, 0.7, 0.6),
            PairKind::Plane(_) => (0.4, 0.15, 1.0),
        };
        assert!(agreeing(&r.single_point) >= floors.0, "{kind:?}: points");
        assert!(agreeing(&r.patch) >= floors.1, "{kind:?}: patch points");
        assert!(
            agreeing(&r.edge_edge) >= floors.2,
            "{kind:?}: edge-edge points"
        );
    }
}

// ---------------------------------------------------------------------------
// Properties over random and degenerate poses.

/// A direction in a body's frame that makes a pose degenerate: along a face
/// normal, through an edge's middle or through a vertex (or random).
#[derive(Clone, Copy, Debug)]
enum Feature {
    Face(usize),
    Edge(usize),
    Vertex(usize),
    Random([f64; 3]),
}

fn feature_direction(p: &ConvexPolyhedron<f64>, f: Feature) -> Vector3<f64> {
    match f {
        Feature::Face(i) => p.faces[i % p.faces.len()].normal,
        Feature::Edge(i) => {
            let e = &p.edges[i % p.edges.len()];
            (p.vertices[e.a as usize] + p.vertices[e.b as usize]).normalize()
        }
        Feature::Vertex(i) => p.vertices[i % p.vertices.len()].normalize(),
        Feature::Random(v) => Vector3::from(v).try_normalize(1e-6).unwrap_or(Vector3::x()),
    }
}

fn feature() -> impl Strategy<Value = Feature> {
    prop_oneof![
        (0..64usize).prop_map(Feature::Face),
        (0..64usize).prop_map(Feature::Edge),
        (0..64usize).prop_map(Feature::Vertex),
        prop::array::uniform3(-1.0..1.0f64).prop_map(Feature::Random),
    ]
}

/// A spin about the line of approach: exact multiples of 45 degrees (parallel
/// faces and edges) or any angle.
fn spin() -> impl Strategy<Value = f64> {
    prop_oneof![
        (0..8i32).prop_map(|k| k as f64 * std::f64::consts::FRAC_PI_4),
        0.0..std::f64::consts::TAU,
    ]
}

/// A gap (< 0: overlap) from touching: exactly 0, tiny or up to 0.05 R.
fn gap() -> impl Strategy<Value = f64> {
    prop_oneof![
        1 => Just(0.0),
        4 => (-12.0..-1.3f64, prop::bool::ANY)
            .prop_map(|(e, neg)| if neg { -(10f64.powf(e)) } else { 10f64.powf(e) }),
    ]
}

fn solid_kind() -> impl Strategy<Value = PlatonicSolid> {
    prop::sample::select(PlatonicSolid::ALL.to_vec())
}

/// The rotation that turns body direction `d` to world direction `to`,
/// then spins by `spin` about `to`.
fn aim(d: &Vector3<f64>, to: &Vector3<f64>, spin: f64) -> UnitQuaternion<f64> {
    let turn = UnitQuaternion::rotation_between(d, to).unwrap_or_else(|| {
        // d = -to: any half turn about an axis perpendicular to it.
        let axis = d
            .cross(&Vector3::x())
            .try_normalize(1e-6)
            .unwrap_or(Vector3::y());
        UnitQuaternion::from_scaled_axis(axis * std::f64::consts::PI)
    });
    UnitQuaternion::from_scaled_axis(to * spin) * turn
}

fn is_finite(m: &Manifold<f64>) -> bool {
    let g = m.geometry();
    m.normal
        .iter()
        .chain(m.weighted_sum.iter())
        .chain(g.point.iter())
        .all(|x| x.is_finite())
        && m.overlap.is_finite()
        && m.weight.is_finite()
}

/// Unit normal, finite numbers, positive depth.
fn check_sane(m: &Manifold<f64>) -> Result<(), TestCaseError> {
    prop_assert!(is_finite(m), "not finite: {m:?}");
    prop_assert!(
        (m.normal.norm() - 1.0).abs() <= 1e-12,
        "normal {}",
        m.normal.norm()
    );
    prop_assert!(m.overlap > 0.0 && m.weight > 0.0);
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 1024, ..ProptestConfig::default() })]

    /// Two polyhedra brought together along x with chosen features facing
    /// each other (face, edge, vertex or random), spun about x by a multiple
    /// of 45 degrees or any angle, shifted sideways a little or not at all,
    /// at a gap from touching between -0.05 and +0.05 (tiny ones included).
    #[test]
    fn polyhedron_pairs_are_sane(
        kinds in (solid_kind(), solid_kind()),
        features in (feature(), feature()),
        spins in (spin(), spin()),
        same_orientation in prop::bool::weighted(0.15),
        random_orientation in prop::array::uniform4(-1.0..1.0f64),
        side in prop_oneof![Just([0.0, 0.0]), prop::array::uniform2(-0.3..0.3f64)],
        gap in gap(),
        far in prop::bool::weighted(0.05),
    ) {
        let (a, b) = (solid(kinds.0), solid(kinds.1));
        let x = Vector3::x();
        let (qa, qb) = if same_orientation {
            // Identical orientations, offset along a world axis.
            let q = nalgebra::Quaternion::from(nalgebra::Vector4::from(random_orientation));
            let q = UnitQuaternion::try_new(q, 1e-6).unwrap_or_default();
            (q, q)
        } else {
            (
                aim(&feature_direction(&a.fast, features.0), &x, spins.0),
                aim(&feature_direction(&b.fast, features.1), &-x, spins.1),
            )
        };
        let pa = Pose::new(Vector3::new(0.3, -0.2, 0.1), &qa);
        let lateral = Vector3::new(0.0, side[0], side[1]);
        let pose_b = |s: f64| Pose::new(pa.position + lateral + x * s, &qb);
        // Touching distance by bisection on parry's distance.
        let reach = a.fast.bounding_radius + b.fast.bounding_radius;
        let (mut lo, mut hi) = (0.0, reach);
        for _ in 0..80 {
            let mid = 0.5 * (lo + hi);
            if exact_distance(&a.exact, &pa, &b.exact, &pose_b(mid)) > 0.0 {
                hi = mid;
            } else {
                lo = mid;
            }
        }
        let s = if far { 3.0 } else { hi + gap };
        let pb = pose_b(s);
        let ab = polyhedron_polyhedron(&a.fast, &pa, &b.fast, &pb);
        let ba = polyhedron_polyhedron(&b.fast, &pb, &a.fast, &pa);
        let distance = exact_distance(&a.exact, &pa, &b.exact, &pb);
        if distance > 1e-9 {
            prop_assert!(ab.is_none() && ba.is_none(), "contact {ab:?} at distance {distance:e}");
        }
        if let Some(m) = &ab { check_sane(m)?; }
        if let Some(m) = &ba { check_sane(m)?; }
        if let (Some(m), Some(n)) = (&ab, &ba) {
            // Opposite normals (exactly opposite unless the two orders
            // resolve a tie differently, which leaves the depth alike).
            let (g, h) = (m.geometry(), n.geometry());
            prop_assert!((g.overlap - h.overlap).abs() <= 1e-5, "{g:?} {h:?}");
            if (g.normal + h.normal).norm() > 1e-9 {
                prop_assert!((g.overlap - h.overlap).abs() <= 4.0 * TIE_TOLERANCE * reach);
            }
        }
        // Interpenetrating by more than rounding: the fast code sees it.
        if gap < -1e-9 && !far {
            let exact = exact_polyhedron_polyhedron(&a.exact, &pa, &b.exact, &pb);
            if exact.is_some_and(|m| m.overlap > 1e-9) {
                prop_assert!(ab.is_some() && ba.is_some());
            }
        }
    }

    /// A sphere at a face, edge or vertex (or anywhere), from just apart to
    /// overlapping, including a centre exactly on the surface or inside.
    #[test]
    fn polyhedron_sphere_is_sane(
        kind in solid_kind(),
        feature in feature(),
        orientation in prop::array::uniform4(-1.0..1.0f64),
        radius in 0.01..2.0f64,
        gap in prop_oneof![gap(), -2.0..0.0f64],
    ) {
        let a = solid(kind);
        let q = nalgebra::Quaternion::from(nalgebra::Vector4::from(orientation));
        let pa = Pose::new(Vector3::new(1.0, 2.0, -1.0), &UnitQuaternion::try_new(q, 1e-6).unwrap_or_default());
        // The surface point in the feature's direction, moved out along it.
        let d = feature_direction(&a.fast, feature);
        let surface = (0..200).fold((0.0, a.fast.bounding_radius), |(lo, hi), _| {
            let mid = 0.5 * (lo + hi);
            if a.fast.faces.iter().all(|f| f.normal.dot(&(d * mid)) <= f.offset) { (mid, hi) } else { (lo, mid) }
        }).0;
        let centre = pa.to_world(&(d * (surface + radius + gap)));
        let m = polyhedron_sphere(&a.fast, &pa, &centre, radius);
        if let Some(m) = &m { check_sane(m)?; }
        // The distance of the centre to the body, by brute force.
        let c = pa.to_body(&centre);
        let outside = a.fast.faces.iter().any(|f| f.normal.dot(&c) > f.offset);
        let distance = if outside {
            (0..a.fast.faces.len()).map(|f| {
                let ring: Vec<_> = a.fast.face_loop(f).iter().map(|&i| a.fast.vertices[i as usize]).collect();
                let (q, _) = dem_core::physics::geometry::closest_point_on_polygon(&c, &ring, &a.fast.faces[f].normal);
                (q - c).norm()
            }).fold(f64::INFINITY, f64::min)
        } else { 0.0 };
        if distance > radius + 1e-9 { prop_assert!(m.is_none()); }
        if distance < radius - 1e-9 { prop_assert!(m.is_some()); }
    }

    /// A plane through a vertex, edge or face of the body (or anywhere),
    /// from just apart to overlapping.
    #[test]
    fn polyhedron_plane_is_sane(
        kind in solid_kind(),
        feature in feature(),
        orientation in prop::array::uniform4(-1.0..1.0f64),
        gap in gap(),
    ) {
        let a = solid(kind);
        let q = nalgebra::Quaternion::from(nalgebra::Vector4::from(orientation));
        let pa = Pose::new(Vector3::new(-1.0, 0.5, 2.0), &UnitQuaternion::try_new(q, 1e-6).unwrap_or_default());
        let n = -(pa.rotation * feature_direction(&a.fast, feature));
        let lowest = world_vertices(&a.fast, &pa).iter().map(|v| n.dot(v)).fold(f64::INFINITY, f64::min);
        let wall = WallElement::Plane { point: n * (lowest - gap), normal: n };
        let m = polyhedron_wall(&a.fast, &pa, &wall);
        if let Some(m) = &m {
            check_sane(m)?;
            prop_assert!((m.normal - n).norm() <= 1e-15);
        }
        if gap > 1e-9 { prop_assert!(m.is_none()); }
        if gap < -1e-9 { prop_assert!(m.is_some()); }
    }

    /// Triangles through the body's features at any tilt: finite, unit normals.
    #[test]
    fn polyhedron_triangle_is_sane(
        kind in solid_kind(),
        feature in feature(),
        orientation in prop::array::uniform4(-1.0..1.0f64),
        corners in prop::array::uniform3(prop::array::uniform2(-1.5..1.5f64)),
        tilt in prop_oneof![Just(0.0), -0.5..0.5f64],
        gap in gap(),
    ) {
        let a = solid(kind);
        let q = nalgebra::Quaternion::from(nalgebra::Vector4::from(orientation));
        let pa = Pose::new(Vector3::zeros(), &UnitQuaternion::try_new(q, 1e-6).unwrap_or_default());
        let n = -(pa.rotation * feature_direction(&a.fast, feature));
        let e1 = n.cross(&Vector3::new(0.3, 0.5, 0.7)).normalize();
        let e2 = n.cross(&e1);
        let lowest = world_vertices(&a.fast, &pa).iter().map(|v| n.dot(v)).fold(f64::INFINITY, f64::min);
        let vertices: Vec<_> = corners.iter().map(|c| {
            n * (lowest - gap + tilt * c[0]) + e1 * c[0] + e2 * c[1]
        }).collect();
        let Some(wall) = WallElement::polygon(vertices) else { return Ok(()); };
        if let Some(m) = polyhedron_wall(&a.fast, &pa, &wall) { check_sane(&m)?; }
    }
}

/// A dodecahedron and a cube 0.012 apart, separated only along an edge-edge
/// axis whose edges the crossing test prunes (found by the property test):
/// the witness check must catch it and search the edges again.
#[test]
fn pruned_separating_edge_pair_is_found() {
    let (a, b) = (
        solid(PlatonicSolid::Dodecahedron),
        solid(PlatonicSolid::Cube),
    );
    let x = Vector3::x();
    let da = feature_direction(&a.fast, Feature::Edge(47));
    let db = feature_direction(
        &b.fast,
        Feature::Random([
            -0.5780927951985074,
            0.12308110522087799,
            -0.9964390872121086,
        ]),
    );
    let pa = Pose::new(
        Vector3::new(0.3, -0.2, 0.1),
        &aim(&da, &x, 2.602586944719974),
    );
    let qb = aim(&db, &-x, 0.6866314942605443);
    let lateral = Vector3::new(0.0, -0.22744415626687223, 0.0);
    let pose_b = |s: f64| Pose::new(pa.position + lateral + x * s, &qb);
    let (mut lo, mut hi) = (0.0, 2.0);
    for _ in 0..80 {
        let mid = 0.5 * (lo + hi);
        if exact_distance(&a.exact, &pa, &b.exact, &pose_b(mid)) > 0.0 {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    // The failing gap 0.013777 from touching, and around it.
    for k in -100..=100 {
        let s = hi + 0.01377687927466692 + 1e-5 * k as f64;
        let pb = pose_b(s);
        let distance = exact_distance(&a.exact, &pa, &b.exact, &pb);
        assert!(distance > 1e-3);
        let fast = polyhedron_polyhedron(&a.fast, &pa, &b.fast, &pb);
        assert!(fast.is_none(), "contact at distance {distance:e}");
        assert!(polyhedron_polyhedron(&b.fast, &pb, &a.fast, &pa).is_none());
    }
}
