//! The step's stages and kernels, named once: what the pipelines are built
//! for (pipelines.rs), what the step's table dispatches (encode.rs, `STEP`)
//! and what the timer times (timing.rs); and how many steps go into one
//! submission, which sizes the per-submission buffers (upload/).

/// Most steps encoded into one submission (the host reads the status after each).
pub(crate) const STEPS_PER_SUBMIT: u64 = 200;

/// The stages of the step, as `dem_core::StageTimes` names them. The wall
/// contacts are gathered by the force kernel, so their time is in `Forces`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Stage {
    Integrate,
    Sinks,
    Neighbours,
    Forces,
    Checks,
}

impl Stage {
    pub(crate) const COUNT: usize = 5;
}

/// The step's kernels: each the entry point of the same name in its stage's
/// WGSL file (shaders/<stage>.wgsl).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Kernel {
    IntegrateClock,
    IntegratePourCheck,
    IntegratePourEnter,
    IntegrateKickDrift,
    SinksRemove,
    NeighboursClear,
    NeighboursCount,
    NeighboursScanBlocks,
    NeighboursScanSums,
    NeighboursScanAdd,
    NeighboursScatter,
    NeighboursSort,
    ForcesGather,
    IntegrateKickCheck,
    ChecksEnergySums,
}

impl Kernel {
    /// Every kernel, in the order of the enum (the pipelines' indices).
    pub(crate) const ALL: [Kernel; 15] = [
        Kernel::IntegrateClock,
        Kernel::IntegratePourCheck,
        Kernel::IntegratePourEnter,
        Kernel::IntegrateKickDrift,
        Kernel::SinksRemove,
        Kernel::NeighboursClear,
        Kernel::NeighboursCount,
        Kernel::NeighboursScanBlocks,
        Kernel::NeighboursScanSums,
        Kernel::NeighboursScanAdd,
        Kernel::NeighboursScatter,
        Kernel::NeighboursSort,
        Kernel::ForcesGather,
        Kernel::IntegrateKickCheck,
        Kernel::ChecksEnergySums,
    ];

    /// The WGSL entry point.
    pub(crate) fn entry(self) -> &'static str {
        match self {
            Kernel::IntegrateClock => "integrate_clock",
            Kernel::IntegratePourCheck => "integrate_pour_check",
            Kernel::IntegratePourEnter => "integrate_pour_enter",
            Kernel::IntegrateKickDrift => "integrate_kick_drift",
            Kernel::SinksRemove => "sinks_remove",
            Kernel::NeighboursClear => "neighbours_clear",
            Kernel::NeighboursCount => "neighbours_count",
            Kernel::NeighboursScanBlocks => "neighbours_scan_blocks",
            Kernel::NeighboursScanSums => "neighbours_scan_sums",
            Kernel::NeighboursScanAdd => "neighbours_scan_add",
            Kernel::NeighboursScatter => "neighbours_scatter",
            Kernel::NeighboursSort => "neighbours_sort",
            Kernel::ForcesGather => "forces_gather",
            Kernel::IntegrateKickCheck => "integrate_kick_check",
            Kernel::ChecksEnergySums => "checks_energy_sums",
        }
    }

    /// The stage whose time it is. The second half kick, which also checks
    /// the step's overlaps, counts as integration (as the CPU counts its kick),
    /// and so does the pour (as the CPU counts its pour_due).
    pub(crate) fn stage(self) -> Stage {
        match self {
            Kernel::IntegrateClock
            | Kernel::IntegratePourCheck
            | Kernel::IntegratePourEnter
            | Kernel::IntegrateKickDrift
            | Kernel::IntegrateKickCheck => Stage::Integrate,
            Kernel::SinksRemove => Stage::Sinks,
            Kernel::NeighboursClear
            | Kernel::NeighboursCount
            | Kernel::NeighboursScanBlocks
            | Kernel::NeighboursScanSums
            | Kernel::NeighboursScanAdd
            | Kernel::NeighboursScatter
            | Kernel::NeighboursSort => Stage::Neighbours,
            Kernel::ForcesGather => Stage::Forces,
            Kernel::ChecksEnergySums => Stage::Checks,
        }
    }
}
