//! What the kernel-level twin tests share (`contact_law.rs`,
//! `integrator.rs`, `sphere_contact.rs`, each the test of one WGSL file
//! against its Rust twin, run in `f32` on the same `f32` inputs): the WGSL
//! sources and the composition of a test kernel's module, the kernel
//! runner, the error model, the comparison of each number with its bound,
//! the random inputs and the coverage counts.
//!
//! Each of those files runs all its cases once, in one kernel compiled once
//! (lavapipe can take seconds to compile a pipeline); each of its tests then
//! checks its own category of cases.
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
//! present), and the tolerance as `k eps |F|` (|F| the largest terms); each
//! test file's doc gives what lavapipe (llvmpipe, LLVM 15) measured. Over
//! the three files the worst difference is 1.9 B, one ulp of a final
//! rounding (B is then half an ulp).

// Each test file uses a part of this module; the rest is dead code there.
#![allow(dead_code)]

use dem_core::rng::SplitMix64;
use dem_gpu::device::{compose, Gpu};
use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use std::ops::{Add, Mul, Neg, Sub};

// ---------------------------------------------------------------------------
// The WGSL under test, and the test kernels' modules.

/// common.wgsl: the contact geometry record, the polygon type and the
/// quaternion helpers every WGSL file under test uses.
pub const COMMON: &str = include_str!("../../src/shaders/common.wgsl");
/// The WGSL files under test, one per test file.
pub const CONTACT_LAW: &str = include_str!("../../src/shaders/contact_law.wgsl");
pub const INTEGRATOR: &str = include_str!("../../src/shaders/integrator.wgsl");
pub const SPHERE_CONTACT: &str = include_str!("../../src/shaders/sphere_contact.wgsl");

/// What every test kernel starts with: one case per invocation, its inputs
/// `inp[i * IN ..]`, its results `outp[i * OUT ..]` (the layouts are each
/// test file's `*_IN`, `*_OUT` constants and `gpu_*` functions), `i` the
/// case's index in a dispatch of up to two dimensions.
pub const KERNEL_HEADER: &str = r#"
@group(0) @binding(0) var<storage, read> inp: array<vec4<f32>>;
@group(0) @binding(1) var<storage, read_write> outp: array<vec4<f32>>;

fn case_index(gid: vec3<u32>, nwg: vec3<u32>) -> u32 {
    return gid.x + gid.y * nwg.x * 64u;
}
"#;

/// A test kernel's module: common.wgsl, the WGSL files under test
/// (`shaders`), [`KERNEL_HEADER`] and the `kernel`, joined in order.
pub fn source(shaders: &[&str], kernel: &str) -> String {
    let mut parts = vec![COMMON];
    parts.extend_from_slice(shaders);
    parts.push(KERNEL_HEADER);
    parts.push(kernel);
    compose(&parts)
}

// ---------------------------------------------------------------------------
// Running a kernel.

/// The device for the tests, its adapter printed; `None` without one (the
/// tests then skip).
pub fn gpu() -> Option<Gpu> {
    let gpu = Gpu::for_tests()?;
    eprintln!("adapter: {}", gpu.describe());
    Some(gpu)
}

/// Runs the test kernel `entry` of `source` once, one invocation per case,
/// and reads back its results (`cases * slots_out` slots): binding 0 holds
/// `input` (the cases' slots in order), binding 1 the `slots_out` slots per
/// case that the kernel writes, bindings 2.. the read-only buffers of
/// `extra` (name, contents), in order.
pub fn run_kernel(
    gpu: &Gpu,
    source: &str,
    entry: &str,
    input: &[[f32; 4]],
    extra: &[(&str, &[[f32; 4]])],
    cases: usize,
    slots_out: usize,
) -> Vec<[f32; 4]> {
    let started = std::time::Instant::now();
    let inp = gpu.storage(entry, input);
    let out = gpu.zeroed(entry, (cases * slots_out * 16) as u64);
    let extra: Vec<_> = extra
        .iter()
        .map(|&(name, data)| gpu.storage(name, data))
        .collect();
    let mut group = vec![&inp, &out];
    group.extend(&extra);
    gpu.run_once(source, entry, &[&group], cases as u32);
    let results = gpu.read(&out, cases * slots_out);
    eprintln!(
        "{entry}: {cases} cases compiled and ran on the device in {:.2} s",
        started.elapsed().as_secs_f64()
    );
    results
}

// ---------------------------------------------------------------------------
// The error model.

/// f32 unit roundoff.
pub const U: f64 = f32::EPSILON as f64 / 2.0;
/// Division: 2.5 ulp (Vulkan's requirement), in units of u.
pub const DIV_U: f64 = 5.0;
/// Square root: `1 / inversesqrt` under Vulkan, 2 + 2.5 ulp, rounded up.
pub const SQRT_U: f64 = 10.0;
/// Absolute error allowed to one `sin` or `cos` (module doc).
pub const TRIG_ABS: f64 = 4.76837158203125e-7; // 2^-21
/// The smallest normal f32: a GPU may flush subnormal results to zero, an
/// absolute error of up to this much (added to every inexact operation).
pub const TINY: f64 = f32::MIN_POSITIVE as f64;
/// |WGSL - Rust| <= TWIN_K B (module doc).
pub const TWIN_K: f64 = 4.0;
/// |Rust - exact| <= SELF_K B: the bound holds for the Rust side alone.
pub const SELF_K: f64 = 2.0;

/// A value (exact, in f64, of the formula on the f32 inputs), a bound of
/// the error of one f32 evaluation of it, and the size of its largest terms
/// (the sum of the magnitudes of what was added, multiplied, ...: the |F|
/// of `k eps |F|`, so that e / (eps m) is the k the bound amounts to; only
/// reported).
#[derive(Clone, Copy, Debug)]
pub struct E {
    pub v: f64,
    pub e: f64,
    pub m: f64,
}

/// An f32 input: exact.
pub fn x(v: f32) -> E {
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
    pub fn div(self, b: E) -> E {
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
    pub fn sqrt(self) -> E {
        let v = self.v.max(0.0).sqrt();
        let e =
            (self.v + self.e).max(0.0).sqrt() - (self.v - self.e).max(0.0).sqrt() + SQRT_U * U * v;
        E {
            v,
            e,
            m: self.m.sqrt(),
        }
    }
    pub fn abs(self) -> E {
        E {
            v: self.v.abs(),
            ..self
        }
    }
    pub fn sin(self) -> E {
        E {
            v: self.v.sin(),
            e: self.e + TRIG_ABS,
            m: self.m.min(1.0),
        }
    }
    pub fn cos(self) -> E {
        E {
            v: self.v.cos(),
            e: self.e + TRIG_ABS,
            m: 1.0,
        }
    }
    /// min: |min(a', b') - min(a, b)| <= max(|a' - a|, |b' - b|).
    pub fn min(self, b: E) -> E {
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
    pub fn ambiguous(self) -> bool {
        self.e > 0.0 && self.v.abs() <= self.e
    }
    /// The bound widened by `d` (another branch's distance).
    pub fn widen(self, d: f64) -> E {
        E {
            e: self.e + d,
            ..self
        }
    }
}

/// A vector of [`E`].
#[derive(Clone, Copy, Debug)]
pub struct V(pub [E; 3]);

pub fn xv(v: &Vector3<f32>) -> V {
    V([x(v.x), x(v.y), x(v.z)])
}

impl V {
    pub fn zero() -> V {
        V([x(0.0); 3])
    }
    pub fn map(self, f: impl Fn(E) -> E) -> V {
        V(self.0.map(f))
    }
    pub fn zip(self, b: V, f: impl Fn(E, E) -> E) -> V {
        V([
            f(self.0[0], b.0[0]),
            f(self.0[1], b.0[1]),
            f(self.0[2], b.0[2]),
        ])
    }
    pub fn add(self, b: V) -> V {
        self.zip(b, |p, q| p + q)
    }
    pub fn sub(self, b: V) -> V {
        self.zip(b, |p, q| p - q)
    }
    pub fn scale(self, s: E) -> V {
        self.map(|p| p * s)
    }
    pub fn mul(self, b: V) -> V {
        self.zip(b, |p, q| p * q)
    }
    pub fn div(self, b: V) -> V {
        self.zip(b, |p, q| p.div(q))
    }
    pub fn neg(self) -> V {
        self.map(|p| -p)
    }
    pub fn dot(self, b: V) -> E {
        self.0[0] * b.0[0] + self.0[1] * b.0[1] + self.0[2] * b.0[2]
    }
    pub fn cross(self, b: V) -> V {
        let (a, b) = (self.0, b.0);
        V([
            a[1] * b[2] - a[2] * b[1],
            a[2] * b[0] - a[0] * b[2],
            a[0] * b[1] - a[1] * b[0],
        ])
    }
    pub fn length(self) -> E {
        self.dot(self).sqrt()
    }
    pub fn widen(self, d: f64) -> V {
        self.map(|p| p.widen(d))
    }
    pub fn value(self) -> Vector3<f64> {
        Vector3::new(self.0[0].v, self.0[1].v, self.0[2].v)
    }
    /// Component-wise: each bound the larger of the two.
    pub fn max_bound(self, b: V) -> V {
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
pub fn along(dir: V, len: E, mag: E) -> V {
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
pub struct Q {
    pub v: V,
    pub w: E,
}

pub fn xq(q: &[f32; 4]) -> Q {
    Q {
        v: V([x(q[0]), x(q[1]), x(q[2])]),
        w: x(q[3]),
    }
}

/// common.wgsl's quat_rotate: v + w t + q x t, t = 2 q x v.
pub fn rotate(q: Q, v: V) -> V {
    let t = q.v.cross(v).scale(x(2.0));
    v.add(t.scale(q.w)).add(q.v.cross(t))
}

pub fn rotate_inv(q: Q, v: V) -> V {
    rotate(
        Q {
            v: q.v.neg(),
            w: q.w,
        },
        v,
    )
}

pub fn quat_mul(a: Q, b: Q) -> Q {
    Q {
        v: b.v.scale(a.w).add(a.v.scale(b.w)).add(a.v.cross(b.v)),
        w: a.w * b.w - a.v.dot(b.v),
    }
}

pub fn normalize(q: Q) -> Q {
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
pub struct Check {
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
    pub fn new(name: &'static str) -> Check {
        Check {
            name,
            ..Default::default()
        }
    }

    pub fn num(&mut self, case: usize, what: &str, gpu: f32, rust: f32, m: E) {
        self.num_of(case, what, gpu, rust, m, m.m);
    }

    /// `scale`: the size of the largest terms of the number or of the
    /// vector it is a component of (the |F| of `k eps |F|`).
    pub fn num_of(&mut self, case: usize, what: &str, gpu: f32, rust: f32, m: E, scale: f64) {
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

    pub fn vec(&mut self, case: usize, what: &str, gpu: &[f32], rust: &Vector3<f32>, m: V) {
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

    pub fn quat(
        &mut self,
        case: usize,
        what: &str,
        gpu: &[f32; 4],
        rust: &UnitQuaternion<f32>,
        m: Q,
    ) {
        let r = [rust.i, rust.j, rust.k, rust.w];
        let mm = [m.v.0[0], m.v.0[1], m.v.0[2], m.w];
        let scale = mm.iter().map(|c| c.m).fold(0.0, f64::max);
        for k in 0..4 {
            self.num_of(case, &format!("{what}[{k}]"), gpu[k], r[k], mm[k], scale);
        }
    }

    /// A discrete result (a flag, a region) that must agree unless
    /// `ambiguous`.
    pub fn same<T: PartialEq + std::fmt::Debug>(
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

    pub fn finish(mut self) {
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

pub fn p4(v: &Vector3<f32>, w: f32) -> [f32; 4] {
    [v.x, v.y, v.z, w]
}

pub fn f32v(v: &Vector3<f64>) -> Vector3<f32> {
    v.cast::<f32>()
}

pub fn unit32(rng: &mut SplitMix64) -> Vector3<f32> {
    f32v(&rng.unit_vector()).normalize()
}

pub fn log_uniform(rng: &mut SplitMix64, lo: f64, hi: f64) -> f64 {
    10f64.powf(rng.range(lo.log10(), hi.log10()))
}

pub fn quat32(q: &UnitQuaternion<f64>) -> [f32; 4] {
    let q = UnitQuaternion::new_normalize(Quaternion::new(
        q.w as f32, q.i as f32, q.j as f32, q.k as f32,
    ));
    [q.i, q.j, q.k, q.w]
}

/// The f32 quaternion as nalgebra's, unchanged (not renormalised).
pub fn na_quat(q: &[f32; 4]) -> UnitQuaternion<f32> {
    UnitQuaternion::new_unchecked(Quaternion::new(q[3], q[0], q[1], q[2]))
}

// ---------------------------------------------------------------------------
// Coverage.

/// Counts of the regimes the cases met, for the coverage assertions.
#[derive(Default, Debug)]
pub struct Regimes(pub std::collections::BTreeMap<String, usize>);

impl Regimes {
    pub fn add(&mut self, what: &str) {
        *self.0.entry(what.to_string()).or_default() += 1;
    }
    pub fn at_least(&self, what: &str, n: usize) {
        let got = self.0.get(what).copied().unwrap_or(0);
        assert!(
            got >= n,
            "only {got} cases of {what:?} (want {n}): {:?}",
            self.0
        );
    }
}
