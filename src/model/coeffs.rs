//! Per-instance coefficients: the parameter table turned into the quantities the equations use
//! (c = 2ξω₁M₁, B/V, C_q√(2/ρ), …), computed once in f64 before a run. The CPU reference reads
//! [`Coeffs`]; the GPU reads its f32 twin [`GpuCoeffs`], a `#[repr(C)]` record whose layout is
//! checked against `struct Coeffs` in `shaders/types.wgsl` by a test.

use crate::numerics::phase;
use crate::params::{Param, ParamValues};
use std::f64::consts::PI;

/// Which model an instance integrates.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ModelKind {
    QuarterCar = 0,
    HydraulicDrive = 1,
    /// The seven-DOF vehicle of eq. 4 with friction dampers at chosen corners (docs/model.md §7).
    FullCar = 2,
}

/// `control`: whether the car has a friction damper, and which law sets its normal-force demand
/// (docs/model.md §2.2). Every law's demand goes through the same valve, actuator and frictional
/// memory.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Control {
    /// No friction damper (F_f ≡ 0, hydraulics not simulated): the conventional car.
    Passive = 0,
    /// The paper's balance logic (eq. 18): b k_s |x| on the return stroke.
    Balance = 1,
    /// Karnopp's on–off skyhook: b c_sky |ẋ_body| while the body moves away from the wheel's
    /// side it is damped towards (ẋ_body ẋ > 0), else the minimum.
    Skyhook = 2,
    /// The groundhook: the same on the wheel's velocity (−ẋ_wheel ẋ > 0).
    Groundhook = 3,
    /// α·skyhook + (1 − α)·groundhook.
    Hybrid = 4,
    /// A fixed normal force: a friction damper without control.
    Constant = 5,
    /// No friction damper: the reference car with an ideal semi-active viscous damper under
    /// the skyhook law, c between c_min and c_max and dissipative only (docs/model.md §2.2b).
    SemiActiveViscous = 6,
    /// No friction damper: the ideal active skyhook, a force −c_sky ẋ_body between body and
    /// wheel (linear: the sky-damper transfer function of docs/model.md §2.2b).
    SkyDamper = 7,
}

impl Control {
    /// Whether the car carries a friction damper with its hydraulic drive (the laws of
    /// [`super::friction::control_demand`]), as opposed to the passive car and the viscous
    /// references.
    pub fn has_friction_damper(self) -> bool {
        match self {
            Control::Balance
            | Control::Skyhook
            | Control::Groundhook
            | Control::Hybrid
            | Control::Constant => true,
            Control::Passive | Control::SemiActiveViscous | Control::SkyDamper => false,
        }
    }

    /// The same for a coefficient record's `control` word.
    pub fn word_has_friction_damper(control: u32) -> bool {
        Control::ALL
            .get(control as usize)
            .is_some_and(|c| c.has_friction_damper())
    }
}

/// Road input of the quarter car (docs/model.md §4).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Road {
    Sine = 0,
    Bump = 1,
    Random = 2,
    Iso8608 = 3,
}

/// Supply model (docs/model.md §2.3).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Supply {
    /// The paper's: the relief valve is always open, eq. 8 holds at all times.
    Paper = 0,
    /// The pump is the only source: Q_rv = max(0, (P_s − P_c)/k_rv).
    Physical = 1,
}

/// Demand of the hydraulic drive alone (docs/model.md §4).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Demand {
    /// A sinusoidal pressure demand through the inverse static characteristic.
    Pressure = 0,
    /// A sinusoidal spool command, applied directly.
    Spool = 1,
}

macro_rules! impl_names {
    ($ty:ident { $($variant:ident = $name:literal),* }) => {
        impl $ty {
            pub const ALL: &'static [$ty] = &[$($ty::$variant),*];
            pub fn name(self) -> &'static str {
                match self { $($ty::$variant => $name),* }
            }
            pub fn from_name(s: &str) -> Option<$ty> {
                match s { $($name => Some($ty::$variant),)* _ => None }
            }
            pub fn names() -> String {
                [$($name),*].join(" | ")
            }
        }
    };
}
impl_names!(ModelKind { QuarterCar = "quarter_car", HydraulicDrive = "hydraulic_drive", FullCar = "full_car" });
impl_names!(Control { Passive = "passive", Balance = "balance", Skyhook = "skyhook", Groundhook = "groundhook", Hybrid = "hybrid", Constant = "constant", SemiActiveViscous = "semi_active_viscous", SkyDamper = "sky_damper" });
impl_names!(Road { Sine = "sine", Bump = "bump", Random = "random", Iso8608 = "iso8608" });
impl_names!(Supply { Paper = "paper", Physical = "physical" });
impl_names!(Demand { Pressure = "pressure", Spool = "spool" });
impl_names!(Tyre { Linear = "linear", Unilateral = "unilateral" });
impl_names!(FrictionLaw { Smooth = "smooth", Karnopp = "karnopp" });

/// The WGSL constant of every mode, `const ROAD_SINE: u32 = 0u;` and so on, one per variant of
/// each enum (prefix, then the variant's name in capitals), valued by its discriminant. Prepended
/// to every GPU module (layout.rs), so the shaders' mode tests cannot drift from the enums that
/// `Coeffs::modes` reads back.
pub fn wgsl_mode_constants() -> String {
    let mut s = String::from("// Modes: generated from the enums of src/model/coeffs.rs.\n");
    macro_rules! emit {
        ($($ty:ident => $prefix:literal),*) => {$(
            for &v in $ty::ALL {
                s.push_str(&format!(
                    "const {}_{}: u32 = {}u;\n",
                    $prefix,
                    v.name().to_uppercase(),
                    v as u32
                ));
            }
        )*};
    }
    emit!(
        ModelKind => "MODEL",
        Control => "CONTROL",
        Road => "ROAD",
        Supply => "SUPPLY",
        Demand => "DEMAND",
        Tyre => "TYRE",
        FrictionLaw => "FRICTION"
    );
    // Control::has_friction_damper, so that the shaders never compare laws by their order.
    let laws: Vec<String> = Control::ALL
        .iter()
        .filter(|c| c.has_friction_damper())
        .map(|c| format!("control == CONTROL_{}", c.name().to_uppercase()))
        .collect();
    s.push_str(&format!(
        "fn has_friction_damper_law(control: u32) -> bool {{\n    return {};\n}}\n",
        laws.join(" || ")
    ));
    s
}

// quarter_car.wgsl and full_car.wgsl tell the random roads from the others by order
// (`c.road >= ROAD_RANDOM`): the two random roads must be the last two variants.
const _: () = {
    assert!((Road::Sine as u32) < Road::Random as u32);
    assert!((Road::Bump as u32) < Road::Random as u32);
    assert!(Road::Iso8608 as u32 == Road::Random as u32 + 1);
    assert!(Road::ALL.len() == Road::Iso8608 as usize + 1);
};

/// The tyre law (quarter car and seven-DOF car).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Tyre {
    /// A linear spring that also pulls: −k_t(x₂ − z₀) whatever the load (the paper's).
    Linear = 0,
    /// A spring that cannot pull: the tyre force stops at −(M₁ + M₂)g, where the total load
    /// reaches zero and the wheel leaves the road.
    Unilateral = 1,
}

/// The friction law of the friction damper (docs/model.md §2.1).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum FrictionLaw {
    /// sgn(ẋ) smoothed as tanh(ẋ/v_ε) (§3): continuous, but a stuck damper creeps.
    Smooth = 0,
    /// Karnopp's stick–slip law: inside the stick band |ẋ| < v_ε the force that holds the
    /// relative velocity, capped at μF_n; outside it −μF_n sgn(ẋ). Quarter car only.
    Karnopp = 1,
}

/// Standard gravity, m/s² (the static wheel load of the unilateral tyre).
pub const GRAVITY: f64 = 9.80665;

/// Corner names of the seven-DOF vehicle, in corner order (metric suffixes, scenario keys).
pub const CORNERS: [&str; 4] = ["fl", "fr", "rl", "rr"];

/// The discrete settings of one instance.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Modes {
    pub model: ModelKind,
    pub control: Control,
    pub road: Road,
    pub supply: Supply,
    pub demand: Demand,
    /// quarter_car and full_car: the tyre law.
    pub tyre: Tyre,
    /// quarter_car: the friction damper's friction law.
    pub friction: FrictionLaw,
    /// full_car: the wheel the road drives (0 = fl … 3 = rr; the others stand still, as on a
    /// four-post rig with one post moving), or [`ALL_WHEELS`].
    pub input_wheel: u8,
    /// full_car: bit i set = a friction damper at corner i (fl, fr, rl, rr); 0 = passive car.
    pub friction_mask: u8,
    /// full_car: a friction corner's own control law (`control_fl` …); None = `control`.
    pub corner_laws: [Option<Control>; 4],
}

impl Modes {
    /// The control law of corner i (full car): its own, else the car's.
    pub fn corner_law(&self, corner: usize) -> Control {
        self.corner_laws[corner].unwrap_or(self.control)
    }

    /// Every corner's law, 4 bits a corner (fl lowest): the coefficient word the seven-DOF
    /// shader reads, and the modes' word for them (so that a corner naming the car's own law is
    /// the same instance as one that does not).
    pub fn corner_law_word(&self) -> u32 {
        (0..4).map(|i| (self.corner_law(i) as u32) << (4 * i)).sum()
    }

    /// Every discrete setting of an instance as a word each, in a fixed order: the one
    /// definition of an instance's modes from which the engine's de-duplication key, a run's
    /// content hash and a shard's work balance are all derived. The destructuring names every
    /// field, so a field added to [`Modes`] does not compile until it is encoded here.
    pub fn words(&self) -> [u64; 10] {
        let Modes {
            model,
            control,
            road,
            supply,
            demand,
            tyre,
            friction,
            input_wheel,
            friction_mask,
            corner_laws: _,
        } = *self;
        [
            model as u64,
            control as u64,
            road as u64,
            supply as u64,
            demand as u64,
            tyre as u64,
            friction as u64,
            input_wheel as u64,
            friction_mask as u64,
            // The corners' laws as they act (corner_laws through corner_law).
            self.corner_law_word() as u64,
        ]
    }
}

/// The full car's defaults: the friction damper and the one-wheel sine at the rear right, as in
/// the paper's car tests.
pub const DEFAULT_INPUT_WHEEL: u8 = 3;
pub const DEFAULT_FRICTION_MASK: u8 = 1 << 3;
/// `input_wheel = "all"`: the road under every wheel (the rear a wheelbase later on the bump and
/// the random roads; in phase for a sine).
pub const ALL_WHEELS: u8 = 4;
/// A scenario that leaves `input_wheel` unset: each case gets [`default_input_wheel`] of its
/// road.
pub const INPUT_WHEEL_BY_ROAD: u8 = u8::MAX;

/// The wheel a road drives when the scenario does not say: the rear right for a sine (the
/// paper's one-wheel rig tests), every wheel for the bump and the random roads (driving).
pub fn default_input_wheel(road: Road) -> u8 {
    if road == Road::Sine {
        DEFAULT_INPUT_WHEEL
    } else {
        ALL_WHEELS
    }
}

/// The name of an input wheel: a corner or `all`.
pub fn input_wheel_name(wheel: u8) -> &'static str {
    CORNERS.get(wheel as usize).copied().unwrap_or("all")
}

/// Declares the coefficient record once and generates the f64 CPU struct, its f32 GPU twin and
/// the conversion, so the two can never list different fields.
macro_rules! coefficient_record {
    (ints { $($iname:ident : $idoc:literal,)* } reals { $($fname:ident : $fdoc:literal,)* }) => {
        /// Coefficients of one instance in f64 (CPU reference).
        #[derive(Clone, Copy, Debug, PartialEq)]
        pub struct Coeffs {
            $( #[doc = $idoc] pub $iname: u32, )*
            $( #[doc = $fdoc] pub $fname: f64, )*
        }

        /// The same record in f32 for the GPU; field order and names equal `struct Coeffs` in
        /// `shaders/types.wgsl`.
        #[repr(C)]
        #[derive(Clone, Copy, Debug, Default, bytemuck::Pod, bytemuck::Zeroable)]
        pub struct GpuCoeffs {
            $( pub $iname: u32, )*
            $( pub $fname: f32, )*
        }

        impl Coeffs {
            /// Rounds to the GPU's f32 record.
            pub fn to_gpu(&self) -> GpuCoeffs {
                GpuCoeffs { $( $iname: self.$iname, )* $( $fname: self.$fname as f32, )* }
            }
        }

        /// The WGSL twin of [`GpuCoeffs`], generated from the same list so the two cannot differ.
        pub fn wgsl_coeffs_struct() -> String {
            let mut s = String::from("// Per-instance coefficients: generated from GpuCoeffs (src/model/coeffs.rs).\nstruct Coeffs {\n");
            $( s.push_str(&format!("    {}: u32,\n", stringify!($iname))); )*
            $( s.push_str(&format!("    {}: f32,\n", stringify!($fname))); )*
            s.push_str("}\n");
            s
        }

        /// The WGSL `specialise` function of a group of instances: every field in `fold` that
        /// has the same value in every instance of `group` becomes a constant (its exact f32
        /// bits), so the shader compiler folds it into the arithmetic and drops the branches
        /// it decides. The fields left out still come from each instance's record.
        pub fn wgsl_specialise(group: &[GpuCoeffs], fold: &dyn Fn(&str) -> bool) -> String {
            let mut s = String::from("// Generated for this batch (src/model/coeffs.rs): what every instance shares is a constant.\nfn specialise(c_in: Coeffs) -> Coeffs {\n    var c = c_in;\n");
            if let Some(first) = group.first() {
                $(
                    if fold(stringify!($iname)) && group.iter().all(|g| g.$iname == first.$iname) {
                        s.push_str(&format!("    c.{} = {}u;\n", stringify!($iname), first.$iname));
                    }
                )*
                $(
                    if fold(stringify!($fname))
                        && group.iter().all(|g| g.$fname.to_bits() == first.$fname.to_bits())
                    {
                        s.push_str(&format!(
                            "    c.{} = bitcast<f32>({:#010x}u);\n",
                            stringify!($fname),
                            first.$fname.to_bits()
                        ));
                    }
                )*
            }
            s.push_str("    return c;\n}\n");
            s
        }

        /// (field name, byte offset) of every member of [`GpuCoeffs`], in declaration order
        /// (for the layout test against the WGSL struct).
        pub fn gpu_coeff_offsets() -> Vec<(&'static str, usize)> {
            vec![
                $((stringify!($iname), std::mem::offset_of!(GpuCoeffs, $iname)),)*
                $((stringify!($fname), std::mem::offset_of!(GpuCoeffs, $fname)),)*
            ]
        }
    };
}

coefficient_record! {
    ints {
        model: "ModelKind as u32",
        control: "Control as u32",
        road: "Road as u32",
        supply: "Supply as u32",
        demand: "Demand as u32",
        tyre: "Tyre as u32",
        friction_law: "FrictionLaw as u32",
        road_seed: "seed of the white noise",
        k_start: "first step of the metrics window (inclusive)",
        k_end: "end step of the metrics window (exclusive); the instance stops there",
        input_wheel: "full car: the driven wheel (0 = fl … 3 = rr, 4 = all)",
        friction_mask: "full car: bit i = a friction damper at corner i",
        corner_laws: "full car: each corner's control law, 4 bits a corner (fl lowest)",
        rear_delay_steps: "full car: steps by which the rear wheels see the front road (wheelbase / speed)",
        road_phase_hi: "sine road: road_frequency·dt as a 64-bit fraction of a cycle, high word",
        road_phase_lo: "sine road: the same, low word",
        demand_phase_hi: "hydraulic drive: demand_frequency·dt as a 64-bit fraction, high word",
        demand_phase_lo: "hydraulic drive: the same, low word",
        delay_whole: "frictional memory: whole steps of T/dt (GPU; the fraction is delay_frac)",
        road_grid_int: "random roads: dt/h grid intervals per step in 32.64 fixed point, integer word",
        road_grid_hi: "random roads: the same, high fraction word",
        road_grid_lo: "random roads: the same, low fraction word",
        road_lag_int: "full car, random roads: the rear wheels' lag (a + b)/(V h) in 32.64 fixed point, integer word",
        road_lag_hi: "full car, random roads: the same, high fraction word",
        road_lag_lo: "full car, random roads: the same, low fraction word",
    }
    reals {
        m1: "sprung mass M₁ [kg]",
        m2: "unsprung mass M₂ [kg]",
        k_s: "spring rate [N/m]",
        c: "viscous damping c = 2ξω₁M₁ [N·s/m] (eq. 1)",
        k_t: "tyre stiffness [N/m]",
        k_bs: "bump-stop stiffness [N/m] (0: none)",
        bs_clear: "bump-stop clearance [m]",
        wheel_load: "static tyre load (M₁ + M₂)g [N]: the unilateral tyre's force stops at −wheel_load",
        mu: "friction coefficient",
        b: "control gain b = 1/μ_assumed of every law but constant",
        c_sky: "skyhook gain [N·s/m]",
        c_gnd: "groundhook gain [N·s/m]",
        hybrid_alpha: "hybrid law's share of skyhook",
        f_min: "the least normal-force demand of the skyhook, groundhook and hybrid laws [N]",
        f_const: "the constant law's normal force [N]",
        body_share: "M₁/(M₁ + M₂): the share of the tyre force a stuck suspension passes to the body",
        c_min: "semi-active viscous reference: least damping [N·s/m]",
        c_max: "semi-active viscous reference: largest damping [N·s/m]",
        delay_steps: "frictional memory T/dt [steps]",
        delay_frac: "frictional memory: fractional part of T/dt (GPU; exact in f32 where T/dt is not)",
        v_eps: "sgn smoothing velocity [m/s]",
        a_p: "piston area [m²]",
        q_p: "pump flow [m³/s]",
        p_c: "cracking pressure [Pa]",
        k_rv: "relief override [Pa·s/m³]",
        bv_a: "B_actuator/V_t [Pa/m³]",
        bv_s: "B_supply/V_hose [Pa/m³]",
        orifice_k: "C_q √(2/ρ)",
        k_ls: "leakage coefficient",
        u: "underlap [m]",
        pi_d: "port width πD [m]",
        p_t: "return pressure [Pa]",
        p_tr: "orifice blend pressure [Pa]",
        w_n: "spool natural frequency [rad/s]",
        xi_v: "spool damping ratio",
        road_amp: "sine road amplitude [m]",
        road_omega: "2π road_frequency [rad/s]",
        bump_h: "bump height [m]",
        bump_cycles_per_step: "bump_frequency·dt",
        bump_omega: "π bump_frequency [rad/s]",
        road_h: "random roads: grid spacing h [s] (random_road.rs)",
        road_phi00: "random roads: the grid recursion x_{m+1} = Φ x_m + L n_m, Φ row-major",
        road_phi01: "Φ₀₁",
        road_phi10: "Φ₁₀",
        road_phi11: "Φ₁₁",
        road_l00: "L, the Cholesky factor of one interval's noise covariance: L₀₀",
        road_l10: "L₁₀",
        road_l11: "L₁₁",
        demand_mean: "mean pressure demand [Pa]",
        demand_amp: "pressure demand amplitude [Pa]",
        spool_mean: "mean spool command [m]",
        spool_amp: "spool command amplitude [m]",
        p_ref: "initial P_A [Pa]: pressures are summed relative to it (set with the initial state)",
        inv_m1: "1/M₁: precomputed, so no step divides by it",
        inv_m2: "1/M₂",
        inv_v_eps: "1/v_ε",
        inv_k_rv: "1/k_rv",
        inv_a_p: "1/A_p",
        road_inv_h: "random roads: 1/h [1/s]",
        sat_lo: "P_ss(−u) = P_t + (P_s − P_t)·sat_lo: r(−u)²/(1 + r(−u)²), r(−u) = 1/(2(1 + k_ls))",
        sat_hi: "P_ss(u) = P_t + (P_s − P_t)·sat_hi: r(u)²/(1 + r(u)²), r(u) = 2(1 + k_ls)",
        dt: "step [s]: the time measure of the vibration dose value",
    }
}

impl Modes {
    /// A quarter car with the paper's supply.
    pub fn quarter_car(control: Control, road: Road) -> Modes {
        Modes {
            model: ModelKind::QuarterCar,
            control,
            road,
            supply: Supply::Paper,
            demand: Demand::Pressure,
            tyre: Tyre::Linear,
            friction: FrictionLaw::Smooth,
            input_wheel: DEFAULT_INPUT_WHEEL,
            friction_mask: DEFAULT_FRICTION_MASK,
            corner_laws: [None; 4],
        }
    }
    /// The hydraulic drive alone with the paper's supply.
    pub fn hydraulic_drive(demand: Demand) -> Modes {
        Modes {
            model: ModelKind::HydraulicDrive,
            control: Control::Balance,
            road: Road::Sine,
            supply: Supply::Paper,
            demand,
            tyre: Tyre::Linear,
            friction: FrictionLaw::Smooth,
            input_wheel: DEFAULT_INPUT_WHEEL,
            friction_mask: DEFAULT_FRICTION_MASK,
            corner_laws: [None; 4],
        }
    }

    /// The seven-DOF vehicle with friction dampers at the corners of `friction_mask`.
    pub fn full_car(road: Road, input_wheel: u8, friction_mask: u8) -> Modes {
        Modes {
            model: ModelKind::FullCar,
            control: Control::Balance,
            road,
            supply: Supply::Paper,
            demand: Demand::Pressure,
            tyre: Tyre::Linear,
            friction: FrictionLaw::Smooth,
            input_wheel,
            friction_mask,
            corner_laws: [None; 4],
        }
    }

    /// Whether corner i carries a friction damper (full car).
    pub fn has_friction_damper(self, corner: usize) -> bool {
        self.friction_mask & (1 << corner) != 0
    }
}

impl Coeffs {
    pub fn modes(&self) -> Modes {
        Modes {
            model: ModelKind::ALL[self.model as usize],
            control: Control::ALL[self.control as usize],
            road: Road::ALL[self.road as usize],
            supply: Supply::ALL[self.supply as usize],
            demand: Demand::ALL[self.demand as usize],
            tyre: Tyre::ALL[self.tyre as usize],
            friction: FrictionLaw::ALL[self.friction_law as usize],
            input_wheel: self.input_wheel as u8,
            friction_mask: self.friction_mask as u8,
            corner_laws: std::array::from_fn(|i| {
                Some(Control::ALL[((self.corner_laws >> (4 * i)) & 0xF) as usize])
            }),
        }
    }
}

/// ISO 8608 reference spatial frequency n₀ [cycle/m].
pub const ISO_N0: f64 = 0.1;

/// ISO 8608 G_d(n₀) of a class (1 = A … 8 = H): 16·4^(class−1) × 10⁻⁶ m³.
pub fn iso8608_gd0(class: f64) -> f64 {
    16.0e-6 * 4f64.powf(class - 1.0)
}

/// The time window of the metrics in steps (docs/model.md §5): `[k_start, k_end)`.
pub fn metrics_window(
    modes: Modes,
    p: &ParamValues,
    dt: f64,
    settle: f64,
    duration: f64,
) -> (u64, u64) {
    let k_start = (settle / dt).round() as u64;
    let sine_frequency = match modes.model {
        ModelKind::QuarterCar | ModelKind::FullCar if modes.road == Road::Sine => {
            Some(p[Param::RoadFrequency])
        }
        ModelKind::HydraulicDrive => Some(p[Param::DemandFrequency]),
        _ => None,
    };
    let t_end = match sine_frequency {
        // A whole number of input periods, so RMS values and Fourier components carry no end error.
        Some(f) => settle + ((duration - settle) * f + 1e-9).floor() / f,
        None => duration,
    };
    (k_start, (t_end / dt).round() as u64)
}

/// Steps by which the rear wheels see the front road (wheelbase / speed), rounded; bounded so
/// that it always fits a u32 (f64 → u32 `as` saturates, and the bounds keep it far below).
fn rear_delay_steps(p: &ParamValues, dt: f64) -> u32 {
    let steps = ((p[Param::CgToFrontAxle] + p[Param::CgToRearAxle])
        / (p[Param::VehicleSpeed] * dt))
        .round();
    if steps.is_finite() && steps >= 0.0 && steps <= u32::MAX as f64 {
        steps as u32
    } else {
        u32::MAX
    }
}

/// Builds the coefficients of one instance for a run at step `dt`.
pub fn build(modes: Modes, p: &ParamValues, dt: f64, window: (u64, u64)) -> Coeffs {
    let m1 = p[Param::SprungMass];
    // The area ratio A₁/A₃ at full opening, r(u) = 2(1 + k_ls) (r(−u) is its inverse): the
    // valve's saturation pressures are fixed fractions of the supply's span above the tank.
    let r_hi = 2.0 * (1.0 + p[Param::KLs]);
    let k_s = p[Param::SpringRate];
    let omega1 = (k_s / m1).sqrt();
    let random_road = matches!(modes.road, Road::Random | Road::Iso8608);
    let road_h = if random_road {
        super::random_road::grid_spacing(modes.road, p)
    } else {
        1.0
    };
    let (road_phi, road_l) = if random_road {
        super::random_road::recursion(modes.road, p, road_h)
    } else {
        ([0.0; 4], [0.0; 3])
    };
    let (road_grid_int, road_grid_hi, road_grid_lo) = super::random_road::fixed_words(dt / road_h);
    let wheelbase = p[Param::CgToFrontAxle] + p[Param::CgToRearAxle];
    let (road_lag_int, road_lag_hi, road_lag_lo) =
        super::random_road::fixed_words(wheelbase / (p[Param::VehicleSpeed] * road_h));
    let (road_phase_hi, road_phase_lo) =
        phase::split(phase::cycles_per_step_fixed(p[Param::RoadFrequency] * dt));
    let (demand_phase_hi, demand_phase_lo) =
        phase::split(phase::cycles_per_step_fixed(p[Param::DemandFrequency] * dt));
    let delay_steps = p[Param::FrictionDelay] / dt;
    Coeffs {
        model: modes.model as u32,
        control: modes.control as u32,
        road: modes.road as u32,
        supply: modes.supply as u32,
        demand: modes.demand as u32,
        tyre: modes.tyre as u32,
        friction_law: modes.friction as u32,
        road_seed: p[Param::RoadSeed] as u32,
        // The plan refuses windows beyond MAX_STEPS before building; saturate, never wrap.
        k_start: u32::try_from(window.0).unwrap_or(u32::MAX),
        k_end: u32::try_from(window.1).unwrap_or(u32::MAX),
        input_wheel: modes.input_wheel as u32,
        friction_mask: modes.friction_mask as u32,
        corner_laws: modes.corner_law_word(),
        rear_delay_steps: rear_delay_steps(p, dt),
        road_phase_hi,
        road_phase_lo,
        demand_phase_hi,
        demand_phase_lo,
        // The plan bounds T/dt far below u32::MAX before building.
        delay_whole: u32::try_from(delay_steps.floor() as u64).unwrap_or(u32::MAX),
        m1,
        m2: p[Param::UnsprungMass],
        k_s,
        c: 2.0 * p[Param::DampingRatio] * omega1 * m1,
        k_t: p[Param::TyreStiffness],
        k_bs: p[Param::BumpStopStiffness],
        bs_clear: p[Param::BumpStopClearance],
        wheel_load: (m1 + p[Param::UnsprungMass]) * GRAVITY,
        mu: p[Param::Mu],
        b: p[Param::B],
        c_sky: p[Param::SkyhookGain],
        c_gnd: p[Param::GroundhookGain],
        hybrid_alpha: p[Param::HybridBlend],
        f_min: p[Param::MinimumNormalForce],
        f_const: p[Param::ConstantNormalForce],
        body_share: m1 / (m1 + p[Param::UnsprungMass]),
        c_min: p[Param::SemiActiveMinDamping],
        c_max: p[Param::SemiActiveMaxDamping],
        delay_steps,
        delay_frac: delay_steps - delay_steps.floor(),
        v_eps: p[Param::FrictionVelocityScale],
        a_p: p[Param::PistonArea],
        q_p: p[Param::PumpFlow],
        p_c: p[Param::CrackingPressure],
        k_rv: p[Param::ReliefOverride],
        bv_a: p[Param::BulkModulus] / p[Param::ActuatorVolume],
        bv_s: p[Param::SupplyBulkModulus] / p[Param::HoseVolume],
        orifice_k: p[Param::DischargeCoefficient] * (2.0 / p[Param::OilDensity]).sqrt(),
        k_ls: p[Param::KLs],
        inv_m1: 1.0 / m1,
        inv_m2: 1.0 / p[Param::UnsprungMass],
        inv_v_eps: 1.0 / p[Param::FrictionVelocityScale],
        inv_k_rv: 1.0 / p[Param::ReliefOverride],
        inv_a_p: 1.0 / p[Param::PistonArea],
        road_inv_h: 1.0 / road_h,
        sat_lo: 1.0 / (1.0 + r_hi * r_hi),
        sat_hi: r_hi * r_hi / (1.0 + r_hi * r_hi),
        u: p[Param::Underlap],
        pi_d: PI * p[Param::BoreDiameter],
        p_t: p[Param::ReturnPressure],
        p_tr: p[Param::TransitionPressure],
        w_n: 2.0 * PI * p[Param::SpoolFrequency],
        xi_v: p[Param::SpoolDamping],
        road_amp: p[Param::RoadAmplitude],
        road_omega: 2.0 * PI * p[Param::RoadFrequency],
        bump_h: p[Param::BumpHeight],
        bump_cycles_per_step: p[Param::BumpFrequency] * dt,
        bump_omega: PI * p[Param::BumpFrequency],
        road_grid_int,
        road_grid_hi,
        road_grid_lo,
        road_lag_int,
        road_lag_hi,
        road_lag_lo,
        road_h,
        road_phi00: road_phi[0],
        road_phi01: road_phi[1],
        road_phi10: road_phi[2],
        road_phi11: road_phi[3],
        road_l00: road_l[0],
        road_l10: road_l[1],
        road_l11: road_l[2],
        demand_mean: p[Param::DemandMean],
        demand_amp: p[Param::DemandAmplitude],
        spool_mean: p[Param::SpoolMean],
        spool_amp: p[Param::SpoolAmplitude],
        p_ref: 0.0,
        dt,
    }
}
