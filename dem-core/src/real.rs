//! The floating-point type of a backend.
//!
//! The CPU reference runs in `f64`; the same code instantiated with `f32`
//! computes what the GPU shaders compute, so the two can be compared without a GPU.

use crate::position::{Position, VoxelPos};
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
