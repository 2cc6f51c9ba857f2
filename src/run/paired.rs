//! Paired ratios to a baseline case over road seeds (`simulate --seeds N --baseline CASE`):
//! for each instance of every other case, each metric's ratio to the baseline's at the same
//! point, taken seed by seed on the same road realisation (common random roads), then its
//! mean, standard error and 95 % Student-t interval over the seeds
//! ([`crate::numerics::stats::replicates`]). Pairing removes the road-to-road spread the two
//! cases share: the interval of a ratio of means would be several times wider.
//!
//! It reads the per-seed table the run wrote (`FILE.seeds.csv`, every replicate's row in
//! instance order, case-major), so the ratios are of exactly the numbers in that table.

use crate::error::Error;
use crate::model::metrics::Metric;
use crate::run::output::csv::format_value;

/// The paired table from the per-seed table's bytes: one row per instance of a case other
/// than `baseline`, with `case`, `baseline`, the instance's parameter columns, `road_seed`
/// (the first), `seeds`, and `<metric>_ratio`, `_ratio_se`, `_ratio_ci_low`, `_ratio_ci_high`
/// for every metric of the table (empty where a seed's ratio is undefined: a metric the
/// baseline has none of, a zero, a diverged replicate).
pub fn paired_table(per_seed: &[u8], baseline: &str, seeds: usize) -> Result<Vec<u8>, Error> {
    let bad = |why: String| Error::input(format!("--baseline {baseline:?}: {why}"));
    let mut rdr = csv::Reader::from_reader(per_seed);
    let header = rdr
        .headers()
        .map_err(|e| bad(format!("reading the per-seed table: {e}")))?
        .clone();
    let col = |n: &str| header.iter().position(|c| c == n);
    let (i_instance, i_case, i_seed) = match (col("instance"), col("case"), col("road_seed")) {
        (Some(a), Some(b), Some(c)) => (a, b, c),
        _ => {
            return Err(bad(
                "the per-seed table has no instance, case or road_seed column".into(),
            ))
        }
    };
    let metrics: Vec<(usize, Metric)> = header
        .iter()
        .enumerate()
        .filter_map(|(i, n)| Metric::from_name(n).map(|m| (i, m)))
        .collect();
    // Parameter columns: between case and road_seed.
    let params: Vec<usize> = (i_case + 1..i_seed).collect();
    // Instances in order, each its rows (one per seed).
    let mut instances: Vec<Vec<csv::StringRecord>> = vec![];
    for r in rdr.records() {
        let r = r.map_err(|e| bad(format!("reading the per-seed table: {e}")))?;
        match instances.last_mut() {
            Some(last) if last[0][i_instance] == r[i_instance] => last.push(r),
            _ => instances.push(vec![r]),
        }
    }
    if let Some(i) = instances.iter().find(|rows| rows.len() != seeds) {
        return Err(bad(format!(
            "instance {} has {} seeds in the per-seed table, not {seeds}",
            &i[0][i_instance],
            i.len()
        )));
    }
    let case_of = |rows: &Vec<csv::StringRecord>| rows[0][i_case].to_string();
    let base: Vec<&Vec<csv::StringRecord>> = instances
        .iter()
        .filter(|r| case_of(r) == baseline)
        .collect();
    let mut cases: Vec<String> = vec![];
    for r in &instances {
        let c = case_of(r);
        if c != baseline && !cases.contains(&c) {
            cases.push(c);
        }
    }
    if base.is_empty() {
        return Err(bad("the run has no instance of that case".into()));
    }
    if cases.is_empty() {
        return Err(bad("the run has no other case to compare with it".into()));
    }
    let mut out = csv::Writer::from_writer(Vec::new());
    let w = |e: csv::Error| Error::input(format!("writing the paired table: {e}"));
    let mut h: Vec<String> = vec!["instance".into(), "case".into(), "baseline".into()];
    h.extend(params.iter().map(|&i| header[i].to_string()));
    h.extend(["road_seed".into(), "seeds".into()]);
    for (_, m) in &metrics {
        let n = m.name();
        h.extend([
            format!("{n}_ratio"),
            format!("{n}_ratio_se"),
            format!("{n}_ratio_ci_low"),
            format!("{n}_ratio_ci_high"),
        ]);
    }
    out.write_record(&h).map_err(w)?;
    for case in &cases {
        let own: Vec<&Vec<csv::StringRecord>> =
            instances.iter().filter(|r| &case_of(r) == case).collect();
        if own.len() != base.len() {
            return Err(bad(format!(
                "case \"{case}\" has {} instances and the baseline {}: they cannot be paired point by point",
                own.len(),
                base.len()
            )));
        }
        for (a, b) in own.iter().zip(&base) {
            for (ra, rb) in a.iter().zip(b.iter()) {
                if ra[i_seed] != rb[i_seed] {
                    return Err(bad(format!(
                        "instance {} of case \"{case}\" ran on road_seed {} where its baseline ran on {}: not paired",
                        &ra[i_instance], &ra[i_seed], &rb[i_seed]
                    )));
                }
            }
            let mut row: Vec<String> = vec![
                a[0][i_instance].to_string(),
                case.clone(),
                baseline.to_string(),
            ];
            row.extend(params.iter().map(|&i| a[0][i].to_string()));
            row.extend([a[0][i_seed].to_string(), seeds.to_string()]);
            for &(i, _) in &metrics {
                let ratios: Vec<f64> = a
                    .iter()
                    .zip(b.iter())
                    .map(|(ra, rb)| {
                        let x: f64 = ra[i].parse().unwrap_or(f64::NAN);
                        let y: f64 = rb[i].parse().unwrap_or(f64::NAN);
                        x / y
                    })
                    .collect();
                row.extend(crate::run::replicates::statistics_cells(
                    &ratios,
                    &format_value,
                ));
            }
            out.write_record(&row).map_err(w)?;
        }
    }
    out.into_inner()
        .map_err(|e| Error::input(format!("writing the paired table: {e}")))
}
