//! Replicates: every instance of a run evaluated on N road realisations (`road_seed`, …,
//! `road_seed + N − 1`), and the rows of those replicates reduced to the mean, its standard
//! error and a 95 % interval per instance. Paired: the cases of one point share each seed, so a
//! ratio to a baseline is taken seed by seed before it is averaged.

use super::output::csv::{Columns, ResultWriter, Rows};
use super::simulate::{InstanceSource, Job};
use crate::engine::batch::{InstanceResult, InstanceSpec};
use crate::error::Error;
use crate::model::metrics::Status;
use crate::model::Road;
use crate::numerics::stats::replicates;
use crate::params::{Param, ParamValues};
use std::io::Write;
use std::ops::Range;

/// Replicates an instance may have.
pub const MAX_SEEDS: usize = 1000;

/// Checks `--seeds N` against what a run varies and its roads: N in 2..=[`MAX_SEEDS`], a
/// random or ISO 8608 road in every instance of `sample`, `road_seed` not varied already
/// (`varies_seed`, naming where), and the last seed within the parameter's bounds.
pub fn check_seeds(
    seeds: usize,
    sample: &[InstanceSpec],
    varies_seed: Option<&str>,
) -> Result<(), Error> {
    if !(2..=MAX_SEEDS).contains(&seeds) {
        return Err(Error::input(format!(
            "--seeds = {seeds} is not allowed; expected 2 ≤ seeds ≤ {MAX_SEEDS} (leave it out for one road)"
        )));
    }
    if let Some(source) = varies_seed {
        return Err(Error::input(format!(
            "--seeds {seeds} sets road_seed, which {source} already varies; use one or the other"
        )));
    }
    if let Some(i) = sample
        .iter()
        .find(|i| !matches!(i.modes.road, Road::Random | Road::Iso8608))
    {
        return Err(Error::input(format!(
            "--seeds needs a random road (road = \"random\" or \"iso8608\"); case \"{}\" has road = \"{}\", which has no seed",
            i.case,
            i.modes.road.name()
        )));
    }
    let max = Param::RoadSeed.spec().max;
    if let Some(i) = sample
        .iter()
        .find(|i| i.params[Param::RoadSeed] + (seeds - 1) as f64 > max)
    {
        return Err(Error::input(format!(
            "--seeds {seeds} from road_seed = {} reaches {}, above road_seed's bound {max}",
            i.params[Param::RoadSeed],
            i.params[Param::RoadSeed] + (seeds - 1) as f64
        )));
    }
    Ok(())
}

/// Instance `k·N + j` of the replicated run is instance k of the inner run with
/// `road_seed + j`.
struct Replicated {
    inner: Box<dyn InstanceSource>,
    seeds: usize,
}

impl InstanceSource for Replicated {
    fn len(&self) -> usize {
        self.inner.len() * self.seeds
    }
    fn instances(&self, range: Range<usize>) -> Result<Vec<InstanceSpec>, Error> {
        let n = self.seeds;
        let first = range.start / n;
        let last = range.end.div_ceil(n);
        let inner = self.inner.instances(first..last)?;
        Ok(range
            .map(|i| {
                let mut s = inner[i / n - first].clone();
                s.params = at_seed(&s.params, i % n);
                s
            })
            .collect())
    }
}

/// A point's replicate j: the same parameters on road `road_seed + j`. Every replicated run
/// (`simulate --seeds`, the studies' seeds) numbers its seeds this way.
pub fn at_seed(p: &ParamValues, j: usize) -> ParamValues {
    let mut q = *p;
    q[Param::RoadSeed] += j as f64;
    q
}

/// The job with every instance replicated on `seeds` roads (checked with [`check_seeds`];
/// `varies_seed` names what already varies `road_seed`, if anything does).
pub fn replicate(job: Job, seeds: usize, varies_seed: Option<&str>) -> Result<Job, Error> {
    let varies = varies_seed.or_else(|| {
        job.columns
            .params
            .contains(&Param::RoadSeed)
            .then_some("the run")
    });
    check_seeds(seeds, &job.sample, varies)?;
    Ok(Job {
        instances: Box::new(Replicated {
            inner: job.instances,
            seeds,
        }),
        ..job
    })
}

/// The columns of the per-seed table: the run's, with `road_seed`.
pub fn seed_columns(columns: &Columns) -> Columns {
    let mut c = columns.clone();
    if !c.params.contains(&Param::RoadSeed) {
        c.params.push(Param::RoadSeed);
        c.params.sort_by_key(|&p| p as usize);
    }
    c
}

/// Writes one summary row per instance once its N replicates are in (and, optionally, every
/// replicate's own row to a per-seed table): the metric columns hold the mean over the seeds,
/// followed by `<metric>_se`, `<metric>_ci_low` and `<metric>_ci_high`; `road_seed` is the
/// first seed and `seeds` their number. A replicate that diverged leaves the instance's
/// statistics empty and its status that of the replicate.
pub struct ReplicateWriter<W: Write, S: Write> {
    out: csv::Writer<W>,
    per_seed: Option<ResultWriter<S>>,
    columns: Columns,
    precision: crate::run::Precision,
    seeds: usize,
    pending: Vec<(InstanceSpec, InstanceResult)>,
    next_row: usize,
}

impl<W: Write, S: Write> ReplicateWriter<W, S> {
    pub fn new(
        out: W,
        per_seed: Option<S>,
        columns: &Columns,
        precision: crate::run::Precision,
        seeds: usize,
    ) -> Result<Self, csv::Error> {
        let mut w = csv::Writer::from_writer(out);
        w.write_record(summary_header(columns))?;
        let mut summary_columns = columns.clone();
        summary_columns.params.retain(|&p| p != Param::RoadSeed);
        let per_seed = per_seed
            .map(|s| ResultWriter::grouped(s, &seed_columns(columns), precision, seeds))
            .transpose()?;
        Ok(ReplicateWriter {
            out: w,
            per_seed,
            columns: summary_columns,
            precision,
            seeds,
            pending: Vec::with_capacity(seeds),
            next_row: 0,
        })
    }

    /// Flushes both tables and returns their sinks.
    pub fn finish(self) -> Result<(W, Option<S>), csv::Error> {
        debug_assert!(self.pending.is_empty(), "a run ends on a whole instance");
        let per_seed = self.per_seed.map(|w| w.finish()).transpose()?;
        let out = self
            .out
            .into_inner()
            .map_err(|e| csv::Error::from(e.into_error()))?;
        Ok((out, per_seed))
    }

    fn summary_row(&mut self) -> Result<(), csv::Error> {
        let (first, _) = &self.pending[0];
        let mut row = vec![self.next_row.to_string()];
        self.next_row += 1;
        row.extend(super::output::csv::row_prefix(first, &self.columns));
        row.push(format!("{}", first.params[Param::RoadSeed] as i64));
        row.push(self.seeds.to_string());
        row.push(super::output::csv::format_value(self.pending[0].1.dt));
        let fmt = |v: f64| super::output::csv::format_result(v, self.precision);
        for m in &self.columns.metrics {
            let values: Vec<f64> = self
                .pending
                .iter()
                .map(|(_, r)| r.metrics[m.index()].unwrap_or(f64::NAN))
                .collect();
            row.extend(statistics_cells(&values, &fmt));
        }
        let status = self
            .pending
            .iter()
            .map(|(_, r)| r.status)
            .find(|s| *s != Status::Ok)
            .unwrap_or(Status::Ok);
        row.push(status.name().into());
        self.pending.clear();
        self.out.write_record(&row)
    }
}

impl<W: Write, S: Write> Rows for ReplicateWriter<W, S> {
    fn write(
        &mut self,
        instances: &[InstanceSpec],
        results: &[InstanceResult],
    ) -> Result<(), csv::Error> {
        if let Some(w) = &mut self.per_seed {
            w.write(instances, results)?;
        }
        for (i, r) in instances.iter().zip(results) {
            self.pending.push((i.clone(), *r));
            if self.pending.len() == self.seeds {
                self.summary_row()?;
            }
        }
        Ok(())
    }
}

/// The four cells of replicates' statistics: mean, standard error, 95 % interval's ends, each
/// written by `fmt` (empty where undefined: one replicate, or one not finite).
pub fn statistics_cells(values: &[f64], fmt: &dyn Fn(f64) -> String) -> [String; 4] {
    match replicates(values) {
        Some(r) => {
            let (lo, hi) = r.ci95.map_or((None, None), |c| (Some(c.0), Some(c.1)));
            [
                fmt(r.mean),
                r.se.map(fmt).unwrap_or_default(),
                lo.map(fmt).unwrap_or_default(),
                hi.map(fmt).unwrap_or_default(),
            ]
        }
        None => Default::default(),
    }
}

/// The summary table's header (see [`ReplicateWriter`]).
pub fn summary_header(columns: &Columns) -> Vec<String> {
    let mut without_seed = columns.clone();
    without_seed.params.retain(|&p| p != Param::RoadSeed);
    let mut h = vec!["instance".to_string()];
    h.extend(super::output::csv::prefix_header(&without_seed));
    h.push("road_seed".into());
    h.push("seeds".into());
    h.push("dt".into());
    for m in &columns.metrics {
        let n = m.name();
        h.extend([
            n.to_string(),
            format!("{n}_se"),
            format!("{n}_ci_low"),
            format!("{n}_ci_high"),
        ]);
    }
    h.push("status".into());
    h
}
