//! Finding a GPU (or a software Vulkan device) and talking to it: the adapter
//! choice, buffers in and out, one-off kernels for the shader-level tests, and
//! [`compose`], which joins WGSL sources into one module (WGSL has no `#include`).

use bytemuck::Pod;
use std::fmt;
use wgpu::util::DeviceExt;

/// The features that stage timing needs (timing.rs).
pub const FEATURES: wgpu::Features =
    wgpu::Features::TIMESTAMP_QUERY.union(wgpu::Features::TIMESTAMP_QUERY_INSIDE_PASSES);

/// Environment variable that turns a missing adapter into a test failure
/// (`.ci/run` sets it: CI has lavapipe, so GPU tests must run there, not skip).
pub const REQUIRE_GPU_VAR: &str = "DEM_REQUIRE_GPU";

/// What to tell a user whose machine offers no adapter.
pub const HOW_TO_GET_AN_ADAPTER: &str = "install a Vulkan, Metal or DirectX 12 driver for your GPU; on a machine without a GPU, Mesa's software Vulkan device works (Debian/Ubuntu: apt-get install mesa-vulkan-drivers); or use the CPU backend";

/// No usable adapter, or the device would not start.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct NoGpu {
    pub problem: String,
}

impl fmt::Display for NoGpu {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {HOW_TO_GET_AN_ADAPTER}", self.problem)
    }
}

impl std::error::Error for NoGpu {}

/// Gives the process a private runtime folder when `XDG_RUNTIME_DIR` is not
/// set or is not a folder: the Vulkan loader's Wayland client prints
/// "XDG_RUNTIME_DIR is invalid" twice on every start from a plain shell (a
/// cron job, ssh, a container) otherwise. The folder is
/// `$TMPDIR/dem-runtime-<uid>`, mode 0700, made once; a failure to make it
/// leaves the environment as it was (the message is harmless).
fn private_runtime_dir() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        let set =
            std::env::var_os("XDG_RUNTIME_DIR").is_some_and(|d| std::path::Path::new(&d).is_dir());
        if set {
            return;
        }
        #[cfg(unix)]
        {
            use std::os::unix::fs::{DirBuilderExt, MetadataExt, PermissionsExt};
            let uid = std::fs::metadata("/proc/self").map_or(0, |m| m.uid());
            let dir = std::env::temp_dir().join(format!("dem-runtime-{uid}"));
            // Made now, or before by another run of this user: used if it is ours alone.
            let _ = std::fs::DirBuilder::new().mode(0o700).create(&dir);
            let ours = std::fs::metadata(&dir)
                .is_ok_and(|m| m.is_dir() && m.uid() == uid && m.permissions().mode() & 0o077 == 0);
            if ours {
                // Set before wgpu or the driver start: every device of this
                // crate opens here, after this call, and Rust's own reads of
                // the environment are locked against this write.
                std::env::set_var("XDG_RUNTIME_DIR", &dir);
            }
        }
    });
}

/// An open device and its queue (cheap to clone: handles).
#[derive(Clone)]
pub struct Gpu {
    pub device: wgpu::Device,
    pub queue: wgpu::Queue,
    pub info: wgpu::AdapterInfo,
    pub limits: wgpu::Limits,
}

impl Gpu {
    /// Opens the best adapter there is: `WGPU_ADAPTER_NAME` (a part of its
    /// name) if set, else a discrete GPU before an integrated one before a
    /// software device; native APIs before OpenGL. `WGPU_BACKEND` restricts the
    /// APIs (e.g. `vulkan`). The device gets the adapter's own limits, not the
    /// WebGPU defaults (which cap a binding at 128 MiB), and timestamp queries
    /// inside passes where the adapter has them (for the per-stage times).
    pub fn new() -> Result<Gpu, NoGpu> {
        Gpu::with_stage_times(true)
    }

    /// [`new`](Self::new), asking for the timestamp queries that time the
    /// step's stages only if `stage_times` (without them a backend on this
    /// device puts all its time in `StageTimes::unattributed`).
    pub fn with_stage_times(stage_times: bool) -> Result<Gpu, NoGpu> {
        private_runtime_dir();
        let instance =
            wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
        let backends = wgpu::Backends::from_env().unwrap_or(wgpu::Backends::all());
        let adapters = pollster::block_on(instance.enumerate_adapters(backends));
        let wanted = std::env::var("WGPU_ADAPTER_NAME")
            .ok()
            .map(|s| s.to_lowercase());
        let adapter = adapters
            .into_iter()
            .filter(|a| {
                let info = a.get_info();
                wanted
                    .as_ref()
                    .is_none_or(|w| info.name.to_lowercase().contains(w))
                    && a.get_downlevel_capabilities()
                        .flags
                        .contains(wgpu::DownlevelFlags::COMPUTE_SHADERS)
            })
            .min_by_key(|a| rank(&a.get_info()))
            .ok_or_else(|| NoGpu {
                problem: match &wanted {
                    Some(w) => {
                        format!("no GPU adapter with compute shaders matches WGPU_ADAPTER_NAME={w}")
                    }
                    None => "no GPU adapter with compute shaders was found".into(),
                },
            })?;
        let info = adapter.get_info();
        let limits = adapter.limits();
        let timestamps = if stage_times && adapter.features().contains(FEATURES) {
            FEATURES
        } else {
            wgpu::Features::empty()
        };
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("dem-gpu"),
            required_features: timestamps,
            required_limits: limits.clone(),
            ..Default::default()
        }))
        .map_err(|e| NoGpu {
            problem: format!("the adapter {} would not open a device: {e}", info.name),
        })?;
        Ok(Gpu {
            device,
            queue,
            info,
            limits,
        })
    }

    /// The device for a test, or `None` (the test then skips, saying so)
    /// when there is none and `DEM_REQUIRE_GPU` is not set. With it set, a
    /// missing adapter fails the test.
    ///
    /// Test scaffolding, not part of the backend's API: it is public (and
    /// hidden from the docs) because other crates' integration tests call it
    /// (dem-validate's tests/cli.rs and tests/compare.rs), and tests of another
    /// crate can only see public items.
    #[doc(hidden)]
    pub fn for_tests() -> Option<Gpu> {
        match Gpu::new() {
            Ok(gpu) => Some(gpu),
            Err(e) if std::env::var_os(REQUIRE_GPU_VAR).is_some() => {
                panic!("{REQUIRE_GPU_VAR} is set but there is no GPU: {e}")
            }
            Err(e) => {
                eprintln!("skipped, no GPU: {e} (set {REQUIRE_GPU_VAR}=1 to make this a failure)");
                None
            }
        }
    }

    /// Whether the adapter is a software device on the CPU (Mesa's llvmpipe):
    /// right for tests, far slower than the CPU backend for runs.
    pub fn is_software(&self) -> bool {
        self.info.device_type == wgpu::DeviceType::Cpu
    }

    /// One line naming the adapter, for reports.
    pub fn describe(&self) -> String {
        format!(
            "{} ({:?}, {:?})",
            self.info.name, self.info.device_type, self.info.backend
        )
    }

    /// A storage buffer holding `data` (at least one zeroed element and 16
    /// bytes: a binding may not be smaller than the element the shader declares).
    pub fn storage<T: Pod>(&self, label: &str, data: &[T]) -> wgpu::Buffer {
        let mut bytes = bytemuck::cast_slice::<T, u8>(data).to_vec();
        let least = std::mem::size_of::<T>().max(16);
        bytes.resize(bytes.len().max(least).next_multiple_of(4), 0);
        self.device
            .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some(label),
                contents: &bytes,
                usage: wgpu::BufferUsages::STORAGE
                    | wgpu::BufferUsages::COPY_SRC
                    | wgpu::BufferUsages::COPY_DST,
            })
    }

    /// A zeroed storage buffer of `bytes` bytes (at least 16).
    pub fn zeroed(&self, label: &str, bytes: u64) -> wgpu::Buffer {
        self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some(label),
            size: bytes.max(16).next_multiple_of(4),
            usage: wgpu::BufferUsages::STORAGE
                | wgpu::BufferUsages::COPY_SRC
                | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        })
    }

    /// Copies the first `count` elements of `buffer` back to the host (waits for the device).
    pub fn read<T: Pod>(&self, buffer: &wgpu::Buffer, count: usize) -> Vec<T> {
        let bytes = (count * std::mem::size_of::<T>()) as u64;
        if bytes == 0 {
            return Vec::new();
        }
        let staging = self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("read back"),
            size: bytes.next_multiple_of(wgpu::COPY_BUFFER_ALIGNMENT),
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let mut encoder = self.device.create_command_encoder(&Default::default());
        encoder.copy_buffer_to_buffer(buffer, 0, &staging, 0, staging.size());
        self.queue.submit([encoder.finish()]);
        let slice = staging.slice(..);
        slice.map_async(wgpu::MapMode::Read, |r| {
            r.expect("mapping a read-back buffer");
        });
        self.device
            .poll(wgpu::PollType::wait_indefinitely())
            .expect("waiting for the device");
        let view = slice.get_mapped_range().expect("mapped read-back buffer");
        let out = bytemuck::cast_slice::<u8, T>(&view[..bytes as usize]).to_vec();
        drop(view);
        staging.unmap();
        out
    }

    /// A compute pipeline for `entry` of `source`, its layout taken from the
    /// shader (only the bindings that entry uses).
    pub fn pipeline(&self, source: &str, entry: &str) -> wgpu::ComputePipeline {
        let module = self
            .device
            .create_shader_module(wgpu::ShaderModuleDescriptor {
                label: Some(entry),
                source: wgpu::ShaderSource::Wgsl(source.into()),
            });
        self.device
            .create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                label: Some(entry),
                layout: None,
                module: &module,
                entry_point: Some(entry),
                compilation_options: Default::default(),
                cache: None,
            })
    }

    /// Binds `buffers` to bindings 0, 1, ... of `group` of `pipeline`.
    pub fn bind(
        &self,
        pipeline: &wgpu::ComputePipeline,
        group: u32,
        buffers: &[&wgpu::Buffer],
    ) -> wgpu::BindGroup {
        self.bind_layout(&pipeline.get_bind_group_layout(group), None, buffers)
    }

    /// Binds `buffers` to bindings 0, 1, ... of `layout`.
    pub fn bind_layout(
        &self,
        layout: &wgpu::BindGroupLayout,
        label: Option<&str>,
        buffers: &[&wgpu::Buffer],
    ) -> wgpu::BindGroup {
        let entries: Vec<wgpu::BindGroupEntry> = buffers
            .iter()
            .enumerate()
            .map(|(i, b)| wgpu::BindGroupEntry {
                binding: i as u32,
                resource: b.as_entire_binding(),
            })
            .collect();
        self.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label,
            layout,
            entries: &entries,
        })
    }

    /// Runs `entry` of `source` once over `threads` invocations (workgroups of
    /// [`WORKGROUP`]), with `groups[g]` bound to group g, and waits. For the
    /// shader-level tests, which check each WGSL function against its Rust twin.
    pub fn run_once(&self, source: &str, entry: &str, groups: &[&[&wgpu::Buffer]], threads: u32) {
        let pipeline = self.pipeline(source, entry);
        let binds: Vec<wgpu::BindGroup> = groups
            .iter()
            .enumerate()
            .map(|(g, b)| self.bind(&pipeline, g as u32, b))
            .collect();
        let mut encoder = self.device.create_command_encoder(&Default::default());
        {
            let mut pass = encoder.begin_compute_pass(&Default::default());
            pass.set_pipeline(&pipeline);
            for (g, b) in binds.iter().enumerate() {
                pass.set_bind_group(g as u32, b, &[]);
            }
            let (x, y) = workgroups(threads);
            pass.dispatch_workgroups(x, y, 1);
        }
        self.queue.submit([encoder.finish()]);
        self.device
            .poll(wgpu::PollType::wait_indefinitely())
            .expect("waiting for the device");
    }
}

/// Invocations per workgroup of every 1-D kernel (the `@workgroup_size` in the shaders).
pub const WORKGROUP: u32 = 64;

/// Workgroups in x and y that cover `threads` invocations: a dispatch has at most
/// 65535 groups per dimension, so beyond about 4 M particles the grid goes 2-D.
/// Kernels compute their index as `gid.x + gid.y * num_workgroups.x * WORKGROUP`.
pub fn workgroups(threads: u32) -> (u32, u32) {
    let groups = threads.div_ceil(WORKGROUP).max(1);
    let x = groups.min(65535);
    (x, groups.div_ceil(x))
}

/// Adapters in order of preference: the kind of device, then native APIs before GL.
fn rank(info: &wgpu::AdapterInfo) -> (u8, u8) {
    let kind = match info.device_type {
        wgpu::DeviceType::DiscreteGpu => 0,
        wgpu::DeviceType::IntegratedGpu => 1,
        wgpu::DeviceType::VirtualGpu => 2,
        wgpu::DeviceType::Cpu => 3,
        wgpu::DeviceType::Other => 4,
    };
    let api = match info.backend {
        wgpu::Backend::Vulkan | wgpu::Backend::Metal | wgpu::Backend::Dx12 => 0,
        _ => 1,
    };
    (kind, api)
}

/// Joins WGSL sources into one module, in order.
pub fn compose(parts: &[&str]) -> String {
    parts.join("\n")
}
