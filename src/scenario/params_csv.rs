//! `--params` CSVs: a header of canonical parameter names, one instance per row, every value
//! checked against its bounds; the rows replace a scenario's sweep.

use super::check_consistency;
use super::keys::lookup_param;
use crate::error::Error;
use crate::params::{Param, ParamValues};
use std::path::Path;

/// Reads a `--params` CSV: a header of canonical parameter names, one instance per row. Values
/// missing from the CSV come from `base` (the scenario's fixed values and the defaults).
pub fn read_params_csv(
    path: &Path,
    base: &ParamValues,
) -> Result<(Vec<Param>, Vec<ParamValues>), Error> {
    let file = crate::error::open_input(path, "--params")?;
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
                    "{where_}: row {row}: `{}` = {field:?} is not a number (allowed: {} ≤ {} ≤ {} {})",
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
