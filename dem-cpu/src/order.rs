//! Particle order, part of the list rebuild: the particles are re-sorted
//! along a Morton (Z-order) curve of a grid of cells about one interaction
//! range wide, so that particles close in space sit close in memory and the
//! force stage's reads of its neighbours hit the cache (LAMMPS' `atom_modify
//! sort`, HOOMD's particle sorter). Ties go to the lower id, so the order
//! depends only on the positions and ids: the same for any thread count.
//! `query` hands the state back in id order (lib.rs), so the order is
//! invisible outside the backend but for the rounding of the sums it sets.

use crate::contact_state::Springs;
use crate::particles::Particle;
use dem_core::position::Position;
use dem_core::real::Real;
use rayon::prelude::*;

/// Bits per axis of a Morton code: 21, so that three fit in 63 bits (2 million
/// cells a side; coordinates beyond are clamped and only lose locality).
const BITS: u32 = 21;

/// Spreads the low 21 bits of `x` three apart (bit k goes to bit 3k).
fn spread(x: u64) -> u64 {
    let mut x = x & ((1 << BITS) - 1);
    x = (x | x << 32) & 0x001f_0000_0000_ffff;
    x = (x | x << 16) & 0x001f_0000_ff00_00ff;
    x = (x | x << 8) & 0x100f_00f0_0f00_f00f;
    x = (x | x << 4) & 0x10c3_0c30_c30c_30c3;
    x = (x | x << 2) & 0x1249_2492_4924_9249;
    x
}

/// The Morton code of cell (i, j, k).
pub fn morton(c: [u64; 3]) -> u64 {
    spread(c[0]) | spread(c[1]) << 1 | spread(c[2]) << 2
}

/// Sorts `particles` (and each particle's springs with it) along the Morton
/// curve of cells of side `cell`; returns whether the order changed.
pub fn sort_by_space<R: Real>(
    particles: &mut Vec<Particle<R>>,
    springs: Option<&mut Vec<Springs<R>>>,
    cell: R,
) -> bool {
    let Some(first) = particles.first() else {
        return false;
    };
    let lo = particles
        .iter()
        .fold(first.pos.approx(), |lo, p| lo.inf(&p.pos.approx()));
    let inv_cell = (R::one() / cell).to_f64();
    let limit = ((1u64 << BITS) - 1) as f64;
    let keys: Vec<(u64, u32)> = particles
        .par_iter()
        .map(|p| {
            let c = [0, 1, 2].map(|k| {
                ((p.pos.approx()[k] - lo[k]).to_f64() * inv_cell)
                    .floor()
                    .clamp(0.0, limit) as u64
            });
            (morton(c), p.id)
        })
        .collect();
    if keys.windows(2).all(|w| w[0] <= w[1]) {
        return false;
    }
    let mut order: Vec<u32> = (0..particles.len() as u32).collect();
    order.par_sort_unstable_by_key(|&i| keys[i as usize]);
    *particles = order.par_iter().map(|&i| particles[i as usize]).collect();
    if let Some(springs) = springs {
        let mut old = std::mem::take(springs);
        *springs = order
            .iter()
            .map(|&i| std::mem::take(&mut old[i as usize]))
            .collect();
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn morton_interleaves_the_bits_of_the_three_axes() {
        assert_eq!(morton([1, 0, 0]), 0b001);
        assert_eq!(morton([0, 1, 0]), 0b010);
        assert_eq!(morton([0, 0, 1]), 0b100);
        assert_eq!(morton([3, 0, 0]), 0b001_001);
        assert_eq!(morton([0b101, 0b011, 0b110]), 0b101_110_011);
        let top = (1u64 << BITS) - 1;
        assert_eq!(morton([top, top, top]), (1u64 << 63) - 1);
    }

    #[test]
    fn the_curve_visits_each_octant_before_the_next() {
        // Every cell of the 2x2x2 block at the origin comes before any cell outside it.
        let inside: Vec<u64> = (0..8)
            .map(|b| morton([b & 1, (b >> 1) & 1, (b >> 2) & 1]))
            .collect();
        assert_eq!(inside.iter().max(), Some(&7));
        assert!(morton([2, 0, 0]) > 7 && morton([0, 0, 2]) > 7);
    }
}
