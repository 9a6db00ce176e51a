//! Which settings answer which question.

use crate::Precision;
use dem_cpu::DEFAULT_SKIN;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Question {
    /// Two beads head-on: the restitution against the material's e.
    BinaryImpact,
    /// A bead on a plane: the same, the contact a force on a wall feels.
    WallImpact,
    /// A reduced lab hopper of beads: the steady flow rate.
    BeadHopper,
    /// A reduced lab hopper of dodecahedra: the steady flow rate.
    DodecahedronHopper,
}

impl Question {
    pub const ALL: [Question; 4] = [
        Question::BinaryImpact,
        Question::WallImpact,
        Question::BeadHopper,
        Question::DodecahedronHopper,
    ];

    pub fn label(self) -> &'static str {
        match self {
            Question::BinaryImpact => "binary impact restitution",
            Question::WallImpact => "wall impact restitution",
            Question::BeadHopper => "bead hopper flow rate",
            Question::DodecahedronHopper => "dodecahedron hopper flow rate",
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Engine {
    Cpu(Precision),
    /// The GPU backend (f32 always).
    Gpu,
}

impl Engine {
    pub fn label(self) -> &'static str {
        match self {
            Engine::Cpu(Precision::F64) => "cpu f64",
            Engine::Cpu(Precision::F32) => "cpu f32",
            Engine::Gpu => "gpu f32",
        }
    }
}

/// What the scene changes besides the step and the engine.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Variant {
    /// The scene as written (stick-slip; polyhedra by the separating axis).
    AsWritten,
    /// `tangential: CundallStrack(..)` instead of stick-slip.
    CundallStrack,
    /// `polyhedra: Exact` (parry3d's manifolds).
    ExactPolyhedra,
    /// The dodecahedra replaced by spheres of their volume and material.
    EqualSpheres,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Setting {
    pub question: Question,
    /// The series the chart draws it in.
    pub series: &'static str,
    pub dt: f64,
    pub engine: Engine,
    /// Verlet skin, fraction of the diameter.
    pub skin: f64,
    pub variant: Variant,
    /// Fill seed of a hopper (1 for every plotted point).
    pub packing: u32,
    /// One of the question's reference runs.
    pub reference: bool,
}

impl Setting {
    fn new(question: Question, series: &'static str, dt: f64, engine: Engine) -> Self {
        Setting {
            question,
            series,
            dt,
            engine,
            skin: DEFAULT_SKIN,
            variant: Variant::AsWritten,
            packing: 1,
            reference: false,
        }
    }

    /// Packing 1 of every setting is a point; further reference packings
    /// only set the reference and its floor.
    pub fn plotted(&self) -> bool {
        self.packing == 1
    }

    pub fn label(&self) -> String {
        let mut s = format!("{}, dt {:.3e} s", self.engine.label(), self.dt);
        if self.skin != DEFAULT_SKIN {
            s += &format!(", skin {} d", self.skin);
        }
        s += match (self.variant, self.question) {
            (Variant::AsWritten, Question::DodecahedronHopper) => ", separating axis",
            (Variant::AsWritten, _) => "",
            (Variant::CundallStrack, _) => ", Cundall-Strack spring",
            (Variant::ExactPolyhedra, _) => ", exact polyhedra",
            (Variant::EqualSpheres, _) => ", equal-mass spheres",
        };
        if self.packing != 1 {
            s += &format!(", packing {}", self.packing);
        }
        s
    }
}

/// The settings of one invocation, in the order they run.
pub struct Plan {
    /// Time steps, coarsest first; the last is the reference.
    pub steps: Vec<f64>,
    pub bead_count: usize,
    pub dodecahedron_count: usize,
    /// Gate opening, s, and the longest discharge after it, s.
    pub gate: f64,
    pub discharge: f64,
    pub skins: Vec<f64>,
    pub settings: Vec<Setting>,
    /// Reference packings per hopper question.
    pub packings: u32,
}

/// The scene's own step, and one above it that still resolves the contact
/// in more than 5 steps (the load check's limit; the bead pair's t_c is 84 us).
pub const SCENE_STEP: f64 = 1e-5;
const ABOVE: f64 = 1.5e-5;

impl Plan {
    pub fn new(quick: bool, gpu: bool) -> Plan {
        let steps: Vec<f64> = if quick {
            vec![ABOVE, SCENE_STEP, 5e-6]
        } else {
            vec![ABOVE, SCENE_STEP, 5e-6, 2.5e-6, 1.25e-6]
        };
        let finest = *steps.last().expect("steps");
        let skins = vec![0.02, 0.05, 0.1, 0.2, 0.4];
        let packings = 3;
        let mut v = Vec::new();
        let cpu64 = Engine::Cpu(Precision::F64);
        let cpu32 = Engine::Cpu(Precision::F32);
        for q in [Question::BinaryImpact, Question::WallImpact] {
            for &dt in &steps {
                v.push(Setting::new(q, "time step, cpu f64", dt, cpu64));
                v.push(Setting::new(q, "time step, cpu f32", dt, cpu32));
                if gpu {
                    v.push(Setting::new(q, "time step, gpu f32", dt, Engine::Gpu));
                }
            }
        }
        let b = Question::BeadHopper;
        for &dt in &steps {
            let s = Setting::new(b, "time step, cpu f64", dt, cpu64);
            if dt == finest {
                for packing in 1..=packings {
                    v.push(Setting {
                        packing,
                        reference: true,
                        ..s.clone()
                    });
                }
            } else {
                v.push(s);
            }
        }
        for &dt in &steps {
            v.push(Setting::new(b, "time step, cpu f32", dt, cpu32));
        }
        // A software adapter takes minutes over a hopper: the quick form has
        // the GPU's impacts only.
        if gpu && !quick {
            v.push(Setting::new(
                b,
                "time step, gpu f32",
                SCENE_STEP,
                Engine::Gpu,
            ));
        }
        v.push(Setting {
            variant: Variant::CundallStrack,
            ..Setting::new(b, "tangential law", SCENE_STEP, cpu64)
        });
        for &skin in &skins {
            v.push(Setting {
                skin,
                ..Setting::new(b, "neighbour skin", SCENE_STEP, cpu64)
            });
        }
        let d = Question::DodecahedronHopper;
        for packing in 1..=packings {
            v.push(Setting {
                variant: Variant::ExactPolyhedra,
                packing,
                reference: true,
                ..Setting::new(d, "exact polyhedra", SCENE_STEP, cpu64)
            });
        }
        v.push(Setting::new(d, "separating axis", SCENE_STEP, cpu64));
        v.push(Setting {
            variant: Variant::EqualSpheres,
            ..Setting::new(d, "equal-mass spheres", SCENE_STEP, cpu64)
        });
        Plan {
            steps,
            bead_count: if quick { 120 } else { 300 },
            dodecahedron_count: if quick { 20 } else { 100 },
            gate: if quick { 0.3 } else { 0.4 },
            discharge: 1.0,
            skins,
            settings: v,
            packings,
        }
    }
}
