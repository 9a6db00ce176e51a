//! Scene runs of the suite: each case is a scene written into its own folder
//! and run there by `dem-validate run` (trajectories on), so a case's files are
//! those of any run. A folder whose scene is unchanged and whose summary is
//! written is a finished case and is kept; the rest run in parallel, the
//! costliest first, one thread each.

use super::Ctx;
use crate::run::{self, EventRow, RunArgs, TraceRow};
use crate::{BackendChoice, Failure, Precision};
use dem_core::scene::Scene;
use dem_core::Discharge;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::Instant;

/// One scene run the suite needs.
pub struct Case {
    /// Folder under the work folder, e.g. "hopper/dodecahedra-60-p1".
    pub name: String,
    pub scene: Scene,
    /// Where the scene comes from, for the report: a file and what was changed.
    pub origin: String,
    /// Cases run round by round, e.g. a study's first packing of every case before
    /// any second one, so that an interrupted suite has a complete first pass.
    pub round: u32,
    /// Particle-steps (times a shape's relative cost): within a round the longest
    /// runs start first.
    pub cost: f64,
}

/// A case's results on disk.
pub struct Finished {
    pub name: String,
    pub dir: PathBuf,
    pub origin: String,
    /// The run's summary.json.
    pub summary: serde_json::Value,
    pub wall_s: f64,
}

pub type Runs = BTreeMap<String, Finished>;

impl Finished {
    pub fn status(&self) -> &str {
        self.summary["status"].as_str().unwrap_or("unknown")
    }

    pub fn number(&self, path: &[&str]) -> Option<f64> {
        let mut v = &self.summary;
        for k in path {
            v = &v[*k];
        }
        v.as_f64()
    }

    /// The discharges (time, id, mass), in order.
    pub fn discharges(&self) -> Result<Vec<Discharge>, Failure> {
        let rows: Vec<EventRow> = read_rows(&self.dir.join("discharge_events.csv"))?;
        Ok(rows
            .into_iter()
            .map(|r| Discharge {
                time: r.time_s,
                id: r.id,
                mass: r.mass_kg,
            })
            .collect())
    }

    /// The particles' positions at each trace time.
    pub fn snapshots(&self) -> Result<Vec<Snapshot>, Failure> {
        let rows: Vec<TraceRow> = read_rows(&self.dir.join("trace.csv"))?;
        let mut out: Vec<Snapshot> = Vec::new();
        for r in rows {
            let (p, v) = ([r.x, r.y, r.z], [r.vx, r.vy, r.vz]);
            match out.last_mut() {
                Some(s) if s.time == r.time_s => {
                    s.ids.push(r.id);
                    s.positions.push(p);
                    s.velocities.push(v);
                }
                _ => out.push(Snapshot {
                    time: r.time_s,
                    ids: vec![r.id],
                    positions: vec![p],
                    velocities: vec![v],
                }),
            }
        }
        Ok(out)
    }
}

/// Every particle's position and velocity at one time.
pub struct Snapshot {
    pub time: f64,
    pub ids: Vec<u32>,
    pub positions: Vec<[f64; 3]>,
    pub velocities: Vec<[f64; 3]>,
}

/// A case's file as typed rows; a damaged one says how to get it again.
fn read_rows<T: serde::de::DeserializeOwned>(path: &Path) -> Result<Vec<T>, Failure> {
    crate::rows::read(path).map_err(|e| {
        Failure::Stopped(format!(
            "{e}\n  fix: delete {} and run the suite again",
            path.parent().unwrap_or(path).display()
        ))
    })
}

fn scene_text(scene: &Scene) -> String {
    ron::ser::to_string_pretty(scene, ron::ser::PrettyConfig::default())
        .expect("a scene serialises")
}

fn load(dir: &Path, case: &Case) -> Option<Finished> {
    let text = std::fs::read_to_string(dir.join("summary.json")).ok()?;
    let summary: serde_json::Value = serde_json::from_str(&text).ok()?;
    Some(Finished {
        name: case.name.clone(),
        dir: dir.to_path_buf(),
        origin: case.origin.clone(),
        wall_s: summary["wall_time_s"].as_f64().unwrap_or(0.0),
        summary,
    })
}

/// Runs the cases not yet finished and returns all of them.
pub fn run_all(ctx: &Ctx, mut cases: Vec<Case>) -> Result<Runs, Failure> {
    let mut runs = Runs::new();
    let mut todo = Vec::new();
    for case in cases.drain(..) {
        let dir = ctx.work.join(&case.name);
        let text = scene_text(&case.scene);
        // Read back through today's format, so that a field added since (with its
        // default) does not make a finished case look changed.
        let same = std::fs::read_to_string(dir.join("scene.ron"))
            .ok()
            .and_then(|t| Scene::from_ron(&t, "").ok())
            .is_some_and(|s| scene_text(&s) == text);
        match load(&dir, &case).filter(|_| same) {
            Some(done) => {
                runs.insert(case.name.clone(), done);
            }
            None if !ctx.run => {}
            None => {
                std::fs::create_dir_all(&dir).map_err(|e| crate::io_failure(&dir, e))?;
                let _ = std::fs::remove_file(dir.join("summary.json"));
                let path = dir.join("scene.ron");
                std::fs::write(&path, text).map_err(|e| crate::io_failure(&path, e))?;
                todo.push((case, dir));
            }
        }
    }
    if todo.is_empty() {
        return Ok(runs);
    }
    todo.sort_by(|a, b| {
        a.0.round
            .cmp(&b.0.round)
            .then(b.0.cost.total_cmp(&a.0.cost))
    });
    eprintln!(
        "suite: {} finished case(s) kept, {} to run, {} at once",
        runs.len(),
        todo.len(),
        ctx.jobs
    );
    let next = AtomicUsize::new(0);
    let results = Mutex::new(Vec::new());
    let started = Instant::now();
    std::thread::scope(|s| {
        for _ in 0..ctx.jobs.min(todo.len()) {
            s.spawn(|| loop {
                let k = next.fetch_add(1, Ordering::Relaxed);
                let Some((case, dir)) = todo.get(k) else {
                    break;
                };
                if run::interrupted() {
                    break;
                }
                let t0 = Instant::now();
                let outcome = run_one(dir);
                eprintln!(
                    "suite: [{}/{}] {} {} in {:.0} s ({:.0} s since start)",
                    k + 1,
                    todo.len(),
                    case.name,
                    match &outcome {
                        Ok(()) => "finished".to_string(),
                        Err(Failure::Stopped(_)) => "stopped (see its summary.json)".into(),
                        Err(Failure::BadInput(m)) => format!("refused: {m}"),
                        Err(Failure::Interrupted(_)) => "interrupted".into(),
                    },
                    t0.elapsed().as_secs_f64(),
                    started.elapsed().as_secs_f64()
                );
                results.lock().expect("no panics").push((k, outcome));
            });
        }
    });
    for (k, outcome) in results.into_inner().expect("no panics") {
        let (case, dir) = &todo[k];
        match outcome {
            Err(Failure::BadInput(m)) => {
                return Err(Failure::BadInput(format!("suite case {}: {m}", case.name)))
            }
            // Not finished: the case runs again next time.
            Err(Failure::Interrupted(_)) => {
                let _ = std::fs::remove_file(dir.join("summary.json"));
                continue;
            }
            _ => {}
        }
        // A run that stopped still wrote its summary, which says why.
        let done = load(dir, case).ok_or_else(|| {
            Failure::Stopped(format!(
                "suite case {}: no summary.json in {}",
                case.name,
                dir.display()
            ))
        })?;
        runs.insert(case.name.clone(), done);
    }
    if run::interrupted() {
        return Err(Failure::Interrupted(
            "suite interrupted: the finished cases are kept; run it again to do the rest".into(),
        ));
    }
    Ok(runs)
}

fn run_one(dir: &Path) -> Result<(), Failure> {
    run::run(RunArgs {
        scene: Some(dir.join("scene.ron")),
        out: Some(dir.to_path_buf()),
        until: None,
        threads: 1,
        backend: BackendChoice::Cpu,
        precision: Some(Precision::F64),
        force_pass: Default::default(),
        trace: true,
        skin: dem_cpu::DEFAULT_SKIN,
        checkpoint_every: None,
        vtk: None,
        wall_loads: None,
        fields: None,
        resume: None,
        quiet: true,
        log_every: None,
        print_summary: false,
    })
}
