//! The floating-point type of a backend, and the trait of how it holds a
//! particle's position (f64: a plain vector, here; f32: voxels, position.rs).
//!
//! The CPU reference runs in `f64`; the same code instantiated with `f32`
//! computes what the GPU shaders compute, so the two can be compared without a GPU.

use nalgebra::{RealField, Vector3};

/// A floating-point type the physics can run in: `f32` or `f64`.
pub trait Real: RealField + Copy + Send + Sync + std::fmt::Debug + 'static {
    /// How a particle's position is held (dem-core `position`): a plain
    /// vector in f64, a voxel and an offset in f32.
    type Pos: Position<Self>;
    fn of(x: f64) -> Self;
    fn to_f64(self) -> f64;
}

impl Real for f64 {
    type Pos = Vector3<f64>;
    #[inline(always)]
    fn of(x: f64) -> Self {
        x
    }
    #[inline(always)]
    fn to_f64(self) -> f64 {
        self
    }
}

/// Converts a vector given in `f64` (the scene's type) to the backend's type.
#[inline]
pub fn vec_of<R: Real>(v: [f64; 3]) -> Vector3<R> {
    Vector3::new(R::of(v[0]), R::of(v[1]), R::of(v[2]))
}

/// Converts a backend vector back to plain `f64` components.
#[inline]
pub fn vec_to_f64<R: Real>(v: &Vector3<R>) -> [f64; 3] {
    [v.x.to_f64(), v.y.to_f64(), v.z.to_f64()]
}

/// A particle's position in a backend's real type `R`.
pub trait Position<R: Real>: Copy + std::fmt::Debug + PartialEq + Send + Sync + 'static {
    /// The position `x` (m) with voxels of size `voxel` (a power of two, m).
    fn from_f64(x: [f64; 3], voxel: f64) -> Self;
    /// The position in f64 (rounded once where the offset's low bits fall
    /// below the centre's f64 spacing; [`Position::to_parts`] is exact).
    fn to_f64(&self) -> [f64; 3];
    /// The position as two parts whose sum it is, each exact in f64: a
    /// checkpoint's (the voxel's centre and the offset; f64: the position and 0).
    fn to_parts(&self) -> ([f64; 3], [f64; 3]);
    /// The position whose [`Position::to_parts`] these are, to the same bits
    /// (parts that are not a canonical pair are brought to one).
    fn from_parts(centre: [f64; 3], offset: [f64; 3], voxel: f64) -> Self;
    /// The position rounded to `R`: for cells, sinks, bounds and energies, which
    /// need no more than its own spacing.
    fn approx(&self) -> Vector3<R>;
    /// `to - self`, accurate to the spacing of the result, not of the positions.
    fn to(&self, to: &Self) -> Vector3<R>;
    /// Moves the position by `dx` (a step's drift).
    fn advance(&mut self, dx: &Vector3<R>, voxel: R);
    /// Where a contact of this body with `other` is evaluated: the two centres
    /// in one frame. f32: this body at the origin, the other at the relative
    /// vector; f64 (whose spacing resolves any contact anywhere): the world,
    /// as the reference always computed it.
    fn pair_frame(&self, other: &Self) -> (Vector3<R>, Vector3<R>);
    /// The position itself where it is a plain world vector (f64), so that a
    /// hot loop reads it in place instead of copying it into a frame.
    fn as_vector(&self) -> Option<&Vector3<R>>;
    /// Whether a wall element is held relative to its own origin
    /// (physics `geometry::element_origin`) and a particle placed in that frame by a
    /// difference of positions (f32), or both stay in the world frame (f64).
    const ELEMENT_FRAMES: bool;
}

/// A plain vector: the f64 reference's positions (and plain f32, for tests
/// that show what the voxels change).
impl<R: Real> Position<R> for Vector3<R> {
    #[inline(always)]
    fn from_f64(x: [f64; 3], _voxel: f64) -> Self {
        vec_of(x)
    }
    #[inline(always)]
    fn to_f64(&self) -> [f64; 3] {
        vec_to_f64(self)
    }
    fn to_parts(&self) -> ([f64; 3], [f64; 3]) {
        (vec_to_f64(self), [0.0; 3])
    }
    fn from_parts(centre: [f64; 3], offset: [f64; 3], _voxel: f64) -> Self {
        vec_of([0, 1, 2].map(|k| centre[k] + offset[k]))
    }
    #[inline(always)]
    fn approx(&self) -> Vector3<R> {
        *self
    }
    #[inline(always)]
    fn to(&self, to: &Self) -> Vector3<R> {
        to - self
    }
    #[inline(always)]
    fn advance(&mut self, dx: &Vector3<R>, _voxel: R) {
        *self += dx;
    }
    #[inline(always)]
    fn pair_frame(&self, other: &Self) -> (Vector3<R>, Vector3<R>) {
        (*self, *other)
    }
    #[inline(always)]
    fn as_vector(&self) -> Option<&Vector3<R>> {
        Some(self)
    }
    const ELEMENT_FRAMES: bool = false;
}
