//! Discharge by size class (segregation): `discharge_classes.csv`, written
//! beside `discharge.csv` at its times in a scene of more than one particle
//! shape (a size distribution, or mixed shapes). A class is one of the
//! model's particle shapes. Each row gives a class's discharged count and
//! mass so far, the fraction of the class's own mass that has left, and the
//! class's share of the mass discharged since the row before, divided by its
//! share of the whole fill: 1 where the stream carries the classes as the
//! fill holds them, above 1 where this class leaves first (the normalised
//! mass fraction of Ketterhagen et al., Chem. Eng. Sci. 62, 2007).

use super::files::Appender;
use crate::rows;
use dem_core::{Discharge, Model};
use serde::{Deserialize, Serialize};
use std::path::Path;

pub const CLASSES: &str = "discharge_classes.csv";

/// A row of `discharge_classes.csv`: one class at one output time.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ClassRow {
    #[serde(serialize_with = "rows::fixed6")]
    pub time_s: f64,
    pub class: usize,
    pub shape: String,
    pub discharged_count: usize,
    #[serde(serialize_with = "rows::sci9")]
    pub discharged_mass_kg: f64,
    /// Of the class's own mass (those there at the start and those poured).
    #[serde(serialize_with = "rows::fixed6")]
    pub fraction_of_class: f64,
    /// The class's share of the mass discharged since the last row, over its
    /// share of the fill; empty where nothing left since the last row.
    #[serde(serialize_with = "optional6")]
    pub normalised_share: Option<f64>,
}

fn optional6<S: serde::Serializer>(x: &Option<f64>, s: S) -> Result<S::Ok, S::Error> {
    match x {
        Some(v) => s.collect_str(&format_args!("{v:.6}")),
        None => s.serialize_str(""),
    }
}

/// Each particle's class by id, and each class's name and mass, taken from
/// the model before the backend takes its particles.
pub struct Classes {
    of_id: Vec<u32>,
    names: Vec<String>,
    mass: Vec<f64>,
}

impl Classes {
    /// `None` in a scene of one shape (nothing to segregate).
    pub fn of(model: &Model) -> Option<Classes> {
        if model.shapes.len() < 2 {
            return None;
        }
        let n = model.particle_count();
        let mut c = Classes {
            of_id: vec![0; n],
            names: model.shapes.iter().map(describe).collect(),
            mass: vec![0.0; model.shapes.len()],
        };
        for p in model.all_particles() {
            c.of_id[p.id as usize] = p.shape;
            c.mass[p.shape as usize] += p.mass;
        }
        Some(c)
    }
}

fn describe(s: &dem_core::physics::shape::ParticleShape) -> String {
    let mm = |r: f64| 2e3 * r;
    match s.polyhedron() {
        None => format!("sphere d {:.3} mm", mm(s.bounding_radius())),
        Some(p) => format!(
            "polyhedron of {} corners, d_eq {:.3} mm",
            p.geometry.vertices.len(),
            mm(s.equivalent_radius())
        ),
    }
}

/// The class file of one run: its rows and the mass per class at the last row.
pub struct ClassFile {
    pub file: Appender,
    pub classes: Classes,
    /// Each class's discharged mass at the last row (kept in a checkpoint).
    pub at_last_row: Vec<f64>,
}

impl ClassFile {
    pub fn create(out: &Path, classes: Classes) -> std::io::Result<ClassFile> {
        let k = classes.names.len();
        Ok(ClassFile {
            file: Appender::create::<ClassRow>(out.join(CLASSES))?,
            classes,
            at_last_row: vec![0.0; k],
        })
    }

    pub fn reopen(
        out: &Path,
        len: u64,
        classes: Classes,
        at_last_row: Vec<f64>,
    ) -> Result<Self, String> {
        Ok(ClassFile {
            file: Appender::reopen(out.join(CLASSES), len)?,
            classes,
            at_last_row,
        })
    }

    /// The rows at `time` from every discharge so far.
    pub fn append(&mut self, time: f64, events: &[Discharge]) -> std::io::Result<()> {
        let c = &self.classes;
        let k = c.names.len();
        let (mut count, mut mass) = (vec![0usize; k], vec![0.0; k]);
        for e in events {
            let class = c.of_id[e.id as usize] as usize;
            count[class] += 1;
            mass[class] += e.mass;
        }
        let fresh: Vec<f64> = (0..k).map(|i| mass[i] - self.at_last_row[i]).collect();
        let fresh_total: f64 = fresh.iter().sum();
        let fill: f64 = c.mass.iter().sum();
        let rows: Vec<ClassRow> = (0..k)
            .map(|i| ClassRow {
                time_s: time,
                class: i,
                shape: c.names[i].clone(),
                discharged_count: count[i],
                discharged_mass_kg: mass[i],
                fraction_of_class: if c.mass[i] > 0.0 {
                    mass[i] / c.mass[i]
                } else {
                    0.0
                },
                normalised_share: (fresh_total > 0.0 && c.mass[i] > 0.0)
                    .then(|| (fresh[i] / fresh_total) / (c.mass[i] / fill)),
            })
            .collect();
        self.file.append_rows(&rows)?;
        self.at_last_row = mass;
        Ok(())
    }
}
