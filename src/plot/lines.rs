//! Line plots: curves with markers, one colour and marker shape per series.

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;

use super::frame::{frame_and_minor_ticks, y_label_area, X_LABEL_AREA};
use super::legend::{draw_head, Swatch};
use super::render::{render, DrawResult, Figure};
use super::scale::{padded_range, Scale};
use super::style::{draw_markers, font, DESC_SIZE, FRAME, PALETTE, TICK_MARK, TICK_SIZE};
use super::Axis;
use crate::error::Error;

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
}
