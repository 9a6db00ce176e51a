//! Kernel-level twin test of `contact_law.wgsl` against its Rust twin
//! `dem_core::physics::contact_law`: `contact_force` (with its private
//! `relative_spin`, `rolling_torque` and `patch_torque`), `velocity_at` and
//! `effective_mass`, run in `f32` on the same `f32` inputs.
//!
//! All cases run once, in one kernel (`law`), compiled once; each test then
//! checks its own category of cases (stick-slip, Cundall-Strack, rolling
//! resistance, patch torque, the clamped normal force). The error model,
//! the tolerances and the comparison are the `twin` module's (its doc).
//!
//! On lavapipe (llvmpipe, LLVM 15) the force law is bit-equal in 92-95 % of
//! numbers (multiply-adds contracted or evaluated in another order). The
//! tolerances come to k <= 40 for the force law's forces and torques (262
//! for a Cundall-Strack spring turned back into the tangent plane from
//! nearly along the normal).
//!
//! # Not twinned, or twinned on purpose differently
//!
//! - `relative_spin`, `rolling_torque`, `patch_torque` are private in Rust:
//!   compared through `contact_force`'s torques (on a wall, torque_on_b is
//!   exactly minus the rolling and patch torques); `relative_spin`'s WGSL
//!   output against the Rust body of the function, copied into the test.
//! - `effective_mass`: the WGSL one has no wall form (forces.wgsl passes the
//!   particle's mass for a wall); compared on pairs.
//! - Cundall-Strack's switch from sticking to sliding is discontinuous (the
//!   damping term drops): a case decided by rounding there compares the
//!   spring only (1 case of 210 at present, at most 2 allowed).

mod twin;

use dem_core::physics::contact_law::{
    self as cl, Body, ContactGeometry, ContactLaw, TangentialLaw,
};
use dem_core::rng::SplitMix64;
use nalgebra::Vector3;
use std::sync::OnceLock;
use twin::{
    along, f32v, log_uniform, p4, run_kernel, unit32, x, xv, Check, Regimes, CONTACT_LAW, E, V,
};

/// The WGSL under test and the test kernel: the one place that lists them.
fn source() -> String {
    twin::source(&[CONTACT_LAW], KERNEL)
}

/// Slots (vec4) per case in and out of the kernel.
const LAW_IN: usize = 12;
const LAW_OUT: usize = 7;

/// The test kernel (after `twin::KERNEL_HEADER`): its layouts are `LAW_IN`,
/// `LAW_OUT` and `gpu_law`.
const KERNEL: &str = r#"
const LAW_IN: u32 = 12u;
const LAW_OUT: u32 = 7u;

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
"#;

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
// Running the kernel.

struct Run {
    law_cases: Vec<LawCase>,
    law: Vec<[f32; 4]>,
}

/// All cases on the device, once; `None` without one (the tests then skip).
fn run() -> Option<&'static Run> {
    static RUN: OnceLock<Option<Run>> = OnceLock::new();
    RUN.get_or_init(|| {
        let gpu = twin::gpu()?;
        let law_cases = law_cases();
        let law_in: Vec<[f32; 4]> = law_cases.iter().flat_map(gpu_law).collect();
        let law = run_kernel(
            &gpu,
            &source(),
            "law",
            &law_in,
            &[],
            law_cases.len(),
            LAW_OUT,
        );
        Some(Run { law_cases, law })
    })
    .as_ref()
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
