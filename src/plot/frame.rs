//! Plot-area furniture shared by the figures: label-area sizes and the frame with minor ticks.

use std::ops::Range;

use plotters::coord::Shift;
use plotters::prelude::*;

use super::render::DrawResult;
use super::scale::Scale;
use super::style::{text_width, DESC_SIZE, FRAME, MINOR_TICK_MARK, TICK_MARK, TICK_SIZE};

/// Width of a left (or right) label area holding tick labels and a rotated axis title.
pub(super) fn y_label_area<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    scale: &Scale,
) -> u32 {
    let widest = scale.widest_label(|s| text_width(root, s, TICK_SIZE));
    widest + 2 * TICK_MARK as u32 + 14 + DESC_SIZE as u32 + 4
}

pub(super) const X_LABEL_AREA: u32 =
    2 * TICK_MARK as u32 + TICK_SIZE as u32 + 12 + DESC_SIZE as u32 + 6;

/// Frame around the plotting area and short unlabelled ticks at the minor tick values of log
/// axes.
pub(super) fn frame_and_minor_ticks<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    pixels: &(Range<i32>, Range<i32>),
    xs: &Scale,
    ys: &Scale,
) -> DrawResult<(), DB> {
    let (px, py) = pixels;
    if xs.log {
        for &v in &xs.minor {
            let x = px.start + ((px.end - px.start) as f64 * xs.fraction(v)).round() as i32;
            root.draw(&PathElement::new(
                vec![(x, py.end), (x, py.end + MINOR_TICK_MARK)],
                FRAME.stroke_width(1),
            ))?;
        }
    }
    if ys.log {
        for &v in &ys.minor {
            let y = py.end - ((py.end - py.start) as f64 * ys.fraction(v)).round() as i32;
            root.draw(&PathElement::new(
                vec![(px.start - MINOR_TICK_MARK, y), (px.start, y)],
                FRAME.stroke_width(1),
            ))?;
        }
    }
    root.draw(&Rectangle::new(
        [(px.start, py.start), (px.end, py.end)],
        FRAME.stroke_width(1),
    ))?;
    Ok(())
}
