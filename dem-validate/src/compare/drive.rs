//! Driving a run of `compare`: the backends it opens (reference and candidate),
//! the plan of a run (sampling, force snapshots, the densest moment) and what a
//! run leaves ([`RunLog`]).

use dem_core::{Backend, Discharge, Fields, Model, State, Summary};
use dem_cpu::{CpuBackend, CpuOptions};
use std::time::Instant;

use super::Candidate;
use crate::{backends, Failure};

/// Opens the backends of a compare: the reference (the CPU in f64) and the candidate.
pub(super) struct Engines {
    pub(super) candidate_kind: Candidate,
    pub(super) options: CpuOptions,
}

impl Engines {
    pub(super) fn reference(&self, model: &Model) -> Result<Box<dyn Backend>, Failure> {
        Ok(Box::new(CpuBackend::<f64>::new(model, self.options)?))
    }

    pub(super) fn candidate(&self, model: &Model) -> Result<Box<dyn Backend>, Failure> {
        match self.candidate_kind {
            Candidate::CpuF32 => Ok(Box::new(CpuBackend::<f32>::new(model, self.options)?)),
            Candidate::Gpu => {
                let gpu = backends::gpu_for("--candidate gpu", "--candidate cpu-f32")?;
                Ok(Box::new(dem_gpu::GpuBackend::new(model, gpu)?))
            }
        }
    }
}

pub(super) struct Plan {
    /// Sample every this many steps (also the densest-moment search).
    pub(super) every: u64,
    /// Keep every sample's motion (trajectory check).
    pub(super) keep_samples: bool,
    /// Fixed snapshots (label, step) of the motion.
    pub(super) snapshots: Vec<(String, u64)>,
    /// Track the sample with the most contacts up to this step.
    pub(super) densest_until: Option<u64>,
}

#[derive(Default)]
pub(super) struct RunLog {
    pub(super) samples: Vec<State>,
    pub(super) snapshots: Vec<(String, State)>,
    pub(super) discharges: Vec<Discharge>,
    pub(super) end: Summary,
    pub(super) stopped: Option<String>,
    pub(super) wall_time_s: f64,
}

pub(super) fn total_steps(model: &Model) -> u64 {
    (model.end_time / model.time_step).round() as u64
}

pub(super) fn drive(backend: &mut dyn Backend, model: &Model, plan: &Plan) -> RunLog {
    let started = Instant::now();
    let total = total_steps(model);
    let mut log = RunLog {
        samples: Vec::new(),
        snapshots: Vec::new(),
        discharges: Vec::new(),
        end: Summary::default(),
        stopped: None,
        wall_time_s: 0.0,
    };
    let mut densest: Option<State> = None;
    let mut step = 0u64;
    loop {
        let sample_due = step.is_multiple_of(plan.every) || step == total;
        if sample_due && plan.keep_samples {
            log.samples.push(backend.query(Fields::MOTION));
        }
        for (label, s) in &plan.snapshots {
            if *s == step {
                log.snapshots
                    .push((label.clone(), backend.query(Fields::MOTION)));
            }
        }
        if let Some(until) = plan.densest_until {
            if sample_due && step <= until {
                let c = backend.query(Fields::NONE).summary.contacts;
                if densest.as_ref().is_none_or(|d| c > d.summary.contacts) {
                    densest = Some(backend.query(Fields::MOTION));
                }
            }
        }
        if step >= total {
            break;
        }
        let mut next = ((step / plan.every + 1) * plan.every).min(total);
        for (_, s) in &plan.snapshots {
            if *s > step && *s < next {
                next = *s;
            }
        }
        if let Err(e) = backend.step(next - step) {
            log.stopped = Some(e.to_string());
            break;
        }
        step = backend.query(Fields::NONE).summary.steps;
    }
    if let Some(d) = densest {
        let label = format!("most contacts ({})", d.summary.contacts);
        log.snapshots.push((label, d));
    }
    log.snapshots
        .sort_by(|a, b| a.1.summary.time.total_cmp(&b.1.summary.time));
    log.snapshots
        .dedup_by(|a, b| a.1.summary.steps == b.1.summary.steps);
    log.discharges = backend.discharges();
    log.end = backend.query(Fields::NONE).summary;
    log.wall_time_s = started.elapsed().as_secs_f64();
    log
}

/// The fixed force snapshots (label, step) of the reference run: t = 0, the gate
/// opening, mid-discharge (the middle, without a gate) and the end; `quick`:
/// mid-discharge (or the middle) only. The densest moment is added by the run.
pub(super) fn force_snapshots(
    total: u64,
    gate_step: Option<u64>,
    quick: bool,
) -> Vec<(String, u64)> {
    let mut snaps = Vec::new();
    if !quick {
        snaps.push(("start".to_string(), 0));
    }
    match gate_step {
        Some(g) => {
            if !quick {
                snaps.push(("gate opening".into(), g));
            }
            if g < total {
                snaps.push(("mid-discharge".into(), (g + total) / 2));
            }
        }
        None => snaps.push(("middle".into(), total / 2)),
    }
    if !quick {
        snaps.push(("end".into(), total));
    }
    snaps
}
