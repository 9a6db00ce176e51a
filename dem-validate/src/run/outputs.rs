//! The files a run writes as it goes: the discharge curve, the discharge
//! events and (on request) the trajectories. Each record is appended with one
//! write, so that a killed run leaves every file complete up to its last row;
//! a write that fails (a full disk) is cut back to the last whole row. A
//! resumed run cuts each file back to its length at the checkpoint and
//! appends from there: no gap, no row twice.

use super::classes::{ClassFile, Classes};
use super::loads::{LoadFiles, LoadLengths};
use crate::rows;
use dem_core::scene::WallLoadOutput;
use dem_core::Model;
use serde::{Deserialize, Serialize};
use std::fs::{File, OpenOptions};
use std::io::Write;
use std::path::{Path, PathBuf};

/// A file that grows by whole records.
pub struct Appender {
    path: PathBuf,
    file: File,
    len: u64,
}

impl Appender {
    /// A new file of rows `T`, holding their header.
    pub fn create<T: Serialize + Default>(path: PathBuf) -> std::io::Result<Self> {
        Self::with_header(path, &rows::header::<T>())
    }

    /// A new file holding `header`.
    pub fn with_header(path: PathBuf, header: &str) -> std::io::Result<Self> {
        let file = File::create(&path)?;
        let mut a = Appender { path, file, len: 0 };
        a.append(header)?;
        Ok(a)
    }

    /// The file as it was at a checkpoint: cut back to `len` bytes. A file
    /// shorter than that has lost rows the run had written.
    pub fn reopen(path: PathBuf, len: u64) -> Result<Self, String> {
        let file = OpenOptions::new()
            .read(true)
            .write(true)
            .open(&path)
            .map_err(|e| format!("{}: cannot be reopened: {e}", path.display()))?;
        let now = file
            .metadata()
            .map_err(|e| format!("{}: {e}", path.display()))?
            .len();
        if now < len {
            return Err(format!(
                "{}: has {now} bytes where the checkpoint counted {len}: the file was cut or replaced \
                 since the run wrote it",
                path.display()
            ));
        }
        file.set_len(len)
            .map_err(|e| format!("{}: cannot be cut back: {e}", path.display()))?;
        let mut a = Appender { path, file, len };
        use std::io::Seek;
        a.file
            .seek(std::io::SeekFrom::Start(len))
            .map_err(|e| format!("{}: {e}", a.path.display()))?;
        Ok(a)
    }

    /// Appends `rows` in one write.
    pub fn append_rows<T: Serialize>(&mut self, rows: &[T]) -> std::io::Result<()> {
        self.append(&rows::lines(rows))
    }

    /// Appends whole rows; on failure cuts the file back to what it held.
    pub fn append(&mut self, rows: &str) -> std::io::Result<()> {
        if rows.is_empty() {
            return Ok(());
        }
        match self.file.write_all(rows.as_bytes()) {
            Ok(()) => {
                self.len += rows.len() as u64;
                Ok(())
            }
            Err(e) => {
                let _ = self.file.set_len(self.len);
                use std::io::Seek;
                let _ = self.file.seek(std::io::SeekFrom::Start(self.len));
                Err(e)
            }
        }
    }

    pub fn len(&self) -> u64 {
        self.len
    }

    pub fn path(&self) -> &Path {
        &self.path
    }
}

/// Writes a whole file (the summary) beside its name and renames it into
/// place: a kill leaves the old file or the new one, never half of one.
pub fn write_whole(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let beside = writing(path);
    std::fs::write(&beside, bytes)?;
    std::fs::rename(&beside, path)
}

/// The name a file is written under before it is renamed into place.
pub fn writing(path: &Path) -> PathBuf {
    let mut name = path.file_name().unwrap_or_default().to_os_string();
    name.push(".writing");
    path.with_file_name(name)
}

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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_reopened_file_continues_from_its_checkpoint_length() {
        let dir = std::env::temp_dir().join(format!("dem-append-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("a.csv");
        let mut a = Appender::with_header(path.clone(), "h\n").unwrap();
        a.append("1\n").unwrap();
        let at = a.len();
        a.append("2\n3\n").unwrap();
        drop(a);
        let mut b = Appender::reopen(path.clone(), at).unwrap();
        b.append("2\n").unwrap();
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "h\n1\n2\n");
        let e = Appender::reopen(path, 100).err().unwrap();
        assert!(
            e.contains("has 6 bytes where the checkpoint counted 100"),
            "{e}"
        );
    }

    #[test]
    fn a_failed_write_leaves_the_rows_before_it() {
        // /dev/full takes no byte: the write fails as on a full disk.
        let Ok(mut a) = Appender::with_header("/dev/full".into(), "") else {
            return; // not Linux
        };
        assert!(a.append("1\n").is_err());
        assert_eq!(a.len(), 0);
    }
}
