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
                }
            }
            ModelKind::HydraulicDrive => match self {
                ActuatorPressureMean | ActuatorPressurePeak | HydraulicPowerMean
                | PressureAmplitude => true,
                PressureGain | PressurePhaseDeg => modes.demand == Demand::Pressure,
                _ => false,
            },
        }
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
        };
        out[m as usize] = v.filter(|x| x.is_finite());
    }
    out
}
