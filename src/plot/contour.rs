//! Iso-lines of a gridded map in data coordinates: the `contour` crate's marching squares,
//! placed on the (possibly uneven or logarithmic) grid.

// The leading `::` names the crate, not this module.
use ::contour::{contour_rings, Pt};

/// A connected piece of an iso-line, in data coordinates.
pub(super) type Polyline = Vec<(f64, f64)>;

/// The iso-line `z = level` of the grid `z[iy][ix]` over `x` × `y` by marching squares, as
/// segments in data coordinates.
///
/// Crossing points are interpolated linearly along the cell edges in each axis' own scale
/// (in ln x on a log x axis, ln y on a log y axis). A node counts as above the level when
/// `z >= level`; in a saddle cell the two corners above the level are kept apart (the
/// `contour` crate's rule, from d3-contour). Cells with a non-finite corner, or a non-positive
/// coordinate on a log axis, are skipped; zero-length segments are left out. Shapes that do
/// not match (`z.len() != y.len()` or a row with `len() != x.len()`) give no segments;
/// [`heatmap`](super::heatmap()) checks them and reports the mismatch.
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
    contour_lines(x, y, z, level, log_x, log_y)
        .iter()
        .flat_map(|line| line.windows(2).map(|w| [w[0], w[1]]))
        .collect()
}

/// The iso-line of [`contour_segments`] as polylines: the segments joined where they meet.
pub(super) fn contour_lines(
    x: &[f64],
    y: &[f64],
    z: &[Vec<f64>],
    level: f64,
    log_x: bool,
    log_y: bool,
) -> Vec<Polyline> {
    let (nx, ny) = (x.len(), y.len());
    if nx < 2
        || ny < 2
        || z.len() != ny
        || z.iter().any(|row| row.len() != nx)
        || !level.is_finite()
    {
        return Vec::new();
    }
    // The crate takes the grid row-major, row iy holding z[iy][..]. It sees a NaN node as
    // below the level and draws around it; such cells are dropped below.
    let values: Vec<f64> = z.iter().flatten().copied().collect();
    let Ok(rings) = contour_rings(&values, level, nx, ny) else {
        return Vec::new();
    };

    // The crate's rings are in its own grid coordinates: node (ix, iy) sits at (ix + 0.5,
    // iy + 0.5), and each point is the midpoint of the cell edge the line crosses. It frames
    // the grid with a margin of nodes below the level, so that every line closes into a ring;
    // the parts in that margin are not part of the map and are cut off here.
    let usable = |v: f64, log: bool| v.is_finite() && (!log || v > 0.0);
    // Whether the crate's segment p–q lies in a cell of the map that can be contoured: one
    // with four finite corners and coordinates usable on their axes.
    let in_map = |p: Pt, q: Pt| {
        // The cell's lower-left node; the segment joins midpoints of that cell's edges.
        let ix = (p.x.min(q.x) - 0.5).floor();
        let iy = (p.y.min(q.y) - 0.5).floor();
        if ix < 0.0 || iy < 0.0 || ix as usize + 1 >= nx || iy as usize + 1 >= ny {
            return false;
        }
        let (ix, iy) = (ix as usize, iy as usize);
        usable(x[ix], log_x)
            && usable(x[ix + 1], log_x)
            && usable(y[iy], log_y)
            && usable(y[iy + 1], log_y)
            && [z[iy][ix], z[iy][ix + 1], z[iy + 1][ix], z[iy + 1][ix + 1]]
                .iter()
                .all(|v| v.is_finite())
    };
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
    let t = |za: f64, zb: f64| (level - za) / (zb - za);
    // The crossing on the edge whose midpoint is p, in data coordinates, always interpolated
    // from the lower-index node. The crate's own smoothing does the same interpolation, but
    // only on an evenly spaced linear grid.
    let crossing = |p: Pt| -> (f64, f64) {
        if p.x.fract() == 0.0 {
            // Between nodes (ix, iy) and (ix + 1, iy).
            let (ix, iy) = (p.x as usize - 1, (p.y - 0.5) as usize);
            let tx = t(z[iy][ix], z[iy][ix + 1]);
            (lerp(x[ix], x[ix + 1], tx, log_x), y[iy])
        } else {
            // Between nodes (ix, iy) and (ix, iy + 1).
            let (ix, iy) = ((p.x - 0.5) as usize, p.y as usize - 1);
            let ty = t(z[iy][ix], z[iy + 1][ix]);
            (x[ix], lerp(y[iy], y[iy + 1], ty, log_y))
        }
    };

    let mut lines = Vec::new();
    for ring in rings {
        let n = ring.len().saturating_sub(1);
        let keep: Vec<bool> = (0..n).map(|k| in_map(ring[k], ring[k + 1])).collect();
        // Walk a closed ring from just after a dropped segment, so that no line is cut in two
        // where the ring happens to start.
        let closed = n > 0 && ring[0] == ring[n];
        let start = match keep.iter().position(|&k| !k) {
            Some(k) if closed => k + 1,
            _ => 0,
        };
        let mut line: Polyline = Vec::new();
        for k in (0..n).map(|k| (start + k) % n) {
            if keep[k] {
                let (p, q) = (crossing(ring[k]), crossing(ring[k + 1]));
                if line.is_empty() {
                    line.push(p);
                }
                if line.last() != Some(&q) {
                    line.push(q);
                }
            } else if line.len() > 1 {
                lines.push(std::mem::take(&mut line));
            } else {
                line.clear();
            }
        }
        if line.len() > 1 {
            lines.push(line);
        }
    }
    lines
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plot::tests::{geomspace, linspace};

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
        assert_eq!(contour_lines(&x, &y, &z, 1.0, false, false).len(), 1);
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
}
