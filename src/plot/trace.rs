//! Time histories written by `simulate --trace`, drawn: one figure per signal against time, a
//! line per traced instance; or, with `psd`, the Welch spectral densities of the signals over
//! the metrics window on log–log axes, written beside the picture as CSV too.

use std::path::{Path, PathBuf};

use super::lines::curves;
use super::Axis;
use crate::error::Error;
use crate::numerics::spectrum::{default_segment, welch};

/// Points drawn per curve at most: a long history is reduced to the minimum and maximum of each
/// of this many bins, so that peaks survive and the SVG stays small.
const DRAWN_POINTS: usize = 4000;

/// One traced instance: its label, times, window flags and the chosen signals' samples.
struct Traced {
    instance: String,
    case: String,
    label: String,
    t: Vec<f64>,
    window: Vec<bool>,
    signals: Vec<Vec<f64>>,
}

/// Reads the columns `ys` of a trace file, grouped by instance in file order.
fn read(csv_path: &Path, ys: &[String]) -> Result<Vec<Traced>, Error> {
    let (mut reader, headers, where_) = super::open_table(csv_path, "the trace")?;
    let col = |name: &str| {
        super::column(
            &headers,
            &where_,
            name,
            "a trace written by `simulate --trace` has",
        )
    };
    let (ii, ic, it, iw) = (col("instance")?, col("case")?, col("t")?, col("window")?);
    let iys: Vec<usize> = ys.iter().map(|y| col(y)).collect::<Result<_, _>>()?;
    let mut out: Vec<(String, Traced)> = Vec::new();
    for (n, rec) in reader.records().enumerate() {
        let rec = rec.map_err(|e| Error::input(format!("{where_}: row {}: {e}", n + 1)))?;
        let num = |i: usize| -> Result<f64, Error> {
            rec[i].parse::<f64>().map_err(|_| {
                Error::input(format!(
                    "{where_}: row {}: `{}` = {:?} is not a number",
                    n + 1,
                    &headers[i],
                    &rec[i]
                ))
            })
        };
        let key = rec[ii].to_string();
        let pos = match out.iter().position(|(k, _)| *k == key) {
            Some(p) => p,
            None => {
                let case = &rec[ic];
                let label = if case.is_empty() {
                    format!("instance {key}")
                } else {
                    format!("instance {key} ({case})")
                };
                out.push((
                    key.clone(),
                    Traced {
                        instance: key.clone(),
                        case: case.to_string(),
                        label,
                        t: vec![],
                        window: vec![],
                        signals: vec![vec![]; ys.len()],
                    },
                ));
                out.len() - 1
            }
        };
        let tr = &mut out[pos].1;
        let t = num(it)?;
        if !t.is_finite() {
            return Err(Error::input(format!(
                "{where_}: row {}: t = {t} is not a finite time",
                n + 1
            )));
        }
        tr.t.push(t);
        tr.window.push(&rec[iw] == "1");
        for (s, &i) in tr.signals.iter_mut().zip(&iys) {
            s.push(num(i)?);
        }
    }
    if out.is_empty() {
        return Err(Error::input(format!("{where_}: the trace has no rows")));
    }
    Ok(out.into_iter().map(|(_, t)| t).collect())
}

/// At most 2·`bins` points of (x, y): each bin's minimum and maximum, in time order.
fn reduce(x: &[f64], y: &[f64], bins: usize) -> Vec<(f64, f64)> {
    if x.len() <= 2 * bins {
        return x.iter().copied().zip(y.iter().copied()).collect();
    }
    let per = x.len().div_ceil(bins);
    let mut out = Vec::with_capacity(2 * bins);
    for (xs, ys) in x.chunks(per).zip(y.chunks(per)) {
        let (mut lo, mut hi) = (0, 0);
        for (i, v) in ys.iter().enumerate() {
            if *v < ys[lo] {
                lo = i;
            }
            if *v > ys[hi] {
                hi = i;
            }
        }
        for i in if lo <= hi { [lo, hi] } else { [hi, lo] } {
            out.push((xs[i], ys[i]));
        }
    }
    out
}

fn labelled(name: &str) -> String {
    match crate::model::trace_unit(name) {
        Some(u) => format!("{name} [{u}]"),
        None => name.to_string(),
    }
}

/// `frictionmap plot --trace`: each signal of `ys` against time (a line per instance) into
/// `<stem>-<signal>.png/.svg`, or with `psd` their Welch densities over the metrics window into
/// `<stem>-psd.png/.svg/.csv` (signals of one unit only). The stem is `out`, else the trace's
/// path without its extension. Returns the stems written.
pub fn plot_trace(
    csv_path: &Path,
    ys: &[String],
    out: Option<&Path>,
    psd: bool,
) -> Result<Vec<PathBuf>, Error> {
    if ys.is_empty() {
        return Err(Error::input("--y: name at least one signal of the trace"));
    }
    let traced = read(csv_path, ys)?;
    let stem = out.map(Path::to_path_buf).unwrap_or_else(|| {
        csv_path.with_file_name(
            csv_path
                .file_stem()
                .unwrap_or_default()
                .to_string_lossy()
                .to_string(),
        )
    });
    let with_suffix = |suffix: &str| {
        let mut s = stem.clone().into_os_string();
        s.push(format!("-{suffix}"));
        PathBuf::from(s)
    };
    if !psd {
        let mut written = Vec::new();
        for (k, y) in ys.iter().enumerate() {
            let series: Vec<(String, Vec<(f64, f64)>)> = traced
                .iter()
                .map(|tr| {
                    (
                        tr.label.clone(),
                        reduce(&tr.t, &tr.signals[k], DRAWN_POINTS),
                    )
                })
                .collect();
            let target = if ys.len() == 1 && out.is_some() {
                stem.clone()
            } else {
                with_suffix(y)
            };
            curves(
                &target,
                &series,
                &Axis::linear("t [s]"),
                &Axis::linear(labelled(y)),
                &format!("{y} against time"),
            )?;
            written.push(target);
        }
        return Ok(written);
    }
    let units: Vec<Option<&str>> = ys.iter().map(|y| crate::model::trace_unit(y)).collect();
    if units.windows(2).any(|w| w[0] != w[1]) {
        let list: Vec<String> = ys.iter().map(|y| labelled(y)).collect();
        return Err(Error::input(format!(
            "--psd draws signals of one unit together; {} differ: plot them separately",
            list.join(", ")
        )));
    }
    let mut series: Vec<(String, Vec<(f64, f64)>)> = Vec::new();
    let mut table = csv::Writer::from_writer(Vec::new());
    let err = |e: csv::Error| Error::input(format!("writing the spectrum table: {e}"));
    table
        .write_record(["instance", "case", "signal", "frequency", "density"])
        .map_err(err)?;
    for tr in &traced {
        let idx: Vec<usize> = (0..tr.t.len()).filter(|&i| tr.window[i]).collect();
        if idx.len() < 32 {
            return Err(Error::input(format!(
                "{}: {} has {} samples in the metrics window; a spectrum needs at least 32 (lower --trace-every or lengthen the window)",
                csv_path.display(),
                tr.label,
                idx.len()
            )));
        }
        let dt = tr.t[idx[1]] - tr.t[idx[0]];
        if idx.windows(2).any(|w| {
            w[1] != w[0] + 1 || ((tr.t[w[1]] - tr.t[w[0]]) - dt).abs() > 1e-9 * dt.abs().max(1e-300)
        }) {
            return Err(Error::input(format!(
                "{}: the samples of {} are not evenly spaced in time; a spectrum needs a trace at one step",
                csv_path.display(),
                tr.label
            )));
        }
        let fs = 1.0 / dt;
        for (k, y) in ys.iter().enumerate() {
            let x: Vec<f64> = idx.iter().map(|&i| tr.signals[k][i]).collect();
            let s = welch(&x, fs, default_segment(x.len()))
                .map_err(|e| Error::input(format!("{} {y}: {e}", tr.label)))?;
            if let Some(k) = s.density.iter().position(|d| !d.is_finite()) {
                return Err(Error::input(format!(
                    "{}: {} {y}: the spectral density overflows at {} Hz (the signal's values are too large to square)",
                    csv_path.display(),
                    tr.label,
                    s.frequency[k]
                )));
            }
            let pts: Vec<(f64, f64)> = s
                .frequency
                .iter()
                .zip(&s.density)
                .skip(1)
                .map(|(&f, &d)| (f, if d > 0.0 { d } else { f64::NAN }))
                .collect();
            for (f, d) in s.frequency.iter().zip(&s.density) {
                table
                    .write_record([
                        tr.instance.clone(),
                        tr.case.clone(),
                        y.clone(),
                        format!("{f:?}"),
                        format!("{d:?}"),
                    ])
                    .map_err(err)?;
            }
            series.push((format!("{}: {y}", tr.label), pts));
        }
    }
    let unit = units[0]
        .map(|u| format!(" [({u})²/Hz]"))
        .unwrap_or_default();
    let target = with_suffix("psd");
    curves(
        &target,
        &series,
        &Axis::log("frequency [Hz]"),
        &Axis::log(format!("spectral density{unit}")),
        &format!(
            "Welch spectral density of {} over the metrics window",
            ys.join(", ")
        ),
    )
    .map_err(|e| e.context(csv_path.display()))?;
    let bytes = table
        .into_inner()
        .map_err(|e| Error::input(format!("writing the spectrum table: {e}")))?;
    let mut table_path = target.clone().into_os_string();
    table_path.push(".csv");
    crate::run::output::write_atomically(Path::new(&table_path), &bytes)?;
    Ok(vec![target])
}
