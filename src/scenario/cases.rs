//! `[[case]]` tables: named variants (modes and parameter overrides) that are crossed with the
//! sweep's grid, the rows of a `--params` CSV or a design's points.

use super::keys::{
    as_choice, as_number, checked_param, corner_index, corner_mask, full_car_only, param_names,
};
use crate::engine::batch::InstanceSpec;
use crate::error::Error;
use crate::model::coeffs::{Control, Demand, FrictionLaw, ModelKind, Modes, Road, Supply, Tyre};
use crate::params::{suggest, Param, ParamValues};
use toml::{Table, Value};

const CASE_KEYS: &[&str] = &[
    "name",
    "control",
    "road",
    "supply",
    "demand",
    "input_wheel",
    "friction_dampers",
    "tyre",
    "friction",
    "control_fl",
    "control_fr",
    "control_rl",
    "control_rr",
];

/// A named variant.
#[derive(Clone, Debug, PartialEq)]
pub struct Case {
    pub name: String,
    pub control: Option<Control>,
    pub road: Option<Road>,
    pub supply: Option<Supply>,
    pub demand: Option<Demand>,
    pub tyre: Option<Tyre>,
    pub friction: Option<FrictionLaw>,
    pub input_wheel: Option<u8>,
    pub friction_mask: Option<u8>,
    /// The seven-DOF car's corner laws (`control_fl` …).
    pub corner_laws: [Option<Control>; 4],
    pub overrides: Vec<(Param, f64)>,
}

impl Case {
    /// The case of a scenario without `[[case]]` tables: no name, nothing changed.
    pub fn unnamed() -> Case {
        Case {
            name: String::new(),
            control: None,
            road: None,
            supply: None,
            demand: None,
            tyre: None,
            friction: None,
            input_wheel: None,
            friction_mask: None,
            corner_laws: [None; 4],
            overrides: vec![],
        }
    }

    /// The scenario's modes with this case's changes; an input wheel neither sets follows the
    /// case's road ([`crate::model::coeffs::default_input_wheel`]).
    pub fn modes(&self, base: Modes) -> Modes {
        let road = self.road.unwrap_or(base.road);
        let input_wheel = match self.input_wheel.unwrap_or(base.input_wheel) {
            crate::model::coeffs::INPUT_WHEEL_BY_ROAD => {
                crate::model::coeffs::default_input_wheel(road)
            }
            w => w,
        };
        // A case's `control` sets every corner; its own corner laws win over that.
        let mut corner_laws = if self.control.is_some() {
            [None; 4]
        } else {
            base.corner_laws
        };
        for (law, own) in corner_laws.iter_mut().zip(self.corner_laws) {
            if own.is_some() {
                *law = own;
            }
        }
        Modes {
            corner_laws,
            control: self.control.unwrap_or(base.control),
            road: self.road.unwrap_or(base.road),
            supply: self.supply.unwrap_or(base.supply),
            demand: self.demand.unwrap_or(base.demand),
            tyre: self.tyre.unwrap_or(base.tyre),
            friction: self.friction.unwrap_or(base.friction),
            input_wheel,
            friction_mask: self.friction_mask.unwrap_or(base.friction_mask),
            ..base
        }
    }

    /// Feeds what the case makes of a point into a content hash: its name, its modes on
    /// `base` ([`Modes::words`]) and its overrides; the destructuring makes a new field a
    /// compile error here.
    pub fn hash_into(&self, h: &mut crate::run::shard::ContentHash, base: Modes) {
        let Case {
            name,
            control: _,
            road: _,
            supply: _,
            demand: _,
            tyre: _,
            friction: _,
            input_wheel: _,
            friction_mask: _,
            corner_laws: _,
            overrides,
        } = self;
        // The mode fields all act through `modes`, which Modes::words encodes whole.
        h.str(name);
        for w in self.modes(base).words() {
            h.word(w);
        }
        h.word(overrides.len() as u64);
        for &(p, v) in overrides {
            h.word(p as u64);
            h.f64(v);
        }
    }

    /// The instance of this case at a parameter point (the case's overrides win).
    pub fn instance(&self, modes: Modes, point: &ParamValues) -> InstanceSpec {
        let mut params = *point;
        for &(k, v) in &self.overrides {
            params[k] = v;
        }
        InstanceSpec {
            case: self.name.clone(),
            modes,
            params,
        }
    }
}

/// Refuses a name that goes into table cells (a case's `case` column) holding a control
/// character: a line break, carriage return, tab, NUL or any other (`char::is_control`) would
/// split or shift a row of a CSV, a shard or a checkpoint read back later.
pub(super) fn check_name(key: &str, name: &str) -> Result<(), Error> {
    match name.char_indices().find(|(_, c)| c.is_control()) {
        Some((at, c)) => Err(Error::input(format!(
            "`{key}` = {name:?} holds the control character {} ({c:?}) at byte {at}; a name is one line of printable text",
            control_name(c)
        ))),
        None => Ok(()),
    }
}

/// U+XXXX and, for the common ones, what it is called.
fn control_name(c: char) -> String {
    let what = match c {
        '\n' => " line feed",
        '\r' => " carriage return",
        '\t' => " tab",
        '\0' => " NUL",
        _ => "",
    };
    format!("U+{:04X}{what}", c as u32)
}

/// Parses `[[case]]` table number `n` (from 0).
pub(super) fn parse_case(t: &Table, n: usize, model: ModelKind) -> Result<Case, Error> {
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
    check_name(&at("name"), &name)?;
    let mut case = Case {
        name,
        corner_laws: super::parse::corner_laws_for(model, &format!("case[{}]", n + 1), t)?,
        ..Case::unnamed()
    };
    for (k, v) in t {
        match k.as_str() {
            "name" => {}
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
            "control" => case.control = Some(super::parse::control_for(model, &at(k), v)?),
            "road" => case.road = Some(as_choice(&at(k), v, Road::from_name, &Road::names())?),
            "supply" => {
                case.supply = Some(as_choice(&at(k), v, Supply::from_name, &Supply::names())?)
            }
            "demand" => {
                case.demand = Some(as_choice(&at(k), v, Demand::from_name, &Demand::names())?)
            }
            "tyre" if model == ModelKind::HydraulicDrive => {
                return Err(Error::input(format!(
                    "`{}` does not apply to model = \"hydraulic_drive\" (it has no tyre)",
                    at(k)
                )))
            }
            "tyre" => case.tyre = Some(as_choice(&at(k), v, Tyre::from_name, &Tyre::names())?),
            "friction" => case.friction = Some(super::parse::friction_for(model, &at(k), v)?),
            "control_fl" | "control_fr" | "control_rl" | "control_rr" => {}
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
                            "unknown key `{}`{hint}; a case takes name, control, road, supply, demand, tyre, friction and parameter names",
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
