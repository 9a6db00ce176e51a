//! `run --checkpoint-every S` and `run --resume DIR`: what the command keeps
//! in a checkpoint beside the backend's saved run (dem_core::checkpoint), and
//! how a resume rebuilds the run from it: the scene from the checkpoint's own
//! text, checked against the fingerprint of the model it built then, the
//! backend of the same kind, and the output files cut back to their lengths
//! at the checkpoint.

use super::outputs::Lengths;
use super::vtk::VtkProgress;
use crate::{BackendChoice, Failure, Precision};
use dem_core::checkpoint::{self, Checkpoint};
use dem_core::scene::WallLoadOutput;
use dem_core::{Model, Saved, StageTimes};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The settings a resumed run must keep to continue to the same bits.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Settings {
    /// The backend's kind (`Backend::kind`): "cpu-f64", "cpu-f32", "gpu-f32".
    pub kind: String,
    /// The precision asked for, if any (the plan says why it was chosen).
    pub precision: Option<Precision>,
    pub skin: f64,
    pub pairs_once: Option<bool>,
    pub trace: bool,
    pub until: Option<f64>,
    pub checkpoint_every: Option<f64>,
    /// The interval of the VTK frames (`--vtk` or the scene's `output.vtk`), s.
    pub vtk: Option<f64>,
    /// The wall loads written (`--wall-loads` or the scene's `output.wall_loads`).
    pub wall_loads: Option<WallLoadOutput>,
    /// The coarse-grained fields written (`--fields` or the scene's `output.fields`).
    #[serde(default)]
    pub fields: Option<dem_core::scene::FieldOutput>,
}

impl Settings {
    /// The backend and precision that open a backend of this kind.
    pub fn backend(&self) -> Option<(BackendChoice, Option<Precision>)> {
        match self.kind.as_str() {
            "cpu-f64" => Some((BackendChoice::Cpu, Some(Precision::F64))),
            "cpu-f32" => Some((BackendChoice::Cpu, Some(Precision::F32))),
            "gpu-f32" => Some((BackendChoice::Gpu, self.precision)),
            _ => None,
        }
    }
}

/// The command's own state at a checkpoint.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Progress {
    pub settings: Settings,
    pub lengths: Lengths,
    pub kinetic_energy_at_gate: Option<f64>,
    /// Run warnings already printed.
    pub warned: usize,
    /// Since when the still-watch has seen nothing move.
    pub still_since: Option<f64>,
    /// Wall-clock seconds of the run before this checkpoint, and each stage's.
    pub wall_time_s: f64,
    pub stage_seconds: StageTimes,
    /// The VTK frames written and their tags (`--vtk`).
    pub vtk: Option<VtkProgress>,
    /// Whether the run has warned of discharges before the gate opened.
    #[serde(default)]
    pub warned_early: bool,
}

/// What a scene is and where it was read: kept in each checkpoint.
#[derive(Clone, Debug)]
pub struct SceneOrigin {
    pub text: String,
    /// The file as a path that still resolves from another folder (its shape
    /// files are found beside it), or the embedded scene's name.
    pub file: String,
    pub source: String,
    pub fingerprint: u64,
}

/// Writes the run's checkpoint into `out`.
pub fn write(
    out: &Path,
    origin: &SceneOrigin,
    saved: Saved,
    progress: Progress,
) -> Result<u64, Failure> {
    let c = Checkpoint {
        scene_text: origin.text.clone(),
        scene_file: origin.file.clone(),
        fingerprint: origin.fingerprint,
        saved,
        driver: (origin.source.clone(), progress),
    };
    checkpoint::write(out, &c).map_err(|e| {
        Failure::Stopped(format!(
            "{}: the checkpoint cannot be written: {e}\n  the one before it, if any, is kept \
             (checkpoint.dem or checkpoint.prev.dem); fix: free disk space or choose another \
             --out folder, then resume with --resume {}",
            out.display(),
            out.display()
        ))
    })
}

/// A run to resume: its scene rebuilt and checked, the saved run, and the
/// command's state.
pub struct Resumed {
    pub out: PathBuf,
    pub model: Model,
    pub origin: SceneOrigin,
    pub saved: Saved,
    pub progress: Progress,
    pub from: PathBuf,
}

/// Reads the checkpoint in `path` (a run folder or a checkpoint file).
pub fn load(path: &Path) -> Result<Resumed, Failure> {
    // The library's messages in the command's terms: the flag that writes checkpoints.
    let flag = |mut e: dem_core::error::SceneError| {
        if e.fix.contains("checkpoint") {
            e.fix = e
                .fix
                .replace(
                    "by `checkpoint::write`",
                    "by dem-validate run --checkpoint-every",
                )
                .replace(
                    "a run that saved checkpoints",
                    "a run started with --checkpoint-every, or one stopped by Ctrl-C or SIGTERM \
                     (each writes a final checkpoint)",
                );
        }
        e
    };
    let from = checkpoint::locate(path).map_err(flag)?;
    let c: Checkpoint<(String, Progress)> = checkpoint::read(&from).map_err(flag)?;
    let (source, progress) = c.driver.clone();
    let model = Model::parse(&c.scene_text, &c.scene_file).map_err(|e| {
        Failure::BadInput(format!(
            "{}: the scene it holds no longer builds: {e}",
            from.display()
        ))
    })?;
    checkpoint::check_model(&c, &model, &from)?;
    if progress.settings.backend().is_none() {
        return Err(Failure::BadInput(format!(
            "{}: was written by a backend of kind '{}', which this build does not have\n  fix: \
             resume it with the build that wrote it",
            from.display(),
            progress.settings.kind
        )));
    }
    let out = match from.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    Ok(Resumed {
        out,
        model,
        origin: SceneOrigin {
            text: c.scene_text,
            file: c.scene_file,
            source,
            fingerprint: c.fingerprint,
        },
        saved: c.saved,
        progress,
        from,
    })
}
