//! The metrics of MODEL.md §5: their names, units and when they apply, the running sums both
//! backends accumulate at step boundaries, and the one function that turns sums into values.

use crate::model::coeffs::{Coeffs, Control, Demand, ModelKind, Modes, Road};
use crate::model::rhs::{Observables, State, PA, PS, V1, V2, X1, X2};
use std::f64::consts::PI;

macro_rules! metric_table {
    ($( $variant:ident $name:literal [$unit:literal] $doc:literal; )*) => {
        /// A metric, in output column order.
        #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
        #[repr(usize)]
        pub enum Metric { $($variant),* }
        impl Metric {
            pub const ALL: &'static [Metric] = &[$(Metric::$variant),*];
            pub fn name(self) -> &'static str { match self { $(Metric::$variant => $name),* } }
            pub fn unit(self) -> &'static str { match self { $(Metric::$variant => $unit),* } }
            pub fn doc(self) -> &'static str { match self { $(Metric::$variant => $doc),* } }
        }
    };
}

metric_table! {
    BodyAccelRms "body_accel_rms" ["m/s²"] "RMS of the body acceleration ẍ₁";
    BodyAccelPeak "body_accel_peak" ["m/s²"] "max |ẍ₁|";
    BodyAccelMax "body_accel_max" ["m/s²"] "max ẍ₁ (bump overshoot)";
    BodyAccelMin "body_accel_min" ["m/s²"] "min ẍ₁ (bump undershoot)";
    RoadAccelRms "road_accel_rms" ["m/s²"] "RMS of z̈₀ (sine and bump roads: white-noise roads have no finite road acceleration)";
    RoadDisplacementRms "road_displacement_rms" ["m"] "RMS of z₀";
    Transmissibility "transmissibility" ["–"] "body_accel_rms / road_accel_rms";
    WorkingSpaceRms "working_space_rms" ["m"] "RMS of x₁ − x₂";
    WorkingSpacePeak "working_space_peak" ["m"] "max |x₁ − x₂|";
    TyreForceRms "tyre_force_rms" ["N"] "RMS of k_t (x₂ − z₀)";
    ActuatorPressureMean "actuator_pressure_mean" ["Pa"] "mean of P_A";
    ActuatorPressurePeak "actuator_pressure_peak" ["Pa"] "max of P_A";
    FrictionPowerMean "friction_power_mean" ["W"] "mean of −F_f ẋ (dissipation)";
    HydraulicPowerMean "hydraulic_power_mean" ["W"] "mean of P_s Q₁, the power the valve draws from the supply";
    ControlActiveFraction "control_active_fraction" ["–"] "share of the window with F_n,demand > 0";
    PressureAmplitude "pressure_amplitude" ["Pa"] "amplitude of P_A's fundamental at demand_frequency";
    PressureGain "pressure_gain" ["–"] "pressure_amplitude / demand_amplitude";
    PressurePhaseDeg "pressure_phase_deg" ["deg"] "phase of P_A's fundamental against the demand sine, (−180°, 180°], lag negative";
    BodyAccelRmsFl "body_accel_rms_fl" ["m/s²"] "full car: RMS of the body acceleration above the front left wheel";
    BodyAccelPeakFl "body_accel_peak_fl" ["m/s²"] "full car: max |body acceleration| above the front left wheel";
    WorkingSpaceRmsFl "working_space_rms_fl" ["m"] "full car: RMS of the front left working space (body corner − wheel)";
    WorkingSpacePeakFl "working_space_peak_fl" ["m"] "full car: max |front left working space|";
    TyreForceRmsFl "tyre_force_rms_fl" ["N"] "full car: RMS of the front left tyre force k_t (wheel − z₀) + c₀ (wheel rate − ż₀)";
    TransmissibilityFl "transmissibility_fl" ["–"] "full car: body_accel_rms at the front left corner / road_accel_rms (sine and bump)";
    ActuatorPressureMeanFl "actuator_pressure_mean_fl" ["Pa"] "full car: mean P_A of the front left friction damper";
    ActuatorPressurePeakFl "actuator_pressure_peak_fl" ["Pa"] "full car: max P_A of the front left friction damper";
    FrictionPowerMeanFl "friction_power_mean_fl" ["W"] "full car: mean dissipation of the front left friction damper";
    HydraulicPowerMeanFl "hydraulic_power_mean_fl" ["W"] "full car: mean P_s Q₁ of the front left friction damper's valve";
    ControlActiveFractionFl "control_active_fraction_fl" ["–"] "full car: share of the window the front left balance law demands a force";
    BodyAccelRmsFr "body_accel_rms_fr" ["m/s²"] "full car: RMS of the body acceleration above the front right wheel";
    BodyAccelPeakFr "body_accel_peak_fr" ["m/s²"] "full car: max |body acceleration| above the front right wheel";
    WorkingSpaceRmsFr "working_space_rms_fr" ["m"] "full car: RMS of the front right working space (body corner − wheel)";
    WorkingSpacePeakFr "working_space_peak_fr" ["m"] "full car: max |front right working space|";
    TyreForceRmsFr "tyre_force_rms_fr" ["N"] "full car: RMS of the front right tyre force k_t (wheel − z₀) + c₀ (wheel rate − ż₀)";
    TransmissibilityFr "transmissibility_fr" ["–"] "full car: body_accel_rms at the front right corner / road_accel_rms (sine and bump)";
    ActuatorPressureMeanFr "actuator_pressure_mean_fr" ["Pa"] "full car: mean P_A of the front right friction damper";
    ActuatorPressurePeakFr "actuator_pressure_peak_fr" ["Pa"] "full car: max P_A of the front right friction damper";
    FrictionPowerMeanFr "friction_power_mean_fr" ["W"] "full car: mean dissipation of the front right friction damper";
    HydraulicPowerMeanFr "hydraulic_power_mean_fr" ["W"] "full car: mean P_s Q₁ of the front right friction damper's valve";
    ControlActiveFractionFr "control_active_fraction_fr" ["–"] "full car: share of the window the front right balance law demands a force";
    BodyAccelRmsRl "body_accel_rms_rl" ["m/s²"] "full car: RMS of the body acceleration above the rear left wheel";
    BodyAccelPeakRl "body_accel_peak_rl" ["m/s²"] "full car: max |body acceleration| above the rear left wheel";
    WorkingSpaceRmsRl "working_space_rms_rl" ["m"] "full car: RMS of the rear left working space (body corner − wheel)";
    WorkingSpacePeakRl "working_space_peak_rl" ["m"] "full car: max |rear left working space|";
    TyreForceRmsRl "tyre_force_rms_rl" ["N"] "full car: RMS of the rear left tyre force k_t (wheel − z₀) + c₀ (wheel rate − ż₀)";
    TransmissibilityRl "transmissibility_rl" ["–"] "full car: body_accel_rms at the rear left corner / road_accel_rms (sine and bump)";
    ActuatorPressureMeanRl "actuator_pressure_mean_rl" ["Pa"] "full car: mean P_A of the rear left friction damper";
    ActuatorPressurePeakRl "actuator_pressure_peak_rl" ["Pa"] "full car: max P_A of the rear left friction damper";
    FrictionPowerMeanRl "friction_power_mean_rl" ["W"] "full car: mean dissipation of the rear left friction damper";
    HydraulicPowerMeanRl "hydraulic_power_mean_rl" ["W"] "full car: mean P_s Q₁ of the rear left friction damper's valve";
    ControlActiveFractionRl "control_active_fraction_rl" ["–"] "full car: share of the window the rear left balance law demands a force";
    BodyAccelRmsRr "body_accel_rms_rr" ["m/s²"] "full car: RMS of the body acceleration above the rear right wheel";
    BodyAccelPeakRr "body_accel_peak_rr" ["m/s²"] "full car: max |body acceleration| above the rear right wheel";
    WorkingSpaceRmsRr "working_space_rms_rr" ["m"] "full car: RMS of the rear right working space (body corner − wheel)";
    WorkingSpacePeakRr "working_space_peak_rr" ["m"] "full car: max |rear right working space|";
    TyreForceRmsRr "tyre_force_rms_rr" ["N"] "full car: RMS of the rear right tyre force k_t (wheel − z₀) + c₀ (wheel rate − ż₀)";
    TransmissibilityRr "transmissibility_rr" ["–"] "full car: body_accel_rms at the rear right corner / road_accel_rms (sine and bump)";
    ActuatorPressureMeanRr "actuator_pressure_mean_rr" ["Pa"] "full car: mean P_A of the rear right friction damper";
    ActuatorPressurePeakRr "actuator_pressure_peak_rr" ["Pa"] "full car: max P_A of the rear right friction damper";
    FrictionPowerMeanRr "friction_power_mean_rr" ["W"] "full car: mean dissipation of the rear right friction damper";
    HydraulicPowerMeanRr "hydraulic_power_mean_rr" ["W"] "full car: mean P_s Q₁ of the rear right friction damper's valve";
    ControlActiveFractionRr "control_active_fraction_rr" ["–"] "full car: share of the window the rear right balance law demands a force";
    BounceAccelRms "bounce_accel_rms" ["m/s²"] "full car: RMS of the body bounce acceleration at the CG";
    PitchAccelRms "pitch_accel_rms" ["rad/s²"] "full car: RMS of the body pitch acceleration";
    RollAccelRms "roll_accel_rms" ["rad/s²"] "full car: RMS of the body roll acceleration";
}

pub const N_METRICS: usize = Metric::ALL.len();

impl Metric {
    pub fn from_name(name: &str) -> Option<Metric> {
        Metric::ALL.iter().copied().find(|m| m.name() == name)
    }

    /// Whether the metric means something for an instance with these modes.
    pub fn applies(self, modes: Modes) -> bool {
        use Metric::*;
        match modes.model {
            ModelKind::QuarterCar => {
                let hydraulic = modes.control == Control::Balance;
                match self {
                    BodyAccelRms | BodyAccelPeak | BodyAccelMax | BodyAccelMin
                    | RoadDisplacementRms | WorkingSpaceRms | WorkingSpacePeak | TyreForceRms => {
                        true
                    }
                    RoadAccelRms | Transmissibility => {
                        matches!(modes.road, Road::Sine | Road::Bump)
                    }
                    ActuatorPressureMean
                    | ActuatorPressurePeak
                    | FrictionPowerMean
                    | HydraulicPowerMean
                    | ControlActiveFraction => hydraulic,
                    PressureAmplitude | PressureGain | PressurePhaseDeg => false,
                    _ => false,
                }
            }
            ModelKind::FullCar => match (self, self.full_car_slot()) {
                (RoadDisplacementRms, _) => true,
                (RoadAccelRms, _) => matches!(modes.road, Road::Sine | Road::Bump),
                (_, Some(FullCarSlot::Corner(kind, corner))) => match kind {
                    FullCarQuantity::Transmissibility => {
                        matches!(modes.road, Road::Sine | Road::Bump)
                    }
                    k if k.is_friction() => modes.has_friction_damper(corner),
                    _ => true,
                },
                (_, Some(FullCarSlot::Body(_))) => true,
                _ => false,
            },
            ModelKind::HydraulicDrive => match self {
                ActuatorPressureMean | ActuatorPressurePeak | HydraulicPowerMean
                | PressureAmplitude => true,
                PressureGain | PressurePhaseDeg => modes.demand == Demand::Pressure,
                _ => false,
            },
        }
    }
}

/// The per-corner quantities of the full car, in the order of the metric table.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FullCarQuantity {
    BodyAccelRms,
    BodyAccelPeak,
    WorkingSpaceRms,
    WorkingSpacePeak,
    TyreForceRms,
    Transmissibility,
    ActuatorPressureMean,
    ActuatorPressurePeak,
    FrictionPowerMean,
    HydraulicPowerMean,
    ControlActiveFraction,
}

impl FullCarQuantity {
    pub const ALL: [FullCarQuantity; 11] = [
        FullCarQuantity::BodyAccelRms,
        FullCarQuantity::BodyAccelPeak,
        FullCarQuantity::WorkingSpaceRms,
        FullCarQuantity::WorkingSpacePeak,
        FullCarQuantity::TyreForceRms,
        FullCarQuantity::Transmissibility,
        FullCarQuantity::ActuatorPressureMean,
        FullCarQuantity::ActuatorPressurePeak,
        FullCarQuantity::FrictionPowerMean,
        FullCarQuantity::HydraulicPowerMean,
        FullCarQuantity::ControlActiveFraction,
    ];
    /// A quantity of the corner's friction damper (empty where the corner has none).
    pub fn is_friction(self) -> bool {
        self as usize >= FullCarQuantity::ActuatorPressureMean as usize
    }
}

/// Where a full-car metric sits: a quantity at a corner, or a body quantity (0 bounce, 1 pitch,
/// 2 roll).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FullCarSlot {
    Corner(FullCarQuantity, usize),
    Body(usize),
}

impl Metric {
    /// The full-car metric's quantity and corner, or None for the other models' metrics.
    pub fn full_car_slot(self) -> Option<FullCarSlot> {
        let first = Metric::BodyAccelRmsFl as usize;
        let i = (self as usize).checked_sub(first)?;
        let per_corner = FullCarQuantity::ALL.len();
        if i < 4 * per_corner {
            Some(FullCarSlot::Corner(
                FullCarQuantity::ALL[i % per_corner],
                i / per_corner,
            ))
        } else {
            Some(FullCarSlot::Body(i - 4 * per_corner))
        }
    }

    /// The full-car metric of a quantity at a corner.
    pub fn at_corner(q: FullCarQuantity, corner: usize) -> Metric {
        Metric::ALL
            [Metric::BodyAccelRmsFl as usize + corner * FullCarQuantity::ALL.len() + q as usize]
    }
}

/// Whether an instance ran to the end of its window.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Status {
    Ok,
    /// A state turned non-finite or left its bounds (MODEL.md §3) at this step.
    Diverged {
        step: u64,
    },
}

impl Status {
    pub fn name(self) -> &'static str {
        match self {
            Status::Ok => "ok",
            Status::Diverged { .. } => "diverged",
        }
    }
}

/// Running sums over the metrics window, accumulated at step boundaries. The GPU keeps the same
/// fields in f32 (`struct Sums` in `shaders/types.wgsl`). Pressures are summed relative to the
/// initial P_A (`Coeffs::p_ref`) so the sums stay small where the mean is large.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Sums {
    pub count: f64,
    pub accel_sq: f64,
    pub accel_abs_max: f64,
    pub accel_max: f64,
    pub accel_min: f64,
    pub road_sq: f64,
    pub road_acc_sq: f64,
    pub ws_sq: f64,
    pub ws_abs_max: f64,
    pub tyre_sq: f64,
    pub pa_rel: f64,
    pub pa_max: f64,
    pub friction_power: f64,
    pub hydraulic_power: f64,
    pub active_samples: f64,
    pub pa_cos: f64,
    pub pa_sin: f64,
}

impl Sums {
    /// Empty sums (extremes start at ∓∞ so the first sample sets them).
    pub fn new() -> Sums {
        Sums {
            accel_max: f64::NEG_INFINITY,
            accel_min: f64::INFINITY,
            pa_max: f64::NEG_INFINITY,
            ..Sums::default()
        }
    }

    /// Adds the sample at step k (state `y` at t_k, observables from the right-hand side there).
    pub fn accumulate(&mut self, c: &Coeffs, y: &State, obs: &Observables, k: u64) {
        let a = obs.body_accel;
        let ws = y[X1] - y[X2];
        let tyre = c.k_t * (y[X2] - obs.z0);
        let pa_rel = y[PA] - c.p_ref;
        let phase = 2.0 * PI * crate::model::road::input_phase(c.demand_cycles_per_step, k, 0.0);
        self.count += 1.0;
        self.accel_sq += a * a;
        self.accel_abs_max = self.accel_abs_max.max(a.abs());
        self.accel_max = self.accel_max.max(a);
        self.accel_min = self.accel_min.min(a);
        self.road_sq += obs.z0 * obs.z0;
        self.road_acc_sq += obs.z0_acc * obs.z0_acc;
        self.ws_sq += ws * ws;
        self.ws_abs_max = self.ws_abs_max.max(ws.abs());
        self.tyre_sq += tyre * tyre;
        self.pa_rel += pa_rel;
        self.pa_max = self.pa_max.max(y[PA]);
        self.friction_power += -obs.friction_force * (y[V1] - y[V2]);
        self.hydraulic_power += y[PS] * obs.q1;
        self.active_samples += if obs.demand_active { 1.0 } else { 0.0 };
        self.pa_cos += pa_rel * phase.cos();
        self.pa_sin += pa_rel * phase.sin();
    }

    /// Merges the sums of a later part of the window (the GPU sums each dispatch apart).
    pub fn merge(&mut self, o: &Sums) {
        self.count += o.count;
        self.accel_sq += o.accel_sq;
        self.accel_abs_max = self.accel_abs_max.max(o.accel_abs_max);
        self.accel_max = self.accel_max.max(o.accel_max);
        self.accel_min = self.accel_min.min(o.accel_min);
        self.road_sq += o.road_sq;
        self.road_acc_sq += o.road_acc_sq;
        self.ws_sq += o.ws_sq;
        self.ws_abs_max = self.ws_abs_max.max(o.ws_abs_max);
        self.tyre_sq += o.tyre_sq;
        self.pa_rel += o.pa_rel;
        self.pa_max = self.pa_max.max(o.pa_max);
        self.friction_power += o.friction_power;
        self.hydraulic_power += o.hydraulic_power;
        self.active_samples += o.active_samples;
        self.pa_cos += o.pa_cos;
        self.pa_sin += o.pa_sin;
    }
}

/// One instance's metric values; `None` is an empty CSV cell (does not apply, or diverged).
pub type MetricValues = [Option<f64>; N_METRICS];

/// Turns the sums of an instance into metric values.
pub fn finish(c: &Coeffs, sums: &Sums, status: Status) -> MetricValues {
    let mut out: MetricValues = [None; N_METRICS];
    if status != Status::Ok || sums.count == 0.0 {
        return out;
    }
    let modes = c.modes();
    let n = sums.count;
    let rms = |s: f64| (s / n).sqrt();
    let body_rms = rms(sums.accel_sq);
    let road_acc_rms = rms(sums.road_acc_sq);
    let a_cos = 2.0 * sums.pa_cos / n;
    let a_sin = 2.0 * sums.pa_sin / n;
    let amplitude = (a_cos * a_cos + a_sin * a_sin).sqrt();
    for &m in Metric::ALL {
        if !m.applies(modes) {
            continue;
        }
        use Metric::*;
        let v = match m {
            BodyAccelRms => Some(body_rms),
            BodyAccelPeak => Some(sums.accel_abs_max),
            BodyAccelMax => Some(sums.accel_max),
            BodyAccelMin => Some(sums.accel_min),
            RoadAccelRms => Some(road_acc_rms),
            RoadDisplacementRms => Some(rms(sums.road_sq)),
            Transmissibility => (road_acc_rms > 0.0).then(|| body_rms / road_acc_rms),
            WorkingSpaceRms => Some(rms(sums.ws_sq)),
            WorkingSpacePeak => Some(sums.ws_abs_max),
            TyreForceRms => Some(rms(sums.tyre_sq)),
            ActuatorPressureMean => Some(c.p_ref + sums.pa_rel / n),
            ActuatorPressurePeak => Some(sums.pa_max),
            FrictionPowerMean => Some(sums.friction_power / n),
            HydraulicPowerMean => Some(sums.hydraulic_power / n),
            ControlActiveFraction => Some(sums.active_samples / n),
            PressureAmplitude => Some(amplitude),
            PressureGain => (c.demand_amp > 0.0).then(|| amplitude / c.demand_amp),
            PressurePhaseDeg => (c.demand_amp > 0.0).then(|| {
                // P_A ≈ A sin(ωt + φ): the sine sum is A cos φ, the cosine sum A sin φ.
                let deg = a_cos.atan2(a_sin).to_degrees();
                if deg <= -180.0 {
                    deg + 360.0
                } else {
                    deg
                }
            }),
            _ => None,
        };
        out[m as usize] = v.filter(|x| x.is_finite());
    }
    out
}

/// Running sums of the full car's metrics window (the GPU keeps the same layout in f32, stride
/// [`FULL_SUMS_STRIDE`]). Index constants below.
pub type FullSums = [f64; FULL_SUMS_LEN];
pub const FULL_SUMS_LEN: usize = 46;
pub const FULL_SUMS_STRIDE: usize = 48;
pub const FS_COUNT: usize = 0;
/// Per corner i at FS_CORNER + 5 i: accel², |accel| max, ws², |ws| max, tyre².
pub const FS_CORNER: usize = 1;
/// Per corner i at FS_DAMPER + 5 i: P_A − p_ref, P_A max, friction power, hydraulic power,
/// active samples.
pub const FS_DAMPER: usize = 21;
pub const FS_BOUNCE_SQ: usize = 41;
pub const FS_PITCH_SQ: usize = 42;
pub const FS_ROLL_SQ: usize = 43;
pub const FS_ROAD_SQ: usize = 44;
pub const FS_ROAD_ACC_SQ: usize = 45;

/// Empty full-car sums (P_A maxima start at −∞).
pub fn full_sums_new() -> FullSums {
    let mut s = [0.0; FULL_SUMS_LEN];
    for i in 0..4 {
        s[FS_DAMPER + 5 * i + 1] = f64::NEG_INFINITY;
    }
    s
}

/// Adds the full car's sample at a step boundary.
pub fn full_sums_accumulate(
    s: &mut FullSums,
    c: &Coeffs,
    y: &crate::model::vehicle::FullState,
    obs: &crate::model::vehicle::FullObservables,
) {
    use crate::model::vehicle::HYD0;
    s[FS_COUNT] += 1.0;
    for i in 0..4 {
        let b = FS_CORNER + 5 * i;
        let a = obs.corner_accel[i];
        let ws = obs.working_space[i];
        s[b] += a * a;
        s[b + 1] = s[b + 1].max(a.abs());
        s[b + 2] += ws * ws;
        s[b + 3] = s[b + 3].max(ws.abs());
        s[b + 4] += obs.tyre_force[i] * obs.tyre_force[i];
        let d = FS_DAMPER + 5 * i;
        let h = HYD0 + 4 * i;
        s[d] += y[h + 2] - c.p_ref;
        s[d + 1] = s[d + 1].max(y[h + 2]);
        s[d + 2] += -obs.friction_force[i] * obs.working_rate[i];
        s[d + 3] += y[h + 3] * obs.q1[i];
        s[d + 4] += if obs.demand_active[i] { 1.0 } else { 0.0 };
    }
    s[FS_BOUNCE_SQ] += obs.qdd[0] * obs.qdd[0];
    s[FS_PITCH_SQ] += obs.qdd[1] * obs.qdd[1];
    s[FS_ROLL_SQ] += obs.qdd[2] * obs.qdd[2];
    s[FS_ROAD_SQ] += obs.z0_ref * obs.z0_ref;
    s[FS_ROAD_ACC_SQ] += obs.z0_acc_ref * obs.z0_acc_ref;
}

/// Merges the sums of a later part of the window.
pub fn full_sums_merge(s: &mut FullSums, o: &FullSums) {
    for (k, (a, b)) in s.iter_mut().zip(o).enumerate() {
        let is_max = (FS_CORNER..FS_DAMPER).contains(&k) && (k - FS_CORNER) % 5 % 2 == 1
            || (FS_DAMPER..FS_BOUNCE_SQ).contains(&k) && (k - FS_DAMPER) % 5 == 1;
        *a = if is_max { a.max(*b) } else { *a + *b };
    }
}

/// Turns full-car sums into metric values.
pub fn full_car_finish(c: &Coeffs, s: &FullSums, status: Status) -> MetricValues {
    let mut out: MetricValues = [None; N_METRICS];
    let n = s[FS_COUNT];
    if status != Status::Ok || n == 0.0 {
        return out;
    }
    let modes = c.modes();
    let rms = |v: f64| (v / n).sqrt();
    let road_acc = rms(s[FS_ROAD_ACC_SQ]);
    for &m in Metric::ALL {
        if !m.applies(modes) {
            continue;
        }
        let v = match m.full_car_slot() {
            Some(FullCarSlot::Corner(q, i)) => {
                let b = FS_CORNER + 5 * i;
                let d = FS_DAMPER + 5 * i;
                match q {
                    FullCarQuantity::BodyAccelRms => Some(rms(s[b])),
                    FullCarQuantity::BodyAccelPeak => Some(s[b + 1]),
                    FullCarQuantity::WorkingSpaceRms => Some(rms(s[b + 2])),
                    FullCarQuantity::WorkingSpacePeak => Some(s[b + 3]),
                    FullCarQuantity::TyreForceRms => Some(rms(s[b + 4])),
                    FullCarQuantity::Transmissibility => {
                        (road_acc > 0.0).then(|| rms(s[b]) / road_acc)
                    }
                    FullCarQuantity::ActuatorPressureMean => Some(c.p_ref + s[d] / n),
                    FullCarQuantity::ActuatorPressurePeak => Some(s[d + 1]),
                    FullCarQuantity::FrictionPowerMean => Some(s[d + 2] / n),
                    FullCarQuantity::HydraulicPowerMean => Some(s[d + 3] / n),
                    FullCarQuantity::ControlActiveFraction => Some(s[d + 4] / n),
                }
            }
            Some(FullCarSlot::Body(j)) => Some(rms(s[FS_BOUNCE_SQ + j])),
            None => match m {
                Metric::RoadDisplacementRms => Some(rms(s[FS_ROAD_SQ])),
                Metric::RoadAccelRms => Some(road_acc),
                _ => None,
            },
        };
        out[m as usize] = v.filter(|x| x.is_finite());
    }
    out
}
