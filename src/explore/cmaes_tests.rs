//! Tests of [`super`] (cmaes.rs).

use super::*;

fn sphere(x: &[f64]) -> f64 {
    x.iter().map(|v| v * v).sum()
}
fn ellipsoid(x: &[f64]) -> f64 {
    let n = x.len() as f64;
    x.iter()
        .enumerate()
        .map(|(i, v)| 1e6f64.powf(i as f64 / (n - 1.0)) * v * v)
        .sum()
}
fn rosenbrock(x: &[f64]) -> f64 {
    x.windows(2)
        .map(|w| 100.0 * (w[1] - w[0] * w[0]).powi(2) + (1.0 - w[0]).powi(2))
        .sum()
}
fn rastrigin(x: &[f64]) -> f64 {
    10.0 * x.len() as f64
        + x.iter()
            .map(|v| v * v - 10.0 * (2.0 * std::f64::consts::PI * v).cos())
            .sum::<f64>()
}

/// Evaluations until the best value seen is ≤ `target` (whole generations counted), over
/// IPOP restarts started in [lo, hi]ⁿ after the first from `x0`; None past `budget`.
fn evaluations_to_target(
    f: fn(&[f64]) -> f64,
    x0: Option<Vec<f64>>,
    sigma0: f64,
    (lo, hi): (f64, f64),
    target: f64,
    budget: usize,
    seed: u64,
) -> Option<usize> {
    let n = 6;
    let mut search = Restarts::new(n, default_population(n), sigma0, seed, x0).unbounded(lo, hi);
    let mut used = 0;
    while used < budget {
        let xs = search.ask();
        let values: Vec<f64> = xs.iter().map(|x| f(x)).collect();
        used += xs.len();
        if values.iter().any(|&v| v <= target) {
            return Some(used);
        }
        search.tell(&values);
    }
    None
}

#[test]
fn cmaes_reaches_the_standard_targets_within_one_and_a_half_times_pycma() {
    // pycma 4.6.0, n = 6, default population 9, seeds 1–15, the median evaluations until
    // f ≤ 1e-8 (every run reached it): sphere from x0 = 3·1 with σ0 = 1: 909; ellipsoid
    // (condition 10⁶) from 3·1, σ0 = 1: 1 980; Rosenbrock from 0, σ0 = 0.5: 2 223;
    // Rastrigin with IPOP restarts from uniform starts in [−5, 5]⁶, σ0 = 2: 28 827 (pycma's
    // defaults, active CMA). Measured with `cma.CMAEvolutionStrategy` ask/tell, whole
    // generations counted, as here.
    type Case = (&'static str, fn(&[f64]) -> f64, Option<Vec<f64>>, f64, f64);
    let cases: [Case; 4] = [
        ("sphere", sphere, Some(vec![3.0; 6]), 1.0, 909.0),
        ("ellipsoid", ellipsoid, Some(vec![3.0; 6]), 1.0, 1980.0),
        ("rosenbrock", rosenbrock, Some(vec![0.0; 6]), 0.5, 2223.0),
        ("rastrigin", rastrigin, None, 2.0, 28827.0),
    ];
    for (name, f, x0, sigma0, pycma) in cases {
        let mut used: Vec<usize> = (1..=15)
            .map(|seed| {
                evaluations_to_target(f, x0.clone(), sigma0, (-5.0, 5.0), 1e-8, 200_000, seed)
                    .unwrap_or(usize::MAX)
            })
            .collect();
        used.sort();
        let median = used[7];
        crate::say!("{name}: median {median} evaluations (pycma {pycma}): {used:?}");
        assert!(
            (median as f64) <= 1.5 * pycma,
            "{name}: median {median} evaluations to 1e-8, more than 1.5 × pycma's {pycma}: {used:?}"
        );
    }
}

#[test]
fn the_bound_transformation_is_pycmas() {
    // pycma 4.6: cma.transformations.BoxConstraintsLinQuadTransformation([[0, 1]]) at
    // these points (the identity on [0.05, 0.95], quadratic across each bound, period 2.2).
    for (y, pycma) in [
        (0.3, 0.3),
        (0.05, 0.05),
        (0.9, 0.9),
        (0.0, 0.012500000000000002),
        (-0.05, 0.0),
        (-0.15, 0.04999999999999999),
        (1.0, 0.9874999999999999),
        (1.1, 0.9874999999999999),
        (1.3, 0.7999999999999999),
        (2.6, 0.3999999999999999),
        (-4.3, 0.10000000000000053),
    ] {
        let got = into_unit_cube(y);
        assert!((got - pycma).abs() < 1e-12, "T({y}) = {got}, not {pycma}");
    }
    // Continuous everywhere: no jump between neighbouring points.
    let mut last = into_unit_cube(-5.0);
    for k in 1..=100_000 {
        let y = -5.0 + k as f64 * 1e-4;
        let t = into_unit_cube(y);
        assert!(
            (0.0..=1.0).contains(&t) && (t - last).abs() < 2e-4,
            "at {y}"
        );
        last = t;
    }
    let mut es = Cmaes::new(&[0.95; 4], 0.5, 20, 3);
    for x in es.ask() {
        assert!(x.iter().all(|v| (0.0..=1.0).contains(v)), "{x:?}");
    }
}

#[test]
fn a_bounded_search_finds_an_optimum_on_a_face_without_piling_onto_it() {
    // f = Σ (x_i − 1.2)² on the cube: the optimum is the corner 1. The search must reach
    // it, and its samples must not pile up on the face itself.
    let mut es = Cmaes::new(&[0.3; 4], 0.3, 8, 5);
    let mut on_face = 0;
    let mut drawn = 0;
    let mut best = f64::MAX;
    for _ in 0..200 {
        let xs = es.ask();
        drawn += xs.len() * 4;
        on_face += xs
            .iter()
            .flatten()
            .filter(|&&v| v == 1.0 || v == 0.0)
            .count();
        let f: Vec<f64> = xs
            .iter()
            .map(|x| x.iter().map(|v| (v - 1.2).powi(2)).sum())
            .collect();
        best = f.iter().copied().fold(best, f64::min);
        if es.tell(&f).is_some() {
            break;
        }
    }
    assert!((best - 4.0 * 0.04).abs() < 1e-6, "best {best}");
    // Clipping a distribution centred on the face would put half its samples there; the
    // transformation puts there only those that round to it once the run has converged
    // onto the corner (0.13 % measured).
    assert!(
        on_face * 100 < drawn,
        "{on_face} of {drawn} coordinates on a face"
    );
}

#[test]
fn concurrent_restarts_share_a_batch_and_keep_the_schedule() {
    // λ₀ = 9 and room for 40 candidates: runs of 9 and 18 start together (9 + 18 + 36 > 40).
    let mut search = Restarts::new(6, 9, 0.3, 1, None).concurrent(40);
    let xs = search.ask();
    assert_eq!((xs.len(), search.runs), (27, 2));
    // Sequential when there is no room.
    let mut search = Restarts::new(6, 9, 0.3, 1, None);
    assert_eq!(search.ask().len(), 9);
    assert_eq!(search.runs, 1);
}

#[test]
fn the_same_seed_gives_the_same_search() {
    let search = |seed| {
        let mut es = Cmaes::new(&[0.2; 6], 0.3, 12, seed);
        let mut history = Vec::new();
        for _ in 0..30 {
            let xs = es.ask();
            let f: Vec<f64> = xs.iter().map(|x| rosenbrock(x)).collect();
            history.push((f.iter().copied().fold(f64::MAX, f64::min), es.sigma()));
            es.tell(&f);
        }
        history
    };
    assert_eq!(search(5), search(5));
    assert_ne!(search(5), search(6));
}

#[test]
fn diverged_candidates_rank_last() {
    let mut es = Cmaes::new(&[0.5; 3], 0.2, 8, 1);
    let xs = es.ask();
    let mut f: Vec<f64> = xs.iter().map(|x| sphere(x)).collect();
    f[0] = f64::NAN;
    assert_eq!(es.tell(&f), None);
    assert!(es.mean().iter().all(|v| (0.0..=1.0).contains(v)));
}
