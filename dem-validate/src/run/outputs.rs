//! The files a run writes as it goes: the discharge curve, the discharge
//! events and (on request) the trajectories, beside the wall loads, the
//! classes, the ParaView frames and the fields, each an `Appender` (files.rs)
//! or whole frames. A resumed run cuts each file back to its length at the
//! checkpoint and appends from there: no gap, no row twice.

use super::classes::{ClassFile, Classes};
use super::files::Appender;
use super::loads::{LoadFiles, LoadLengths};
use crate::rows;
use dem_core::scene::WallLoadOutput;
use dem_core::Model;
use serde::{Deserialize, Serialize};
use std::path::Path;

pub const CURVE: &str = "discharge.csv";
pub const EVENTS: &str = "discharge_events.csv";
pub const TRACE: &str = "trace.csv";

/// A row of `discharge.csv`: the discharge curve at each output time.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct CurveRow {
    #[serde(serialize_with = "rows::fixed6")]
    pub time_s: f64,
    pub discharged_count: usize,
    #[serde(serialize_with = "rows::sci9")]
    pub discharged_mass_kg: f64,
    #[serde(serialize_with = "rows::fixed6")]
    pub fraction_of_fill_mass: f64,
}

/// A row of `discharge_events.csv`: one particle taken out by a sink.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct EventRow {
    #[serde(serialize_with = "rows::fixed6")]
    pub time_s: f64,
    pub id: u32,
    #[serde(serialize_with = "rows::sci9")]
    pub mass_kg: f64,
}

/// A row of `trace.csv`: one particle at one trace time.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TraceRow {
    #[serde(serialize_with = "rows::fixed6")]
    pub time_s: f64,
    pub id: u32,
    #[serde(serialize_with = "rows::sci9")]
    pub x: f64,
    #[serde(serialize_with = "rows::sci9")]
    pub y: f64,
    #[serde(serialize_with = "rows::sci9")]
    pub z: f64,
    #[serde(serialize_with = "rows::sci6")]
    pub vx: f64,
    #[serde(serialize_with = "rows::sci6")]
    pub vy: f64,
    #[serde(serialize_with = "rows::sci6")]
    pub vz: f64,
    #[serde(serialize_with = "rows::sci6")]
    pub wx: f64,
    #[serde(serialize_with = "rows::sci6")]
    pub wy: f64,
    #[serde(serialize_with = "rows::sci6")]
    pub wz: f64,
    #[serde(serialize_with = "rows::fixed8")]
    pub qw: f64,
    #[serde(serialize_with = "rows::fixed8")]
    pub qx: f64,
    #[serde(serialize_with = "rows::fixed8")]
    pub qy: f64,
    #[serde(serialize_with = "rows::fixed8")]
    pub qz: f64,
}

/// The run's growing files.
pub struct Outputs {
    pub curve: Appender,
    pub events: Appender,
    pub trace: Option<Appender>,
    /// Discharges already in the events file.
    pub events_written: usize,
    /// The ParaView frames (`--vtk`).
    pub vtk: Option<super::vtk::Vtk>,
    /// The wall loads (`--wall-loads`).
    pub loads: Option<LoadFiles>,
    /// The discharge by size class (a scene of several shapes).
    pub classes: Option<ClassFile>,
    /// The coarse-grained fields (`--fields`).
    pub fields: Option<super::fields::FieldFiles>,
}

impl Outputs {
    pub fn create(
        out: &Path,
        trace: bool,
        loads: Option<&WallLoadOutput>,
        classes: Option<Classes>,
        model: &Model,
    ) -> std::io::Result<Self> {
        Ok(Outputs {
            curve: Appender::create::<CurveRow>(out.join(CURVE))?,
            events: Appender::create::<EventRow>(out.join(EVENTS))?,
            trace: if trace {
                Some(Appender::create::<TraceRow>(out.join(TRACE))?)
            } else {
                None
            },
            events_written: 0,
            vtk: None,
            loads: match loads {
                Some(l) => Some(LoadFiles::create(out, l, model)?),
                None => None,
            },
            classes: match classes {
                Some(c) => Some(ClassFile::create(out, c)?),
                None => None,
            },
            fields: None,
        })
    }

    /// The files as a checkpoint left them.
    pub fn reopen(
        out: &Path,
        lengths: &Lengths,
        loads: Option<&WallLoadOutput>,
        classes: Option<Classes>,
        model: &Model,
    ) -> Result<Self, String> {
        Ok(Outputs {
            curve: Appender::reopen(out.join(CURVE), lengths.curve)?,
            events: Appender::reopen(out.join(EVENTS), lengths.events)?,
            trace: match lengths.trace {
                Some(len) => Some(Appender::reopen(out.join(TRACE), len)?),
                None => None,
            },
            events_written: lengths.events_written,
            vtk: None,
            loads: match (&lengths.wall_loads, loads) {
                (Some(at), Some(asked)) => Some(LoadFiles::reopen(out, at, asked, model)?),
                _ => None,
            },
            classes: match (&lengths.classes, classes) {
                (Some((len, at)), Some(c)) => Some(ClassFile::reopen(out, *len, c, at.clone())?),
                _ => None,
            },
            fields: None,
        })
    }

    pub fn lengths(&self) -> Lengths {
        Lengths {
            curve: self.curve.len(),
            events: self.events.len(),
            trace: self.trace.as_ref().map(Appender::len),
            events_written: self.events_written,
            wall_loads: self.loads.as_ref().map(LoadFiles::lengths),
            classes: self
                .classes
                .as_ref()
                .map(|c| (c.file.len(), c.at_last_row.clone())),
            fields: self.fields.as_ref().map(|f| f.progress()),
        }
    }
}

/// How far each file had got at a checkpoint.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Lengths {
    pub curve: u64,
    pub events: u64,
    pub trace: Option<u64>,
    pub events_written: usize,
    #[serde(default)]
    pub wall_loads: Option<LoadLengths>,
    /// The class file's length and each class's mass at its last row.
    #[serde(default)]
    pub classes: Option<(u64, Vec<f64>)>,
    #[serde(default)]
    pub fields: Option<super::fields::FieldProgress>,
}
