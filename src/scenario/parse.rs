//! Scenario text (TOML) to a validated [`Scenario`]: the `[simulation]` modes and timing, the
//! `[parameters]` overrides, then the sweep, cases, space and design tables, each key checked
//! against what is allowed before anything runs.

use super::cases::parse_case;
use super::keys::{
    as_choice, as_number, checked_param, corner_index, corner_mask, full_car_only, lookup_param,
    section, unknown_key,
};
use super::space::{parse_design, parse_space};
use super::sweep::{count_instances, sweep_values, Axis};
use super::{check_consistency, Scenario};
use crate::engine::batch::{StepChoice, Timing};
use crate::error::Error;
use crate::model::coeffs::{
    Control, Demand, FrictionLaw, ModelKind, Modes, Road, Supply, Tyre, DEFAULT_FRICTION_MASK,
    INPUT_WHEEL_BY_ROAD,
};
use crate::params::ParamValues;
use toml::{Table, Value};

const SECTIONS: &[&str] = &[
    "simulation",
    "parameters",
    "sweep",
    "case",
    "space",
    "design",
];
pub(super) const SIMULATION_KEYS: &[&str] = &[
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
    "tyre",
    "friction",
    "control_fl",
    "control_fr",
    "control_rl",
    "control_rr",
];

/// A TOML syntax error in one line: where (line and column from the error's span) and what.
fn toml_error(text: &str, source: &str, e: &toml::de::Error) -> Error {
    let what = e
        .message()
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty())
        .collect::<Vec<_>>()
        .join("; ");
    let (place, shown) = match e.span() {
        Some(span) => {
            let mut start = span.start.min(text.len());
            while !text.is_char_boundary(start) {
                start -= 1;
            }
            let before = &text[..start];
            let line = before.matches('\n').count() + 1;
            let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
            // The offending line itself (which key a duplicate or an overflow is on), cut to
            // 60 characters and escaped so the message stays one line.
            let text_of_line: String = text
                .lines()
                .nth(line - 1)
                .unwrap_or("")
                .trim()
                .chars()
                .take(60)
                .collect();
            let shown = if text_of_line.is_empty() {
                String::new()
            } else {
                format!(" (at {:?})", text_of_line)
            };
            (format!("{source}:{line}:{column}"), shown)
        }
        None => (source.to_string(), String::new()),
    };
    // A number TOML cannot hold gets the rule for every key's value.
    let hint = if what.contains("overflow") {
        "; numbers must be finite (`frictionmap params` lists each parameter's range)"
    } else {
        ""
    };
    Error::input(format!("{place}: invalid TOML: {what}{shown}{hint}"))
}

/// Parses TOML text; a syntax error is one line, `SOURCE:LINE:COLUMN: invalid TOML: …`.
pub(super) fn toml_document(text: &str, source: &str) -> Result<Table, Error> {
    text.parse()
        .map_err(|e: toml::de::Error| toml_error(text, source, &e))
}

/// Validates a parsed scenario (errors without the source, which the caller adds).
pub(super) fn document(doc: &Table, source: &str) -> Result<Scenario, Error> {
    // An empty file (or one of whitespace and comments) is more likely the wrong file, or one
    // cut short, than a request for the default quarter car: a bare `[simulation]` asks for
    // that.
    if doc.is_empty() {
        return Err(Error::input(
            "the scenario is empty: no [simulation] table, nothing to run (a bare `[simulation]` runs the defaults; scenarios/ has examples)",
        ));
    }
    for k in doc.keys() {
        if !SECTIONS.contains(&k.as_str()) {
            return Err(unknown_key("", k, SECTIONS));
        }
    }
    let sim = section(doc, "simulation")?.cloned().unwrap_or_default();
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
        tyre: Tyre::Linear,
        friction: FrictionLaw::Smooth,
        input_wheel: INPUT_WHEEL_BY_ROAD,
        friction_mask: DEFAULT_FRICTION_MASK,
        corner_laws: [None; 4],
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
    if let Some(v) = sim.get("control") {
        modes.control = control_for(model, "simulation.control", v)?;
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
    if let Some(v) = sim.get("tyre") {
        if model == ModelKind::HydraulicDrive {
            return Err(Error::input(
                "`simulation.tyre` does not apply to model = \"hydraulic_drive\" (it has no tyre)",
            ));
        }
        modes.tyre = as_choice("simulation.tyre", v, Tyre::from_name, &Tyre::names())?;
    }
    modes.corner_laws = corner_laws_for(model, "simulation", &sim)?;
    if let Some(v) = sim.get("friction") {
        modes.friction = friction_for(model, "simulation.friction", v)?;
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
    if let Some(t) = section(doc, "parameters")? {
        for (k, v) in t {
            let key = format!("parameters.{k}");
            let p = lookup_param("parameters.", k)?;
            fixed[p] = checked_param(&key, p, as_number(&key, v)?)?;
            overridden.push(p);
        }
    }

    let mut sweep = Vec::new();
    if let Some(t) = section(doc, "sweep")? {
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
            "two [[case]] tables are named {:?}",
            w[0]
        )));
    }

    let space = match section(doc, "space")? {
        Some(t) => parse_space(t)?,
        None => Vec::new(),
    };

    let design = match section(doc, "design")? {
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
    count_instances(scenario.cases.len(), &scenario.sweep)?;
    // Cross-parameter checks on every combination the file can produce.
    for inst in scenario.instances_from_points(&[scenario.fixed]) {
        check_consistency(&inst.params)
            .map_err(|e| e.context(format!("case \"{}\"", inst.case)))?;
    }
    Ok(scenario)
}

/// A `control` value for `model`: any law on the quarter car; on the seven-DOF car the law of
/// its friction-damper corners (which corners is `friction_dampers`, so not `passive`); nothing
/// on the hydraulic drive alone.
pub(super) fn control_for(model: ModelKind, key: &str, v: &toml::Value) -> Result<Control, Error> {
    if model == ModelKind::HydraulicDrive {
        return Err(Error::input(format!(
            "`{key}` does not apply to model = \"hydraulic_drive\": the drive follows its `demand`"
        )));
    }
    let control = as_choice(key, v, Control::from_name, &Control::names())?;
    if model == ModelKind::FullCar && !control.has_friction_damper() {
        let laws: Vec<&str> = Control::ALL
            .iter()
            .filter(|c| c.has_friction_damper())
            .map(|c| c.name())
            .collect();
        return Err(Error::input(format!(
            "`{key}` = \"{}\" does not apply to model = \"full_car\" (the passive car and the viscous \
             references are quarter cars): list the friction-damper corners in `friction_dampers` (empty = the \
             passive car); `control` is their law ({})",
            control.name(),
            laws.join(" | ")
        )));
    }
    Ok(control)
}

/// A `friction` value for `model`: either law on the quarter car; the smooth law only on the
/// seven-DOF car, whose corners are coupled through the body, so that a stuck corner's holding
/// force depends on the other corners' and is not written here; nothing on the drive alone.
pub(super) fn friction_for(
    model: ModelKind,
    key: &str,
    v: &toml::Value,
) -> Result<FrictionLaw, Error> {
    if model == ModelKind::HydraulicDrive {
        return Err(Error::input(format!(
            "`{key}` does not apply to model = \"hydraulic_drive\" (it has no friction damper)"
        )));
    }
    let law = as_choice(key, v, FrictionLaw::from_name, &FrictionLaw::names())?;
    if model == ModelKind::FullCar && law == FrictionLaw::Karnopp {
        return Err(Error::input(format!(
            "`{key}` = \"karnopp\" is not available on model = \"full_car\": its corners are coupled through \
             the body, so a stuck corner's holding force depends on the others' and is not written here; \
             use \"smooth\" (the default)"
        )));
    }
    Ok(law)
}

/// The seven-DOF car's corner laws `control_fl` … `control_rr` of a table (`at` names it in
/// messages): friction laws, on the seven-DOF car only.
pub(super) fn corner_laws_for(
    model: ModelKind,
    at: &str,
    table: &toml::Table,
) -> Result<[Option<Control>; 4], Error> {
    let mut laws = [None; 4];
    for (i, corner) in crate::model::coeffs::CORNERS.iter().enumerate() {
        let key = format!("control_{corner}");
        if let Some(v) = table.get(&key) {
            let full = format!("{at}.{key}");
            if model != ModelKind::FullCar {
                return Err(Error::input(format!(
                    "`{full}` applies to model = \"full_car\" only (a corner's own control law); use `control`"
                )));
            }
            laws[i] = Some(control_for(model, &full, v)?);
        }
    }
    Ok(laws)
}
