//! NSGA-II with ask/tell over a whole population (Deb, Pratap, Agarwal & Meyarivan, "A fast and
//! elitist multiobjective genetic algorithm: NSGA-II", IEEE TEC 6(2), 2002): fast non-dominated
//! sorting, crowding distance, binary tournaments on (rank, crowding), simulated binary
//! crossover (SBX, η_c = 15, a pair with probability 0.9) and polynomial mutation (η_m = 20,
//! probability 1/n), both in their bounded forms as pymoo 0.6 uses them, in the unit cube. Constraints by constrained domination (§VI of the paper): a feasible point dominates an
//! infeasible one, and of two infeasible points the smaller total violation dominates.

use super::design::SplitMix64;

/// One evaluated individual.
#[derive(Clone, Debug, PartialEq)]
pub struct Individual {
    pub x: Vec<f64>,
    /// Objectives, all minimised.
    pub f: Vec<f64>,
    /// Total constraint violation (0: feasible).
    pub violation: f64,
}

/// Whether a beats b under constrained domination.
pub fn constrained_dominates(a: &Individual, b: &Individual) -> bool {
    match (a.violation > 0.0, b.violation > 0.0) {
        (false, true) => true,
        (true, false) => false,
        (true, true) => a.violation < b.violation,
        (false, false) => super::pareto::dominates(&a.f, &b.f),
    }
}

/// The fronts of a population: indices, best front first (Deb et al. 2002, Fig. 1).
pub fn fronts(pop: &[Individual]) -> Vec<Vec<usize>> {
    let n = pop.len();
    let mut dominated_by = vec![0usize; n];
    let mut dominates: Vec<Vec<usize>> = vec![Vec::new(); n];
    for i in 0..n {
        for j in 0..n {
            if i != j && constrained_dominates(&pop[i], &pop[j]) {
                dominates[i].push(j);
            } else if i != j && constrained_dominates(&pop[j], &pop[i]) {
                dominated_by[i] += 1;
            }
        }
    }
    let mut out = Vec::new();
    let mut current: Vec<usize> = (0..n).filter(|&i| dominated_by[i] == 0).collect();
    while !current.is_empty() {
        let mut next = Vec::new();
        for &i in &current {
            for &j in &dominates[i] {
                dominated_by[j] -= 1;
                if dominated_by[j] == 0 {
                    next.push(j);
                }
            }
        }
        out.push(current);
        current = next;
    }
    out
}

/// The crowding distance of each member of one front (Fig. 2): the perimeter of the cuboid of
/// its neighbours in objective space, infinite at the extremes.
pub fn crowding(pop: &[Individual], front: &[usize]) -> Vec<f64> {
    let mut d = vec![0.0; front.len()];
    if front.is_empty() {
        return d;
    }
    let m = pop[front[0]].f.len();
    for k in 0..m {
        let mut order: Vec<usize> = (0..front.len()).collect();
        order.sort_by(|&a, &b| pop[front[a]].f[k].total_cmp(&pop[front[b]].f[k]));
        let lo = pop[front[order[0]]].f[k];
        let hi = pop[front[*order.last().unwrap()]].f[k];
        d[order[0]] = f64::INFINITY;
        d[*order.last().unwrap()] = f64::INFINITY;
        if hi > lo {
            for w in 1..order.len().saturating_sub(1) {
                d[order[w]] +=
                    (pop[front[order[w + 1]]].f[k] - pop[front[order[w - 1]]].f[k]) / (hi - lo);
            }
        }
    }
    d
}

/// The search's state.
pub struct Nsga2 {
    n: usize,
    size: usize,
    rng: SplitMix64,
    /// The current parents with their rank and crowding (after the first `tell`).
    parents: Vec<Individual>,
    rank: Vec<usize>,
    crowd: Vec<f64>,
    asked: Vec<Vec<f64>>,
    pub eta_c: f64,
    pub eta_m: f64,
}

impl Nsga2 {
    /// A population of `size` (even, ≥ 4) in n dimensions, every draw from `seed`.
    pub fn new(n: usize, size: usize, seed: u64) -> Nsga2 {
        Nsga2 {
            n,
            size: size.max(4).div_ceil(2) * 2,
            rng: SplitMix64::new(seed),
            parents: vec![],
            rank: vec![],
            crowd: vec![],
            asked: vec![],
            eta_c: 15.0,
            eta_m: 20.0,
        }
    }

    pub fn size(&self) -> usize {
        self.size
    }

    /// The next points to evaluate: a uniform random population first, then offspring.
    pub fn ask(&mut self) -> Vec<Vec<f64>> {
        let out: Vec<Vec<f64>> = if self.parents.is_empty() {
            (0..self.size)
                .map(|_| (0..self.n).map(|_| self.rng.next_f64()).collect())
                .collect()
        } else {
            let mut kids = Vec::with_capacity(self.size);
            while kids.len() < self.size {
                let a = self.tournament();
                let b = self.tournament();
                let (c1, c2) = self.sbx(&self.parents[a].x.clone(), &self.parents[b].x.clone());
                kids.push(self.mutate(c1));
                kids.push(self.mutate(c2));
            }
            kids
        };
        self.asked = out.clone();
        out
    }

    /// The objectives and violations of the last `ask`'s points, in their order.
    pub fn tell(&mut self, f: &[Vec<f64>], violation: &[f64]) {
        let evaluated: Vec<Individual> = self
            .asked
            .iter()
            .zip(f)
            .zip(violation)
            .map(|((x, f), &v)| Individual {
                x: x.clone(),
                // A point without a value is worst in every objective.
                f: f.iter()
                    .map(|v| if v.is_finite() { *v } else { f64::MAX })
                    .collect(),
                violation: if v.is_finite() { v } else { f64::MAX },
            })
            .collect();
        let mut pool = std::mem::take(&mut self.parents);
        pool.extend(evaluated);
        let mut next = Vec::with_capacity(self.size);
        let mut rank = Vec::with_capacity(self.size);
        let mut crowd = Vec::with_capacity(self.size);
        for (r, front) in fronts(&pool).into_iter().enumerate() {
            let d = crowding(&pool, &front);
            if next.len() + front.len() <= self.size {
                for (k, &i) in front.iter().enumerate() {
                    next.push(pool[i].clone());
                    rank.push(r);
                    crowd.push(d[k]);
                }
            } else {
                let mut order: Vec<usize> = (0..front.len()).collect();
                order.sort_by(|&a, &b| d[b].total_cmp(&d[a]));
                for &k in order.iter().take(self.size - next.len()) {
                    next.push(pool[front[k]].clone());
                    rank.push(r);
                    crowd.push(d[k]);
                }
            }
            if next.len() == self.size {
                break;
            }
        }
        self.parents = next;
        self.rank = rank;
        self.crowd = crowd;
    }

    /// The current parents' first front.
    pub fn front(&self) -> Vec<Individual> {
        self.parents
            .iter()
            .zip(&self.rank)
            .filter(|(_, &r)| r == 0)
            .map(|(p, _)| p.clone())
            .collect()
    }

    fn tournament(&mut self) -> usize {
        let a = self.rng.below(self.parents.len());
        let b = self.rng.below(self.parents.len());
        if (self.rank[a], std::cmp::Reverse(ordered(self.crowd[a])))
            <= (self.rank[b], std::cmp::Reverse(ordered(self.crowd[b])))
        {
            a
        } else {
            b
        }
    }

    /// Simulated binary crossover of a pair with probability 0.9, each variable with
    /// probability ½, in its bounded form (Deb & Agrawal 1995; the spread factor limited so
    /// that no child leaves [0, 1], as pymoo 0.6's `SBX(eta=15, prob=0.9)` does it, children
    /// exchanged with probability ½).
    fn sbx(&mut self, a: &[f64], b: &[f64]) -> (Vec<f64>, Vec<f64>) {
        let (mut c1, mut c2) = (a.to_vec(), b.to_vec());
        if self.rng.next_f64() >= 0.9 {
            return (c1, c2);
        }
        let eta = self.eta_c;
        for i in 0..self.n {
            if self.rng.next_f64() >= 0.5 || (a[i] - b[i]).abs() <= 1e-14 {
                continue;
            }
            let (y1, y2) = if a[i] < b[i] {
                (a[i], b[i])
            } else {
                (b[i], a[i])
            };
            let delta = y2 - y1;
            let r = self.rng.next_f64();
            let betaq = |beta: f64| {
                let alpha = 2.0 - beta.powf(-(eta + 1.0));
                if r <= 1.0 / alpha {
                    (r * alpha).powf(1.0 / (eta + 1.0))
                } else {
                    (1.0 / (2.0 - r * alpha)).powf(1.0 / (eta + 1.0))
                }
            };
            let low = 0.5 * ((y1 + y2) - betaq(1.0 + 2.0 * y1 / delta) * delta);
            let high = 0.5 * ((y1 + y2) + betaq(1.0 + 2.0 * (1.0 - y2) / delta) * delta);
            // The child nearer each parent goes to it, then the two swap with probability ½.
            let (mut x1, mut x2) = if a[i] < b[i] {
                (low, high)
            } else {
                (high, low)
            };
            if self.rng.next_f64() < 0.5 {
                std::mem::swap(&mut x1, &mut x2);
            }
            c1[i] = x1.clamp(0.0, 1.0);
            c2[i] = x2.clamp(0.0, 1.0);
        }
        (c1, c2)
    }

    /// Polynomial mutation of each variable with probability 1/n, in its bounded form (Deb &
    /// Goyal 1996; pymoo 0.6's `PM(eta=20)`).
    fn mutate(&mut self, mut x: Vec<f64>) -> Vec<f64> {
        let eta = self.eta_m;
        let power = 1.0 / (eta + 1.0);
        for v in x.iter_mut() {
            if self.rng.next_f64() < 1.0 / self.n as f64 {
                let r = self.rng.next_f64();
                let dq = if r <= 0.5 {
                    let xy = 1.0 - *v;
                    (2.0 * r + (1.0 - 2.0 * r) * xy.powf(eta + 1.0)).powf(power) - 1.0
                } else {
                    let xy = *v;
                    1.0 - (2.0 * (1.0 - r) + 2.0 * (r - 0.5) * xy.powf(eta + 1.0)).powf(power)
                };
                *v = (*v + dq).clamp(0.0, 1.0);
            }
        }
        x
    }
}

/// A total order on crowding distances (∞ largest).
fn ordered(v: f64) -> u64 {
    v.to_bits()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn zdt(x: &[f64], concave: bool) -> Vec<f64> {
        let n = x.len() as f64;
        let g = 1.0 + 9.0 * x[1..].iter().sum::<f64>() / (n - 1.0);
        let r = x[0] / g;
        vec![x[0], g * (1.0 - if concave { r * r } else { r.sqrt() })]
    }

    /// Inverted generational distance: the mean distance from 500 points of the true front
    /// f₂ = 1 − √f₁ (ZDT1) or 1 − f₁² (ZDT2) to the nearest point found.
    fn igd(found: &[Individual], concave: bool) -> f64 {
        let truth: Vec<[f64; 2]> = (0..500)
            .map(|i| {
                let f1 = i as f64 / 499.0;
                [f1, 1.0 - if concave { f1 * f1 } else { f1.sqrt() }]
            })
            .collect();
        truth
            .iter()
            .map(|t| {
                found
                    .iter()
                    .map(|p| ((p.f[0] - t[0]).powi(2) + (p.f[1] - t[1]).powi(2)).sqrt())
                    .fold(f64::INFINITY, f64::min)
            })
            .sum::<f64>()
            / truth.len() as f64
    }

    fn solve(concave: bool, seed: u64) -> (f64, usize) {
        let mut ga = Nsga2::new(30, 100, seed);
        let mut evaluations = 0;
        for _ in 0..500 {
            let xs = ga.ask();
            let f: Vec<Vec<f64>> = xs.iter().map(|x| zdt(x, concave)).collect();
            evaluations += xs.len();
            ga.tell(&f, &vec![0.0; xs.len()]);
        }
        (igd(&ga.front(), concave), evaluations)
    }

    #[test]
    fn nsga2_reaches_the_zdt1_and_zdt2_fronts() {
        // 30 variables, population 100 as in Deb et al. 2002 §V, 500 generations (50 000
        // evaluations). Measured with seed 5 on ZDT1: IGD 0.94 after 100 generations, 0.20
        // after 250, 0.0057 after 500 (the front's mean g 1.0046), 0.0049 after 1 000. This
        // implementation reaches the front later than the paper's 250 generations; the bound
        // is 0.01 at 500.
        for (concave, name) in [(false, "ZDT1"), (true, "ZDT2")] {
            let (d, evaluations) = solve(concave, 5);
            crate::say!("{name}: IGD {d:.5} after {evaluations} evaluations");
            assert!(d < 0.01, "{name}: IGD {d} after {evaluations} evaluations");
        }
    }

    #[test]
    fn fronts_and_crowding_follow_the_definitions() {
        let ind = |f: [f64; 2], v: f64| Individual {
            x: vec![],
            f: f.to_vec(),
            violation: v,
        };
        let pop = vec![
            ind([1.0, 4.0], 0.0),
            ind([2.0, 2.0], 0.0),
            ind([4.0, 1.0], 0.0),
            ind([3.0, 3.0], 0.0),
            ind([0.0, 0.0], 0.5),
            ind([0.0, 0.0], 0.2),
        ];
        let f = fronts(&pop);
        // The feasible front first, then the dominated feasible point, then the infeasible
        // ones by violation.
        assert_eq!(f, vec![vec![0, 1, 2], vec![3], vec![5], vec![4]]);
        let d = crowding(&pop, &f[0]);
        assert!(d[0].is_infinite() && d[2].is_infinite());
        assert!((d[1] - (3.0 / 3.0 + 3.0 / 3.0)).abs() < 1e-12);
    }

    #[test]
    fn the_same_seed_gives_the_same_front() {
        let run = |seed| {
            let mut ga = Nsga2::new(5, 20, seed);
            for _ in 0..10 {
                let xs = ga.ask();
                let f: Vec<Vec<f64>> = xs.iter().map(|x| zdt(x, false)).collect();
                ga.tell(&f, &vec![0.0; xs.len()]);
            }
            ga.front()
        };
        assert_eq!(run(2), run(2));
        assert_ne!(run(2), run(3));
    }
}
