//! Scenario files (TOML): what to simulate, fixed parameter overrides, a cartesian sweep and
//! named cases, validated completely before anything runs, then expanded into instances.
//!
//! ```toml
//! [simulation]
//! model = "quarter_car"      # or "hydraulic_drive"
//! control = "balance"        # or "passive"   (quarter_car only)
//! road = "sine"              # sine | bump | random | iso8608   (quarter_car only)
//! dt = "auto"                # or seconds
//! duration = 8.0             # s
//! settle_time = 4.0          # s, start of the metrics window
//! [parameters]               # fixed overrides of the defaults, canonical names only
//! damping_ratio = 0.0
//! [sweep]                    # cartesian grid of lists or {from, to, steps[, scale = "log"]}
//! road_frequency = { from = 0.8, to = 5.0, steps = 43 }
//! [[case]]                   # named variants crossed with the sweep
//! name = "passive"
//! control = "passive"
//! damping_ratio = 0.25
//! ```

use crate::engine::batch::{InstanceSpec, StepChoice, Timing};
use crate::error::Error;
use crate::model::coeffs::{
    Control, Demand, ModelKind, Modes, Road, Supply, DEFAULT_FRICTION_MASK, DEFAULT_INPUT_WHEEL,
};
use crate::params::{suggest, Param, ParamValues, PARAMS};
use std::path::Path;
use toml::{Table, Value};

/// One axis of a sweep or a design space.
#[derive(Clone, Debug, PartialEq)]
pub struct Axis {
    pub param: Param,
    pub values: Vec<f64>,
}

/// A named variant.
#[derive(Clone, Debug, PartialEq)]
pub struct Case {
    pub name: String,
    pub control: Option<Control>,
    pub road: Option<Road>,
    pub supply: Option<Supply>,
    pub demand: Option<Demand>,
    pub input_wheel: Option<u8>,
    pub friction_mask: Option<u8>,
    pub overrides: Vec<(Param, f64)>,
}

/// A range of a design space (`[space]`, used by the exploration commands).
#[derive(Clone, Debug, PartialEq)]
pub struct Range {
    pub param: Param,
    pub from: f64,
    pub to: f64,
    pub log: bool,
}

/// How `simulate` samples the `[space]` (`[design]` table): instead of a sweep.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DesignMethod {
    /// A cartesian grid with `samples` points per axis.
    Grid,
    Random,
    /// Latin hypercube.
    Lhs,
    /// Owen-scrambled Sobol' sequence.
    Sobol,
}

/// A `[design]` table.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct DesignSpec {
    pub method: DesignMethod,
    pub samples: usize,
    pub seed: u64,
}

/// A validated scenario.
#[derive(Clone, Debug, PartialEq)]
pub struct Scenario {
    /// Where it was read from (for messages and the metadata file).
    pub source: String,
    pub modes: Modes,
    pub timing: Timing,
    pub fixed: ParamValues,
    /// Parameters set in `[parameters]`.
    pub overridden: Vec<Param>,
    pub sweep: Vec<Axis>,
    pub cases: Vec<Case>,
    pub space: Vec<Range>,
    pub design: Option<DesignSpec>,
}

const SECTIONS: &[&str] = &[
    "simulation",
    "parameters",
    "sweep",
    "case",
    "space",
    "design",
];
const SIMULATION_KEYS: &[&str] = &[
    "model",
    "control",
    "road",
    "supply",
    "demand",
    "dt",
    "duration",
    "settle_time",
    "input_wheel",
    "friction_dampers",
];
const CASE_KEYS: &[&str] = &[
    "name",
    "control",
    "road",
    "supply",
    "demand",
    "input_wheel",
    "friction_dampers",
];

fn corner_index(key: &str, v: &Value) -> Result<u8, Error> {
    let allowed = crate::model::coeffs::CORNERS.join(" | ");
    let s = v.as_str().ok_or_else(|| {
        Error::input(format!(
            "`{key}` = {v} has the wrong type ({}); expected one of {allowed}",
            v.type_str()
        ))
    })?;
    crate::model::coeffs::CORNERS
        .iter()
        .position(|c| *c == s)
        .map(|i| i as u8)
        .ok_or_else(|| {
            Error::input(format!(
                "`{key}` = \"{s}\" is not a corner; expected one of {allowed}"
            ))
        })
}

/// `friction_dampers = ["rr", …]` as a corner bit mask (empty = the passive car).
fn corner_mask(key: &str, v: &Value) -> Result<u8, Error> {
    let items = v.as_array().ok_or_else(|| {
        Error::input(format!(
            "`{key}` = {v} has the wrong type ({}); expected a list of corners, e.g. [\"rr\"] (empty = passive car)",
            v.type_str()
        ))
    })?;
    let mut mask = 0u8;
    for item in items {
        let bit = 1u8 << corner_index(key, item)?;
        if mask & bit != 0 {
            return Err(Error::input(format!("`{key}` names corner {item} twice")));
        }
        mask |= bit;
    }
    Ok(mask)
}

fn full_car_only(model: ModelKind, key: &str) -> Result<(), Error> {
    if model != ModelKind::FullCar {
        return Err(Error::input(format!(
            "`{key}` applies to model = \"full_car\" only, not \"{}\"",
            model.name()
        )));
    }
    Ok(())
}

fn unknown_key(section: &str, key: &str, allowed: &[&str]) -> Error {
    let hint = match suggest(key, allowed.iter().copied()) {
        Some(s) => format!(" (did you mean `{s}`?)"),
        None => String::new(),
    };
    Error::input(format!(
        "unknown key `{section}{key}`{hint}; allowed: {}",
        allowed.join(", ")
    ))
}

fn param_names() -> Vec<&'static str> {
    PARAMS.iter().map(|p| p.name).collect()
}

fn lookup_param(section: &str, key: &str) -> Result<Param, Error> {
    Param::from_name(key).ok_or_else(|| {
        let hint = match suggest(key, param_names()) {
            Some(s) => format!(" (did you mean `{s}`?)"),
            None => String::new(),
        };
        Error::input(format!(
            "unknown parameter `{section}{key}`{hint}; `frictionmap params` lists the canonical names"
        ))
    })
}

fn as_number(key: &str, v: &Value) -> Result<f64, Error> {
    match v {
        Value::Float(f) => Ok(*f),
        Value::Integer(i) => Ok(*i as f64),
        other => Err(Error::input(format!(
            "`{key}` = {other} has the wrong type ({}); expected a number",
            other.type_str()
        ))),
    }
}

fn checked_param(key: &str, p: Param, v: f64) -> Result<f64, Error> {
    p.spec()
        .check(v)
        .map_err(|e| Error::input(format!("{e} (at `{key}`)")))?;
    Ok(v)
}

fn as_choice<T>(
    key: &str,
    v: &Value,
    parse: fn(&str) -> Option<T>,
    allowed: &str,
) -> Result<T, Error> {
    let s = v.as_str().ok_or_else(|| {
        Error::input(format!(
            "`{key}` = {v} has the wrong type ({}); expected one of {allowed}",
            v.type_str()
        ))
    })?;
    parse(s).ok_or_else(|| {
        Error::input(format!(
            "`{key}` = \"{s}\" is not allowed; expected one of {allowed}"
        ))
    })
}

/// Parses the values of a sweep axis: a list, or `{from, to, steps[, scale]}`.
fn sweep_values(key: &str, p: Param, v: &Value) -> Result<Vec<f64>, Error> {
    let values = match v {
        Value::Array(items) => items.iter().map(|x| as_number(key, x)).collect::<Result<Vec<_>, _>>()?,
        Value::Table(t) => {
            for k in t.keys() {
                if !["from", "to", "steps", "scale"].contains(&k.as_str()) {
                    return Err(unknown_key(&format!("{key}."), k, &["from", "to", "steps", "scale"]));
                }
            }
            let get = |name: &str| -> Result<f64, Error> {
                let v = t.get(name).ok_or_else(|| {
                    Error::input(format!("`{key}` needs `{name}` (a range is {{ from, to, steps[, scale = \"log\"] }})"))
                })?;
                as_number(&format!("{key}.{name}"), v)
            };
            let (from, to, steps) = (get("from")?, get("to")?, get("steps")?);
            let log = parse_scale(key, t)?;
            if steps.fract() != 0.0 || steps < 1.0 {
                return Err(Error::input(format!("`{key}.steps` = {steps} must be a whole number ≥ 1")));
            }
            check_range(key, from, to, log)?;
            spaced(from, to, steps as usize, log).into_iter().map(round_sig12).collect()
        }
        other => {
            return Err(Error::input(format!(
                "`{key}` = {other} has the wrong type ({}); expected a list of numbers or {{ from, to, steps }}",
                other.type_str()
            )))
        }
    };
    if values.is_empty() {
        return Err(Error::input(format!(
            "`{key}` is an empty sweep; give at least one value"
        )));
    }
    for x in &values {
        checked_param(key, p, *x)?;
    }
    Ok(values)
}

fn parse_scale(key: &str, t: &Table) -> Result<bool, Error> {
    match t.get("scale") {
        None => Ok(false),
        Some(v) => Ok(as_choice(
            &format!("{key}.scale"),
            v,
            |s| match s {
                "linear" => Some(false),
                "log" => Some(true),
                _ => None,
            },
            "linear | log",
        )?),
    }
}

fn check_range(key: &str, from: f64, to: f64, log: bool) -> Result<(), Error> {
    if !from.is_finite() || !to.is_finite() {
        return Err(Error::input(format!(
            "`{key}`: from = {from}, to = {to} must be finite"
        )));
    }
    if from >= to {
        return Err(Error::input(format!(
            "`{key}`: from = {from} must be smaller than to = {to}"
        )));
    }
    if log && from <= 0.0 {
        return Err(Error::input(format!(
            "`{key}`: a log scale needs a positive range, but from = {from}"
        )));
    }
    Ok(())
}

/// Rounds to 12 significant digits, so that 0.8 + 4·0.1 is written as 1.2, not 1.2000000000000002.
fn round_sig12(v: f64) -> f64 {
    format!("{v:.11e}").parse().unwrap_or(v)
}

/// `n` points from `from` to `to`, both included, evenly spaced on a linear or log scale.
pub fn spaced(from: f64, to: f64, n: usize, log: bool) -> Vec<f64> {
    if n == 1 {
        return vec![from];
    }
    (0..n)
        .map(|i| {
            let s = i as f64 / (n - 1) as f64;
            if log {
                (from.ln() + s * (to.ln() - from.ln())).exp()
            } else {
                from + s * (to - from)
            }
        })
        .collect()
}

fn section<'a>(doc: &'a Table, name: &str) -> Result<Option<&'a Table>, Error> {
    match doc.get(name) {
        None => Ok(None),
        Some(Value::Table(t)) => Ok(Some(t)),
        Some(other) => Err(Error::input(format!(
            "`[{name}]` must be a table, found {}",
            other.type_str()
        ))),
    }
}

impl Scenario {
    /// Reads and validates a scenario file. Every error names the file.
    pub fn load(path: &Path) -> Result<Scenario, Error> {
        let text = std::fs::read_to_string(path).map_err(|e| {
            Error::input(format!("{}: cannot read the scenario: {e}", path.display()))
        })?;
        Scenario::parse(&text, &path.display().to_string()).map_err(|e| e.context(path.display()))
    }

    /// Parses and validates scenario text.
    pub fn parse(text: &str, source: &str) -> Result<Scenario, Error> {
        let doc: Table = text.parse().map_err(|e: toml::de::Error| {
            Error::input(format!("not valid TOML: {}", e.to_string().trim()))
        })?;
        for k in doc.keys() {
            if !SECTIONS.contains(&k.as_str()) {
                return Err(unknown_key("", k, SECTIONS));
            }
        }
        let sim = section(&doc, "simulation")?.cloned().unwrap_or_default();
        for k in sim.keys() {
            if !SIMULATION_KEYS.contains(&k.as_str()) {
                return Err(unknown_key("simulation.", k, SIMULATION_KEYS));
            }
        }
        let model = match sim.get("model") {
            Some(v) => as_choice(
                "simulation.model",
                v,
                ModelKind::from_name,
                &ModelKind::names(),
            )?,
            None => ModelKind::QuarterCar,
        };
        let mut modes = Modes {
            model,
            control: Control::Balance,
            road: Road::Sine,
            supply: Supply::Paper,
            demand: Demand::Pressure,
            input_wheel: DEFAULT_INPUT_WHEEL,
            friction_mask: DEFAULT_FRICTION_MASK,
        };
        let car_only = |key: &str| -> Result<(), Error> {
            if model != ModelKind::QuarterCar {
                return Err(Error::input(format!(
                    "`{key}` applies to model = \"quarter_car\" only, not \"{}\"",
                    model.name()
                )));
            }
            Ok(())
        };
        if model == ModelKind::FullCar && sim.contains_key("control") {
            return Err(Error::input(
                "`simulation.control` does not apply to model = \"full_car\": list the friction-damper corners in \
                 `friction_dampers` (empty = the passive car)",
            ));
        }
        if let Some(v) = sim.get("control") {
            car_only("simulation.control")?;
            modes.control = as_choice(
                "simulation.control",
                v,
                Control::from_name,
                &Control::names(),
            )?;
        }
        if let Some(v) = sim.get("input_wheel") {
            full_car_only(model, "simulation.input_wheel")?;
            modes.input_wheel = corner_index("simulation.input_wheel", v)?;
        }
        if let Some(v) = sim.get("friction_dampers") {
            full_car_only(model, "simulation.friction_dampers")?;
            modes.friction_mask = corner_mask("simulation.friction_dampers", v)?;
        }
        if let Some(v) = sim.get("road") {
            if model == ModelKind::HydraulicDrive {
                car_only("simulation.road")?;
            }
            modes.road = as_choice("simulation.road", v, Road::from_name, &Road::names())?;
        }
        if let Some(v) = sim.get("supply") {
            modes.supply = as_choice("simulation.supply", v, Supply::from_name, &Supply::names())?;
        }
        if let Some(v) = sim.get("demand") {
            if model != ModelKind::HydraulicDrive {
                return Err(Error::input(
                    "`simulation.demand` applies to model = \"hydraulic_drive\" only",
                ));
            }
            modes.demand = as_choice("simulation.demand", v, Demand::from_name, &Demand::names())?;
        }
        let step = match sim.get("dt") {
            None => StepChoice::Auto,
            Some(Value::String(s)) if s == "auto" => StepChoice::Auto,
            Some(v @ (Value::Float(_) | Value::Integer(_))) => {
                let dt = as_number("simulation.dt", v)?;
                if !(dt.is_finite() && dt > 0.0 && dt <= 1e-3) {
                    return Err(Error::input(format!(
                        "`simulation.dt` = {dt} is not allowed; expected \"auto\" or seconds with 0 < dt ≤ 1e-3"
                    )));
                }
                StepChoice::Fixed(dt)
            }
            Some(other) => {
                return Err(Error::input(format!(
                    "`simulation.dt` = {other} is not allowed; expected \"auto\" or a number of seconds"
                )))
            }
        };
        let duration = match sim.get("duration") {
            Some(v) => as_number("simulation.duration", v)?,
            None => 8.0,
        };
        let settle_time = match sim.get("settle_time") {
            Some(v) => as_number("simulation.settle_time", v)?,
            None => 4.0,
        };
        if !(duration.is_finite() && duration > 0.0 && duration <= 3600.0) {
            return Err(Error::input(format!(
                "`simulation.duration` = {duration} is not allowed; expected 0 < duration ≤ 3600 s"
            )));
        }
        if !(settle_time.is_finite() && settle_time >= 0.0 && settle_time < duration) {
            return Err(Error::input(format!(
                "`simulation.settle_time` = {settle_time} is not allowed; expected 0 ≤ settle_time < duration = {duration}"
            )));
        }
        let timing = Timing {
            step,
            duration,
            settle_time,
        };

        let mut fixed = ParamValues::default();
        let mut overridden = Vec::new();
        if let Some(t) = section(&doc, "parameters")? {
            for (k, v) in t {
                let key = format!("parameters.{k}");
                let p = lookup_param("parameters.", k)?;
                fixed[p] = checked_param(&key, p, as_number(&key, v)?)?;
                overridden.push(p);
            }
        }

        let mut sweep = Vec::new();
        if let Some(t) = section(&doc, "sweep")? {
            for (k, v) in t {
                let p = lookup_param("sweep.", k)?;
                sweep.push(Axis {
                    param: p,
                    values: sweep_values(&format!("sweep.{k}"), p, v)?,
                });
            }
        }

        let mut cases = Vec::new();
        match doc.get("case") {
            None => {}
            Some(Value::Array(items)) => {
                for (n, item) in items.iter().enumerate() {
                    let t = item.as_table().ok_or_else(|| {
                        Error::input(format!("`[[case]]` #{} must be a table", n + 1))
                    })?;
                    cases.push(parse_case(t, n, model)?);
                }
            }
            Some(_) => return Err(Error::input("`case` must be written as [[case]] tables")),
        }
        let mut names: Vec<&str> = cases.iter().map(|c| c.name.as_str()).collect();
        names.sort();
        if let Some(w) = names.windows(2).find(|w| w[0] == w[1]) {
            return Err(Error::input(format!(
                "two [[case]] tables are named \"{}\"",
                w[0]
            )));
        }

        let mut space = Vec::new();
        if let Some(t) = section(&doc, "space")? {
            for (k, v) in t {
                let key = format!("space.{k}");
                let p = lookup_param("space.", k)?;
                let t = v.as_table().ok_or_else(|| {
                    Error::input(format!(
                        "`{key}` must be {{ from, to[, scale = \"log\"] }}, found {}",
                        v.type_str()
                    ))
                })?;
                for kk in t.keys() {
                    if !["from", "to", "scale"].contains(&kk.as_str()) {
                        return Err(unknown_key(
                            &format!("{key}."),
                            kk,
                            &["from", "to", "scale"],
                        ));
                    }
                }
                let get = |name: &str| -> Result<f64, Error> {
                    let v = t
                        .get(name)
                        .ok_or_else(|| Error::input(format!("`{key}` needs `{name}`")))?;
                    as_number(&format!("{key}.{name}"), v)
                };
                let (from, to) = (get("from")?, get("to")?);
                let log = parse_scale(&key, t)?;
                check_range(&key, from, to, log)?;
                checked_param(&key, p, from)?;
                checked_param(&key, p, to)?;
                space.push(Range {
                    param: p,
                    from,
                    to,
                    log,
                });
            }
        }

        let design = match section(&doc, "design")? {
            None => None,
            Some(t) => Some(parse_design(t, &space, &sweep)?),
        };
        let scenario = Scenario {
            source: source.to_string(),
            modes,
            timing,
            fixed,
            overridden,
            sweep,
            cases,
            space,
            design,
        };
        // Cross-parameter checks on every combination the file can produce.
        for inst in scenario.instances_from_points(&[scenario.fixed]) {
            check_consistency(&inst.params)
                .map_err(|e| e.context(format!("case \"{}\"", inst.case)))?;
        }
        Ok(scenario)
    }

    /// The instances of the scenario: cases (outer) × the sweep's cartesian grid (first axis
    /// slowest), or × the `[design]`'s points.
    pub fn instances(&self) -> Result<Vec<InstanceSpec>, Error> {
        if let Some(d) = &self.design {
            let points = self.design_points(d)?;
            return Ok(self.instances_from_points(&points));
        }
        let mut points = vec![self.fixed];
        for axis in &self.sweep {
            let mut next = Vec::with_capacity(points.len() * axis.values.len());
            for p in &points {
                for &v in &axis.values {
                    let mut q = *p;
                    q[axis.param] = v;
                    next.push(q);
                }
            }
            points = next;
        }
        let instances = self.instances_from_points(&points);
        for (i, inst) in instances.iter().enumerate() {
            check_consistency(&inst.params).map_err(|e| e.context(format!("instance {i}")))?;
        }
        Ok(instances)
    }

    /// Crosses the cases with a list of parameter points (a sweep, a `--params` CSV, a design).
    pub fn instances_from_points(&self, points: &[ParamValues]) -> Vec<InstanceSpec> {
        let default_case = [Case {
            name: String::new(),
            control: None,
            road: None,
            supply: None,
            demand: None,
            input_wheel: None,
            friction_mask: None,
            overrides: vec![],
        }];
        let cases: &[Case] = if self.cases.is_empty() {
            &default_case
        } else {
            &self.cases
        };
        let mut out = Vec::with_capacity(cases.len() * points.len());
        for case in cases {
            let modes = Modes {
                control: case.control.unwrap_or(self.modes.control),
                road: case.road.unwrap_or(self.modes.road),
                supply: case.supply.unwrap_or(self.modes.supply),
                demand: case.demand.unwrap_or(self.modes.demand),
                input_wheel: case.input_wheel.unwrap_or(self.modes.input_wheel),
                friction_mask: case.friction_mask.unwrap_or(self.modes.friction_mask),
                ..self.modes
            };
            for p in points {
                let mut params = *p;
                for &(k, v) in &case.overrides {
                    params[k] = v;
                }
                out.push(InstanceSpec {
                    case: case.name.clone(),
                    modes,
                    params,
                });
            }
        }
        out
    }

    /// The points of a `[design]` over the `[space]`.
    pub fn design_points(&self, d: &DesignSpec) -> Result<Vec<ParamValues>, Error> {
        use crate::explore::design;
        let dims = self.space.len();
        let unit = match d.method {
            DesignMethod::Grid => design::grid(d.samples, dims)?,
            DesignMethod::Random => design::random(d.samples, dims, d.seed),
            DesignMethod::Lhs => design::lhs(d.samples, dims, d.seed),
            DesignMethod::Sobol => design::sobol(d.samples, dims, d.seed)?,
        };
        let points = crate::explore::study::points_from_unit(self, &self.space, &unit);
        for (i, p) in points.iter().enumerate() {
            check_consistency(p).map_err(|e| e.context(format!("design point {i}")))?;
        }
        Ok(points)
    }

    /// Parameters set by a case, or varied by the `[design]`.
    pub fn case_params(&self) -> Vec<Param> {
        self.cases
            .iter()
            .flat_map(|c| c.overrides.iter().map(|(p, _)| *p))
            .collect()
    }
}

fn parse_design(t: &Table, space: &[Range], sweep: &[Axis]) -> Result<DesignSpec, Error> {
    for k in t.keys() {
        if !["method", "samples", "seed"].contains(&k.as_str()) {
            return Err(unknown_key("design.", k, &["method", "samples", "seed"]));
        }
    }
    let method = match t.get("method") {
        Some(v) => as_choice(
            "design.method",
            v,
            |s| match s {
                "grid" => Some(DesignMethod::Grid),
                "random" => Some(DesignMethod::Random),
                "lhs" => Some(DesignMethod::Lhs),
                "sobol" => Some(DesignMethod::Sobol),
                _ => None,
            },
            "grid | random | lhs | sobol",
        )?,
        None => {
            return Err(Error::input(
                "`[design]` needs `method` (grid | random | lhs | sobol)",
            ))
        }
    };
    let whole = |key: &str, default: Option<f64>, min: f64| -> Result<f64, Error> {
        let v = match (t.get(key), default) {
            (Some(v), _) => as_number(&format!("design.{key}"), v)?,
            (None, Some(d)) => d,
            (None, None) => return Err(Error::input(format!("`[design]` needs `{key}`"))),
        };
        if v.fract() != 0.0 || v < min || v > 1e9 {
            return Err(Error::input(format!(
                "`design.{key}` = {v} must be a whole number between {min} and 1e9"
            )));
        }
        Ok(v)
    };
    let samples = whole("samples", None, 1.0)? as usize;
    let seed = whole("seed", Some(1.0), 0.0)? as u64;
    if space.is_empty() {
        return Err(Error::input(
            "`[design]` samples the [space] table, which is missing or empty",
        ));
    }
    if !sweep.is_empty() {
        return Err(Error::input(
            "a scenario takes either [sweep] or [design], not both",
        ));
    }
    Ok(DesignSpec {
        method,
        samples,
        seed,
    })
}

fn parse_case(t: &Table, n: usize, model: ModelKind) -> Result<Case, Error> {
    let at = |k: &str| format!("case[{}].{k}", n + 1);
    let name = match t.get("name") {
        Some(Value::String(s)) if !s.is_empty() => s.clone(),
        Some(v) => {
            return Err(Error::input(format!(
                "`{}` = {v} must be a non-empty string",
                at("name")
            )))
        }
        None => {
            return Err(Error::input(format!(
                "`[[case]]` #{} needs a `name`",
                n + 1
            )))
        }
    };
    let mut case = Case {
        name,
        control: None,
        road: None,
        supply: None,
        demand: None,
        input_wheel: None,
        friction_mask: None,
        overrides: vec![],
    };
    for (k, v) in t {
        match k.as_str() {
            "name" => {}
            "control" if model != ModelKind::QuarterCar => {
                return Err(Error::input(format!(
                    "`{}` applies to model = \"quarter_car\" only",
                    at(k)
                )))
            }
            "road" if model == ModelKind::HydraulicDrive => {
                return Err(Error::input(format!(
                    "`{}` does not apply to model = \"hydraulic_drive\"",
                    at(k)
                )))
            }
            "input_wheel" => {
                full_car_only(model, &at(k))?;
                case.input_wheel = Some(corner_index(&at(k), v)?);
            }
            "friction_dampers" => {
                full_car_only(model, &at(k))?;
                case.friction_mask = Some(corner_mask(&at(k), v)?);
            }
            "demand" if model != ModelKind::HydraulicDrive => {
                return Err(Error::input(format!(
                    "`{}` applies to model = \"hydraulic_drive\" only",
                    at(k)
                )))
            }
            "control" => {
                case.control = Some(as_choice(&at(k), v, Control::from_name, &Control::names())?)
            }
            "road" => case.road = Some(as_choice(&at(k), v, Road::from_name, &Road::names())?),
            "supply" => {
                case.supply = Some(as_choice(&at(k), v, Supply::from_name, &Supply::names())?)
            }
            "demand" => {
                case.demand = Some(as_choice(&at(k), v, Demand::from_name, &Demand::names())?)
            }
            _ => {
                let p = match Param::from_name(k) {
                    Some(p) => p,
                    None => {
                        let mut allowed: Vec<&str> = CASE_KEYS.to_vec();
                        allowed.extend(param_names());
                        let hint = suggest(k, allowed.iter().copied())
                            .map(|s| format!(" (did you mean `{s}`?)"))
                            .unwrap_or_default();
                        return Err(Error::input(format!(
                            "unknown key `{}`{hint}; a case takes name, control, road, supply, demand and parameter names",
                            at(k)
                        )));
                    }
                };
                let key = at(k);
                case.overrides
                    .push((p, checked_param(&key, p, as_number(&key, v)?)?));
            }
        }
    }
    Ok(case)
}

/// Checks between parameters that single bounds cannot express.
pub fn check_consistency(p: &ParamValues) -> Result<(), Error> {
    if p[Param::ReturnPressure] >= p[Param::CrackingPressure] {
        return Err(Error::input(format!(
            "`return_pressure` = {} must be below `cracking_pressure` = {}",
            p[Param::ReturnPressure],
            p[Param::CrackingPressure]
        )));
    }
    Ok(())
}

/// Reads a `--params` CSV: a header of canonical parameter names, one instance per row. Values
/// missing from the CSV come from `base` (the scenario's fixed values and the defaults).
pub fn read_params_csv(
    path: &Path,
    base: &ParamValues,
) -> Result<(Vec<Param>, Vec<ParamValues>), Error> {
    let file = std::fs::File::open(path).map_err(|e| {
        Error::input(format!(
            "{}: cannot read the instances: {e}",
            path.display()
        ))
    })?;
    let where_ = path.display().to_string();
    let mut reader = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .flexible(true)
        .from_reader(file);
    let headers = reader
        .headers()
        .map_err(|e| Error::input(format!("{where_}: cannot read the header: {e}")))?
        .clone();
    let mut columns = Vec::new();
    for h in headers.iter() {
        let p = lookup_param("", h).map_err(|e| e.context(format!("{where_}: header")))?;
        if columns.contains(&p) {
            return Err(Error::input(format!(
                "{where_}: header: column `{h}` appears twice"
            )));
        }
        columns.push(p);
    }
    if columns.is_empty() {
        return Err(Error::input(format!(
            "{where_}: the header names no parameter"
        )));
    }
    let mut rows = Vec::new();
    for (n, record) in reader.records().enumerate() {
        let row = n + 1;
        let record =
            record.map_err(|e| Error::input(format!("{where_}: row {row}: malformed CSV: {e}")))?;
        if record.len() != columns.len() {
            return Err(Error::input(format!(
                "{where_}: row {row}: has {} fields, the header has {}",
                record.len(),
                columns.len()
            )));
        }
        let mut values = *base;
        for (field, &p) in record.iter().zip(&columns) {
            let v: f64 = field.parse().map_err(|_| {
                Error::input(format!(
                    "{where_}: row {row}: `{}` = \"{field}\" is not a number (allowed: {} ≤ {} ≤ {} {})",
                    p.name(),
                    p.spec().min,
                    p.name(),
                    p.spec().max,
                    p.spec().unit
                ))
            })?;
            p.spec()
                .check(v)
                .map_err(|e| Error::input(format!("{where_}: row {row}: {e}")))?;
            values[p] = v;
        }
        check_consistency(&values).map_err(|e| e.context(format!("{where_}: row {row}")))?;
        rows.push(values);
    }
    if rows.is_empty() {
        return Err(Error::input(format!("{where_}: has a header but no rows")));
    }
    Ok((columns, rows))
}
