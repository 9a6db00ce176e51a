//! Opening a backend by name: the one place the tool turns `--backend` and
//! `--precision` into an engine, so that `run`, `bench` and `--compare` agree.

use crate::{BackendChoice, Failure, Precision};
use dem_core::{Backend, Model};
use dem_cpu::{CpuBackend, CpuOptions};
use dem_gpu::device::Gpu;
use dem_gpu::GpuBackend;

/// The GPU, or why there is none with the flag that runs without one.
pub fn gpu() -> Result<Gpu, Failure> {
    gpu_for("--backend gpu", "--backend cpu")
}

/// The GPU that `flag` asks for, or why there is none with the flag
/// `instead` that runs without one.
pub fn gpu_for(flag: &str, instead: &str) -> Result<Gpu, Failure> {
    Gpu::new()
        .map_err(|e| Failure::BadInput(format!("{flag}: {e} (on the command line: {instead})")))
}

/// A backend over `model` (which it takes, to save memory on large runs).
/// `auto` takes the GPU when there is one and says on stderr which it took.
pub fn open(
    choice: BackendChoice,
    precision: Option<Precision>,
    model: Model,
    options: CpuOptions,
) -> Result<Box<dyn Backend>, Failure> {
    let gpu = match choice {
        BackendChoice::Cpu => None,
        BackendChoice::Gpu => Some(gpu()?),
        BackendChoice::Auto => match Gpu::new() {
            // A software device (Mesa's llvmpipe) runs far slower than the CPU backend.
            Ok(gpu) if gpu.is_software() => {
                eprintln!(
                    "--backend auto: the only GPU is a software device ({}), using the CPU \
                     (--backend gpu runs on it)",
                    gpu.describe()
                );
                None
            }
            Ok(gpu) => {
                eprintln!("--backend auto: using the GPU {}", gpu.describe());
                Some(gpu)
            }
            Err(e) => {
                eprintln!("--backend auto: no GPU ({}), using the CPU", e.problem);
                None
            }
        },
    };
    // Without --precision each backend computes in its own type: the CPU in f64, the GPU in f32.
    Ok(match (gpu, precision) {
        (Some(gpu), None | Some(Precision::F32)) => Box::new(GpuBackend::new(&model, gpu)?),
        (Some(_), Some(Precision::F64)) if choice == BackendChoice::Gpu => {
            return Err(Failure::BadInput(
                "--backend gpu --precision f64: the GPU backend computes in f32\n  fix: leave out --precision, or use --backend cpu for f64".into(),
            ))
        }
        // auto with f64 asked for is the CPU: the GPU has no f64 path.
        (_, Some(Precision::F64)) | (None, None) => {
            Box::new(CpuBackend::<f64>::from_model(model, options)?)
        }
        (None, Some(Precision::F32)) => Box::new(CpuBackend::<f32>::from_model(model, options)?),
    })
}
