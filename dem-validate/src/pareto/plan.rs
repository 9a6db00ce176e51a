//! Which settings answer which question. A series is a line through its
//! settings in order (the steps, the stiffness factors, the skins...); a
//! setting that appears in several series (the scene as written) is run once.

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

    pub fn is_impact(self) -> bool {
        matches!(self, Question::BinaryImpact | Question::WallImpact)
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

/// What the scene changes besides the step, the engine, the skin and the threads.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Variant {
    /// The scene as written (stick-slip, `Linear`; polyhedra by the separating axis).
    AsWritten,
    /// `tangential: CundallStrack(..)` instead of stick-slip.
    CundallStrack,
    /// `normal: ClampedLinear` (no pull from the dashpot) instead of `Linear`.
    Clamped,
    /// K_n divided by this factor (the step scaled by its root, so that a
    /// contact keeps its number of steps).
    SofterBy(u32),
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
    /// CPU threads of each run.
    pub threads: usize,
    /// The question's reference setting.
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
            threads: 1,
            reference: false,
        }
    }

    /// The same run whatever the series it is drawn in.
    pub fn same_run(&self, o: &Setting) -> bool {
        self.question == o.question
            && self.dt == o.dt
            && self.engine == o.engine
            && self.skin == o.skin
            && self.variant == o.variant
            && self.threads == o.threads
    }

    pub fn label(&self) -> String {
        let mut s = format!("{}, dt {:.3e} s", self.engine.label(), self.dt);
        if self.skin != DEFAULT_SKIN {
            s += &format!(", skin {} d", self.skin);
        }
        if self.threads != 1 {
            s += &format!(", {} threads", self.threads);
        }
        s += &match (self.variant, self.question) {
            (Variant::AsWritten, Question::DodecahedronHopper) => ", separating axis".into(),
            (Variant::AsWritten, _) => String::new(),
            (Variant::CundallStrack, _) => ", Cundall-Strack spring".into(),
            (Variant::Clamped, _) => ", ClampedLinear".into(),
            (Variant::SofterBy(f), _) => format!(", K_n / {f}"),
            (Variant::ExactPolyhedra, _) => ", exact polyhedra".into(),
            (Variant::EqualSpheres, _) => ", equal-mass spheres".into(),
        };
        s
    }

    /// The few characters the chart writes beside the point: what the series varies.
    pub fn tag(&self) -> String {
        match self.series {
            SKIN => format!("{} d", self.skin),
            THREADS => format!("{} thr", self.threads),
            TANGENTIAL => match self.variant {
                Variant::CundallStrack => "spring".into(),
                _ => "stick-slip".into(),
            },
            NORMAL => match self.variant {
                Variant::Clamped => "clamped".into(),
                _ => "linear".into(),
            },
            STIFFNESS => match self.variant {
                Variant::SofterBy(f) => format!("K/{f}"),
                _ => "K".into(),
            },
            SHAPES => match self.variant {
                Variant::ExactPolyhedra => "exact".into(),
                Variant::EqualSpheres => "spheres".into(),
                _ => "SAT".into(),
            },
            _ => format!("{:.3e}", self.dt)
                .replace(".000e", "e")
                .replace(".500e", ".5e"),
        }
    }
}

const SKIN: &str = "neighbour skin";
const THREADS: &str = "threads";
const TANGENTIAL: &str = "tangential law";
const NORMAL: &str = "normal law";
const STIFFNESS: &str = "stiffness reduction";
const SHAPES: &str = "shape model";

/// The settings of one invocation, in the order they run.
pub struct Plan {
    /// The impacts' time steps, coarsest first.
    pub impact_steps: Vec<f64>,
    /// The hoppers' time steps, coarsest first; the last is the reference.
    pub steps: Vec<f64>,
    /// Phases of first touch per impact, uniform in one step.
    pub phases: u32,
    /// Packings (fill seeds 1..=packings) of every hopper setting.
    pub packings: u32,
    pub bead_count: usize,
    pub dodecahedron_count: usize,
    /// Gate opening, s, and the longest discharge after it, s.
    pub gate: f64,
    pub discharge: f64,
    pub skins: Vec<f64>,
    pub softer: Vec<u32>,
    pub settings: Vec<Setting>,
}

/// The scene's own step, and one above it that still resolves the contact
/// in more than 5 steps (the load check's limit; the bead pair's t_c is 84 us).
pub const SCENE_STEP: f64 = 1e-5;
const ABOVE: f64 = 1.5e-5;

impl Plan {
    pub fn new(quick: bool, gpu: bool, gpu_hopper: bool) -> Plan {
        let impact_steps: Vec<f64> = if quick {
            vec![ABOVE, SCENE_STEP, 5e-6]
        } else {
            vec![ABOVE, SCENE_STEP, 5e-6, 2.5e-6, 1.25e-6]
        };
        let steps: Vec<f64> = if quick {
            vec![ABOVE, SCENE_STEP, 5e-6]
        } else {
            vec![ABOVE, SCENE_STEP, 5e-6, 2.5e-6]
        };
        let mut plan = Plan {
            impact_steps,
            steps,
            // An even grid's mean converges as 1 / phases (the error jumps
            // with a step more or less in contact): 16 were off by up to 20 %.
            phases: if quick { 256 } else { 1024 },
            packings: if quick { 2 } else { 8 },
            bead_count: if quick { 120 } else { 300 },
            dodecahedron_count: if quick { 20 } else { 100 },
            gate: if quick { 0.3 } else { 0.4 },
            discharge: 1.0,
            skins: vec![0.02, 0.05, DEFAULT_SKIN, 0.2, 0.4],
            softer: vec![10, 100, 1000],
            settings: Vec::new(),
        };
        plan.settings = plan.impacts(gpu);
        plan.settings.extend(plan.beads(gpu_hopper && !quick));
        plan.settings.extend(plan.dodecahedra());
        plan
    }

    fn impacts(&self, gpu: bool) -> Vec<Setting> {
        let mut v = Vec::new();
        for q in [Question::BinaryImpact, Question::WallImpact] {
            for &dt in &self.impact_steps {
                v.push(Setting::new(q, "time step, cpu f64", dt, CPU64));
                v.push(Setting::new(q, "time step, cpu f32", dt, CPU32));
                if gpu {
                    v.push(Setting::new(q, "time step, gpu f32", dt, Engine::Gpu));
                }
            }
        }
        v
    }

    fn beads(&self, gpu: bool) -> Vec<Setting> {
        let b = Question::BeadHopper;
        let finest = *self.steps.last().expect("steps");
        let mut v: Vec<Setting> = self
            .steps
            .iter()
            .map(|&dt| Setting {
                reference: dt == finest,
                ..Setting::new(b, "time step, cpu f64", dt, CPU64)
            })
            .collect();
        // f32 where it is cheap: the coarse steps the question is about.
        for &dt in self.steps.iter().take(3) {
            v.push(Setting::new(b, "time step, cpu f32", dt, CPU32));
        }
        if gpu {
            v.push(Setting::new(
                b,
                "time step, gpu f32",
                SCENE_STEP,
                Engine::Gpu,
            ));
        }
        let at_scene = |series| Setting::new(b, series, SCENE_STEP, CPU64);
        let with = |series, variant| Setting {
            variant,
            ..at_scene(series)
        };
        v.push(at_scene(TANGENTIAL));
        v.push(with(TANGENTIAL, Variant::CundallStrack));
        v.push(at_scene(NORMAL));
        v.push(with(NORMAL, Variant::Clamped));
        v.push(at_scene(STIFFNESS));
        for &f in &self.softer {
            v.push(Setting {
                dt: SCENE_STEP * f64::from(f).sqrt(),
                ..with(STIFFNESS, Variant::SofterBy(f))
            });
        }
        for &skin in &self.skins {
            v.push(Setting {
                skin,
                ..at_scene(SKIN)
            });
        }
        for threads in [1, 2] {
            v.push(Setting {
                threads,
                ..at_scene(THREADS)
            });
        }
        v
    }

    fn dodecahedra(&self) -> Vec<Setting> {
        let d = Question::DodecahedronHopper;
        let s = Setting::new(d, SHAPES, SCENE_STEP, CPU64);
        vec![
            Setting {
                variant: Variant::ExactPolyhedra,
                reference: true,
                ..s.clone()
            },
            s.clone(),
            Setting {
                variant: Variant::EqualSpheres,
                ..s
            },
        ]
    }
}

const CPU64: Engine = Engine::Cpu(Precision::F64);
const CPU32: Engine = Engine::Cpu(Precision::F32);
