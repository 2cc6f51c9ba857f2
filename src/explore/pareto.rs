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
