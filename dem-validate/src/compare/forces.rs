//! Check 1 of `compare`: forces and torques on identical states. Each snapshot
//! of the reference run is loaded into both backends and their forces and
//! torques compared particle by particle against the bounds of
//! `tolerance::bounds` (docs/COMPARE.md, "Check 1").

use super::tolerance::bounds;
use dem_core::{Backend, Fields, Model, Start, State};

use super::report::{ErrorStats, ForceCheck, SnapshotResult};
use super::{distance, norm};
use crate::Failure;

/// Check 1 over the reference run's snapshots.
pub(super) fn check(
    snapshots: &[(String, State)],
    model: &Model,
    cand_model: &Model,
    reference: &mut dyn Backend,
    candidate: &mut dyn Backend,
) -> Result<ForceCheck, Failure> {
    let mut results = Vec::new();
    for (label, snap) in snapshots {
        results.push(compare_snapshot(
            label, snap, model, cand_model, reference, candidate,
        )?);
    }
    Ok(ForceCheck {
        passed: results.iter().all(|r| r.passed),
        rule: "every particle: |F_c - F_r| <= tol_F and |T_c - T_r| <= tol_T (sums over its contacts of the f32 error bound); particle ids equal; |contacts_c - contacts_r| <= contacts within 2 delta_d of touching",
        snapshots: results,
    })
}

fn median(v: &mut [f64]) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn compare_snapshot(
    label: &str,
    snap: &State,
    model: &Model,
    cand_model: &Model,
    reference: &mut dyn Backend,
    candidate: &mut dyn Backend,
) -> Result<SnapshotResult, Failure> {
    reference.reset(Start::Motion(model, snap))?;
    candidate.reset(Start::Motion(cand_model, snap))?;
    let r = reference.query(Fields::ALL);
    let c = candidate.query(Fields::ALL);
    let b = bounds(model, &r);
    let mut problems = Vec::new();
    let mut by_id = vec![usize::MAX; model.particles.len()];
    for (k, id) in c.ids.iter().enumerate() {
        if let Some(slot) = by_id.get_mut(*id as usize) {
            *slot = k;
        }
    }
    let mut same_ids = r.ids.len() == c.ids.len();
    let g = model.gravity.norm();
    let (mut fr, mut fe, mut tr, mut te) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let mut fs = ErrorStats::default();
    let mut ts = ErrorStats::default();
    for (k, id) in r.ids.iter().enumerate() {
        let Some(&kc) = by_id.get(*id as usize).filter(|k| **k != usize::MAX) else {
            same_ids = false;
            continue;
        };
        let p = &model.particles[*id as usize];
        let scale = norm(r.forces[k]).max(p.mass * g).max(1e-300);
        let df = distance(c.forces[kc], r.forces[k]);
        let dtq = distance(c.torques[kc], r.torques[k]);
        let tscale = (norm(r.torques[k])).max(p.mass * g * p.radius).max(1e-300);
        for (stats, err, tol, sc, rv, ratios, rels) in [
            (
                &mut fs,
                df,
                b.force[k],
                scale,
                norm(r.forces[k]),
                &mut fr,
                &mut fe,
            ),
            (
                &mut ts,
                dtq,
                b.torque[k],
                tscale,
                norm(r.torques[k]),
                &mut tr,
                &mut te,
            ),
        ] {
            let ratio = err / tol;
            // NaN counts as out of tolerance.
            if ratio.is_nan() || ratio > 1.0 {
                stats.out_of_tolerance += 1;
            }
            if stats.worst_id.is_none() || ratio.is_nan() || ratio > stats.max_ratio {
                stats.max_ratio = ratio;
                stats.worst_id = Some(*id);
                stats.worst_error = err;
                stats.worst_tolerance = tol;
                stats.worst_reference = rv;
            }
            ratios.push(ratio);
            rels.push(err / sc);
        }
    }
    for (stats, ratios, rels) in [(&mut fs, &mut fr, &mut fe), (&mut ts, &mut tr, &mut te)] {
        stats.count = ratios.len();
        stats.median_ratio = median(ratios);
        stats.max_relative = rels.iter().copied().fold(0.0, f64::max);
        stats.median_relative = median(rels);
    }
    if !same_ids || r.summary.particles != c.summary.particles {
        problems.push(format!(
            "particles differ: reference {} ({} ids), candidate {} ({} ids)",
            r.summary.particles,
            r.ids.len(),
            c.summary.particles,
            c.ids.len()
        ));
    }
    let dc = r.summary.contacts.abs_diff(c.summary.contacts);
    if dc > b.marginal {
        problems.push(format!(
            "contacts differ by {dc} (reference {}, candidate {}), more than the {} at the edge of contact",
            r.summary.contacts, c.summary.contacts, b.marginal
        ));
    }
    if fs.out_of_tolerance > 0 {
        problems.push(format!(
            "{} particles' forces out of tolerance (worst: particle {}, |dF| = {:.3e} N, tolerance {:.3e} N)",
            fs.out_of_tolerance,
            fs.worst_id.unwrap_or(0),
            fs.worst_error,
            fs.worst_tolerance
        ));
    }
    if ts.out_of_tolerance > 0 {
        problems.push(format!(
            "{} particles' torques out of tolerance (worst: particle {}, |dT| = {:.3e} N m, tolerance {:.3e} N m)",
            ts.out_of_tolerance,
            ts.worst_id.unwrap_or(0),
            ts.worst_error,
            ts.worst_tolerance
        ));
    }
    Ok(SnapshotResult {
        label: label.to_string(),
        time_s: snap.summary.time,
        particles_reference: r.summary.particles,
        particles_candidate: c.summary.particles,
        same_ids,
        contacts_reference: r.summary.contacts,
        contacts_candidate: c.summary.contacts,
        marginal_contacts: b.marginal,
        contacts_geometric: b.contacts,
        force: fs,
        torque: ts,
        passed: problems.is_empty(),
        problems,
    })
}
