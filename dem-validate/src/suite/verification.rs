//! Section 1 of the report: small scenes run in-process on the CPU backend
//! (f64, one thread) against the textbook closed forms of
//! docs/reference/closed-forms.md. Every expected value is the closed form,
//! computed from the scene's coefficients alone; every tolerance follows from
//! the numerics (the step against the contact time, the lever arm's overlap,
//! f64 rounding) and is stated in the section's text.

use super::{Check, Ctx, Metric, Runs, Section, Study};
use crate::Failure;
use dem_core::physics::contact_law::{NormalModel, TangentialModel};
use dem_core::physics::material::{Material, Stiffness};
use dem_core::scene::{
    ContactModel, Limits, Output, ParticleSource, PlatonicSolid, PolyhedronContact, PolyhedronSize,
    Scene, Shape, Wall, WallShape,
};
use dem_core::verify::{record_head_on, Impact};
use dem_core::{Backend, Fields, Model, RunError, State};
use dem_cpu::{CpuBackend, CpuOptions};
use nalgebra::{UnitQuaternion, Vector3};
use std::fmt::Write;

pub struct Verification;

/// The bead of the dem-cpu tests: 4 mm radius, 1600 kg/m^3, K_n = 3.2e5 N/m.
const R: f64 = 0.004;
const RHO: f64 = 1600.0;
const K: f64 = 3.2e5;

/// The lab bead, whose density and stiffness the closed forms here use.
fn bead(e: f64, mu: f64) -> Material {
    let m = Material::bead(e, mu);
    assert_eq!((m.density, m.stiffness), (RHO, Stiffness::Normal(K)));
    m
}
const G: f64 = 9.81;
const LAWS: [NormalModel; 2] = [NormalModel::Linear, NormalModel::ClampedLinear];

fn sphere_mass() -> f64 {
    RHO * 4.0 / 3.0 * std::f64::consts::PI * R.powi(3)
}

fn law_name(n: NormalModel) -> &'static str {
    match n {
        NormalModel::Linear => "linear",
        NormalModel::ClampedLinear => "clamped",
    }
}

fn stopped(e: RunError) -> Failure {
    Failure::Stopped(format!("verification: a scene stopped: {e}"))
}

// ---------------------------------------------------------------------------
// Scenes.

struct Bed {
    dt: f64,
    gravity: [f64; 3],
    material: Material,
    particles: Vec<ParticleSource>,
    walls: Vec<Wall>,
    normal: NormalModel,
    tangential: TangentialModel,
}

impl Bed {
    fn new(dt: f64, e: f64, mu: f64) -> Self {
        Self {
            dt,
            gravity: [0.0; 3],
            material: bead(e, mu),
            particles: vec![],
            walls: vec![],
            normal: NormalModel::Linear,
            tangential: TangentialModel::StickSlip,
        }
    }

    fn model(&self) -> Result<Model, Failure> {
        let scene = Scene {
            name: "verification".into(),
            description: String::new(),
            gravity: self.gravity,
            time_step: Some(self.dt),
            end_time: 1.0,
            integrator: Default::default(),
            output: Output::default(),
            materials: vec![self.material.clone()],
            contact: ContactModel {
                normal: self.normal,
                tangential: self.tangential,
                rolling_resistance: false,
                polyhedra: PolyhedronContact::SeparatingAxis,
            },
            particles: self.particles.clone(),
            walls: self.walls.clone(),
            sinks: vec![],
            hopper: None,
            gate: None,
            outside_walls_allowed: false,
            limits: Limits::default(),
            end_when_still: None,
        };
        Ok(Model::from_scene(&scene, "verification")?)
    }

    fn backend(&self) -> Result<CpuBackend<f64>, Failure> {
        let options = CpuOptions {
            threads: 1,
            ..Default::default()
        };
        Ok(CpuBackend::new(&self.model()?, options)?)
    }

    fn floor(mut self) -> Self {
        self.walls.push(Wall {
            name: "floor".into(),
            shape: WallShape::Plane {
                point: [0.0; 3],
                normal: [0.0, 0.0, 1.0],
            },
            removed_at: None,
            material: None,
            motion: None,
        });
        self
    }

    fn particle(mut self, shape: Shape, p: [f64; 3], v: [f64; 3], q: [f64; 4]) -> Self {
        self.particles.push(ParticleSource::Particle {
            shape,
            material: "bead".into(),
            position: p,
            velocity: v,
            angular_velocity: [0.0; 3],
            orientation: q,
        });
        self
    }

    fn sphere(self, p: [f64; 3], v: [f64; 3]) -> Self {
        self.particle(Shape::Sphere { radius: R }, p, v, IDENTITY)
    }
}

const IDENTITY: [f64; 4] = [1.0, 0.0, 0.0, 0.0];

fn quat(q: UnitQuaternion<f64>) -> [f64; 4] {
    [q.w, q.i, q.j, q.k]
}

fn motion(b: &impl Backend) -> State {
    b.query(Fields::MOTION)
}

fn step(b: &mut impl Backend, n: u64) -> Result<(), Failure> {
    b.step(n).map_err(stopped)
}

// ---------------------------------------------------------------------------
// Rows of the table.

#[derive(Clone, Copy)]
enum Tol {
    /// Relative to the expected value.
    Rel(f64),
    /// Absolute, in the quantity's unit (for an expected value of zero).
    Abs(f64),
}

struct Row {
    case: String,
    quantity: &'static str,
    expected: f64,
    obtained: f64,
    tol: Tol,
    asserted: bool,
}

impl Row {
    fn error(&self) -> f64 {
        let d = (self.obtained - self.expected).abs();
        match self.tol {
            Tol::Rel(_) => d / self.expected.abs(),
            Tol::Abs(_) => d,
        }
    }
    fn passed(&self) -> bool {
        let err = self.error();
        err.is_finite()
            && match self.tol {
                Tol::Rel(t) | Tol::Abs(t) => err <= t,
            }
    }
    fn tol_text(&self) -> String {
        match self.tol {
            Tol::Rel(t) => format!("{t:.2e}"),
            Tol::Abs(t) => format!("{t:.1e} (abs)"),
        }
    }
    fn error_text(&self) -> String {
        match self.tol {
            Tol::Rel(_) => format!("{:.2e}", self.error()),
            Tol::Abs(_) => format!("{:.1e} (abs)", self.error()),
        }
    }
    fn verdict(&self) -> &'static str {
        match (self.passed(), self.asserted) {
            (true, true) => "pass",
            (true, false) => "pass (reported)",
            (false, true) => "**FAIL**",
            (false, false) => "differs (reported)",
        }
    }
    fn check(&self) -> Check {
        let name = format!("verification/{}/{}", self.case, self.quantity);
        let expected = format!("{:.6e} (tol {})", self.expected, self.tol_text());
        let obtained = format!("{:.6e} (error {})", self.obtained, self.error_text());
        if self.asserted {
            Check::assert(name, expected, obtained, self.passed())
        } else {
            Check::report(name, expected, obtained, self.passed())
        }
    }
}

#[derive(Default)]
struct Table {
    rows: Vec<Row>,
    notes: Vec<(&'static str, String)>,
}

impl Table {
    #[allow(clippy::too_many_arguments)]
    fn add(
        &mut self,
        case: impl Into<String>,
        quantity: &'static str,
        expected: f64,
        obtained: f64,
        tol: Tol,
        asserted: bool,
    ) {
        self.rows.push(Row {
            case: case.into(),
            quantity,
            expected,
            obtained,
            tol,
            asserted,
        });
    }
    fn note(&mut self, group: &'static str, text: String) {
        self.notes.push((group, text));
    }
}

// ---------------------------------------------------------------------------
// Normal impacts.

struct ImpactRun {
    restitution: f64,
    contact_time: f64,
    max_overlap: f64,
}

/// Two spheres head-on at +-v0, or one on the floor at v0, starting exactly touching.
fn normal_impact(
    normal: NormalModel,
    e: f64,
    dt: f64,
    on_wall: bool,
) -> Result<(ImpactRun, Impact, f64), Failure> {
    let v0 = 0.5;
    let mut bed = Bed::new(dt, e, 0.0);
    bed.normal = normal;
    let (bed, rel_speed, m_eff) = if on_wall {
        (
            bed.floor().sphere([0.0, 0.0, R], [0.0, 0.0, -v0]),
            v0,
            sphere_mass(),
        )
    } else {
        (
            bed.sphere([-R, 0.0, 0.0], [v0, 0.0, 0.0])
                .sphere([R, 0.0, 0.0], [-v0, 0.0, 0.0]),
            2.0 * v0,
            sphere_mass() / 2.0,
        )
    };
    let closed = Impact::for_law(normal, K, m_eff, e);
    let mut b = bed.backend()?;
    let steps = (2.0 * closed.contact_time() / dt) as u64;
    let (restitution, rec) =
        record_head_on(&mut b, dt, steps, R, on_wall, rel_speed).map_err(stopped)?;
    Ok((
        ImpactRun {
            restitution,
            contact_time: rec.contact_time,
            max_overlap: rec.max_overlap,
        },
        closed,
        rel_speed,
    ))
}

fn normal_impacts(t: &mut Table, metrics: &mut Vec<Metric>) -> Result<(), Failure> {
    let dt = 2e-7;
    let mut worst_steps = f64::INFINITY;
    for normal in LAWS {
        for on_wall in [false, true] {
            for e in [0.3, 0.5, 0.7, 0.9, 1.0] {
                let (m, c, v0) = normal_impact(normal, e, dt, on_wall)?;
                let case = format!(
                    "impact {} {} e={e}",
                    if on_wall {
                        "sphere-wall"
                    } else {
                        "sphere-sphere"
                    },
                    law_name(normal)
                );
                let tc = c.contact_time();
                worst_steps = worst_steps.min(tc / dt);
                // First order in dt (the dashpot), and the elastic case's O((w0 dt)^2).
                let rb = c.restitution_bound(e, dt).max((c.w0 * dt).powi(2));
                t.add(&case, "restitution", e, m.restitution, Tol::Rel(rb), true);
                t.add(
                    &case,
                    "contact time",
                    tc,
                    m.contact_time,
                    Tol::Rel(2.0 * dt / tc),
                    true,
                );
                t.add(
                    &case,
                    "max overlap",
                    c.max_overlap(v0),
                    m.max_overlap,
                    Tol::Rel(2.0 * dt / tc),
                    true,
                );
                if e == 0.5 && on_wall {
                    metrics.push(Metric {
                        key: format!(
                            "verification/impact-wall-{}-e0.5/restitution",
                            law_name(normal)
                        ),
                        packing: 1,
                        value: m.restitution,
                        floor: 1e-3 * (m.restitution).abs(),
                    });
                }
            }
        }
    }
    let z5 = Impact::new(K, sphere_mass(), 0.5).zeta;
    let zc5 = Impact::for_law(NormalModel::ClampedLinear, K, sphere_mass(), 0.5).zeta;
    t.note(
        "Normal impacts",
        format!(
            "K_n = {K:.1e} N/m, 4 mm beads of {RHO} kg/m^3, impact at 0.5 m/s (relative speed 1 m/s \
             for two spheres), dt = {dt:.0e} s: at least {worst_steps:.0} steps per contact. \
             Velocity Verlet evaluates the dashpot with the half-step velocity, a first-order \
             error in the restitution: the tolerance is the bound z w0 dt (3 + 1/e) relative \
             (the step in which the contact ends still feels the dashpot, 2 z w0 dt, and the \
             half-step lag, z w0 dt (1 + e)/e); with e = 1 there is no dashpot and the error \
             is the O((w0 dt)^2) of the force's kink at first touch. The contact time is \
             counted in whole steps in which the normal speed changes (one step of error at \
             each end: 2 dt), the peak overlap is sampled once a step (2 dt / t_c relative). \
             f64 rounding (1e-16 a step, ~1e-13 over a contact) is negligible against all of \
             these. For `ClampedLinear` the textbook values are those of the clamped law: the \
             contact ends where the force vanishes, t_e = (pi - atan(2 beta w/(w^2 - beta^2)))/w, \
             earlier than pi/w, and the damping ratio is the corrected one (z = {zc5:.4} \
             against the linear {z5:.4} at e = 0.5; the uncorrected damping clamped would \
             rebound with e = {:.4}); the peak overlap comes before t_e and keeps the linear \
             formula with the corrected z.",
            dem_core::physics::material::clamped_restitution(z5)
        ),
    );
    Ok(())
}

// ---------------------------------------------------------------------------
// Oblique impacts.

/// A sphere hitting the floor at 1 m/s, `angle` degrees from the normal, no spin.
fn oblique(normal: NormalModel, e: f64, mu: f64, angle: f64) -> Result<(f64, f64), Failure> {
    let dt = 2e-7;
    let (vn, vt) = (angle.to_radians().cos(), angle.to_radians().sin());
    let mut bed = Bed::new(dt, e, mu);
    bed.normal = normal;
    let bed = bed.floor().sphere([0.0, 0.0, R], [vt, 0.0, -vn]);
    let closed = Impact::for_law(normal, K, sphere_mass(), e);
    let mut b = bed.backend()?;
    step(&mut b, (2.0 * closed.contact_time() / dt) as u64)?;
    let st = motion(&b);
    Ok((st.velocities[0][0], st.angular_velocities[0][1] * R))
}

fn oblique_impacts(t: &mut Table, ctx: &Ctx, metrics: &mut Vec<Metric>) -> Result<(), Failure> {
    let (e, mu, dt) = (0.5, 0.3, 2e-7);
    let threshold = 3.5 * mu * (1.0 + e);
    let angles: Vec<f64> = if ctx.quick {
        vec![5.0, 25.0, 45.0, 65.0, 85.0]
    } else {
        (0..9).map(|k| 5.0 + 10.0 * k as f64).collect()
    };
    let mut pull_excess = 0.0f64;
    for normal in LAWS {
        let c = Impact::for_law(normal, K, sphere_mass(), e);
        for &angle in &angles {
            let (vn, vt) = (angle.to_radians().cos(), angle.to_radians().sin());
            let (vt_out, wr_out) = oblique(normal, e, mu, angle)?;
            let case = format!("oblique {} {angle:.0}deg", law_name(normal));
            let dmax = c.max_overlap(vn);
            // The normal impulse is first order in dt (as the restitution); the lever of
            // the friction force is r - delta/2, not r.
            let impulse_err = mu * e * c.restitution_bound(e, dt);
            let lever = dmax / R;
            if vt / vn > threshold {
                // Gross sliding: the textbook impulse mu (1 + e) m vn.
                let j = mu * (1.0 + e) * vn;
                let clamped = normal == NormalModel::ClampedLinear;
                let tol_v = Tol::Rel(impulse_err * vn / (vt - j) + 1e-6);
                let tol_w = Tol::Rel(impulse_err / (1.0 + e) / mu + lever);
                t.add(&case, "v_t' (sliding)", vt - j, vt_out, tol_v, clamped);
                t.add(&case, "w' r (sliding)", 2.5 * j, wr_out, tol_w, clamped);
                if !clamped {
                    // The same against the linear law's own impulse: mu times the
                    // integral of |F_N|, which counts the pull at the end.
                    let jp = mu * c.normal_impulse_abs(e, vn) * vn;
                    pull_excess = pull_excess.max(jp / j - 1.0);
                    t.add(&case, "v_t' (with the pull)", vt - jp, vt_out, tol_v, true);
                    t.add(&case, "w' r (with the pull)", 2.5 * jp, wr_out, tol_w, true);
                    if angle == 75.0 || (ctx.quick && angle == 65.0) {
                        metrics.push(Metric {
                            key: "verification/oblique-linear/pull_excess".into(),
                            packing: 1,
                            value: (vt - vt_out) / j - 1.0,
                            floor: 1e-3,
                        });
                    }
                }
            } else {
                // The contact point stops slipping: angular momentum about it is kept,
                // the sphere leaves rolling at 5/7 v_t (lever r - delta/2: delta/r).
                let tol = Tol::Rel(lever + 1e-4);
                t.add(&case, "v_t' (rolling)", 5.0 / 7.0 * vt, vt_out, tol, true);
                t.add(&case, "w' r (rolling)", 5.0 / 7.0 * vt, wr_out, tol, true);
            }
        }
    }
    let c = Impact::new(K, sphere_mass(), e);
    t.note(
        "Oblique impacts",
        format!(
            "A sphere hits the floor at 1 m/s, the angle measured from the normal, e = {e}, \
             mu = {mu}, no spin, the stick-slip tangential law, dt = {dt:.0e} s. The textbook \
             rigid-body result: gross sliding when v_t/v_n > 7/2 mu (1 + e) = {threshold:.3} \
             (angles above {:.1} deg), else the contact point stops slipping and the sphere \
             leaves rolling. Tolerances: the tangential impulse is mu times the normal one, \
             whose step error is that of the restitution (mu e v_n z w0 dt (3 + 1/e)); the \
             friction acts at r - delta/2, which changes the spin by up to delta_max/r \
             (delta_max/r = {:.1e} at 1 m/s). With the linear (unclamped) law the dashpot \
             pulls at the end of the contact and the Coulomb bound mu |F_N| keeps acting on \
             that pull: the tangential impulse is mu m times the integral of |F_N|, \
             v_n ((1 - e) - 2 min(delta')/v_n) instead of (1 + e) v_n, up to {:.1} % more at \
             e = {e}. Those rows are reported against the textbook, not asserted, and \
             asserted against the impulse with the pull (the closed form of the linear ODE); \
             `ClampedLinear` has no pull and is asserted against the textbook. In the rolling \
             regime the pull does not matter (once rolling the friction only holds the \
             contact point).",
            threshold.atan().to_degrees(),
            c.max_overlap(1.0) / R,
            100.0 * pull_excess
        ),
    );
    Ok(())
}

// ---------------------------------------------------------------------------
// Friction on a plane.

fn rolling_law(t: &mut Table, metrics: &mut Vec<Metric>) -> Result<(), Failure> {
    let (v0, mu, dt) = (0.5, 0.3, 1e-5);
    let mut bed = Bed::new(dt, 0.3, mu);
    bed.gravity = [0.0, 0.0, -G];
    let bed = bed.floor().sphere(
        [0.0, 0.0, R - sphere_mass() * G / K + 1e-12],
        [v0, 0.0, 0.0],
    );
    let mut b = bed.backend()?;
    let t_roll = 2.0 * v0 / (7.0 * mu * G);
    let threshold = 1e-3 * v0;
    let (mut t_measured, mut time) = (None, 0.0);
    while time < 2.0 * t_roll {
        step(&mut b, 1)?;
        time += dt;
        let st = motion(&b);
        let slip = st.velocities[0][0] - st.angular_velocities[0][1] * R;
        if t_measured.is_none() && slip.abs() < threshold {
            t_measured = Some(time);
        }
    }
    let st = motion(&b);
    let case = "sliding sphere on a plane";
    t.add(
        case,
        "final v / v0",
        5.0 / 7.0,
        st.velocities[0][0] / v0,
        Tol::Rel(1e-3),
        true,
    );
    // The slip falls at 7/2 mu g: the threshold is reached that much early, plus a step.
    let tol_t = (threshold / (3.5 * mu * G) + 2.0 * dt) / t_roll;
    t.add(
        case,
        "time to roll",
        t_roll,
        t_measured.unwrap_or(f64::NAN),
        Tol::Rel(tol_t),
        true,
    );
    metrics.push(Metric {
        key: "verification/rolling-5-7/final_ratio".into(),
        packing: 1,
        value: st.velocities[0][0] / v0,
        floor: 1e-4,
    });
    t.note(
        "Friction on a plane",
        format!(
            "dt = {dt:.0e} s. The 5/7 law: launched at {v0} m/s with no spin, mu = {mu}. The \
             stick-slip law holds a rolling contact with a creep of order g dt / mu ~ 3e-4 m/s: \
             1e-3 relative on the rolling speed. The time to roll is when the slip falls below \
             1e-3 v0; the slip falls at 7/2 mu g, so that is {:.1e} s early, plus a step. \
             Inclines: a sphere at 30 deg with mu = 0.3 >= 2/7 tan 30 = 0.165 rolls at \
             5/7 g sin(theta), to 5e-3 relative (the stick-slip creep, far below 1e-3 m/s); \
             at 45 deg with mu = 0.1 < 0.286 it slides at g (sin - mu cos), where the friction \
             is exactly mu F_N and only the start-up oscillation of the normal spring remains \
             (1e-4). Gravity is tilted rather than the floor (the same physics in the floor's \
             frame).",
            threshold / (3.5 * mu * G)
        ),
    );
    Ok(())
}

fn sphere_on_incline(theta_deg: f64, mu: f64) -> Result<f64, Failure> {
    let th = theta_deg.to_radians();
    let dt = 1e-5;
    let mut bed = Bed::new(dt, 0.3, mu);
    bed.gravity = [G * th.sin(), 0.0, -G * th.cos()];
    let bed = bed
        .floor()
        .sphere([0.0, 0.0, R - sphere_mass() * G * th.cos() / K], [0.0; 3]);
    let mut b = bed.backend()?;
    step(&mut b, 2000)?;
    let a0 = motion(&b);
    let span = 0.1;
    step(&mut b, (span / dt) as u64)?;
    let a1 = motion(&b);
    Ok((a1.velocities[0][0] - a0.velocities[0][0]) / span)
}

fn inclines(t: &mut Table) -> Result<(), Failure> {
    let th = 30f64.to_radians();
    t.add(
        "sphere on an incline 30deg mu=0.3 (rolls)",
        "acceleration",
        5.0 / 7.0 * G * th.sin(),
        sphere_on_incline(30.0, 0.3)?,
        Tol::Rel(5e-3),
        true,
    );
    let th = 45f64.to_radians();
    t.add(
        "sphere on an incline 45deg mu=0.1 (slides)",
        "acceleration",
        G * (th.sin() - 0.1 * th.cos()),
        sphere_on_incline(45.0, 0.1)?,
        Tol::Rel(1e-4),
        true,
    );
    Ok(())
}

// ---------------------------------------------------------------------------
// Polyhedra.

fn cube_drop(t: &mut Table) -> Result<(), Failure> {
    let (e, v0, dt, edge) = (0.5, 0.5, 2e-7, 0.008);
    let shape = Shape::Platonic {
        solid: PlatonicSolid::Cube,
        size: PolyhedronSize::Circumradius(edge * 3f64.sqrt() / 2.0),
    };
    let bed = Bed::new(dt, e, 0.3).floor().particle(
        shape,
        [0.0, 0.0, edge / 2.0],
        [0.0, 0.0, -v0],
        IDENTITY,
    );
    let closed = Impact::new(K, RHO * edge.powi(3), e);
    let mut b = bed.backend()?;
    step(&mut b, (2.0 * closed.contact_time() / dt) as u64)?;
    let st = motion(&b);
    t.add(
        "cube dropped flat",
        "restitution",
        e,
        st.velocities[0][2] / v0,
        Tol::Rel(closed.restitution_bound(e, dt)),
        true,
    );
    let spin = Vector3::from(st.angular_velocities[0]).norm();
    t.add(
        "cube dropped flat",
        "spin (rad/s)",
        0.0,
        spin,
        Tol::Abs(1e-9),
        true,
    );
    Ok(())
}

/// A dodecahedron (the lab particle: circumradius 4.95 mm, 1250 kg/m^3) resting
/// on a face at its static overlap, gravity tilted by `theta_deg`; its
/// displacement along the slope and speed after `span` s, and its height.
fn dodecahedron(
    theta_deg: f64,
    mu: f64,
    tangential: TangentialModel,
    span: f64,
) -> Result<(f64, f64, f64, f64), Failure> {
    let r = 4.95e-3;
    let th = theta_deg.to_radians();
    let dt = 1e-5;
    let shape = Shape::Platonic {
        solid: PlatonicSolid::Dodecahedron,
        size: PolyhedronSize::Circumradius(r),
    };
    let resolved =
        dem_core::model::shapes::resolve(&shape, "verification", std::path::Path::new("."))?;
    let poly = &resolved
        .polyhedron()
        .ok_or_else(|| Failure::Stopped("verification: a dodecahedron is a polyhedron".into()))?
        .geometry;
    // A face turned to face the floor.
    let q = UnitQuaternion::rotation_between(&poly.faces[0].normal, &(-Vector3::z()))
        .unwrap_or_else(UnitQuaternion::identity);
    let inradius = poly.vertices.iter().map(|v| -(q * v).z).fold(0.0, f64::max);
    let mass = 1250.0 * PlatonicSolid::Dodecahedron.volume_per_circumradius_cubed() * r.powi(3);
    let static_overlap = mass * G * th.cos() / K;
    let mut bed = Bed::new(dt, 0.4, mu);
    bed.material.density = 1250.0;
    bed.gravity = [G * th.sin(), 0.0, -G * th.cos()];
    bed.tangential = tangential;
    let bed = bed.floor().particle(
        shape,
        [0.0, 0.0, inradius - static_overlap],
        [0.0; 3],
        quat(q),
    );
    let mut b = bed.backend()?;
    step(&mut b, (span / dt) as u64)?;
    let st = motion(&b);
    Ok((
        st.positions[0][0],
        st.velocities[0][0],
        inradius - st.positions[0][2],
        static_overlap,
    ))
}

fn dodecahedra(t: &mut Table) -> Result<(), Failure> {
    let spring = TangentialModel::CundallStrack {
        stiffness_ratio: 1.0,
        damping_ratio: 1.0,
    };
    let (x, _, overlap, expected) = dodecahedron(0.0, 0.35, TangentialModel::StickSlip, 0.5)?;
    let case = "dodecahedron at rest on a plane";
    t.add(
        case,
        "static overlap",
        expected,
        overlap,
        Tol::Rel(1e-6),
        true,
    );
    t.add(case, "drift (m)", 0.0, x, Tol::Abs(1e-12), true);
    let (x, v, _, _) = dodecahedron(10.0, 0.35, spring, 0.5)?;
    let case = "dodecahedron on an incline 10deg mu=0.35 (stays)";
    // Reported: the body rocks on its face (see the note), which the cube does not.
    t.add(case, "displacement (m)", 0.0, x, Tol::Abs(1e-7), false);
    t.add(case, "speed (m/s)", 0.0, v, Tol::Abs(1e-5), false);
    let (th, mu, span) = (30f64.to_radians(), 0.35, 0.2);
    let a = G * (th.sin() - mu * th.cos());
    let (_, v, _, _) = dodecahedron(30.0, mu, TangentialModel::StickSlip, span)?;
    t.add(
        "dodecahedron on an incline 30deg mu=0.35 (slides)",
        "v / t",
        a,
        v / span,
        Tol::Rel(2e-3),
        true,
    );
    t.note(
        "Polyhedra",
        "The cube (8 mm edge) dropped flat at 0.5 m/s, e = 0.5, dt = 2e-7 s: all four corners \
         touch at once and the force acts at the face's centre, a one-degree-of-freedom \
         spring-dashpot with the restitution bound of the sphere impacts and no spin (1e-9 \
         rad/s: rounding). The dodecahedron (the lab particle) is placed on a face at the \
         static overlap m g cos(theta)/K_n, dt = 1e-5 s: at rest the spring carries the weight \
         (1e-6 relative: the start from the exact overlap leaves no oscillation to speak of) \
         and does not drift (1e-12 m in 0.5 s). Below the friction angle (tan 10 deg = 0.18 < \
         0.35) it is run with the Cundall-Strack spring, which should hold it (stretch m g \
         sin/K_t ~ 2e-9 m: bounds 1e-7 m and 1e-5 m/s, those the cube meets in dem-cpu's \
         tests); the memoryless stick-slip law creeps at about g sin(theta) dt (a known \
         property of that law, docs/PHYSICS.md) and is not used for this row. **Finding:** \
         the dodecahedron does not come fully to rest there: it keeps rocking on its face \
         (spin about the slope's cross axis oscillating at ~2.5e-2 rad/s, centroid speed \
         ~1e-4 m/s, not decaying over 0.5 s) and its mean position creeps down the slope at \
         ~3e-7 m/s (1.4e-7 m in 0.5 s, against ~0.2 m had it slid freely). The rocking \
         damping of the face patch does not remove this oscillation; the rows are reported, \
         not asserted, until it is understood. Above it \
         (tan 30 deg = 0.58 > 0.35) it slides at g (sin - mu cos): the friction is exactly \
         mu F_N while sliding; the start-up of the normal spring over a few contact times \
         shifts v by ~1e-3 relative (2e-3)."
            .into(),
    );
    Ok(())
}

fn tumbling(t: &mut Table, metrics: &mut Vec<Metric>) -> Result<(), Failure> {
    let (a, b, c) = (0.002, 0.004, 0.006);
    let corners: Vec<[f64; 3]> = (0..8)
        .map(|k| {
            let s = |bit: usize| if k & bit == 0 { -1.0 } else { 1.0 };
            [s(1) * a, s(2) * b, s(4) * c]
        })
        .collect();
    let mut bed = Bed::new(1e-5, 0.5, 0.3);
    bed.particles.push(ParticleSource::Particle {
        shape: Shape::Hull {
            vertices: corners,
            convex: true,
        },
        material: "bead".into(),
        position: [0.0; 3],
        velocity: [0.0; 3],
        angular_velocity: [3.0, 10.0, -2.0],
        orientation: quat(UnitQuaternion::from_euler_angles(0.2, 0.5, 0.9)),
    });
    let inertia = bed.model()?.particles[0].inertia;
    let mut backend = bed.backend()?;
    let momentum = |st: &State| {
        let q = st.orientations[0];
        let q = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(q[0], q[1], q[2], q[3]));
        let w = q.inverse_transform_vector(&Vector3::from(st.angular_velocities[0]));
        q * w.component_mul(&inertia)
    };
    let st0 = motion(&backend);
    let (e0, l0) = (st0.summary.kinetic_energy, momentum(&st0));
    let (mut worst_e, mut worst_l) = (0.0f64, 0.0f64);
    for _ in 0..20 {
        step(&mut backend, 10_000)?;
        let st = motion(&backend);
        worst_e = worst_e.max((st.summary.kinetic_energy - e0).abs() / e0);
        worst_l = worst_l.max((momentum(&st) - l0).norm() / l0.norm());
    }
    let case = "torque-free asymmetric box, 2 s";
    t.add(
        case,
        "kinetic energy (max rel. change)",
        0.0,
        worst_e,
        Tol::Abs(1e-5),
        true,
    );
    t.add(
        case,
        "angular momentum (max rel. change)",
        0.0,
        worst_l,
        Tol::Abs(1e-9),
        true,
    );
    metrics.push(Metric {
        key: "verification/tumbling/energy_error".into(),
        packing: 1,
        value: worst_e,
        floor: 1e-7,
    });
    t.note(
        "Rigid-body rotation",
        "A 4 x 8 x 12 mm box (a hull), spun at (3, 10, -2) rad/s off its axes with no gravity \
         and no walls, dt = 1e-5 s, 2e5 steps (~4 tumbling periods). Angular momentum is kept \
         to rounding by the splitting (1e-16 a step, linearly at worst: 1e-9); the kinetic \
         energy to the splitting error O((w dt)^2) = 1e-8, bounded at 1e-5."
            .into(),
    );
    Ok(())
}

// ---------------------------------------------------------------------------
// Energy and rest.

fn bounces(t: &mut Table, metrics: &mut Vec<Metric>) -> Result<(), Failure> {
    let dt = 1e-6;
    let mut bed = Bed::new(dt, 1.0, 0.0);
    bed.gravity = [0.0, 0.0, -G];
    let bed = bed.floor().sphere([0.0, 0.0, R + 0.002], [0.0; 3]);
    let mut b = bed.backend()?;
    let energy = |b: &CpuBackend<f64>| {
        let st = motion(b);
        st.summary.kinetic_energy + sphere_mass() * G * st.positions[0][2]
    };
    let e0 = energy(&b);
    let (mut count, mut was_touching, mut worst) = (0, false, 0.0f64);
    let mut budget = 2_000_000u64; // far more steps than ten bounces take
    while count < 10 {
        if budget == 0 {
            return Err(Failure::Stopped(
                "verification: the e = 1 sphere stopped bouncing before ten bounces".into(),
            ));
        }
        budget = budget.saturating_sub(20);
        step(&mut b, 20)?;
        let touching = b.query(Fields::NONE).summary.contacts > 0;
        if was_touching && !touching {
            count += 1;
        }
        if !touching {
            worst = worst.max((energy(&b) - e0).abs() / e0);
        }
        was_touching = touching;
    }
    let w0dt = (K / sphere_mass()).sqrt() * dt;
    t.add(
        "10 bounces with e=1",
        "energy (max rel. change)",
        0.0,
        worst,
        Tol::Abs(w0dt * w0dt),
        true,
    );
    metrics.push(Metric {
        key: "verification/bounces-e1/energy_error".into(),
        packing: 1,
        value: worst,
        floor: 1e-4,
    });

    let dt = 1e-5;
    let mut bed = Bed::new(dt, 0.3, 0.3);
    bed.gravity = [0.0, 0.0, -G];
    let bed = bed.floor().sphere([0.0, 0.0, R], [0.0; 3]);
    let mut b = bed.backend()?;
    step(&mut b, 20_000)?;
    let settled = motion(&b);
    step(&mut b, 50_000)?;
    let later = motion(&b);
    let case = "resting sphere";
    t.add(
        case,
        "static overlap",
        sphere_mass() * G / K,
        R - settled.positions[0][2],
        Tol::Rel(1e-9),
        true,
    );
    let drift = (Vector3::from(later.positions[0]) - Vector3::from(settled.positions[0])).norm();
    t.add(
        case,
        "drift over 0.5 s (m)",
        0.0,
        drift,
        Tol::Abs(1e-15),
        true,
    );
    t.note(
        "Energy and rest",
        format!(
            "With e = 1 only the spring acts; velocity Verlet is symplectic but the force's \
             kink at first touch leaves an energy error of order (w0 dt)^2 = {:.1e} per bounce \
             (dt = 1e-6 s), of either sign: the bound. A sphere released at the contact \
             (damping ratio 0.36) settles within 0.2 s (e^-1000 of the oscillation left); then \
             K_n delta = m g to rounding (1e-9 relative) and it does not move (1e-15 m).",
            w0dt * w0dt
        ),
    );
    Ok(())
}

// ---------------------------------------------------------------------------

fn markdown(t: &Table) -> String {
    let mut s = String::from(
        "Small scenes run in-process (CPU backend, f64, one thread) against the textbook closed \
         forms of `docs/reference/closed-forms.md`. The expected value is always the closed \
         form, from the scene's coefficients; the tolerance of each row follows from the \
         numerics, as said below the table. Rows marked *reported* are not asserted: they show \
         where the model differs from the textbook, and why.\n\n\
         | case | quantity | expected (textbook) | obtained | rel. error | tolerance | verdict |\n\
         |---|---|---|---|---|---|---|\n",
    );
    for r in &t.rows {
        let _ = writeln!(
            s,
            "| {} | {} | {:.6e} | {:.6e} | {} | {} | {} |",
            r.case,
            r.quantity,
            r.expected,
            r.obtained,
            r.error_text(),
            r.tol_text(),
            r.verdict()
        );
    }
    for (group, text) in &t.notes {
        let _ = write!(s, "\n**{group}.** {text}\n");
    }
    s
}

impl Study for Verification {
    fn name(&self) -> &'static str {
        "verification"
    }

    fn cases(&self, _ctx: &Ctx) -> Result<Vec<super::Case>, Failure> {
        Ok(vec![])
    }

    fn analyse(&self, ctx: &Ctx, _runs: &Runs) -> Result<Section, Failure> {
        let mut t = Table::default();
        let mut metrics = Vec::new();
        normal_impacts(&mut t, &mut metrics)?;
        oblique_impacts(&mut t, ctx, &mut metrics)?;
        rolling_law(&mut t, &mut metrics)?;
        inclines(&mut t)?;
        cube_drop(&mut t)?;
        dodecahedra(&mut t)?;
        tumbling(&mut t, &mut metrics)?;
        bounces(&mut t, &mut metrics)?;
        Ok(Section {
            title: "Verification against closed forms".into(),
            body: markdown(&t),
            checks: t.rows.iter().map(Row::check).collect(),
            metrics,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_asserted_verification_check_passes() {
        let ctx = Ctx {
            quick: true,
            report: std::env::temp_dir(),
            work: std::env::temp_dir(),
            jobs: 1,
            packings: 1,
            run: false,
        };
        let section = Verification
            .analyse(&ctx, &Runs::default())
            .unwrap_or_else(|_| panic!("the verification scenes ran"));
        let failed: Vec<String> = section
            .checks
            .iter()
            .filter(|c| c.asserted && !c.passed)
            .map(|c| {
                format!(
                    "{}: expected {}, obtained {}",
                    c.name, c.expected, c.obtained
                )
            })
            .collect();
        assert!(failed.is_empty(), "failed:\n{}", failed.join("\n"));
        assert!(section.checks.len() > 50);
    }
}
