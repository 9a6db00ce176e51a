//! When the run loop stops to write: each output's cadence (cadence.rs), the
//! wall loads' averaging windows, the gate's step and the chunks that keep
//! Ctrl-C answered. Every stop is a pure function of the step number, so that
//! a resumed run steps over the same spans as one that never stopped (a GPU
//! run's warnings depend on them).

use super::cadence::Cadence;
use super::loads::LoadPlan;

/// The run's cadences, by step.
pub struct Schedule {
    pub total: u64,
    pub output: Cadence,
    pub trace: Option<Cadence>,
    pub vtk: Option<Cadence>,
    pub fields: Option<Cadence>,
    pub loads: Option<LoadPlan>,
    pub checkpoint: Option<Cadence>,
    pub gate: Option<u64>,
}

impl Schedule {
    /// The next step to stop at after `step`, at most `chunk` steps on (a
    /// multiple of `chunk` counted from step 0).
    pub fn next_stop(&self, step: u64, chunk: u64) -> u64 {
        let mut next = self
            .output
            .next_after(step)
            .min(self.total)
            .min((step / chunk + 1) * chunk);
        for c in [&self.trace, &self.vtk, &self.fields, &self.checkpoint]
            .into_iter()
            .flatten()
        {
            next = next.min(c.next_after(step));
        }
        if let Some(l) = &self.loads {
            next = next.min(l.next_stop(step, self.total));
        }
        if let Some(g) = self.gate.filter(|&g| step < g) {
            next = next.min(g);
        }
        next
    }

    /// Whether an output with this cadence is due at `step` (the run's last
    /// step, and any step when `last`, always is).
    pub fn due(&self, cadence: &Cadence, step: u64, last: bool) -> bool {
        last || step == self.total || cadence.due(step)
    }
}
