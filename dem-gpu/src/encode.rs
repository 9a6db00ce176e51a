//! The step as a table of dispatches, and its encoding into one compute pass
//! per submission. [`STEP`] lists the kernels of one step in order, each with
//! what it runs over; read top to bottom it is the CPU backend's step loop
//! (dem-cpu/src/lib.rs, `step_once`): integrate, sinks, neighbours, forces
//! (wall contacts included), the second kick and the checks.

use crate::device::{workgroups, Gpu};
use crate::pipelines::Kernels;
use crate::stages::{Kernel, Stage};
use crate::timing::StageTimer;
use crate::upload::Run;

/// What a dispatch runs over, which gives its workgroups.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Over {
    /// One invocation (the clock) or one workgroup (the scan of block sums).
    One,
    /// One invocation per particle slot, workgroups of 64.
    Particles,
    /// One invocation per grid bucket, workgroups of 64.
    Cells,
    /// One workgroup of 256 per block of 256 buckets.
    ScanBlocks,
}

/// One step, in order.
pub(crate) const STEP: [(Kernel, Over); 14] = [
    // integrate: the clock, the pour (only in scenes that pour), then the
    // first half kick and the drift
    (Kernel::IntegrateClock, Over::One),
    (Kernel::IntegratePourCheck, Over::Particles),
    (Kernel::IntegratePourEnter, Over::One),
    (Kernel::IntegrateKickDrift, Over::Particles),
    // sinks (only in scenes that have sinks)
    (Kernel::SinksRemove, Over::Particles),
    // neighbours: the hashed grid by a counting sort
    (Kernel::NeighboursClear, Over::Cells),
    (Kernel::NeighboursCount, Over::Particles),
    (Kernel::NeighboursScanBlocks, Over::ScanBlocks),
    (Kernel::NeighboursScanSums, Over::One),
    (Kernel::NeighboursScanAdd, Over::ScanBlocks),
    (Kernel::NeighboursScatter, Over::Particles),
    (Kernel::NeighboursSort, Over::Cells),
    // forces: particle and wall contacts, gathered per particle
    (Kernel::ForcesGather, Over::Particles),
    // the second half kick, with the non-finite and overlap checks
    (Kernel::IntegrateKickCheck, Over::Particles),
];

/// The energy sums of the checks (every `ENERGY_CHECK_EVERY` steps, and for `query`).
pub(crate) const ENERGY_SUMS: (Kernel, Over) = (Kernel::ChecksEnergySums, Over::Particles);

/// The dispatches of a force evaluation alone (at a reset): the step's
/// neighbours and forces stages.
fn evaluation() -> impl Iterator<Item = &'static (Kernel, Over)> {
    STEP.iter()
        .filter(|(k, _)| matches!(k.stage(), Stage::Neighbours | Stage::Forces))
}

/// What one submission does.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Plan {
    /// A force evaluation before the steps (a reset's).
    pub forces_first: bool,
    pub steps: u64,
    /// The energy sums after the steps.
    pub energy_sums: bool,
}

/// The workgroups of a dispatch over `over` in `run`.
fn groups(run: &Run, over: Over) -> (u32, u32) {
    match over {
        Over::One => (1, 1),
        Over::Particles => workgroups(run.slots),
        Over::Cells => workgroups(run.cells),
        Over::ScanBlocks => (run.cells / 256, 1),
    }
}

/// Everything a submission needs besides the run itself.
pub(crate) struct Step<'a> {
    pub gpu: &'a Gpu,
    pub kernels: &'a Kernels,
    /// The polyhedron tables' bind group (group 1), for scenes with polyhedra.
    pub polyhedra: Option<&'a wgpu::BindGroup>,
    pub has_sinks: bool,
    pub has_pour: bool,
}

impl Step<'_> {
    /// Encodes `plan` into one compute pass and submits it (does not wait).
    /// With `timer`, timestamps where the stage changes in the middle step (which
    /// stands for all of them) and around a force evaluation or the energy sums.
    pub(crate) fn submit(&self, run: &mut Run, plan: Plan, mut timer: Option<&mut StageTimer>) {
        // Each force evaluation reads last evaluation's springs and writes
        // this one's: the bind groups alternate.
        let mut evaluations = run.evaluations;
        if let Some(t) = timer.as_deref_mut() {
            t.begin();
        }
        let timer = std::cell::RefCell::new(timer);
        let mut encoder = self.gpu.device.create_command_encoder(&Default::default());
        {
            let mut pass = encoder.begin_compute_pass(&Default::default());
            if let Some(group) = self.polyhedra {
                pass.set_bind_group(1, group, &[]);
            }
            // With a timer: timestamps where the stage changes, in the
            // dispatches given a weight (how many times their time counts).
            let dispatch = |pass: &mut wgpu::ComputePass,
                            (kernel, over): (Kernel, Over),
                            timed: Option<f64>| {
                if let (Some(t), Some(weight)) = (timer.borrow_mut().as_deref_mut(), timed) {
                    t.mark(pass, kernel.stage(), weight);
                }
                pass.set_pipeline(&self.kernels[kernel]);
                let (x, y) = groups(run, over);
                pass.dispatch_workgroups(x, y, 1);
            };
            // The end of the timed dispatches for now.
            let pause = |pass: &mut wgpu::ComputePass| {
                if let Some(t) = timer.borrow_mut().as_deref_mut() {
                    t.pause(pass);
                }
            };
            if plan.forces_first {
                pass.set_bind_group(0, &run.groups[(evaluations % 2) as usize], &[]);
                evaluations += 1;
                for &d in evaluation() {
                    dispatch(&mut pass, d, Some(1.0));
                }
                pause(&mut pass);
            }
            // The middle step is timed and stands for all of them (timing.rs):
            // the first, just after the host's read, runs cold.
            for step in 0..plan.steps {
                pass.set_bind_group(0, &run.groups[(evaluations % 2) as usize], &[]);
                evaluations += 1;
                let timed = (step == plan.steps / 2).then_some(plan.steps as f64);
                for &d in &STEP {
                    let pour =
                        matches!(d.0, Kernel::IntegratePourCheck | Kernel::IntegratePourEnter);
                    if (d.0 == Kernel::SinksRemove && !self.has_sinks) || (pour && !self.has_pour) {
                        continue;
                    }
                    dispatch(&mut pass, d, timed);
                }
                if timed.is_some() {
                    pause(&mut pass);
                }
            }
            if plan.energy_sums {
                pass.set_bind_group(0, &run.groups[0], &[]);
                dispatch(&mut pass, ENERGY_SUMS, Some(1.0));
            }
            pause(&mut pass);
        }
        run.evaluations = evaluations;
        if let Some(t) = timer.into_inner() {
            t.resolve(&mut encoder);
        }
        self.gpu.queue.submit([encoder.finish()]);
    }

    /// Submits the energy sums alone, changing nothing of the step's state
    /// (for `query`, which cannot take the run mutably).
    pub(crate) fn energy_sums(&self, run: &Run) {
        let mut encoder = self.gpu.device.create_command_encoder(&Default::default());
        {
            let mut pass = encoder.begin_compute_pass(&Default::default());
            pass.set_bind_group(0, &run.groups[0], &[]);
            if let Some(group) = self.polyhedra {
                pass.set_bind_group(1, group, &[]);
            }
            let (kernel, over) = ENERGY_SUMS;
            pass.set_pipeline(&self.kernels[kernel]);
            let (x, y) = groups(run, over);
            pass.dispatch_workgroups(x, y, 1);
        }
        self.gpu.queue.submit([encoder.finish()]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_step_reads_as_its_stages_in_order() {
        let mut stages: Vec<Stage> = STEP.iter().map(|(k, _)| k.stage()).collect();
        stages.dedup();
        assert_eq!(
            stages,
            [
                Stage::Integrate,
                Stage::Sinks,
                Stage::Neighbours,
                Stage::Forces,
                Stage::Integrate
            ]
        );
        assert_eq!(evaluation().count(), 8);
    }

    #[test]
    fn kernels_are_listed_in_index_order_and_named_for_their_stage() {
        for (i, k) in Kernel::ALL.iter().enumerate() {
            assert_eq!(*k as usize, i);
            let prefix = match k.stage() {
                Stage::Integrate => "integrate_",
                Stage::Sinks => "sinks_",
                Stage::Neighbours => "neighbours_",
                Stage::Forces => "forces_",
                Stage::Checks => "checks_",
            };
            assert!(k.entry().starts_with(prefix), "{}", k.entry());
        }
    }
}
