//! Adapter choice and the GPU context: device, queue, pipelines and bind-group layout, created
//! once and reused for every batch (tests hand one context to many runs).

use super::layout::{
    generic_specialise, specialised_source, validate_source, DispatchParams, Specialisation,
};
use crate::error::Error;
use crate::model::ModelKind;

/// Which adapters `GpuContext::new` may take.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum AdapterPreference {
    /// A hardware GPU if there is one, else a software adapter (lavapipe).
    Any,
    /// Only a hardware GPU.
    HardwareOnly,
}

/// A device with the integrator's pipelines.
pub struct GpuContext {
    pub device: wgpu::Device,
    pub queue: wgpu::Queue,
    pub info: wgpu::AdapterInfo,
    pub limits: wgpu::Limits,
    /// The one bind-group layout of every model's driver.
    pub(crate) layout: wgpu::BindGroupLayout,
    pipeline_layout: wgpu::PipelineLayout,
    pub workgroup_size: u32,
    /// How batches are specialised by default ([`Specialisation::Modes`]: a result depends on
    /// its instance alone, bit for bit; `Full` also folds what a batch's instances share, which
    /// is faster and moves results by f32 rounding, ≤ 1e-5 relative).
    pub specialisation: Specialisation,
    /// Pipelines by (model, `specialise` function), built on first use and kept for the life
    /// of the context: a sweep's batches share their specialisation and compile once.
    cache: std::sync::Mutex<PipelineCache>,
}

#[derive(Default)]
struct PipelineCache {
    built: std::collections::HashMap<(ModelKind, String), std::sync::Arc<Pipelines>>,
    /// Pipelines compiled so far and the seconds it took.
    compiled: usize,
    compile_seconds: f64,
}

/// A model's (init, integrate) pipelines.
pub(crate) struct Pipelines {
    pub(crate) init: wgpu::ComputePipeline,
    pub(crate) integrate: wgpu::ComputePipeline,
}

/// The driver's bindings: (binding, read-only) storage buffers; 4 is the dynamic-offset uniform.
const STORAGE_BINDINGS: [(u32, bool); 6] = [
    (0, true),
    (1, false),
    (2, false),
    (3, false),
    (5, true),
    (6, false),
];

/// The default workgroup size, chosen by measurement (benches/README.md).
pub const DEFAULT_WORKGROUP_SIZE: u32 = 64;

fn rank(t: wgpu::DeviceType) -> u32 {
    match t {
        wgpu::DeviceType::DiscreteGpu => 0,
        wgpu::DeviceType::IntegratedGpu => 1,
        wgpu::DeviceType::VirtualGpu => 2,
        wgpu::DeviceType::Other => 3,
        wgpu::DeviceType::Cpu => 4,
    }
}

/// Whether an adapter is real hardware.
pub fn is_hardware(info: &wgpu::AdapterInfo) -> bool {
    matches!(
        info.device_type,
        wgpu::DeviceType::DiscreteGpu
            | wgpu::DeviceType::IntegratedGpu
            | wgpu::DeviceType::VirtualGpu
    )
}

/// Every Vulkan adapter on the machine.
pub fn list_adapters() -> Vec<wgpu::AdapterInfo> {
    let instance = wgpu::Instance::new(wgpu::InstanceDescriptor {
        backends: wgpu::Backends::VULKAN,
        ..wgpu::InstanceDescriptor::new_without_display_handle()
    });
    pollster::block_on(instance.enumerate_adapters(wgpu::Backends::VULKAN))
        .iter()
        .map(|a| a.get_info())
        .collect()
}

impl GpuContext {
    /// Opens an adapter: the one `WGPU_ADAPTER_NAME` names (a case-insensitive substring), else
    /// the best by type (discrete, integrated, virtual, other, software).
    pub fn new(preference: AdapterPreference) -> Result<GpuContext, Error> {
        Self::with_workgroup_size(preference, DEFAULT_WORKGROUP_SIZE)
    }

    pub fn with_workgroup_size(
        preference: AdapterPreference,
        workgroup_size: u32,
    ) -> Result<GpuContext, Error> {
        let instance = wgpu::Instance::new(wgpu::InstanceDescriptor {
            backends: wgpu::Backends::VULKAN,
            ..wgpu::InstanceDescriptor::new_without_display_handle()
        });
        let mut adapters = pollster::block_on(instance.enumerate_adapters(wgpu::Backends::VULKAN));
        if adapters.is_empty() {
            return Err(Error::gpu(
                "no Vulkan adapter found (install a GPU driver, or Mesa's lavapipe with \
                 `apt-get install mesa-vulkan-drivers`, or use --backend cpu)",
            ));
        }
        let names: Vec<String> = adapters.iter().map(|a| a.get_info().name).collect();
        if let Ok(wanted) = std::env::var("WGPU_ADAPTER_NAME") {
            let w = wanted.to_lowercase();
            adapters.retain(|a| a.get_info().name.to_lowercase().contains(&w));
            if adapters.is_empty() {
                return Err(Error::gpu(format!(
                    "WGPU_ADAPTER_NAME = \"{wanted}\" matches none of the adapters: {}",
                    names.join(", ")
                )));
            }
        }
        if preference == AdapterPreference::HardwareOnly {
            adapters.retain(|a| is_hardware(&a.get_info()));
            if adapters.is_empty() {
                return Err(Error::gpu(format!(
                    "no hardware GPU among the adapters: {}",
                    names.join(", ")
                )));
            }
        }
        adapters.sort_by_key(|a| rank(a.get_info().device_type));
        let adapter = adapters.swap_remove(0);
        let info = adapter.get_info();
        // Ask for the adapter's own buffer limits: batches are split to fit them.
        let supported = adapter.limits();
        let limits = wgpu::Limits {
            max_storage_buffer_binding_size: supported.max_storage_buffer_binding_size,
            max_buffer_size: supported.max_buffer_size,
            max_compute_workgroups_per_dimension: supported.max_compute_workgroups_per_dimension,
            max_compute_invocations_per_workgroup: supported.max_compute_invocations_per_workgroup,
            max_compute_workgroup_size_x: supported.max_compute_workgroup_size_x,
            ..wgpu::Limits::default()
        };
        if workgroup_size == 0 || workgroup_size > limits.max_compute_workgroup_size_x {
            return Err(Error::input(format!(
                "workgroup size {workgroup_size} is not allowed on {}: 1 ≤ size ≤ {}",
                info.name, limits.max_compute_workgroup_size_x
            )));
        }
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("frictionmap"),
            required_limits: limits.clone(),
            ..Default::default()
        }))
        .map_err(|e| Error::gpu(format!("cannot open a device on {}: {e}", info.name)))?;

        let layout = bind_group_layout(&device);
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("frictionmap driver"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let ctx = GpuContext {
            device,
            queue,
            info,
            limits,
            layout,
            pipeline_layout,
            workgroup_size,
            specialisation: Specialisation::Modes,
            cache: Default::default(),
        };
        // Build the quarter car's pipelines now so that a broken driver fails at open.
        ctx.pipelines(ModelKind::QuarterCar)?;
        Ok(ctx)
    }

    /// A model's generic pipelines, built on first use.
    pub(crate) fn pipelines(&self, model: ModelKind) -> Result<std::sync::Arc<Pipelines>, Error> {
        self.pipelines_for(model, &generic_specialise(model))
    }

    /// A model's pipelines with a given `specialise` function, built on first use and cached.
    pub(crate) fn pipelines_for(
        &self,
        model: ModelKind,
        specialise: &str,
    ) -> Result<std::sync::Arc<Pipelines>, Error> {
        let key = (model, specialise.to_string());
        if let Some(p) = self.lock_cache().built.get(&key) {
            return Ok(p.clone());
        }
        let start = std::time::Instant::now();
        let built = std::sync::Arc::new(self.build_pipelines(model, specialise)?);
        let mut cache = self.lock_cache();
        cache.compiled += 1;
        cache.compile_seconds += start.elapsed().as_secs_f64();
        cache.built.insert(key, built.clone());
        Ok(built)
    }

    fn lock_cache(&self) -> std::sync::MutexGuard<'_, PipelineCache> {
        // A panic while holding the lock leaves a cache that is still consistent.
        self.cache.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// Pipelines compiled by this context so far, and the seconds that took.
    pub fn compile_stats(&self) -> (usize, f64) {
        let c = self.lock_cache();
        (c.compiled, c.compile_seconds)
    }

    fn build_pipelines(&self, model: ModelKind, specialise: &str) -> Result<Pipelines, Error> {
        let source = specialised_source(model, specialise);
        // Validate with naga first so a shader error is a message, not a panic in wgpu's handler.
        validate_source(&source)
            .map_err(|e| Error::gpu(format!("the {} WGSL does not validate: {e}", model.name())))?;
        let device = &self.device;
        let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some(model.name()),
            source: wgpu::ShaderSource::Wgsl(source.into()),
        });
        let constants = [("workgroup_size", self.workgroup_size as f64)];
        let pipeline = |entry: &str| {
            device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                label: Some(entry),
                layout: Some(&self.pipeline_layout),
                module: &module,
                entry_point: Some(entry),
                compilation_options: wgpu::PipelineCompilationOptions {
                    constants: &constants,
                    ..Default::default()
                },
                cache: None,
            })
        };
        let pipelines = Pipelines {
            init: pipeline("init"),
            integrate: pipeline("integrate"),
        };
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(Error::gpu(format!(
                "building the {} pipelines on {}: {e}",
                model.name(),
                self.info.name
            )));
        }
        Ok(pipelines)
    }

    /// "name (device type, backend, driver driver_info)" for messages and metadata.
    pub fn describe(&self) -> String {
        format!(
            "{} ({:?}, {:?}, {} {})",
            self.info.name,
            self.info.device_type,
            self.info.backend,
            self.info.driver,
            self.info.driver_info
        )
    }
}

/// The driver's bind-group layout: the storage buffers and the dynamic-offset DispatchParams.
fn bind_group_layout(device: &wgpu::Device) -> wgpu::BindGroupLayout {
    let mut entries: Vec<wgpu::BindGroupLayoutEntry> = STORAGE_BINDINGS
        .iter()
        .map(|&(binding, read_only)| wgpu::BindGroupLayoutEntry {
            binding,
            visibility: wgpu::ShaderStages::COMPUTE,
            ty: wgpu::BindingType::Buffer {
                ty: wgpu::BufferBindingType::Storage { read_only },
                has_dynamic_offset: false,
                min_binding_size: None,
            },
            count: None,
        })
        .collect();
    entries.push(wgpu::BindGroupLayoutEntry {
        binding: 4,
        visibility: wgpu::ShaderStages::COMPUTE,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Uniform,
            has_dynamic_offset: true,
            min_binding_size: wgpu::BufferSize::new(std::mem::size_of::<DispatchParams>() as u64),
        },
        count: None,
    });
    device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some("frictionmap driver"),
        entries: &entries,
    })
}
