//! Kernel-level twin test of `sphere_contact.wgsl` against its Rust twins
//! `dem_core::physics::contact_law::sphere_sphere` and
//! `dem_core::physics::geometry` (a plane's and a polygon's
//! `WallElement::contact`, `closest_point_on_polygon`, `point_on_polygon`),
//! run in `f32` on the same `f32` inputs.
//!
//! All cases run once, in one kernel (`spheres`), compiled once; each test
//! then checks its own outputs. The error model, the tolerances and the
//! comparison are the `twin` module's (its doc).
//!
//! On lavapipe (llvmpipe, LLVM 15): sphere_sphere, sphere_plane,
//! closest_point_on_polygon and sphere_polygon bit-equal in every number.
//!
//! # Not twinned
//!
//! - The de-duplication of a sphere's contacts with two mesh triangles
//!   (dem-cpu walls.rs `keep_distinct`) is written inline in forces.wgsl, not
//!   in sphere_contact.wgsl; not tested here.

mod twin;

use dem_core::physics::contact_law::{self as cl, ContactGeometry};
use dem_core::physics::geometry::{self, polygon_normal, Region, WallElement};
use dem_core::rng::SplitMix64;
use nalgebra::{UnitQuaternion, Vector3};
use std::sync::OnceLock;
use twin::{
    along, f32v, log_uniform, p4, run_kernel, unit32, x, xv, Check, Regimes, E, SPHERE_CONTACT, V,
};

/// The WGSL under test and the test kernel: the one place that lists them.
fn source() -> String {
    twin::source(&[SPHERE_CONTACT], KERNEL)
}

/// Slots (vec4) per case in and out of the kernel.
const SPH_IN: usize = 6;
const SPH_OUT: usize = 8;

/// The test kernel (after `twin::KERNEL_HEADER`): its layouts are `SPH_IN`,
/// `SPH_OUT` and the slots `run` writes; `walls` holds the polygons'
/// vertices.
const KERNEL: &str = r#"
const SPH_IN: u32 = 6u;
const SPH_OUT: u32 = 8u;

@group(0) @binding(2) var<storage, read> walls: array<vec4<f32>>;

// (centre, radius), (other centre, radius), (plane point, tolerance),
// (plane normal, -), (polygon normal, -), (vertex count, first vertex, -, -).
@compute @workgroup_size(64)
fn spheres(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = case_index(gid, nwg);
    if (i >= arrayLength(&inp) / SPH_IN) {
        return;
    }
    let k = i * SPH_IN;
    let p = inp[k].xyz;
    let r = inp[k].w;
    let o = i * SPH_OUT;
    let ss = sphere_sphere(p, r, inp[k + 1u].xyz, inp[k + 1u].w);
    outp[o] = vec4<f32>(ss.normal, ss.overlap);
    outp[o + 1u] = vec4<f32>(ss.point, select(0.0, 1.0, ss.hit));
    let sp = sphere_plane(p, r, inp[k + 2u].xyz, inp[k + 3u].xyz);
    outp[o + 2u] = vec4<f32>(sp.normal, sp.overlap);
    outp[o + 3u] = vec4<f32>(sp.point, select(0.0, 1.0, sp.hit));
    let count = u32(inp[k + 5u].x);
    let first = u32(inp[k + 5u].y);
    let normal = inp[k + 4u].xyz;
    var v: Polygon;
    for (var j = 0u; j < count; j++) {
        v[j] = walls[first + j].xyz;
    }
    let c = closest_point_on_polygon(p, &v, count, normal);
    outp[o + 4u] = vec4<f32>(c.point, f32(c.region));
    let t = sphere_polygon(p, r, &v, count, normal);
    outp[o + 5u] = vec4<f32>(t.geo.normal, t.geo.overlap);
    outp[o + 6u] = vec4<f32>(t.geo.point, select(0.0, 1.0, t.geo.hit));
    let on = point_on_polygon(p, &v, count, normal, inp[k + 2u].w);
    outp[o + 7u] = vec4<f32>(f32(t.region), select(0.0, 1.0, on), 0.0, 0.0);
}
"#;

// ---------------------------------------------------------------------------
// Sphere contacts.

#[derive(Clone, Debug)]
struct SphCase {
    p: Vector3<f32>,
    r: f32,
    other: Vector3<f32>,
    other_r: f32,
    plane_point: Vector3<f32>,
    plane_normal: Vector3<f32>,
    polygon: Vec<Vector3<f32>>,
    polygon_normal: Vector3<f32>,
    tol: f32,
    regime: &'static str,
}

fn sph_cases() -> Vec<SphCase> {
    let mut rng = SplitMix64::new(0x7370_6865_7265);
    let mut out = Vec::new();
    let regimes = [
        "over the face",
        "beyond an edge",
        "beyond a corner",
        "exactly over an edge",
        "exactly over a corner",
        "far",
    ];
    for i in 0..600 {
        let regime = regimes[i % regimes.len()];
        let r = log_uniform(&mut rng, 1e-3, 1e-1);
        // A polygon: a triangle, a square or a pentagon.
        let count = 3 + i % 3;
        let size = r * rng.range(0.5, 20.0);
        let exact = regime.starts_with("exactly");
        let frame = if exact && i % 12 < 6 {
            // Axis-aligned with exactly representable vertices: the edge or
            // corner below the centre is exact in f32 too.
            UnitQuaternion::identity()
        } else {
            rng.unit_quaternion()
        };
        let axis_aligned = frame == UnitQuaternion::identity();
        let polygon: Vec<Vector3<f32>> = if axis_aligned {
            // A square or a right triangle at an exactly representable
            // place: its first edge runs along x, and its midpoint and
            // vertices are exact in f32.
            let (o, s) = (Vector3::new(0.25f32, -0.125, 0.375), size as f32);
            let mut v = vec![o, o + Vector3::new(s, 0.0, 0.0)];
            if count == 4 {
                v.push(o + Vector3::new(s, s, 0.0));
            }
            v.push(o + Vector3::new(0.0, s, 0.0));
            v
        } else {
            let origin = Vector3::new(
                rng.range(-0.5, 0.5),
                rng.range(-0.5, 0.5),
                rng.range(-0.5, 0.5),
            );
            (0..count)
                .map(|k| {
                    let a = 2.0 * std::f64::consts::PI * (k as f64 + 0.1 * rng.uniform())
                        / count as f64;
                    f32v(&(origin + frame * Vector3::new(size * a.cos(), size * a.sin(), 0.0)))
                })
                .collect()
        };
        let count = polygon.len();
        let pn64: Vec<Vector3<f64>> = polygon.iter().map(|v| v.cast()).collect();
        let polygon_normal = f32v(&polygon_normal(&pn64).unwrap());
        let height = r * rng.range(-1.5, 1.5);
        let up = polygon_normal.cast::<f64>() * height;
        let k = if axis_aligned {
            0
        } else {
            (rng.uniform() * count as f64) as usize
        };
        let (va, vb) = (pn64[k], pn64[(k + 1) % count]);
        let centroid = pn64.iter().sum::<Vector3<f64>>() / count as f64;
        let outward = (vb - va).cross(&polygon_normal.cast::<f64>()).normalize();
        let beyond = r * log_uniform(&mut rng, 1e-7, 1.0);
        let centre = match regime {
            "over the face" => centroid + (va - centroid) * rng.range(0.0, 0.99) + up,
            "beyond an edge" => va + (vb - va) * rng.range(0.01, 0.99) + outward * beyond + up,
            "beyond a corner" => va + (va - centroid).normalize() * beyond + up,
            "exactly over an edge" => va + (vb - va) * rng.range(0.0, 1.0) + up,
            "exactly over a corner" => va + up,
            _ => centroid + rng.unit_vector() * size * 3.0,
        };
        let p = if axis_aligned {
            // Right above the f32 edge midpoint or vertex (normal +z).
            let on = if regime == "exactly over a corner" {
                polygon[0]
            } else {
                (polygon[0] + polygon[1]) * 0.5
            };
            Vector3::new(on.x, on.y, on.z + height as f32)
        } else {
            f32v(&centre)
        };
        let p64 = p.cast::<f64>();
        // The other sphere: touching (overlap 0 to 3 %), near miss, or
        // coincident.
        let other_r = log_uniform(&mut rng, 1e-3, 1e-1);
        let gap = match i % 4 {
            0 => -(r + other_r) * log_uniform(&mut rng, 1e-7, 3e-2),
            1 => (r + other_r) * log_uniform(&mut rng, 1e-7, 1e-1),
            2 => -(r + other_r) * rng.range(0.0, 1.0),
            _ => -(r + other_r) * log_uniform(&mut rng, 1e-4, 3e-2),
        };
        let other = if i % 50 == 7 {
            p64
        } else {
            p64 + rng.unit_vector() * (r + other_r + gap)
        };
        // A plane at a signed distance from the centre.
        let plane_normal = unit32(&mut rng);
        let s = r * rng.range(-0.5, 1.5);
        let plane_point = p64 - plane_normal.cast::<f64>() * s
            + plane_normal.cast::<f64>().cross(&rng.unit_vector()) * rng.range(0.0, 1.0);
        // point_on_polygon's tolerance: random, or within 2e-4 of the
        // centre's distance (either side), where the comparison decides.
        let dist = {
            let v64: Vec<Vector3<f64>> = polygon.iter().map(|v| v.cast()).collect();
            let p64 = p.cast::<f64>();
            (p64 - geometry::closest_point_on_polygon(&p64, &v64, &polygon_normal.cast()).0).norm()
        };
        let tol = match i % 5 {
            0 => dist * (1.0 - 2e-4),
            1 => dist * (1.0 + 2e-4),
            _ => r * rng.range(0.0, 2.0),
        } as f32;
        let mut c = SphCase {
            p,
            r: r as f32,
            other: f32v(&other),
            other_r: other_r as f32,
            plane_point: f32v(&plane_point),
            plane_normal,
            polygon,
            polygon_normal,
            tol,
            regime,
        };
        if i % 50 == 23 {
            // Exactly touching (a "far" case, so the polygon does not
            // care): dyadic radii and a centre on a 2^-20 grid, the other
            // sphere at r + r' along x and the plane at r along z, so that
            // dist^2 = reach^2 and s = r to the last bit (no contact: the
            // rules test >=).
            let grid = |v: f32| (v * 1048576.0).round() / 1048576.0;
            c.p = c.p.map(grid);
            c.r = 0.03125;
            c.other_r = 0.015625;
            c.other = c.p + Vector3::new(c.r + c.other_r, 0.0, 0.0);
            c.plane_normal = Vector3::z();
            c.plane_point = c.p - Vector3::new(0.0, 0.0, c.r);
            c.regime = "exactly touching";
        }
        if axis_aligned && i % 24 == 3 {
            // Exactly touching the first edge's midpoint (from above or
            // below): dist = r to the last bit, so no contact (>=).
            c.r = 0.03125;
            c.p.z = c.polygon[0].z + if i % 48 == 3 { c.r } else { -c.r };
            c.regime = "exactly touching an edge";
        }
        out.push(c);
    }
    out
}

/// Closest-point regions as the shader numbers them.
fn region_kind(r: Region) -> u32 {
    match r {
        Region::Face => 0,
        Region::Edge(_) => 1,
        Region::Vertex(_) => 2,
    }
}

/// A contact geometry of the models: the hit (and whether rounding may
/// decide it), normal, overlap, point.
struct GeoModel {
    hit: bool,
    hit_ambiguous: bool,
    normal: V,
    overlap: E,
    point: V,
}

fn sphere_sphere_model(pa: V, ra: E, pb: V, rb: E) -> GeoModel {
    let d = pa.sub(pb);
    let reach = ra + rb;
    let dist2 = d.dot(d);
    let margin = dist2 - reach * reach;
    // f32 subtraction of equal values is exactly zero, of others never.
    let coincident = d.0.iter().all(|c| c.v == 0.0);
    let dist = dist2.sqrt();
    let normal = along(d, dist, x(1.0));
    let overlap = reach - dist;
    GeoModel {
        hit: margin.v < 0.0 && !coincident,
        hit_ambiguous: margin.ambiguous(),
        normal,
        overlap,
        point: pa.sub(normal.scale(ra - overlap * x(0.5))),
    }
}

fn sphere_plane_model(p: V, r: E, point: V, normal: V) -> GeoModel {
    let s = p.sub(point).dot(normal);
    let margin = s - r;
    let overlap = r - s;
    GeoModel {
        hit: margin.v < 0.0,
        hit_ambiguous: margin.ambiguous(),
        normal,
        overlap,
        point: p.sub(normal.scale(r - overlap * x(0.5))),
    }
}

/// sphere_contact.wgsl's closest_point_on_polygon: the point, its region,
/// and whether rounding may decide the region.
fn closest_model(p: V, verts: &[V], normal: V) -> (V, u32, bool) {
    let n = verts.len();
    let mut inside = true;
    let mut surely_outside = false;
    let mut edge_line_tie = false;
    for i in 0..n {
        let (a, b) = (verts[i], verts[(i + 1) % n]);
        let s = p.sub(a).dot(b.sub(a).cross(normal));
        if s.v > 0.0 {
            inside = false;
        }
        if s.v > s.e {
            surely_outside = true;
        }
        edge_line_tie |= s.ambiguous();
    }
    let inside_tie = edge_line_tie && !surely_outside;
    let face = p.sub(normal.scale(p.sub(verts[0]).dot(normal)));
    // Each edge's closest point and distance.
    let edges: Vec<(V, u32, bool, E)> = (0..n)
        .map(|i| {
            let (a, b) = (verts[i], verts[(i + 1) % n]);
            let ab = b.sub(a);
            let t = p.sub(a).dot(ab).div(ab.dot(ab));
            let near_end = t.ambiguous() || (t - x(1.0)).ambiguous();
            let (q, region) = if near_end {
                // Either the vertex or a point of the edge within rounding of it.
                let tc = E {
                    v: t.v.clamp(0.0, 1.0),
                    ..t
                };
                (
                    a.add(ab.scale(tc)),
                    if t.v <= 0.0 || t.v >= 1.0 { 2 } else { 1 },
                )
            } else if t.v <= 0.0 {
                (a, 2)
            } else if t.v >= 1.0 {
                (b, 2)
            } else {
                (a.add(ab.scale(t)), 1)
            };
            let d = p.sub(q);
            (q, region, near_end, d.dot(d))
        })
        .collect();
    let best = (0..n)
        .min_by(|&i, &j| edges[i].3.v.total_cmp(&edges[j].3.v))
        .unwrap();
    let (mut q, region, mut ambiguous, d2) = edges[best];
    for (j, e) in edges.iter().enumerate() {
        if j != best && (e.3.v - d2.v).abs() <= e.3.e + d2.e {
            // Two edges equally close within rounding: either point.
            q = q.max_bound(e.0).widen((q.value() - e.0.value()).norm());
            ambiguous |= e.1 != region;
        }
    }
    if inside_tie {
        let (chosen, other) = if inside { (face, q) } else { (q, face) };
        let d = (chosen.value() - other.value()).norm();
        return (
            chosen.max_bound(other).widen(d),
            if inside { 0 } else { region },
            true,
        );
    }
    if inside {
        (face, 0, false)
    } else {
        (q, region, ambiguous)
    }
}

fn sphere_polygon_model(p: V, r: E, verts: &[V], normal: V) -> (GeoModel, u32, bool) {
    let (q, region, region_tie) = closest_model(p, verts, normal);
    let d = p.sub(q);
    let dist2 = d.dot(d);
    let margin = dist2 - r * r;
    let dist = dist2.sqrt();
    let n = if dist.v > 0.0 {
        along(d, dist, x(1.0))
    } else {
        normal
    };
    let overlap = r - dist;
    let geo = GeoModel {
        hit: margin.v < 0.0,
        hit_ambiguous: margin.ambiguous(),
        normal: n,
        overlap,
        point: p.sub(n.scale(r - overlap * x(0.5))),
    };
    (geo, region, region_tie)
}

// ---------------------------------------------------------------------------
// Running the kernel.

struct Run {
    sph_cases: Vec<SphCase>,
    sph: Vec<[f32; 4]>,
}

/// All cases on the device, once; `None` without one (the tests then skip).
fn run() -> Option<&'static Run> {
    static RUN: OnceLock<Option<Run>> = OnceLock::new();
    RUN.get_or_init(|| {
        let gpu = twin::gpu()?;
        let sph_cases = sph_cases();
        let mut walls: Vec<[f32; 4]> = Vec::new();
        let sph_in: Vec<[f32; 4]> = sph_cases
            .iter()
            .flat_map(|c| {
                let first = walls.len() as f32;
                walls.extend(c.polygon.iter().map(|v| p4(v, 0.0)));
                let slots: [[f32; 4]; SPH_IN] = [
                    p4(&c.p, c.r),
                    p4(&c.other, c.other_r),
                    p4(&c.plane_point, c.tol),
                    p4(&c.plane_normal, 0.0),
                    p4(&c.polygon_normal, 0.0),
                    [c.polygon.len() as f32, first, 0.0, 0.0],
                ];
                slots
            })
            .collect();
        let sph = run_kernel(
            &gpu,
            &source(),
            "spheres",
            &sph_in,
            &[("walls", &walls)],
            sph_cases.len(),
            SPH_OUT,
        );
        Some(Run { sph_cases, sph })
    })
    .as_ref()
}

// ---------------------------------------------------------------------------
// Sphere contacts' tests.

/// Compares a contact geometry (hit, normal, overlap, point).
fn check_geo(
    check: &mut Check,
    i: usize,
    tag: &str,
    out: &[[f32; 4]],
    rust: Option<&ContactGeometry<f32>>,
    m: &GeoModel,
) -> bool {
    let gpu_hit = out[1][3] == 1.0;
    check.same(
        i,
        &format!("{tag} hit"),
        gpu_hit,
        rust.is_some(),
        m.hit_ambiguous,
    );
    check.same(
        i,
        &format!("{tag} model hit"),
        m.hit,
        rust.is_some(),
        m.hit_ambiguous,
    );
    match rust {
        Some(g) if gpu_hit => {
            check.vec(i, &format!("{tag} normal"), &out[0], &g.normal, m.normal);
            check.num(
                i,
                &format!("{tag} overlap"),
                out[0][3],
                g.overlap,
                m.overlap,
            );
            check.vec(i, &format!("{tag} point"), &out[1], &g.point, m.point);
            true
        }
        _ => false,
    }
}

fn sph_check(
    name: &'static str,
    f: impl Fn(&mut Check, &mut Regimes, usize, &SphCase, &[[f32; 4]]),
) -> Option<Regimes> {
    let run = run()?;
    let mut check = Check::new(name);
    let mut regimes = Regimes::default();
    for (i, c) in run.sph_cases.iter().enumerate() {
        f(
            &mut check,
            &mut regimes,
            i,
            c,
            &run.sph[i * SPH_OUT..(i + 1) * SPH_OUT],
        );
    }
    check.finish();
    eprintln!("{name}: {:?}", regimes.0);
    Some(regimes)
}

#[test]
fn sphere_sphere_agrees_with_the_rust_rule() {
    let Some(r) = sph_check("sphere_sphere", |check, regimes, i, c, out| {
        let rust = cl::sphere_sphere(&c.p, c.r, &c.other, c.other_r);
        let m = sphere_sphere_model(xv(&c.p), x(c.r), xv(&c.other), x(c.other_r));
        let hit = check_geo(check, i, &format!("{i}"), &out[0..2], rust.as_ref(), &m);
        regimes.add(if hit {
            "touching"
        } else if c.p == c.other {
            "coincident"
        } else {
            "apart"
        });
        if c.regime == "exactly touching" {
            assert!(
                rust.is_none() && out[1][3] == 0.0,
                "case {i}: exactly touching spheres touch: Rust {}, WGSL {}",
                rust.is_some(),
                out[1][3] == 1.0
            );
            regimes.add(c.regime);
        }
    }) else {
        return;
    };
    r.at_least("touching", 200);
    r.at_least("apart", 100);
    r.at_least("coincident", 5);
    r.at_least("exactly touching", 5);
}

#[test]
fn sphere_plane_agrees_with_the_rust_rule() {
    let Some(r) = sph_check("sphere_plane", |check, regimes, i, c, out| {
        let plane = WallElement::Plane {
            point: c.plane_point,
            normal: c.plane_normal,
        };
        let rust = plane.contact(&c.p, c.r);
        if let Some((_, region)) = &rust {
            assert_eq!(*region, Region::Face);
        }
        let m = sphere_plane_model(xv(&c.p), x(c.r), xv(&c.plane_point), xv(&c.plane_normal));
        let hit = check_geo(
            check,
            i,
            &format!("{i}"),
            &out[2..4],
            rust.as_ref().map(|t| &t.0),
            &m,
        );
        regimes.add(if hit { "touching" } else { "apart" });
        if c.regime == "exactly touching" {
            assert!(
                rust.is_none() && out[3][3] == 0.0,
                "case {i}: a sphere exactly touching a plane touches: Rust {}, WGSL {}",
                rust.is_some(),
                out[3][3] == 1.0
            );
            assert!(
                !m.hit_ambiguous,
                "case {i}: exact touching left to rounding by the model (ambiguous: {:?})",
                m.hit_ambiguous
            );
            regimes.add(c.regime);
        }
    }) else {
        return;
    };
    r.at_least("touching", 200);
    r.at_least("apart", 100);
    r.at_least("exactly touching", 5);
}

#[test]
fn closest_point_on_polygon_agrees_with_the_rust_rule() {
    let Some(r) = sph_check("closest_point_on_polygon", |check, regimes, i, c, out| {
        let (q, region) = geometry::closest_point_on_polygon(&c.p, &c.polygon, &c.polygon_normal);
        let verts: Vec<V> = c.polygon.iter().map(xv).collect();
        let (mq, m_region, tie) = closest_model(xv(&c.p), &verts, xv(&c.polygon_normal));
        let tag = format!("{i} ({})", c.regime);
        check.vec(i, &format!("{tag} point"), &out[4], &q, mq);
        check.same(
            i,
            &format!("{tag} region"),
            out[4][3] as u32,
            region_kind(region),
            tie,
        );
        check.same(
            i,
            &format!("{tag} model region"),
            m_region,
            region_kind(region),
            tie,
        );
        regimes.add(&format!("region {}", region_kind(region)));
        regimes.add(c.regime);
        if tie {
            regimes.add("region decided by rounding");
        }
    }) else {
        return;
    };
    r.at_least("region 0", 100);
    r.at_least("region 1", 80);
    r.at_least("region 2", 80);
    r.at_least("region decided by rounding", 20);
}

#[test]
fn sphere_polygon_and_point_on_polygon_agree_with_the_rust_rule() {
    let Some(r) = sph_check("sphere_polygon", |check, regimes, i, c, out| {
        let wall = WallElement::Polygon {
            vertices: c.polygon.clone(),
            normal: c.polygon_normal,
        };
        let rust = wall.contact(&c.p, c.r);
        let verts: Vec<V> = c.polygon.iter().map(xv).collect();
        let (m, m_region, tie) =
            sphere_polygon_model(xv(&c.p), x(c.r), &verts, xv(&c.polygon_normal));
        let tag = format!("{i} ({})", c.regime);
        let hit = check_geo(check, i, &tag, &out[5..7], rust.as_ref().map(|t| &t.0), &m);
        if c.regime == "exactly touching an edge" {
            assert!(
                rust.is_none() && out[6][3] == 0.0,
                "case {i}: a sphere exactly touching an edge touches: Rust {}, WGSL {}",
                rust.is_some(),
                out[6][3] == 1.0
            );
            assert!(
                !m.hit_ambiguous,
                "case {i}: exact touching left to rounding by the model (ambiguous: {:?})",
                m.hit_ambiguous
            );
            regimes.add(c.regime);
        }
        if let (true, Some((_, region))) = (hit, &rust) {
            check.same(
                i,
                &format!("{tag} region"),
                out[7][0] as u32,
                region_kind(*region),
                tie,
            );
            check.same(
                i,
                &format!("{tag} model region"),
                m_region,
                region_kind(*region),
                tie,
            );
            regimes.add(&format!("touching region {}", region_kind(*region)));
        }
        // point_on_polygon on the centre, with the case's tolerance.
        let on = geometry::point_on_polygon(&c.p, &c.polygon, &c.polygon_normal, c.tol);
        let (q, _, _) = closest_model(xv(&c.p), &verts, xv(&c.polygon_normal));
        let d = xv(&c.p).sub(q);
        let margin = d.dot(d) - x(c.tol) * x(c.tol);
        check.same(
            i,
            &format!("{tag} point_on_polygon"),
            out[7][1] == 1.0,
            on,
            margin.ambiguous(),
        );
        check.same(
            i,
            &format!("{tag} model point_on_polygon"),
            margin.v <= 0.0,
            on,
            margin.ambiguous(),
        );
        regimes.add(if on { "on" } else { "off" });
    }) else {
        return;
    };
    r.at_least("exactly touching an edge", 10);
    r.at_least("touching region 0", 50);
    r.at_least("touching region 1", 30);
    r.at_least("touching region 2", 30);
    r.at_least("on", 50);
    r.at_least("off", 50);
}
