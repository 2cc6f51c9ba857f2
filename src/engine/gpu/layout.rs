//! The GPU's records and modules: `#[repr(C)]` twins of the WGSL structs, and the WGSL module of
//! each model composed from the shared files, the model's file and the driver, with the parts
//! that have a single source in Rust generated here (the `Coeffs` struct, the mode constants,
//! the RK4 tableau, the sums record's empty values and fold). Layouts are checked against the WGSL by naga's layouter
//! in `tests/gpu.rs`.

use crate::model::hydraulic_drive::HydraulicDrive;
use crate::model::quarter_car::QuarterCar;
use crate::model::vehicle::FullCar;
use crate::model::{Model, ModelKind, Reduce};

pub use crate::model::coeffs::GpuCoeffs;

/// Twin of `struct DispatchParams`; one per dispatch at the uniform offset alignment.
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
    /// Always 1.0: an opaque factor that keeps the compensated sums from being folded.
    pub one: f32,
    pub _pad1: u32,
}

/// Samples summed in registers before they are folded, compensated, into the running sums.
/// Every dispatch starts and ends on a multiple of it, so results do not depend on how steps
/// are cut into dispatches.
pub const SUM_BLOCK: u32 = 256;

const TYPES: (&str, &str) = ("types.wgsl", include_str!("../../../shaders/types.wgsl"));
const HYDRAULICS: (&str, &str) = (
    "hydraulics.wgsl",
    include_str!("../../../shaders/hydraulics.wgsl"),
);
const FRICTION: (&str, &str) = (
    "friction.wgsl",
    include_str!("../../../shaders/friction.wgsl"),
);
const ROAD: (&str, &str) = ("road.wgsl", include_str!("../../../shaders/road.wgsl"));
const QUARTER_CAR_STATE: (&str, &str) = (
    "quarter_car_state.wgsl",
    include_str!("../../../shaders/quarter_car_state.wgsl"),
);
const QUARTER_CAR: (&str, &str) = (
    "quarter_car.wgsl",
    include_str!("../../../shaders/quarter_car.wgsl"),
);
const HYDRAULIC_DRIVE: (&str, &str) = (
    "hydraulic_drive.wgsl",
    include_str!("../../../shaders/hydraulic_drive.wgsl"),
);
const FULL_CAR: (&str, &str) = (
    "full_car.wgsl",
    include_str!("../../../shaders/full_car.wgsl"),
);
const WEIGHTING: (&str, &str) = (
    "weighting.wgsl",
    include_str!("../../../shaders/weighting.wgsl"),
);
const DRIVER: (&str, &str) = ("driver.wgsl", include_str!("../../../shaders/driver.wgsl"));

/// The WGSL files of a model's module, in the order they are joined (the driver last).
pub fn shader_files(model: ModelKind) -> Vec<(&'static str, &'static str)> {
    match model {
        ModelKind::QuarterCar => vec![
            TYPES,
            HYDRAULICS,
            FRICTION,
            ROAD,
            WEIGHTING,
            QUARTER_CAR_STATE,
            QUARTER_CAR,
            DRIVER,
        ],
        ModelKind::HydraulicDrive => vec![
            TYPES,
            HYDRAULICS,
            ROAD,
            WEIGHTING,
            QUARTER_CAR_STATE,
            HYDRAULIC_DRIVE,
            DRIVER,
        ],
        ModelKind::FullCar => vec![
            TYPES, HYDRAULICS, FRICTION, ROAD, WEIGHTING, FULL_CAR, DRIVER,
        ],
    }
}

/// The sums record's slot kinds of a model.
pub fn sums_layout(model: ModelKind) -> &'static [Reduce] {
    match model {
        ModelKind::QuarterCar => QuarterCar::SUMS,
        ModelKind::HydraulicDrive => HydraulicDrive::SUMS,
        ModelKind::FullCar => FullCar::SUMS,
    }
}

/// vec4 groups of a model's sums record on the GPU.
pub fn sum_vec4s(model: ModelKind) -> usize {
    sums_layout(model).len().div_ceil(4)
}

/// Words of a model's state.
pub fn state_words(model: ModelKind) -> usize {
    match model {
        ModelKind::QuarterCar => QuarterCar::zero_state().len(),
        ModelKind::HydraulicDrive => HydraulicDrive::zero_state().len(),
        ModelKind::FullCar => FullCar::zero_state().len(),
    }
}

/// Words of a model's random-road generators kept between dispatches (6 per track: the grid
/// interval as two 16-bit halves and the road state at both its ends).
pub fn road_words(model: ModelKind) -> usize {
    6 * match model {
        ModelKind::QuarterCar => QuarterCar::ROAD_TRACKS,
        ModelKind::HydraulicDrive => HydraulicDrive::ROAD_TRACKS,
        ModelKind::FullCar => FullCar::ROAD_TRACKS,
    }
}

/// Words of a model's per-instance data (the full car's vehicle record).
pub fn data_words(model: ModelKind) -> usize {
    match model {
        ModelKind::QuarterCar => QuarterCar::DATA_STRIDE,
        ModelKind::HydraulicDrive => HydraulicDrive::DATA_STRIDE,
        ModelKind::FullCar => FullCar::DATA_STRIDE,
    }
}

/// Frictional-memory rings of a model.
pub fn rings(model: ModelKind) -> usize {
    match model {
        ModelKind::QuarterCar => QuarterCar::N_RINGS,
        ModelKind::HydraulicDrive => HydraulicDrive::N_RINGS,
        ModelKind::FullCar => FullCar::N_RINGS,
    }
}

/// The WGSL generated from the sums record: its size, the empty partial sums, the fold of a
/// block into the running sums, and their initial values.
fn sums_wgsl(kinds: &[Reduce]) -> String {
    let n = kinds.len().div_ceil(4);
    let lane = |j: usize| kinds.get(j).copied().unwrap_or(Reduce::Sum);
    let empty = |r: Reduce| match r {
        Reduce::Sum => "0.0",
        Reduce::Max => "-BIG",
        Reduce::Min => "BIG",
    };
    let code = |r: Reduce| match r {
        Reduce::Sum => "0u",
        Reduce::Max => "1u",
        Reduce::Min => "2u",
    };
    let group = |v: usize, f: &dyn Fn(Reduce) -> &'static str| {
        (0..4)
            .map(|l| f(lane(4 * v + l)))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let mut s = format!(
        "// Generated from the model's sums record (Model::SUMS in Rust).\nconst N_SUM_VEC4: u32 = {n}u;\nconst SUM_BLOCK: u32 = {SUM_BLOCK}u;\n\n"
    );
    s.push_str("fn empty_partial() -> Partial {\n    return Partial(\n");
    for v in 0..n {
        s.push_str(&format!("        vec4<f32>({}),\n", group(v, &empty)));
    }
    s.push_str("    );\n}\n\nfn fold_partial(at: u32, p: Partial) {\n");
    for v in 0..n {
        s.push_str(&format!(
            "    fold4(at + {v}u, p.v{v}, vec4<u32>({}));\n",
            group(v, &code)
        ));
    }
    s.push_str("}\n\nfn init_sums(at: u32) {\n");
    for v in 0..n {
        s.push_str(&format!(
            "    sums[at + {v}u] = vec4<f32>({});\n    sums[at + N_SUM_VEC4 + {v}u] = vec4<f32>(0.0);\n",
            group(v, &empty)
        ));
    }
    s.push_str("}\n");
    s
}

/// The `specialise` of the generic module: every coefficient comes from the instance's record.
const GENERIC_FN: &str = "fn specialise(c: Coeffs) -> Coeffs {\n    return c;\n}\n";

/// The `specialise` text of a model's generic module for no group in particular, as the adapter
/// is opened with: a random road may cross two grid intervals in a step.
pub fn generic_specialise(model: ModelKind) -> String {
    specialise_fn(model, &[], &[], 0, Specialisation::Generic)
}

/// The most grid intervals a random road's generator crosses in one step, over every instance
/// of `group`: 1 where each steps at most one interval (dt ≤ h, a rate of at most 1.0 in the
/// 32.64 fixed point), else 2 (the step limit allows dt ≤ 2h). stage_samples in road.wgsl
/// needs one advance per step for 1, two for 2, and gives the same samples either way; an
/// empty group gets the general 2.
pub fn road_crossings_per_step(group: &[GpuCoeffs]) -> u32 {
    let at_most_one = |c: &GpuCoeffs| {
        c.road_grid_int == 0 || (c.road_grid_int == 1 && c.road_grid_hi == 0 && c.road_grid_lo == 0)
    };
    if !group.is_empty() && group.iter().all(at_most_one) {
        1
    } else {
        2
    }
}

/// What a group of instances shares, folded into its pipeline.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Specialisation {
    /// Nothing: one module per model, every coefficient loaded per instance.
    Generic,
    /// The modes (control, road, supply, demand, corners): each pipeline holds only the code
    /// paths its instances take.
    Modes,
    /// The modes and every coefficient the instances share.
    Full,
    /// `Full` for a group with enough work to repay the longer compile
    /// ([`full_specialisation_pays`]), `Modes` otherwise.
    Auto,
}

/// Instance-steps from which folding a group's shared coefficients repays compiling its own
/// pipeline. Measured on lavapipe: every model's folded pipeline compiles in about 0.05–0.1 s
/// (the seven-DOF car's took about 10 s while it folded 259 dense matrix entries, before its
/// sparse vehicle record) and runs 1.3–2× faster, which pays from about 10⁷ instance-steps.
pub fn full_specialisation_pays(instance_steps: u64) -> bool {
    instance_steps >= 10_000_000
}

/// The modes a model's module branches on, which its pipelines are specialised to: the quarter
/// car's control law, road, supply, tyre and friction law; the drive's demand and supply; the full car's road and
/// supply (its corners' dampers and the driven wheel only under full specialisation, which
/// would otherwise make up to 512 pipelines of one model).
pub fn mode_fields(model: ModelKind) -> &'static [&'static str] {
    match model {
        ModelKind::QuarterCar => &["model", "control", "road", "supply", "tyre", "friction_law"],
        ModelKind::HydraulicDrive => &["model", "demand", "supply"],
        ModelKind::FullCar => &["model", "road", "supply", "tyre"],
    }
}

/// The modes of an instance that choose its pipeline (see [`mode_fields`]).
pub fn mode_key(c: &crate::model::Coeffs) -> [u32; 6] {
    match ModelKind::ALL[c.model as usize] {
        ModelKind::QuarterCar => [c.model, c.control, c.road, c.supply, c.tyre, c.friction_law],
        ModelKind::HydraulicDrive => [c.model, 0, 0, c.supply, c.demand, 0],
        ModelKind::FullCar => [c.model, 0, c.road, c.supply, c.tyre, 0],
    }
}

/// The `specialise` function for a group of instances of one model and one [`mode_key`], with
/// (for the full car) its vehicle record: under full specialisation, a vehicle every instance
/// shares (as in a sweep of hydraulic or road parameters) becomes a constant array that is
/// never loaded.
/// `data` holds the group's model data, `data_len` words per instance.
pub fn specialise_fn(
    model: ModelKind,
    group: &[GpuCoeffs],
    data: &[f32],
    data_len: usize,
    how: Specialisation,
) -> String {
    use crate::model::coeffs::wgsl_specialise;
    let mut s = match how {
        Specialisation::Generic | Specialisation::Auto => GENERIC_FN.to_string(),
        Specialisation::Modes => wgsl_specialise(group, &|f| mode_fields(model).contains(&f)),
        // k_start and k_end differ between instances of a sine sweep and change nothing in
        // the arithmetic; p_ref is set from each initial state. All are folded where shared.
        Specialisation::Full => wgsl_specialise(group, &|_| true),
    };
    s.push_str(&format!(
        "const ROAD_CROSSINGS_PER_STEP: u32 = {}u;\n",
        road_crossings_per_step(group)
    ));
    if model == ModelKind::FullCar {
        let stride = crate::model::vehicle::VEHICLE_STRIDE;
        let first = data.get(..stride);
        let shared = how == Specialisation::Full
            && data_len >= stride
            && !group.is_empty()
            && first.is_some_and(|f| {
                data.chunks(data_len).take(group.len()).all(|d| {
                    d.len() >= stride
                        && d[..stride]
                            .iter()
                            .zip(f)
                            .all(|(a, b)| a.to_bits() == b.to_bits())
                })
            });
        match first.filter(|_| shared) {
            Some(f) => {
                // The shortest decimal that reads back as the same f32 (naga does not
                // evaluate bitcast in a constant).
                let words: Vec<String> = f.iter().map(|v| format!("{v:?}f")).collect();
                s.push_str(&format!(
                    "const VEHICLE_SHARED: bool = true;\nconst SHARED_VEHICLE = array<f32, {stride}>({});\n",
                    words.join(", ")
                ));
            }
            None => s.push_str(&format!(
                "const VEHICLE_SHARED: bool = false;\nconst SHARED_VEHICLE = array<f32, {stride}>();\n"
            )),
        }
    }
    s
}

/// A model's whole WGSL module (generic).
pub fn shader_source(model: ModelKind) -> String {
    specialised_source(model, &generic_specialise(model))
}

/// A model's whole WGSL module with a given `specialise` function.
pub fn specialised_source(model: ModelKind, specialise: &str) -> String {
    let mut s = String::new();
    s.push_str("// ---- generated: Coeffs ----\n");
    s.push_str(&crate::model::coeffs::wgsl_coeffs_struct());
    s.push_str(&crate::model::coeffs::wgsl_mode_constants());
    s.push_str("// ---- generated: bounds of sin, cos and tanh arguments ----\n");
    s.push_str(&crate::numerics::phase::wgsl_constants());
    s.push_str(&crate::model::friction::wgsl_constants());
    s.push_str(specialise);
    s.push_str("// ---- generated: RK4 tableau (src/numerics/rk4.rs) ----\n");
    s.push_str(&crate::numerics::rk4::wgsl_constants());
    for (name, text) in shader_files(model) {
        s.push_str(&format!("// ---- {name} ----\n"));
        s.push_str(text);
        s.push('\n');
    }
    s.push_str("// ---- generated: sums record ----\n");
    s.push_str(&sums_wgsl(sums_layout(model)));
    s
}

/// Parses and validates a model's generic module with naga (no GPU needed).
pub fn validate_shader(model: ModelKind) -> Result<naga::Module, String> {
    validate_source(&shader_source(model))
}

/// Parses and validates a composed module with naga.
pub fn validate_source(source: &str) -> Result<naga::Module, String> {
    let source = source.to_string();
    let module = naga::front::wgsl::parse_str(&source).map_err(|e| e.emit_to_string(&source))?;
    naga::valid::Validator::new(
        naga::valid::ValidationFlags::all(),
        naga::valid::Capabilities::all(),
    )
    .validate(&module)
    .map_err(|e| format!("{e:?}"))?;
    Ok(module)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at_rate(rate: (u32, u32, u32)) -> GpuCoeffs {
        GpuCoeffs {
            road_grid_int: rate.0,
            road_grid_hi: rate.1,
            road_grid_lo: rate.2,
            ..Default::default()
        }
    }

    #[test]
    fn one_crossing_per_step_exactly_up_to_a_rate_of_one() {
        // Rates in 32.64 fixed point: 0.5, exactly 1, the least above 1, 1.5 and just under 2.
        let half = at_rate((0, 1 << 31, 0));
        let one = at_rate((1, 0, 0));
        let above = at_rate((1, 0, 1));
        let one_and_half = at_rate((1, 1 << 31, 0));
        let under_two = at_rate((1, u32::MAX, u32::MAX));
        assert_eq!(road_crossings_per_step(&[half]), 1);
        assert_eq!(road_crossings_per_step(&[one]), 1);
        assert_eq!(road_crossings_per_step(&[half, one]), 1);
        assert_eq!(road_crossings_per_step(&[above]), 2);
        assert_eq!(road_crossings_per_step(&[half, one_and_half]), 2);
        assert_eq!(road_crossings_per_step(&[under_two, half]), 2);
        assert_eq!(road_crossings_per_step(&[]), 2);
        // The generated constant follows the group, at every specialisation.
        for how in [
            Specialisation::Generic,
            Specialisation::Modes,
            Specialisation::Full,
        ] {
            let text = |g: &[GpuCoeffs]| specialise_fn(ModelKind::QuarterCar, g, &[], 0, how);
            assert!(text(&[half]).contains("ROAD_CROSSINGS_PER_STEP: u32 = 1u;"));
            assert!(text(&[half, above]).contains("ROAD_CROSSINGS_PER_STEP: u32 = 2u;"));
        }
    }
}
