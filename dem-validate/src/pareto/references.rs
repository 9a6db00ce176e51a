//! Each question's reference value (a closed form, or the mean over
//! packings of the most careful setting) and every point's error against it.

use super::plan::{Plan, Question};
use super::{hopper, impacts, Point, Reference};
use crate::suite::stats::mean_sd;
use crate::Failure;

/// Each question's reference, and every point's error against it.
pub fn references(plan: &Plan, points: &mut [Point]) -> Result<Vec<Reference>, Failure> {
    let e = impacts::restitution()?;
    let mut refs = vec![
        Reference {
            question: Question::BinaryImpact,
            value: e,
            floor: None,
            how: format!(
                "the material's e = {e} (closed form: the linear law restitutes e exactly)"
            ),
        },
        Reference {
            question: Question::WallImpact,
            value: e,
            floor: None,
            how: format!("the material's e = {e}"),
        },
    ];
    for q in [Question::BeadHopper, Question::DodecahedronHopper] {
        let runs: Vec<&Point> = points
            .iter()
            .filter(|p| p.setting.question == q && p.setting.reference)
            .collect();
        let rates: Vec<f64> = runs.iter().map(|p| p.value).collect();
        let (mean, sd) = mean_sd(&rates);
        let first = &runs
            .first()
            .ok_or_else(|| Failure::Stopped(format!("pareto: {} has no reference", q.label())))?
            .setting;
        let count = match q {
            Question::DodecahedronHopper => plan.dodecahedron_count,
            _ => plan.bead_count,
        };
        refs.push(Reference {
            question: q,
            value: mean,
            floor: Some(sd / mean),
            how: format!(
                "mean of {} packings at {} ({} particles{})",
                rates.len(),
                first.label(),
                count,
                hopper::describe(q)
            ),
        });
    }
    for p in points.iter_mut() {
        let r = refs
            .iter()
            .find(|r| r.question == p.setting.question)
            .expect("every question has a reference");
        p.error = (p.value - r.value).abs() / r.value;
    }
    Ok(refs)
}
