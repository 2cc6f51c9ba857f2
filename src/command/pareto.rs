//! `frictionmap pareto`: the non-dominated rows of a results table (any CSV with a header, e.g.
//! `simulate`'s rows or `map.csv`), every column kept, in input order.

use crate::error::Error;
use crate::explore::pareto::non_dominated;
use std::path::Path;

/// What the filter kept.
pub struct Front {
    /// The CSV text of the front: the header and the non-dominated rows.
    pub csv: Vec<u8>,
    pub rows: usize,
    pub kept: usize,
    /// Rows left out because an objective cell was empty or not a finite number.
    pub skipped: usize,
}

/// Filters `table` on the columns `minimise` and `maximise` (at least one in all, none twice).
pub fn front(table: &Path, minimise: &[String], maximise: &[String]) -> Result<Front, Error> {
    let objectives: Vec<(&str, f64)> = minimise
        .iter()
        .map(|c| (c.as_str(), 1.0))
        .chain(maximise.iter().map(|c| (c.as_str(), -1.0)))
        .collect();
    if objectives.is_empty() {
        return Err(Error::input(
            "pareto needs objectives: --minimise a,b and/or --maximise c",
        ));
    }
    if let Some((_, _)) = objectives.iter().find(|(n, _)| n.trim().is_empty()) {
        return Err(Error::input(
            "an objective name is empty; list columns as --minimise a,b",
        ));
    }
    for (i, (name, _)) in objectives.iter().enumerate() {
        if objectives[..i].iter().any(|(n, _)| n == name) {
            return Err(Error::input(format!(
                "objective `{name}` is named twice; give each column once"
            )));
        }
    }
    let (mut reader, headers, shown) = crate::plot::open_table(table, "the table")?;
    for (name, _) in &objectives {
        if headers.iter().filter(|h| h == name).count() > 1 {
            return Err(Error::input(format!(
                "{shown}: column `{name}` appears more than once in the header; which one is meant is unclear"
            )));
        }
    }
    let cols: Vec<(usize, f64)> = objectives
        .iter()
        .map(|(n, sign)| crate::plot::column(&headers, &shown, n, "columns").map(|c| (c, *sign)))
        .collect::<Result<_, _>>()?;
    let mut records = Vec::new();
    let mut points = Vec::new();
    let mut skipped = 0;
    for (n, rec) in reader.records().enumerate() {
        let rec = rec.map_err(|e| Error::input(format!("{shown}: row {}: {e}", n + 1)))?;
        let values: Option<Vec<f64>> = cols
            .iter()
            .map(|&(c, sign)| {
                rec.get(c)
                    .and_then(|v| v.parse::<f64>().ok())
                    .filter(|v| v.is_finite())
                    .map(|v| sign * v)
            })
            .collect();
        match values {
            Some(v) => {
                points.push(v);
                records.push(rec);
            }
            None => skipped += 1,
        }
    }
    let keep = non_dominated(&points);
    let mut w = csv::Writer::from_writer(Vec::new());
    let err = |e: csv::Error| Error::input(format!("writing the front: {e}"));
    w.write_record(&headers).map_err(err)?;
    for &i in &keep {
        w.write_record(&records[i]).map_err(err)?;
    }
    Ok(Front {
        csv: w
            .into_inner()
            .map_err(|e| Error::input(format!("writing the front: {e}")))?,
        rows: records.len() + skipped,
        kept: keep.len(),
        skipped,
    })
}
