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
    // Per objective: whether any row has a number there, and the first row's cell.
    let mut numeric = vec![false; cols.len()];
    let mut first: Vec<Option<String>> = vec![None; cols.len()];
    for (n, rec) in reader.records().enumerate() {
        let rec = rec.map_err(|e| Error::input(format!("{shown}: row {}: {e}", n + 1)))?;
        let cells: Vec<Option<f64>> = cols
            .iter()
            .map(|&(c, sign)| {
                rec.get(c)
                    .and_then(|v| v.parse::<f64>().ok())
                    .filter(|v| v.is_finite())
                    .map(|v| sign * v)
            })
            .collect();
        for (k, cell) in cells.iter().enumerate() {
            numeric[k] |= cell.is_some();
            if first[k].is_none() {
                first[k] = Some(rec.get(cols[k].0).unwrap_or_default().to_string());
            }
        }
        let values: Option<Vec<f64>> = cells.into_iter().collect();
        match values {
            Some(v) => {
                points.push(v);
                records.push(rec);
            }
            None => skipped += 1,
        }
    }
    // A column without a single number (a text column such as `case`, or a metric undefined
    // in every row) is no objective: every row would be left out and the front be empty.
    if let Some(k) = numeric.iter().position(|n| !n) {
        if let Some(cell) = &first[k] {
            return Err(Error::input(format!(
                "{shown}: column `{}` has no numeric value in any of its {} rows (row 1: {cell:?}); an objective must be a column of numbers, e.g. a metric",
                objectives[k].0,
                records.len() + skipped
            )));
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

/// `frictionmap pareto`: the command line's options to the work and its report.
pub fn pareto_command(args: super::args::ParetoArgs) -> Result<(), crate::Error> {
    use crate::command::terminal::{self};

    let super::args::ParetoArgs {
        csv,
        minimise,
        maximise,
        out,
    } = args;
    if let Some(path) = &out {
        // Checked (and locked) before the work.
        crate::run::output::guard::claim(path, "--out")?;
    } else {
        terminal::check_stdout()?;
    }
    let front = crate::command::pareto::front(&csv, &minimise, &maximise)?;
    match out {
        Some(path) => {
            crate::run::output::write_atomically(&path, &front.csv)?;
            crate::say!("wrote {}", path.display());
        }
        None => terminal::print_stdout(String::from_utf8_lossy(&front.csv))?,
    }
    crate::say!(
        "{} of {} rows are non-dominated{}",
        front.kept,
        front.rows,
        if front.skipped > 0 {
            format!(
                " ({} rows left out: an objective empty or not a number)",
                front.skipped
            )
        } else {
            String::new()
        }
    );
    Ok(())
}
