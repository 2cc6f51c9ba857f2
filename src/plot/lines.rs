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
use crate::params::{self, Param};

struct Lines<'a> {
    title: &'a str,
    series: &'a [(String, Vec<(f64, f64)>)],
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
    let (x_lo, x_hi) = padded_range(finite.iter().map(|p| p.0), x_axis.log, 0.03);
    let (y_lo, y_hi) = padded_range(finite.iter().map(|p| p.1), y_axis.log, 0.05);
    let fig = Lines {
        title,
        series,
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
    let where_ = csv_path.display().to_string();
    let mut reader = csv::Reader::from_reader(crate::error::open_input(csv_path, "the table")?);
    let headers = reader
        .headers()
        .map_err(|e| Error::input(format!("{where_}: {e}")))?
        .clone();
    let col = |name: &str| {
        headers.iter().position(|h| h == name).ok_or_else(|| {
            let hint = params::suggest(name, headers.iter())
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
    if !series
        .iter()
        .any(|s| s.1.iter().any(|p| p.0.is_finite() && p.1.is_finite()))
    {
        return Err(Error::input(format!(
            "{where_}: no row has numbers in both `{x}` and `{y}`; choose numeric columns"
        )));
    }
    for s in &mut series {
        s.1.sort_by(|a, b| a.0.total_cmp(&b.0));
        if s.0.is_empty() {
            s.0 = y.to_string();
        }
    }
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
    lines(
        &stem,
        &series,
        &Axis {
            label: label(x),
            log: log_x,
        },
        &Axis {
            label: label(y),
            log: log_y,
        },
        &format!("{y} against {x}"),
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
        for (k, (_, pts)) in self.series.iter().enumerate() {
            let color = PALETTE[k % PALETTE.len()];
            let ok = |p: &&(f64, f64)| p.0.is_finite() && p.1.is_finite();
            for run in pts.split(|p| !(p.0.is_finite() && p.1.is_finite())) {
                if run.len() > 1 {
                    chart
                        .draw_series(LineSeries::new(run.iter().copied(), color.stroke_width(2)))?;
                }
            }
            let finite: Vec<(f64, f64)> = pts.iter().filter(ok).copied().collect();
            draw_markers(&mut chart, &finite, k, color)?;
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
