//! Pictures from computed data: heat maps with an iso-line, curves, and grouped bars with
//! confidence intervals, drawn with `plotters`.
//!
//! The figures only know plain numbers and strings; they do not look at scenarios or results.
//! Two entries read a file: [`plot_csv`], a `simulate` CSV, with the units of the parameters
//! and metrics it names, and [`plot_trace`], a `simulate --trace` file (time histories and
//! their spectra).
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
//! Errors: inconsistent or unusable data gives [`Error::input`](crate::Error::input) naming
//! what is wrong; a failed write gives [`Error::io`](crate::Error::io) naming the file.
//!
//! Files: `scale.rs` (axis ranges and ticks), `style.rs` (sizes, colours, fonts, markers),
//! `render.rs` (writing a figure to PNG and SVG), `legend.rs` and `frame.rs` (the furniture
//! every figure shares), `contour.rs` (iso-lines), and one file per kind of figure:
//! `heatmap.rs`, `lines.rs`, `bars.rs`, and `trace.rs` (time histories and spectra).

mod bars;
mod contour;
mod frame;
mod heatmap;
mod legend;
mod lines;
mod render;
mod scale;
mod style;
#[cfg(test)]
mod tests;
mod trace;

pub use bars::{index_bars, IndexGroup};
pub use contour::contour_segments;
pub use heatmap::{heatmap, heatmap_hatched};
pub use lines::{curves, lines, lines_with_bands, plot_csv, Bands};
pub use trace::plot_trace;

/// A CSV file opened for a figure: its reader, its header and its name as shown in messages.
pub(crate) fn open_table(
    path: &std::path::Path,
    what: &str,
) -> Result<(csv::Reader<std::fs::File>, csv::StringRecord, String), crate::error::Error> {
    let shown = path.display().to_string();
    let mut reader = csv::Reader::from_reader(crate::error::open_input(path, what)?);
    let headers = reader
        .headers()
        .map_err(|e| crate::error::Error::input(format!("{shown}: {e}")))?
        .clone();
    Ok((reader, headers, shown))
}

/// The index of column `name` of a table's header, or an error that names the file, suggests
/// the nearest name and lists the columns after `listing`.
pub(crate) fn column(
    headers: &csv::StringRecord,
    shown: &str,
    name: &str,
    listing: &str,
) -> Result<usize, crate::error::Error> {
    headers.iter().position(|h| h == name).ok_or_else(|| {
        let hint = crate::params::suggest(name, headers.iter())
            .map(|s| format!(" (did you mean `{s}`?)"))
            .unwrap_or_default();
        crate::error::Error::input(format!(
            "{shown}: no column `{name}`{hint}; {listing}: {}",
            headers.iter().collect::<Vec<_>>().join(", ")
        ))
    })
}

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
