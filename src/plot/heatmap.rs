//! Heat maps: gridded values as coloured cells with a colour bar and an optional iso-line.

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;

use super::contour::{contour_lines, Polyline};
use super::frame::{frame_and_minor_ticks, y_label_area, X_LABEL_AREA};
use super::legend::{draw_head, Swatch};
use super::render::{render, DrawResult, Figure};
use super::scale::{padded_range, Scale};
use super::style::{
    contour_styles, diverging, font, text_width, viridis, DESC_SIZE, FRAME, NO_VALUE_GREY,
    TICK_MARK, TICK_SIZE, WIDTH,
};
use super::Axis;
use crate::error::Error;

fn check_coordinates(name: &str, v: &[f64], axis: &Axis) -> Result<(), Error> {
    if v.is_empty() {
        return Err(Error::input(format!("{name}: no values")));
    }
    if let Some(i) = v.iter().position(|a| !a.is_finite()) {
        return Err(Error::input(format!(
            "{name}[{i}] = {} is not a finite number",
            v[i]
        )));
    }
    if axis.log {
        if let Some(i) = v.iter().position(|&a| a <= 0.0) {
            return Err(Error::input(format!(
                "{name}[{i}] = {} on the logarithmic axis \"{}\": values must be > 0",
                v[i], axis.label
            )));
        }
    }
    Ok(())
}

/// Cell edges around grid coordinates `v` (monotonic): midpoints between neighbours (geometric
/// midpoints on log axes), the outer edges half a spacing beyond the end points.
fn cell_edges(v: &[f64], log: bool) -> Vec<f64> {
    let f = |a: f64| if log { a.ln() } else { a };
    let g = |a: f64| if log { a.exp() } else { a };
    let u: Vec<f64> = v.iter().map(|&a| f(a)).collect();
    let n = u.len();
    if n == 1 {
        let half = if log {
            2f64.ln()
        } else if u[0] == 0.0 {
            0.5
        } else {
            0.1 * u[0].abs()
        };
        return vec![g(u[0] - half), g(u[0] + half)];
    }
    let mut e = Vec::with_capacity(n + 1);
    e.push(g(u[0] - 0.5 * (u[1] - u[0])));
    for i in 0..n - 1 {
        e.push(g(0.5 * (u[i] + u[i + 1])));
    }
    e.push(g(u[n - 1] + 0.5 * (u[n - 1] - u[n - 2])));
    e
}

/// Percentiles the colours of a map with a centre (a ratio map's break-even) are clipped to, so
/// that one outlier cannot wash out the region around the centre.
pub const CLIP_PERCENTILES: (f64, f64) = (2.0, 98.0);
/// What the legend says when [`CLIP_PERCENTILES`] clipped some value.
const CLIP_LABEL: &str = "colours clipped to the 2nd–98th percentile";

/// The colour scale of a map: its ends, the centre of a diverging scale, and whether finite
/// values lie beyond the ends (drawn in the end colours).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ColourRange {
    pub lo: f64,
    pub hi: f64,
    pub centre: Option<f64>,
    pub clipped: bool,
}

impl ColourRange {
    /// Without a centre, viridis over every finite value. With one, a diverging scale from the
    /// lower to the upper [`CLIP_PERCENTILES`] (widened to include the centre).
    pub fn of(values: &[f64], centre: Option<f64>) -> ColourRange {
        let mut v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
        v.sort_by(f64::total_cmp);
        let (min, max) = (v[0], v[v.len() - 1]);
        let Some(c) = centre else {
            return ColourRange {
                lo: min,
                hi: max,
                centre,
                clipped: false,
            };
        };
        let at = |q: f64| v[((q / 100.0) * (v.len() - 1) as f64).round() as usize];
        let lo = at(CLIP_PERCENTILES.0).min(c);
        let hi = at(CLIP_PERCENTILES.1).max(c);
        ColourRange {
            lo,
            hi,
            centre,
            clipped: min < lo || max > hi,
        }
    }

    fn colour(&self, v: f64) -> RGBColor {
        match self.centre {
            None => viridis((v - self.lo) / (self.hi - self.lo)),
            Some(c) => {
                let t = if v < c {
                    if c > self.lo {
                        (v - c) / (c - self.lo)
                    } else {
                        0.0
                    }
                } else if self.hi > c {
                    (v - c) / (self.hi - c)
                } else {
                    0.0
                };
                diverging(t)
            }
        }
    }
}

struct Heatmap<'a> {
    title: &'a str,
    x_axis: &'a Axis,
    y_axis: &'a Axis,
    z_label: &'a str,
    xs: Scale,
    ys: Scale,
    zs: Scale,
    x_edges: Vec<f64>,
    y_edges: Vec<f64>,
    z: &'a [Vec<f64>],
    /// Level and iso-line polylines.
    contour: Option<(f64, Vec<Polyline>)>,
    any_missing: bool,
    colours: ColourRange,
    /// hatch[iy][ix]: the cell's interval straddles the contour level (empty: none hatched).
    hatch: &'a [Vec<bool>],
}

/// Heat map of `z[iy][ix]` over the grid `x` × `y` with a colour bar, written to
/// `<out_stem>.png` and `<out_stem>.svg`.
///
/// Cells are centred on the grid nodes, their edges halfway between neighbouring nodes
/// (geometric midpoints on log axes). Without a contour the colours follow viridis from the
/// smallest to the largest finite z; with one (a ratio map's break-even) they diverge from
/// white at the contour level, blue below and red above, clipped to the 2nd–98th percentile
/// ([`ColourRange`]), which the legend then says. Non-finite z (NaN: not computed, failed) is
/// drawn grey and listed in the legend. `x` and `y` must be finite and strictly monotonic (increasing or decreasing), and
/// positive on log axes; at least one z must be finite. With `contour_level = Some(c)` the
/// iso-line z = c ([`contour_segments`](super::contour_segments())) is drawn as a black-edged white line, marked on the
/// colour bar, and listed in the legend as "break-even (z = c)".
#[allow(clippy::too_many_arguments)]
pub fn heatmap(
    out_stem: &Path,
    x: &[f64],
    y: &[f64],
    z: &[Vec<f64>],
    x_axis: &Axis,
    y_axis: &Axis,
    z_label: &str,
    contour_level: Option<f64>,
    title: &str,
) -> Result<(), Error> {
    heatmap_hatched(
        out_stem,
        x,
        y,
        z,
        &[],
        x_axis,
        y_axis,
        z_label,
        contour_level,
        title,
    )
}

/// [`heatmap`] with the cells where `hatch[iy][ix]` is true hatched (a replicated map's cells
/// whose 95 % interval contains the contour level: the sign of z − level is not resolved
/// there), listed in the legend. `hatch` is empty or has the shape of `z`.
#[allow(clippy::too_many_arguments)]
pub fn heatmap_hatched(
    out_stem: &Path,
    x: &[f64],
    y: &[f64],
    z: &[Vec<f64>],
    hatch: &[Vec<bool>],
    x_axis: &Axis,
    y_axis: &Axis,
    z_label: &str,
    contour_level: Option<f64>,
    title: &str,
) -> Result<(), Error> {
    if !hatch.is_empty()
        && (hatch.len() != z.len() || hatch.iter().zip(z).any(|(h, r)| h.len() != r.len()))
    {
        return Err(Error::input(
            "heat map hatch must have the shape of z (one flag per cell)",
        ));
    }
    check_coordinates("heat map x", x, x_axis)?;
    check_coordinates("heat map y", y, y_axis)?;
    for (name, v) in [("x", x), ("y", y)] {
        let up = v.windows(2).all(|w| w[1] > w[0]);
        let down = v.windows(2).all(|w| w[1] < w[0]);
        if !up && !down {
            return Err(Error::input(format!(
                "heat map {name}: grid values must be strictly increasing or strictly decreasing"
            )));
        }
    }
    if z.len() != y.len() {
        return Err(Error::input(format!(
            "heat map z has {} rows but y has {} values (z[iy][ix] needs one row per y value)",
            z.len(),
            y.len()
        )));
    }
    if let Some((iy, row)) = z.iter().enumerate().find(|(_, r)| r.len() != x.len()) {
        return Err(Error::input(format!(
            "heat map z[{iy}] has {} values but x has {} (z[iy][ix] needs one value per x value)",
            row.len(),
            x.len()
        )));
    }
    let finite = || z.iter().flatten().copied().filter(|v| v.is_finite());
    if finite().next().is_none() {
        return Err(Error::input("heat map z has no finite value"));
    }
    if let Some(c) = contour_level {
        if !c.is_finite() {
            return Err(Error::input(format!(
                "heat map contour level {c} is not a finite number"
            )));
        }
    }
    let x_edges = cell_edges(x, x_axis.log);
    let y_edges = cell_edges(y, y_axis.log);
    let span = |e: &[f64]| (e[0].min(e[e.len() - 1]), e[0].max(e[e.len() - 1]));
    let (x_lo, x_hi) = span(&x_edges);
    let (y_lo, y_hi) = span(&y_edges);
    let values: Vec<f64> = finite().collect();
    let mut colours = ColourRange::of(&values, contour_level);
    if colours.hi <= colours.lo {
        (colours.lo, colours.hi) = padded_range([colours.lo].into_iter(), false, 0.0);
    }
    let (z_lo, z_hi) = (colours.lo, colours.hi);
    let contour = contour_level.map(|c| (c, contour_lines(x, y, z, c, x_axis.log, y_axis.log)));
    let fig = Heatmap {
        title,
        x_axis,
        y_axis,
        z_label,
        xs: Scale::numeric(x_lo, x_hi, x_axis.log, 7),
        ys: Scale::numeric(y_lo, y_hi, y_axis.log, 6),
        zs: Scale::numeric(z_lo, z_hi, false, 6),
        x_edges,
        y_edges,
        z,
        contour,
        any_missing: z.iter().flatten().any(|v| !v.is_finite()),
        colours,
        hatch,
    };
    render(out_stem, &fig)
}

/// The legend's entry for hatched cells.
pub const HATCH_LABEL: &str = "95 % interval contains the break-even level";

/// Text of a contour level for the legend.
fn level_text(c: f64) -> String {
    let s = format!("{c}");
    if s.len() <= 8 {
        s
    } else {
        format!("{c:.4e}")
    }
}

impl Figure for Heatmap<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<(), DB> {
        root.fill(&WHITE)?;
        let mut legend = Vec::new();
        if let Some((c, _)) = &self.contour {
            legend.push((
                Swatch::Contour,
                format!("break-even (z = {})", level_text(*c)),
            ));
        }
        if self.any_missing {
            legend.push((Swatch::Patch(NO_VALUE_GREY), "no value".to_string()));
        }
        if self.hatch.iter().flatten().any(|&h| h) {
            legend.push((Swatch::Hatch, HATCH_LABEL.to_string()));
        }
        if self.colours.clipped {
            legend.push((
                Swatch::Patch(self.colours.colour(self.colours.hi)),
                CLIP_LABEL.to_string(),
            ));
        }
        let head = draw_head(root, self.title, &legend)?;
        let (_, body) = root.split_vertically(head);

        let bar_area_w = 2 * TICK_MARK as u32
            + 14
            + DESC_SIZE as u32
            + 8
            + self.zs.widest_label(|s| text_width(root, s, TICK_SIZE))
            + 10;
        let bar_w = 26;
        let (main, bar) = body.split_horizontally(WIDTH - bar_area_w - bar_w - 28);
        let top = 6;

        // Cells.
        let mut chart = ChartBuilder::on(&main)
            .margin_top(top)
            .margin_right(24)
            .margin_left(6)
            .x_label_area_size(X_LABEL_AREA)
            .y_label_area_size(y_label_area(root, &self.ys))
            .build_cartesian_2d(self.xs.clone(), self.ys.clone())?;
        chart
            .configure_mesh()
            .disable_mesh()
            .x_desc(self.x_axis.label.as_str())
            .y_desc(self.y_axis.label.as_str())
            .label_style(font(TICK_SIZE))
            .axis_desc_style(font(DESC_SIZE))
            .axis_style(FRAME)
            .set_all_tick_mark_size(TICK_MARK)
            .draw()?;
        let (z_lo, z_hi) = (self.zs.lo, self.zs.hi);
        let colour = |v: f64| {
            if v.is_finite() {
                self.colours.colour(v)
            } else {
                NO_VALUE_GREY
            }
        };
        chart.draw_series(self.z.iter().enumerate().flat_map(|(iy, row)| {
            row.iter().enumerate().map(move |(ix, &v)| {
                Rectangle::new(
                    [
                        (self.x_edges[ix], self.y_edges[iy]),
                        (self.x_edges[ix + 1], self.y_edges[iy + 1]),
                    ],
                    colour(v).filled(),
                )
            })
        }))?;
        // Hatching: four diagonals per cell, at fractions of its edges (geometric on a log
        // axis, so they stay straight on the page).
        let at = |e0: f64, e1: f64, t: f64, log: bool| {
            if log {
                e0 * (e1 / e0).powf(t)
            } else {
                e0 + (e1 - e0) * t
            }
        };
        for (iy, row) in self.hatch.iter().enumerate() {
            for (ix, _) in row.iter().enumerate().filter(|(_, &h)| h) {
                let (x0, x1) = (self.x_edges[ix], self.x_edges[ix + 1]);
                let (y0, y1) = (self.y_edges[iy], self.y_edges[iy + 1]);
                let px = |t| at(x0, x1, t, self.x_axis.log);
                let py = |t| at(y0, y1, t, self.y_axis.log);
                let lines = [
                    [(px(0.0), py(0.5)), (px(0.5), py(0.0))],
                    [(px(0.0), py(1.0)), (px(1.0), py(0.0))],
                    [(px(0.5), py(1.0)), (px(1.0), py(0.5))],
                ];
                chart.draw_series(
                    lines
                        .into_iter()
                        .map(|l| PathElement::new(l.to_vec(), super::style::HATCH.stroke_width(1))),
                )?;
            }
        }
        if let Some((_, lines)) = &self.contour {
            let (under, over) = contour_styles();
            for style in [under, over] {
                chart.draw_series(lines.iter().map(|l| PathElement::new(l.clone(), style)))?;
            }
        }
        let pixels = chart.plotting_area().get_pixel_range();
        frame_and_minor_ticks(root, &pixels, &self.xs, &self.ys)?;

        // Colour bar, level with the plotting area.
        let mut cb = ChartBuilder::on(&bar)
            .margin_top(top)
            .margin_bottom(X_LABEL_AREA)
            .margin_left(10)
            .margin_right(12)
            .set_label_area_size(LabelAreaPosition::Right, bar_area_w)
            .build_cartesian_2d(Scale::numeric(0.0, 1.0, false, 1), self.zs.clone())?;
        cb.configure_mesh()
            .disable_mesh()
            .disable_x_axis()
            .y_desc(self.z_label)
            .label_style(font(TICK_SIZE))
            .axis_desc_style(font(DESC_SIZE))
            .axis_style(FRAME)
            .set_all_tick_mark_size(TICK_MARK)
            .draw()?;
        let steps = 256;
        let dz = (z_hi - z_lo) / steps as f64;
        cb.draw_series((0..steps).map(|i| {
            let a = z_lo + i as f64 * dz;
            Rectangle::new(
                [(0.0, a), (1.0, a + dz)],
                self.colours.colour(a + 0.5 * dz).filled(),
            )
        }))?;
        if let Some((c, _)) = &self.contour {
            if *c >= z_lo && *c <= z_hi {
                let (under, over) = contour_styles();
                for style in [under, over] {
                    cb.draw_series(std::iter::once(PathElement::new(
                        vec![(0.0, *c), (1.0, *c)],
                        style,
                    )))?;
                }
            }
        }
        let (bx, by) = cb.plotting_area().get_pixel_range();
        root.draw(&Rectangle::new(
            [(bx.start, by.start), (bx.end, by.end)],
            FRAME.stroke_width(1),
        ))?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plot::tests::{check_files, out_dir, sample_map};
    use crate::plot::Axis;

    #[test]
    fn one_outlier_does_not_wash_out_a_ratio_map() {
        // Ratios 0.8–1.2 and one 2.8 (as in a μ–b map where the damper locks): the scale ends
        // at the percentiles, not at the outlier, and says it clipped.
        let mut v: Vec<f64> = (0..100).map(|i| 0.8 + 0.4 * i as f64 / 99.0).collect();
        v.push(2.8);
        let r = ColourRange::of(&v, Some(1.0));
        assert!(r.hi < 1.3 && r.lo < 0.85 && r.lo >= 0.8, "{r:?}");
        assert!(r.clipped);
        assert_eq!(r.colour(1.0), diverging(0.0));
        assert_eq!(r.colour(2.8), diverging(1.0));
        assert_eq!(r.colour(r.lo), diverging(-1.0));
        // All on one side of the centre: the range still reaches the centre.
        let r = ColourRange::of(&[0.5, 0.6, 0.7], Some(1.0));
        assert_eq!((r.lo, r.hi, r.clipped), (0.5, 1.0, false));
        // Without a centre: viridis over everything, no clipping.
        let r = ColourRange::of(&v, None);
        assert_eq!((r.lo, r.hi, r.clipped), (0.8, 2.8, false));
    }

    #[test]
    fn heatmap_writes_png_and_svg() {
        let (x, y, z) = sample_map();
        let stem = out_dir("heatmap").join("map");
        heatmap(
            &stem,
            &x,
            &y,
            &z,
            &Axis::log("actuator_volume [m3]"),
            &Axis::linear("body_mass [kg]"),
            "comfort ratio [-]",
            Some(1.0),
            "Break-even map",
        )
        .unwrap();
        check_files(
            &stem,
            &[
                "actuator_volume [m3]",
                "body_mass [kg]",
                "comfort ratio [-]",
                "break-even (z = 1)",
            ],
        );
        std::fs::remove_dir_all(stem.parent().unwrap()).unwrap();
    }

    #[test]
    fn cells_whose_interval_straddles_the_level_are_hatched_and_said_so() {
        let (x, y, z) = sample_map();
        let stem = out_dir("hatched").join("map");
        let mut hatch: Vec<Vec<bool>> = z.iter().map(|r| vec![false; r.len()]).collect();
        hatch[0][0] = true;
        let lx = Axis::log("actuator_volume [m3]");
        let ly = Axis::linear("body_mass [kg]");
        heatmap_hatched(&stem, &x, &y, &z, &hatch, &lx, &ly, "ratio", Some(1.0), "").unwrap();
        check_files(&stem, &[HATCH_LABEL]);
        // Nothing hatched: no legend entry.
        let none: Vec<Vec<bool>> = z.iter().map(|r| vec![false; r.len()]).collect();
        heatmap_hatched(&stem, &x, &y, &z, &none, &lx, &ly, "ratio", Some(1.0), "").unwrap();
        let svg = std::fs::read_to_string(stem.with_extension("svg")).unwrap();
        assert!(!svg.contains(HATCH_LABEL));
        let e = heatmap_hatched(&stem, &x, &y, &z, &hatch[1..], &lx, &ly, "", None, "");
        assert!(e.unwrap_err().message.contains("shape of z"));
        std::fs::remove_dir_all(stem.parent().unwrap()).unwrap();
    }
}
