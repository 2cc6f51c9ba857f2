//! The metrics of docs/model.md §5: names, units, docs and when each applies, and the run status.
//! The quarter-car and hydraulic-drive metrics are listed once below; the seven-DOF car's
//! per-corner rows are generated from [`CornerQuantity`] × [`CORNERS`], so a corner metric's
//! name, unit and doc exist in one place.

use super::coeffs::{Demand, ModelKind, Modes, Road, CORNERS};
use std::sync::LazyLock;

/// A metric: an index into the metric table, in output column order.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Metric(u16);

macro_rules! base_metrics {
    ($( $variant:ident $name:literal [$unit:literal] $doc:literal; )*) => {
        #[allow(non_upper_case_globals)]
        impl Metric {
            base_metrics!(@consts 0u16; $($variant)*);
        }
        /// (name, unit, doc) of the quarter-car and hydraulic-drive metrics, in table order.
        const BASE: &[(&str, &str, &str)] = &[$(($name, $unit, $doc)),*];
    };
    (@consts $n:expr; $first:ident $($rest:ident)*) => {
        pub const $first: Metric = Metric($n);
        base_metrics!(@consts $n + 1u16; $($rest)*);
    };
    (@consts $n:expr;) => {};
}

base_metrics! {
    BodyAccelRms "body_accel_rms" ["m/s²"] "RMS of the body acceleration ẍ₁";
    BodyAccelPeak "body_accel_peak" ["m/s²"] "max |ẍ₁|";
    BodyAccelMax "body_accel_max" ["m/s²"] "max ẍ₁ (bump overshoot)";
    BodyAccelMin "body_accel_min" ["m/s²"] "min ẍ₁ (bump undershoot)";
    BodyAccelWkRms "body_accel_wk_rms" ["m/s²"] "RMS of ẍ₁ weighted by ISO 2631-1 W_k (vertical comfort; the standard's analogue filter, started at rest at t = 0)";
    BodyAccelVdv "body_accel_vdv" ["m/s^1.75"] "vibration dose value (∫ a_w⁴ dt)^¼ of the W_k-weighted ẍ₁ over the window (ISO 2631-1 §6.3.2)";
    RoadAccelRms "road_accel_rms" ["m/s²"] "RMS of z̈₀ (sine and bump roads; not the random roads: the 2nd-order filter's z̈₀ is white, so its RMS would be set by the grid, and the ISO 8608 road has none)";
    RoadDisplacementRms "road_displacement_rms" ["m"] "RMS of z₀";
    Transmissibility "transmissibility" ["–"] "body_accel_rms / road_accel_rms (sine and bump roads)";
    WorkingSpaceRms "working_space_rms" ["m"] "RMS of x₁ − x₂";
    WorkingSpacePeak "working_space_peak" ["m"] "max |x₁ − x₂|";
    TyreForceRms "tyre_force_rms" ["N"] "RMS of k_t (x₂ − z₀)";
    TyreLoadRatio "tyre_load_ratio" ["–"] "tyre_force_rms / (M₁ + M₂)g, the dynamic tyre load over the static one";
    TyreContactLossFraction "tyre_contact_loss_fraction" ["–"] "share of the window with the total tyre load (M₁ + M₂)g − k_t(x₂ − z₀) ≤ 0: the wheel off the road (unilateral tyre) or pulled down by a linear tyre";
    ActuatorPressureMean "actuator_pressure_mean" ["Pa"] "mean of P_A";
    ActuatorPressurePeak "actuator_pressure_peak" ["Pa"] "max of P_A";
    FrictionPowerMean "friction_power_mean" ["W"] "mean of −F_f ẋ (dissipation)";
    HydraulicPowerMean "hydraulic_power_mean" ["W"] "mean of P_s Q₁, the power the valve draws from the supply";
    ControlActiveFraction "control_active_fraction" ["–"] "share of the window with F_n,demand > 0";
    PressureAmplitude "pressure_amplitude" ["Pa"] "amplitude of P_A's fundamental at demand_frequency";
    PressureGain "pressure_gain" ["–"] "pressure_amplitude / demand_amplitude";
    PressurePhaseDeg "pressure_phase_deg" ["deg"] "phase of P_A's fundamental against the demand sine, (−180°, 180°], lag negative; empty where P_A does not respond (its amplitude below 1e-6 of the demand or 1.2e-7 of P_A, one f32 step)";
}

/// The per-corner quantities of the full car, in the order of their rows at each corner.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CornerQuantity {
    BodyAccelRms,
    BodyAccelPeak,
    BodyAccelMax,
    BodyAccelMin,
    BodyAccelWkRms,
    BodyAccelVdv,
    WorkingSpaceRms,
    WorkingSpacePeak,
    TyreForceRms,
    TyreLoadRatio,
    Transmissibility,
    TyreContactLossFraction,
    ActuatorPressureMean,
    ActuatorPressurePeak,
    FrictionPowerMean,
    HydraulicPowerMean,
    ControlActiveFraction,
}

/// Kept for existing callers: the per-corner quantities used to be named this.
pub type FullCarQuantity = CornerQuantity;

impl CornerQuantity {
    pub const ALL: [CornerQuantity; 17] = [
        CornerQuantity::BodyAccelRms,
        CornerQuantity::BodyAccelPeak,
        CornerQuantity::BodyAccelMax,
        CornerQuantity::BodyAccelMin,
        CornerQuantity::BodyAccelWkRms,
        CornerQuantity::BodyAccelVdv,
        CornerQuantity::WorkingSpaceRms,
        CornerQuantity::WorkingSpacePeak,
        CornerQuantity::TyreForceRms,
        CornerQuantity::TyreLoadRatio,
        CornerQuantity::Transmissibility,
        CornerQuantity::TyreContactLossFraction,
        CornerQuantity::ActuatorPressureMean,
        CornerQuantity::ActuatorPressurePeak,
        CornerQuantity::FrictionPowerMean,
        CornerQuantity::HydraulicPowerMean,
        CornerQuantity::ControlActiveFraction,
    ];

    /// A quantity of the corner's friction damper (empty where the corner has none).
    pub fn is_friction(self) -> bool {
        self as usize >= CornerQuantity::ActuatorPressureMean as usize
    }

    /// (name stem, unit, doc with `{corner}` for the corner's long name).
    fn describe(self) -> (&'static str, &'static str, &'static str) {
        use CornerQuantity::*;
        match self {
            BodyAccelRms => ("body_accel_rms", "m/s²", "RMS of the body acceleration above the {corner} wheel"),
            BodyAccelPeak => ("body_accel_peak", "m/s²", "max |body acceleration| above the {corner} wheel"),
            BodyAccelMax => ("body_accel_max", "m/s²", "largest (signed) body acceleration above the {corner} wheel: the overshoot"),
            BodyAccelMin => ("body_accel_min", "m/s²", "smallest (signed) body acceleration above the {corner} wheel: the undershoot"),
            BodyAccelWkRms => ("body_accel_wk_rms", "m/s²", "RMS of the body acceleration above the {corner} wheel weighted by ISO 2631-1 W_k (the heave, pitch and roll accelerations each filtered from rest at t = 0, then combined)"),
            BodyAccelVdv => ("body_accel_vdv", "m/s^1.75", "vibration dose value (∫ a_w⁴ dt)^¼ of the W_k-weighted body acceleration above the {corner} wheel over the window"),
            WorkingSpaceRms => ("working_space_rms", "m", "RMS of the {corner} working space (body corner − wheel)"),
            WorkingSpacePeak => ("working_space_peak", "m", "max |{corner} working space|"),
            TyreForceRms => ("tyre_force_rms", "N", "RMS of the {corner} tyre's elastic force k_t (wheel − z₀); the tyre damping force is left out (on the ISO 8608 road ż₀ jumps at every grid point)"),
            TyreLoadRatio => ("tyre_load_ratio", "–", "tyre_force_rms at the {corner} wheel over its static load (the body's weight by the lever rule, plus the wheel's or half the axle's)"),
            Transmissibility => ("transmissibility", "–", "body_accel_rms at the {corner} corner / road_accel_rms (sine and bump roads)"),
            TyreContactLossFraction => ("tyre_contact_loss_fraction", "–", "share of the window with the {corner} tyre's total load (static load − k_t(wheel − z₀)) ≤ 0"),
            ActuatorPressureMean => ("actuator_pressure_mean", "Pa", "mean P_A of the {corner} friction damper"),
            ActuatorPressurePeak => ("actuator_pressure_peak", "Pa", "max P_A of the {corner} friction damper"),
            FrictionPowerMean => ("friction_power_mean", "W", "mean dissipation of the {corner} friction damper"),
            HydraulicPowerMean => ("hydraulic_power_mean", "W", "mean P_s Q₁ of the {corner} friction damper's valve"),
            ControlActiveFraction => ("control_active_fraction", "–", "share of the window the {corner} control law demands a force"),
        }
    }
}

/// Whether a road has a road acceleration with a finite RMS of its own: the sine and the bump.
/// The `random` road's z̈₀ is the shaping filter's white input (its spectrum is flat above f_c,
/// 2g²(2πf_c)⁴), so the RMS of the interpolant's z̈₀ measures the grid, not the road; the ISO
/// 8608 road has none.
pub fn road_accel_defined(road: Road) -> bool {
    matches!(road, Road::Sine | Road::Bump)
}

/// Long names of the corners, in corner order.
const CORNER_NAMES: [&str; 4] = ["front left", "front right", "rear left", "rear right"];

/// The body rows of the full car: (name, unit, doc).
const BODY: [(&str, &str, &str); 3] = [
    (
        "bounce_accel_rms",
        "m/s²",
        "RMS of the body bounce acceleration at the CG",
    ),
    (
        "pitch_accel_rms",
        "rad/s²",
        "RMS of the body pitch acceleration",
    ),
    (
        "roll_accel_rms",
        "rad/s²",
        "RMS of the body roll acceleration",
    ),
];

const N_BASE: usize = BASE.len();
const N_CORNER_ROWS: usize = 4 * CornerQuantity::ALL.len();
pub const N_METRICS: usize = N_BASE + N_CORNER_ROWS + BODY.len();

const fn all_metrics() -> [Metric; N_METRICS] {
    let mut out = [Metric(0); N_METRICS];
    let mut i = 0;
    while i < N_METRICS {
        out[i] = Metric(i as u16);
        i += 1;
    }
    out
}
const ALL_METRICS: [Metric; N_METRICS] = all_metrics();

struct Row {
    name: String,
    unit: &'static str,
    doc: String,
}

/// The whole table, built once: the base rows, the corner rows, the body rows.
static TABLE: LazyLock<Vec<Row>> = LazyLock::new(|| {
    let mut rows: Vec<Row> = BASE
        .iter()
        .map(|&(name, unit, doc)| Row {
            name: name.into(),
            unit,
            doc: doc.into(),
        })
        .collect();
    for (corner, long) in CORNERS.iter().zip(CORNER_NAMES) {
        for q in CornerQuantity::ALL {
            let (stem, unit, doc) = q.describe();
            rows.push(Row {
                name: format!("{stem}_{corner}"),
                unit,
                doc: format!("full car: {}", doc.replace("{corner}", long)),
            });
        }
    }
    for (name, unit, doc) in BODY {
        rows.push(Row {
            name: name.into(),
            unit,
            doc: format!("full car: {doc}"),
        });
    }
    rows
});

/// Where a full-car metric sits: a quantity at a corner, or a body quantity (0 bounce, 1 pitch,
/// 2 roll).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FullCarSlot {
    Corner(CornerQuantity, usize),
    Body(usize),
}

#[allow(non_upper_case_globals)]
impl Metric {
    pub const BounceAccelRms: Metric = Metric((N_BASE + N_CORNER_ROWS) as u16);
    pub const PitchAccelRms: Metric = Metric((N_BASE + N_CORNER_ROWS + 1) as u16);
    pub const RollAccelRms: Metric = Metric((N_BASE + N_CORNER_ROWS + 2) as u16);
}

impl Metric {
    /// Every metric, in output column order.
    pub const ALL: &'static [Metric] = &ALL_METRICS;

    /// Position in the table (and in [`MetricValues`]).
    pub fn index(self) -> usize {
        self.0 as usize
    }
    pub fn name(self) -> &'static str {
        &TABLE[self.index()].name
    }
    pub fn unit(self) -> &'static str {
        TABLE[self.index()].unit
    }
    pub fn doc(self) -> &'static str {
        &TABLE[self.index()].doc
    }
    pub fn from_name(name: &str) -> Option<Metric> {
        Metric::ALL.iter().copied().find(|m| m.name() == name)
    }

    /// The full-car metric's quantity and corner, or None for the other models' metrics.
    pub fn full_car_slot(self) -> Option<FullCarSlot> {
        let i = self.index().checked_sub(N_BASE)?;
        let per_corner = CornerQuantity::ALL.len();
        if i < N_CORNER_ROWS {
            Some(FullCarSlot::Corner(
                CornerQuantity::ALL[i % per_corner],
                i / per_corner,
            ))
        } else {
            Some(FullCarSlot::Body(i - N_CORNER_ROWS))
        }
    }

    /// The full-car metric of a quantity at a corner.
    pub fn at_corner(q: CornerQuantity, corner: usize) -> Metric {
        Metric((N_BASE + corner * CornerQuantity::ALL.len() + q as usize) as u16)
    }

    /// Whether the metric means something for an instance with these modes.
    pub fn applies(self, modes: Modes) -> bool {
        match modes.model {
            ModelKind::QuarterCar => {
                let hydraulic = modes.control.has_friction_damper();
                match self {
                    Metric::BodyAccelRms
                    | Metric::BodyAccelPeak
                    | Metric::BodyAccelMax
                    | Metric::BodyAccelMin
                    | Metric::BodyAccelWkRms
                    | Metric::BodyAccelVdv
                    | Metric::RoadDisplacementRms
                    | Metric::WorkingSpaceRms
                    | Metric::WorkingSpacePeak
                    | Metric::TyreForceRms
                    | Metric::TyreLoadRatio
                    | Metric::TyreContactLossFraction => true,
                    Metric::RoadAccelRms | Metric::Transmissibility => {
                        road_accel_defined(modes.road)
                    }
                    Metric::ActuatorPressureMean
                    | Metric::ActuatorPressurePeak
                    | Metric::FrictionPowerMean
                    | Metric::HydraulicPowerMean
                    | Metric::ControlActiveFraction => hydraulic,
                    _ => false,
                }
            }
            ModelKind::FullCar => match (self, self.full_car_slot()) {
                (Metric::RoadDisplacementRms, _) => true,
                (Metric::RoadAccelRms, _) => road_accel_defined(modes.road),
                (_, Some(FullCarSlot::Corner(kind, corner))) => match kind {
                    CornerQuantity::Transmissibility => road_accel_defined(modes.road),
                    k if k.is_friction() => modes.has_friction_damper(corner),
                    _ => true,
                },
                (_, Some(FullCarSlot::Body(_))) => true,
                _ => false,
            },
            ModelKind::HydraulicDrive => match self {
                Metric::ActuatorPressureMean
                | Metric::ActuatorPressurePeak
                | Metric::HydraulicPowerMean
                | Metric::PressureAmplitude => true,
                Metric::PressureGain | Metric::PressurePhaseDeg => modes.demand == Demand::Pressure,
                _ => false,
            },
        }
    }
}

/// Whether an instance ran to the end of its window.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Status {
    Ok,
    /// A state turned non-finite or left its bounds (docs/model.md §3) at this step.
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

/// One instance's metric values; `None` is an empty CSV cell (does not apply, or diverged).
pub type MetricValues = [Option<f64>; N_METRICS];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_are_unique_and_corner_rows_round_trip() {
        let mut names: Vec<&str> = Metric::ALL.iter().map(|m| m.name()).collect();
        names.sort();
        names.dedup();
        assert_eq!(names.len(), N_METRICS);
        for q in CornerQuantity::ALL {
            for (i, corner) in CORNERS.iter().enumerate() {
                let m = Metric::at_corner(q, i);
                assert_eq!(m.full_car_slot(), Some(FullCarSlot::Corner(q, i)));
                assert!(m.name().ends_with(corner), "{}", m.name());
            }
        }
        assert_eq!(
            Metric::from_name("roll_accel_rms").unwrap().full_car_slot(),
            Some(FullCarSlot::Body(2))
        );
        assert_eq!(Metric::BodyAccelRms.name(), "body_accel_rms");
        assert_eq!(Metric::PressurePhaseDeg.name(), "pressure_phase_deg");
        assert_eq!(
            Metric::from_name("tyre_force_rms_rr"),
            Some(Metric::at_corner(CornerQuantity::TyreForceRms, 3))
        );
    }
}
