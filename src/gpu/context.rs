//! A headless wgpu device chosen from the environment (`WGPU_BACKEND=vulkan|gl`).

use serde::Serialize;

use crate::error::{Error, Result};

/// What adapter a frame was drawn on; reported in every output file.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct AdapterReport {
    pub name: String,
    pub backend: String,
    pub device_type: DeviceKind,
    pub driver: String,
    pub timestamps: bool,
    /// Reflected passes clip by clip distances (else by `discard`).
    pub clip_distances: bool,
    pub depth_format: String,
    /// The scene passes write their fragments' depth themselves (`frag_depth`): on GL, wgpu's
    /// shader translation rewrites clip z as 2z − w, which rounds reversed-Z's small depths to
    /// the float spacing of −1 — a 24-bit fixed-point buffer in effect (docs/PLATFORM.md).
    pub exact_depth: bool,
    /// Draws are issued as indirect multi-draws from one argument buffer (else one call per
    /// index range).
    pub indirect: bool,
    /// Compute shaders run (the occlusion test needs them).
    pub compute: bool,
}

/// What kind of device an adapter is (wgpu's `DeviceType`, spelled once for reports).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum DeviceKind {
    Discrete,
    Integrated,
    Virtual,
    Cpu,
    Other,
}

crate::util::named_enum!(DeviceKind {
    Discrete => "discrete",
    Integrated => "integrated",
    Virtual => "virtual",
    Cpu => "cpu",
    Other => "other",
});

impl From<wgpu::DeviceType> for DeviceKind {
    fn from(t: wgpu::DeviceType) -> Self {
        match t {
            wgpu::DeviceType::DiscreteGpu => DeviceKind::Discrete,
            wgpu::DeviceType::IntegratedGpu => DeviceKind::Integrated,
            wgpu::DeviceType::VirtualGpu => DeviceKind::Virtual,
            wgpu::DeviceType::Cpu => DeviceKind::Cpu,
            wgpu::DeviceType::Other => DeviceKind::Other,
        }
    }
}

impl AdapterReport {
    /// The adapter as reports name it: its name and backend (llvmpipe runs both GL and Vulkan,
    /// and their timings differ).
    pub fn label(&self) -> String {
        format!("{} ({})", self.name, self.backend)
    }

    /// A CPU implementation (Mesa's lavapipe or llvmpipe), where per-pixel work dominates and
    /// the ray ID source beats the GPU one. Mesa's GL driver reports its type as `Other`, hence
    /// the name test.
    pub fn is_cpu(&self) -> bool {
        self.device_type == DeviceKind::Cpu || self.name.contains("llvmpipe") || self.name.contains("lavapipe")
    }
}

pub struct GpuContext {
    pub device: wgpu::Device,
    pub queue: wgpu::Queue,
    pub adapter: wgpu::Adapter,
    pub report: AdapterReport,
    pub depth_format: wgpu::TextureFormat,
}

const NO_ADAPTER_HELP: &str = "no GPU adapter found. Without a GPU, install Mesa's CPU drivers: \
    `apt-get install mesa-vulkan-drivers libvulkan1` (Vulkan, lavapipe) or \
    `apt-get install libegl1 libegl-mesa0 libgl1-mesa-dri` (GL, llvmpipe); \
    WGPU_BACKEND=vulkan|gl picks one";

impl GpuContext {
    /// The adapter the environment asks for (`WGPU_BACKEND`), else the default one.
    pub fn new() -> Result<GpuContext> {
        ensure_runtime_dir();
        let instance = wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle().with_env());
        let adapter = pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions {
            power_preference: wgpu::PowerPreference::HighPerformance,
            force_fallback_adapter: false,
            compatible_surface: None,
            ..Default::default()
        }))
        .map_err(|e| Error::Gpu(format!("{NO_ADAPTER_HELP} ({e})")))?;
        GpuContext::from_adapter(adapter)
    }

    /// One context per adapter present on each of the given backends (tests run on all).
    pub fn all(backends: wgpu::Backends) -> Vec<Result<GpuContext>> {
        ensure_runtime_dir();
        let instance = wgpu::Instance::new(wgpu::InstanceDescriptor {
            backends,
            ..wgpu::InstanceDescriptor::new_without_display_handle()
        });
        pollster::block_on(instance.enumerate_adapters(backends)).into_iter().map(GpuContext::from_adapter).collect()
    }

    pub fn from_adapter(adapter: wgpu::Adapter) -> Result<GpuContext> {
        let info = adapter.get_info();
        let features = adapter.features();
        let mut required = wgpu::Features::empty();
        let timestamps = features.contains(wgpu::Features::TIMESTAMP_QUERY);
        if timestamps {
            required |= wgpu::Features::TIMESTAMP_QUERY;
        }
        let clip_distances = features.contains(wgpu::Features::CLIP_DISTANCES);
        if clip_distances {
            required |= wgpu::Features::CLIP_DISTANCES;
        }
        // Reversed-Z wants a float depth buffer; fall back to 24-bit where D32S8 is missing.
        let depth_format = if features.contains(wgpu::Features::DEPTH32FLOAT_STENCIL8) {
            required |= wgpu::Features::DEPTH32FLOAT_STENCIL8;
            wgpu::TextureFormat::Depth32FloatStencil8
        } else {
            wgpu::TextureFormat::Depth24PlusStencil8
        };
        let mut limits = wgpu::Limits::downlevel_defaults().using_resolution(adapter.limits());
        // The occlusion test binds nine storage buffers and the scene's whole index list.
        let offered = adapter.limits();
        limits.max_storage_buffers_per_shader_stage = offered
            .max_storage_buffers_per_shader_stage
            .min(crate::gpu::frame::occlusion::STORAGE_BUFFERS)
            .max(limits.max_storage_buffers_per_shader_stage);
        limits.max_storage_buffer_binding_size =
            offered.max_storage_buffer_binding_size.max(limits.max_storage_buffer_binding_size);
        let downlevel = adapter.get_downlevel_capabilities().flags;
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("mirrorvis"),
            required_features: required,
            required_limits: limits,
            ..Default::default()
        }))
        .map_err(|e| Error::Gpu(format!("adapter '{}' ({:?}) refused a device: {e}", info.name, info.backend)))?;
        device.on_uncaptured_error(std::sync::Arc::new(|e| log::error!("wgpu: {e}")));
        let report = AdapterReport {
            name: info.name.clone(),
            backend: format!("{:?}", info.backend).to_lowercase(),
            device_type: info.device_type.into(),
            driver: format!("{} {}", info.driver, info.driver_info).trim().to_string(),
            timestamps,
            clip_distances,
            depth_format: format!("{depth_format:?}"),
            exact_depth: info.backend == wgpu::Backend::Gl,
            indirect: downlevel.contains(wgpu::DownlevelFlags::INDIRECT_EXECUTION),
            compute: downlevel.contains(wgpu::DownlevelFlags::COMPUTE_SHADERS),
        };
        Ok(GpuContext { device, queue, adapter, report, depth_format })
    }

    /// Waits for all submitted work.
    pub fn wait(&self) {
        let _ = self.device.poll(wgpu::PollType::wait_indefinitely());
    }
}

/// Mesa's loaders print "XDG_RUNTIME_DIR is invalid or not set" on every run where it is unset
/// (containers, CI), even a successful one, which reads as a failure. Where it is unset or not
/// a folder, it is pointed at a private folder of our own before the first instance exists.
fn ensure_runtime_dir() {
    let valid = std::env::var_os("XDG_RUNTIME_DIR").is_some_and(|d| std::path::Path::new(&d).is_dir());
    if valid {
        return;
    }
    // One folder per user (not per process: nothing accumulates in the temp dir).
    #[cfg(unix)]
    let user = {
        use std::os::unix::fs::MetadataExt;
        std::fs::metadata("/proc/self").map_or(0, |m| m.uid())
    };
    #[cfg(not(unix))]
    let user = 0;
    let dir = std::env::temp_dir().join(format!("mirrorvis-runtime-{user}"));
    if std::fs::create_dir_all(&dir).is_ok() {
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            let _ = std::fs::set_permissions(&dir, std::fs::Permissions::from_mode(0o700));
        }
        // Edition 2021: `set_var` is safe; nothing in this process reads the variable
        // concurrently (the GPU instance, its only reader, is created after this).
        std::env::set_var("XDG_RUNTIME_DIR", &dir);
    }
}
