//! Kernel-level twin tests: each WGSL function of `contact_law.wgsl`,
//! `integrator.wgsl` and `sphere_contact.wgsl` against its Rust twin
//! (`dem_core::physics::contact_law`, `dem_core::physics::integrator`, `dem_core::physics::geometry`)
//! run in `f32` on the same `f32` inputs.
//!
//! All cases run once, in three kernels (force law, integrator, sphere
//! contacts), each compiled once on its own thread (lavapipe can take
//! seconds to compile a pipeline); each test then checks its own category
//! of cases.
//!
//! # Tolerances
//!
//! Both sides evaluate the same formulas in f32 but need not round alike: a
//! GPU may contract `a * b + c` into one fused multiply-add, sum a dot
//! product in another order, and Vulkan only requires division to 2.5 ulp
//! and `sqrt` as `1 / inversesqrt` (2 ulp + 2.5 ulp); nalgebra writes a few
//! formulas differently (a quaternion from a scaled axis goes through `exp`).
//! So no test demands bit equality. Instead each compared number carries an
//! error bound B computed alongside it (the type [`E`], Wilkinson's running
//! error analysis): the exact value of the formula in f64 on the f32 inputs,
//! and a first-order bound of how far one f32 evaluation can be from it,
//! operation by operation, with
//!
//! - `+`, `-`: u (|a| + |b|), u = `f32::EPSILON / 2` (the sum of the
//!   magnitudes rather than of the result, so that any summation order and
//!   any FMA contraction is covered: a fused `a b + c` rounds once, within
//!   the bound of the separate `*` and `+`);
//! - `*`: u |a b| plus the propagated input errors;
//! - none for `+`, `-`, `*` of exact values whose exact result is an f32
//!   (these are correctly rounded in Vulkan): exact cancellations and the
//!   exactly representable edge and touching cases stay exact;
//! - `/`: 5 u (2.5 ulp), `sqrt`: 10 u (4.5 ulp, rounded up), `sin`/`cos`:
//!   TRIG_ABS absolute (see below);
//! - input errors propagate to first order (plus the second-order term of a
//!   product, and exactly for a division and a square root).
//!
//! A twin passes when |WGSL - Rust| <= TWIN_K B with TWIN_K = 4: each side is
//! within B of the exact value (2 B between them), and a factor 2 for the
//! places where the two sides' sequences of operations differ and B, which
//! follows the WGSL sequence, bounds the Rust one only to within a factor
//! (nalgebra's rotation and normalisation formulas). The bound scales with the
//! largest terms of each formula, so the tolerance is the textbook
//! `k eps |largest term|` with k counted from the operations, and it grows
//! where the problem is ill-conditioned (a direction from a tiny vector, the
//! difference of two nearby positions, a square root near zero). The bound
//! is also checked against the Rust side alone (|Rust - exact| <= 2 B), so a
//! bound that does not hold, or a model that computes another formula, fails
//! the test rather than loosening it. Where a branch is decided within the
//! rounding (a contact at exactly touching distance, a point on a polygon's
//! edge line), the bound takes in the other branch's value when the function
//! is continuous there; the one discontinuous branch (Cundall-Strack's switch
//! from sticking to sliding) is counted and skipped instead, and bounded in
//! number.
//!
//! `sin`/`cos`: Vulkan allows an absolute error of 2^-11 on [-pi, pi], which
//! would make any test of a rotation empty (and any simulation wrong); the
//! tests allow TRIG_ABS = 2^-21 per call, what hardware `sin` units deliver
//! (CUDA documents 2^-21.41 on [-pi, pi] for its `__sinf`). That is far more
//! than f32 rounding of a small angle: a GPU whose driver maps WGSL's `sin`
//! to such a unit turns a body by up to about 1e-6 rad more or less than
//! the CPU each step, whatever the spin. It also limits what the rotation
//! tests can see: an error of 1e-4 in drift's turn angle fails (1e-5
//! passes); in free_rotation's five turns, 1e-3 fails (1e-4 passes).
//!
//! Where a direction comes from a vector within rounding of zero (the
//! tangential velocity of a purely normal approach, the rolling rate of a
//! spin about the normal), the direction is noise on both sides; the bound
//! of such a component is capped by the magnitude it multiplies ([`along`]).
//! Every test also asserts that its cases met the regimes it is about
//! (sticking and sliding, each bound of the rolling and twisting torques,
//! face, edge and vertex regions, exact touching), so a generator change
//! cannot quietly empty a test.
//!
//! The summary each test prints (`--nocapture`) gives the worst
//! |WGSL - Rust| / B, the count of bit-equal numbers, the cases whose bound
//! is infinite (ill-conditioned beyond first order: not compared; none at
//! present), and the tolerance as `k eps |F|` (|F| the largest terms). On
//! lavapipe (llvmpipe, LLVM 15): sphere_sphere, sphere_plane,
//! closest_point_on_polygon, sphere_polygon and half_kick bit-equal in every
//! number; the force law 92-95 % of numbers, drift 87 %, half_kick_spin 73 %,
//! free_rotation 71 % (multiply-adds contracted or evaluated in another
//! order, and llvmpipe's own `sin`/`cos`); the worst difference 1.9 B, one
//! ulp of a final rounding (B is then half an ulp).
//! The tolerances come to k <= 40 for the force law's forces and torques
//! (262 for a Cundall-Strack spring turned back into the tangent plane from
//! nearly along the normal), k <= 20 for the kicks, and k ~ 200 (drift) to
//! 1000 (free_rotation) where TRIG_ABS dominates.
//!
//! # Not twinned, or twinned on purpose differently
//!
//! - `relative_spin`, `rolling_torque`, `patch_torque` are private in Rust:
//!   compared through `contact_force`'s torques (on a wall, torque_on_b is
//!   exactly minus the rolling and patch torques); `relative_spin`'s WGSL
//!   output against the Rust body of the function, copied into the test.
//! - `effective_mass`: the WGSL one has no wall form (forces.wgsl passes the
//!   particle's mass for a wall); compared on pairs.
//! - common.wgsl's quaternion helpers are exercised through the integrator,
//!   not on their own.
//! - nalgebra's `from_scaled_axis` returns the identity for |w dt| <= 2 eps
//!   (f32: 2.4e-7 rad), where the WGSL drift still turns: the f32 Rust
//!   integrator drops such turns, the shader keeps them. The bound is
//!   widened by the turn in that range ("tiny turn" cases); harmless for the
//!   CPU backend (f64, cutoff 4e-16 rad).
//! - Cundall-Strack's switch from sticking to sliding is discontinuous (the
//!   damping term drops): a case decided by rounding there compares the
//!   spring only (1 case of 210 at present, at most 2 allowed).
//! - The de-duplication of a sphere's contacts with two mesh triangles
//!   (dem-cpu walls.rs `keep_distinct`) is written inline in forces.wgsl, not
//!   in sphere_contact.wgsl; not tested here.

use dem_core::physics::contact_law::{
    self as cl, Body, ContactGeometry, ContactLaw, TangentialLaw,
};
use dem_core::physics::geometry::{self, polygon_normal, Region, WallElement};
use dem_core::physics::integrator;
use dem_core::rng::SplitMix64;
use dem_gpu::device::{compose, Gpu};
use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use std::ops::{Add, Mul, Neg, Sub};
use std::sync::OnceLock;

/// The WGSL sources under test and the test kernel, joined in order: the
/// one place that lists them.
fn source() -> String {
    compose(&[
        include_str!("../src/shaders/common.wgsl"),
        include_str!("../src/shaders/contact_law.wgsl"),
        include_str!("../src/shaders/sphere_contact.wgsl"),
        include_str!("../src/shaders/integrator.wgsl"),
        KERNEL,
    ])
}

/// Slots (vec4) per case in and out of each kernel.
const LAW_IN: usize = 12;
const LAW_OUT: usize = 7;
const INT_IN: usize = 8;
const INT_OUT: usize = 7;
const SPH_IN: usize = 6;
const SPH_OUT: usize = 8;

/// The test kernels: one case per invocation, its inputs `inp[i * IN ..]`,
/// its results `outp[i * OUT ..]` (the layouts are the `*_IN`, `*_OUT`
/// constants and the `gpu_*` functions below).
const KERNEL: &str = r#"
const LAW_IN: u32 = 12u;
const LAW_OUT: u32 = 7u;
const INT_IN: u32 = 8u;
const INT_OUT: u32 = 7u;
const SPH_IN: u32 = 6u;
const SPH_OUT: u32 = 8u;

@group(0) @binding(0) var<storage, read> inp: array<vec4<f32>>;
@group(0) @binding(1) var<storage, read_write> outp: array<vec4<f32>>;
@group(0) @binding(2) var<storage, read> walls: array<vec4<f32>>;

fn case_index(gid: vec3<u32>, nwg: vec3<u32>) -> u32 {
    return gid.x + gid.y * nwg.x * 64u;
}

// (pos, mass), (vel, inertia), (omega, -).
fn body_at(k: u32) -> Body {
    return Body(inp[k].xyz, inp[k].w, inp[k + 1u].xyz, inp[k + 1u].w, inp[k + 2u].xyz);
}

@compute @workgroup_size(64)
fn law(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = case_index(gid, nwg);
    if (i >= arrayLength(&inp) / LAW_IN) {
        return;
    }
    let k = i * LAW_IN;
    let geo = ContactGeometry(inp[k].xyz, inp[k].w, inp[k + 1u].xyz, inp[k + 1u].w, true);
    let a = body_at(k + 2u);
    let b = body_at(k + 5u);
    let wall = inp[k + 4u].w != 0.0;
    let m_eff = inp[k + 7u].w;
    let c = inp[k + 8u];
    let d = inp[k + 9u];
    let law = ContactLaw(c.x, c.y, c.z, c.w, u32(d.x), d.y, d.z, d.w, inp[k + 10u].x, inp[k + 10u].y);
    let f = contact_force(geo, a, b, wall, m_eff, law, inp[k + 11u].xyz);
    let o = i * LAW_OUT;
    outp[o] = vec4<f32>(f.force_on_a, f.normal_force);
    outp[o + 1u] = vec4<f32>(f.torque_on_a, 0.0);
    outp[o + 2u] = vec4<f32>(f.torque_on_b, 0.0);
    outp[o + 3u] = vec4<f32>(f.spring, 0.0);
    outp[o + 4u] = vec4<f32>(velocity_at(a, geo.point), effective_mass(a.mass, b.mass));
    outp[o + 5u] = relative_spin(a, b, wall);
    outp[o + 6u] = vec4<f32>(velocity_at(b, geo.point), 0.0);
}

// (pos, inv_mass), (vel, inv_inertia), (omega, half_dt), orient,
// (force, dt), torque, principal inverse moments, principal moments.
@compute @workgroup_size(64)
fn integrate(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = case_index(gid, nwg);
    if (i >= arrayLength(&inp) / INT_IN) {
        return;
    }
    let k = i * INT_IN;
    let m = Motion(inp[k].xyz, inp[k + 1u].xyz, inp[k + 2u].xyz, inp[k + 3u]);
    let half_dt = inp[k + 2u].w;
    let dt = inp[k + 4u].w;
    let hk = half_kick(m, inp[k + 4u].xyz, inp[k + 5u].xyz, inp[k].w, inp[k + 1u].w, half_dt);
    let dr = drift(m, dt);
    let spin = half_kick_spin(m.omega, inp[k + 5u].xyz, m.orient, inp[k + 6u].xyz, half_dt);
    let fr = free_rotation(m, inp[k + 7u].xyz, dt);
    let o = i * INT_OUT;
    outp[o] = vec4<f32>(hk.vel, 0.0);
    outp[o + 1u] = vec4<f32>(hk.omega, 0.0);
    outp[o + 2u] = vec4<f32>(dr.pos, 0.0);
    outp[o + 3u] = dr.orient;
    outp[o + 4u] = vec4<f32>(spin, 0.0);
    outp[o + 5u] = fr.orient;
    outp[o + 6u] = vec4<f32>(fr.omega, 0.0);
}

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
// The error model.

/// f32 unit roundoff.
const U: f64 = f32::EPSILON as f64 / 2.0;
/// Division: 2.5 ulp (Vulkan's requirement), in units of u.
const DIV_U: f64 = 5.0;
/// Square root: `1 / inversesqrt` under Vulkan, 2 + 2.5 ulp, rounded up.
const SQRT_U: f64 = 10.0;
/// Absolute error allowed to one `sin` or `cos` (module doc).
const TRIG_ABS: f64 = 4.76837158203125e-7; // 2^-21
/// The smallest normal f32: a GPU may flush subnormal results to zero, an
/// absolute error of up to this much (added to every inexact operation).
const TINY: f64 = f32::MIN_POSITIVE as f64;
/// |WGSL - Rust| <= TWIN_K B (module doc).
const TWIN_K: f64 = 4.0;
/// |Rust - exact| <= SELF_K B: the bound holds for the Rust side alone.
const SELF_K: f64 = 2.0;

/// A value (exact, in f64, of the formula on the f32 inputs), a bound of
/// the error of one f32 evaluation of it, and the size of its largest terms
/// (the sum of the magnitudes of what was added, multiplied, ...: the |F|
/// of `k eps |F|`, so that e / (eps m) is the k the bound amounts to; only
/// reported).
#[derive(Clone, Copy, Debug)]
struct E {
    v: f64,
    e: f64,
    m: f64,
}

/// An f32 input: exact.
fn x(v: f32) -> E {
    E {
        v: v as f64,
        e: 0.0,
        m: v.abs() as f64,
    }
}

/// Whether an f32 `+`, `-` or `*` of the exact f32 values `a` and `b` is
/// exact: its exact result `v` (exact in f64 too: 24-bit significands) is an
/// f32. Vulkan rounds these operations correctly, so the f32 result is then
/// `v`, fused or not (a fused a b + c whose product and sum are both exact
/// is exact).
fn exact(a: E, b: E, v: f64) -> bool {
    a.e == 0.0 && b.e == 0.0 && (v as f32) as f64 == v && (v == 0.0 || v.abs() >= TINY)
}

impl Add for E {
    type Output = E;
    fn add(self, b: E) -> E {
        let v = self.v + b.v;
        E {
            v,
            e: if exact(self, b, v) {
                0.0
            } else {
                self.e + b.e + U * (self.v.abs() + b.v.abs()) + TINY
            },
            m: self.m + b.m,
        }
    }
}

impl Sub for E {
    type Output = E;
    fn sub(self, b: E) -> E {
        self + (-b)
    }
}

impl Neg for E {
    type Output = E;
    fn neg(self) -> E {
        E { v: -self.v, ..self }
    }
}

impl Mul for E {
    type Output = E;
    fn mul(self, b: E) -> E {
        let v = self.v * b.v;
        E {
            v,
            e: if exact(self, b, v) {
                0.0
            } else {
                self.v.abs() * b.e + b.v.abs() * self.e + self.e * b.e + U * v.abs() + TINY
            },
            m: self.m * b.m,
        }
    }
}

impl E {
    fn div(self, b: E) -> E {
        let v = self.v / b.v;
        let e = if b.e >= b.v.abs() {
            f64::INFINITY
        } else {
            (self.e + v.abs() * b.e) / (b.v.abs() - b.e) + DIV_U * U * v.abs()
        };
        E {
            v,
            e,
            m: self.m / b.v.abs(),
        }
    }
    fn sqrt(self) -> E {
        let v = self.v.max(0.0).sqrt();
        let e =
            (self.v + self.e).max(0.0).sqrt() - (self.v - self.e).max(0.0).sqrt() + SQRT_U * U * v;
        E {
            v,
            e,
            m: self.m.sqrt(),
        }
    }
    fn abs(self) -> E {
        E {
            v: self.v.abs(),
            ..self
        }
    }
    fn sin(self) -> E {
        E {
            v: self.v.sin(),
            e: self.e + TRIG_ABS,
            m: self.m.min(1.0),
        }
    }
    fn cos(self) -> E {
        E {
            v: self.v.cos(),
            e: self.e + TRIG_ABS,
            m: 1.0,
        }
    }
    /// min: |min(a', b') - min(a, b)| <= max(|a' - a|, |b' - b|).
    fn min(self, b: E) -> E {
        let v = self.v.min(b.v);
        let e = if (self.v - b.v).abs() > self.e + b.e {
            if self.v < b.v {
                self.e
            } else {
                b.e
            }
        } else {
            self.e.max(b.e)
        };
        E {
            v,
            e,
            m: self.m.max(b.m),
        }
    }
    /// Whether the sign of the f32 value may differ from the exact one's
    /// (an exact zero is a zero on both sides).
    fn ambiguous(self) -> bool {
        self.e > 0.0 && self.v.abs() <= self.e
    }
    /// The bound widened by `d` (another branch's distance).
    fn widen(self, d: f64) -> E {
        E {
            e: self.e + d,
            ..self
        }
    }
}

/// A vector of [`E`].
#[derive(Clone, Copy, Debug)]
struct V([E; 3]);

fn xv(v: &Vector3<f32>) -> V {
    V([x(v.x), x(v.y), x(v.z)])
}

impl V {
    fn zero() -> V {
        V([x(0.0); 3])
    }
    fn map(self, f: impl Fn(E) -> E) -> V {
        V(self.0.map(f))
    }
    fn zip(self, b: V, f: impl Fn(E, E) -> E) -> V {
        V([
            f(self.0[0], b.0[0]),
            f(self.0[1], b.0[1]),
            f(self.0[2], b.0[2]),
        ])
    }
    fn add(self, b: V) -> V {
        self.zip(b, |p, q| p + q)
    }
    fn sub(self, b: V) -> V {
        self.zip(b, |p, q| p - q)
    }
    fn scale(self, s: E) -> V {
        self.map(|p| p * s)
    }
    fn mul(self, b: V) -> V {
        self.zip(b, |p, q| p * q)
    }
    fn div(self, b: V) -> V {
        self.zip(b, |p, q| p.div(q))
    }
    fn neg(self) -> V {
        self.map(|p| -p)
    }
    fn dot(self, b: V) -> E {
        self.0[0] * b.0[0] + self.0[1] * b.0[1] + self.0[2] * b.0[2]
    }
    fn cross(self, b: V) -> V {
        let (a, b) = (self.0, b.0);
        V([
            a[1] * b[2] - a[2] * b[1],
            a[2] * b[0] - a[0] * b[2],
            a[0] * b[1] - a[1] * b[0],
        ])
    }
    fn length(self) -> E {
        self.dot(self).sqrt()
    }
    fn widen(self, d: f64) -> V {
        self.map(|p| p.widen(d))
    }
    fn value(self) -> Vector3<f64> {
        Vector3::new(self.0[0].v, self.0[1].v, self.0[2].v)
    }
    /// Component-wise: each bound the larger of the two.
    fn max_bound(self, b: V) -> V {
        self.zip(b, |p, q| E {
            v: p.v,
            e: p.e.max(q.e),
            m: p.m.max(q.m),
        })
    }
}

/// `dir * (mag / len)` where `len` = |dir| (a vector of length `mag`
/// along `dir`): when `dir` is within rounding of zero its direction is
/// noise, but each component is at most mag on either side, which bounds
/// the difference whatever the first-order bound says.
fn along(dir: V, len: E, mag: E) -> V {
    let r = dir.scale(mag.div(len));
    let cap = mag.v.abs() + mag.e;
    r.map(|c| {
        if c.v.is_finite() && c.e.is_finite() {
            E {
                e: c.e.min(cap),
                ..c
            }
        } else {
            // |dir| is zero or within rounding of it.
            E {
                v: if c.v.is_finite() { c.v } else { 0.0 },
                e: cap,
                m: mag.m,
            }
        }
    })
}

/// A quaternion (x, y, z, w) of [`E`], WGSL's order.
#[derive(Clone, Copy, Debug)]
struct Q {
    v: V,
    w: E,
}

fn xq(q: &[f32; 4]) -> Q {
    Q {
        v: V([x(q[0]), x(q[1]), x(q[2])]),
        w: x(q[3]),
    }
}

/// common.wgsl's quat_rotate: v + w t + q x t, t = 2 q x v.
fn rotate(q: Q, v: V) -> V {
    let t = q.v.cross(v).scale(x(2.0));
    v.add(t.scale(q.w)).add(q.v.cross(t))
}

fn rotate_inv(q: Q, v: V) -> V {
    rotate(
        Q {
            v: q.v.neg(),
            w: q.w,
        },
        v,
    )
}

fn quat_mul(a: Q, b: Q) -> Q {
    Q {
        v: b.v.scale(a.w).add(a.v.scale(b.w)).add(a.v.cross(b.v)),
        w: a.w * b.w - a.v.dot(b.v),
    }
}

fn normalize(q: Q) -> Q {
    let n = (q.v.dot(q.v) + q.w * q.w).sqrt();
    Q {
        v: q.v.map(|p| p.div(n)),
        w: q.w.div(n),
    }
}

// ---------------------------------------------------------------------------
// Comparing.

/// The agreement of one test's numbers.
#[derive(Default)]
struct Check {
    name: &'static str,
    values: usize,
    bit_equal: usize,
    unbounded: usize,
    /// Worst |WGSL - Rust| / B, and |Rust - exact| / B.
    worst_twin: f64,
    worst_self: f64,
    /// Worst |WGSL - Rust| / (eps |F|), |F| the size of the largest terms.
    worst_rel: f64,
    /// Where the worst |WGSL - Rust| / B was met.
    worst_at: String,
    /// Where the worst |WGSL - Rust| / (eps |F|) was met.
    worst_rel_at: String,
    /// The tolerances TWIN_K B in units of eps |F| (for the report).
    tol_k: Vec<f64>,
    failures: Vec<String>,
}

impl Check {
    fn new(name: &'static str) -> Check {
        Check {
            name,
            ..Default::default()
        }
    }

    fn num(&mut self, case: usize, what: &str, gpu: f32, rust: f32, m: E) {
        self.num_of(case, what, gpu, rust, m, m.m);
    }

    /// `scale`: the size of the largest terms of the number or of the
    /// vector it is a component of (the |F| of `k eps |F|`).
    fn num_of(&mut self, case: usize, what: &str, gpu: f32, rust: f32, m: E, scale: f64) {
        self.values += 1;
        if gpu.to_bits() == rust.to_bits() {
            self.bit_equal += 1;
        }
        let d = (gpu as f64 - rust as f64).abs();
        if !m.e.is_finite() {
            self.unbounded += 1;
            if !gpu.is_finite() || !rust.is_finite() {
                self.failures.push(format!(
                    "{} case {case}: {what}: WGSL {gpu:e}, Rust {rust:e}",
                    self.name
                ));
            }
            return;
        }
        let self_d = (rust as f64 - m.v).abs();
        // (A NaN on either side fails too.)
        if d.is_nan() || d > TWIN_K * m.e {
            self.failures.push(format!(
                "{} case {case}: {what}: WGSL {gpu:e} vs Rust {rust:e}: |diff| {d:e} > {TWIN_K} B = {:e} (exact {:e})",
                self.name,
                TWIN_K * m.e,
                m.v
            ));
        }
        if self_d.is_nan() || self_d > SELF_K * m.e {
            self.failures.push(format!(
                "{} case {case}: {what}: the error model fails: Rust {rust:e}, exact {:e}, bound {:e}",
                self.name, m.v, m.e
            ));
        }
        if m.e > 0.0 {
            if d / m.e > self.worst_twin {
                self.worst_at = format!(
                    "case {case} {what}: WGSL {gpu:e}, Rust {rust:e}, B {:e}",
                    m.e
                );
            }
            self.worst_twin = self.worst_twin.max(d / m.e);
            self.worst_self = self.worst_self.max(self_d / m.e);
        }
        if scale > 0.0 && scale.is_finite() {
            let rel = d / (f32::EPSILON as f64 * scale);
            if rel > self.worst_rel {
                self.worst_rel_at =
                    format!("case {case} {what}: WGSL {gpu:e}, Rust {rust:e}, |F| {scale:e}");
            }
            self.worst_rel = self.worst_rel.max(rel);
            self.tol_k
                .push(TWIN_K * m.e / (f32::EPSILON as f64 * scale));
        }
    }

    fn vec(&mut self, case: usize, what: &str, gpu: &[f32], rust: &Vector3<f32>, m: V) {
        let scale = m.0.iter().map(|c| c.m).fold(0.0, f64::max);
        for k in 0..3 {
            self.num_of(
                case,
                &format!("{what}[{k}]"),
                gpu[k],
                rust[k],
                m.0[k],
                scale,
            );
        }
    }

    fn quat(&mut self, case: usize, what: &str, gpu: &[f32; 4], rust: &UnitQuaternion<f32>, m: Q) {
        let r = [rust.i, rust.j, rust.k, rust.w];
        let mm = [m.v.0[0], m.v.0[1], m.v.0[2], m.w];
        let scale = mm.iter().map(|c| c.m).fold(0.0, f64::max);
        for k in 0..4 {
            self.num_of(case, &format!("{what}[{k}]"), gpu[k], r[k], mm[k], scale);
        }
    }

    /// A discrete result (a flag, a region) that must agree unless
    /// `ambiguous`.
    fn same<T: PartialEq + std::fmt::Debug>(
        &mut self,
        case: usize,
        what: &str,
        gpu: T,
        rust: T,
        ambiguous: bool,
    ) {
        if gpu != rust && !ambiguous {
            self.failures.push(format!(
                "{} case {case}: {what}: WGSL {gpu:?} vs Rust {rust:?}",
                self.name
            ));
        }
    }

    fn finish(mut self) {
        self.tol_k.sort_by(f64::total_cmp);
        let pct = |p: f64| {
            self.tol_k
                .get(((self.tol_k.len() as f64 - 1.0) * p) as usize)
                .copied()
                .unwrap_or(0.0)
        };
        eprintln!(
            "{}: {} numbers, {} bit-equal, {} unbounded (not compared); worst |WGSL - Rust| = {:.3} B \
             ({}), |Rust - exact| = {:.3} B; worst |WGSL - Rust| = {:.1} eps |F| ({}); \
             tolerance {TWIN_K} B = k eps |F|, k: median {:.1}, 90 % {:.1}, max {:.1}",
            self.name,
            self.values,
            self.bit_equal,
            self.unbounded,
            self.worst_twin,
            self.worst_at,
            self.worst_self,
            self.worst_rel,
            self.worst_rel_at,
            pct(0.5),
            pct(0.9),
            pct(1.0),
        );
        assert!(self.values > 0, "{}: nothing compared", self.name);
        assert!(
            self.failures.is_empty(),
            "{}: {} disagreements:\n{}",
            self.name,
            self.failures.len(),
            self.failures[..self.failures.len().min(40)].join("\n")
        );
    }
}

fn p4(v: &Vector3<f32>, w: f32) -> [f32; 4] {
    [v.x, v.y, v.z, w]
}

fn f32v(v: &Vector3<f64>) -> Vector3<f32> {
    v.cast::<f32>()
}

fn unit32(rng: &mut SplitMix64) -> Vector3<f32> {
    f32v(&rng.unit_vector()).normalize()
}

fn log_uniform(rng: &mut SplitMix64, lo: f64, hi: f64) -> f64 {
    10f64.powf(rng.range(lo.log10(), hi.log10()))
}

fn quat32(q: &UnitQuaternion<f64>) -> [f32; 4] {
    let q = UnitQuaternion::new_normalize(Quaternion::new(
        q.w as f32, q.i as f32, q.j as f32, q.k as f32,
    ));
    [q.i, q.j, q.k, q.w]
}

/// The f32 quaternion as nalgebra's, unchanged (not renormalised).
fn na_quat(q: &[f32; 4]) -> UnitQuaternion<f32> {
    UnitQuaternion::new_unchecked(Quaternion::new(q[3], q[0], q[1], q[2]))
}

// ---------------------------------------------------------------------------
// The force law.

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum LawKind {
    StickSlip,
    CundallStrack,
    Rolling,
    Patch,
    /// Stick-slip with the clamped normal force (F_N >= 0).
    Clamped,
}

#[derive(Clone, Debug)]
struct LawCase {
    kind: LawKind,
    geo: ContactGeometry<f32>,
    a: Body<f32>,
    /// None: a wall.
    b: Option<Body<f32>>,
    m_eff: f32,
    law: ContactLaw<f32>,
    spring: Vector3<f32>,
    /// What the generator aimed at (for the coverage counts).
    regime: &'static str,
}

fn random_body(pos: Vector3<f32>, radius: f64) -> Body<f32> {
    let mass = 2500.0 * 4.0 / 3.0 * std::f64::consts::PI * radius.powi(3);
    Body {
        pos,
        vel: Vector3::zeros(),
        omega: Vector3::zeros(),
        mass: mass as f32,
        inertia: (0.4 * mass * radius * radius) as f32,
    }
}

/// Velocities and spins for a regime.
fn set_motion(
    rng: &mut SplitMix64,
    regime: &str,
    n: &Vector3<f32>,
    body: &mut Body<f32>,
    radius: f64,
) {
    match regime {
        "zero" => {}
        "normal" => {
            // Along the normal only, either way: parallel and anti-parallel.
            body.vel = n * (rng.range(-1.0, 1.0) as f32);
        }
        "spin about n" => {
            body.omega = n * (rng.range(-100.0, 100.0) as f32);
        }
        _ => {
            let speed = match regime {
                "slow" => log_uniform(rng, 1e-8, 1e-4),
                _ => log_uniform(rng, 1e-3, 3.0),
            };
            body.vel = f32v(&(rng.unit_vector() * speed));
            body.omega = f32v(&(rng.unit_vector() * (speed / radius) * rng.uniform()));
        }
    }
}

fn law_case(rng: &mut SplitMix64, kind: LawKind, i: usize) -> LawCase {
    let regimes = [
        "zero",
        "normal",
        "spin about n",
        "slow",
        "slow",
        "fast",
        "fast",
    ];
    let regime = regimes[i % regimes.len()];
    let wall = i % 2 == 1;
    // An axis-aligned normal now and then: spins about the axes have
    // exactly zero components about and across it.
    let n = if i.is_multiple_of(5) {
        Vector3::z()
    } else {
        unit32(rng)
    };
    let ra = log_uniform(rng, 1e-3, 1e-2);
    let rb = log_uniform(rng, 1e-3, 1e-2);
    let overlap = if i % 11 == 3 {
        0.0
    } else {
        ra * log_uniform(rng, 1e-6, 3e-2)
    };
    // Anywhere in a hopper-sized box, where the lever point - pos loses
    // digits to cancellation (|pos| / r up to 500), or within a few radii
    // of the origin, where it does not (so that the rolling lever's f32
    // rounding does not hide an error of 1e-4 in it).
    let reach = if i.is_multiple_of(2) { 0.5 } else { 3.0 * ra };
    let pa = f32v(&Vector3::new(
        rng.range(-reach, reach),
        rng.range(-reach, reach),
        rng.range(-reach, reach),
    ));
    let point = f32v(&(pa.cast::<f64>() - n.cast::<f64>() * (ra - 0.5 * overlap)));
    let mut a = random_body(pa, ra);
    set_motion(rng, regime, &n, &mut a, ra);
    let b = if wall {
        None
    } else {
        let pb = f32v(&(pa.cast::<f64>() - n.cast::<f64>() * (ra + rb - overlap)));
        let mut b = random_body(pb, rb);
        let other = if regime == "zero" {
            "zero"
        } else {
            regimes[(i / 7 + i) % regimes.len()]
        };
        set_motion(rng, other, &n, &mut b, rb);
        Some(b)
    };
    let m_eff = cl::effective_mass(a.mass, b.map(|b| b.mass));
    let kn = log_uniform(rng, 1e3, 1e6);
    let dt = log_uniform(rng, 1e-6, 1e-4);
    // Damping of a restitution of about 0.5 (of order sqrt(kn m)).
    let cn = 0.4 * (kn * m_eff as f64).sqrt();
    let friction = rng.range(0.1, 0.8);
    let tangential = if kind == LawKind::CundallStrack {
        TangentialLaw::CundallStrack {
            kt: (kn * rng.range(0.3, 1.0)) as f32,
            ct: (cn * rng.range(0.0, 1.0)) as f32,
        }
    } else {
        TangentialLaw::StickSlip
    };
    let rolling_friction = match kind {
        LawKind::Rolling => rng.range(0.01, 0.3),
        LawKind::Patch if i.is_multiple_of(3) => rng.range(0.01, 0.3),
        _ => 0.0,
    };
    let patch_area = if kind == LawKind::Patch {
        (ra * ra * log_uniform(rng, 1e-4, 1.0)) as f32
    } else {
        0.0
    };
    // A spring from the last step: in the tangent plane with a small tilt
    // out of it (the plane turns a little each step), short or long.
    let spring = if kind == LawKind::CundallStrack && !i.is_multiple_of(9) {
        let t = unit32(rng);
        let t = t - n * t.dot(&n);
        let tilt = if i.is_multiple_of(4) {
            0.0
        } else {
            log_uniform(rng, 1e-6, 1e-2) as f32
        };
        let len = ra * log_uniform(rng, 1e-7, 1e-1);
        f32v(&((t.normalize() + n * tilt).cast::<f64>() * len))
    } else {
        Vector3::zeros()
    };
    LawCase {
        kind,
        geo: ContactGeometry {
            normal: n,
            overlap: overlap as f32,
            point,
            patch_area,
        },
        a,
        b,
        m_eff,
        law: ContactLaw {
            kn: kn as f32,
            cn: cn as f32,
            friction: friction as f32,
            tangential,
            rolling_friction: rolling_friction as f32,
            normal_floor: if kind == LawKind::Clamped {
                0.0
            } else {
                f32::MIN
            },
            dt: dt as f32,
            inv_dt: (1.0 / dt) as f32,
        },
        spring,
        regime,
    }
}

fn law_cases() -> Vec<LawCase> {
    let mut rng = SplitMix64::new(0x6b65_726e_656c);
    let mut out = Vec::new();
    for kind in [
        LawKind::StickSlip,
        LawKind::CundallStrack,
        LawKind::Rolling,
        LawKind::Patch,
        LawKind::Clamped,
    ] {
        for i in 0..210 {
            out.push(law_case(&mut rng, kind, i));
        }
    }
    out
}

fn gpu_law(c: &LawCase) -> [[f32; 4]; LAW_IN] {
    let zero = Body {
        pos: Vector3::zeros(),
        vel: Vector3::zeros(),
        omega: Vector3::zeros(),
        mass: 0.0,
        inertia: 0.0,
    };
    let b = c.b.unwrap_or(zero);
    let (tangential, kt, ct) = match c.law.tangential {
        TangentialLaw::StickSlip => (0.0, 0.0, 0.0),
        TangentialLaw::CundallStrack { kt, ct } => (1.0, kt, ct),
    };
    let l = &c.law;
    [
        p4(&c.geo.normal, c.geo.overlap),
        p4(&c.geo.point, c.geo.patch_area),
        p4(&c.a.pos, c.a.mass),
        p4(&c.a.vel, c.a.inertia),
        p4(&c.a.omega, if c.b.is_none() { 1.0 } else { 0.0 }),
        p4(&b.pos, b.mass),
        p4(&b.vel, b.inertia),
        p4(&b.omega, c.m_eff),
        [l.kn, l.cn, l.friction, l.rolling_friction],
        [tangential, kt, ct, l.dt],
        [l.inv_dt, l.normal_floor, 0.0, 0.0],
        p4(&c.spring, 0.0),
    ]
}

/// The model of contact_law.wgsl's contact_force, operation by operation.
struct LawModel {
    v_a: V,
    force: V,
    normal_force: E,
    torque_a: V,
    torque_b: V,
    spring: V,
    /// Cundall-Strack's stick/slide switch decided within rounding.
    switch_tie: bool,
    /// Which bound of the tangential force, the rolling torque and the
    /// twisting torque applied (coverage).
    tangential_regime: &'static str,
    rolling_regime: &'static str,
    twist_regime: &'static str,
}

struct MBody {
    pos: V,
    vel: V,
    omega: V,
    inertia: E,
}

fn mbody(b: &Body<f32>) -> MBody {
    MBody {
        pos: xv(&b.pos),
        vel: xv(&b.vel),
        omega: xv(&b.omega),
        inertia: x(b.inertia),
    }
}

fn velocity_at(b: &MBody, point: V) -> V {
    b.vel.add(b.omega.cross(point.sub(b.pos)))
}

fn relative_spin(a: &MBody, b: Option<&MBody>) -> (V, E) {
    match b {
        None => (a.omega, a.inertia),
        Some(b) => (
            a.omega.sub(b.omega),
            (a.inertia * b.inertia).div(a.inertia + b.inertia),
        ),
    }
}

fn law_model(c: &LawCase) -> LawModel {
    let n = xv(&c.geo.normal);
    let point = xv(&c.geo.point);
    let overlap = x(c.geo.overlap);
    let a = mbody(&c.a);
    let b = c.b.as_ref().map(mbody);
    let l = &c.law;
    let (kn, cn, mu, inv_dt, dt) = (x(l.kn), x(l.cn), x(l.friction), x(l.inv_dt), x(l.dt));
    let m_eff = x(c.m_eff);
    let va = velocity_at(&a, point);
    let vb = b.as_ref().map_or(V::zero(), |b| velocity_at(b, point));
    let v_rel = va.sub(vb);
    let vn = v_rel.dot(n);
    let fn_raw = kn * overlap - cn * vn;
    // The floor: max(F, 0) = -min(-F, 0), within the bound of F (either side of a
    // tie is within it). The linear law's floor (f32::MIN) never applies.
    let fn_mag = if l.normal_floor > f32::MIN {
        -((-fn_raw).min(-x(l.normal_floor)))
    } else {
        fn_raw
    };
    let coulomb = mu * fn_mag.abs();
    let v_t = v_rel.sub(n.scale(vn));
    let mut spring = V::zero();
    let mut switch_tie = false;
    let regime;
    let f_t = match l.tangential {
        TangentialLaw::StickSlip => {
            let vt2 = v_t.dot(v_t);
            if vt2.v == 0.0 && vt2.e == 0.0 {
                regime = "zero";
                V::zero()
            } else {
                let tangential = |v: V| v.sub(n.scale(v.dot(n)));
                let vat = tangential(va);
                let mut cap2 = mu * mu * vt2;
                cap2 = cap2.min(vat.dot(vat));
                if b.is_some() {
                    let vbt = tangential(vb);
                    cap2 = cap2.min(vbt.dot(vbt));
                }
                let cap = cap2.sqrt();
                let vt = vt2.sqrt();
                let stop = cap * m_eff * inv_dt;
                let mag = coulomb.min(stop);
                regime = if (coulomb.v - stop.v).abs() <= coulomb.e + stop.e {
                    "tie"
                } else if coulomb.v < stop.v {
                    "sliding"
                } else {
                    "sticking"
                };
                along(v_t, vt, -mag)
            }
        }
        TangentialLaw::CundallStrack { kt, ct } => {
            let (kt, ct) = (x(kt), x(ct));
            let s = xv(&c.spring);
            let old_len = s.length();
            let mut xi = s.sub(n.scale(s.dot(n)));
            let in_plane = xi.length();
            if in_plane.v > 0.0 || in_plane.e > 0.0 {
                xi = xi.scale(old_len.div(in_plane));
            }
            xi = xi.add(v_t.scale(dt));
            let f_spring = xi.scale(-kt);
            let fs_mag = f_spring.length();
            let margin = fs_mag - coulomb;
            switch_tie = margin.ambiguous();
            if margin.v > 0.0 {
                regime = "sliding";
                let xi_slide = xi.scale(coulomb.div(fs_mag));
                // At a tie the other branch keeps xi as it is.
                spring = if switch_tie {
                    xi_slide
                        .max_bound(xi)
                        .widen((xi_slide.value() - xi.value()).norm())
                } else {
                    xi_slide
                };
                xi_slide.scale(-kt)
            } else {
                regime = "sticking";
                spring = xi;
                let f = f_spring.sub(v_t.scale(ct));
                let f_mag = f.length();
                let cut = f_mag - coulomb;
                if cut.v > 0.0 {
                    let capped = f.scale(coulomb.div(f_mag));
                    if cut.ambiguous() {
                        capped.max_bound(f).widen(cut.v.abs() + cut.e)
                    } else {
                        capped
                    }
                } else if cut.ambiguous() {
                    f.widen(cut.v.abs() + cut.e)
                } else {
                    f
                }
            }
        }
    };
    let force = n.scale(fn_mag).add(f_t);
    let mut torque_a = point.sub(a.pos).cross(force);
    let mut torque_b = match &b {
        Some(b) => point.sub(b.pos).cross(force.neg()),
        None => V::zero(),
    };
    let (w_rel, i_eff) = relative_spin(&a, b.as_ref());
    let mut rolling_regime = "none";
    let mut twist_regime = "none";
    if l.rolling_friction > 0.0 {
        let w_roll = w_rel.sub(n.scale(w_rel.dot(n)));
        let w_mag = w_roll.length();
        if w_mag.v != 0.0 || w_mag.e != 0.0 {
            let lever_a = point.sub(a.pos).length();
            let r_eff = match &b {
                Some(b) => {
                    let lever_b = point.sub(b.pos).length();
                    (lever_a * lever_b).div(lever_a + lever_b)
                }
                None => lever_a,
            };
            let resist = x(l.rolling_friction) * fn_mag.abs() * r_eff;
            let stop = i_eff * w_mag * inv_dt;
            rolling_regime = if resist.v < stop.v {
                "constant"
            } else {
                "stops the roll"
            };
            let mag = resist.min(stop);
            let m_roll = along(w_roll, w_mag, -mag);
            torque_a = torque_a.add(m_roll);
            torque_b = torque_b.sub(m_roll);
        }
    }
    if c.geo.patch_area > 0.0 {
        let area = x(c.geo.patch_area);
        let inv_pi = x(std::f32::consts::FRAC_1_PI);
        let w_n = w_rel.dot(n);
        let rocking = w_rel.sub(n.scale(w_n)).scale(-cn * area * inv_pi * x(0.25));
        let m_patch = if w_n.v == 0.0 && w_n.e == 0.0 {
            rocking
        } else {
            let lever = x((2.0f64 / 3.0) as f32) * (area * inv_pi).sqrt();
            let resist = mu * fn_mag.abs() * lever;
            let stop = i_eff * w_n.abs() * inv_dt;
            twist_regime = if resist.v < stop.v {
                "coulomb"
            } else {
                "stops the twist"
            };
            let mag = resist.min(stop);
            let sign = x(w_n.v.signum() as f32);
            let twist = n.scale(-mag * sign);
            // A spin about n within rounding of zero: either sign, or none.
            let twist = if w_n.ambiguous() {
                twist.widen(mag.v + mag.e)
            } else {
                twist
            };
            rocking.add(twist)
        };
        torque_a = torque_a.add(m_patch);
        torque_b = torque_b.sub(m_patch);
    }
    LawModel {
        v_a: va,
        force,
        normal_force: fn_mag,
        torque_a,
        torque_b,
        spring,
        switch_tie,
        tangential_regime: regime,
        rolling_regime,
        twist_regime,
    }
}

// ---------------------------------------------------------------------------
// The integrator.

#[derive(Clone, Debug)]
struct IntCase {
    pos: Vector3<f32>,
    vel: Vector3<f32>,
    omega: Vector3<f32>,
    orient: [f32; 4],
    force: Vector3<f32>,
    torque: Vector3<f32>,
    inv_mass: f32,
    inv_inertia: f32,
    inv_inertia3: Vector3<f32>,
    inertia3: Vector3<f32>,
    dt: f32,
    half_dt: f32,
    regime: &'static str,
}

fn int_cases() -> Vec<IntCase> {
    let mut rng = SplitMix64::new(0x696e_7465_6772);
    let mut out = Vec::new();
    let regimes = [
        "zero spin",
        "tiny turn",
        "slow",
        "fast",
        "fast",
        "about an axis",
    ];
    for i in 0..420 {
        let regime = regimes[i % regimes.len()];
        let r = log_uniform(&mut rng, 1e-3, 1e-2);
        let mass = 2500.0 * 4.0 / 3.0 * std::f64::consts::PI * r.powi(3);
        // Principal moments of an elongated body, 1 : a : b.
        let i0 = 0.4 * mass * r * r;
        let inertia3 = f32v(&Vector3::new(
            i0,
            i0 * rng.range(1.0, 3.0),
            i0 * rng.range(1.0, 5.0),
        ));
        let dt = log_uniform(&mut rng, 1e-6, 1e-4) as f32;
        let omega: Vector3<f32> = match regime {
            "zero spin" => Vector3::zeros(),
            // |w dt| below 2 eps: nalgebra's exp returns the identity.
            "tiny turn" => {
                f32v(&(rng.unit_vector() * (log_uniform(&mut rng, 1e-9, 3e-7) / dt as f64)))
            }
            "slow" => f32v(&(rng.unit_vector() * log_uniform(&mut rng, 1e-3, 1.0))),
            "about an axis" => {
                let mut w = Vector3::zeros();
                w[i % 3] = rng.range(-300.0, 300.0) as f32;
                w
            }
            _ => f32v(&(rng.unit_vector() * log_uniform(&mut rng, 1.0, 3e3))),
        };
        let orient = if i % 7 == 0 {
            [0.0, 0.0, 0.0, 1.0]
        } else {
            quat32(&rng.unit_quaternion())
        };
        let weight = mass * 9.81;
        let force = f32v(&(rng.unit_vector() * weight * log_uniform(&mut rng, 1e-2, 1e3)));
        let torque = f32v(&(rng.unit_vector() * weight * r * log_uniform(&mut rng, 1e-3, 1e2)));
        out.push(IntCase {
            pos: f32v(&Vector3::new(
                rng.range(-0.5, 0.5),
                rng.range(-0.5, 0.5),
                rng.range(-0.5, 0.5),
            )),
            vel: if regime == "zero spin" && i % 4 == 0 {
                Vector3::zeros()
            } else {
                f32v(&(rng.unit_vector() * log_uniform(&mut rng, 1e-4, 5.0)))
            },
            omega,
            orient,
            force,
            torque,
            inv_mass: (1.0 / mass) as f32,
            inv_inertia: (1.0 / i0) as f32,
            inv_inertia3: inertia3.map(|v| 1.0 / v),
            inertia3,
            dt,
            half_dt: 0.5 * dt,
            regime,
        });
    }
    out
}

fn gpu_int(c: &IntCase) -> [[f32; 4]; INT_IN] {
    [
        p4(&c.pos, c.inv_mass),
        p4(&c.vel, c.inv_inertia),
        p4(&c.omega, c.half_dt),
        c.orient,
        p4(&c.force, c.dt),
        p4(&c.torque, 0.0),
        p4(&c.inv_inertia3, 0.0),
        p4(&c.inertia3, 0.0),
    ]
}

/// integrator.wgsl's drift of the orientation (None: no turn).
fn drift_model(c: &IntCase) -> Option<Q> {
    if c.omega == Vector3::zeros() {
        return None;
    }
    let v = xv(&c.omega).scale(x(c.dt));
    let angle = v.length();
    let half = x(0.5) * angle;
    let mut turn = Q {
        v: v.scale(half.sin().div(angle)),
        w: half.cos(),
    };
    // nalgebra's exp returns the identity when |w dt / 2| <= eps (f32):
    // the Rust side then does not turn at all. Allow the turn's size (the
    // test covers the tolerance with 4 eps, above the f32 cutoff's own rounding).
    if angle.v <= 4.0 * f32::EPSILON as f64 {
        turn.v = turn.v.widen(angle.v / 2.0);
        turn.w = turn.w.widen(angle.v * angle.v / 8.0);
    }
    Some(normalize(quat_mul(turn, xq(&c.orient))))
}

/// integrator.wgsl's free_rotation: the orientation and the spin after it.
fn free_rotation_model(c: &IntCase) -> (Q, V) {
    let inertia = xv(&c.inertia3);
    let dt = x(c.dt);
    let half = dt * x(0.5);
    let mut l = rotate_inv(xq(&c.orient), xv(&c.omega)).mul(inertia);
    let mut q = xq(&c.orient);
    for (k, h) in [(2, half), (1, half), (0, dt), (1, half), (2, half)] {
        let angle = l.0[k].div(inertia.0[k]) * h;
        let half_angle = x(0.5) * angle;
        let mut axis = V::zero();
        axis.0[k] = half_angle.sin();
        let turn = Q {
            v: axis,
            w: half_angle.cos(),
        };
        q = quat_mul(q, turn);
        l = rotate_inv(turn, l);
    }
    let q = normalize(q);
    let omega = rotate(q, l.div(inertia));
    (q, omega)
}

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
// Running the kernels.

struct Run {
    law_cases: Vec<LawCase>,
    law: Vec<[f32; 4]>,
    int_cases: Vec<IntCase>,
    int: Vec<[f32; 4]>,
    sph_cases: Vec<SphCase>,
    sph: Vec<[f32; 4]>,
}

/// All cases on the device, once; `None` without one (the tests then skip).
fn run() -> Option<&'static Run> {
    static RUN: OnceLock<Option<Run>> = OnceLock::new();
    RUN.get_or_init(|| {
        let gpu = Gpu::for_tests()?;
        eprintln!("adapter: {}", gpu.describe());
        let started = std::time::Instant::now();
        let (law_cases, int_cases, sph_cases) = (law_cases(), int_cases(), sph_cases());
        let law_in: Vec<[f32; 4]> = law_cases.iter().flat_map(gpu_law).collect();
        let int_in: Vec<[f32; 4]> = int_cases.iter().flat_map(gpu_int).collect();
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
        let source = source();
        let buffers = |name: &str, input: &[[f32; 4]], slots_out: usize, cases: usize| {
            (
                gpu.storage(name, input),
                gpu.zeroed(name, (cases * slots_out * 16) as u64),
            )
        };
        let (law_buf, law_out) = buffers("law", &law_in, LAW_OUT, law_cases.len());
        let (int_buf, int_out) = buffers("integrate", &int_in, INT_OUT, int_cases.len());
        let (sph_buf, sph_out) = buffers("spheres", &sph_in, SPH_OUT, sph_cases.len());
        let walls_buf = gpu.storage("walls", &walls);
        // The kernels compile on threads of their own: lavapipe spends
        // seconds on each, on the calling thread.
        std::thread::scope(|scope| {
            for (entry, group, threads) in [
                ("law", vec![&law_buf, &law_out], law_cases.len()),
                ("integrate", vec![&int_buf, &int_out], int_cases.len()),
                (
                    "spheres",
                    vec![&sph_buf, &sph_out, &walls_buf],
                    sph_cases.len(),
                ),
            ] {
                let (gpu, source) = (&gpu, &source);
                scope.spawn(move || {
                    let t = std::time::Instant::now();
                    gpu.run_once(source, entry, &[&group], threads as u32);
                    eprintln!(
                        "{entry}: compiled and ran in {:.2} s",
                        t.elapsed().as_secs_f64()
                    );
                });
            }
        });
        let run = Run {
            law: gpu.read(&law_out, law_cases.len() * LAW_OUT),
            int: gpu.read(&int_out, int_cases.len() * INT_OUT),
            sph: gpu.read(&sph_out, sph_cases.len() * SPH_OUT),
            law_cases,
            int_cases,
            sph_cases,
        };
        eprintln!(
            "{} law, {} integrator, {} sphere cases on the device in {:.2} s",
            run.law_cases.len(),
            run.int_cases.len(),
            run.sph_cases.len(),
            started.elapsed().as_secs_f64()
        );
        Some(run)
    })
    .as_ref()
}

/// Counts of the regimes the cases met, for the coverage assertions.
#[derive(Default, Debug)]
struct Regimes(std::collections::BTreeMap<String, usize>);

impl Regimes {
    fn add(&mut self, what: &str) {
        *self.0.entry(what.to_string()).or_default() += 1;
    }
    fn at_least(&self, what: &str, n: usize) {
        let got = self.0.get(what).copied().unwrap_or(0);
        assert!(
            got >= n,
            "only {got} cases of {what:?} (want {n}): {:?}",
            self.0
        );
    }
}

// ---------------------------------------------------------------------------
// The force law's tests.

/// Compares every output of contact_force (and velocity_at, effective_mass,
/// relative_spin) on the cases of `kind`.
fn check_law(kind: LawKind, name: &'static str) -> Option<Regimes> {
    let run = run()?;
    let mut check = Check::new(name);
    let mut regimes = Regimes::default();
    for (i, c) in run.law_cases.iter().enumerate() {
        if c.kind != kind {
            continue;
        }
        let out = &run.law[i * LAW_OUT..(i + 1) * LAW_OUT];
        let m = law_model(c);
        let mut spring = c.spring;
        let f = cl::contact_force(
            &c.geo,
            &c.a,
            c.b.as_ref(),
            c.m_eff,
            &c.law,
            Some(&mut spring),
        );
        regimes.add(if c.b.is_some() { "pair" } else { "wall" });
        regimes.add(c.regime);
        regimes.add(&format!("tangential {}", m.tangential_regime));
        regimes.add(&format!("rolling {}", m.rolling_regime));
        regimes.add(&format!("twist {}", m.twist_regime));
        if m.normal_force.v < 0.0 {
            // Separating faster than the spring pushes: the dashpot pulls.
            regimes.add("pulling");
        }
        if c.law.normal_floor == 0.0 && m.normal_force.v == 0.0 && c.geo.overlap > 0.0 {
            // The clamped law held the force at zero.
            regimes.add("clamped");
        }
        let tag = format!(
            "{i} ({} {}, {})",
            c.regime,
            if c.b.is_some() { "pair" } else { "wall" },
            m.tangential_regime
        );
        check.vec(
            i,
            &format!("{tag} velocity_at(a)"),
            &out[4],
            &c.a.velocity_at(&c.geo.point),
            m.v_a,
        );
        check.num(
            i,
            &format!("{tag} normal_force"),
            out[0][3],
            f.normal_force,
            m.normal_force,
        );
        let expected_spring = match c.law.tangential {
            TangentialLaw::CundallStrack { .. } => spring,
            TangentialLaw::StickSlip => Vector3::zeros(),
        };
        check.vec(
            i,
            &format!("{tag} spring"),
            &out[3],
            &expected_spring,
            m.spring,
        );
        if m.switch_tie {
            // The stick/slide switch decided by rounding: the force jumps by
            // the damping term there (see check_law's callers).
            regimes.add("switch tie");
        } else {
            check.vec(
                i,
                &format!("{tag} force_on_a"),
                &out[0],
                &f.force_on_a,
                m.force,
            );
            check.vec(
                i,
                &format!("{tag} torque_on_a"),
                &out[1],
                &f.torque_on_a,
                m.torque_a,
            );
            check.vec(
                i,
                &format!("{tag} torque_on_b"),
                &out[2],
                &f.torque_on_b,
                m.torque_b,
            );
        }
        if let Some(b) = &c.b {
            let (ma, mb) = (x(c.a.mass), x(b.mass));
            check.num(
                i,
                &format!("{tag} effective_mass"),
                out[4][3],
                cl::effective_mass(c.a.mass, Some(b.mass)),
                (ma * mb).div(ma + mb),
            );
            let mb_ = mbody(b);
            check.vec(
                i,
                &format!("{tag} velocity_at(b)"),
                &out[6],
                &b.velocity_at(&c.geo.point),
                velocity_at(&mb_, xv(&c.geo.point)),
            );
        }
        // relative_spin is private in Rust (contact_law.rs): its body,
        // copied here, stands in for it.
        let (w, i_eff) = match &c.b {
            Some(b) => (
                c.a.omega - b.omega,
                c.a.inertia * b.inertia / (c.a.inertia + b.inertia),
            ),
            None => (c.a.omega, c.a.inertia),
        };
        let (mw, mi) = relative_spin(&mbody(&c.a), c.b.as_ref().map(mbody).as_ref());
        check.vec(i, &format!("{tag} relative_spin"), &out[5], &w, mw);
        check.num(
            i,
            &format!("{tag} relative_spin i_eff"),
            out[5][3],
            i_eff,
            mi,
        );
    }
    check.finish();
    eprintln!("{name}: {:?}", regimes.0);
    Some(regimes)
}

#[test]
fn stick_slip_force_agrees_with_the_rust_law() {
    // Normal spring-dashpot, the tangential force under the Coulomb cap or
    // the velocity cap (the force that stops the sliding in one step), on
    // walls and pairs; zero, normal-only (parallel and anti-parallel) and
    // spin-only motion.
    let Some(r) = check_law(LawKind::StickSlip, "stick-slip") else {
        return;
    };
    r.at_least("tangential sticking", 30);
    r.at_least("tangential sliding", 30);
    r.at_least("tangential zero", 10);
    r.at_least("normal", 20);
    r.at_least("pulling", 5);
    r.at_least("wall", 80);
    r.at_least("pair", 80);
}

#[test]
fn cundall_strack_spring_and_force_agree_with_the_rust_law() {
    // The spring turned into the tangent plane at its length, stretched by
    // v_t dt, cut back to the Coulomb limit when sliding, damped when
    // sticking; the spring after the step compared too.
    let Some(r) = check_law(LawKind::CundallStrack, "cundall-strack") else {
        return;
    };
    r.at_least("tangential sticking", 30);
    r.at_least("tangential sliding", 30);
    // The switch within rounding: a few ulps of a continuous variable.
    let ties = r.0.get("switch tie").copied().unwrap_or(0);
    assert!(ties <= 2, "{ties} stick/slide switches decided by rounding");
}

#[test]
fn rolling_resistance_agrees_with_the_rust_law() {
    // rolling_torque is private in Rust: compared through contact_force's
    // torques (on a wall torque_on_b is exactly minus the rolling torque).
    let Some(r) = check_law(LawKind::Rolling, "rolling") else {
        return;
    };
    r.at_least("rolling constant", 30);
    r.at_least("rolling stops the roll", 30);
    r.at_least("rolling none", 20);
}

#[test]
fn patch_torque_agrees_with_the_rust_law() {
    // patch_torque is private in Rust: compared through contact_force's
    // torques, with rolling resistance on in a third of the cases.
    let Some(r) = check_law(LawKind::Patch, "patch") else {
        return;
    };
    r.at_least("twist coulomb", 20);
    r.at_least("twist stops the twist", 20);
    r.at_least("twist none", 10);
}

#[test]
fn clamped_normal_force_agrees_with_the_rust_law() {
    // The stick-slip cases again with the normal force floored at zero: where
    // the linear dashpot would pull, the force (and so the Coulomb cap) is zero.
    let Some(r) = check_law(LawKind::Clamped, "clamped") else {
        return;
    };
    r.at_least("clamped", 5);
    r.at_least("tangential sliding", 30);
    assert!(
        !r.0.contains_key("pulling"),
        "a clamped normal force was negative"
    );
}

// ---------------------------------------------------------------------------
// The integrator's tests.

fn int_check(
    name: &'static str,
    f: impl Fn(&mut Check, usize, &IntCase, &[[f32; 4]]),
) -> Option<Regimes> {
    let run = run()?;
    let mut check = Check::new(name);
    let mut regimes = Regimes::default();
    for (i, c) in run.int_cases.iter().enumerate() {
        regimes.add(c.regime);
        f(&mut check, i, c, &run.int[i * INT_OUT..(i + 1) * INT_OUT]);
    }
    check.finish();
    Some(regimes)
}

#[test]
fn half_kick_agrees_with_the_rust_integrator() {
    int_check("half_kick", |check, i, c, out| {
        let (mut vel, mut omega) = (c.vel, c.omega);
        integrator::half_kick(
            &mut vel,
            &mut omega,
            &c.force,
            &c.torque,
            c.inv_mass,
            c.inv_inertia,
            c.half_dt,
        );
        let m_vel = xv(&c.vel).add(xv(&c.force).scale(x(c.inv_mass) * x(c.half_dt)));
        let m_omega = xv(&c.omega).add(xv(&c.torque).scale(x(c.inv_inertia) * x(c.half_dt)));
        let tag = format!("{i} ({})", c.regime);
        check.vec(i, &format!("{tag} vel"), &out[0], &vel, m_vel);
        check.vec(i, &format!("{tag} omega"), &out[1], &omega, m_omega);
    });
}

#[test]
fn drift_and_its_quaternion_update_agree_with_the_rust_integrator() {
    let Some(r) = int_check("drift", |check, i, c, out| {
        let mut pos = c.pos;
        let mut orient = na_quat(&c.orient);
        integrator::drift(&mut pos, &mut orient, &c.vel, &c.omega, c.dt, 1.0);
        let tag = format!("{i} ({})", c.regime);
        check.vec(
            i,
            &format!("{tag} pos"),
            &out[2],
            &pos,
            xv(&c.pos).add(xv(&c.vel).scale(x(c.dt))),
        );
        // No spin: the orientation is left exactly as it was (bound 0).
        let m = drift_model(c).unwrap_or(xq(&c.orient));
        check.quat(i, &format!("{tag} orient"), &out[3], &orient, m);
    }) else {
        return;
    };
    r.at_least("zero spin", 50);
    r.at_least("tiny turn", 50);
}

#[test]
fn half_kick_spin_agrees_with_the_rust_integrator() {
    int_check("half_kick_spin", |check, i, c, out| {
        let mut omega = c.omega;
        let orient = na_quat(&c.orient);
        integrator::half_kick_spin(&mut omega, &c.torque, &orient, &c.inv_inertia3, c.half_dt);
        let q = xq(&c.orient);
        let t_body = rotate_inv(q, xv(&c.torque));
        let m = xv(&c.omega).add(rotate(q, t_body.mul(xv(&c.inv_inertia3))).scale(x(c.half_dt)));
        check.vec(i, &format!("{i} ({}) omega", c.regime), &out[4], &omega, m);
    });
}

#[test]
fn free_rotation_no_squish_agrees_with_the_rust_integrator() {
    int_check("free_rotation", |check, i, c, out| {
        let mut omega = c.omega;
        let mut orient = na_quat(&c.orient);
        integrator::free_rotation(&mut orient, &mut omega, &c.inertia3, c.dt);
        let (mq, mw) = free_rotation_model(c);
        let tag = format!("{i} ({})", c.regime);
        check.quat(i, &format!("{tag} orient"), &out[5], &orient, mq);
        check.vec(i, &format!("{tag} omega"), &out[6], &omega, mw);
    });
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

// ---------------------------------------------------------------------------
// The integrators' kick lengths and a symplectic Euler run.

/// Per case in: (x, v, w, dt) of a 1-D oscillator; out: (x, v) after
/// `EULER_STEPS` symplectic Euler steps, and the kick lengths of both schemes.
const EULER_STEPS: usize = 200;
const EULER_KERNEL: &str = r#"
@group(0) @binding(0) var<storage, read> inp: array<vec4<f32>>;
@group(0) @binding(1) var<storage, read_write> outp: array<vec4<f32>>;

@compute @workgroup_size(64)
fn euler(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = gid.x;
    if (i >= arrayLength(&inp)) {
        return;
    }
    let c = inp[i];
    let dt = c.w;
    let kicks = kick_lengths(1u, dt);
    var m = Motion(vec3<f32>(c.x, 0.0, 0.0), vec3<f32>(c.y, 0.0, 0.0), vec3<f32>(0.0), vec4<f32>(0.0, 0.0, 0.0, 1.0));
    var force = -c.z * c.z * m.pos;
    for (var s = 0u; s < 200u; s++) {
        m = half_kick(m, force, vec3<f32>(0.0), 1.0, 1.0, kicks.x);
        m = drift(m, dt);
        force = -c.z * c.z * m.pos;
    }
    outp[2u * i] = vec4<f32>(m.pos.x, m.vel.x, kicks.x, kicks.y);
    let verlet = kick_lengths(0u, dt);
    outp[2u * i + 1u] = vec4<f32>(verlet, 0.0, 0.0);
}
"#;

#[test]
fn symplectic_euler_kicks_and_steps_like_its_rust_twin() {
    let Some(gpu) = Gpu::for_tests() else {
        return;
    };
    // w dt from 0.01 to 1.9 (inside the limit of 2), amplitudes 1e-3 to 1.
    let mut rng = SplitMix64::new(11);
    let mut u = |a: f64, b: f64| a + (b - a) * rng.uniform();
    let cases: Vec<[f32; 4]> = (0..64)
        .map(|k| {
            let w = 10.0f64.powf(u(-1.0, 3.0));
            let w_dt = 0.01 + 1.89 * k as f64 / 63.0;
            let x = 10.0f64.powf(u(-3.0, 0.0));
            let v = x * w * u(-1.0, 1.0);
            [x as f32, v as f32, w as f32, (w_dt / w) as f32]
        })
        .collect();
    let source = compose(&[
        include_str!("../src/shaders/common.wgsl"),
        include_str!("../src/shaders/integrator.wgsl"),
        EULER_KERNEL,
    ]);
    let (inp, out) = (
        gpu.storage("euler in", &cases),
        gpu.zeroed("euler out", (cases.len() * 2 * 16) as u64),
    );
    gpu.run_once(&source, "euler", &[&[&inp, &out]], cases.len() as u32);
    let got: Vec<[f32; 4]> = gpu.read(&out, cases.len() * 2);
    let scheme = integrator::Integrator::SymplecticEuler;
    let (before, after) = scheme.kick_fractions();
    let (vv_before, vv_after) = integrator::Integrator::VelocityVerlet.kick_fractions();
    for (k, c) in cases.iter().enumerate() {
        let (w, dt) = (c[2], c[3]);
        // The kick lengths: products of dt by 1, 0 or 1/2, exact in f32.
        assert_eq!(got[2 * k][2], (before as f32) * dt);
        assert_eq!(got[2 * k][3], (after as f32) * dt);
        assert_eq!(got[2 * k + 1][0], (vv_before as f32) * dt);
        assert_eq!(got[2 * k + 1][1], (vv_after as f32) * dt);
        // The same steps in Rust, f32.
        let (mut x, mut v) = (Vector3::new(c[0], 0.0, 0.0), Vector3::new(c[1], 0.0, 0.0));
        let (mut spin, mut q) = (Vector3::zeros(), UnitQuaternion::identity());
        let mut f = x * (-w * w);
        for _ in 0..EULER_STEPS {
            let z = Vector3::zeros();
            integrator::half_kick(&mut v, &mut spin, &f, &z, 1.0, 1.0, before as f32 * dt);
            integrator::drift(&mut x, &mut q, &v, &spin, dt, 1.0);
            f = x * (-w * w);
        }
        // Each step rounds x and v by a few ulp and a fused multiply-add may
        // round differently; the map is stable (|eigenvalues| = 1) so the
        // differences add up, at worst linearly: 200 steps x ~4 eps of the
        // amplitude (x0 / sqrt(1 - (w dt)^2 / 4), up to 3.2 x0 at w dt = 1.9).
        let amplitude = (c[0] as f64).hypot(c[1] as f64 / w as f64)
            / (1.0 - (w as f64 * dt as f64).powi(2) / 4.0).sqrt();
        let tol = EULER_STEPS as f64 * 4.0 * f32::EPSILON as f64 * amplitude;
        assert!(
            (got[2 * k][0] as f64 - x[0] as f64).abs() < tol,
            "case {k}: x {} vs {} (tol {tol:e})",
            got[2 * k][0],
            x[0]
        );
        assert!(
            (got[2 * k][1] as f64 - v[0] as f64).abs() < tol * w as f64 * 2.0,
            "case {k}: v {} vs {}",
            got[2 * k][1],
            v[0]
        );
    }
}
