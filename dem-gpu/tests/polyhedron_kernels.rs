//! Shader-level tests of `shaders/polyhedron_contact.wgsl`: for many random
//! poses, the WGSL contact rule against the Rust rule
//! (`dem_core::physics::polyhedron_contact`) run in `f32` on the same `f32` inputs.
//!
//! All cases of all tests run once, in three kernels (polyhedra; spheres and
//! planes; polygons), each compiled once and on its own thread (lavapipe
//! takes seconds for each); each test then checks its own category.
//!
//! # What may differ, and by how much
//!
//! Both sides run the same algorithm in f32 but round differently: the Rust
//! rotation matrix comes from nalgebra's quaternion formula, the shader's
//! from `quat_matrix` (rotating the basis vectors); products and dot
//! products are evaluated in other orders (and the shader compiler may fuse
//! multiply-adds). With eps = 6e-8 (f32 unit roundoff) and L = r_a + r_b the
//! summed bounding radii (the size of the pair), a vertex mapped into a's
//! frame carries an error of about 10 eps L on each side (rotation matrices
//! of a few eps each, composed, times coordinates up to L), and so does each
//! depth. Hence:
//!
//! - overlap: |dO| <= OVERLAP_TOL = 64 eps L (the two sides' errors of
//!   ~10-20 eps L each, with a factor 2 margin; measured: 11 eps L);
//! - normal: a face axis is a stored normal rotated once or twice, an angle
//!   of a few eps; an edge-edge axis is a normalised cross product, whose
//!   direction error is eps / sin(angle between the edges) — the Rust rule
//!   skips sin^2 < 1e-8, and nearly parallel pairs lose to a face axis:
//!   NORMAL_TOL = 64 eps = 4e-6 rad (measured: 1.5e-6);
//! - force point and patch area: the depth-weighted centroid of depths d_i
//!   that each carry an error delta of a few eps L, over a patch of extent
//!   <= L, moves by about delta L / overlap (a weight changes by delta
//!   against a total of order overlap), and the patch's boundary d = 0 moves
//!   by delta L / overlap along a face of extent L. So the point is checked
//!   against POINT_K eps L (1 + L / overlap) and the area against
//!   POINT_K eps L^2 (1 + L / overlap), POINT_K = 16 (measured: 3.5 for the
//!   point, 4.8 for the area). For DEM overlaps (1e-3 L) that is 1e-3 L;
//!   near zero overlap it is large, as it must be (the f32 patch of a 1e-6 L
//!   overlap is mostly rounding);
//! - contact or not: may flip where the deeper side's overlap is within
//!   FLIP_BAND = OVERLAP_TOL of zero (a separating axis with depth ~ 0 is
//!   decided by rounding); the flips are counted and bounded. In the same
//!   band, clipping may leave no penetrating point on one side, whose
//!   fallback point (the deepest vertex or polygon corner, a coin toss
//!   between corners at equal height) then differs: counted as `rounding`
//!   when normal and overlap still agree;
//! - ties: the rule prefers a's faces over b's faces over edges unless the
//!   later one is deeper by tol = 1e-6 L (17 eps L, within the rounding of the
//!   two sides). Where the two depths are within rounding of the tie margin,
//!   the two sides may take different (equally valid) axes. Such a case is
//!   classified as a tie when its normals differ, and is checked for
//!   validity instead: the projection depth of the two bodies (in f64 on the
//!   f32 inputs) along each side's normal agrees with the other's to
//!   tol + 2 OVERLAP_TOL, so both are a least-depth axis. The same
//!   classification covers two equally anti-parallel incident faces for a
//!   plane and two equally close faces of a sphere's centre inside.
//!
//! The figures each test measured are printed (`--nocapture`) and quoted in
//! docs/PHYSICS.md section 13, "On the GPU (WGSL)".

use dem_core::physics::geometry::{polygon_normal, WallElement};
use dem_core::physics::polyhedron::{ConvexPolyhedron, PlatonicSolid, PolyhedronShape};
use dem_core::physics::polyhedron_contact::{self as pc, Manifold, Pose};
use dem_core::physics::shape::ParticleShape;
use dem_core::rng::SplitMix64;
use dem_gpu::device::{compose, Gpu};
use dem_gpu::poly_table::PolyTable;
use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use std::sync::{Arc, OnceLock};

const COMMON: &str = include_str!("../src/shaders/common.wgsl");
const POLY: &str = include_str!("../src/shaders/polyhedron_contact.wgsl");

/// The test kernel: one case per invocation, its manifold and geometry out.
const KERNEL: &str = r#"
struct Case {
    // kind (0 polyhedra, 1 sphere, 2 plane, 3 polygon, 4 polygons merged),
    // shape a, shape b, first wall vertex.
    head: vec4<u32>,
    pos_a: vec4<f32>,
    q_a: vec4<f32>,
    // b's position, the sphere's centre and radius (w), or the plane's point.
    pos_b: vec4<f32>,
    // b's orientation, or the wall's normal.
    q_b: vec4<f32>,
    // x: vertices of each wall polygon, y: how many polygons.
    misc: vec4<u32>,
}

struct CaseResult {
    normal_overlap: vec4<f32>,
    weighted_sum_weight: vec4<f32>,
    patch_moment_weight: vec4<f32>,
    // patch area, hit (1 or 0).
    area_hit: vec4<f32>,
    g_normal_overlap: vec4<f32>,
    g_point_area: vec4<f32>,
}

@group(0) @binding(0) var<storage, read> cases: array<Case>;
@group(0) @binding(1) var<storage, read_write> results: array<CaseResult>;
@group(0) @binding(2) var<storage, read> walls: array<vec4<f32>>;

fn store(i: u32, m: Manifold) {
    let g = manifold_geometry(m);
    results[i] = CaseResult(
        vec4<f32>(m.normal, m.overlap),
        vec4<f32>(m.weighted_sum, m.weight),
        vec4<f32>(m.patch_moment, m.patch_weight),
        vec4<f32>(m.patch_area, select(0.0, 1.0, m.hit), 0.0, 0.0),
        vec4<f32>(g.normal, g.overlap),
        vec4<f32>(g.point, g.patch_area),
    );
}

// One entry point per kind, each compiled on its own: lavapipe's compile
// time grows faster than linearly with the size of one kernel.
@compute @workgroup_size(64)
fn polyhedra(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = gid.x + gid.y * nwg.x * 64u;
    if (i >= arrayLength(&cases) || cases[i].head.x != 0u) {
        return;
    }
    let c = cases[i];
    store(i, polyhedron_polyhedron(c.head.y, c.pos_a.xyz, c.q_a, c.head.z, c.pos_b.xyz, c.q_b));
}

@compute @workgroup_size(64)
fn spheres_and_planes(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = gid.x + gid.y * nwg.x * 64u;
    if (i >= arrayLength(&cases)) {
        return;
    }
    let c = cases[i];
    if (c.head.x == 1u) {
        store(i, polyhedron_sphere(c.head.y, c.pos_a.xyz, c.q_a, c.pos_b.xyz, c.pos_b.w));
    } else if (c.head.x == 2u) {
        store(i, polyhedron_plane(c.head.y, c.pos_a.xyz, c.q_a, c.pos_b.xyz, c.q_b.xyz));
    }
}

// One polygon (kind 3) or several of misc.x vertices each merged (kind 4,
// misc.y of them), as the step pipeline folds a particle's wall elements.
@compute @workgroup_size(64)
fn polygons(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = gid.x + gid.y * nwg.x * 64u;
    if (i >= arrayLength(&cases) || cases[i].head.x < 3u) {
        return;
    }
    let c = cases[i];
    let n = c.misc.x;
    var m = poly_no_manifold();
    for (var t = 0u; t < c.misc.y; t++) {
        var v: Polygon;
        for (var k = 0u; k < n; k++) {
            v[k] = walls[c.head.w + t * n + k].xyz;
        }
        m = manifold_merge(m, polyhedron_polygon(c.head.y, c.pos_a.xyz, c.q_a, &v, n, c.q_b.xyz));
    }
    store(i, m);
}
"#;

#[repr(C)]
#[derive(Clone, Copy, Debug, Default, bytemuck::Pod, bytemuck::Zeroable)]
struct GpuCase {
    head: [u32; 4],
    pos_a: [f32; 4],
    q_a: [f32; 4],
    pos_b: [f32; 4],
    q_b: [f32; 4],
    misc: [u32; 4],
}

#[repr(C)]
#[derive(Clone, Copy, Debug, Default, bytemuck::Pod, bytemuck::Zeroable)]
struct GpuResult {
    normal_overlap: [f32; 4],
    weighted_sum_weight: [f32; 4],
    patch_moment_weight: [f32; 4],
    area_hit: [f32; 4],
    g_normal_overlap: [f32; 4],
    g_point_area: [f32; 4],
}

/// f32 unit roundoff.
const EPS: f64 = 6e-8;
/// Overlap agreement, relative to L (see the module doc).
const OVERLAP_TOL: f64 = 64.0 * EPS;
/// Normal agreement, radians (64 eps).
const NORMAL_TOL: f64 = 4e-6;
/// Force point tolerance in units of eps L (1 + L / overlap), patch area in
/// eps L^2 (1 + L / overlap).
const POINT_K: f64 = 16.0;
/// Contact existence may flip within this depth (relative to L) of zero.
const FLIP_BAND: f64 = OVERLAP_TOL;

/// The shapes of the table: model shape k is table shape k.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Solid {
    Dodecahedron = 0,
    Cube = 1,
    Tetrahedron = 2,
}

/// What the wall or second body is.
#[derive(Clone, Debug)]
enum Other {
    Body(Solid, Vector3<f32>, UnitQuaternion<f32>),
    Sphere(Vector3<f32>, f32),
    Plane(Vector3<f32>, Vector3<f32>),
    /// Polygons (one, or two to merge) and their common normal.
    Polygons(Vec<Vec<Vector3<f32>>>, Vector3<f32>),
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
enum Category {
    DodecaDodeca,
    CubeCube,
    CubeCubeAligned,
    TetraCube,
    DodecaSphere,
    DodecaPlane,
    CubePlane,
    CubeSquare,
    CubeTriangle,
    CubeMergedTriangles,
}

#[derive(Clone, Debug)]
struct Case {
    category: Category,
    a: Solid,
    pos: Vector3<f32>,
    q: UnitQuaternion<f32>,
    other: Other,
}

struct Shapes {
    table: PolyTable,
    geometry: Vec<ConvexPolyhedron<f32>>,
}

fn shapes() -> &'static Shapes {
    static SHAPES: OnceLock<Shapes> = OnceLock::new();
    SHAPES.get_or_init(|| {
        // Circumradius 1 for all: L = 2 for two bodies.
        let solids = [
            PlatonicSolid::Dodecahedron,
            PlatonicSolid::Cube,
            PlatonicSolid::Tetrahedron,
        ];
        let model: Vec<ParticleShape> = solids
            .iter()
            .map(|s| {
                ParticleShape::Polyhedron(Arc::new(PolyhedronShape::platonic(*s, 1.0).unwrap()))
            })
            .collect();
        let table = PolyTable::new(&model).unwrap();
        assert_eq!(table.index_of_shape, vec![0, 1, 2]);
        let geometry = model
            .iter()
            .map(|s| match s {
                ParticleShape::Polyhedron(p) => p.geometry.cast::<f32>(),
                _ => unreachable!(),
            })
            .collect();
        Shapes { table, geometry }
    })
}

fn geom(s: Solid) -> &'static ConvexPolyhedron<f32> {
    &shapes().geometry[s as usize]
}

fn q32(q: &UnitQuaternion<f64>) -> UnitQuaternion<f32> {
    UnitQuaternion::new_normalize(Quaternion::new(
        q.w as f32, q.i as f32, q.j as f32, q.k as f32,
    ))
}

fn v32(v: &Vector3<f64>) -> Vector3<f32> {
    v.cast::<f32>()
}

fn wall_normal(vertices: &[Vector3<f32>]) -> Vector3<f32> {
    let v64: Vec<Vector3<f64>> = vertices.iter().map(|v| v.cast::<f64>()).collect();
    polygon_normal(&v64).unwrap().cast::<f32>()
}

/// The Rust rule in f32 on the case's inputs.
fn reference(c: &Case) -> Option<Manifold<f32>> {
    let pa = Pose::new(c.pos, &c.q);
    let a = geom(c.a);
    match &c.other {
        Other::Body(b, pos, q) => pc::polyhedron_polyhedron(a, &pa, geom(*b), &Pose::new(*pos, q)),
        Other::Sphere(centre, r) => pc::polyhedron_sphere(a, &pa, centre, *r),
        Other::Plane(point, normal) => pc::polyhedron_wall(
            a,
            &pa,
            &WallElement::Plane {
                point: *point,
                normal: *normal,
            },
        ),
        Other::Polygons(polys, normal) => {
            let mut merged: Option<Manifold<f32>> = None;
            for p in polys {
                let wall = WallElement::Polygon {
                    vertices: p.clone(),
                    normal: *normal,
                };
                if let Some(m) = pc::polyhedron_wall(a, &pa, &wall) {
                    match &mut merged {
                        Some(all) => all.merge(&m),
                        None => merged = Some(m),
                    }
                }
            }
            merged
        }
    }
}

/// The Rust rule in f64 on the case's inputs (to place bodies in touch).
fn touching(c: &Case) -> bool {
    let a: ConvexPolyhedron<f64> = geom(c.a).cast();
    let pa = Pose::new(c.pos.cast::<f64>(), &c.q.cast::<f64>());
    match &c.other {
        Other::Body(b, pos, q) => {
            let b: ConvexPolyhedron<f64> = geom(*b).cast();
            pc::polyhedron_polyhedron(&a, &pa, &b, &Pose::new(pos.cast(), &q.cast())).is_some()
        }
        Other::Sphere(centre, r) => {
            pc::polyhedron_sphere(&a, &pa, &centre.cast(), *r as f64).is_some()
        }
        _ => unreachable!(),
    }
}

/// Sets the distance of b from a along `dir` so that they overlap by about
/// `overlap` (bisection on the f64 rule: contact along a ray from inside the
/// Minkowski difference is monotone).
fn place(mut c: Case, dir: Vector3<f64>, overlap: f64) -> Case {
    let set = |c: &mut Case, s: f64| {
        let p = v32(&(c.pos.cast::<f64>() + dir * s));
        match &mut c.other {
            Other::Body(_, pos, _) => *pos = p,
            Other::Sphere(centre, _) => *centre = p,
            _ => unreachable!(),
        }
    };
    let (mut lo, mut hi) = (0.0, 4.0);
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        set(&mut c, mid);
        if touching(&c) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    set(&mut c, lo - overlap);
    c
}

/// Log-uniform overlaps from 1e-6 to 3e-2 of the circumradius, a tenth of
/// them below 1e-7 (inside FLIP_BAND), where rounding decides.
fn dem_overlap(rng: &mut SplitMix64) -> f64 {
    if rng.uniform() < 0.1 {
        1e-7 * rng.uniform()
    } else {
        10f64.powf(rng.range(-6.0, -1.5))
    }
}

fn body_pair(category: Category, a: Solid, b: Solid, rng: &mut SplitMix64) -> Case {
    let pos = v32(&Vector3::new(
        rng.range(-1.0, 1.0),
        rng.range(-1.0, 1.0),
        rng.range(-1.0, 1.0),
    ));
    let case = Case {
        category,
        a,
        pos,
        q: q32(&rng.unit_quaternion()),
        other: Other::Body(b, pos, q32(&rng.unit_quaternion())),
    };
    let dir = rng.unit_vector();
    if rng.uniform() < 0.25 {
        // Anywhere between the inscribed and bounding spheres' sums: deep
        // overlaps and near misses.
        let (ga, gb) = (geom(a), geom(b));
        let s = rng.range(
            (ga.inscribed_radius + gb.inscribed_radius) as f64,
            (ga.bounding_radius + gb.bounding_radius) as f64,
        );
        let mut c = case;
        if let Other::Body(_, p, _) = &mut c.other {
            *p = v32(&(pos.cast::<f64>() + dir * s));
        }
        c
    } else {
        let overlap = dem_overlap(rng);
        place(case, dir, overlap)
    }
}

fn cases() -> Vec<Case> {
    let mut rng = SplitMix64::new(20240611);
    let mut out = Vec::new();
    use Category::*;
    use Solid::*;
    for _ in 0..600 {
        out.push(body_pair(
            DodecaDodeca,
            Dodecahedron,
            Dodecahedron,
            &mut rng,
        ));
    }
    for _ in 0..400 {
        out.push(body_pair(CubeCube, Cube, Cube, &mut rng));
    }
    for i in 0..400 {
        let (a, b) = if i % 2 == 0 {
            (Tetrahedron, Cube)
        } else {
            (Cube, Tetrahedron)
        };
        out.push(body_pair(TetraCube, a, b, &mut rng));
    }
    // Cubes face to face, b turned from a's orientation by 0 to 1e-2 rad
    // (log-uniform, some exactly 0): the a-face / b-face tie.
    for _ in 0..400 {
        let qa = rng.unit_quaternion();
        let angle = if rng.uniform() < 0.15 {
            0.0
        } else {
            10f64.powf(rng.range(-8.0, -2.0))
        };
        let turn = UnitQuaternion::from_scaled_axis(rng.unit_vector() * angle);
        let qb = qa * turn;
        let lateral = Vector3::new(1.0, rng.range(-0.9, 0.9), rng.range(-0.9, 0.9));
        // One of a's six faces.
        let axis = match (rng.uniform() * 6.0) as usize {
            0 => Vector3::new(lateral.x, lateral.y, lateral.z),
            1 => Vector3::new(-lateral.x, lateral.y, lateral.z),
            2 => Vector3::new(lateral.y, lateral.x, lateral.z),
            3 => Vector3::new(lateral.y, -lateral.x, lateral.z),
            4 => Vector3::new(lateral.y, lateral.z, lateral.x),
            _ => Vector3::new(lateral.y, lateral.z, -lateral.x),
        };
        let pos = v32(&Vector3::new(
            rng.range(-1.0, 1.0),
            rng.range(-1.0, 1.0),
            rng.range(-1.0, 1.0),
        ));
        let c = Case {
            category: CubeCubeAligned,
            a: Cube,
            pos,
            q: q32(&qa),
            other: Other::Body(Cube, pos, q32(&qb)),
        };
        let overlap = dem_overlap(&mut rng);
        out.push(place(c, (qa * axis).normalize(), overlap));
    }
    // Spheres of radius 0.1 to 1, outside (touching) and a fifth with the
    // centre anywhere inside the reach.
    for _ in 0..400 {
        let pos = v32(&Vector3::new(
            rng.range(-1.0, 1.0),
            rng.range(-1.0, 1.0),
            rng.range(-1.0, 1.0),
        ));
        let r = rng.range(0.1, 1.0) as f32;
        let c = Case {
            category: DodecaSphere,
            a: Dodecahedron,
            pos,
            q: q32(&rng.unit_quaternion()),
            other: Other::Sphere(pos, r),
        };
        let dir = rng.unit_vector();
        if rng.uniform() < 0.2 {
            let s = rng.range(0.0, 1.0 + r as f64);
            let mut c = c;
            c.other = Other::Sphere(v32(&(pos.cast::<f64>() + dir * s)), r);
            out.push(c);
        } else {
            let overlap = dem_overlap(&mut rng);
            out.push(place(c, dir, overlap));
        }
    }
    // Planes: random orientation, or a face nearly flat on the plane.
    for (category, solid) in [(DodecaPlane, Dodecahedron), (CubePlane, Cube)] {
        for i in 0..300 {
            let normal = rng.unit_vector();
            let g = geom(solid);
            let q = if i % 2 == 0 {
                rng.unit_quaternion()
            } else {
                let f = &g.faces[(rng.uniform() * g.faces.len() as f64) as usize];
                let flat = UnitQuaternion::rotation_between(&f.normal.cast::<f64>(), &-normal)
                    .unwrap_or_else(UnitQuaternion::identity);
                let tilt = if rng.uniform() < 0.2 {
                    0.0
                } else {
                    10f64.powf(rng.range(-7.0, -2.0))
                };
                UnitQuaternion::from_scaled_axis(rng.unit_vector() * tilt) * flat
            };
            let q = q32(&q);
            let n32 = v32(&normal);
            // The lowest vertex's height above the centre along n.
            let reach = g
                .vertices
                .iter()
                .map(|v| -(q.cast::<f64>() * v.cast::<f64>()).dot(&normal))
                .fold(f64::MIN, f64::max);
            let point = Vector3::new(
                rng.range(-1.0, 1.0),
                rng.range(-1.0, 1.0),
                rng.range(-1.0, 1.0),
            );
            let height = reach - dem_overlap(&mut rng);
            let pos = v32(&(point + normal * height));
            out.push(Case {
                category,
                a: solid,
                pos,
                q,
                other: Other::Plane(v32(&point), n32),
            });
        }
    }
    // Polygon walls in a random plane: a square of half-size 0.2 to 2 and a
    // triangle, the cube over its middle or across its edges, from either
    // side; and the square cut into two triangles, merged.
    for category in [CubeSquare, CubeTriangle, CubeMergedTriangles] {
        for i in 0..300 {
            let frame = rng.unit_quaternion();
            let origin = Vector3::new(
                rng.range(-1.0, 1.0),
                rng.range(-1.0, 1.0),
                rng.range(-1.0, 1.0),
            );
            let half = rng.range(0.2, 2.0);
            let corners: Vec<Vector3<f64>> = match category {
                CubeTriangle => vec![
                    Vector3::new(-half, -half, 0.0),
                    Vector3::new(half, -0.5 * half, 0.0),
                    Vector3::new(-0.3 * half, half, 0.0),
                ],
                _ => vec![
                    Vector3::new(-half, -half, 0.0),
                    Vector3::new(half, -half, 0.0),
                    Vector3::new(half, half, 0.0),
                    Vector3::new(-half, half, 0.0),
                ],
            };
            let world: Vec<Vector3<f32>> =
                corners.iter().map(|c| v32(&(origin + frame * c))).collect();
            let polygons = if category == CubeMergedTriangles {
                vec![
                    vec![world[0], world[1], world[2]],
                    vec![world[0], world[2], world[3]],
                ]
            } else {
                vec![world]
            };
            let normal = wall_normal(&polygons[0]);
            let q = if i % 3 == 0 {
                // Nearly flat on the wall.
                let tilt = if rng.uniform() < 0.2 {
                    0.0
                } else {
                    10f64.powf(rng.range(-7.0, -2.0))
                };
                UnitQuaternion::from_scaled_axis(rng.unit_vector() * tilt) * frame
            } else {
                rng.unit_quaternion()
            };
            let q = q32(&q);
            let n64 = normal.cast::<f64>();
            let side = if rng.uniform() < 0.5 { 1.0 } else { -1.0 };
            let reach = geom(Solid::Cube)
                .vertices
                .iter()
                .map(|v| -(q.cast::<f64>() * v.cast::<f64>()).dot(&(n64 * side)))
                .fold(f64::MIN, f64::max);
            let spread = if rng.uniform() < 0.5 {
                0.5 * half
            } else {
                half + 0.6
            };
            let lateral =
                frame * Vector3::new(rng.range(-spread, spread), rng.range(-spread, spread), 0.0);
            let height = if rng.uniform() < 0.2 {
                rng.range(0.0, 1.0)
            } else {
                reach - dem_overlap(&mut rng)
            };
            let pos = v32(&(origin + lateral + n64 * (side * height)));
            out.push(Case {
                category,
                a: Solid::Cube,
                pos,
                q,
                other: Other::Polygons(polygons, normal),
            });
        }
    }
    out
}

struct Run {
    cases: Vec<Case>,
    gpu: Vec<GpuResult>,
}

/// All cases on the device, once; `None` without one (the tests then skip).
fn run() -> Option<&'static Run> {
    static RUN: OnceLock<Option<Run>> = OnceLock::new();
    RUN.get_or_init(|| {
        let gpu = Gpu::for_tests()?;
        eprintln!("adapter: {}", gpu.describe());
        let started = std::time::Instant::now();
        let cases = cases();
        let mut walls: Vec<[f32; 4]> = Vec::new();
        let input: Vec<GpuCase> = cases
            .iter()
            .map(|c| {
                let q = |q: &UnitQuaternion<f32>| [q.i, q.j, q.k, q.w];
                let p = |v: &Vector3<f32>, w: f32| [v.x, v.y, v.z, w];
                let mut g = GpuCase {
                    head: [0, c.a as u32, 0, 0],
                    pos_a: p(&c.pos, 0.0),
                    q_a: q(&c.q),
                    ..Default::default()
                };
                match &c.other {
                    Other::Body(b, pos, qb) => {
                        g.head[2] = *b as u32;
                        g.pos_b = p(pos, 0.0);
                        g.q_b = q(qb);
                    }
                    Other::Sphere(centre, r) => {
                        g.head[0] = 1;
                        g.pos_b = p(centre, *r);
                    }
                    Other::Plane(point, normal) => {
                        g.head[0] = 2;
                        g.pos_b = p(point, 0.0);
                        g.q_b = p(normal, 0.0);
                    }
                    Other::Polygons(polys, normal) => {
                        g.head[0] = if polys.len() == 2 { 4 } else { 3 };
                        g.head[3] = walls.len() as u32;
                        g.misc[0] = polys[0].len() as u32;
                        g.misc[1] = polys.len() as u32;
                        for poly in polys {
                            assert_eq!(poly.len(), polys[0].len());
                            walls.extend(poly.iter().map(|v| p(v, 0.0)));
                        }
                        g.q_b = p(normal, 0.0);
                    }
                }
                g
            })
            .collect();
        let s = shapes();
        let source = compose(&[COMMON, POLY, KERNEL]);
        let cases_buf = gpu.storage("cases", &input);
        let walls_buf = gpu.storage("walls", &walls);
        let out_buf = gpu.zeroed(
            "results",
            (input.len() * std::mem::size_of::<GpuResult>()) as u64,
        );
        let shapes_buf = gpu.storage("poly_shapes", &s.table.shapes);
        let data_buf = gpu.storage("poly_data", &s.table.data);
        // (Layouts come from the shader: only the polygon kernel binds the
        // walls.) The kernels compile on threads of their own: lavapipe
        // spends seconds on each, on the calling thread.
        std::thread::scope(|scope| {
            for (entry, group0) in [
                ("polyhedra", vec![&cases_buf, &out_buf]),
                ("spheres_and_planes", vec![&cases_buf, &out_buf]),
                ("polygons", vec![&cases_buf, &out_buf, &walls_buf]),
            ] {
                let (gpu, source, groups1) = (&gpu, &source, [&shapes_buf, &data_buf]);
                let threads = input.len() as u32;
                scope.spawn(move || {
                    let t = std::time::Instant::now();
                    gpu.run_once(source, entry, &[&group0, &groups1], threads);
                    eprintln!(
                        "{entry}: compiled and ran in {:.2} s",
                        t.elapsed().as_secs_f64()
                    );
                });
            }
        });
        let results = gpu.read::<GpuResult>(&out_buf, input.len());
        let seconds = started.elapsed().as_secs_f64();
        eprintln!(
            "{} cases on the device (with compile) in {seconds:.2} s",
            cases.len()
        );
        Some(Run {
            cases,
            gpu: results,
        })
    })
    .as_ref()
}

/// The shader's manifold as the Rust type.
fn manifold_of(r: &GpuResult) -> Option<Manifold<f32>> {
    if r.area_hit[1] == 0.0 {
        return None;
    }
    let v = |a: &[f32; 4]| Vector3::new(a[0], a[1], a[2]);
    Some(Manifold {
        normal: v(&r.normal_overlap),
        overlap: r.normal_overlap[3],
        weighted_sum: v(&r.weighted_sum_weight),
        weight: r.weighted_sum_weight[3],
        patch_moment: v(&r.patch_moment_weight),
        patch_weight: r.patch_moment_weight[3],
        patch_area: r.area_hit[0],
    })
}

/// World vertices of a body, f64.
fn world_vertices(s: Solid, pos: &Vector3<f32>, q: &UnitQuaternion<f32>) -> Vec<Vector3<f64>> {
    let pose = Pose::new(pos.cast::<f64>(), &q.cast::<f64>());
    geom(s)
        .vertices
        .iter()
        .map(|v| pose.to_world(&v.cast()))
        .collect()
}

/// The overlap of the two bodies' projections on `n` (b to a), in f64:
/// the SAT depth along that axis.
fn projection_depth(c: &Case, n: &Vector3<f64>) -> Option<f64> {
    let a = world_vertices(c.a, &c.pos, &c.q);
    let b: Vec<Vector3<f64>> = match &c.other {
        Other::Body(s, pos, q) => world_vertices(*s, pos, q),
        Other::Polygons(polys, _) => polys.iter().flatten().map(|v| v.cast()).collect(),
        Other::Sphere(centre, r) => {
            let low_a = a.iter().map(|x| x.dot(n)).fold(f64::MAX, f64::min);
            return Some(centre.cast::<f64>().dot(n) + *r as f64 - low_a);
        }
        Other::Plane(..) => return None,
    };
    let low_a = a.iter().map(|x| x.dot(n)).fold(f64::MAX, f64::min);
    let high_b = b.iter().map(|x| x.dot(n)).fold(f64::MIN, f64::max);
    Some(high_b - low_a)
}

/// The pair's size L: the summed bounding radii (a's alone against a wall).
fn size(c: &Case) -> f64 {
    let ra = geom(c.a).bounding_radius as f64;
    match &c.other {
        Other::Body(b, ..) => ra + geom(*b).bounding_radius as f64,
        Other::Sphere(_, r) => ra + *r as f64,
        _ => ra,
    }
}

/// The measured agreement of one category, each error in units of its
/// tolerance's scale (see the module doc).
#[derive(Debug, Default)]
struct Agreement {
    cases: usize,
    both: usize,
    flips: usize,
    ties: usize,
    /// Near-zero-depth contacts (overlap below FLIP_BAND) whose point
    /// differs: a degenerate clip's fallback point decided by rounding.
    rounding: usize,
    patches: usize,
    /// Largest normal angle, rad.
    max_angle: f64,
    /// Largest |overlap difference| / L.
    max_overlap: f64,
    /// Largest |point difference| / L.
    max_point: f64,
    /// Largest |point difference| / (eps L (1 + L / overlap)).
    max_point_k: f64,
    /// Largest |patch area difference| / (eps L^2 (1 + L / overlap)).
    max_area_k: f64,
    /// Largest |patch area difference| / patch area, for overlaps above 1e-3 L.
    max_area_rel: f64,
    /// The overlap (/ L) where max_point_k was met.
    overlap_at_point_k: f64,
}

/// The scale of the force point's and patch's rounding: eps L, and eps L^2
/// / overlap for the depth weights (module doc).
fn conditioning(l: f64, overlap: f64) -> f64 {
    EPS * l * (1.0 + l / overlap.max(1e-30))
}

/// The shader's manifold_geometry output, checked against Manifold::geometry
/// of its own manifold.
fn check_geometry(r: &GpuResult, h: &dem_core::physics::contact_law::ContactGeometry<f32>) -> bool {
    let v = |a: &[f32; 4]| Vector3::new(a[0], a[1], a[2]);
    let same_point = (v(&r.g_point_area) - h.point).norm() <= 1e-6 * h.point.norm().max(1.0);
    same_point
        && v(&r.g_normal_overlap) == h.normal
        && r.g_normal_overlap[3] == h.overlap
        && r.g_point_area[3] == h.patch_area
}

/// Compares the shader with the Rust rule on every case of `category`;
/// panics on a disagreement outside the tolerances.
fn agreement(category: Category) -> Option<Agreement> {
    let run = run()?;
    let mut a = Agreement::default();
    let mut failures = Vec::new();
    for (i, (c, r)) in run.cases.iter().zip(&run.gpu).enumerate() {
        if c.category != category {
            continue;
        }
        a.cases += 1;
        let l = size(c);
        let rust = reference(c);
        let wgsl = manifold_of(r);
        let (m, w) = match (rust, wgsl) {
            (Some(m), Some(w)) => (m, w),
            (None, None) => continue,
            (one, other) => {
                let depth = one.or(other).unwrap().overlap as f64;
                if depth < FLIP_BAND * l {
                    a.flips += 1;
                } else {
                    failures.push(format!(
                        "case {i}: contact in Rust {} in WGSL {} with overlap {depth:e}: {c:?}",
                        one.is_some(),
                        other.is_some()
                    ));
                }
                continue;
            }
        };
        a.both += 1;
        let (g, h) = (m.geometry(), w.geometry());
        if !check_geometry(r, &h) {
            failures.push(format!(
                "case {i}: manifold_geometry differs from Manifold::geometry: {r:?}"
            ));
        }
        let n_rust = g.normal.cast::<f64>();
        let n_wgsl = h.normal.cast::<f64>();
        let angle = n_rust.cross(&n_wgsl).norm().atan2(n_rust.dot(&n_wgsl));
        let d_overlap = (g.overlap as f64 - h.overlap as f64).abs();
        let d_point = (g.point - h.point).cast::<f64>().norm();
        let overlap = g.overlap.min(h.overlap) as f64;
        let scale = conditioning(l, overlap);
        let d_area = (g.patch_area - h.patch_area).abs() as f64;
        let kinds_differ = (m.patch_weight > 0.0) != (w.patch_weight > 0.0);
        if angle > NORMAL_TOL
            || kinds_differ
            || d_point > POINT_K * scale
            || d_area > POINT_K * scale * l
        {
            // A tie between equivalent axes? Both normals must be
            // least-depth axes: their projection depths agree within the tie
            // margin and rounding.
            if overlap < FLIP_BAND * l && angle <= NORMAL_TOL && d_overlap <= OVERLAP_TOL * l {
                // Within rounding of zero depth, clipping may leave no
                // penetrating point on one side or both, and the fallback
                // (the deepest vertex or polygon corner) is a coin toss
                // between corners at equal height (the Rust rule's fallback
                // may pick a polygon corner far from the body; at this depth
                // the force is nil). Normal and overlap still agree.
                a.rounding += 1;
                continue;
            }
            let tie_margin = pc::TIE_TOLERANCE * l + 2.0 * OVERLAP_TOL * l;
            let valid = match (projection_depth(c, &n_rust), projection_depth(c, &n_wgsl)) {
                (Some(dr), Some(dw)) => (dr - dw).abs() <= tie_margin && d_overlap <= tie_margin,
                // A plane: the same normal; the tie is between two
                // incident faces equally anti-parallel to it.
                _ => angle <= NORMAL_TOL && d_overlap <= OVERLAP_TOL * l && plane_face_tie(c),
            };
            if valid {
                a.ties += 1;
                continue;
            }
            failures.push(format!(
                "case {i}: angle {angle:e} overlap {} vs {} point {:?} vs {:?} (scale {scale:e}) area {} vs {} \
                 patch weights {} {}: {c:?}",
                g.overlap,
                h.overlap,
                g.point.as_slice(),
                h.point.as_slice(),
                g.patch_area,
                h.patch_area,
                m.patch_weight,
                w.patch_weight
            ));
            continue;
        }
        if d_overlap > OVERLAP_TOL * l {
            failures.push(format!(
                "case {i}: overlap {} vs {}: {c:?}",
                g.overlap, h.overlap
            ));
        }
        a.max_angle = a.max_angle.max(angle);
        a.max_overlap = a.max_overlap.max(d_overlap / l);
        a.max_point = a.max_point.max(d_point / l);
        if d_point / scale > a.max_point_k {
            a.max_point_k = d_point / scale;
            a.overlap_at_point_k = overlap / l;
        }
        a.max_area_k = a.max_area_k.max(d_area / (scale * l));
        if m.patch_area > 0.0 {
            a.patches += 1;
            if overlap > 1e-3 * l {
                a.max_area_rel = a.max_area_rel.max(d_area / m.patch_area as f64);
            }
        }
    }
    eprintln!(
        "{category:?}: {} cases, {} contacts in both, {} flips, {} ties, {} rounding, {} patches; max normal angle \
         {:.2e} rad, overlap {:.2e} L ({:.1} eps L), point {:.2e} L, point / (eps L (1 + L/overlap)) \
         {:.1} (at overlap {:.1e} L), area / (eps L^2 (1 + L/overlap)) {:.1}, area relative (overlap > 1e-3 L) {:.1e}",
        a.cases,
        a.both,
        a.flips,
        a.ties,
        a.rounding,
        a.patches,
        a.max_angle,
        a.max_overlap,
        a.max_overlap / EPS,
        a.max_point,
        a.max_point_k,
        a.overlap_at_point_k,
        a.max_area_k,
        a.max_area_rel,
    );
    assert!(
        failures.is_empty(),
        "{} disagreements:\n{}",
        failures.len(),
        failures.join("\n")
    );
    Some(a)
}

/// Whether the case is a plane under a body with two faces equally (to
/// rounding) anti-parallel to the plane's normal: the incident face, and so
/// the patch, is then a coin toss between them.
fn plane_face_tie(c: &Case) -> bool {
    let Other::Plane(_, normal) = &c.other else {
        return false;
    };
    let n = c.q.cast::<f64>().inverse() * normal.cast::<f64>();
    let mut dots: Vec<f64> = geom(c.a)
        .faces
        .iter()
        .map(|f| f.normal.cast::<f64>().dot(&n))
        .collect();
    dots.sort_by(f64::total_cmp);
    dots[1] - dots[0] < 1e-5
}

/// The common checks: enough contacts to mean something, and few cases
/// decided by rounding. A tenth of the touching cases are placed within
/// 1e-7 of contact (`dem_overlap`), inside FLIP_BAND, where existence and
/// the fallback point are decided by rounding: at most half of them (a
/// twentieth of all) may flip or differ. Ties between equivalent axes need
/// two depths within rounding of the tie margin: at most 2 % of the cases
/// (the near-aligned cubes and flat walls are built to hit them).
fn check(a: Option<Agreement>, min_contacts: usize) {
    let Some(a) = a else { return };
    assert!(a.both >= min_contacts, "only {} contacts: {a:?}", a.both);
    assert!(
        a.flips + a.rounding <= a.cases / 20,
        "{} flips, {} rounding: {a:?}",
        a.flips,
        a.rounding
    );
    assert!(a.ties <= a.cases / 50, "{} ties: {a:?}", a.ties);
}

#[test]
fn dodecahedra_agree_with_the_rust_rule() {
    check(agreement(Category::DodecaDodeca), 400);
}

#[test]
fn cubes_agree_with_the_rust_rule() {
    check(agreement(Category::CubeCube), 250);
}

#[test]
fn nearly_aligned_cubes_face_to_face_agree_with_the_rust_rule() {
    check(agreement(Category::CubeCubeAligned), 300);
}

#[test]
fn tetrahedra_and_cubes_agree_with_the_rust_rule() {
    check(agreement(Category::TetraCube), 250);
}

#[test]
fn a_dodecahedron_and_spheres_agree_with_the_rust_rule() {
    check(agreement(Category::DodecaSphere), 300);
}

#[test]
fn polyhedra_on_planes_agree_with_the_rust_rule() {
    check(agreement(Category::DodecaPlane), 250);
    check(agreement(Category::CubePlane), 250);
}

#[test]
fn a_cube_on_polygon_walls_agrees_with_the_rust_rule() {
    check(agreement(Category::CubeSquare), 150);
    check(agreement(Category::CubeTriangle), 100);
}

#[test]
fn merged_triangles_agree_with_the_rust_merge() {
    check(agreement(Category::CubeMergedTriangles), 150);
}
