//! Where a particle is, in the backend's real type, so that nearby positions
//! subtract accurately.
//!
//! In f64 a position is a plain vector. In f32 an absolute coordinate is
//! resolved only to its f32 spacing (3e-8 to 6e-8 m at 0.3 to 0.6 m), coarser
//! than a resting bead's overlap (m g / k = 1.3e-8 m in the lab hopper), so a
//! settled bed's contacts would sit at the edge of what f32 can see. Chrono's
//! DEM-Engine stores an integer voxel index and a position inside the voxel;
//! here ([`VoxelPos`]) the voxel is stored as its centre, an f32 multiple of a
//! power-of-two voxel size `V` (exact while |x| < 2^24 V: 262 km at V = 2^-6 m),
//! plus an f32 offset in [-V/2, V/2). Two voxel centres subtract exactly;
//! the offsets are resolved to f32 spacing at V/2; so a relative vector of
//! length d carries rounding at the f32 spacing of d and V, not of |x|
//! (docs/COMPARE.md, "Check 1"). Nothing here needs exact floating-point
//! tricks: every operation's error is bounded by the spacing of its own small
//! result, whatever a compiler fuses, which is why the same arithmetic holds
//! on any GPU (shaders/position.wgsl is the twin).
//!
//! The pair (centre, offset) is a function of the position alone: an offset
//! leaving [-V/2, V/2) moves to the next voxel at once. A checkpoint keeps the
//! two parts (`to_parts`), each exact in f64, and reads back the same bits:
//! their sum in f64 (`to_f64`) is exact only while the offset's lowest bit is
//! not below the centre's f64 spacing (an offset under about 2^-30 |x| loses
//! bits: 1e-9 m at 0.5 m).

pub use crate::real::Position;
use crate::real::{vec_of, vec_to_f64, Real};
use nalgebra::Vector3;

/// f32 holds its positions as voxels: its `Real` impl lives with them, so
/// that real.rs needs nothing from here.
impl Real for f32 {
    type Pos = VoxelPos;
    #[inline(always)]
    fn of(x: f64) -> Self {
        x as f32
    }
    #[inline(always)]
    fn to_f64(self) -> f64 {
        self as f64
    }
}

/// An f32 position: a voxel's centre and the offset from it.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct VoxelPos {
    /// A multiple of the voxel size, exact in f32.
    pub centre: Vector3<f32>,
    /// In [-V/2, V/2) on each axis.
    pub offset: Vector3<f32>,
}

impl Position<f32> for VoxelPos {
    fn from_f64(x: [f64; 3], voxel: f64) -> Self {
        let mut p = VoxelPos::default();
        for (k, x) in x.iter().enumerate() {
            // x / V and the floor are exact in f64; so is x - centre.
            let centre = voxel * (x / voxel + 0.5).floor();
            p.centre[k] = centre as f32;
            p.offset[k] = (x - centre) as f32;
        }
        // Rounding to f32 may put an offset at V/2 exactly.
        recentre(&mut p, voxel as f32);
        p
    }

    #[inline(always)]
    fn to_f64(&self) -> [f64; 3] {
        [0, 1, 2].map(|k| self.centre[k] as f64 + self.offset[k] as f64)
    }

    fn to_parts(&self) -> ([f64; 3], [f64; 3]) {
        (vec_to_f64(&self.centre), vec_to_f64(&self.offset))
    }

    fn from_parts(centre: [f64; 3], offset: [f64; 3], voxel: f64) -> Self {
        let mut p = VoxelPos {
            centre: vec_of(centre),
            offset: vec_of(offset),
        };
        recentre(&mut p, voxel as f32);
        p
    }

    #[inline(always)]
    fn approx(&self) -> Vector3<f32> {
        self.centre + self.offset
    }

    #[inline(always)]
    fn to(&self, to: &Self) -> Vector3<f32> {
        (to.centre - self.centre) + (to.offset - self.offset)
    }

    #[inline(always)]
    fn advance(&mut self, dx: &Vector3<f32>, voxel: f32) {
        self.offset += dx;
        recentre(self, voxel);
    }

    #[inline(always)]
    fn pair_frame(&self, other: &Self) -> (Vector3<f32>, Vector3<f32>) {
        (Vector3::zeros(), self.to(other))
    }

    #[inline(always)]
    fn as_vector(&self) -> Option<&Vector3<f32>> {
        None
    }

    const ELEMENT_FRAMES: bool = true;
}

/// Moves an offset outside [-V/2, V/2) into its voxel. Each subtraction is
/// exact (the offset and V are within a factor of two), so no bit is lost;
/// a step moves a particle far less than a voxel, so a loop runs once at most.
/// A runaway jump of two voxels or more (which the guards then stop) is
/// moved in one go, and a non-finite offset is left for the checks to find.
#[inline(always)]
fn recentre(p: &mut VoxelPos, voxel: f32) {
    let half = 0.5 * voxel;
    for k in 0..3 {
        // (Written so that a NaN takes this branch too, and is left there.)
        if p.offset[k].abs() >= 2.0 * voxel || p.offset[k].is_nan() {
            if !p.offset[k].is_finite() {
                continue;
            }
            // Ties to even, as WGSL's round.
            let n = (p.offset[k] / voxel).round_ties_even() * voxel;
            // An offset beyond f32's range over V (a runaway of 1e38 V) has no
            // voxel: left as it is, as a non-finite one (no endless loop).
            if !n.is_finite() {
                continue;
            }
            p.offset[k] -= n;
            p.centre[k] += n;
        }
        while p.offset[k] >= half {
            p.offset[k] -= voxel;
            p.centre[k] += voxel;
        }
        while p.offset[k] < -half {
            p.offset[k] += voxel;
            p.centre[k] -= voxel;
        }
    }
}

/// The voxel size for particles whose smallest bounding diameter is
/// `min_diameter` (m): the largest power of two not above twice it, so that an
/// offset (at most V/2, a diameter) is resolved as finely as the relative
/// vector of two touching particles, whose rounding a contact has anyway; and
/// a particle within V/2 of the origin is held exactly as a plain f32 (its
/// voxel's centre 0), as tests and closed-form scenes place their bodies (1 m
/// without particles).
pub fn voxel_size(min_diameter: f64) -> f64 {
    if min_diameter.is_finite() && min_diameter > 0.0 {
        2f64.powi((2.0 * min_diameter).log2().floor() as i32)
    } else {
        1.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::SplitMix64;

    const V: f64 = 1.0 / 256.0;

    #[test]
    fn voxels_are_powers_of_two_not_above_twice_the_diameter() {
        assert_eq!(voxel_size(0.008), 1.0 / 64.0);
        assert_eq!(voxel_size(1.0 / 128.0), 1.0 / 64.0);
        assert_eq!(voxel_size(0.3), 0.5);
        assert_eq!(voxel_size(0.0), 1.0);
        assert_eq!(voxel_size(f64::NAN), 1.0);
    }

    /// From f64 and back: within the f32 spacing of the offset (V/2: 7e-11 m
    /// here), and the pair read back from its own f64 value is the same bits.
    #[test]
    fn an_f64_position_round_trips() {
        let mut rng = SplitMix64::new(3);
        for _ in 0..10_000 {
            let x = [0, 1, 2].map(|_| rng.range(-2.0, 2.0));
            let p = VoxelPos::from_f64(x, V);
            let back = p.to_f64();
            for k in 0..3 {
                assert!((back[k] - x[k]).abs() <= 0.5 * V * f32::EPSILON as f64 * 0.5);
                assert!(p.offset[k] >= -0.5 * V as f32 && p.offset[k] < 0.5 * V as f32);
                assert_eq!((p.centre[k] as f64 / V).fract(), 0.0);
            }
            assert_eq!(VoxelPos::from_f64(back, V), p, "at {x:?}");
            let (centre, offset) = p.to_parts();
            assert_eq!(VoxelPos::from_parts(centre, offset, V), p, "at {x:?}");
        }
    }

    /// A body a hair off a voxel's centre (a drift of 1e-12 m at 0.5 m): its
    /// offset's low bits lie below the f64 spacing at 0.5 m (2^-53 m), so the
    /// sum in f64 loses them and reads back as another offset; the parts, which
    /// checkpoints keep, read back to the same bits.
    #[test]
    fn a_tiny_offset_survives_its_parts_not_its_sum() {
        let p = VoxelPos {
            centre: Vector3::new(0.5, 0.25, 0.0),
            offset: Vector3::new(1.000_000_1e-12, 3.3e-13, 0.0),
        };
        let summed = VoxelPos::from_f64(p.to_f64(), V);
        assert_eq!(summed.centre, p.centre);
        assert_ne!(summed.offset[0], p.offset[0], "the f64 sum rounds");
        assert_ne!(summed.offset[1], p.offset[1], "the f64 sum rounds");
        // (The body at the origin's voxel keeps every bit: 0 + offset is exact.)
        assert_eq!(summed.offset[2], p.offset[2]);
        let (centre, offset) = p.to_parts();
        let back = VoxelPos::from_parts(centre, offset, V);
        assert_eq!(back, p);
        // f64 positions: the parts are the position and zero.
        let x = Vector3::new(0.5 + 1e-12, -0.3, 0.1);
        let (c, o) = Position::<f64>::to_parts(&x);
        assert_eq!(o, [0.0; 3]);
        assert_eq!(<Vector3<f64> as Position<f64>>::from_parts(c, o, V), x);
    }

    /// Two beads 8 mm apart at 0.5 m: the relative vector is the f64 one to
    /// the f32 spacing of 8 mm and of V (about 1e-9 m), where plain f32
    /// coordinates are off by the spacing at 0.5 m (6e-8 m).
    #[test]
    fn nearby_positions_subtract_to_the_spacing_of_their_difference() {
        let mut rng = SplitMix64::new(5);
        let mut worst: f64 = 0.0;
        let mut worst_plain: f64 = 0.0;
        for _ in 0..10_000 {
            let a = [0, 1, 2].map(|_| rng.range(0.3, 0.6));
            let dir = [0, 1, 2].map(|_| rng.range(-1.0, 1.0));
            let len = (dir[0] * dir[0] + dir[1] * dir[1] + dir[2] * dir[2]).sqrt();
            let b = [0, 1, 2].map(|k| a[k] + 0.008 * dir[k] / len);
            let exact = Vector3::from(b) - Vector3::from(a);
            let rel = VoxelPos::from_f64(a, V).to(&VoxelPos::from_f64(b, V));
            worst = worst.max((rel.cast::<f64>() - exact).amax());
            let plain = Vector3::from(b).cast::<f32>() - Vector3::from(a).cast::<f32>();
            worst_plain = worst_plain.max((plain.cast::<f64>() - exact).amax());
        }
        // Per component: two offsets (spacing at V/2, half each), their
        // difference (half the spacing at V) and the sum (half the spacing at 8 mm).
        let u = |x: f64| x * f32::EPSILON as f64;
        let bound = u(0.5 * V) + 0.5 * u(V) + 0.5 * u(0.008);
        assert!(worst <= bound, "{worst} > {bound}");
        assert!(worst_plain > 20.0 * bound, "plain f32 {worst_plain}");
    }

    /// A drift far below the f32 spacing of |x| is kept, to the rounding of
    /// each step's add at the offset's spacing (plain f32 loses it whole), and
    /// a drift across voxels moves the centre exactly.
    #[test]
    fn small_drifts_accumulate_and_cross_voxels() {
        let v = V as f32;
        let mut p = VoxelPos::from_f64([0.45, 0.45, 0.45], V);
        let mut plain = Vector3::new(0.45f32, 0.45, 0.45);
        let dx = Vector3::new(1e-9f32, -1e-9, 0.0);
        for _ in 0..1000 {
            p.advance(&dx, v);
            plain += dx;
        }
        let x = p.to_f64();
        // 1000 adds, each rounded to half the spacing at V/2 at most.
        let bound = 1000.0 * 0.5 * 0.5 * V * f32::EPSILON as f64 + 1e-15;
        let moved = 1000.0 * 1e-9f32 as f64;
        assert!((x[0] - 0.45 - moved).abs() < bound, "{}", x[0] - 0.45);
        assert!((x[1] - 0.45 + moved).abs() < bound);
        assert_eq!(plain.x, 0.45f32, "plain f32 keeps none of it");
        let start = p.to_f64();
        let step = Vector3::new(0.3 * v, -0.7 * v, 0.0);
        for _ in 0..20 {
            p.advance(&step, v);
            for k in 0..3 {
                assert!(p.offset[k] >= -0.5 * v && p.offset[k] < 0.5 * v);
            }
        }
        let end = p.to_f64();
        // Each add rounds at the spacing below V; each move to a voxel is exact.
        let bound = 20.0 * 0.5 * V * f32::EPSILON as f64;
        assert!((end[0] - start[0] - 20.0 * step.x as f64).abs() < bound);
        assert!((end[1] - start[1] - 20.0 * step.y as f64).abs() < bound);
        assert_eq!(VoxelPos::from_f64(end, V), p);
    }

    /// A runaway drift ends: a jump of many voxels lands in its voxel in one
    /// go; one beyond f32's range in voxels (3e38 m: offset / V overflows) and a
    /// non-finite one are left in the offset for the checks to stop the run.
    #[test]
    fn runaway_drifts_end() {
        let v = V as f32;
        let mut p = VoxelPos::from_f64([0.1, 0.2, 0.3], V);
        p.advance(&Vector3::new(1e3 * v + 0.25 * v, 0.0, 0.0), v);
        assert!(p.offset.x >= -0.5 * v && p.offset.x < 0.5 * v);
        let before = p;
        p.advance(&Vector3::new(0.0, 3e38, f32::INFINITY), v);
        assert_eq!(p.centre.x, before.centre.x);
        assert_eq!(p.centre.y, before.centre.y, "no voxel for 3e38 m");
        assert_eq!(p.offset.y, 3e38);
        assert_eq!(p.offset.z, f32::INFINITY);
    }
}
