//! Device time per stage, from timestamp queries written inside the step's
//! compute pass wherever the stage changes (wgpu's `TIMESTAMP_QUERY` and
//! `TIMESTAMP_QUERY_INSIDE_PASSES`, requested by [`Gpu::new`] when the
//! adapter has both).
//!
//! Sampled: of the up to 200 steps of a submission, the middle one is timed
//! and counts for all of them (a reset's force evaluation and the energy sums
//! are timed as they are). Timing every step made 400 steps of a 2,000-sphere
//! hopper take 7.2 s instead of 5.1 s on lavapipe (one run each); a few
//! timestamps per submission cost nothing measurable (4.6 s against 4.9 s).
//! The first step of a submission, just after the host's read, runs cold:
//! sampling it overestimated the stages by a fifth. In a one-sphere scene,
//! where a step is mostly dispatch overhead, the sampled stages still summed
//! to 1.9 times the wall time: [`StageTimer::times`] scales them down to it.
//!
//! Timestamps only record when the device reached a point of the pass: they
//! change no buffer the kernels read, so the results are the same with and
//! without them. Without the features there is no timer and nothing is
//! written.

use crate::device::{Gpu, FEATURES};
use crate::stages::Stage;
use dem_core::StageTimes;

/// Timestamps one submission can hold: a reset's force evaluation, one
/// sampled step and the energy sums, each stage change and each pause.
const CAPACITY: u32 = 32;

pub(crate) struct StageTimer {
    queries: wgpu::QuerySet,
    resolved: wgpu::Buffer,
    /// Nanoseconds per timestamp tick.
    period: f64,
    /// At each timestamp written in this submission: the stage that starts
    /// there and how many times its interval counts, or `None` where timing
    /// pauses (between the sampled step and the energy sums).
    marks: Vec<Option<(Stage, f64)>>,
    /// Seconds per stage, in `Stage` order.
    totals: [f64; Stage::COUNT],
}

impl StageTimer {
    /// A timer, if the device was opened with [`FEATURES`].
    pub(crate) fn new(gpu: &Gpu) -> Option<StageTimer> {
        if !gpu.device.features().contains(FEATURES) {
            return None;
        }
        let queries = gpu.device.create_query_set(&wgpu::QuerySetDescriptor {
            label: Some("stage times"),
            ty: wgpu::QueryType::Timestamp,
            count: CAPACITY,
        });
        let resolved = gpu.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("stage times"),
            size: CAPACITY as u64 * wgpu::QUERY_SIZE as u64,
            usage: wgpu::BufferUsages::QUERY_RESOLVE | wgpu::BufferUsages::COPY_SRC,
            mapped_at_creation: false,
        });
        Some(StageTimer {
            queries,
            resolved,
            period: gpu.queue.get_timestamp_period() as f64,
            marks: Vec::new(),
            totals: [0.0; Stage::COUNT],
        })
    }

    /// A new submission.
    pub(crate) fn begin(&mut self) {
        self.marks.clear();
    }

    fn write(&mut self, pass: &mut wgpu::ComputePass, mark: Option<(Stage, f64)>) {
        // One left for the closing pause.
        if self.marks.len() as u32 + 1 >= CAPACITY && mark.is_some() {
            return;
        }
        pass.write_timestamp(&self.queries, self.marks.len() as u32);
        self.marks.push(mark);
    }

    /// Before a dispatch of `stage` whose time counts `weight` times (the
    /// steps a sampled step stands for): a timestamp if the stage changes.
    pub(crate) fn mark(&mut self, pass: &mut wgpu::ComputePass, stage: Stage, weight: f64) {
        if self.marks.last() == Some(&Some((stage, weight))) {
            return;
        }
        self.write(pass, Some((stage, weight)));
    }

    /// After the last timed dispatch for now.
    pub(crate) fn pause(&mut self, pass: &mut wgpu::ComputePass) {
        if matches!(self.marks.last(), Some(Some(_))) {
            self.write(pass, None);
        }
    }

    /// Copies this submission's timestamps where [`collect`](Self::collect) reads them.
    pub(crate) fn resolve(&self, encoder: &mut wgpu::CommandEncoder) {
        let n = self.marks.len() as u32;
        if n > 0 {
            encoder.resolve_query_set(&self.queries, 0..n, &self.resolved, 0);
        }
    }

    /// Adds the last submission's stage times (waits for the device).
    pub(crate) fn collect(&mut self, gpu: &Gpu) {
        let ticks: Vec<u64> = gpu.read(&self.resolved, self.marks.len());
        for (k, mark) in self.marks.iter().enumerate() {
            if let (Some((stage, weight)), Some(next)) = (mark, ticks.get(k + 1)) {
                let dt = next.saturating_sub(ticks[k]);
                self.totals[*stage as usize] += dt as f64 * self.period * 1e-9 * weight;
            }
        }
        self.marks.clear();
    }

    pub(crate) fn clear(&mut self) {
        self.totals = [0.0; Stage::COUNT];
    }

    /// The stages' totals; `wall` is the host's wall-clock time over the same
    /// submissions, of which what no stage accounts for is `unattributed`.
    /// Where the sampled estimate exceeds `wall` (a scene so small that a
    /// step is mostly dispatch overhead, which the timestamps inflate), the
    /// stages are scaled down to it, keeping their proportions.
    pub(crate) fn times(&self, wall: f64) -> StageTimes {
        let attributed = self.totals.iter().sum::<f64>();
        let scale = if attributed > wall && attributed > 0.0 {
            wall / attributed
        } else {
            1.0
        };
        let [integrate, sinks, neighbours, forces, checks] = self.totals.map(|t| t * scale);
        StageTimes {
            integrate,
            sinks,
            neighbours,
            forces,
            checks,
            unattributed: (wall - attributed * scale).max(0.0),
        }
    }
}
