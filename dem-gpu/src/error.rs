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

/// An adapter that cannot run the GPU backend. (The same fields and wording
/// as a `MachineError`, should dem-core get one.)
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct DeviceError {
    /// What was asked for: "the adapter llvmpipe (...)".
    pub resource: String,
    pub problem: String,
    pub fix: String,
}

impl fmt::Display for DeviceError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{}: {}\n  fix: {}",
            self.resource, self.problem, self.fix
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
    /// adapter problem is placed at the adapter.
    pub fn into_scene_error(self) -> SceneError {
        match self {
            GpuError::Scene(e) => e,
            GpuError::Device(e) => SceneError::new(e.resource, e.problem, e.fix),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_adapter_problem_reads_the_same_as_a_scene_error() {
        let e = GpuError::from(DeviceError {
            resource: "the adapter llvmpipe".into(),
            problem: "it binds 16 storage buffers per shader; the GPU backend needs 18".into(),
            fix: "use another adapter or the CPU backend".into(),
        });
        let text = e.to_string();
        assert!(text.contains("llvmpipe") && text.contains("fix: use another adapter"));
        let s = e.into_scene_error();
        assert_eq!(s.place, "the adapter llvmpipe");
        assert!(s.problem.contains("16 storage buffers"));
    }

    #[test]
    fn library_messages_name_no_command_line_flags() {
        // The command-line tool adds its own flag hints.
        let sources = [
            crate::device::HOW_TO_GET_AN_ADAPTER,
            include_str!("upload.rs"),
            include_str!("readback.rs"),
            include_str!("backend.rs"),
            include_str!("device.rs"),
        ];
        for s in sources {
            assert!(!s.contains(concat!("--", "backend")), "{s}");
        }
    }
}
