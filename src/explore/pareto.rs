//! Non-dominated filtering: the rows of a results table that no other row beats in every
//! objective. Row a dominates row b when a is no worse than b in every objective and better in
//! at least one (all objectives minimised; a maximised column enters negated). Rows equal in
//! every objective do not dominate each other, so duplicates on the front are all kept.

/// The indices of the non-dominated points, in input order. `points[i]` holds the objectives of
/// row i (all of one length, finite). Sorting by the objectives lexicographically first means a
/// point can only be dominated by one before it, so each point is compared with the front found
/// so far: O(n · front) instead of the definition's O(n²).
pub fn non_dominated(points: &[Vec<f64>]) -> Vec<usize> {
    let mut order: Vec<usize> = (0..points.len()).collect();
    order.sort_by(|&a, &b| {
        points[a]
            .iter()
            .zip(&points[b])
            .map(|(x, y)| x.total_cmp(y))
            .find(|o| o.is_ne())
            .unwrap_or(std::cmp::Ordering::Equal)
    });
    let mut front: Vec<usize> = Vec::new();
    if points.first().is_some_and(|p| p.len() == 2) {
        // Two objectives: in f₁ order a point is non-dominated when it has the smallest f₂ of
        // its f₁ and that f₂ is below every earlier f₁'s: one pass.
        let mut best_before = f64::INFINITY;
        let mut k = 0;
        while k < order.len() {
            let f1 = points[order[k]][0];
            let mut end = k;
            while end < order.len() && points[order[end]][0] == f1 {
                end += 1;
            }
            // Sorted by f₂ within the group: its first is its smallest.
            let m = points[order[k]][1];
            if m < best_before {
                front.extend(order[k..end].iter().copied().filter(|&i| points[i][1] == m));
            }
            best_before = best_before.min(m);
            k = end;
        }
        front.sort_unstable();
        return front;
    }
    for &i in &order {
        if !front.iter().any(|&j| dominates(&points[j], &points[i])) {
            front.push(i);
        }
    }
    front.sort_unstable();
    front
}

/// Whether a dominates b (minimising every coordinate).
pub fn dominates(a: &[f64], b: &[f64]) -> bool {
    let mut better = false;
    for (x, y) in a.iter().zip(b) {
        if x > y {
            return false;
        }
        if x < y {
            better = true;
        }
    }
    better
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::explore::design::SplitMix64;

    /// The definition: i is on the front when no j dominates it.
    fn brute_force(points: &[Vec<f64>]) -> Vec<usize> {
        (0..points.len())
            .filter(|&i| !points.iter().any(|p| dominates(p, &points[i])))
            .collect()
    }

    #[test]
    fn the_filter_equals_the_definition_on_random_sets_with_ties_and_duplicates() {
        let mut rng = SplitMix64::new(11);
        for trial in 0..300 {
            let dims = 2 + trial % 2;
            let n = 1 + rng.below(60);
            // Coarse values make ties and exact duplicates common.
            let levels = 2 + rng.below(8);
            let points: Vec<Vec<f64>> = (0..n)
                .map(|_| (0..dims).map(|_| rng.below(levels) as f64).collect())
                .collect();
            assert_eq!(non_dominated(&points), brute_force(&points), "{points:?}");
        }
    }

    #[test]
    fn a_large_two_objective_front_is_filtered_in_one_pass() {
        // 100 000 points all on one front (f₂ = −f₁) and one dominated point.
        let mut p: Vec<Vec<f64>> = (0..100_000).map(|i| vec![i as f64, -(i as f64)]).collect();
        p.push(vec![5.5, 0.0]);
        assert_eq!(non_dominated(&p).len(), 100_000);
    }

    #[test]
    fn a_known_front() {
        let p = vec![
            vec![1.0, 5.0],
            vec![2.0, 3.0],
            vec![2.0, 3.0],
            vec![3.0, 3.0],
            vec![4.0, 1.0],
            vec![5.0, 5.0],
        ];
        assert_eq!(non_dominated(&p), vec![0, 1, 2, 4]);
        assert!(dominates(&[1.0, 1.0], &[1.0, 2.0]));
        assert!(!dominates(&[1.0, 1.0], &[1.0, 1.0]));
    }
}
