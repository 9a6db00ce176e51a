//! Every contact's force at the last force evaluation, for `query` with
//! `Fields::contact_forces` (the coarse-grained stress of `dem-validate run
//! --fields`): the pair-once buffer's touching slots, or the pairs the gather
//! recorded (`pair_hits`, kept only when the scene asks for fields), and the
//! wall contacts the force pass recorded (`wall_hits`).

use crate::CpuBackend;
use dem_core::real::{vec_to_f64, Real};
use dem_core::{ContactForces, PairForce};

impl<R: Real> CpuBackend<R> {
    /// In id order of body a, then of b; the wall contacts in id order of
    /// their particle. `by_id` is the particles' indices in id order.
    pub(crate) fn contact_forces(&self, by_id: &[usize]) -> ContactForces {
        let ps = &self.particles;
        let id = |i: u32| ps[i as usize].id;
        let mut pairs: Vec<PairForce> = match (&self.pairs, &self.pair_hits) {
            (Some(buffer), _) => buffer
                .touching()
                .map(|(i, j, f)| PairForce {
                    a: id(i),
                    b: id(j),
                    force_on_a: vec_to_f64(&f),
                })
                .collect(),
            (None, Some(hits)) => hits
                .iter()
                .enumerate()
                .flat_map(|(i, row)| {
                    row.iter().map(move |(j, f)| PairForce {
                        a: id(i as u32),
                        b: id(*j),
                        force_on_a: vec_to_f64(f),
                    })
                })
                .collect(),
            (None, None) => return ContactForces::default(),
        };
        pairs.sort_unstable_by_key(|p| (p.a, p.b));
        let Some(wall_hits) = &self.wall_hits else {
            return ContactForces::default();
        };
        let walls = by_id
            .iter()
            .filter_map(|&i| wall_hits.get(i).map(|h| (ps[i].id, h)))
            .flat_map(|(id, hits)| hits.iter().map(move |h| (id, *h)))
            .collect();
        ContactForces {
            recorded: self.model.output.fields.is_some(),
            pairs,
            walls,
        }
    }
}
