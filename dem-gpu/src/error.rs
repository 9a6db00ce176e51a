//! Why a GPU backend could not be made: the scene asks for what the GPU
//! backend cannot do, or the adapter cannot run it at all. (No adapter at all
//! is [`NoGpu`](crate::device::NoGpu), from [`Gpu::new`](crate::device::Gpu::new).)

use dem_core::error::SceneError;
use std::fmt;

#[derive(Clone, Debug, PartialEq)]
pub enum GpuError {
    /// Something in the scene (too many polygon vertices, too many particles
    /// for this adapter's buffers), with where and the fix.
    Scene(SceneError),
    /// The adapter lacks what the GPU backend needs whatever the scene.
    Device(DeviceError),
}

/// An adapter that cannot run the GPU backend.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct DeviceError {
    pub adapter: String,
    pub problem: String,
    pub fix: String,
}

impl fmt::Display for DeviceError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "the adapter {}: {}\n  fix: {}",
            self.adapter, self.problem, self.fix
        )
    }
}

impl std::error::Error for DeviceError {}

impl fmt::Display for GpuError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            GpuError::Scene(e) => e.fmt(f),
            GpuError::Device(e) => e.fmt(f),
        }
    }
}

impl std::error::Error for GpuError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            GpuError::Scene(e) => Some(e),
            GpuError::Device(e) => Some(e),
        }
    }
}

impl From<SceneError> for GpuError {
    fn from(e: SceneError) -> Self {
        GpuError::Scene(e)
    }
}

impl From<DeviceError> for GpuError {
    fn from(e: DeviceError) -> Self {
        GpuError::Device(e)
    }
}

impl GpuError {
    /// As a [`SceneError`], for callers that take only those (the `Backend`
    /// trait's `reset`, [`GpuBackend::new`](crate::GpuBackend::new)): an
    /// adapter problem is placed at "the GPU adapter".
    pub fn into_scene_error(self) -> SceneError {
        match self {
            GpuError::Scene(e) => e,
            GpuError::Device(e) => {
                SceneError::new(format!("the GPU adapter {}", e.adapter), e.problem, e.fix)
            }
        }
    }
}
