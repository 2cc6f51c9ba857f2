//! Grouped bar charts of sensitivity indices with confidence intervals as error bars.

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::frame::{frame_and_minor_ticks, y_label_area};
use super::legend::{draw_head, Swatch};
use super::render::{render, DrawResult, Figure};
use super::scale::Scale;
use super::style::{font, text_width, DESC_SIZE, FRAME, PALETTE, TICK_MARK, TICK_SIZE, WIDTH};
use crate::error::Error;

/// One kind of index for [`index_bars`]: (name such as `"S1"`, value per parameter,
/// (ci_low, ci_high) per parameter).
pub type IndexGroup = (String, Vec<f64>, Vec<(f64, f64)>);

struct IndexBars<'a> {
    title: &'a str,
    parameters: &'a [String],
    groups: &'a [IndexGroup],
    y_label: &'a str,
    ys: Scale,
}

/// Grouped bar chart of sensitivity indices: one group per parameter, one bar per index kind
/// (`groups[g] = (index name, value per parameter, (ci_low, ci_high) per parameter)`), with
/// the intervals as error bars and a legend of the index names; written to `<out_stem>.png`
/// and `.svg`.
///
/// Every value vector must have one entry per parameter; an interval vector either one per
/// parameter or none (no error bars). Non-finite values or interval ends are left out; a
/// finite interval needs `ci_low <= ci_high`. At least one value must be finite. The value
/// axis always includes 0. Parameter names that do not fit under their group are written
/// vertically.
pub fn index_bars(
    out_stem: &Path,
    parameters: &[String],
    groups: &[IndexGroup],
    y_label: &str,
    title: &str,
) -> Result<(), Error> {
    if parameters.is_empty() {
        return Err(Error::input("index bars: no parameters"));
    }
    if groups.is_empty() {
        return Err(Error::input("index bars: no index groups"));
    }
    let p = parameters.len();
    for (name, values, ci) in groups {
        if values.len() != p {
            return Err(Error::input(format!(
                "index bars: \"{name}\" has {} values for {p} parameters",
                values.len()
            )));
        }
        if !ci.is_empty() && ci.len() != p {
            return Err(Error::input(format!(
                "index bars: \"{name}\" has {} intervals for {p} parameters (give one per parameter, or none)",
                ci.len()
            )));
        }
        if let Some((i, (lo, hi))) = ci
            .iter()
            .enumerate()
            .find(|(_, c)| c.0.is_finite() && c.1.is_finite() && c.0 > c.1)
        {
            return Err(Error::input(format!(
                "index bars: \"{name}\" interval for \"{}\" is ({lo}, {hi}): low end above high end",
                parameters[i]
            )));
        }
    }
    let values = || groups.iter().flat_map(|g| g.1.iter().copied());
    if !values().any(f64::is_finite) {
        return Err(Error::input("index bars: no finite value"));
    }
    let all = values()
        .chain(
            groups
                .iter()
                .flat_map(|g| g.2.iter().flat_map(|c| [c.0, c.1])),
        )
        .filter(|v| v.is_finite())
        .chain([0.0]);
    let (mut lo, mut hi) = all.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
        (a.min(v), b.max(v))
    });
    if hi - lo <= 0.0 {
        hi = lo + 1.0;
    }
    let pad = 0.06 * (hi - lo);
    hi += pad;
    if lo < 0.0 {
        lo -= pad;
    }
    let fig = IndexBars {
        title,
        parameters,
        groups,
        y_label,
        ys: Scale::numeric(lo, hi, false, 6),
    };
    render(out_stem, &fig)
}

/// `text` cut to at most `max_px` wide (with an ellipsis).
fn fit_text<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    text: &str,
    size: f64,
    max_px: u32,
) -> String {
    if text_width(root, text, size) <= max_px {
        return text.to_string();
    }
    let chars: Vec<char> = text.chars().collect();
    for n in (1..chars.len()).rev() {
        let s: String = chars[..n].iter().collect::<String>() + "…";
        if text_width(root, &s, size) <= max_px {
            return s;
        }
    }
    "…".to_string()
}

impl Figure for IndexBars<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<(), DB> {
        root.fill(&WHITE)?;
        let legend: Vec<(Swatch, String)> = self
            .groups
            .iter()
            .enumerate()
            .map(|(g, (name, _, _))| (Swatch::Patch(PALETTE[g % PALETTE.len()]), name.clone()))
            .collect();
        let head = draw_head(root, self.title, &legend)?;
        let (_, body) = root.split_vertically(head);

        // Parameter names: horizontal when they fit their slot, else vertical.
        let y_area = y_label_area(root, &self.ys);
        let (margin_left, margin_right) = (6, 24);
        let plot_w = WIDTH - y_area - margin_left - margin_right;
        let slot = plot_w / self.parameters.len() as u32;
        let max_vertical = 210;
        let names: Vec<String> = self
            .parameters
            .iter()
            .map(|n| fit_text(root, n, TICK_SIZE, max_vertical))
            .collect();
        let widest = names
            .iter()
            .map(|n| text_width(root, n, TICK_SIZE))
            .max()
            .unwrap_or(0);
        let vertical = widest + 8 > slot;
        let x_area = if vertical {
            2 * TICK_MARK as u32 + widest + 8
        } else {
            2 * TICK_MARK as u32 + TICK_SIZE as u32 + 12
        };

        let mut chart = ChartBuilder::on(&body)
            .margin_top(6)
            .margin_right(margin_right)
            .margin_left(margin_left)
            .x_label_area_size(x_area)
            .y_label_area_size(y_area)
            .build_cartesian_2d(Scale::categories(self.parameters.len()), self.ys.clone())?;
        chart
            .configure_mesh()
            .disable_x_mesh()
            .y_desc(self.y_label)
            .label_style(font(TICK_SIZE))
            .axis_desc_style(font(DESC_SIZE))
            .axis_style(FRAME)
            .bold_line_style(RGBColor(205, 205, 205))
            .light_line_style(RGBColor(238, 238, 238))
            .set_all_tick_mark_size(TICK_MARK)
            .draw()?;

        let n_groups = self.groups.len();
        let bw = 0.8 / n_groups as f64;
        for (g, (_, values, ci)) in self.groups.iter().enumerate() {
            let color = PALETTE[g % PALETTE.len()];
            let left = |i: usize| i as f64 + 0.1 + g as f64 * bw;
            chart.draw_series(
                values
                    .iter()
                    .enumerate()
                    .filter(|(_, v)| v.is_finite())
                    .map(|(i, &v)| {
                        Rectangle::new(
                            [(left(i) + 0.08 * bw, 0.0), (left(i) + 0.92 * bw, v)],
                            color.filled(),
                        )
                    }),
            )?;
            for (i, &(lo, hi)) in ci.iter().enumerate() {
                if !(lo.is_finite() && hi.is_finite()) {
                    continue;
                }
                let xc = left(i) + 0.5 * bw;
                let cap = 0.22 * bw;
                let style = FRAME.stroke_width(2);
                chart.draw_series([
                    PathElement::new(vec![(xc, lo), (xc, hi)], style),
                    PathElement::new(vec![(xc - cap, lo), (xc + cap, lo)], style),
                    PathElement::new(vec![(xc - cap, hi), (xc + cap, hi)], style),
                ])?;
            }
        }
        if self.ys.lo < 0.0 {
            chart.draw_series(std::iter::once(PathElement::new(
                vec![(0.0, 0.0), (self.parameters.len() as f64, 0.0)],
                FRAME.stroke_width(1),
            )))?;
        }
        let pixels = chart.plotting_area().get_pixel_range();
        frame_and_minor_ticks(root, &pixels, &Scale::categories(0), &self.ys)?;

        // Parameter names under their groups.
        let y0 = pixels.1.end + 2 * TICK_MARK;
        for (i, name) in names.iter().enumerate() {
            let (x, _) = chart.backend_coord(&(i as f64 + 0.5, self.ys.lo));
            if vertical {
                let style = font(TICK_SIZE)
                    .transform(FontTransform::Rotate270)
                    .pos(Pos::new(HPos::Right, VPos::Center));
                root.draw_text(name, &style, (x, y0))?;
            } else {
                let style = font(TICK_SIZE).pos(Pos::new(HPos::Center, VPos::Top));
                root.draw_text(name, &style, (x, y0))?;
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plot::tests::{check_files, out_dir, sample_indices};

    #[test]
    fn index_bars_write_png_and_svg() {
        let (params, groups) = sample_indices();
        let stem = out_dir("bars").join("sobol");
        index_bars(&stem, &params, &groups, "Sobol' index [-]", "Sensitivity").unwrap();
        check_files(&stem, &["Sobol&apos; index [-]", "actuator_volume", "ST"]);
        std::fs::remove_dir_all(stem.parent().unwrap()).unwrap();
    }
}
