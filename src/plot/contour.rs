//! Iso-lines of a gridded map by marching squares, in data coordinates.

use std::collections::HashMap;

/// The iso-line `z = level` of the grid `z[iy][ix]` over `x` × `y` by marching squares, as
/// segments in data coordinates.
///
/// Crossing points are interpolated linearly along the cell edges in each axis' own scale
/// (in ln x on a log x axis, ln y on a log y axis). A node counts as above the level when
/// `z >= level`; saddle cells are resolved with the mean of their four corners. Cells with a
/// non-finite corner, or a non-positive coordinate on a log axis, are skipped; zero-length
/// segments are left out. Shapes that do not match (`z.len() != y.len()` or a row with
/// `len() != x.len()`) give no segments; [`heatmap`](super::heatmap()) checks them and reports the mismatch.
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
pub(super) fn chain_segments(segments: &[[(f64, f64); 2]]) -> Vec<Polyline> {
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

pub(super) type Polyline = Vec<(f64, f64)>;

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
}
