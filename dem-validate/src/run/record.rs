//! What the run writes at a stop: the discharge events, the curve, the
//! classes, trajectories, wall loads, ParaView frames and fields that are
//! due at this step. The files then hold every row up to this step.

use super::outputs::{CurveRow, EventRow, Outputs, TraceRow};
use super::schedule::Schedule;
use dem_core::{Backend, Fields, Model};
use std::path::PathBuf;

/// A write that failed: the file and the error.
pub type WriteError = (PathBuf, std::io::Error);

/// What a stop writes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Due {
    /// What the cadences give at this step.
    Now,
    /// Everything: the run's last step.
    All,
    /// Everything not written by `Now` at this step (a last row for whoever
    /// reads the files after Ctrl-C, which a resume cuts off again).
    Rest,
}

/// Writes what `due` asks at `step`.
pub fn record(
    backend: &dyn Backend,
    w: &mut Outputs,
    schedule: &Schedule,
    model: &Model,
    fill_mass: f64,
    step: u64,
    due: Due,
) -> Result<(), WriteError> {
    let due_now = |c: &super::cadence::Cadence| schedule.due(c, step, false);
    let write = |c: &super::cadence::Cadence| match due {
        Due::Now => due_now(c),
        Due::All => true,
        Due::Rest => !due_now(c),
    };
    let s = backend.query(Fields::NONE).summary;
    let events = backend.discharges();
    let rows: Vec<EventRow> = events[w.events_written..]
        .iter()
        .map(|e| EventRow {
            time_s: e.time,
            id: e.id,
            mass_kg: e.mass,
        })
        .collect();
    w.events
        .append_rows(&rows)
        .map_err(|e| (w.events.path().to_owned(), e))?;
    w.events_written = events.len();
    if write(&schedule.output) {
        let row = CurveRow {
            time_s: s.time,
            discharged_count: s.discharged_count,
            discharged_mass_kg: s.discharged_mass,
            fraction_of_fill_mass: if fill_mass > 0.0 {
                s.discharged_mass / fill_mass
            } else {
                0.0
            },
        };
        w.curve
            .append_rows(&[row])
            .map_err(|e| (w.curve.path().to_owned(), e))?;
        if let Some(c) = &mut w.classes {
            c.append(s.time, &events)
                .map_err(|e| (c.file.path().to_owned(), e))?;
        }
    }
    if let (Some(t), Some(cadence)) = (&mut w.trace, &schedule.trace) {
        if write(cadence) {
            t.append_rows(&trace_rows(backend, s.time))
                .map_err(|e| (t.path().to_owned(), e))?;
        }
    }
    if let Some(files) = &mut w.loads {
        let now = || {
            backend
                .query(Fields {
                    wall_loads: true,
                    ..Fields::NONE
                })
                .wall_loads
        };
        let loads_due = files.plan.due(step, schedule.total);
        match due {
            Due::Now => files.record(s.time, step, schedule.total, false, now, model)?,
            Due::All => files.record(s.time, step, schedule.total, true, now, model)?,
            Due::Rest if !loads_due => {
                files.record(s.time, step, schedule.total, true, now, model)?
            }
            Due::Rest => {}
        }
    }
    if let (Some(v), Some(cadence)) = (&mut w.vtk, &schedule.vtk) {
        if write(cadence) {
            v.frame(backend, model)
                .map_err(|e| (v.dir().to_owned(), e))?;
        }
    }
    if let (Some(f), Some(cadence)) = (&mut w.fields, &schedule.fields) {
        if write(cadence) {
            f.frame(backend, model)
                .map_err(|e| (f.dir().to_owned(), e))?;
        }
    }
    Ok(())
}

fn trace_rows(backend: &dyn Backend, time: f64) -> Vec<TraceRow> {
    let st = backend.query(Fields::MOTION);
    (0..st.ids.len())
        .map(|k| {
            let (p, v, w, q) = (
                st.positions[k],
                st.velocities[k],
                st.angular_velocities[k],
                st.orientations[k],
            );
            TraceRow {
                time_s: time,
                id: st.ids[k],
                x: p[0],
                y: p[1],
                z: p[2],
                vx: v[0],
                vy: v[1],
                vz: v[2],
                wx: w[0],
                wy: w[1],
                wz: w[2],
                qw: q[0],
                qx: q[1],
                qy: q[2],
                qz: q[3],
            }
        })
        .collect()
}
