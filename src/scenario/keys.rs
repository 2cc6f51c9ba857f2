//! Reading TOML values: numbers, choices, corner names, parameter names, ranges, each refused
//! with a message that names the key, the value and what is allowed.

use crate::error::Error;
use crate::model::coeffs::ModelKind;
use crate::params::{suggest, Param, PARAMS};
use toml::{Table, Value};

pub(super) fn corner_index(key: &str, v: &Value) -> Result<u8, Error> {
    let allowed = format!("{} | all", crate::model::coeffs::CORNERS.join(" | "));
    let s = v.as_str().ok_or_else(|| {
        Error::input(format!(
            "`{key}` = {v} has the wrong type ({}); expected one of {allowed}",
            v.type_str()
        ))
    })?;
    if s == "all" {
        return Ok(crate::model::coeffs::ALL_WHEELS);
    }
    crate::model::coeffs::CORNERS
        .iter()
        .position(|c| *c == s)
        .map(|i| i as u8)
        .ok_or_else(|| {
            Error::input(format!(
                "`{key}` = {s:?} is not a corner; expected one of {allowed}"
            ))
        })
}
/// `friction_dampers = ["rr", …]` as a corner bit mask (empty = the passive car).
pub(super) fn corner_mask(key: &str, v: &Value) -> Result<u8, Error> {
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
pub(super) fn full_car_only(model: ModelKind, key: &str) -> Result<(), Error> {
    if model != ModelKind::FullCar {
        return Err(Error::input(format!(
            "`{key}` applies to model = \"full_car\" only, not \"{}\"",
            model.name()
        )));
    }
    Ok(())
}
pub(super) fn unknown_key(section: &str, key: &str, allowed: &[&str]) -> Error {
    let hint = match suggest(key, allowed.iter().copied()) {
        Some(s) => format!(" (did you mean `{s}`?)"),
        None => String::new(),
    };
    Error::input(format!(
        "unknown key `{section}{key}`{hint}; allowed: {}",
        allowed.join(", ")
    ))
}
pub(super) fn param_names() -> Vec<&'static str> {
    PARAMS.iter().map(|p| p.name).collect()
}
pub(super) fn lookup_param(section: &str, key: &str) -> Result<Param, Error> {
    Param::from_name(key).ok_or_else(|| {
        if super::parse::SIMULATION_KEYS.contains(&key) {
            return Error::input(format!(
                "`{section}{key}`: `{key}` is a [simulation] setting, not a parameter; set it there"
            ));
        }
        let hint = match suggest(key, param_names()) {
            Some(s) => format!(" (did you mean `{s}`?)"),
            None => String::new(),
        };
        Error::input(format!(
            "unknown parameter `{section}{key}`{hint}; `frictionmap params` lists the canonical names"
        ))
    })
}
pub(super) fn as_number(key: &str, v: &Value) -> Result<f64, Error> {
    match v {
        Value::Float(f) => Ok(*f),
        Value::Integer(i) => Ok(*i as f64),
        other => Err(Error::input(format!(
            "`{key}` = {other} has the wrong type ({}); expected a number",
            other.type_str()
        ))),
    }
}
pub(super) fn checked_param(key: &str, p: Param, v: f64) -> Result<f64, Error> {
    p.spec()
        .check(v)
        .map_err(|e| Error::input(format!("{e} (at `{key}`)")))?;
    Ok(v)
}
pub(super) fn as_choice<T>(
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
            "`{key}` = {s:?} is not allowed; expected one of {allowed}"
        ))
    })
}
pub(super) fn parse_scale(key: &str, t: &Table) -> Result<bool, Error> {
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
pub(super) fn check_range(key: &str, from: f64, to: f64, log: bool) -> Result<(), Error> {
    if !from.is_finite() || !to.is_finite() {
        let range = key
            .rsplit('.')
            .next()
            .and_then(crate::params::Param::from_name)
            .map(|p| {
                let s = p.spec();
                format!(
                    " numbers within {} ≤ {} ≤ {} {}",
                    s.min, s.name, s.max, s.unit
                )
            })
            .unwrap_or_default();
        return Err(Error::input(format!(
            "`{key}`: from = {from}, to = {to}; both must be finite{range}"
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
pub(super) fn section<'a>(doc: &'a Table, name: &str) -> Result<Option<&'a Table>, Error> {
    match doc.get(name) {
        None => Ok(None),
        Some(Value::Table(t)) => Ok(Some(t)),
        Some(other) => Err(Error::input(format!(
            "`[{name}]` must be a table, found {}",
            other.type_str()
        ))),
    }
}
