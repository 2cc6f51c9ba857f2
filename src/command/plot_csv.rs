//! `frictionmap plot`: a metric of a `simulate` CSV against a swept parameter, one line per
//! case.

use crate::error::Error;
use std::path::PathBuf;

/// `frictionmap plot`: one line per case of `y` against `x`, written to STEM.png and
/// STEM.svg; returns the stem.
pub fn plot_csv(
    csv_path: &std::path::Path,
    x: &str,
    y: &str,
    out: Option<PathBuf>,
    log_x: bool,
    log_y: bool,
) -> Result<PathBuf, Error> {
    let where_ = csv_path.display().to_string();
    let mut reader = csv::Reader::from_path(csv_path)
        .map_err(|e| Error::input(format!("{where_}: cannot read: {e}")))?;
    let headers = reader
        .headers()
        .map_err(|e| Error::input(format!("{where_}: {e}")))?
        .clone();
    let col = |name: &str| {
        headers.iter().position(|h| h == name).ok_or_else(|| {
            let hint = crate::params::suggest(name, headers.iter())
                .map(|s| format!(" (did you mean `{s}`?)"))
                .unwrap_or_default();
            Error::input(format!(
                "{where_}: no column `{name}`{hint}; columns: {}",
                headers.iter().collect::<Vec<_>>().join(", ")
            ))
        })
    };
    let (ix, iy) = (col(x)?, col(y)?);
    let icase = headers.iter().position(|h| h == "case");
    let mut series: Vec<(String, Vec<(f64, f64)>)> = Vec::new();
    for (n, rec) in reader.records().enumerate() {
        let rec = rec.map_err(|e| Error::input(format!("{where_}: row {}: {e}", n + 1)))?;
        let case = icase.map(|i| rec[i].to_string()).unwrap_or_default();
        let num = |i: usize| rec[i].parse::<f64>().unwrap_or(f64::NAN);
        let (xv, yv) = (num(ix), num(iy));
        match series.iter_mut().find(|s| s.0 == case) {
            Some(s) => s.1.push((xv, yv)),
            None => series.push((case, vec![(xv, yv)])),
        }
    }
    for s in &mut series {
        s.1.sort_by(|a, b| a.0.total_cmp(&b.0));
        if s.0.is_empty() {
            s.0 = y.to_string();
        }
    }
    let label = |name: &str| {
        let unit = crate::params::Param::from_name(name)
            .map(|p| p.spec().unit)
            .or_else(|| crate::model::metrics::Metric::from_name(name).map(|m| m.unit()));
        match unit {
            Some(u) => format!("{name} [{u}]"),
            None => name.to_string(),
        }
    };
    let stem = out.unwrap_or_else(|| {
        csv_path.with_file_name(format!(
            "{}-{y}",
            csv_path.file_stem().unwrap_or_default().to_string_lossy()
        ))
    });
    crate::plot::lines(
        &stem,
        &series,
        &crate::plot::Axis {
            label: label(x),
            log: log_x,
        },
        &crate::plot::Axis {
            label: label(y),
            log: log_y,
        },
        &format!("{y} against {x}"),
    )?;
    Ok(stem)
}
