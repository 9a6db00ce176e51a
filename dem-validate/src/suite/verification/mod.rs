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

mod bodies;
mod impacts;

use bodies::*;
use impacts::*;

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

// ---------------------------------------------------------------------------
// Oblique impacts.

// ---------------------------------------------------------------------------
// Friction on a plane.

// ---------------------------------------------------------------------------
// Polyhedra.

// ---------------------------------------------------------------------------
// Energy and rest.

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
