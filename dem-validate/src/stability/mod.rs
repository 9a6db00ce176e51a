//! `stability`: the stability map (docs/validation/STABILITY.md). For each
//! integrator, precision and shape, the step swept from far below to beyond
//! the critical step, and what each question measures there: one file per
//! question (the tangential laws' two in `tangent.rs`), `report/` writes the
//! page and its charts.

mod bed;
mod bounce;
mod degenerate;
mod hopper;
mod impact;
mod poured;
mod report;
mod rest;
mod scenes;
mod stiffness;
mod tangent;
mod tunnel;

use crate::Failure;
use clap::Args;
use dem_core::scene::Integrator;
use dem_core::{Backend, Model, RunError};
use dem_cpu::{CpuBackend, CpuOptions};
use std::path::PathBuf;
use std::sync::Mutex;

#[derive(Args)]
pub struct StabilityArgs {
    /// The reduced map (fewer steps, no hopper): well under a minute; what CI runs.
    #[arg(long)]
    pub quick: bool,
    /// Where STABILITY.md and its charts go.
    #[arg(long, default_value = "docs/validation")]
    pub out: PathBuf,
    /// Cases run at once (one thread each); 0 takes one per core.
    #[arg(long, default_value_t = 0)]
    pub jobs: usize,
}

/// An integrator in a precision: one curve of the map.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Method {
    pub integrator: Integrator,
    pub f32: bool,
}

impl Method {
    pub const ALL: [Method; 4] = [
        Method::new(Integrator::VelocityVerlet, false),
        Method::new(Integrator::SymplecticEuler, false),
        Method::new(Integrator::VelocityVerlet, true),
        Method::new(Integrator::SymplecticEuler, true),
    ];
    const fn new(integrator: Integrator, f32: bool) -> Self {
        Method { integrator, f32 }
    }
    pub fn label(self) -> String {
        let name = match self.integrator {
            Integrator::VelocityVerlet => "Verlet",
            Integrator::SymplecticEuler => "symplectic Euler",
        };
        format!("{name}, {}", if self.f32 { "f32" } else { "f64" })
    }
    /// The CPU backend in this precision, one thread (the map runs cases in parallel).
    pub fn open(self, model: &Model) -> Result<Box<dyn Backend>, String> {
        let options = CpuOptions {
            threads: 1,
            ..Default::default()
        };
        let b: Box<dyn Backend> = if self.f32 {
            Box::new(CpuBackend::<f32>::new(model, options).map_err(|e| e.to_string())?)
        } else {
            Box::new(CpuBackend::<f64>::new(model, options).map_err(|e| e.to_string())?)
        };
        Ok(b)
    }
}

/// How a case broke down, if it did.
#[derive(Clone, Debug, PartialEq)]
pub enum Outcome {
    Fine,
    /// A non-finite state, the overlap guard or the speed guard (the run's `RunError`).
    BlowUp(String),
    /// The energy guard, or a measured rise of the energy.
    EnergyGain,
    /// Through a wall (measured, or the domain guard: out of the walls' box).
    Tunnelled,
    /// A polyhedron at rest that rocks, creeps or spins up.
    Rocking,
}

impl Outcome {
    pub fn label(&self) -> &'static str {
        match self {
            Outcome::Fine => "",
            Outcome::BlowUp(_) => "blow-up",
            Outcome::EnergyGain => "energy gain",
            Outcome::Tunnelled => "tunnelled",
            Outcome::Rocking => "rocks",
        }
    }
    /// A stopped run, classified by what stopped it.
    pub fn of_error(e: &RunError) -> Outcome {
        // The guards' messages (dem-core error.rs) first: theirs mention energy too.
        if e.problem.contains("left the domain") {
            Outcome::Tunnelled
        } else if e.problem.contains(" moves at ") {
            Outcome::BlowUp("speed guard".into())
        } else if e.problem.contains("energy") {
            Outcome::EnergyGain
        } else if e.problem.contains("overlap") {
            Outcome::BlowUp("overlap guard".into())
        } else {
            Outcome::BlowUp("non-finite".into())
        }
    }
}

/// The map's studies that are not a sweep of rows: each its own table.
pub struct Studies {
    pub contacts: Vec<degenerate::Degenerate>,
    pub beds: Vec<bed::Critical>,
    pub softened: Vec<stiffness::Softened>,
    pub springs: Vec<tangent::SpringLimit>,
    pub chatters: Vec<tangent::Chatter>,
}

impl Studies {
    fn run(quick: bool) -> Studies {
        let contacts = degenerate::study();
        eprintln!("dense beds: bisecting the critical step");
        let beds = bed::study(quick);
        let softened = if quick {
            Vec::new()
        } else {
            eprintln!("stiffness reduction: the small hopper at K_n / f");
            stiffness::study()
        };
        eprintln!("tangential laws: the spring's critical step, stick-slip at rest");
        Studies {
            contacts,
            beds,
            softened,
            springs: tangent::springs(quick),
            chatters: tangent::chatters(quick),
        }
    }
}

/// One measured point of the map.
#[derive(Clone, Debug)]
pub struct Row {
    pub question: &'static str,
    pub body: scenes::Body,
    pub method: Method,
    /// dt / t_c.
    pub ratio: f64,
    /// The question's figure (an error, a speed, a ratio); NaN where the run stopped.
    pub value: f64,
    pub outcome: Outcome,
    /// What else the table shows (the rest state's creep and turn).
    pub note: String,
}

impl Row {
    /// A point not yet measured: no value, no breakdown.
    pub fn new(question: &'static str, body: scenes::Body, method: Method, ratio: f64) -> Row {
        Row {
            question,
            body,
            method,
            ratio,
            value: f64::NAN,
            outcome: Outcome::Fine,
            note: String::new(),
        }
    }
}

/// The step ratios dt / t_c of the full map: log-spaced 0.005 .. 1.5.
pub fn ratios(quick: bool) -> Vec<f64> {
    if quick {
        vec![0.01, 0.04, 0.16, 0.5, 0.8]
    } else {
        let (lo, hi, n) = (0.005f64, 1.5f64, 10);
        (0..n)
            .map(|k| lo * (hi / lo).powf(k as f64 / (n - 1) as f64))
            .collect()
    }
}

type Job = Box<dyn FnOnce() -> Vec<Row> + Send>;

/// Runs the jobs on `threads` threads, each taking the next job when it is done.
fn run_jobs(jobs: Vec<Job>, threads: usize) -> Vec<Row> {
    let total = jobs.len();
    let queue = Mutex::new(jobs.into_iter().rev().collect::<Vec<Job>>());
    let rows = Mutex::new(Vec::new());
    let done = Mutex::new(0usize);
    std::thread::scope(|s| {
        for _ in 0..threads.max(1) {
            s.spawn(|| loop {
                let Some(job) = queue.lock().unwrap().pop() else {
                    return;
                };
                let out = job();
                rows.lock().unwrap().extend(out);
                let mut d = done.lock().unwrap();
                *d += 1;
                eprint!("\r{} / {total} cases", *d);
            });
        }
    });
    eprintln!();
    rows.into_inner().unwrap()
}

pub fn stability(args: StabilityArgs) -> Result<(), Failure> {
    let threads = if args.jobs == 0 {
        std::thread::available_parallelism().map_or(1, |n| n.get())
    } else {
        args.jobs
    };
    let started = std::time::Instant::now();
    let ratios = ratios(args.quick);
    let mut jobs: Vec<Job> = Vec::new();
    jobs.extend(impact::jobs(&ratios, args.quick));
    jobs.extend(bounce::jobs(&ratios, args.quick));
    jobs.extend(rest::jobs(&ratios, args.quick));
    jobs.extend(tunnel::jobs(&ratios, args.quick));
    if !args.quick {
        jobs.extend(hopper::jobs());
    }
    let mut rows = run_jobs(jobs, threads);
    rows.sort_by(|a, b| {
        (a.question, a.body.label(), a.method.label())
            .cmp(&(b.question, b.body.label(), b.method.label()))
            .then(a.ratio.total_cmp(&b.ratio))
    });
    let studies = Studies::run(args.quick);
    std::fs::create_dir_all(&args.out)
        .map_err(|e| Failure::BadInput(format!("{}: {e}", args.out.display())))?;
    report::write(
        &args.out,
        &rows,
        &studies,
        args.quick,
        started.elapsed().as_secs_f64(),
    )
    .map_err(|e| Failure::BadInput(format!("writing the map into {}: {e}", args.out.display())))
}
