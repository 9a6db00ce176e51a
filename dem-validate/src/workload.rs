//! `dem-validate workload`: one of the CPU backend's fixed workloads
//! (`dem_workloads`: a sphere step, a polyhedron step, a neighbour rebuild)
//! on one thread, with a checksum of its final state: what the instruction-count
//! gate (`dem-validate gate`) counts under callgrind.

use crate::Failure;
use clap::{Args, ValueEnum};
use dem_workloads::{checksum, run, Case, WorkloadError};

#[derive(Args, Debug)]
pub struct WorkloadArgs {
    #[arg(long, value_enum)]
    pub case: CaseName,
    /// Steps instead of the case's own number (0: build only, no step).
    #[arg(long)]
    pub steps: Option<u64>,
}

/// The cases by their names on the command line (those of `Case::name`).
#[derive(ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum CaseName {
    /// 1000 beads on a simple cubic lattice, six contacts each; stick-slip friction.
    SphereStep,
    /// 200 lab dodecahedra in columns, face on face, sides nearly touching.
    PolyhedronStep,
    /// The sphere lattice with no Verlet skin: the lists are rebuilt every step.
    NeighbourRebuild,
}

impl CaseName {
    fn case(self) -> Case {
        match self {
            CaseName::SphereStep => Case::SphereStep,
            CaseName::PolyhedronStep => Case::PolyhedronStep,
            CaseName::NeighbourRebuild => Case::NeighbourRebuild,
        }
    }
}

pub fn workload(args: WorkloadArgs) -> Result<(), Failure> {
    let case = args.case.case();
    let report = run(case, args.steps).map_err(|e| match e {
        WorkloadError::Start(e) => Failure::from(e),
        WorkloadError::Run(e) => Failure::Stopped(e.to_string()),
    })?;
    let s = &report.state.summary;
    println!("case             {}", case.name());
    println!("backend          {}", report.backend);
    println!("particles        {}", s.particles);
    println!("steps            {}", report.steps);
    println!(
        "contacts         {} at the start, {} at the end (each counted once)",
        report.contacts_at_start, s.contacts
    );
    println!("list_builds      {}", report.list_builds);
    println!("kinetic_energy_j {:.6e}", s.kinetic_energy);
    println!("checksum         {:016x}", checksum(&report.state));
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_case_has_its_name_on_the_command_line() {
        for case in Case::ALL {
            let name = CaseName::from_str(case.name(), false).unwrap();
            assert_eq!(name.case(), case);
        }
    }
}
