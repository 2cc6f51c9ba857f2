//! A scenario as a run's job: its cases crossed with a set of parameter points (the sweep's
//! cartesian grid, the rows of a `--params` CSV or a design's points), made by index range so
//! that a large sweep streams through the engine without ever being held whole.

use super::sweep::{count_instances, Axis};
use super::{check_consistency, Case, Scenario};
use crate::engine::batch::InstanceSpec;
use crate::error::Error;
use crate::model::coeffs::Modes;
use crate::params::{Param, ParamValues, PARAMS};
use crate::run::output::Columns;
use crate::run::{InstanceSource, Job};
use std::ops::Range;

/// The parameter points crossed with the cases.
enum Points {
    /// The sweep's grid over the fixed values, first axis slowest.
    Grid {
        fixed: Box<ParamValues>,
        axes: Vec<Axis>,
    },
    List(Vec<ParamValues>),
    /// A unit-cube design mapped onto `[space]` ranges over the fixed values on demand
    /// (`dims` coordinates a point, flat): 8 bytes a coordinate where a mapped point is 66
    /// parameters, so a design of 10⁷ points is held in a quarter of a gigabyte.
    Unit {
        fixed: Box<ParamValues>,
        axes: Vec<super::Range>,
        unit: Vec<f64>,
    },
}

/// Cases (outer) × points (inner), instance `i` made on demand.
pub struct Crossed {
    cases: Vec<(Case, Modes)>,
    points: Points,
    per_case: usize,
}

impl Crossed {
    /// The cases × the sweep's grid (the count is checked first).
    pub fn sweep(scenario: &Scenario) -> Result<Crossed, Error> {
        let cases = scenario.case_list();
        let total = count_instances(cases.len(), &scenario.sweep)?;
        Ok(Crossed {
            cases: with_modes(scenario, cases),
            points: Points::Grid {
                fixed: Box::new(scenario.fixed),
                axes: scenario.sweep.clone(),
            },
            per_case: total / scenario.case_list().len(),
        })
    }

    /// The cases × a list of points.
    pub fn points(scenario: &Scenario, points: Vec<ParamValues>) -> Crossed {
        Crossed {
            cases: with_modes(scenario, scenario.case_list()),
            per_case: points.len(),
            points: Points::List(points),
        }
    }

    /// The cases × a unit-cube design over `axes` (see [`Points::Unit`]), `unit` holding
    /// `axes.len()` coordinates a point.
    pub fn unit_design(scenario: &Scenario, axes: Vec<super::Range>, unit: Vec<f64>) -> Crossed {
        let per_case = if axes.is_empty() {
            0
        } else {
            unit.len() / axes.len()
        };
        Crossed {
            cases: with_modes(scenario, scenario.case_list()),
            per_case,
            points: Points::Unit {
                fixed: Box::new(scenario.fixed),
                axes,
                unit,
            },
        }
    }

    fn point(&self, k: usize) -> ParamValues {
        match &self.points {
            Points::List(v) => v[k],
            Points::Unit { fixed, axes, unit } => {
                // The arithmetic of explore::space::points_from_unit, point by point.
                let mut p = **fixed;
                let d = axes.len();
                for (axis, &x) in axes.iter().zip(&unit[k * d..(k + 1) * d]) {
                    p[axis.param] =
                        crate::numerics::unit::map_unit(x, axis.from, axis.to, axis.log);
                }
                p
            }
            Points::Grid { fixed, axes } => {
                let mut p = **fixed;
                let mut rest = k;
                // The last axis is the fastest digit of k.
                for a in axes.iter().rev() {
                    p[a.param] = a.values[rest % a.values.len()];
                    rest /= a.values.len();
                }
                p
            }
        }
    }

    /// Every parameter point, in order (without the cases).
    pub fn point_list(&self) -> Vec<ParamValues> {
        (0..self.per_case).map(|k| self.point(k)).collect()
    }

    fn instance(&self, i: usize) -> InstanceSpec {
        let (case, modes) = &self.cases[i / self.per_case];
        case.instance(*modes, &self.point(i % self.per_case))
    }

    /// A few instances that hold, for every case, every value each parameter takes: the
    /// points that differ from the first in one parameter only.
    pub fn sample(&self) -> Vec<InstanceSpec> {
        if self.per_case == 0 {
            return vec![];
        }
        let mut ks = vec![0];
        match &self.points {
            Points::Grid { axes, .. } => {
                let mut stride = 1;
                for a in axes.iter().rev() {
                    ks.extend((1..a.values.len()).map(|v| v * stride));
                    stride *= a.values.len();
                }
            }
            Points::List(_) | Points::Unit { .. } => {
                // One pass over the points (a scan per parameter walked every point 66 times):
                // the first point at which each parameter leaves its first value, in the
                // parameters' order. A design's points vary only along its axes.
                let first = self.point(0);
                let mut at: Vec<Option<usize>> = vec![None; PARAMS.len()];
                let mut open: Vec<usize> = match &self.points {
                    Points::Unit { axes, .. } => axes.iter().map(|a| a.param as usize).collect(),
                    _ => (0..PARAMS.len()).collect(),
                };
                for k in 1..self.per_case {
                    if open.is_empty() {
                        break;
                    }
                    let p = self.point(k);
                    open.retain(|&j| {
                        let moved = p.0[j] != first.0[j];
                        if moved {
                            at[j] = Some(k);
                        }
                        !moved
                    });
                }
                ks.extend(at.into_iter().flatten());
            }
        }
        let mut out = Vec::new();
        for c in 0..self.cases.len() {
            for &k in &ks {
                out.push(self.instance(c * self.per_case + k));
            }
        }
        out
    }
}

fn with_modes(scenario: &Scenario, cases: Vec<Case>) -> Vec<(Case, Modes)> {
    cases
        .into_iter()
        .map(|c| {
            let m = c.modes(scenario.modes);
            (c, m)
        })
        .collect()
}

impl InstanceSource for Crossed {
    fn len(&self) -> usize {
        self.cases.len() * self.per_case
    }

    fn instances(&self, range: Range<usize>) -> Result<Vec<InstanceSpec>, Error> {
        range
            .map(|i| {
                let inst = self.instance(i);
                check_consistency(&inst.params).map_err(|e| e.context(format!("instance {i}")))?;
                Ok(inst)
            })
            .collect()
    }
    fn held_bytes(&self) -> u64 {
        match &self.points {
            Points::Grid { .. } => 0,
            Points::List(v) => (v.len() * std::mem::size_of::<ParamValues>()) as u64,
            Points::Unit { unit, .. } => 8 * unit.len() as u64,
        }
    }
}

/// The job of `crossed`: the columns are the parameters that vary (seen in the sample), the
/// `explicit` ones and those a case sets.
pub(super) fn job(
    scenario: &Scenario,
    crossed: Crossed,
    mut explicit: Vec<Param>,
    warnings: Vec<String>,
) -> Job {
    let sample = crossed.sample();
    explicit.extend(scenario.case_params());
    let columns = Columns::choose(&sample, &explicit);
    Job {
        instances: Box::new(crossed),
        timing: scenario.timing,
        columns,
        sample,
        warnings,
    }
}
