//! Device time per stage, from timestamp queries written inside the step's
//! compute pass wherever the stage changes (wgpu's `TIMESTAMP_QUERY` and
//! `TIMESTAMP_QUERY_INSIDE_PASSES`, requested by [`Gpu::new`] when the
//! adapter has both). Timestamps only record when the device reached a point
//! of the pass: they change no buffer the kernels read, so the results are
//! the same with and without them. Without the features there is no timer
//! and nothing is written.

use crate::device::Gpu;
use crate::encode::{Stage, STEPS_PER_SUBMIT};
use dem_core::StageTimes;

/// The features that stage timing needs.
pub const FEATURES: wgpu::Features =
    wgpu::Features::TIMESTAMP_QUERY.union(wgpu::Features::TIMESTAMP_QUERY_INSIDE_PASSES);

/// Timestamps one submission can hold: at most five stage changes a step
/// (integrate, sinks, neighbours, forces, integrate), a reset's evaluation
/// and the energy sums, and the last.
const CAPACITY: u32 = 5 * STEPS_PER_SUBMIT as u32 + 16;

pub(crate) struct StageTimer {
    queries: wgpu::QuerySet,
    resolved: wgpu::Buffer,
    /// Nanoseconds per timestamp tick.
    period: f64,
    /// The stage that starts at each timestamp written in this submission.
    stages: Vec<Stage>,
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
            stages: Vec::new(),
            totals: [0.0; Stage::COUNT],
        })
    }

    /// A new submission.
    pub(crate) fn begin(&mut self) {
        self.stages.clear();
    }

    /// Before a dispatch of `stage`: a timestamp if the stage changes.
    pub(crate) fn mark(&mut self, pass: &mut wgpu::ComputePass, stage: Stage) {
        if self.stages.last() == Some(&stage) {
            return;
        }
        // Two left: this one and the last (`end`).
        if self.stages.len() as u32 + 2 > CAPACITY {
            return;
        }
        pass.write_timestamp(&self.queries, self.stages.len() as u32);
        self.stages.push(stage);
    }

    /// After the last dispatch.
    pub(crate) fn end(&mut self, pass: &mut wgpu::ComputePass) {
        if !self.stages.is_empty() {
            pass.write_timestamp(&self.queries, self.stages.len() as u32);
        }
    }

    fn written(&self) -> u32 {
        if self.stages.is_empty() {
            0
        } else {
            self.stages.len() as u32 + 1
        }
    }

    /// Copies this submission's timestamps where [`collect`](Self::collect) reads them.
    pub(crate) fn resolve(&self, encoder: &mut wgpu::CommandEncoder) {
        let n = self.written();
        if n > 0 {
            encoder.resolve_query_set(&self.queries, 0..n, &self.resolved, 0);
        }
    }

    /// Adds the last submission's stage times (waits for the device).
    pub(crate) fn collect(&mut self, gpu: &Gpu) {
        let ticks: Vec<u64> = gpu.read(&self.resolved, self.written() as usize);
        for (k, stage) in self.stages.iter().enumerate() {
            let dt = ticks[k + 1].saturating_sub(ticks[k]);
            self.totals[*stage as usize] += dt as f64 * self.period * 1e-9;
        }
        self.stages.clear();
    }

    pub(crate) fn clear(&mut self) {
        self.totals = [0.0; Stage::COUNT];
    }

    /// The stages' totals; `wall` is the host's wall-clock time over the same
    /// submissions, of which what no stage accounts for is `unattributed`.
    pub(crate) fn times(&self, wall: f64) -> StageTimes {
        let [integrate, sinks, neighbours, forces, checks] = self.totals;
        let attributed = self.totals.iter().sum::<f64>();
        StageTimes {
            integrate,
            sinks,
            neighbours,
            forces,
            checks,
            unattributed: (wall - attributed).max(0.0),
        }
    }
}
