//! Line plots: curves with markers, one colour and marker shape per series, from numbers or
//! from a `simulate` CSV.

use std::path::{Path, PathBuf};

use plotters::coord::Shift;
use plotters::prelude::*;

use super::frame::{frame_and_minor_ticks, y_label_area, X_LABEL_AREA};
use super::legend::{draw_head, Swatch};
use super::render::{render, DrawResult, Figure};
use super::scale::{padded_range, Scale};
use super::style::{draw_markers, font, DESC_SIZE, FRAME, PALETTE, TICK_MARK, TICK_SIZE};
use super::Axis;
use crate::error::Error;
use crate::model::metrics::Metric;
use crate::params::Param;

/// Per series, per point: the interval drawn as a band around the line (empty: no bands).
pub type Bands = [Vec<Option<(f64, f64)>>];

struct Lines<'a> {
    title: &'a str,
    series: &'a [(String, Vec<(f64, f64)>)],
    bands: &'a Bands,
    /// A marker at every point (false for dense curves: time histories, spectra).
    markers: bool,
    x_axis: &'a Axis,
    y_axis: &'a Axis,
    xs: Scale,
    ys: Scale,
}

/// Curves `series[k] = (name, points)`, one line with markers per series in distinct colours
/// and marker shapes, with a legend of the names; written to `<out_stem>.png` and `.svg`.
///
/// Points are joined in the order given; a point with a non-finite coordinate is left out and
/// breaks its line. Every series needs at least one point, the picture at least one finite
/// point, and finite values on a log axis must be positive.
pub fn lines(
    out_stem: &Path,
    series: &[(String, Vec<(f64, f64)>)],
    x_axis: &Axis,
    y_axis: &Axis,
    title: &str,
) -> Result<(), Error> {
    lines_with_bands(out_stem, series, &[], x_axis, y_axis, title)
}

/// [`lines`] with a shaded band around each series where `bands[k][i] = Some((lo, hi))` (an
/// interval of point i of series k); `bands` is empty or has one entry per point. The axes
/// take in the bands.
pub fn lines_with_bands(
    out_stem: &Path,
    series: &[(String, Vec<(f64, f64)>)],
    bands: &Bands,
    x_axis: &Axis,
    y_axis: &Axis,
    title: &str,
) -> Result<(), Error> {
    line_figure(out_stem, series, bands, x_axis, y_axis, title, true)
}

/// [`lines`] without markers, for dense curves (time histories, spectra).
pub fn curves(
    out_stem: &Path,
    series: &[(String, Vec<(f64, f64)>)],
    x_axis: &Axis,
    y_axis: &Axis,
    title: &str,
) -> Result<(), Error> {
    line_figure(out_stem, series, &[], x_axis, y_axis, title, false)
}

fn line_figure(
    out_stem: &Path,
    series: &[(String, Vec<(f64, f64)>)],
    bands: &Bands,
    x_axis: &Axis,
    y_axis: &Axis,
    title: &str,
    markers: bool,
) -> Result<(), Error> {
    if !bands.is_empty()
        && (bands.len() != series.len()
            || bands.iter().zip(series).any(|(b, s)| b.len() != s.1.len()))
    {
        return Err(Error::input(
            "line plot: bands must have one entry per point of each series",
        ));
    }
    if series.is_empty() {
        return Err(Error::input("line plot: no series"));
    }
    for (name, pts) in series {
        if pts.is_empty() {
            return Err(Error::input(format!(
                "line plot: series \"{name}\" has no points"
            )));
        }
        for (i, &(px, py)) in pts.iter().enumerate() {
            for (v, axis) in [(px, x_axis), (py, y_axis)] {
                if axis.log && v.is_finite() && v <= 0.0 {
                    return Err(Error::input(format!(
                        "line plot: series \"{name}\" point {i} = ({px}, {py}) has {v} on the logarithmic axis \"{}\": values must be > 0",
                        axis.label
                    )));
                }
            }
        }
    }
    let finite: Vec<(f64, f64)> = series
        .iter()
        .flat_map(|s| s.1.iter().copied())
        .filter(|p| p.0.is_finite() && p.1.is_finite())
        .collect();
    if finite.is_empty() {
        return Err(Error::input("line plot: no point with finite coordinates"));
    }
    // The band ends that can be drawn (finite, positive on a log axis).
    let band_ends = bands
        .iter()
        .zip(series)
        .flat_map(|(b, s)| b.iter().zip(&s.1))
        .filter(|(_, p)| p.0.is_finite())
        .flat_map(|(b, _)| b.iter().flat_map(|(lo, hi)| [*lo, *hi]))
        .filter(|v| v.is_finite() && (!y_axis.log || *v > 0.0));
    let (x_lo, x_hi) = padded_range(finite.iter().map(|p| p.0), x_axis.log, 0.03);
    let (y_lo, y_hi) = padded_range(
        finite.iter().map(|p| p.1).chain(band_ends),
        y_axis.log,
        0.05,
    );
    let fig = Lines {
        title,
        series,
        bands,
        markers,
        x_axis,
        y_axis,
        xs: Scale::numeric(x_lo, x_hi, x_axis.log, 7),
        ys: Scale::numeric(y_lo, y_hi, y_axis.log, 6),
    };
    render(out_stem, &fig)
}

/// `frictionmap plot`: column `y` against column `x` of the CSV at `csv_path` (as `simulate`
/// writes it), one line per value of its `case` column, drawn by [`lines`]; returns the stem
/// written (`<stem>.png`, `<stem>.svg`).
///
/// The stem is `out`, else the CSV's path with its name changed to `<csv name>-<y>`. Each
/// line is sorted by x; a cell that is not a number becomes a gap. Without a `case` column
/// all rows form one line, named `y`. Axis titles carry the unit of a known parameter or
/// metric. A missing column or an unreadable file is bad input, naming the file; a missing
/// column also lists the columns there are and suggests the nearest name.
pub fn plot_csv(
    csv_path: &Path,
    x: &str,
    y: &str,
    out: Option<&Path>,
    log_x: bool,
    log_y: bool,
) -> Result<PathBuf, Error> {
    let (mut reader, headers, where_) = super::open_table(csv_path, "the table")?;
    let col = |name: &str| super::column(&headers, &where_, name, "columns");
    let (ix, iy) = (col(x)?, col(y)?);
    let icase = headers.iter().position(|h| h == "case");
    // An interval written by `--seeds` (METRIC_ci_low, METRIC_ci_high), drawn as a band.
    let ci_col = |end: &str| headers.iter().position(|h| h == format!("{y}_ci_{end}"));
    let ici = ci_col("low").zip(ci_col("high"));
    // (case, [(x, y, interval)]) in first-seen order.
    type Row = (f64, f64, Option<(f64, f64)>);
    let mut series: Vec<(String, Vec<Row>)> = Vec::new();
    for (n, rec) in reader.records().enumerate() {
        let rec = rec.map_err(|e| Error::input(format!("{where_}: row {}: {e}", n + 1)))?;
        let case = icase.map(|i| rec[i].to_string()).unwrap_or_default();
        let num = |i: usize| {
            rec.get(i)
                .and_then(|c| c.parse::<f64>().ok())
                .unwrap_or(f64::NAN)
        };
        let row = (num(ix), num(iy), ici.map(|(l, h)| (num(l), num(h))));
        match series.iter_mut().find(|s| s.0 == case) {
            Some(s) => s.1.push(row),
            None => series.push((case, vec![row])),
        }
    }
    if !series
        .iter()
        .any(|s| s.1.iter().any(|p| p.0.is_finite() && p.1.is_finite()))
    {
        return Err(Error::input(format!(
            "{where_}: no row has numbers in both `{x}` and `{y}`; choose numeric columns"
        )));
    }
    // Rows of a case that share x (a road_seed sweep, replicates) are one point: their mean,
    // with its 95 % interval as the band.
    let mut repeated = 0;
    for s in &mut series {
        s.1.sort_by(|a, b| a.0.total_cmp(&b.0));
        if s.0.is_empty() {
            s.0 = y.to_string();
        }
        let mut merged: Vec<Row> = Vec::new();
        for group in
            s.1.chunk_by(|a, b| a.0 == b.0 || (a.0.is_nan() && b.0.is_nan()))
        {
            if group.len() == 1 || group[0].0.is_nan() {
                merged.extend_from_slice(group);
                continue;
            }
            repeated = repeated.max(group.len());
            let ys: Vec<f64> = group.iter().map(|r| r.1).collect();
            merged.push(match crate::numerics::stats::replicates(&ys) {
                Some(r) => (group[0].0, r.mean, r.ci95),
                None => (group[0].0, f64::NAN, None),
            });
        }
        s.1 = merged;
    }
    let bands: Vec<Vec<Option<(f64, f64)>>> = if ici.is_some() || repeated > 0 {
        series
            .iter()
            .map(|s| s.1.iter().map(|r| r.2).collect())
            .collect()
    } else {
        vec![]
    };
    let series: Vec<(String, Vec<(f64, f64)>)> = series
        .into_iter()
        .map(|(name, rows)| (name, rows.into_iter().map(|r| (r.0, r.1)).collect()))
        .collect();
    let label = |name: &str| {
        let unit = Param::from_name(name)
            .map(|p| p.spec().unit)
            .or_else(|| Metric::from_name(name).map(|m| m.unit()));
        match unit {
            Some(u) => format!("{name} [{u}]"),
            None => name.to_string(),
        }
    };
    let stem = out.map(Path::to_path_buf).unwrap_or_else(|| {
        csv_path.with_file_name(format!(
            "{}-{y}",
            csv_path.file_stem().unwrap_or_default().to_string_lossy()
        ))
    });
    let title = if repeated > 0 {
        format!("{y} against {x} (mean of {repeated} rows, 95 % interval)")
    } else if ici.is_some() {
        format!("{y} against {x} (mean, 95 % interval)")
    } else {
        format!("{y} against {x}")
    };
    lines_with_bands(
        &stem,
        &series,
        &bands,
        &Axis {
            label: label(x),
            log: log_x,
        },
        &Axis {
            label: label(y),
            log: log_y,
        },
        &title,
    )?;
    Ok(stem)
}

impl Figure for Lines<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<(), DB> {
        root.fill(&WHITE)?;
        let legend: Vec<(Swatch, String)> = self
            .series
            .iter()
            .enumerate()
            .map(|(k, (name, _))| (Swatch::Line(PALETTE[k % PALETTE.len()], k), name.clone()))
            .collect();
        let head = draw_head(root, self.title, &legend)?;
        let (_, body) = root.split_vertically(head);
        let mut chart = ChartBuilder::on(&body)
            .margin_top(6)
            .margin_right(30)
            .margin_left(6)
            .x_label_area_size(X_LABEL_AREA)
            .y_label_area_size(y_label_area(root, &self.ys))
            .build_cartesian_2d(self.xs.clone(), self.ys.clone())?;
        chart
            .configure_mesh()
            .x_desc(self.x_axis.label.as_str())
            .y_desc(self.y_axis.label.as_str())
            .label_style(font(TICK_SIZE))
            .axis_desc_style(font(DESC_SIZE))
            .axis_style(FRAME)
            .bold_line_style(RGBColor(205, 205, 205))
            .light_line_style(RGBColor(238, 238, 238))
            .set_all_tick_mark_size(TICK_MARK)
            .draw()?;
        // Bands under the lines: each run of consecutive points with an interval is one
        // translucent polygon (upper edge forwards, lower edge back).
        for (k, (band, (_, pts))) in self.bands.iter().zip(self.series).enumerate() {
            let color = PALETTE[k % PALETTE.len()];
            let drawable = |(b, p): (&Option<(f64, f64)>, &(f64, f64))| {
                b.filter(|(lo, hi)| {
                    p.0.is_finite()
                        && lo.is_finite()
                        && hi.is_finite()
                        && (!self.y_axis.log || *lo > 0.0)
                })
                .map(|(lo, hi)| (p.0, lo, hi))
            };
            let ends: Vec<Option<(f64, f64, f64)>> = band.iter().zip(pts).map(drawable).collect();
            for run in ends.split(|e| e.is_none()) {
                let run: Vec<(f64, f64, f64)> = run.iter().flatten().copied().collect();
                if run.len() == 1 {
                    let (x, lo, hi) = run[0];
                    chart.draw_series(std::iter::once(PathElement::new(
                        vec![(x, lo), (x, hi)],
                        color.stroke_width(2),
                    )))?;
                } else if run.len() > 1 {
                    let mut outline: Vec<(f64, f64)> = run.iter().map(|e| (e.0, e.2)).collect();
                    outline.extend(run.iter().rev().map(|e| (e.0, e.1)));
                    chart.draw_series(std::iter::once(Polygon::new(
                        outline,
                        color.mix(0.18).filled(),
                    )))?;
                }
            }
        }
        // Dense curves at one pixel: plotters leaves gaps in wide, nearly vertical strokes.
        let width = if self.markers { 2 } else { 1 };
        for (k, (_, pts)) in self.series.iter().enumerate() {
            let color = PALETTE[k % PALETTE.len()];
            let ok = |p: &&(f64, f64)| p.0.is_finite() && p.1.is_finite();
            for run in pts.split(|p| !(p.0.is_finite() && p.1.is_finite())) {
                if run.len() > 1 {
                    chart.draw_series(LineSeries::new(
                        run.iter().copied(),
                        color.stroke_width(width),
                    ))?;
                }
            }
            let finite: Vec<(f64, f64)> = pts.iter().filter(ok).copied().collect();
            if self.markers {
                draw_markers(&mut chart, &finite, k, color)?;
            }
        }
        let pixels = chart.plotting_area().get_pixel_range();
        frame_and_minor_ticks(root, &pixels, &self.xs, &self.ys)?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plot::tests::{check_files, linspace, out_dir};
    use crate::plot::Axis;

    #[test]
    fn lines_writes_png_and_svg() {
        let series: Vec<(String, Vec<(f64, f64)>)> = (0..3)
            .map(|k| {
                let pts = linspace(0.5, 8.0, 12)
                    .into_iter()
                    .map(|f| (f, (1.0 + k as f64) / (1.0 + (f - 2.0).powi(2))))
                    .collect();
                (format!("case {k}"), pts)
            })
            .collect();
        let stem = out_dir("lines").join("curves");
        lines(
            &stem,
            &series,
            &Axis::linear("frequency [Hz]"),
            &Axis::log("transmissibility [-]"),
            "Transmissibility",
        )
        .unwrap();
        check_files(&stem, &["frequency [Hz]", "transmissibility [-]", "case 2"]);
        std::fs::remove_dir_all(stem.parent().unwrap()).unwrap();
    }

    #[test]
    fn replicates_are_drawn_as_a_mean_with_its_interval() {
        let d = out_dir("bands");
        // Rows that share x within a case (a road_seed sweep) are averaged.
        let csv = d.join("seeds.csv");
        std::fs::write(
            &csv,
            "case,road_cutoff,road_seed,body_accel_rms\n\
             a,5,1,1.0\na,5,2,2.0\na,5,3,3.0\na,10,1,2.0\na,10,2,2.5\na,10,3,3.0\n",
        )
        .unwrap();
        let stem = plot_csv(&csv, "road_cutoff", "body_accel_rms", None, false, false).unwrap();
        check_files(&stem, &["mean of 3 rows, 95 % interval"]);
        // A summary written by --seeds carries its interval in columns.
        let csv = d.join("summary.csv");
        std::fs::write(
            &csv,
            "case,road_cutoff,body_accel_rms,body_accel_rms_ci_low,body_accel_rms_ci_high\n\
             a,5,2.0,1.5,2.5\na,10,2.5,2.2,2.8\nb,5,1.0,,\n",
        )
        .unwrap();
        let stem = plot_csv(&csv, "road_cutoff", "body_accel_rms", None, false, true).unwrap();
        check_files(&stem, &["(mean, 95 % interval)", "b"]);
        let bad = lines_with_bands(
            &d.join("x"),
            &[("a".into(), vec![(1.0, 1.0)])],
            &[vec![]],
            &Axis::linear("x"),
            &Axis::linear("y"),
            "",
        );
        assert!(bad.is_err(), "a band per point");
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn plot_csv_draws_one_line_per_case_and_names_the_units() {
        let d = out_dir("csv");
        let csv = d.join("runs.csv");
        std::fs::write(
            &csv,
            "instance,case,road_frequency,transmissibility\n\
             0,soft,2.0,1.5\n1,soft,1.0,1.2\n2,hard,1.0,0.9\n3,hard,2.0,\n4,hard,3.0,0.7\n",
        )
        .unwrap();
        let stem = plot_csv(
            &csv,
            "road_frequency",
            "transmissibility",
            None,
            false,
            true,
        )
        .unwrap();
        assert_eq!(stem, d.join("runs-transmissibility"));
        check_files(
            &stem,
            &[
                "road_frequency [Hz]",
                "transmissibility [–]",
                "soft",
                "hard",
                "transmissibility against road_frequency",
            ],
        );
        let given = d.join("given");
        let stem = plot_csv(
            &csv,
            "road_frequency",
            "transmissibility",
            Some(&given),
            false,
            false,
        );
        assert_eq!(stem.unwrap(), given);
        check_files(&given, &["soft"]);

        let e = plot_csv(
            &csv,
            "road_frequncy",
            "transmissibility",
            None,
            false,
            false,
        )
        .unwrap_err();
        assert_eq!(e.kind, crate::error::ErrorKind::Input);
        assert!(
            e.message.contains("runs.csv")
                && e.message.contains("no column `road_frequncy`")
                && e.message.contains("did you mean `road_frequency`?"),
            "{}",
            e.message
        );
        let e = plot_csv(&d.join("missing.csv"), "a", "b", None, false, false).unwrap_err();
        assert_eq!(e.kind, crate::error::ErrorKind::Input);
        std::fs::remove_dir_all(&d).unwrap();
    }
}
