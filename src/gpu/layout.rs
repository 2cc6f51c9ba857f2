//! `#[repr(C)]` twins of the structs in `shaders/types.wgsl`. Field order, sizes and offsets
//! are checked against the WGSL by naga's layouter in `tests/gpu_layout.rs`.

use crate::metrics::Sums;

pub use crate::model::coeffs::GpuCoeffs;

/// Twin of `struct InstanceState`: car = (x₁, ẋ₁, x₂, ẋ₂), hyd = (z, ż, P_A, P_s),
/// road = (r₀, r₁). vec4 members are 16-byte aligned, so the record is 48 bytes.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct GpuState {
    pub car: [f32; 4],
    pub hyd: [f32; 4],
    pub road: [f32; 2],
    pub status: u32,
    pub diverged_step: u32,
}

/// Twin of `struct Sums`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct GpuSums {
    pub count: u32,
    pub active_samples: u32,
    pub accel_sq: f32,
    pub accel_abs_max: f32,
    pub accel_max: f32,
    pub accel_min: f32,
    pub road_sq: f32,
    pub road_acc_sq: f32,
    pub ws_sq: f32,
    pub ws_abs_max: f32,
    pub tyre_sq: f32,
    pub pa_rel: f32,
    pub pa_max: f32,
    pub friction_power: f32,
    pub hydraulic_power: f32,
    pub pa_cos: f32,
    pub pa_sin: f32,
}

impl GpuSums {
    /// Widens to the CPU's sums.
    pub fn to_sums(&self) -> Sums {
        Sums {
            count: self.count as f64,
            accel_sq: self.accel_sq as f64,
            accel_abs_max: self.accel_abs_max as f64,
            accel_max: self.accel_max as f64,
            accel_min: self.accel_min as f64,
            road_sq: self.road_sq as f64,
            road_acc_sq: self.road_acc_sq as f64,
            ws_sq: self.ws_sq as f64,
            ws_abs_max: self.ws_abs_max as f64,
            tyre_sq: self.tyre_sq as f64,
            pa_rel: self.pa_rel as f64,
            pa_max: self.pa_max as f64,
            friction_power: self.friction_power as f64,
            hydraulic_power: self.hydraulic_power as f64,
            active_samples: self.active_samples as f64,
            pa_cos: self.pa_cos as f64,
            pa_sin: self.pa_sin as f64,
        }
    }
}

/// Twin of `struct DispatchParams`; one per dispatch at a 256-byte stride (dynamic offset).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct DispatchParams {
    pub k0: u32,
    pub n_steps: u32,
    pub n_instances: u32,
    pub ring_len: u32,
    pub dt: f32,
    /// Invocations per row of the 2-D dispatch grid (workgroups in x × workgroup size).
    pub row_width: u32,
    /// Always 1.0: an opaque factor that keeps the compensated state update from being folded.
    pub one: f32,
    pub _pad1: u32,
}

/// The shader sources in the order they are joined into one module.
pub const SHADER_FILES: &[(&str, &str)] = &[
    ("types.wgsl", include_str!("../../shaders/types.wgsl")),
    (
        "hydraulics.wgsl",
        include_str!("../../shaders/hydraulics.wgsl"),
    ),
    ("friction.wgsl", include_str!("../../shaders/friction.wgsl")),
    ("road.wgsl", include_str!("../../shaders/road.wgsl")),
    ("rhs.wgsl", include_str!("../../shaders/rhs.wgsl")),
    (
        "integrate.wgsl",
        include_str!("../../shaders/integrate.wgsl"),
    ),
];

/// The seven-DOF vehicle's module: the shared model files and its own kernel.
pub const FULL_CAR_SHADER_FILES: &[(&str, &str)] = &[
    ("types.wgsl", include_str!("../../shaders/types.wgsl")),
    (
        "hydraulics.wgsl",
        include_str!("../../shaders/hydraulics.wgsl"),
    ),
    ("friction.wgsl", include_str!("../../shaders/friction.wgsl")),
    ("road.wgsl", include_str!("../../shaders/road.wgsl")),
    ("full_car.wgsl", include_str!("../../shaders/full_car.wgsl")),
];

/// The full car's WGSL module.
pub fn full_car_shader_source() -> String {
    join(FULL_CAR_SHADER_FILES)
}

/// Parses and validates the full car's module with naga.
pub fn validate_full_car_shader() -> Result<naga::Module, String> {
    validate_source(&full_car_shader_source())
}

/// The quarter car's and the hydraulic drive's WGSL module.
pub fn shader_source() -> String {
    join(SHADER_FILES)
}

fn join(files: &[(&str, &str)]) -> String {
    let mut s = String::new();
    for (name, text) in files {
        s.push_str(&format!("// ---- {name} ----\n"));
        s.push_str(text);
        s.push('\n');
    }
    s
}

/// Parses and validates the quarter car's module with naga (no GPU needed).
pub fn validate_shader() -> Result<naga::Module, String> {
    validate_source(&shader_source())
}

fn validate_source(source: &str) -> Result<naga::Module, String> {
    let module = naga::front::wgsl::parse_str(source).map_err(|e| e.emit_to_string(source))?;
    naga::valid::Validator::new(
        naga::valid::ValidationFlags::all(),
        naga::valid::Capabilities::all(),
    )
    .validate(&module)
    .map_err(|e| format!("{e:?}"))?;
    Ok(module)
}
