//! Scenario files (TOML): what to simulate, fixed parameter overrides, a cartesian sweep and
//! named cases, validated completely before anything runs, then expanded into instances.
//!
//! ```toml
//! [simulation]
//! model = "quarter_car"      # or "hydraulic_drive"
//! control = "balance"        # passive | balance | skyhook | groundhook | hybrid | constant
//!                            # | semi_active_viscous | sky_damper (full_car: control_fl … too)
//! friction = "smooth"        # or "karnopp" (quarter_car)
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
//!
//! Files: [`parse`](mod@parse) (TOML to validated values), [`keys`](mod@keys) (reading one
//! value), [`sweep`], [`cases`], [`space`] (`[space]` and `[design]`), [`params_csv`]
//! (`--params`), [`expand`] (a scenario as a run's job: its instances by index range).

mod cases;
mod expand;
mod keys;
mod params_csv;
mod parse;
mod space;
mod sweep;

pub use cases::Case;
pub use expand::Crossed;
pub use params_csv::read_params_csv;
pub use space::{DesignMethod, DesignSpec, Range, MAX_DESIGN_POINTS};
pub use sweep::{spaced, Axis, MAX_AXIS_STEPS, MAX_INSTANCES};

use crate::engine::batch::{InstanceSpec, Timing};
use crate::error::Error;
use crate::model::coeffs::Modes;
use crate::params::{Param, ParamValues};
use crate::run::{InstanceSource, Job};
use std::path::Path;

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

impl Scenario {
    /// Reads and validates a scenario file. Every error names the file.
    pub fn load(path: &Path) -> Result<Scenario, Error> {
        let source = path.display().to_string();
        let text = crate::error::read_input(path, "the scenario", 16 << 20)?;
        let doc = parse::toml_document(&text, &source)?;
        parse::document(&doc, &source).map_err(|e| e.context(&source))
    }

    /// Parses and validates scenario text (`source` names it in a TOML syntax error and in
    /// the metadata).
    pub fn parse(text: &str, source: &str) -> Result<Scenario, Error> {
        parse::document(&parse::toml_document(text, source)?, source)
    }

    /// The instances of a sweep scenario: cases (outer) × the sweep's cartesian grid (first
    /// axis slowest). A `[design]`'s instances come from the exploration layer, which samples
    /// the `[space]`.
    pub fn instances(&self) -> Result<Vec<InstanceSpec>, Error> {
        if self.design.is_some() {
            return Err(Error::input(format!(
                "{}: a [design] scenario's instances are its design's points (explore::space::simulate_job)",
                self.source
            )));
        }
        let crossed = Crossed::sweep(self)?;
        crossed.instances(0..crossed.len())
    }

    /// The `[sweep]`'s points over the fixed values, first axis slowest (the fixed values alone
    /// without a sweep), as the run of the scenario takes them.
    pub fn sweep_points(&self) -> Result<Vec<ParamValues>, Error> {
        Ok(Crossed::sweep(self)?.point_list())
    }

    /// Crosses the cases with a list of parameter points (a sweep, a `--params` CSV, a design).
    pub fn instances_from_points(&self, points: &[ParamValues]) -> Vec<InstanceSpec> {
        let mut out = Vec::with_capacity(self.case_list().len() * points.len());
        for case in self.case_list() {
            let modes = case.modes(self.modes);
            out.extend(points.iter().map(|p| case.instance(modes, p)));
        }
        out
    }

    /// The cases, or the one unnamed case of a scenario without `[[case]]` tables.
    pub fn case_list(&self) -> Vec<Case> {
        if self.cases.is_empty() {
            vec![Case::unnamed()]
        } else {
            self.cases.clone()
        }
    }

    /// Parameters set by a case.
    pub fn case_params(&self) -> Vec<Param> {
        self.cases
            .iter()
            .flat_map(|c| c.overrides.iter().map(|(p, _)| *p))
            .collect()
    }

    /// The run of a scenario: its sweep, or its cases crossed with the rows of a `--params`
    /// CSV (which replaces the sweep). A `[design]` scenario without `--params` is sampled by
    /// the exploration layer, which hands the points to [`Scenario::job_at`].
    pub fn job(&self, params_csv: Option<&Path>) -> Result<Job, Error> {
        match params_csv {
            Some(path) => {
                let (columns, rows) = read_params_csv(path, &self.fixed)?;
                let varied: Vec<(Param, &str)> =
                    columns.iter().map(|&p| (p, "the --params column")).collect();
                let warnings = self.overridden(&varied);
                Ok(expand::job(self, Crossed::points(self, rows), columns, warnings))
            }
            None if self.design.is_some() => Err(Error::input(format!(
                "{}: a [design] scenario's points are sampled from its [space]; run it with `frictionmap simulate`",
                self.source
            ))),
            None => {
                let crossed = Crossed::sweep(self)?;
                let varied: Vec<(Param, &str)> =
                    self.sweep.iter().map(|a| (a.param, "the [sweep] axis")).collect();
                let warnings = self.overridden(&varied);
                Ok(expand::job(self, crossed, vec![], warnings))
            }
        }
    }

    /// The run of the cases crossed with given points; `explicit` parameters are always
    /// columns of the result table.
    pub fn job_at(&self, points: Vec<ParamValues>, explicit: Vec<Param>) -> Job {
        expand::job(self, Crossed::points(self, points), explicit, vec![])
    }

    /// The run of a unit-cube design over `axes` (`axes.len()` coordinates a point, flat),
    /// each point mapped onto the ranges only when the run reaches it.
    pub fn job_at_unit(&self, axes: Vec<Range>, unit: Vec<f64>) -> Job {
        expand::job(self, Crossed::unit_design(self, axes, unit), vec![], vec![])
    }

    /// Where the scenario itself varies `road_seed` (its `[sweep]`, its `[space]` when
    /// `space` is true, a `[[case]]`), named for a message; `None` when it does not.
    pub fn varies_road_seed(&self, space: bool) -> Option<String> {
        if self.sweep.iter().any(|a| a.param == Param::RoadSeed) {
            return Some("the [sweep]".into());
        }
        if space && self.space.iter().any(|r| r.param == Param::RoadSeed) {
            return Some("the [space]".into());
        }
        self.cases
            .iter()
            .find(|c| c.overrides.iter().any(|(p, _)| *p == Param::RoadSeed))
            .map(|c| format!("[[case]] \"{}\"", c.name))
    }

    /// Where a value is silently replaced by a later source, one line each. Precedence, lowest
    /// first: the defaults, `[parameters]`, then the points (the `[sweep]` axes, the `--params`
    /// columns or the `[space]` axes of a study, `varied`, each named), then a `[[case]]`'s own
    /// values, which hold for every instance of that case.
    pub fn overridden(&self, varied: &[(Param, &str)]) -> Vec<String> {
        let mut out = Vec::new();
        for &(p, source) in varied {
            if self.overridden.contains(&p) {
                out.push(format!(
                    "`{}` = {} of [parameters] is replaced by {} `{}`",
                    p.name(),
                    self.fixed[p],
                    source,
                    p.name()
                ));
            }
            for case in &self.cases {
                if let Some((_, v)) = case.overrides.iter().find(|(q, _)| *q == p) {
                    out.push(format!(
                        "case `{}` sets `{}` = {v}, which replaces {} `{}` for its instances",
                        case.name,
                        p.name(),
                        source,
                        p.name()
                    ));
                }
            }
        }
        out
    }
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
    if p[Param::SemiActiveMinDamping] > p[Param::SemiActiveMaxDamping] {
        return Err(Error::input(format!(
            "`semi_active_c_min` = {} must not exceed `semi_active_c_max` = {}",
            p[Param::SemiActiveMinDamping],
            p[Param::SemiActiveMaxDamping]
        )));
    }
    Ok(())
}
