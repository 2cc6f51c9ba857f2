//! The one parameter table (docs/model.md §1): every per-instance parameter's canonical name, symbol,
//! unit, default, physical bounds and one-line doc. The scenario parser, the `--params` CSV
//! reader, the output CSV writer, `frictionmap params` and the README all read it; nothing else
//! repeats it.

use std::fmt;

/// Which part of the model a parameter belongs to (used for documentation and to decide which
/// parameters a model reads).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Group {
    QuarterCar,
    FrictionDamper,
    HydraulicDrive,
    RoadInput,
    DemandInput,
    FullCar,
}

impl Group {
    pub fn title(self) -> &'static str {
        match self {
            Group::QuarterCar => "Quarter car (Table 1)",
            Group::FrictionDamper => "Friction damper and controller",
            Group::HydraulicDrive => "Hydraulic drive (Table 1)",
            Group::RoadInput => "Road inputs",
            Group::DemandInput => "Demand inputs (hydraulic drive alone)",
            Group::FullCar => "Seven-DOF vehicle (Table 1, docs/model.md §7; full_car)",
        }
    }
}

/// How values of a parameter are constrained beyond their bounds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ValueKind {
    Real,
    /// Must be a whole number (seeds, road classes). Bounds keep integers exact in f32 too.
    Integer,
}

/// One row of the parameter table.
#[derive(Clone, Copy, Debug)]
pub struct ParamSpec {
    pub id: Param,
    pub name: &'static str,
    pub symbol: &'static str,
    pub unit: &'static str,
    pub default: f64,
    pub min: f64,
    pub max: f64,
    pub kind: ValueKind,
    pub group: Group,
    pub doc: &'static str,
}

impl ParamSpec {
    /// Checks one value against the bounds; the error names the parameter, the value and the range.
    pub fn check(&self, value: f64) -> Result<(), String> {
        if !value.is_finite() {
            return Err(format!(
                "`{}` = {value} is not a finite number (allowed: {} ≤ {} ≤ {} {})",
                self.name, self.min, self.name, self.max, self.unit
            ));
        }
        if value < self.min || value > self.max {
            return Err(format!(
                "`{}` = {value} is outside its physical bounds {} ≤ {} ≤ {} {}",
                self.name, self.min, self.name, self.max, self.unit
            ));
        }
        if self.kind == ValueKind::Integer && value.fract() != 0.0 {
            return Err(format!(
                "`{}` = {value} must be a whole number between {} and {}",
                self.name, self.min, self.max
            ));
        }
        Ok(())
    }
}

macro_rules! parameter_table {
    ($( $variant:ident $name:literal $symbol:literal [$unit:literal] default $default:literal
        bounds [$min:literal, $max:literal] $kind:ident $group:ident $doc:literal; )*) => {
        /// Index of a parameter in [`PARAMS`] and in a [`ParamValues`] vector.
        #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
        #[repr(usize)]
        pub enum Param { $($variant),* }

        /// The parameter table, in [`Param`] order.
        pub const PARAMS: &[ParamSpec] = &[
            $( ParamSpec {
                id: Param::$variant,
                name: $name,
                symbol: $symbol,
                unit: $unit,
                default: $default,
                min: $min,
                max: $max,
                kind: ValueKind::$kind,
                group: Group::$group,
                doc: $doc,
            } ),*
        ];
    };
}

parameter_table! {
    SprungMass "sprung_mass" "M₁" ["kg"] default 165.0 bounds [10.0, 5000.0] Real QuarterCar
        "quarter of the body mass";
    UnsprungMass "unsprung_mass" "M₂" ["kg"] default 20.0 bounds [1.0, 500.0] Real QuarterCar
        "wheel, hub and half the suspension links";
    SpringRate "spring_rate" "k_s" ["N/m"] default 12000.0 bounds [100.0, 1.0e6] Real QuarterCar
        "suspension spring";
    DampingRatio "damping_ratio" "ξ" ["–"] default 0.25 bounds [0.0, 5.0] Real QuarterCar
        "viscous damper of eq. 1, c = 2 ξ ω₁ M₁ with ω₁ = √(k_s/M₁)";
    TyreStiffness "tyre_stiffness" "k_t" ["N/m"] default 143000.0 bounds [1000.0, 1.0e7] Real QuarterCar
        "tyre vertical stiffness";
    BumpStopStiffness "bump_stop_stiffness" "k_bs" ["N/m"] default 0.0 bounds [0.0, 1.0e7] Real QuarterCar
        "bump stops: a spring k_bs against the travel x₁ − x₂ beyond the clearance either way, at every suspension (quarter car and each seven-DOF corner); 0 = none, the paper's model";
    BumpStopClearance "bump_stop_clearance" "x_bs" ["m"] default 0.1 bounds [0.001, 1.0] Real QuarterCar
        "bump stops: free travel either side of the static position before a stop engages";

    Mu "mu" "μ" ["–"] default 0.4 bounds [0.0, 2.0] Real FrictionDamper
        "actual friction coefficient of the pads (eq. 3)";
    B "b" "b" ["–"] default 2.0 bounds [0.0, 20.0] Real FrictionDamper
        "balance-law gain b = 1/μ_assumed (eq. 18); μb = 1 cancels the spring on the return stroke";
    SkyhookGain "skyhook_gain" "c_sky" ["N·s/m"] default 1500.0 bounds [0.0, 1.0e5] Real FrictionDamper
        "control = skyhook or hybrid: normal-force demand b c_sky |ẋ_body| while the body moves away from the wheel (friction ≈ c_sky |ẋ_body| at μb = 1)";
    GroundhookGain "groundhook_gain" "c_gnd" ["N·s/m"] default 1500.0 bounds [0.0, 1.0e5] Real FrictionDamper
        "control = groundhook or hybrid: normal-force demand b c_gnd |ẋ_wheel| while the wheel moves towards the body";
    HybridBlend "hybrid_blend" "α" ["–"] default 0.5 bounds [0.0, 1.0] Real FrictionDamper
        "control = hybrid: demand α·skyhook + (1 − α)·groundhook";
    MinimumNormalForce "minimum_normal_force" "F_min" ["N"] default 0.0 bounds [0.0, 1.0e5] Real FrictionDamper
        "control = skyhook, groundhook or hybrid: the least normal-force demand (the law's off state)";
    ConstantNormalForce "constant_normal_force" "F_c" ["N"] default 300.0 bounds [0.0, 1.0e5] Real FrictionDamper
        "control = constant: the fixed normal-force demand of a friction damper without control";
    SemiActiveMinDamping "semi_active_c_min" "c_min" ["N·s/m"] default 300.0 bounds [0.0, 1.0e5] Real FrictionDamper
        "control = semi_active_viscous: the least damping of the ideal semi-active damper (its skyhook law's off state)";
    SemiActiveMaxDamping "semi_active_c_max" "c_max" ["N·s/m"] default 4000.0 bounds [0.0, 1.0e5] Real FrictionDamper
        "control = semi_active_viscous: the largest damping of the ideal semi-active damper";
    FrictionDelay "friction_delay" "T" ["s"] default 0.01 bounds [0.0, 0.2] Real FrictionDamper
        "frictional memory: pure delay of the friction force on the normal force (eq. 3)";
    FrictionVelocityScale "friction_velocity_scale" "v_ε" ["m/s"] default 0.0025 bounds [1.0e-5, 1.0] Real FrictionDamper
        "smoothing of sgn(ẋ) as tanh(ẋ/v_ε), or with friction = karnopp the stick band |ẋ| < v_ε; not in the paper (docs/model.md §3)";
    PistonArea "piston_area" "A_p" ["m²"] default 6.28e-4 bounds [1.0e-6, 1.0e-1] Real FrictionDamper
        "area of the pad pistons, F_n = A_p max(P_A, 0) (eq. 16)";

    PumpFlow "pump_flow" "Q_p" ["m³/s"] default 9.0e-5 bounds [0.0, 1.0e-1] Real HydraulicDrive
        "pump delivery (eq. 7)";
    CrackingPressure "cracking_pressure" "P_c" ["Pa"] default 64.0e5 bounds [1.0e4, 1.0e8] Real HydraulicDrive
        "relief valve cracking pressure (eq. 9), 64 bar";
    ReliefOverride "relief_override" "k_rv" ["Pa·s/m³"] default 1.0e9 bounds [1.0e6, 1.0e13] Real HydraulicDrive
        "relief valve pressure override, Q_rv = (P_s − P_c)/k_rv (eq. 9)";
    ActuatorVolume "actuator_volume" "V_t" ["m³"] default 1.0e-4 bounds [1.0e-7, 1.0e-1] Real HydraulicDrive
        "oil volume between valve and pad pistons (eq. 12)";
    HoseVolume "hose_volume" "V_hose" ["m³"] default 1.0e-3 bounds [1.0e-6, 1.0] Real HydraulicDrive
        "oil volume of the supply hose (eq. 8)";
    SupplyBulkModulus "supply_bulk_modulus" "B_supply" ["Pa"] default 1.6e9 bounds [1.0e6, 3.0e9] Real HydraulicDrive
        "bulk modulus of the oil in the supply hose (eq. 8)";
    BulkModulus "bulk_modulus" "B_actuator" ["Pa"] default 5.0e7 bounds [1.0e5, 3.0e9] Real HydraulicDrive
        "effective bulk modulus of the air-laden oil in the actuator (eq. 12)";
    DischargeCoefficient "discharge_coefficient" "C_q" ["–"] default 0.62 bounds [0.01, 1.0] Real HydraulicDrive
        "orifice discharge coefficient (eqs. 11, 13)";
    KLs "k_ls" "k_ls" ["–"] default 1.5 bounds [0.0, 20.0] Real HydraulicDrive
        "valve leakage coefficient (eqs. 11, 13; Fig. 12 sweeps 0.5–2.5)";
    Underlap "underlap" "u" ["m"] default 1.0e-4 bounds [1.0e-7, 1.0e-2] Real HydraulicDrive
        "valve underlap; Table 1 prints 0.1 m, the text's 0.1 mm is right";
    BoreDiameter "bore_diameter" "D" ["m"] default 0.045 bounds [1.0e-4, 1.0] Real HydraulicDrive
        "valve bore diameter (port width πD); not in the paper, fixed by the ≈20 Hz bandwidth";
    OilDensity "oil_density" "ρ" ["kg/m³"] default 870.0 bounds [100.0, 2000.0] Real HydraulicDrive
        "oil density";
    ReturnPressure "return_pressure" "P_t" ["Pa"] default 0.0 bounds [0.0, 1.0e7] Real HydraulicDrive
        "tank pressure (gauge)";
    TransitionPressure "transition_pressure" "p_tr" ["Pa"] default 1.0e4 bounds [1.0, 1.0e7] Real HydraulicDrive
        "laminar/turbulent blend of the orifice law (docs/model.md §2.3); not in the paper";
    SpoolFrequency "spool_frequency" "ω_n/2π" ["Hz"] default 105.0 bounds [1.0, 5000.0] Real HydraulicDrive
        "natural frequency of the spool (eq. 15, Fig. 8)";
    SpoolDamping "spool_damping" "ξ_v" ["–"] default 0.6 bounds [0.01, 10.0] Real HydraulicDrive
        "damping ratio of the spool (eq. 15, Fig. 8)";

    RoadAmplitude "road_amplitude" "" ["m"] default 0.007 bounds [0.0, 0.5] Real RoadInput
        "sine road amplitude (7 mm as in Figs. 13–22)";
    RoadFrequency "road_frequency" "" ["Hz"] default 2.5 bounds [0.01, 200.0] Real RoadInput
        "sine road frequency";
    RoadRms "road_rms" "" ["m"] default 0.005 bounds [0.0, 0.5] Real RoadInput
        "stationary RMS of the random road (25 Hz filtered white noise, Fig. 23)";
    RoadCutoff "road_cutoff" "" ["Hz"] default 25.0 bounds [0.1, 1000.0] Real RoadInput
        "cut-off of the random road's Butterworth low-pass";
    RoadSeed "road_seed" "" ["–"] default 1.0 bounds [0.0, 16777215.0] Integer RoadInput
        "seed of the random and ISO 8608 roads; instances with the same seed see the same road";
    BumpHeight "bump_height" "" ["m"] default 0.03 bounds [0.0, 0.5] Real RoadInput
        "height of the sin² bump, starting at settle_time (Fig. 24: 30 mm)";
    BumpFrequency "bump_frequency" "" ["Hz"] default 12.0 bounds [0.01, 200.0] Real RoadInput
        "the bump lasts 1/bump_frequency (Fig. 24: 12 Hz)";
    RoadClass "road_class" "" ["–"] default 3.0 bounds [1.0, 8.0] Integer RoadInput
        "ISO 8608 road class, 1 = A … 8 = H";
    VehicleSpeed "vehicle_speed" "V" ["m/s"] default 20.0 bounds [0.1, 100.0] Real RoadInput
        "vehicle speed over the ISO 8608 road";
    RoadCutOn "road_cut_on" "n_c" ["cycle/m"] default 0.01 bounds [0.0, 10.0] Real RoadInput
        "ISO 8608 shaping filter corner";

    DemandMean "demand_mean" "" ["Pa"] default 28.0e5 bounds [0.0, 1.0e8] Real DemandInput
        "mean of the sinusoidal pressure demand";
    DemandAmplitude "demand_amplitude" "" ["Pa"] default 2.0e5 bounds [0.0, 1.0e8] Real DemandInput
        "amplitude of the sinusoidal pressure demand";
    DemandFrequency "demand_frequency" "" ["Hz"] default 10.0 bounds [0.01, 2000.0] Real DemandInput
        "frequency of the pressure or spool demand";
    SpoolMean "spool_mean" "" ["m"] default 0.0 bounds [-0.01, 0.01] Real DemandInput
        "mean spool command (spool demand)";
    SpoolAmplitude "spool_amplitude" "" ["m"] default 0.0 bounds [0.0, 0.01] Real DemandInput
        "amplitude of the spool command (spool demand; 0 = a static test)";

    BodyMass "body_mass" "m" ["kg"] default 1020.0 bounds [50.0, 20000.0] Real FullCar
        "sprung mass of the whole car";
    WheelMass "wheel_mass" "m₁" ["kg"] default 14.17 bounds [1.0, 500.0] Real FullCar
        "mass of each independent front wheel";
    AxleMass "axle_mass" "m₂" ["kg"] default 30.0 bounds [1.0, 2000.0] Real FullCar
        "mass of the rigid rear axle";
    PitchInertia "pitch_inertia" "J_α" ["kg·m²"] default 1859.0 bounds [1.0, 1.0e5] Real FullCar
        "body pitch moment of inertia";
    RollInertia "roll_inertia" "J_β" ["kg·m²"] default 471.0 bounds [1.0, 1.0e5] Real FullCar
        "body roll moment of inertia";
    AxleRollInertia "axle_roll_inertia" "J_ax" ["kg·m²"] default 5.343 bounds [0.01, 1000.0] Real FullCar
        "rear axle roll moment of inertia";
    FrontSpringRate "front_spring_rate" "k₁" ["N/m"] default 22000.0 bounds [100.0, 1.0e6] Real FullCar
        "suspension spring at each front corner";
    RearSpringRate "rear_spring_rate" "k₂" ["N/m"] default 19000.0 bounds [100.0, 1.0e6] Real FullCar
        "suspension spring at each rear corner";
    DamperCoefficient "damper_coefficient" "c" ["N·s/m"] default 800.0 bounds [0.0, 1.0e5] Real FullCar
        "viscous damper at each corner without a friction damper (Table 1; the text's best fit is 400)";
    TyreDamping "tyre_damping" "c₀" ["N·s/m"] default 20.0 bounds [0.0, 1.0e4] Real FullCar
        "tyre damping at each wheel";
    CgToFrontAxle "cg_to_front_axle" "a" ["m"] default 1.025 bounds [0.05, 10.0] Real FullCar
        "CG to front axle (Table 1)";
    CgToRearAxle "cg_to_rear_axle" "b_r" ["m"] default 1.5 bounds [0.05, 10.0] Real FullCar
        "CG to rear axle (Table 1's 3.204 m gives an implausible 4.2 m wheelbase; 1.5 m gives 2.53 m and a 59/41 load split, docs/model.md §7; scenarios/full_car_table1_geometry.toml keeps Table 1's)";
    Track "track" "" ["m"] default 1.462 bounds [0.2, 5.0] Real FullCar
        "axle length, taken for both axles";
}

/// Number of parameters.
pub const N_PARAMS: usize = PARAMS.len();

impl Param {
    pub fn spec(self) -> &'static ParamSpec {
        &PARAMS[self as usize]
    }
    pub fn name(self) -> &'static str {
        self.spec().name
    }
    /// Looks a canonical name up.
    pub fn from_name(name: &str) -> Option<Param> {
        PARAMS.iter().find(|p| p.name == name).map(|p| p.id)
    }
}

impl fmt::Display for Param {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// One instance's parameter values, indexed by [`Param`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ParamValues(pub [f64; N_PARAMS]);

impl Default for ParamValues {
    fn default() -> Self {
        let mut v = [0.0; N_PARAMS];
        for p in PARAMS {
            v[p.id as usize] = p.default;
        }
        ParamValues(v)
    }
}

impl std::ops::Index<Param> for ParamValues {
    type Output = f64;
    fn index(&self, p: Param) -> &f64 {
        &self.0[p as usize]
    }
}

impl std::ops::IndexMut<Param> for ParamValues {
    fn index_mut(&mut self, p: Param) -> &mut f64 {
        &mut self.0[p as usize]
    }
}

/// Names close to `name` (by Levenshtein distance), for "did you mean" hints.
pub fn suggest<'a>(name: &str, candidates: impl IntoIterator<Item = &'a str>) -> Option<&'a str> {
    let candidates: Vec<&str> = candidates.into_iter().collect();
    // A name that begins exactly one candidate (`body_accel_wk` → `body_accel_wk_rms`) means
    // that one, however far it is in edits.
    let starting: Vec<&str> = candidates
        .iter()
        .copied()
        .filter(|c| name.len() >= 4 && c.starts_with(name))
        .collect();
    if let [only] = starting[..] {
        return Some(only);
    }
    candidates
        .into_iter()
        .map(|c| (strsim::levenshtein(name, c), c))
        .filter(|(d, c)| *d <= 3.max(c.len() / 3))
        .min_by_key(|(d, _)| *d)
        .map(|(_, c)| c)
}

/// The parameter table as Markdown (for `frictionmap params --markdown` and the README).
pub fn table_markdown() -> String {
    let mut s = String::new();
    let mut group = None;
    for p in PARAMS {
        if group != Some(p.group) {
            group = Some(p.group);
            s.push_str(&format!(
                "\n### {}\n| name | symbol | default | unit | bounds | meaning |\n|---|---|---|---|---|---|\n",
                p.group.title()
            ));
        }
        s.push_str(&format!(
            "| `{}` | {} | {} | {} | [{}, {}] | {} |\n",
            p.name, p.symbol, p.default, p.unit, p.min, p.max, p.doc
        ));
    }
    s
}

/// The parameter table as aligned plain text (for `frictionmap params`).
pub fn table_text() -> String {
    let mut s = String::new();
    let mut group = None;
    for p in PARAMS {
        if group != Some(p.group) {
            group = Some(p.group);
            s.push_str(&format!("\n{}\n", p.group.title()));
        }
        s.push_str(&format!(
            "  {:<25} {:>10} {:<8} [{}, {}]  {}\n",
            p.name, p.default, p.unit, p.min, p.max, p.doc
        ));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_order_matches_enum_and_defaults_are_in_bounds() {
        for (i, p) in PARAMS.iter().enumerate() {
            assert_eq!(p.id as usize, i, "{}", p.name);
            p.check(p.default).unwrap();
            assert_eq!(Param::from_name(p.name), Some(p.id));
        }
    }

    #[test]
    fn suggestion_finds_a_typo() {
        let names = PARAMS.iter().map(|p| p.name);
        assert_eq!(suggest("damping_ration", names), Some("damping_ratio"));
        assert_eq!(
            suggest("zzzzzzzzzzzzzzzzzzz", PARAMS.iter().map(|p| p.name)),
            None
        );
    }
}
