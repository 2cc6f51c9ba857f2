//! Writing a figure: the [`Figure`] trait and the `<stem>.png` + `<stem>.svg` pair.

use std::path::{Path, PathBuf};

use plotters::coord::Shift;
use plotters::prelude::*;

use super::style::{font_registered, HEIGHT, WIDTH};
use crate::error::Error;

pub(super) type DrawResult<T, DB> =
    Result<T, DrawingAreaErrorKind<<DB as DrawingBackend>::ErrorType>>;

/// A picture that can be drawn on any plotters backend.
pub(super) trait Figure {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<(), DB>;
}

fn output_paths(stem: &Path) -> Result<(PathBuf, PathBuf), Error> {
    if stem.as_os_str().is_empty()
        || stem.file_name().is_none()
        || stem
            .as_os_str()
            .to_string_lossy()
            .ends_with(std::path::MAIN_SEPARATOR)
    {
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

/// Draws `fig` into `<stem>.png` and `<stem>.svg`: each drawn into a temporary file beside
/// its target and renamed onto it, after the output rule's checks
/// ([`crate::run::output::guard::claim`]: never an input, never through a link, an earlier
/// file only with `--force`).
pub(super) fn render<F: Figure>(stem: &Path, fig: &F) -> Result<(), Error> {
    let (png, svg) = output_paths(stem)?;
    for path in [&png, &svg] {
        check_picture_path(path)?;
    }
    if !font_registered() {
        return Err(Error::io(&png, "the embedded font could not be loaded"));
    }
    let png_out = crate::run::output::OutputFile::create(&png, "picture")?;
    let svg_out = crate::run::output::OutputFile::create(&svg, "picture")?;
    let temp = |o: &crate::run::output::OutputFile, p: &Path| {
        o.temp_path()
            .map(Path::to_path_buf)
            .ok_or_else(|| Error::input(format!("picture {}: is not a regular file", p.display())))
    };
    let (png_temp, svg_temp) = (temp(&png_out, &png)?, temp(&svg_out, &svg)?);
    {
        let root = BitMapBackend::new(&png_temp, (WIDTH, HEIGHT)).into_drawing_area();
        fig.draw(&root).map_err(|e| Error::io(&png, e))?;
        root.present().map_err(|e| Error::io(&png, e))?;
    }
    {
        let root = SVGBackend::new(&svg_temp, (WIDTH, HEIGHT)).into_drawing_area();
        fig.draw(&root).map_err(|e| Error::io(&svg, e))?;
        root.present().map_err(|e| Error::io(&svg, e))?;
    }
    png_out.commit()?;
    svg_out.commit()
}

/// A picture is written to a regular file in a folder that exists: anything else is refused
/// (exit 2) before drawing, with the reason, instead of the drawing library's internal error.
fn check_picture_path(path: &Path) -> Result<(), Error> {
    let refuse = |why: &str| Error::input(format!("picture {}: {why}", path.display()));
    match std::fs::metadata(path) {
        Ok(m) if m.is_dir() => return Err(refuse("is a folder")),
        Ok(m) if !m.is_file() => {
            return Err(refuse(
                "is not a regular file; pictures are written to files",
            ))
        }
        _ => {}
    }
    let parent = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    match std::fs::metadata(parent) {
        Ok(m) if m.is_dir() => {}
        Ok(_) => return Err(refuse(&format!("{} is not a folder", parent.display()))),
        Err(e) => return Err(refuse(&format!("its folder {}: {e}", parent.display()))),
    }
    // Whether the folder takes files is found when the temporary file is made there.
    Ok(())
}
