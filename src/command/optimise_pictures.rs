//! The pictures `optimise` writes into its folder: the convergence of a search and the
//! front of a multi-objective one.

use crate::error::Error;
use std::path::{Path, PathBuf};

/// `convergence.png/.svg`: the best feasible objective so far (and, before the first feasible
/// design, the least violating one's, as its own line) and each generation's median against
/// the designs evaluated, from the history. None where no generation has a value to
/// draw (no candidate had an objective).
pub(super) fn draw_convergence(
    dir: &Path,
    history: &[crate::explore::optimise::Generation],
    objective: &str,
) -> Result<Option<PathBuf>, Error> {
    // The best so far is drawn as two lines: while no design is feasible it is the least
    // violating one's objective, which may rise as the violation falls.
    let best = |feasible: bool| -> Vec<(f64, f64)> {
        history
            .iter()
            .map(|g| {
                let y = if g.best_feasible == feasible {
                    g.best
                } else {
                    f64::NAN
                };
                (g.evaluations as f64, y)
            })
            .collect()
    };
    let mut series = vec![];
    for (name, feasible) in [
        ("best feasible so far", true),
        ("least violating so far (none feasible yet)", false),
    ] {
        let line = best(feasible);
        if line.iter().any(|p| p.1.is_finite()) {
            series.push((name.to_string(), line));
        }
    }
    series.push((
        "generation median".to_string(),
        history
            .iter()
            .map(|g| (g.evaluations as f64, g.median))
            .collect(),
    ));
    if !series
        .iter()
        .flat_map(|s| &s.1)
        .any(|p| p.0.is_finite() && p.1.is_finite())
    {
        return Ok(None);
    }
    let stem = dir.join("convergence");
    crate::plot::lines(
        &stem,
        &series,
        &crate::plot::Axis::linear("designs evaluated"),
        &crate::plot::Axis::linear(objective),
        &format!("convergence: {objective}"),
    )?;
    Ok(Some(stem))
}

/// What a front's pictures mark beside the front.
pub struct Marks {
    /// Named points in objective space (every objective).
    pub points: Vec<(String, Vec<f64>)>,
    /// Named lines objective k = value (a constraint's limit, the baseline's ratio 1).
    pub lines: Vec<(String, usize, f64)>,
}

/// The front's pictures: `front.png/.svg` for two objectives, and for three the pairwise
/// panels `front-1-2`, `front-1-3` and `front-2-3` (objectives numbered as in pareto.csv),
/// each the front's feasible points joined in order of the first of the pair, with the marks:
/// reference points as single markers and limit lines across the front's span.
pub(super) fn draw_front(
    dir: &Path,
    names: &[String],
    points: &[Vec<f64>],
    marks: &Marks,
) -> Result<Vec<PathBuf>, Error> {
    let n = names.len();
    let mut stems = Vec::new();
    if points.is_empty() {
        return Ok(stems);
    }
    for i in 0..n {
        for j in i + 1..n {
            let mut xy: Vec<(f64, f64)> = points.iter().map(|p| (p[i], p[j])).collect();
            xy.sort_by(|a, b| a.0.total_cmp(&b.0));
            let stem = if n == 2 {
                dir.join("front")
            } else {
                dir.join(format!("front-{}-{}", i + 1, j + 1))
            };
            let mut series = vec![(format!("{} non-dominated designs", points.len()), xy)];
            // A reference far outside the front (more than the front's own span beyond it in
            // either objective) would squash the front into a corner: it is left out here and
            // stays in summary.json.
            let near = |v: f64, k: usize| {
                let lo = points.iter().map(|p| p[k]).fold(f64::MAX, f64::min);
                let hi = points.iter().map(|p| p[k]).fold(f64::MIN, f64::max);
                let span = (hi - lo).max(1e-12 * hi.abs().max(1.0));
                v >= lo - span && v <= hi + span
            };
            for (name, p) in &marks.points {
                if p[i].is_finite() && p[j].is_finite() && near(p[i], i) && near(p[j], j) {
                    series.push((name.clone(), vec![(p[i], p[j])]));
                }
            }
            let span = |k: usize| {
                let all = points.iter().chain(marks.points.iter().map(|m| &m.1));
                all.map(|p| p[k])
                    .filter(|v| v.is_finite())
                    .fold((f64::MAX, f64::MIN), |(lo, hi), v| (lo.min(v), hi.max(v)))
            };
            for (name, k, v) in &marks.lines {
                if *k == i {
                    let (lo, hi) = span(j);
                    series.push((name.clone(), vec![(*v, lo), (*v, hi)]));
                } else if *k == j {
                    let (lo, hi) = span(i);
                    series.push((name.clone(), vec![(lo, *v), (hi, *v)]));
                }
            }
            crate::plot::lines(
                &stem,
                &series,
                &crate::plot::Axis::linear(names[i].clone()),
                &crate::plot::Axis::linear(names[j].clone()),
                "Pareto front (both minimised)",
            )?;
            stems.push(stem);
        }
    }
    Ok(stems)
}

/// A picture stem's two files.
pub(super) fn picture_files(stem: &Path) -> [PathBuf; 2] {
    ["png", "svg"].map(|ext| stem.with_extension(ext))
}
