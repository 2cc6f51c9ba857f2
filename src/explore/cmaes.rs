//! CMA-ES with ask/tell over a whole population, so that one generation is one engine batch:
//! the (μ/μ_w, λ) evolution strategy with covariance matrix adaptation of Hansen, "The CMA
//! Evolution Strategy: A Tutorial" (arXiv:1604.00772, 2016), Table 1 for the default strategy
//! parameters and Fig. 6 / Eqs. (39)–(47) for the updates; positive recombination weights only.
//!
//! The search runs in the unit cube of the design variables. Bounds are kept by reflection: a
//! sample x is evaluated at r(x), the triangle wave of period 2 that maps every real number into
//! [0, 1] (r(x) = x on [0, 1], r(1 + t) = 1 − t, r(−t) = t), so no sample is lost or clipped onto
//! a face, and the distribution's state stays unconstrained (the "mirroring" boundary handling).
//! [`Ipop`] restarts the strategy with a doubled population when a run stalls (Auger & Hansen,
//! "A restart CMA evolution strategy with increasing population size", CEC 2005).

use super::design::SplitMix64;
use nalgebra::{DMatrix, DVector, SymmetricEigen};

/// The default population of Table 1, λ = 4 + ⌊3 ln n⌋.
pub fn default_population(n: usize) -> usize {
    4 + (3.0 * (n as f64).ln()).floor() as usize
}

/// Why a run stopped.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stop {
    /// The step size times the largest axis fell below `tol_x`.
    TolX,
    /// The best values of the last generations span less than `tol_fun`.
    TolFun,
    /// The covariance matrix's condition number passed 10¹⁴.
    Condition,
}

/// One CMA-ES run's state (Hansen 2016, Fig. 6).
#[derive(Clone, Debug)]
pub struct Cmaes {
    n: usize,
    lambda: usize,
    /// w₁…w_μ, μ = ⌊λ/2⌋.
    weights: Vec<f64>,
    mu_eff: f64,
    c_sigma: f64,
    d_sigma: f64,
    c_c: f64,
    c_1: f64,
    c_mu: f64,
    chi_n: f64,
    mean: DVector<f64>,
    sigma: f64,
    p_sigma: DVector<f64>,
    p_c: DVector<f64>,
    c: DMatrix<f64>,
    b: DMatrix<f64>,
    d: DVector<f64>,
    generation: usize,
    rng: SplitMix64,
    /// The samples of the last `ask`, before reflection (the state moves in these).
    asked: Vec<DVector<f64>>,
    best_history: Vec<f64>,
    pub tol_x: f64,
    pub tol_fun: f64,
}

impl Cmaes {
    /// A run from `mean` (unit-cube coordinates) with step size `sigma` and population
    /// `lambda` (≥ 2), every random draw from `seed`.
    pub fn new(mean: &[f64], sigma: f64, lambda: usize, seed: u64) -> Cmaes {
        let n = mean.len();
        let lambda = lambda.max(2);
        let mu = lambda / 2;
        // w_i ∝ ln((λ + 1)/2) − ln i, i = 1…μ, normalised to sum 1 (Eq. 49 with μ = ⌊λ/2⌋).
        let raw: Vec<f64> = (1..=mu)
            .map(|i| ((lambda as f64 + 1.0) / 2.0).ln() - (i as f64).ln())
            .collect();
        let total: f64 = raw.iter().sum();
        let weights: Vec<f64> = raw.iter().map(|w| w / total).collect();
        let mu_eff = 1.0 / weights.iter().map(|w| w * w).sum::<f64>();
        let nf = n as f64;
        // Table 1.
        let c_sigma = (mu_eff + 2.0) / (nf + mu_eff + 5.0);
        let d_sigma = 1.0 + 2.0 * (((mu_eff - 1.0) / (nf + 1.0)).sqrt() - 1.0).max(0.0) + c_sigma;
        let c_c = (4.0 + mu_eff / nf) / (nf + 4.0 + 2.0 * mu_eff / nf);
        let c_1 = 2.0 / ((nf + 1.3).powi(2) + mu_eff);
        let c_mu =
            (1.0 - c_1).min(2.0 * (mu_eff - 2.0 + 1.0 / mu_eff) / ((nf + 2.0).powi(2) + mu_eff));
        let chi_n = nf.sqrt() * (1.0 - 1.0 / (4.0 * nf) + 1.0 / (21.0 * nf * nf));
        Cmaes {
            n,
            lambda,
            weights,
            mu_eff,
            c_sigma,
            d_sigma,
            c_c,
            c_1,
            c_mu,
            chi_n,
            mean: DVector::from_column_slice(mean),
            sigma,
            p_sigma: DVector::zeros(n),
            p_c: DVector::zeros(n),
            c: DMatrix::identity(n, n),
            b: DMatrix::identity(n, n),
            d: DVector::from_element(n, 1.0),
            generation: 0,
            rng: SplitMix64::new(seed),
            asked: vec![],
            best_history: vec![],
            tol_x: 1e-12,
            tol_fun: 1e-12,
        }
    }

    pub fn population(&self) -> usize {
        self.lambda
    }
    pub fn sigma(&self) -> f64 {
        self.sigma
    }
    pub fn generation(&self) -> usize {
        self.generation
    }
    /// The distribution's mean, reflected into the unit cube.
    pub fn mean(&self) -> Vec<f64> {
        self.mean.iter().map(|&x| reflect(x)).collect()
    }

    fn normal(&mut self) -> f64 {
        // Box–Muller on two uniforms in (0, 1].
        let u1 = 1.0 - self.rng.next_f64();
        let u2 = self.rng.next_f64();
        (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
    }

    /// λ candidates x_k = m + σ B D z_k, z_k ~ N(0, I) (Eq. 38), each reflected into [0, 1]ⁿ.
    pub fn ask(&mut self) -> Vec<Vec<f64>> {
        let bd = &self.b * DMatrix::from_diagonal(&self.d);
        let mut asked = Vec::with_capacity(self.lambda);
        for _ in 0..self.lambda {
            let z = DVector::from_iterator(self.n, (0..self.n).map(|_| self.normal()));
            asked.push(&self.mean + self.sigma * (&bd * z));
        }
        let out = asked
            .iter()
            .map(|x| x.iter().map(|&v| reflect(v)).collect())
            .collect();
        self.asked = asked;
        out
    }

    /// The fitness (to minimise) of the last `ask`'s candidates, in their order; non-finite
    /// values rank last. Updates mean, paths, covariance and step size (Eqs. 39–47); returns
    /// why the run should stop, if it should.
    pub fn tell(&mut self, fitness: &[f64]) -> Option<Stop> {
        assert_eq!(fitness.len(), self.asked.len(), "one fitness per candidate");
        let mut order: Vec<usize> = (0..fitness.len()).collect();
        let key = |v: f64| if v.is_finite() { v } else { f64::INFINITY };
        order.sort_by(|&a, &b| key(fitness[a]).total_cmp(&key(fitness[b])));
        let old = self.mean.clone();
        let mut new_mean = DVector::zeros(self.n);
        for (w, &i) in self.weights.iter().zip(&order) {
            new_mean += *w * &self.asked[i];
        }
        let y_w = (&new_mean - &old) / self.sigma;
        // C^{-1/2} = B D⁻¹ Bᵀ.
        let inv_d = DMatrix::from_diagonal(&self.d.map(|v| 1.0 / v));
        let c_inv_sqrt = &self.b * inv_d * self.b.transpose();
        self.p_sigma = (1.0 - self.c_sigma) * &self.p_sigma
            + (self.c_sigma * (2.0 - self.c_sigma) * self.mu_eff).sqrt() * (&c_inv_sqrt * &y_w);
        let g = (self.generation + 1) as f64;
        let ps_norm = self.p_sigma.norm();
        let h_sigma = ps_norm / (1.0 - (1.0 - self.c_sigma).powf(2.0 * g)).sqrt()
            < (1.4 + 2.0 / (self.n as f64 + 1.0)) * self.chi_n;
        let h = if h_sigma { 1.0 } else { 0.0 };
        self.p_c = (1.0 - self.c_c) * &self.p_c
            + h * (self.c_c * (2.0 - self.c_c) * self.mu_eff).sqrt() * &y_w;
        let mut rank_mu = DMatrix::zeros(self.n, self.n);
        for (w, &i) in self.weights.iter().zip(&order) {
            let y = (&self.asked[i] - &old) / self.sigma;
            rank_mu += *w * &y * y.transpose();
        }
        let delta_h = (1.0 - h) * self.c_c * (2.0 - self.c_c);
        self.c = (1.0 - self.c_1 - self.c_mu + self.c_1 * delta_h) * &self.c
            + self.c_1 * &self.p_c * self.p_c.transpose()
            + self.c_mu * rank_mu;
        self.sigma *= ((self.c_sigma / self.d_sigma) * (ps_norm / self.chi_n - 1.0)).exp();
        self.mean = new_mean;
        self.generation += 1;
        // B and D from C, kept symmetric against rounding.
        let sym = (&self.c + self.c.transpose()) * 0.5;
        let eig = SymmetricEigen::new(sym);
        self.b = eig.eigenvectors;
        self.d = eig.eigenvalues.map(|v| v.max(1e-300).sqrt());
        self.best_history.push(key(fitness[order[0]]));

        let d_max = self.d.max();
        let d_min = self.d.min();
        if self.sigma * d_max < self.tol_x {
            return Some(Stop::TolX);
        }
        if (d_max / d_min).powi(2) > 1e14 {
            return Some(Stop::Condition);
        }
        let span = 10 + (30 * self.n).div_ceil(self.lambda);
        if self.best_history.len() >= span {
            let recent = &self.best_history[self.best_history.len() - span..];
            let hi = recent.iter().copied().fold(f64::MIN, f64::max);
            let lo = recent.iter().copied().fold(f64::MAX, f64::min);
            if hi - lo < self.tol_fun {
                return Some(Stop::TolFun);
            }
        }
        None
    }
}

/// The triangle wave of period 2 onto [0, 1]: the bound handling of every candidate.
pub fn reflect(x: f64) -> f64 {
    let t = x.rem_euclid(2.0);
    if t <= 1.0 {
        t
    } else {
        2.0 - t
    }
}

/// The best point found and what it took.
#[derive(Clone, Debug, PartialEq)]
pub struct Best {
    pub x: Vec<f64>,
    pub value: f64,
    pub evaluations: usize,
    /// Runs started (1 + restarts).
    pub runs: usize,
}

/// IPOP-CMA-ES: runs from random starts in the unit cube, each with twice the population of the
/// last, until `budget` evaluations are spent or `target` is reached. `evaluate` takes a whole
/// population (one batch) and returns its values.
pub struct Ipop {
    pub lambda0: usize,
    pub sigma0: f64,
    pub budget: usize,
    pub target: f64,
    pub seed: u64,
}

impl Ipop {
    pub fn minimise(&self, n: usize, mut evaluate: impl FnMut(&[Vec<f64>]) -> Vec<f64>) -> Best {
        let mut starts = SplitMix64::new(self.seed ^ 0xC3A5_C85C_97CB_3127);
        let mut best = Best {
            x: vec![0.5; n],
            value: f64::INFINITY,
            evaluations: 0,
            runs: 0,
        };
        let mut lambda = self.lambda0.max(2);
        while best.evaluations < self.budget && best.value > self.target {
            let x0: Vec<f64> = (0..n).map(|_| starts.next_f64()).collect();
            let mut es = Cmaes::new(
                &x0,
                self.sigma0,
                lambda,
                self.seed.wrapping_add(best.runs as u64),
            );
            best.runs += 1;
            loop {
                let xs = es.ask();
                let f = evaluate(&xs);
                best.evaluations += xs.len();
                for (x, &v) in xs.iter().zip(&f) {
                    if v.is_finite() && v < best.value {
                        best.value = v;
                        best.x = x.clone();
                    }
                }
                let stop = es.tell(&f);
                if stop.is_some() || best.evaluations >= self.budget || best.value <= self.target {
                    break;
                }
            }
            lambda *= 2;
        }
        best
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Minimises f over the unit cube mapped onto [lo, hi]ⁿ with one run; returns the best
    /// value and the evaluations used.
    fn run(
        f: &dyn Fn(&[f64]) -> f64,
        n: usize,
        (lo, hi): (f64, f64),
        target: f64,
        budget: usize,
        seed: u64,
    ) -> (f64, usize) {
        let map = |u: &[f64]| -> Vec<f64> { u.iter().map(|v| lo + (hi - lo) * v).collect() };
        let ipop = Ipop {
            lambda0: default_population(n),
            sigma0: 0.3,
            budget,
            target,
            seed,
        };
        let best = ipop.minimise(n, |xs| xs.iter().map(|x| f(&map(x))).collect());
        (best.value, best.evaluations)
    }

    fn sphere(x: &[f64]) -> f64 {
        x.iter().map(|v| v * v).sum()
    }
    fn rosenbrock(x: &[f64]) -> f64 {
        x.windows(2)
            .map(|w| 100.0 * (w[1] - w[0] * w[0]).powi(2) + (1.0 - w[0]).powi(2))
            .sum()
    }
    fn ellipsoid(x: &[f64]) -> f64 {
        let n = x.len() as f64;
        x.iter()
            .enumerate()
            .map(|(i, v)| 1e6f64.powf(i as f64 / (n - 1.0)) * v * v)
            .sum()
    }
    /// The ellipsoid in coordinates turned by a fixed orthogonal matrix (Gram–Schmidt of a
    /// seeded random matrix): separability removed.
    fn rotated(x: &[f64]) -> f64 {
        let n = x.len();
        let mut rng = SplitMix64::new(99);
        let m = DMatrix::from_fn(n, n, |_, _| rng.next_f64() - 0.5);
        let q = m.qr().q();
        let y = &q * DVector::from_column_slice(x);
        ellipsoid(y.as_slice())
    }
    fn rastrigin(x: &[f64]) -> f64 {
        10.0 * x.len() as f64
            + x.iter()
                .map(|v| v * v - 10.0 * (2.0 * std::f64::consts::PI * v).cos())
                .sum::<f64>()
    }

    #[test]
    fn reflection_keeps_every_sample_inside_the_cube() {
        for (x, r) in [
            (0.3, 0.3),
            (1.2, 0.8),
            (-0.25, 0.25),
            (2.5, 0.5),
            (-1.75, 0.25),
        ] {
            assert!((reflect(x) - r).abs() < 1e-12, "{x}");
        }
    }

    #[test]
    fn cmaes_solves_the_standard_functions_within_their_budgets() {
        // 10-D on [−5, 5], the optimum off-centre for the sphere and the ellipsoids (shifted by
        // 1) so that the reflection cannot help. Measured with seed 3: sphere 1 580, ellipsoid
        // 5 700, rotated ellipsoid 5 760, Rosenbrock 6 370 evaluations, in line with the
        // tutorial's figures for λ = 10; the budgets are about twice that.
        let shift = |f: fn(&[f64]) -> f64| {
            move |x: &[f64]| f(&x.iter().map(|v| v - 1.0).collect::<Vec<_>>())
        };
        type Case = (&'static str, Box<dyn Fn(&[f64]) -> f64>, f64, usize);
        let cases: Vec<Case> = vec![
            ("sphere", Box::new(shift(sphere)), 1e-8, 3_000),
            ("ellipsoid", Box::new(shift(ellipsoid)), 1e-8, 12_000),
            ("rotated ellipsoid", Box::new(shift(rotated)), 1e-8, 12_000),
            ("rosenbrock", Box::new(rosenbrock), 1e-6, 13_000),
        ];
        for (name, f, target, budget) in cases {
            let (value, used) = run(f.as_ref(), 10, (-5.0, 5.0), target, budget, 3);
            crate::say!("{name}: {value:e} in {used} evaluations");
            assert!(
                value <= target,
                "{name}: {value:e} after {used} evaluations (target {target:e}, budget {budget})"
            );
        }
    }

    #[test]
    fn ipop_finds_the_global_basin_of_a_bounded_rastrigin() {
        // 5-D Rastrigin on [−5.12, 5.12]: every local minimum but the global one is ≥ 1, so a
        // value below 0.5 is the global basin. Measured with seed 7: 38 512 evaluations over
        // the restarts; the budget is 100 000.
        let (value, used) = run(&rastrigin, 5, (-5.12, 5.12), 0.5, 100_000, 7);
        crate::say!("rastrigin: {value:e} in {used} evaluations");
        assert!(value < 0.5, "{value} after {used} evaluations");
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
}
