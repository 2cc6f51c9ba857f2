//! The head of every figure: title and a legend strip of swatches and names.

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::render::DrawResult;
use super::style::{contour_styles, font, marker, text_width, FRAME, LEGEND_SIZE, TITLE_SIZE};

#[derive(Clone, Copy)]
pub(super) enum Swatch {
    /// Line with marker kind.
    Line(RGBColor, usize),
    /// Filled box.
    Patch(RGBColor),
    /// The heat map's iso-line.
    Contour,
    /// Hatched box (cells whose interval straddles the contour level).
    Hatch,
}

const SWATCH_W: i32 = 34;
const LEGEND_ROW: i32 = 28;

fn draw_swatch<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    swatch: Swatch,
    (x, y): (i32, i32),
) -> DrawResult<(), DB> {
    match swatch {
        Swatch::Line(color, kind) => {
            root.draw(&PathElement::new(
                vec![(x, y), (x + SWATCH_W, y)],
                color.stroke_width(2),
            ))?;
            root.draw(&marker((x + SWATCH_W / 2, y), kind, color))?;
        }
        Swatch::Patch(color) => {
            root.draw(&Rectangle::new(
                [(x + 6, y - 8), (x + SWATCH_W - 6, y + 8)],
                color.filled(),
            ))?;
            root.draw(&Rectangle::new(
                [(x + 6, y - 8), (x + SWATCH_W - 6, y + 8)],
                FRAME.stroke_width(1),
            ))?;
        }
        Swatch::Contour => {
            let (under, over) = contour_styles();
            root.draw(&PathElement::new(vec![(x, y), (x + SWATCH_W, y)], under))?;
            root.draw(&PathElement::new(vec![(x, y), (x + SWATCH_W, y)], over))?;
        }
        Swatch::Hatch => {
            let (x0, x1, y0, y1) = (x + 6, x + SWATCH_W - 6, y - 8, y + 8);
            for k in 1..4 {
                let t = (x1 - x0) * k / 4;
                root.draw(&PathElement::new(
                    vec![(x0 + t, y1), (x0, y1 - (y1 - y0) * k / 4)],
                    super::style::HATCH.stroke_width(1),
                ))?;
                root.draw(&PathElement::new(
                    vec![(x1, y0 + (y1 - y0) * k / 4), (x0 + t, y0)],
                    super::style::HATCH.stroke_width(1),
                ))?;
            }
            root.draw(&PathElement::new(
                vec![(x0, y1), (x1, y0)],
                super::style::HATCH.stroke_width(1),
            ))?;
            root.draw(&Rectangle::new([(x0, y0), (x1, y1)], FRAME.stroke_width(1)))?;
        }
    }
    Ok(())
}

/// Draws the title and a legend strip (wrapped in rows, centred) at the top of `root`; returns
/// the height used.
pub(super) fn draw_head<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
    legend: &[(Swatch, String)],
) -> DrawResult<i32, DB> {
    let (w, _) = root.dim_in_pixel();
    let mut y = 8;
    if !title.is_empty() {
        root.draw_text(
            title,
            &font(TITLE_SIZE).pos(Pos::new(HPos::Center, VPos::Top)),
            (w as i32 / 2, y),
        )?;
        y += TITLE_SIZE as i32 + 8;
    }
    if legend.is_empty() {
        return Ok(y.max(14));
    }
    // Lay the entries out in rows no wider than the picture.
    let gap = 26;
    let avail = w as i32 - 40;
    let widths: Vec<i32> = legend
        .iter()
        .map(|(_, name)| SWATCH_W + 8 + text_width(root, name, LEGEND_SIZE) as i32)
        .collect();
    let mut rows: Vec<Vec<usize>> = vec![Vec::new()];
    let mut row_w = 0;
    for (i, &iw) in widths.iter().enumerate() {
        let need = if row_w == 0 { iw } else { row_w + gap + iw };
        if need > avail && row_w > 0 {
            rows.push(vec![i]);
            row_w = iw;
        } else {
            rows.last_mut().expect("one row").push(i);
            row_w = need;
        }
    }
    let style = font(LEGEND_SIZE).pos(Pos::new(HPos::Left, VPos::Center));
    for row in &rows {
        let total: i32 = row.iter().map(|&i| widths[i]).sum::<i32>() + gap * (row.len() as i32 - 1);
        let mut x = (w as i32 - total) / 2;
        let cy = y + LEGEND_ROW / 2;
        for &i in row {
            draw_swatch(root, legend[i].0, (x, cy))?;
            root.draw_text(&legend[i].1, &style, (x + SWATCH_W + 8, cy))?;
            x += widths[i] + gap;
        }
        y += LEGEND_ROW;
    }
    Ok(y + 4)
}
