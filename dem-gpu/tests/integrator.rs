//! Kernel-level twin test of `integrator.wgsl` against its Rust twin
//! `dem_core::physics::integrator`: `half_kick`, `drift`, `half_kick_spin`,
//! `free_rotation` and `kick_lengths` (a symplectic Euler run), run in `f32`
//! on the same `f32` inputs.
//!
//! All cases but the Euler run's run once, in one kernel (`integrate`),
//! compiled once; each test then checks its own outputs. The error model,
//! the tolerances (`TRIG_ABS` for `sin`/`cos` among them) and the comparison
//! are the `twin` module's (its doc).
//!
//! On lavapipe (llvmpipe, LLVM 15): half_kick bit-equal in every number;
//! drift 87 % of numbers, half_kick_spin 73 %, free_rotation 71 %
//! (multiply-adds contracted or evaluated in another order, and llvmpipe's
//! own `sin`/`cos`). The tolerances come to k <= 20 for the kicks, and
//! k ~ 200 (drift) to 1000 (free_rotation) where TRIG_ABS dominates.
//!
//! # Not twinned, or twinned on purpose differently
//!
//! - common.wgsl's quaternion helpers are exercised through the integrator,
//!   not on their own.
//! - nalgebra's `from_scaled_axis` returns the identity for |w dt| <= 2 eps
//!   (f32: 2.4e-7 rad), where the WGSL drift still turns: the f32 Rust
//!   integrator drops such turns, the shader keeps them. The bound is
//!   widened by the turn in that range ("tiny turn" cases); harmless for the
//!   CPU backend (f64, cutoff 4e-16 rad).

mod twin;

use dem_core::physics::integrator;
use dem_core::rng::SplitMix64;
use dem_gpu::device::{compose, Gpu};
use nalgebra::{UnitQuaternion, Vector3};
use std::sync::OnceLock;
use twin::{
    f32v, log_uniform, na_quat, normalize, p4, quat32, quat_mul, rotate, rotate_inv, run_kernel, x,
    xq, xv, Check, Regimes, COMMON, INTEGRATOR, Q, V,
};

/// The WGSL under test and the test kernel: the one place that lists them.
fn source() -> String {
    twin::source(&[INTEGRATOR], KERNEL)
}

/// Slots (vec4) per case in and out of the kernel.
const INT_IN: usize = 8;
const INT_OUT: usize = 7;

/// The test kernel (after `twin::KERNEL_HEADER`): its layouts are `INT_IN`,
/// `INT_OUT` and `gpu_int`.
const KERNEL: &str = r#"
const INT_IN: u32 = 8u;
const INT_OUT: u32 = 7u;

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
"#;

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
// Running the kernel.

struct Run {
    int_cases: Vec<IntCase>,
    int: Vec<[f32; 4]>,
}

/// All cases on the device, once; `None` without one (the tests then skip).
fn run() -> Option<&'static Run> {
    static RUN: OnceLock<Option<Run>> = OnceLock::new();
    RUN.get_or_init(|| {
        let gpu = twin::gpu()?;
        let int_cases = int_cases();
        let int_in: Vec<[f32; 4]> = int_cases.iter().flat_map(gpu_int).collect();
        let int = run_kernel(
            &gpu,
            &source(),
            "integrate",
            &int_in,
            &[],
            int_cases.len(),
            INT_OUT,
        );
        Some(Run { int_cases, int })
    })
    .as_ref()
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
    let source = compose(&[COMMON, INTEGRATOR, EULER_KERNEL]);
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
