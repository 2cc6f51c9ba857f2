//! The look shared by every figure: picture size, font sizes, colours, the series palette and
//! markers, the colour map, and the embedded font.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Once;

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::register_font;

use super::render::DrawResult;
use super::scale::Scale;

pub(super) const WIDTH: u32 = 900;
pub(super) const HEIGHT: u32 = 650;
const FONT_FAMILY: &str = "sans-serif";
/// Font sizes in plotters units: the pixel height of a line of DejaVu Sans in the PNG (the em
/// is 0.86 of it, so tick labels at 20 have a 17 px em); the SVG writes `font-size` = size / 1.24
/// (16 px for the tick labels).
pub(super) const TITLE_SIZE: f64 = 27.0;
pub(super) const DESC_SIZE: f64 = 23.0;
pub(super) const TICK_SIZE: f64 = 20.0;
pub(super) const LEGEND_SIZE: f64 = 20.0;
pub(super) const TICK_MARK: i32 = 6;
pub(super) const MINOR_TICK_MARK: i32 = 3;
/// Cells without a finite value.
pub(super) const NO_VALUE_GREY: RGBColor = RGBColor(150, 150, 150);
/// Hatching of heat-map cells whose interval straddles the contour level.
pub(super) const HATCH: RGBColor = RGBColor(40, 40, 40);
pub(super) const FRAME: RGBColor = RGBColor(40, 40, 40);
/// Tableau 10: distinct, colour-blind tolerant series colours.
pub(super) const PALETTE: [RGBColor; 10] = [
    RGBColor(78, 121, 167),
    RGBColor(242, 142, 43),
    RGBColor(225, 87, 89),
    RGBColor(118, 183, 178),
    RGBColor(89, 161, 79),
    RGBColor(237, 201, 72),
    RGBColor(176, 122, 161),
    RGBColor(255, 157, 167),
    RGBColor(156, 117, 95),
    RGBColor(186, 176, 172),
];
const MARKER_KINDS: usize = 4;

/// Viridis colour at `t` in [0, 1] (clamped; NaN gives the low end), from plotters' colormap.
pub(super) fn viridis(t: f64) -> RGBColor {
    // Clamped here: plotters' own clamp lets NaN through and then panics on it.
    let t = if t.is_nan() { 0.0 } else { t.clamp(0.0, 1.0) };
    ViridisRGB.get_color(t)
}

/// A diverging colour at `t` in [−1, 1] (clamped; NaN gives the centre): blue below the
/// centre, near-white at it, red above (ColorBrewer's RdBu, five classes, reversed, linearly
/// interpolated).
pub(super) fn diverging(t: f64) -> RGBColor {
    const STOPS: [(f64, [f64; 3]); 5] = [
        (-1.0, [33.0, 102.0, 172.0]),
        (-0.5, [103.0, 169.0, 207.0]),
        (0.0, [247.0, 247.0, 247.0]),
        (0.5, [239.0, 138.0, 98.0]),
        (1.0, [178.0, 24.0, 43.0]),
    ];
    let t = if t.is_nan() { 0.0 } else { t.clamp(-1.0, 1.0) };
    let i = STOPS.windows(2).position(|w| t <= w[1].0).unwrap_or(3);
    let ((t0, a), (t1, b)) = (STOPS[i], STOPS[i + 1]);
    let f = (t - t0) / (t1 - t0);
    let c = |k: usize| (a[k] + f * (b[k] - a[k])).round() as u8;
    RGBColor(c(0), c(1), c(2))
}

pub(super) fn font(size: f64) -> TextStyle<'static> {
    TextStyle::from(FontDesc::new(
        FontFamily::Name(FONT_FAMILY),
        size,
        FontStyle::Normal,
    ))
}

static FONT_BYTES: &[u8] = include_bytes!("../../assets/DejaVuSans.ttf");
static FONT_ONCE: Once = Once::new();
static FONT_OK: AtomicBool = AtomicBool::new(false);

/// Registers the embedded font with plotters (once per process); false if it could not be parsed.
pub(super) fn font_registered() -> bool {
    FONT_ONCE.call_once(|| {
        let ok = register_font(FONT_FAMILY, FontStyle::Normal, FONT_BYTES).is_ok();
        FONT_OK.store(ok, Ordering::SeqCst);
    });
    FONT_OK.load(Ordering::SeqCst)
}

pub(super) fn text_width<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    text: &str,
    size: f64,
) -> u32 {
    if text.is_empty() {
        return 0;
    }
    root.estimate_text_size(text, &font(size))
        .map(|s| s.0)
        .unwrap_or((text.chars().count() as f64 * size * 0.55) as u32)
}

/// A marker of `kind` centred on `c`.
pub(super) fn marker<'a, DB: DrawingBackend + 'a, C: Clone + 'a>(
    c: C,
    kind: usize,
    color: RGBColor,
) -> DynElement<'a, DB, C> {
    let fill = color.filled();
    let edge = WHITE.stroke_width(1);
    match kind % MARKER_KINDS {
        0 => (EmptyElement::at(c) + Circle::new((0, 0), 5, fill) + Circle::new((0, 0), 5, edge))
            .into_dyn(),
        1 => (EmptyElement::at(c)
            + Rectangle::new([(-4, -4), (4, 4)], fill)
            + Rectangle::new([(-4, -4), (4, 4)], edge))
        .into_dyn(),
        2 => (EmptyElement::at(c) + Polygon::new(vec![(0, -6), (6, 4), (-6, 4)], fill)).into_dyn(),
        _ => (EmptyElement::at(c) + Polygon::new(vec![(0, -6), (6, 0), (0, 6), (-6, 0)], fill))
            .into_dyn(),
    }
}

/// The markers of [`marker`] at data points (concrete element types: plotters' series need
/// elements that live as long as the backend).
pub(super) fn draw_markers<DB: DrawingBackend>(
    chart: &mut ChartContext<DB, Cartesian2d<Scale, Scale>>,
    points: &[(f64, f64)],
    kind: usize,
    color: RGBColor,
) -> DrawResult<(), DB> {
    let fill = color.filled();
    let edge = WHITE.stroke_width(1);
    let at = points.iter().copied();
    match kind % MARKER_KINDS {
        0 => {
            chart.draw_series(at.map(|p| {
                EmptyElement::at(p) + Circle::new((0, 0), 5, fill) + Circle::new((0, 0), 5, edge)
            }))?;
        }
        1 => {
            chart.draw_series(at.map(|p| {
                EmptyElement::at(p)
                    + Rectangle::new([(-4, -4), (4, 4)], fill)
                    + Rectangle::new([(-4, -4), (4, 4)], edge)
            }))?;
        }
        2 => {
            chart.draw_series(at.map(|p| {
                EmptyElement::at(p) + Polygon::new(vec![(0, -6), (6, 4), (-6, 4)], fill)
            }))?;
        }
        _ => {
            chart.draw_series(at.map(|p| {
                EmptyElement::at(p) + Polygon::new(vec![(0, -6), (6, 0), (0, 6), (-6, 0)], fill)
            }))?;
        }
    }
    Ok(())
}

/// The two-tone iso-line style: a wide dark line under a narrow light one.
pub(super) fn contour_styles() -> (ShapeStyle, ShapeStyle) {
    (BLACK.stroke_width(6), WHITE.stroke_width(2))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn diverging_is_blue_white_red() {
        assert_eq!(diverging(-1.0), RGBColor(33, 102, 172));
        assert_eq!(diverging(0.0), RGBColor(247, 247, 247));
        assert_eq!(diverging(1.0), RGBColor(178, 24, 43));
        assert_eq!(diverging(-0.25), RGBColor(175, 208, 227));
        assert_eq!(diverging(7.0), diverging(1.0));
        assert_eq!(diverging(f64::NAN), diverging(0.0));
    }

    #[test]
    fn viridis_ends() {
        assert_eq!(viridis(0.0), RGBColor(68, 1, 84));
        // plotters' table ends one step brighter in red and green than matplotlib's
        // (0.993, 0.906, 0.144), which rounds to (253, 231, 37).
        assert_eq!(viridis(1.0), RGBColor(254, 232, 37));
        assert_eq!(viridis(-0.5), viridis(0.0));
        assert_eq!(viridis(1.5), viridis(1.0));
        assert_eq!(viridis(f64::NAN), RGBColor(68, 1, 84));
    }
}
