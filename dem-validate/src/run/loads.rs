//! The wall-load files (`--wall-loads S`, the scene's `output.wall_loads`):
//! `wall_loads.csv` (each wall), `element_loads.csv` (each touched element, on
//! request) and `wall_pressure.csv` (one wall by height, on request). Each
//! sample is the mean over a window before it (`Window`): the trapezoid rule
//! over the force evaluations of its last steps, the impulse the walls took
//! divided by the time. A step's loads ring: with the stick-slip law, whose
//! friction stops a sliding contact in one step, a settled bed's loads
//! alternate by +-5 % from one step to the next, and samples a whole even
//! number of steps apart see one phase only (0.89 or 1.06 of the weight;
//! docs/OUTPUT.md). The window's state goes into a checkpoint.

use super::cadence::Cadence;
use super::files::Appender;
use crate::rows;
use dem_core::error::Secs;
use dem_core::scene::WallLoadOutput;
use dem_core::wall_loads::{ElementLoad, Load, WallLoads};
use dem_core::Model;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

pub const WALL_LOADS: &str = "wall_loads.csv";
pub const ELEMENT_LOADS: &str = "element_loads.csv";
pub const WALL_PRESSURE: &str = "wall_pressure.csv";

/// A row of `wall_loads.csv`: what one wall takes from the particles at one
/// sample time (dem_core::wall_loads: the force on the wall, and the torque
/// on it about the world origin), the mean over `averaged_over_s` before it.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct WallLoadRow {
    #[serde(serialize_with = "rows::fixed6")]
    pub time_s: f64,
    pub wall: String,
    #[serde(serialize_with = "rows::sci9")]
    pub fx_n: f64,
    #[serde(serialize_with = "rows::sci9")]
    pub fy_n: f64,
    #[serde(serialize_with = "rows::sci9")]
    pub fz_n: f64,
    #[serde(serialize_with = "rows::sci9")]
    pub tx_n_m: f64,
    #[serde(serialize_with = "rows::sci9")]
    pub ty_n_m: f64,
    #[serde(serialize_with = "rows::sci9")]
    pub tz_n_m: f64,
    /// The most contacts at any step of the window.
    pub contacts: u32,
    #[serde(serialize_with = "rows::sci6")]
    pub averaged_over_s: f64,
}

/// A row of `element_loads.csv`: one wall element in contact during the
/// window of one sample (`element`: its index in the wall, from 0, in the
/// scene's order).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ElementLoadRow {
    #[serde(serialize_with = "rows::fixed6")]
    pub time_s: f64,
    pub wall: String,
    pub element: u32,
    #[serde(serialize_with = "rows::sci9")]
    pub fx_n: f64,
    #[serde(serialize_with = "rows::sci9")]
    pub fy_n: f64,
    #[serde(serialize_with = "rows::sci9")]
    pub fz_n: f64,
    #[serde(serialize_with = "rows::sci9")]
    pub tx_n_m: f64,
    #[serde(serialize_with = "rows::sci9")]
    pub ty_n_m: f64,
    #[serde(serialize_with = "rows::sci9")]
    pub tz_n_m: f64,
    pub contacts: u32,
    #[serde(serialize_with = "rows::sci6")]
    pub averaged_over_s: f64,
}

/// A row of `wall_pressure.csv`: one height band of the banded wall.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PressureRow {
    #[serde(serialize_with = "rows::fixed6")]
    pub time_s: f64,
    pub wall: String,
    pub band: usize,
    /// Heights along -gravity, m.
    #[serde(serialize_with = "rows::fixed6")]
    pub bottom_m: f64,
    #[serde(serialize_with = "rows::fixed6")]
    pub top_m: f64,
    #[serde(serialize_with = "rows::sci6")]
    pub area_m2: f64,
    /// Normal force on the wall in the band, N, and over its area, Pa.
    #[serde(serialize_with = "rows::sci6")]
    pub normal_n: f64,
    #[serde(serialize_with = "rows::sci6")]
    pub pressure_pa: f64,
    /// The tangential force along gravity (the wall's friction holding the
    /// bed up), N, and over the area, Pa.
    #[serde(serialize_with = "rows::sci6")]
    pub shear_n: f64,
    #[serde(serialize_with = "rows::sci6")]
    pub shear_pa: f64,
    pub contacts: u32,
    #[serde(serialize_with = "rows::sci6")]
    pub averaged_over_s: f64,
}

/// The mean of the loads over a window of force evaluations, by the
/// trapezoid rule: each span between two evaluations counts their mean.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Window {
    last: Option<WallLoads>,
    sum: WallLoads,
    spans: u32,
}

impl Window {
    /// The loads of the next evaluation in the window.
    pub fn add(&mut self, now: &WallLoads) {
        if let Some(last) = self.last.take() {
            accumulate(&mut self.sum, &last, 0.5);
            accumulate(&mut self.sum, now, 0.5);
            self.spans += 1;
        }
        self.last = Some(now.clone());
    }

    /// The window closed at `now`: its mean and its spans (`now` itself, and
    /// no span, when the window had nothing before it); the window starts over.
    pub fn take(&mut self, now: &WallLoads) -> (WallLoads, u32) {
        self.add(now);
        let spans = self.spans;
        let mean = if spans == 0 {
            now.clone()
        } else {
            let mut m = WallLoads::default();
            accumulate(&mut m, &self.sum, 1.0 / spans as f64);
            m.missed = now.missed;
            m
        };
        *self = Window::default();
        (mean, spans)
    }
}

/// `into += w x` over walls, elements (merged by wall and element) and bands;
/// the contacts are the most of either (a window's row: the most at any of
/// its steps, so that a row without contacts carries no load).
fn accumulate(into: &mut WallLoads, x: &WallLoads, w: f64) {
    let add = |a: &mut Load, b: &Load| {
        for k in 0..3 {
            a.force[k] += w * b.force[k];
            a.torque[k] += w * b.torque[k];
        }
        a.contacts = a.contacts.max(b.contacts);
    };
    if into.walls.len() < x.walls.len() {
        into.walls.resize(x.walls.len(), Load::default());
    }
    for (a, b) in into.walls.iter_mut().zip(&x.walls) {
        add(a, b);
    }
    let mut merged: Vec<ElementLoad> =
        Vec::with_capacity(into.elements.len().max(x.elements.len()));
    let (mut i, mut j) = (0, 0);
    let key = |e: &ElementLoad| (e.wall, e.element);
    while i < into.elements.len() || j < x.elements.len() {
        let take_x = i == into.elements.len()
            || (j < x.elements.len() && key(&x.elements[j]) < key(&into.elements[i]));
        let same = i < into.elements.len()
            && j < x.elements.len()
            && key(&x.elements[j]) == key(&into.elements[i]);
        if same {
            let mut e = into.elements[i];
            add(&mut e.load, &x.elements[j].load);
            merged.push(e);
            i += 1;
            j += 1;
        } else if take_x {
            let mut e = x.elements[j];
            e.load = Load::default();
            add(&mut e.load, &x.elements[j].load);
            merged.push(e);
            j += 1;
        } else {
            merged.push(into.elements[i]);
            i += 1;
        }
    }
    into.elements = merged;
    if into.bands.len() < x.bands.len() {
        into.bands.resize(x.bands.len(), Default::default());
    }
    for (a, b) in into.bands.iter_mut().zip(&x.bands) {
        a.normal += w * b.normal;
        a.shear += w * b.shear;
        a.contacts = a.contacts.max(b.contacts);
    }
}

/// When the samples fall and how many steps each averages over.
#[derive(Clone, Copy, Debug)]
pub struct LoadPlan {
    pub cadence: Cadence,
    /// Steps of the averaging window (0: the sample's step alone).
    pub window: u64,
    pub dt: f64,
}

impl LoadPlan {
    /// The plan of `asked` in `model`: the window its `average` gives, or one
    /// contact time of the governing pair; never longer than the interval.
    pub fn of(asked: &WallLoadOutput, model: &Model) -> LoadPlan {
        let dt = model.time_step;
        let per = (asked.interval / dt).max(1.0);
        let seconds = asked.average.unwrap_or_else(|| {
            model
                .time_step_report
                .as_ref()
                .map_or(0.0, |r| r.governing.contact_time)
        });
        let window = ((seconds / dt).ceil() as u64).min(per.floor() as u64 - 1);
        LoadPlan {
            cadence: Cadence::new(asked.interval, dt),
            window,
            dt,
        }
    }

    /// The sample at or after `step` (the run's last step is one).
    fn sample_from(&self, step: u64, total: u64) -> u64 {
        if self.cadence.due(step) {
            step
        } else {
            self.cadence.next_after(step).min(total)
        }
    }

    /// Whether `step` is in the window of the sample at or after it.
    pub fn in_window(&self, step: u64, total: u64) -> bool {
        self.window > 0 && step + self.window >= self.sample_from(step, total)
    }

    /// Whether a sample falls on `step`.
    pub fn due(&self, step: u64, total: u64) -> bool {
        self.cadence.due(step) || step == total
    }

    /// The next step the run must stop at for the loads: the next window's
    /// first step, or, inside a window, the next step.
    pub fn next_stop(&self, step: u64, total: u64) -> u64 {
        let sample = self.cadence.next_after(step).min(total);
        (sample.saturating_sub(self.window)).max(step + 1)
    }
}

/// The wall-load files of one run.
pub struct LoadFiles {
    pub walls: Appender,
    pub elements: Option<Appender>,
    pub pressure: Option<Appender>,
    pub window: Window,
    pub plan: LoadPlan,
    /// Whether the run has said that some contacts were not recorded.
    pub warned: bool,
}

/// How far each wall-load file had got at a checkpoint.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct LoadLengths {
    pub walls: u64,
    pub elements: Option<u64>,
    pub pressure: Option<u64>,
    pub window: Window,
}

impl LoadFiles {
    pub fn create(out: &Path, asked: &WallLoadOutput, model: &Model) -> std::io::Result<Self> {
        Ok(LoadFiles {
            walls: Appender::create::<WallLoadRow>(out.join(WALL_LOADS))?,
            elements: match asked.elements {
                true => Some(Appender::create::<ElementLoadRow>(out.join(ELEMENT_LOADS))?),
                false => None,
            },
            pressure: match model.wall_bands {
                Some(_) => Some(Appender::create::<PressureRow>(out.join(WALL_PRESSURE))?),
                None => None,
            },
            window: Window::default(),
            plan: LoadPlan::of(asked, model),
            warned: false,
        })
    }

    /// The files as a checkpoint left them.
    pub fn reopen(
        out: &Path,
        at: &LoadLengths,
        asked: &WallLoadOutput,
        model: &Model,
    ) -> Result<Self, String> {
        let again = |name: &str, len: Option<u64>| match len {
            Some(len) => Appender::reopen(out.join(name), len).map(Some),
            None => Ok(None),
        };
        Ok(LoadFiles {
            walls: Appender::reopen(out.join(WALL_LOADS), at.walls)?,
            elements: again(ELEMENT_LOADS, at.elements)?,
            pressure: again(WALL_PRESSURE, at.pressure)?,
            window: at.window.clone(),
            plan: LoadPlan::of(asked, model),
            warned: false,
        })
    }

    pub fn lengths(&self) -> LoadLengths {
        LoadLengths {
            walls: self.walls.len(),
            elements: self.elements.as_ref().map(Appender::len),
            pressure: self.pressure.as_ref().map(Appender::len),
            window: self.window.clone(),
        }
    }

    /// At `step`: the loads `now` into the window, and a sample's rows when
    /// one is due (`last`: the run's final step, whatever the cadence).
    pub fn record(
        &mut self,
        time: f64,
        step: u64,
        total: u64,
        last: bool,
        now: impl FnOnce() -> WallLoads,
        model: &Model,
    ) -> Result<(), (PathBuf, std::io::Error)> {
        let sample = last || self.plan.due(step, total);
        if !(sample || self.plan.in_window(step, total)) {
            return Ok(());
        }
        let now = now();
        if !sample {
            self.window.add(&now);
            return Ok(());
        }
        let (mean, spans) = self.window.take(&now);
        self.append(time, &mean, spans as f64 * self.plan.dt, model)
    }

    /// The rows of one sample at `time` of `loads`, the walls named from `model`.
    fn append(
        &mut self,
        time: f64,
        loads: &WallLoads,
        window: f64,
        model: &Model,
    ) -> Result<(), (PathBuf, std::io::Error)> {
        if loads.missed > 0 && !self.warned {
            self.warned = true;
            eprintln!(
                "warning: at t = {} s the backend could not record {} wall contacts (more \
                 than it keeps per particle); wall_loads.csv lacks their loads: run it with \
                 --backend cpu for complete loads",
                Secs(time),
                loads.missed
            );
        }
        let name = |w: u32| model.walls[w as usize].name.clone();
        let rows: Vec<WallLoadRow> = loads
            .walls
            .iter()
            .enumerate()
            .map(|(w, l)| WallLoadRow {
                time_s: time,
                wall: name(w as u32),
                fx_n: l.force[0],
                fy_n: l.force[1],
                fz_n: l.force[2],
                tx_n_m: l.torque[0],
                ty_n_m: l.torque[1],
                tz_n_m: l.torque[2],
                contacts: l.contacts,
                averaged_over_s: window,
            })
            .collect();
        let failed = |a: &Appender, e| (a.path().to_owned(), e);
        self.walls
            .append_rows(&rows)
            .map_err(|e| failed(&self.walls, e))?;
        if let Some(file) = &mut self.elements {
            let rows: Vec<ElementLoadRow> = loads
                .elements
                .iter()
                .map(|e| ElementLoadRow {
                    time_s: time,
                    wall: name(e.wall),
                    element: e.element,
                    fx_n: e.load.force[0],
                    fy_n: e.load.force[1],
                    fz_n: e.load.force[2],
                    tx_n_m: e.load.torque[0],
                    ty_n_m: e.load.torque[1],
                    tz_n_m: e.load.torque[2],
                    contacts: e.load.contacts,
                    averaged_over_s: window,
                })
                .collect();
            file.append_rows(&rows).map_err(|e| failed(file, e))?;
        }
        if let (Some(file), Some(b)) = (&mut self.pressure, &model.wall_bands) {
            let rows: Vec<PressureRow> = loads
                .bands
                .iter()
                .enumerate()
                .map(|(k, l)| {
                    let (bottom, top) = b.span(k);
                    let area = b.areas[k];
                    let per_area = |f: f64| if area > 0.0 { f / area } else { 0.0 };
                    PressureRow {
                        time_s: time,
                        wall: name(b.wall as u32),
                        band: k,
                        bottom_m: bottom,
                        top_m: top,
                        area_m2: area,
                        normal_n: l.normal,
                        pressure_pa: per_area(l.normal),
                        shear_n: l.shear,
                        shear_pa: per_area(l.shear),
                        contacts: l.contacts,
                        averaged_over_s: window,
                    }
                })
                .collect();
            file.append_rows(&rows).map_err(|e| failed(file, e))?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn loads(fz: f64) -> WallLoads {
        WallLoads {
            walls: vec![Load {
                force: [0.0, 0.0, fz],
                torque: [0.0; 3],
                contacts: 3,
            }],
            ..Default::default()
        }
    }

    /// A load alternating 0.95, 1.05 from step to step (the stick-slip ring)
    /// averages to 1 over any window; a window of nothing is the sample.
    #[test]
    fn the_window_mean_cancels_a_two_step_ring() {
        let mut w = Window::default();
        for k in 0..7 {
            w.add(&loads(if k % 2 == 0 { 0.95 } else { 1.05 }));
        }
        let (m, spans) = w.take(&loads(1.05));
        assert_eq!(spans, 7);
        assert!((m.walls[0].force[2] - 1.0).abs() < 1e-12);
        assert_eq!(m.walls[0].contacts, 3);
        let (m, spans) = w.take(&loads(0.95));
        assert_eq!((spans, m.walls[0].force[2]), (0, 0.95));
    }

    /// Elements in contact in part of the window count with zeros elsewhere.
    #[test]
    fn elements_merge_by_wall_and_element() {
        let e = |wall, element, fz| ElementLoad {
            wall,
            element,
            load: Load {
                force: [0.0, 0.0, fz],
                torque: [0.0; 3],
                contacts: 1,
            },
        };
        let a = WallLoads {
            elements: vec![e(0, 1, 2.0), e(1, 0, 4.0)],
            ..Default::default()
        };
        let b = WallLoads {
            elements: vec![e(0, 0, 1.0), e(1, 0, 2.0)],
            ..Default::default()
        };
        let mut w = Window::default();
        w.add(&a);
        let (m, _) = w.take(&b);
        let got: Vec<(u32, u32, f64)> = m
            .elements
            .iter()
            .map(|x| (x.wall, x.element, x.load.force[2]))
            .collect();
        assert_eq!(got, vec![(0, 0, 0.5), (0, 1, 1.0), (1, 0, 3.0)]);
    }
}
