//! Pictures from computed data: heat maps with an iso-line, curves, and grouped bars with
//! confidence intervals, drawn with `plotters`.
//!
//! The module only knows plain numbers and strings; it does not look at scenarios or results.
//!
//! Output convention: every drawing function takes an output *stem*, a path without extension,
//! and writes the same picture twice, `<stem>.png` (900×650 px bitmap) and `<stem>.svg`
//! (vector, same layout). The extensions are appended to the stem as given (`out/map` gives
//! `out/map.png` and `out/map.svg`; `out/map.v2` gives `out/map.v2.png`); a stem that already
//! ends in `.png` or `.svg` is refused as bad input so that `map.png.png` can not happen. The
//! folder must exist.
//!
//! Text is drawn with DejaVu Sans embedded in the binary (`assets/DejaVuSans.ttf`, licence in
//! `assets/DejaVuSans.LICENSE`), so the bitmaps do not depend on fonts installed on the
//! machine. The SVG files name the family `sans-serif` and leave the glyphs to the viewer.
//!
//! Errors: inconsistent or unusable data gives [`Error::input`] naming what is wrong; a failed
//! write gives [`Error::io`] naming the file.

use std::collections::HashMap;
use std::ops::Range;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Once;

use plotters::coord::ranged1d::{
    KeyPointHint, KeyPointWeight, NoDefaultFormatting, ValueFormatter,
};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::register_font;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use crate::error::Error;

/// One axis of a picture.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Axis {
    /// Axis title including the unit, e.g. `"actuator_volume [m³]"`.
    pub label: String,
    /// Logarithmic (base 10) axis; every value on it must then be positive.
    pub log: bool,
}

impl Axis {
    /// A linear axis.
    pub fn linear(label: impl Into<String>) -> Axis {
        Axis {
            label: label.into(),
            log: false,
        }
    }
    /// A logarithmic (base 10) axis.
    pub fn log(label: impl Into<String>) -> Axis {
        Axis {
            label: label.into(),
            log: true,
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Look

const WIDTH: u32 = 900;
const HEIGHT: u32 = 650;
const FONT_FAMILY: &str = "sans-serif";
/// Font sizes in plotters units: the pixel height of a line of DejaVu Sans in the PNG (the em
/// is 0.86 of it, so tick labels at 20 have a 17 px em); the SVG writes `font-size` = size / 1.24
/// (16 px for the tick labels).
const TITLE_SIZE: f64 = 27.0;
const DESC_SIZE: f64 = 23.0;
const TICK_SIZE: f64 = 20.0;
const LEGEND_SIZE: f64 = 20.0;
const TICK_MARK: i32 = 6;
const MINOR_TICK_MARK: i32 = 3;
/// Cells without a finite value.
const NO_VALUE_GREY: RGBColor = RGBColor(150, 150, 150);
const FRAME: RGBColor = RGBColor(40, 40, 40);
/// Tableau 10: distinct, colour-blind tolerant series colours.
const PALETTE: [RGBColor; 10] = [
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

/// Viridis (matplotlib's default map) sampled at t = 0, 0.1, …, 1.
const VIRIDIS: [(u8, u8, u8); 11] = [
    (68, 1, 84),
    (72, 37, 118),
    (65, 68, 135),
    (53, 96, 141),
    (42, 120, 142),
    (33, 144, 140),
    (34, 168, 132),
    (67, 191, 113),
    (122, 209, 81),
    (187, 223, 39),
    (253, 231, 37),
];

/// Viridis colour at `t` in [0, 1] (clamped), linear between the table entries.
fn viridis(t: f64) -> RGBColor {
    let t = if t.is_nan() { 0.0 } else { t.clamp(0.0, 1.0) };
    let s = t * (VIRIDIS.len() - 1) as f64;
    let i = (s.floor() as usize).min(VIRIDIS.len() - 2);
    let f = s - i as f64;
    let (a, b) = (VIRIDIS[i], VIRIDIS[i + 1]);
    let mix = |p: u8, q: u8| (p as f64 + f * (q as f64 - p as f64)).round() as u8;
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

fn font(size: f64) -> TextStyle<'static> {
    TextStyle::from(FontDesc::new(
        FontFamily::Name(FONT_FAMILY),
        size,
        FontStyle::Normal,
    ))
}

static FONT_BYTES: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");
static FONT_ONCE: Once = Once::new();
static FONT_OK: AtomicBool = AtomicBool::new(false);

/// Registers the embedded font with plotters (once per process); false if it could not be parsed.
fn font_registered() -> bool {
    FONT_ONCE.call_once(|| {
        let ok = register_font(FONT_FAMILY, FontStyle::Normal, FONT_BYTES).is_ok();
        FONT_OK.store(ok, Ordering::SeqCst);
    });
    FONT_OK.load(Ordering::SeqCst)
}

// ---------------------------------------------------------------------------------------------
// Output

type DrawResult<T, DB> = Result<T, DrawingAreaErrorKind<<DB as DrawingBackend>::ErrorType>>;

/// A picture that can be drawn on any plotters backend.
trait Figure {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<(), DB>;
}

fn output_paths(stem: &Path) -> Result<(PathBuf, PathBuf), Error> {
    if stem.as_os_str().is_empty() || stem.file_name().is_none() {
        return Err(Error::input(format!(
            "picture output \"{}\" must name a file stem (e.g. out/map, giving out/map.png and out/map.svg)",
            stem.display()
        )));
    }
    if let Some(ext) = stem.extension().and_then(|e| e.to_str()) {
        if ext.eq_ignore_ascii_case("png") || ext.eq_ignore_ascii_case("svg") {
            return Err(Error::input(format!(
                "picture output \"{}\" must be given without extension: .png and .svg are appended",
                stem.display()
            )));
        }
    }
    let with = |ext: &str| {
        let mut s = stem.as_os_str().to_owned();
        s.push(ext);
        PathBuf::from(s)
    };
    Ok((with(".png"), with(".svg")))
}

/// Draws `fig` into `<stem>.png` and `<stem>.svg`.
fn render<F: Figure>(stem: &Path, fig: &F) -> Result<(), Error> {
    let (png, svg) = output_paths(stem)?;
    if !font_registered() {
        return Err(Error::io(&png, "the embedded font could not be loaded"));
    }
    {
        let root = BitMapBackend::new(&png, (WIDTH, HEIGHT)).into_drawing_area();
        fig.draw(&root).map_err(|e| Error::io(&png, e))?;
        root.present().map_err(|e| Error::io(&png, e))?;
    }
    {
        let root = SVGBackend::new(&svg, (WIDTH, HEIGHT)).into_drawing_area();
        fig.draw(&root).map_err(|e| Error::io(&svg, e))?;
        root.present().map_err(|e| Error::io(&svg, e))?;
    }
    Ok(())
}

// ---------------------------------------------------------------------------------------------
// Axis scales: one plotters coordinate type for linear, logarithmic and categorical axes, with
// its own tick choice (plotters' log axis gives no ticks on ranges under a decade).

#[derive(Clone, Debug)]
struct Scale {
    lo: f64,
    hi: f64,
    log: bool,
    /// Labelled ticks.
    ticks: Vec<(f64, String)>,
    /// Unlabelled ticks (grid lines, short tick marks).
    minor: Vec<f64>,
}

impl Scale {
    /// A numeric axis over [lo, hi] (lo < hi, both positive when `log`), about `target` ticks.
    fn numeric(lo: f64, hi: f64, log: bool, target: usize) -> Scale {
        let (ticks, minor) = if log {
            log_ticks(lo, hi, target)
        } else {
            linear_ticks(lo, hi, target)
        };
        Scale {
            lo,
            hi,
            log,
            ticks,
            minor,
        }
    }

    /// Categories 0..n, one unlabelled tick at the centre of each (labels are drawn separately).
    fn categories(n: usize) -> Scale {
        Scale {
            lo: 0.0,
            hi: n as f64,
            log: false,
            ticks: (0..n).map(|i| (i as f64 + 0.5, String::new())).collect(),
            minor: Vec::new(),
        }
    }

    fn fwd(&self, v: f64) -> f64 {
        if self.log {
            v.ln()
        } else {
            v
        }
    }

    /// Position of `v` as a fraction of the axis (0 at `lo`, 1 at `hi`).
    fn fraction(&self, v: f64) -> f64 {
        let (a, b) = (self.fwd(self.lo), self.fwd(self.hi));
        let t = (self.fwd(v) - a) / (b - a);
        if t.is_nan() {
            0.0
        } else {
            t.clamp(-2.0, 3.0)
        }
    }

    fn label_of(&self, v: f64) -> String {
        self.ticks
            .iter()
            .min_by(|a, b| {
                (a.0 - v)
                    .abs()
                    .partial_cmp(&(b.0 - v).abs())
                    .unwrap_or(std::cmp::Ordering::Equal)
            })
            .map(|t| t.1.clone())
            .unwrap_or_default()
    }

    fn widest_label(&self, root_measure: impl Fn(&str) -> u32) -> u32 {
        self.ticks
            .iter()
            .map(|t| root_measure(&t.1))
            .max()
            .unwrap_or(0)
    }
}

impl Ranged for Scale {
    type FormatOption = NoDefaultFormatting;
    type ValueType = f64;

    fn map(&self, value: &f64, limit: (i32, i32)) -> i32 {
        let t = self.fraction(*value);
        limit.0 + ((limit.1 - limit.0) as f64 * t).round() as i32
    }

    fn key_points<Hint: KeyPointHint>(&self, hint: Hint) -> Vec<f64> {
        if hint.max_num_points() == 0 {
            return Vec::new();
        }
        let mut points: Vec<f64> = self.ticks.iter().map(|t| t.0).collect();
        if let KeyPointWeight::Any = hint.weight() {
            points.extend(self.minor.iter().copied());
        }
        points
    }

    fn range(&self) -> Range<f64> {
        self.lo..self.hi
    }
}

impl ValueFormatter<f64> for Scale {
    fn format_ext(&self, value: &f64) -> String {
        self.label_of(*value)
    }
}

fn superscript(n: i32) -> String {
    n.to_string()
        .chars()
        .map(|c| match c {
            '-' => '⁻',
            '0' => '⁰',
            '1' => '¹',
            '2' => '²',
            '3' => '³',
            '4' => '⁴',
            '5' => '⁵',
            '6' => '⁶',
            '7' => '⁷',
            '8' => '⁸',
            _ => '⁹',
        })
        .collect()
}

/// Fixed-point text for `v` with `decimals` digits, without a "-0".
fn fixed(v: f64, decimals: usize) -> String {
    let s = format!("{v:.decimals$}");
    if s.trim_start_matches('-')
        .chars()
        .all(|c| c == '0' || c == '.')
    {
        s.trim_start_matches('-').to_string()
    } else {
        s
    }
}

/// Fewest decimals (≤ 12) that write multiples of `step` exactly.
fn decimals_for(step: f64) -> usize {
    (0..=12)
        .find(|&d| {
            let scaled = step * 10f64.powi(d as i32);
            (scaled - scaled.round()).abs() < 1e-6 * scaled.abs().max(1.0)
        })
        .unwrap_or(12)
}

/// Nice step (1, 2, 2.5 or 5 × 10^k) of about `span / target`.
fn nice_step(span: f64, target: usize) -> f64 {
    let raw = span / target.max(1) as f64;
    let mag = 10f64.powf(raw.log10().floor());
    [1.0, 2.0, 2.5, 5.0, 10.0]
        .iter()
        .map(|m| m * mag)
        .find(|s| *s >= raw * (1.0 - 1e-9))
        .unwrap_or(10.0 * mag)
}

fn linear_ticks(lo: f64, hi: f64, target: usize) -> (Vec<(f64, String)>, Vec<f64>) {
    let step = nice_step(hi - lo, target);
    let k0 = (lo / step - 1e-9).ceil() as i64;
    let k1 = (hi / step + 1e-9).floor() as i64;
    let values: Vec<f64> = (k0..=k1).map(|k| k as f64 * step).collect();
    let biggest = values.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let labels: Vec<String> = if biggest >= 1e5 || (biggest > 0.0 && biggest < 1e-3) {
        let e = biggest.log10().floor() as i32;
        let scale = 10f64.powi(e);
        let d = decimals_for(step / scale);
        values
            .iter()
            .map(|&v| {
                if v.abs() < step * 1e-6 {
                    "0".to_string()
                } else {
                    format!("{}×10{}", fixed(v / scale, d), superscript(e))
                }
            })
            .collect()
    } else {
        let d = decimals_for(step);
        values.iter().map(|&v| fixed(v, d)).collect()
    };
    let sub = if (step / 10f64.powf(step.log10().floor()) - 2.0).abs() < 1e-9 {
        4
    } else {
        5
    };
    let minor_step = step / sub as f64;
    let m0 = (lo / minor_step - 1e-9).ceil() as i64;
    let m1 = (hi / minor_step + 1e-9).floor() as i64;
    let minor = (m0..=m1)
        .filter(|m| m.rem_euclid(sub) != 0)
        .map(|m| m as f64 * minor_step)
        .collect();
    (values.into_iter().zip(labels).collect(), minor)
}

/// Label of a tick m × 10^k on a log axis.
fn log_label(m: u32, k: i32) -> String {
    if (-3..=4).contains(&k) {
        fixed(m as f64 * 10f64.powi(k), (-k).max(0) as usize)
    } else if m == 1 {
        format!("10{}", superscript(k))
    } else {
        format!("{m}×10{}", superscript(k))
    }
}

fn log_ticks(lo: f64, hi: f64, target: usize) -> (Vec<(f64, String)>, Vec<f64>) {
    let k0 = lo.log10().floor() as i32 - 1;
    let k1 = hi.log10().ceil() as i32 + 1;
    let inside = |v: f64| v >= lo * (1.0 - 1e-9) && v <= hi * (1.0 + 1e-9);
    let pick = |mantissas: &[u32]| -> Vec<(u32, i32)> {
        (k0..=k1)
            .flat_map(|k| mantissas.iter().map(move |&m| (m, k)))
            .filter(|&(m, k)| inside(m as f64 * 10f64.powi(k)))
            .collect()
    };
    let all: Vec<(u32, i32)> = pick(&[1, 2, 3, 4, 5, 6, 7, 8, 9]);
    let value = |(m, k): (u32, i32)| m as f64 * 10f64.powi(k);
    let as_ticks = |set: &[(u32, i32)]| -> Vec<(f64, String)> {
        set.iter()
            .map(|&(m, k)| (value((m, k)), log_label(m, k)))
            .collect()
    };
    let minor_except = |major: &[(u32, i32)]| -> Vec<f64> {
        all.iter()
            .filter(|p| !major.contains(p))
            .map(|&p| value(p))
            .collect()
    };

    let decades = pick(&[1]);
    if decades.len() >= 3 {
        // Powers of ten, thinned to about `target + 2` labels.
        let stride = decades.len().div_ceil(target + 2).max(1);
        let major: Vec<(u32, i32)> = decades
            .iter()
            .copied()
            .filter(|&(_, k)| k.rem_euclid(stride as i32) == 0)
            .collect();
        let minor = if stride == 1 {
            minor_except(&major)
        } else {
            decades
                .iter()
                .filter(|p| !major.contains(p))
                .map(|&p| value(p))
                .collect()
        };
        return (as_ticks(&major), minor);
    }
    // Two decades or less: 1-2-5 or 1-3 sequences when they give enough but not too many
    // labels, else the powers of ten alone.
    for mantissas in [&[1, 2, 5][..], &[1, 3][..]] {
        let major = pick(mantissas);
        if major.len() >= 3 && major.len() <= target {
            return (as_ticks(&major), minor_except(&major));
        }
    }
    if decades.len() == 2 {
        return (as_ticks(&decades), minor_except(&decades));
    }
    if all.len() >= 3 && all.len() <= 8 {
        return (as_ticks(&all), Vec::new());
    }
    // Less than a factor of about 3: linear ticks placed on the log axis.
    linear_ticks(lo, hi, target.min(5))
}

/// Axis range around the finite values `vals`, padded by `pad` of the span (in log space on log
/// axes); a single value gets a span around it.
fn padded_range(vals: impl Iterator<Item = f64>, log: bool, pad: f64) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in vals.filter(|v| v.is_finite()) {
        let u = if log { v.ln() } else { v };
        lo = lo.min(u);
        hi = hi.max(u);
    }
    if lo > hi {
        // No finite value (callers check for at least one).
        (lo, hi) = (0.0, 1.0);
    }
    if hi - lo <= f64::EPSILON * lo.abs().max(hi.abs()).max(1e-300) {
        let half = if log {
            2f64.ln()
        } else if lo == 0.0 {
            1.0
        } else {
            0.1 * lo.abs()
        };
        (lo, hi) = (lo - half, hi + half);
    } else {
        let p = pad * (hi - lo);
        (lo, hi) = (lo - p, hi + p);
    }
    if log {
        (lo.exp(), hi.exp())
    } else {
        (lo, hi)
    }
}

// ---------------------------------------------------------------------------------------------
// Shared drawing pieces

#[derive(Clone, Copy)]
enum Swatch {
    /// Line with marker kind.
    Line(RGBColor, usize),
    /// Filled box.
    Patch(RGBColor),
    /// The heat map's iso-line.
    Contour,
}

const SWATCH_W: i32 = 34;
const LEGEND_ROW: i32 = 28;

/// A marker of `kind` centred on `c`.
fn marker<'a, DB: DrawingBackend + 'a, C: Clone + 'a>(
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
fn draw_markers<DB: DrawingBackend>(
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
fn contour_styles() -> (ShapeStyle, ShapeStyle) {
    (BLACK.stroke_width(6), WHITE.stroke_width(2))
}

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
    }
    Ok(())
}

fn text_width<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, text: &str, size: f64) -> u32 {
    if text.is_empty() {
        return 0;
    }
    root.estimate_text_size(text, &font(size))
        .map(|s| s.0)
        .unwrap_or((text.chars().count() as f64 * size * 0.55) as u32)
}

/// Draws the title and a legend strip (wrapped in rows, centred) at the top of `root`; returns
/// the height used.
fn draw_head<DB: DrawingBackend>(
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

/// Width of a left (or right) label area holding tick labels and a rotated axis title.
fn y_label_area<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, scale: &Scale) -> u32 {
    let widest = scale.widest_label(|s| text_width(root, s, TICK_SIZE));
    widest + 2 * TICK_MARK as u32 + 14 + DESC_SIZE as u32 + 4
}

const X_LABEL_AREA: u32 = 2 * TICK_MARK as u32 + TICK_SIZE as u32 + 12 + DESC_SIZE as u32 + 6;

/// Frame around the plotting area and short unlabelled ticks at the minor tick values of log
/// axes.
fn frame_and_minor_ticks<DB: DrawingBackend>(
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

// ---------------------------------------------------------------------------------------------
// Heat map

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

/// The iso-line `z = level` of the grid `z[iy][ix]` over `x` × `y` by marching squares, as
/// segments in data coordinates.
///
/// Crossing points are interpolated linearly along the cell edges in each axis' own scale
/// (in ln x on a log x axis, ln y on a log y axis). A node counts as above the level when
/// `z >= level`; saddle cells are resolved with the mean of their four corners. Cells with a
/// non-finite corner, or a non-positive coordinate on a log axis, are skipped; zero-length
/// segments are left out. Shapes that do not match (`z.len() != y.len()` or a row with
/// `len() != x.len()`) give no segments; [`heatmap`] checks them and reports the mismatch.
///
/// A crossing on an edge shared by two cells is computed once from the same two nodes, so
/// the segments of a line meet at bit-identical points.
pub fn contour_segments(
    x: &[f64],
    y: &[f64],
    z: &[Vec<f64>],
    level: f64,
    log_x: bool,
    log_y: bool,
) -> Vec<[(f64, f64); 2]> {
    let mut out = Vec::new();
    if z.len() != y.len() || z.iter().any(|row| row.len() != x.len()) || !level.is_finite() {
        return out;
    }
    let usable = |v: f64, log: bool| v.is_finite() && (!log || v > 0.0);
    // Point between a (t = 0) and b (t = 1) on an axis.
    let lerp = |a: f64, b: f64, t: f64, log: bool| {
        if t <= 0.0 {
            a
        } else if t >= 1.0 {
            b
        } else if log {
            (a.ln() + t * (b.ln() - a.ln())).exp()
        } else {
            a + t * (b - a)
        }
    };
    for iy in 0..y.len().saturating_sub(1) {
        let (y0, y1) = (y[iy], y[iy + 1]);
        if !usable(y0, log_y) || !usable(y1, log_y) {
            continue;
        }
        for ix in 0..x.len().saturating_sub(1) {
            let (x0, x1) = (x[ix], x[ix + 1]);
            if !usable(x0, log_x) || !usable(x1, log_x) {
                continue;
            }
            // Corners counter-clockwise from (ix, iy).
            let c = [z[iy][ix], z[iy][ix + 1], z[iy + 1][ix + 1], z[iy + 1][ix]];
            if c.iter().any(|v| !v.is_finite()) {
                continue;
            }
            let above = |v: f64| v >= level;
            let case = (above(c[0]) as u8)
                | (above(c[1]) as u8) << 1
                | (above(c[2]) as u8) << 2
                | (above(c[3]) as u8) << 3;
            // Crossing on an edge, always interpolated from the lower-index node.
            let t = |za: f64, zb: f64| (level - za) / (zb - za);
            let edge = |e: u8| -> (f64, f64) {
                match e {
                    0 => (lerp(x0, x1, t(c[0], c[1]), log_x), y0), // bottom
                    1 => (x1, lerp(y0, y1, t(c[1], c[2]), log_y)), // right
                    2 => (lerp(x0, x1, t(c[3], c[2]), log_x), y1), // top
                    _ => (x0, lerp(y0, y1, t(c[0], c[3]), log_y)), // left
                }
            };
            let centre_above = above(0.25 * (c[0] + c[1] + c[2] + c[3]));
            let pairs: &[(u8, u8)] = match case {
                0 | 15 => &[],
                1 | 14 => &[(3, 0)],
                2 | 13 => &[(0, 1)],
                3 | 12 => &[(3, 1)],
                4 | 11 => &[(1, 2)],
                6 | 9 => &[(0, 2)],
                7 | 8 => &[(2, 3)],
                5 => {
                    if centre_above {
                        &[(0, 1), (2, 3)]
                    } else {
                        &[(3, 0), (1, 2)]
                    }
                }
                _ => {
                    // 10
                    if centre_above {
                        &[(3, 0), (1, 2)]
                    } else {
                        &[(0, 1), (2, 3)]
                    }
                }
            };
            for &(a, b) in pairs {
                let (p, q) = (edge(a), edge(b));
                if p != q {
                    out.push([p, q]);
                }
            }
        }
    }
    out
}

/// Joins segments that share end points into polylines.
fn chain_segments(segments: &[[(f64, f64); 2]]) -> Vec<Polyline> {
    let key = |p: (f64, f64)| (p.0.to_bits(), p.1.to_bits());
    let mut at: HashMap<(u64, u64), Vec<usize>> = HashMap::new();
    for (i, s) in segments.iter().enumerate() {
        at.entry(key(s[0])).or_default().push(i);
        at.entry(key(s[1])).or_default().push(i);
    }
    let mut used = vec![false; segments.len()];
    let mut lines = Vec::new();
    let next = |p: (f64, f64), used: &mut Vec<bool>| -> Option<(f64, f64)> {
        let i = *at.get(&key(p))?.iter().find(|&&i| !used[i])?;
        used[i] = true;
        let s = segments[i];
        Some(if key(s[0]) == key(p) { s[1] } else { s[0] })
    };
    for i in 0..segments.len() {
        if used[i] {
            continue;
        }
        used[i] = true;
        let mut line = vec![segments[i][0], segments[i][1]];
        while let Some(p) = next(*line.last().expect("non-empty"), &mut used) {
            line.push(p);
        }
        let mut back = Vec::new();
        while let Some(p) = next(*back.last().unwrap_or(&line[0]), &mut used) {
            back.push(p);
        }
        back.reverse();
        back.extend(line);
        lines.push(back);
    }
    lines
}

type Polyline = Vec<(f64, f64)>;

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
}

/// Heat map of `z[iy][ix]` over the grid `x` × `y` with a colour bar, written to
/// `<out_stem>.png` and `<out_stem>.svg`.
///
/// Cells are centred on the grid nodes, their edges halfway between neighbouring nodes
/// (geometric midpoints on log axes). The colours follow viridis from the smallest to the
/// largest finite z; non-finite z (NaN: not computed, failed) is drawn grey and listed in the
/// legend. `x` and `y` must be finite and strictly monotonic (increasing or decreasing), and
/// positive on log axes; at least one z must be finite. With `contour_level = Some(c)` the
/// iso-line z = c ([`contour_segments`]) is drawn as a black-edged white line, marked on the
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
    let (z_lo, z_hi) = {
        let lo = finite().fold(f64::INFINITY, f64::min);
        let hi = finite().fold(f64::NEG_INFINITY, f64::max);
        if hi > lo {
            (lo, hi)
        } else {
            padded_range([lo].into_iter(), false, 0.0)
        }
    };
    let contour = contour_level.map(|c| {
        let segs = contour_segments(x, y, z, c, x_axis.log, y_axis.log);
        (c, chain_segments(&segs))
    });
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
    };
    render(out_stem, &fig)
}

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
                viridis((v - z_lo) / (z_hi - z_lo))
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
                viridis((i as f64 + 0.5) / steps as f64).filled(),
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

// ---------------------------------------------------------------------------------------------
// Curves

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

// ---------------------------------------------------------------------------------------------
// Grouped bars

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

// ---------------------------------------------------------------------------------------------

#[cfg(test)]
mod tests {
    use super::*;

    fn linspace(a: f64, b: f64, n: usize) -> Vec<f64> {
        (0..n)
            .map(|i| a + (b - a) * i as f64 / (n - 1) as f64)
            .collect()
    }

    fn geomspace(a: f64, b: f64, n: usize) -> Vec<f64> {
        linspace(a.ln(), b.ln(), n)
            .into_iter()
            .map(f64::exp)
            .collect()
    }

    /// A fresh folder for one test's pictures.
    fn out_dir(test: &str) -> PathBuf {
        let d =
            std::env::temp_dir().join(format!("frictionmap-plot-{}-{test}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    fn check_files(stem: &Path, texts: &[&str]) {
        let png = std::fs::read(stem.with_extension("png")).unwrap();
        assert!(png.len() > 1000, "PNG too small: {} bytes", png.len());
        assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
        let svg = std::fs::read_to_string(stem.with_extension("svg")).unwrap();
        assert!(svg.starts_with("<svg"), "{}", &svg[..svg.len().min(80)]);
        for t in texts {
            assert!(svg.contains(t), "SVG lacks {t:?}");
        }
    }

    #[test]
    fn contour_of_a_plane_lies_on_the_level() {
        let x = linspace(-0.3, 1.4, 18);
        let y = linspace(-0.2, 1.3, 13);
        let z: Vec<Vec<f64>> = y
            .iter()
            .map(|&yv| x.iter().map(|&xv| xv + yv).collect())
            .collect();
        let segs = contour_segments(&x, &y, &z, 1.0, false, false);
        assert!(segs.len() > 10, "{} segments", segs.len());
        for s in &segs {
            for p in s {
                assert!((p.0 + p.1 - 1.0).abs() < 1e-12, "{p:?}");
            }
        }
        // The line crosses the whole grid: one polyline.
        assert_eq!(chain_segments(&segs).len(), 1);
    }

    #[test]
    fn contour_on_a_log_axis_is_interpolated_in_log_space() {
        let x = geomspace(0.03, 20.0, 9);
        let y = linspace(0.0, 1.0, 4);
        let z: Vec<Vec<f64>> = y
            .iter()
            .map(|_| x.iter().map(|v| v.ln()).collect())
            .collect();
        let segs = contour_segments(&x, &y, &z, 0.0, true, false);
        assert_eq!(segs.len(), 3);
        for s in &segs {
            for p in s {
                assert!((p.0 - 1.0).abs() < 1e-12, "{p:?}");
            }
        }
        // In linear interpolation the crossing would sit elsewhere.
        let lin = contour_segments(&x, &y, &z, 0.0, false, false);
        assert!((lin[0][0].0 - 1.0).abs() > 1e-3);
    }

    #[test]
    fn contour_handles_saddles_missing_cells_and_bad_shapes() {
        let x = [0.0, 1.0];
        let y = [0.0, 1.0];
        let z = vec![vec![1.0, 0.0], vec![0.0, 1.0]];
        assert_eq!(contour_segments(&x, &y, &z, 0.5, false, false).len(), 2);
        let z = vec![vec![1.0, f64::NAN], vec![0.0, 1.0]];
        assert!(contour_segments(&x, &y, &z, 0.5, false, false).is_empty());
        let z = vec![vec![1.0, 0.0]];
        assert!(contour_segments(&x, &y, &z, 0.5, false, false).is_empty());
    }

    #[test]
    fn ticks_are_round_numbers() {
        let (t, _) = linear_ticks(0.0, 1.0, 5);
        let labels: Vec<&str> = t.iter().map(|t| t.1.as_str()).collect();
        assert_eq!(labels, ["0.0", "0.2", "0.4", "0.6", "0.8", "1.0"]);
        let (t, _) = log_ticks(1e-5, 1e-2, 6);
        let labels: Vec<&str> = t.iter().map(|t| t.1.as_str()).collect();
        assert_eq!(labels, ["10⁻⁵", "10⁻⁴", "0.001", "0.01"]);
        let (t, _) = log_ticks(0.0021, 0.0089, 6);
        assert!(t.len() >= 3, "{t:?}");
        let (t, _) = linear_ticks(-2e-6, 3e-6, 5);
        assert!(t.iter().any(|t| t.1 == "1×10⁻⁶"), "{t:?}");
    }

    #[test]
    fn viridis_ends() {
        assert_eq!(viridis(0.0), RGBColor(68, 1, 84));
        assert_eq!(viridis(1.0), RGBColor(253, 231, 37));
        assert_eq!(viridis(f64::NAN), RGBColor(68, 1, 84));
    }

    fn sample_map() -> (Vec<f64>, Vec<f64>, Vec<Vec<f64>>) {
        let x = geomspace(2e-6, 5e-4, 25);
        let y = linspace(500.0, 3000.0, 20);
        let z = y
            .iter()
            .enumerate()
            .map(|(iy, &yv)| {
                x.iter()
                    .enumerate()
                    .map(|(ix, &xv)| {
                        if ix == 3 && iy == 4 {
                            f64::NAN
                        } else {
                            0.4 + 0.25 * (xv / 2e-5).ln() * (yv / 1500.0)
                        }
                    })
                    .collect()
            })
            .collect();
        (x, y, z)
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

    fn sample_indices() -> (Vec<String>, Vec<IndexGroup>) {
        let params: Vec<String> = ["body_mass", "spring_rate", "actuator_volume", "valve_gain"]
            .iter()
            .map(|s| s.to_string())
            .collect();
        let s1 = vec![0.42, 0.1, -0.02, 0.3];
        let st = vec![0.5, 0.15, 0.05, 0.38];
        let ci = |v: &[f64]| v.iter().map(|a| (a - 0.04, a + 0.05)).collect::<Vec<_>>();
        let groups = vec![
            ("S1".to_string(), s1.clone(), ci(&s1)),
            ("ST".to_string(), st.clone(), ci(&st)),
        ];
        (params, groups)
    }

    #[test]
    fn index_bars_write_png_and_svg() {
        let (params, groups) = sample_indices();
        let stem = out_dir("bars").join("sobol");
        index_bars(&stem, &params, &groups, "Sobol' index [-]", "Sensitivity").unwrap();
        check_files(&stem, &["Sobol&apos; index [-]", "actuator_volume", "ST"]);
        std::fs::remove_dir_all(stem.parent().unwrap()).unwrap();
    }

    #[test]
    fn bad_input_is_refused() {
        let d = out_dir("bad");
        let stem = d.join("bad");
        let (x, y, z) = sample_map();
        let lx = Axis::linear("x");
        let ly = Axis::linear("y");
        // Mismatched lengths.
        assert!(heatmap(&stem, &x[1..], &y, &z, &lx, &ly, "z", None, "").is_err());
        assert!(heatmap(&stem, &x, &y[1..], &z, &lx, &ly, "z", None, "").is_err());
        // Non-positive value on a log axis.
        let mut xn = x.clone();
        xn[0] = 0.0;
        let e = heatmap(&stem, &xn, &y, &z, &Axis::log("x"), &ly, "z", None, "").unwrap_err();
        assert_eq!(e.kind, crate::error::ErrorKind::Input);
        // Not monotonic, no finite z.
        let mut xs = x.clone();
        xs.swap(0, 1);
        assert!(heatmap(&stem, &xs, &y, &z, &lx, &ly, "z", None, "").is_err());
        let nan = vec![vec![f64::NAN; x.len()]; y.len()];
        assert!(heatmap(&stem, &x, &y, &nan, &lx, &ly, "z", None, "").is_err());
        // Stem with a picture extension.
        assert!(heatmap(&d.join("m.png"), &x, &y, &z, &lx, &ly, "z", None, "").is_err());

        let s = vec![("a".to_string(), vec![(1.0, 0.0), (2.0, 1.0)])];
        assert!(lines(&stem, &s, &lx, &Axis::log("y"), "").is_err());
        assert!(lines(&stem, &[], &lx, &ly, "").is_err());
        let empty = vec![("a".to_string(), vec![])];
        assert!(lines(&stem, &empty, &lx, &ly, "").is_err());
        let nan = vec![("a".to_string(), vec![(f64::NAN, 1.0)])];
        assert!(lines(&stem, &nan, &lx, &ly, "").is_err());

        let (params, mut groups) = sample_indices();
        assert!(index_bars(&stem, &params[1..], &groups, "S", "").is_err());
        groups[0].2.pop();
        assert!(index_bars(&stem, &params, &groups, "S", "").is_err());
        let (params, mut groups) = sample_indices();
        groups[1].2[0] = (0.5, 0.1);
        assert!(index_bars(&stem, &params, &groups, "S", "").is_err());
        assert!(index_bars(&stem, &[], &groups, "S", "").is_err());

        // Nothing was written.
        assert_eq!(std::fs::read_dir(&d).unwrap().count(), 0);
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn unwritable_output_is_an_io_error() {
        let (x, y, z) = sample_map();
        let stem = std::env::temp_dir()
            .join(format!("frictionmap-plot-missing-{}", std::process::id()))
            .join("no-such-dir")
            .join("map");
        let e = heatmap(
            &stem,
            &x,
            &y,
            &z,
            &Axis::log("x"),
            &Axis::linear("y"),
            "z",
            None,
            "",
        )
        .unwrap_err();
        assert_eq!(e.kind, crate::error::ErrorKind::Io);
        assert!(e.message.contains("map.png"), "{}", e.message);
    }
}
