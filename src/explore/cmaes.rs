//! CMA-ES with ask/tell over a whole population, so that one generation is one engine batch:
//! the (μ/μ_w, λ) evolution strategy with covariance matrix adaptation of Hansen, "The CMA
//! Evolution Strategy: A Tutorial" (arXiv:1604.00772), with the default strategy parameters of
//! its Table 1 and the updates of its Fig. 6 / Eqs. (39)–(47), including the negative
//! ("active") recombination weights of Eq. (53) that pycma also uses by default.
//!
//! The search runs in the unit cube of the design variables. Bounds are kept as pycma keeps
//! them by default: a sample y is evaluated at T(y), a transformation that is the identity
//! inside the cube but for a margin, quadratic across each bound (so the landscape stays
//! smooth there and an optimum on a face is approached like an interior one) and periodic
//! beyond ([`into_unit_cube`]); no sample is lost or clipped onto a face, and the
//! distribution's state stays unconstrained. (Plain mirroring, the kink of |y| at a bound, was
//! measured slower on the shipped sine-band design problem: 0.656 against 0.637 after 600
//! designs, seed 1.)
//! A run stops on the criteria of Hansen, "Benchmarking a BI-population CMA-ES on the BBOB-2009
//! function testbed" (GECCO 2009), §2: TolX, TolFun, NoEffectAxis, NoEffectCoord,
//! ConditionCov and Stagnation. [`Restarts`] restarts a stopped run with a doubled population
//! (IPOP: Auger & Hansen, "A restart CMA evolution strategy with increasing population size",
//! CEC 2005) and, where one generation is too small to fill the device, runs the next restarts
//! of that schedule beside it, so that one batch holds several runs' candidates.

use super::design::SplitMix64;
use nalgebra::{DMatrix, DVector, SymmetricEigen};

/// The default population of Table 1, λ = 4 + ⌊3 ln n⌋.
pub fn default_population(n: usize) -> usize {
    4 + (3.0 * (n as f64).ln()).floor() as usize
}

/// Why a run stopped.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stop {
    /// σ times every coordinate's standard deviation, and σ times every component of the
    /// evolution path p_c, fell below `tol_x`.
    TolX,
    /// The best values of the last 10 + ⌈30n/λ⌉ generations and every value of the last one
    /// span less than `tol_fun`.
    TolFun,
    /// A tenth of a standard deviation along a principal axis no longer moves the mean.
    NoEffectAxis,
    /// A fifth of a standard deviation along a coordinate no longer moves the mean.
    NoEffectCoord,
    /// The covariance matrix's condition number passed 10¹⁴.
    Condition,
    /// Neither the best nor the median value of the latest 30 % of the last 20 % (at least
    /// 120 + 30n/λ) generations improved on the earliest 30 %'s.
    Stagnation,
    /// Not a criterion of the run's own: the search's budget ran out while it was active.
    Budget,
}

impl Stop {
    pub fn name(self) -> &'static str {
        match self {
            Stop::TolX => "tolx",
            Stop::TolFun => "tolfun",
            Stop::NoEffectAxis => "noeffectaxis",
            Stop::NoEffectCoord => "noeffectcoord",
            Stop::Condition => "conditioncov",
            Stop::Stagnation => "stagnation",
            Stop::Budget => "budget",
        }
    }
}

/// One CMA-ES run's state (Hansen 2016, Fig. 6).
#[derive(Clone, Debug)]
pub struct Cmaes {
    n: usize,
    lambda: usize,
    mu: usize,
    /// w₁…w_λ: positive for the best μ (summing to 1), negative after (Eq. 53).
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
    /// Samples are evaluated transformed into the unit cube (the design search) or as they are
    /// (the test functions).
    bounded: bool,
    /// The samples of the last `ask`, untransformed (the state moves in these).
    asked: Vec<DVector<f64>>,
    /// Per generation, the best and the median fitness.
    best_history: Vec<f64>,
    median_history: Vec<f64>,
    pub tol_x: f64,
    pub tol_fun: f64,
}

impl Cmaes {
    /// A run in the unit cube from `mean` with step size `sigma` and population `lambda`
    /// (≥ 2), every random draw from `seed`.
    pub fn new(mean: &[f64], sigma: f64, lambda: usize, seed: u64) -> Cmaes {
        let n = mean.len();
        let lambda = lambda.max(2);
        let mu = lambda / 2;
        let nf = n as f64;
        // w'_i = ln((λ + 1)/2) − ln i, i = 1…λ (Eq. 49).
        let raw: Vec<f64> = (1..=lambda)
            .map(|i| ((lambda as f64 + 1.0) / 2.0).ln() - (i as f64).ln())
            .collect();
        let positive: f64 = raw[..mu].iter().sum();
        let mu_eff = positive.powi(2) / raw[..mu].iter().map(|w| w * w).sum::<f64>();
        // Table 1, α_cov = 2.
        let c_sigma = (mu_eff + 2.0) / (nf + mu_eff + 5.0);
        let d_sigma = 1.0 + 2.0 * (((mu_eff - 1.0) / (nf + 1.0)).sqrt() - 1.0).max(0.0) + c_sigma;
        let c_c = (4.0 + mu_eff / nf) / (nf + 4.0 + 2.0 * mu_eff / nf);
        let c_1 = 2.0 / ((nf + 1.3).powi(2) + mu_eff);
        let c_mu = (1.0 - c_1)
            .min(2.0 * (0.25 + mu_eff - 2.0 + 1.0 / mu_eff) / ((nf + 2.0).powi(2) + mu_eff));
        // The negative weights (Eq. 53): scaled so that their sum is the smallest of α_μ⁻,
        // α_μeff⁻ and α_posdef⁻.
        let negative: f64 = raw[mu..].iter().map(|w| w.abs()).sum();
        let weights: Vec<f64> = if negative > 0.0 {
            let tail = &raw[mu..];
            let mu_eff_minus =
                tail.iter().sum::<f64>().powi(2) / tail.iter().map(|w| w * w).sum::<f64>();
            let alpha_mu = 1.0 + c_1 / c_mu;
            let alpha_mu_eff = 1.0 + 2.0 * mu_eff_minus / (mu_eff + 2.0);
            let alpha_posdef = (1.0 - c_1 - c_mu) / (nf * c_mu);
            let scale = alpha_mu.min(alpha_mu_eff).min(alpha_posdef);
            raw.iter()
                .map(|&w| {
                    if w >= 0.0 {
                        w / positive
                    } else {
                        scale * w / negative
                    }
                })
                .collect()
        } else {
            raw.iter().map(|&w| w.max(0.0) / positive).collect()
        };
        let chi_n = nf.sqrt() * (1.0 - 1.0 / (4.0 * nf) + 1.0 / (21.0 * nf * nf));
        Cmaes {
            n,
            lambda,
            mu,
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
            bounded: true,
            asked: vec![],
            best_history: vec![],
            median_history: vec![],
            tol_x: 1e-11,
            tol_fun: 1e-11,
        }
    }

    /// The same run without bounds: candidates are evaluated where they are drawn.
    pub fn unbounded(mut self) -> Cmaes {
        self.bounded = false;
        self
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
    /// The distribution's mean (transformed into the unit cube when the run is bounded).
    pub fn mean(&self) -> Vec<f64> {
        self.mean.iter().map(|&x| self.place(x)).collect()
    }

    fn place(&self, x: f64) -> f64 {
        if self.bounded {
            into_unit_cube(x)
        } else {
            x
        }
    }

    fn normal(&mut self) -> f64 {
        // Box–Muller on two uniforms in (0, 1].
        let u1 = 1.0 - self.rng.next_f64();
        let u2 = self.rng.next_f64();
        (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
    }

    /// λ candidates x_k = m + σ B D z_k, z_k ~ N(0, I) (Eq. 38), each transformed into [0, 1]ⁿ
    /// when the run is bounded.
    pub fn ask(&mut self) -> Vec<Vec<f64>> {
        let bd = &self.b * DMatrix::from_diagonal(&self.d);
        let mut asked = Vec::with_capacity(self.lambda);
        for _ in 0..self.lambda {
            let z = DVector::from_iterator(self.n, (0..self.n).map(|_| self.normal()));
            asked.push(&self.mean + self.sigma * (&bd * z));
        }
        let out = asked
            .iter()
            .map(|x| x.iter().map(|&v| self.place(v)).collect())
            .collect();
        self.asked = asked;
        out
    }

    /// The fitness (to minimise) of the last `ask`'s candidates, in their order; non-finite
    /// values rank last. Updates mean, paths, covariance and step size (Eqs. 39–47 with the
    /// active update of Eq. 46); returns why the run should stop, if it should.
    pub fn tell(&mut self, fitness: &[f64]) -> Option<Stop> {
        assert_eq!(fitness.len(), self.asked.len(), "one fitness per candidate");
        let key = |v: f64| if v.is_finite() { v } else { f64::INFINITY };
        let mut order: Vec<usize> = (0..fitness.len()).collect();
        order.sort_by(|&a, &b| key(fitness[a]).total_cmp(&key(fitness[b])));
        let old = self.mean.clone();
        let sigma = self.sigma;
        // y_i = (x_i:λ − m)/σ, best first.
        let ys: Vec<DVector<f64>> = order
            .iter()
            .map(|&i| (&self.asked[i] - &old) / sigma)
            .collect();
        let mut y_w = DVector::zeros(self.n);
        for (w, y) in self.weights[..self.mu].iter().zip(&ys) {
            y_w += *w * y;
        }
        // Eq. (41), c_m = 1.
        self.mean = &old + sigma * &y_w;
        // C^{-1/2} = B D⁻¹ Bᵀ.
        let inv_d = DMatrix::from_diagonal(&self.d.map(|v| 1.0 / v));
        let c_inv_sqrt = &self.b * inv_d * self.b.transpose();
        // Eq. (43).
        self.p_sigma = (1.0 - self.c_sigma) * &self.p_sigma
            + (self.c_sigma * (2.0 - self.c_sigma) * self.mu_eff).sqrt() * (&c_inv_sqrt * &y_w);
        let g = (self.generation + 1) as f64;
        let ps_norm = self.p_sigma.norm();
        let h_sigma = ps_norm / (1.0 - (1.0 - self.c_sigma).powf(2.0 * g)).sqrt()
            < (1.4 + 2.0 / (self.n as f64 + 1.0)) * self.chi_n;
        let h = if h_sigma { 1.0 } else { 0.0 };
        // Eq. (45).
        self.p_c = (1.0 - self.c_c) * &self.p_c
            + h * (self.c_c * (2.0 - self.c_c) * self.mu_eff).sqrt() * &y_w;
        // Eqs. (46)–(47): the rank-μ term over all λ, a negative weight scaled by
        // n / ‖C^{-1/2} y‖² so that it cannot shrink C without bound along y.
        let mut rank_mu = DMatrix::zeros(self.n, self.n);
        for (&w, y) in self.weights.iter().zip(&ys) {
            let w = if w >= 0.0 {
                w
            } else {
                let norm2 = (&c_inv_sqrt * y).norm_squared();
                if norm2 > 0.0 {
                    w * self.n as f64 / norm2
                } else {
                    0.0
                }
            };
            rank_mu += w * y * y.transpose();
        }
        let weight_sum: f64 = self.weights.iter().sum();
        let delta_h = (1.0 - h) * self.c_c * (2.0 - self.c_c);
        self.c = (1.0 + self.c_1 * delta_h - self.c_1 - self.c_mu * weight_sum) * &self.c
            + self.c_1 * &self.p_c * self.p_c.transpose()
            + self.c_mu * rank_mu;
        // Eq. (44).
        self.sigma *= ((self.c_sigma / self.d_sigma) * (ps_norm / self.chi_n - 1.0)).exp();
        // A flat generation (the best and the ⌈0.1 + λ/4⌉-th equal) says nothing of the
        // landscape: widen the step rather than let it collapse.
        let k = ((0.1 + self.lambda as f64 / 4.0).ceil() as usize).min(self.lambda - 1);
        if key(fitness[order[0]]) == key(fitness[order[k]]) {
            self.sigma *= (0.2 + self.c_sigma / self.d_sigma).exp();
        }
        self.generation += 1;
        // B and D from C, kept symmetric against rounding.
        let sym = (&self.c + self.c.transpose()) * 0.5;
        self.c = sym.clone();
        let eig = SymmetricEigen::new(sym);
        self.b = eig.eigenvectors;
        self.d = eig.eigenvalues.map(|v| v.max(1e-300).sqrt());
        self.best_history.push(key(fitness[order[0]]));
        self.median_history
            .push(key(fitness[order[fitness.len() / 2]]));
        self.stop(fitness)
    }

    /// The stopping criteria, checked after each update (Hansen 2009, §2).
    fn stop(&self, fitness: &[f64]) -> Option<Stop> {
        let n = self.n;
        let sd: Vec<f64> = (0..n)
            .map(|i| self.sigma * self.c[(i, i)].max(0.0).sqrt())
            .collect();
        if sd.iter().all(|&s| s < self.tol_x)
            && self
                .p_c
                .iter()
                .all(|&p| (self.sigma * p).abs() < self.tol_x)
        {
            return Some(Stop::TolX);
        }
        let span = 10 + (30 * n).div_ceil(self.lambda);
        if self.best_history.len() >= span {
            let finite: Vec<f64> = self.best_history[self.best_history.len() - span..]
                .iter()
                .chain(fitness)
                .copied()
                .collect();
            let hi = finite.iter().copied().fold(f64::MIN, f64::max);
            let lo = finite.iter().copied().fold(f64::MAX, f64::min);
            if hi.is_finite() && hi - lo < self.tol_fun {
                return Some(Stop::TolFun);
            }
        }
        let axis = self.generation % n;
        let step = 0.1 * self.sigma * self.d[axis];
        if (0..n).all(|i| self.mean[i] == self.mean[i] + step * self.b[(i, axis)]) {
            return Some(Stop::NoEffectAxis);
        }
        if (0..n).any(|i| self.mean[i] == self.mean[i] + 0.2 * sd[i]) {
            return Some(Stop::NoEffectCoord);
        }
        let d_max = self.d.max();
        let d_min = self.d.min();
        if (d_max / d_min).powi(2) > 1e14 {
            return Some(Stop::Condition);
        }
        let g = self.best_history.len();
        let window = ((0.2 * g as f64) as usize).max(120 + (30 * n) / self.lambda);
        if g >= window && window >= 10 {
            let recent = |h: &[f64]| {
                let h = &h[g - window..];
                let part = (0.3 * window as f64).ceil() as usize;
                (median(&h[..part]), median(&h[window - part..]))
            };
            let (best_early, best_late) = recent(&self.best_history);
            let (med_early, med_late) = recent(&self.median_history);
            if best_late >= best_early && med_late >= med_early {
                return Some(Stop::Stagnation);
            }
        }
        None
    }
}

fn median(v: &[f64]) -> f64 {
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    s[s.len() / 2]
}

/// The bound handling of every candidate: pycma's `BoxConstraintsLinQuadTransformation` for
/// [0, 1] (pycma 4.6, `cma/transformations.py`): the identity on [a, 1 − a], quadratic from
/// a inside each bound to a beyond it (T(−a) = 0, T(1 + a) = 1, so that the landscape stays
/// smooth at a bound and an optimum on a face is approached like an interior one, not through
/// a kink), mirrored and continued periodically with period 2(1 + 2a); a = 0.05, pycma's
/// margin max(1, |bound|)/20 for these bounds.
pub fn into_unit_cube(y: f64) -> f64 {
    const AL: f64 = 0.05;
    const AU: f64 = 0.05;
    let (lb, ub) = (0.0, 1.0);
    let mut y = y;
    // Shift into one period around the box.
    let lo = lb - 2.0 * AL - (ub - lb) / 2.0;
    let hi = ub + 2.0 * AU + (ub - lb) / 2.0;
    if y < lo || y > hi {
        let period = 2.0 * (ub - lb + AL + AU);
        y -= period * ((y - lo) / period).floor();
    }
    if y > ub + AU {
        y -= 2.0 * (y - ub - AU);
    }
    if y < lb - AL {
        y += 2.0 * (lb - AL - y);
    }
    if y < lb + AL {
        y = lb + (y - (lb - AL)).powi(2) / 4.0 / AL;
    }
    if y > ub - AU {
        y = ub - (y - (ub + AU)).powi(2) / 4.0 / AU;
    }
    y.clamp(lb, ub)
}

/// IPOP restarts as one stream of batches: run 0 starts at `first` (or anywhere in the start
/// box), every later run anywhere in the start box with twice the population of the run before
/// it. While the active runs' populations sum to less than `concurrent` candidates, the next
/// run of the schedule starts beside them, so a batch holds every active run's generation (one
/// run at a time when `concurrent` is at most λ₀, the sequential IPOP).
pub struct Restarts {
    n: usize,
    sigma0: f64,
    seed: u64,
    /// Candidates one batch may hold before another run is started beside the active ones.
    concurrent: usize,
    start_box: (f64, f64),
    first: Option<Vec<f64>>,
    bounded: bool,
    next_lambda: usize,
    starts: SplitMix64,
    active: Vec<Cmaes>,
    /// Runs started so far.
    pub runs: usize,
    /// Each finished run's population and why it stopped.
    pub stops: Vec<(usize, Stop)>,
    pub tol_x: f64,
    pub tol_fun: f64,
}

impl Restarts {
    /// Runs in the unit cube, the first from `first` (else a random point), population `lambda0`
    /// doubling at each restart, step size `sigma0`.
    pub fn new(
        n: usize,
        lambda0: usize,
        sigma0: f64,
        seed: u64,
        first: Option<Vec<f64>>,
    ) -> Restarts {
        Restarts {
            n,
            sigma0,
            seed,
            concurrent: lambda0.max(2),
            start_box: (0.0, 1.0),
            first,
            bounded: true,
            next_lambda: lambda0.max(2),
            starts: SplitMix64::new(seed ^ 0x005E_ED0F_0971_A15E),
            active: vec![],
            runs: 0,
            stops: vec![],
            tol_x: 1e-11,
            tol_fun: 1e-11,
        }
    }

    /// Unbounded runs, restarted anywhere in [lo, hi]ⁿ (the test functions).
    pub fn unbounded(mut self, lo: f64, hi: f64) -> Restarts {
        self.bounded = false;
        self.start_box = (lo, hi);
        self
    }

    /// Lets later runs of the schedule start beside the first while the active populations
    /// sum to at most `candidates` a batch.
    pub fn concurrent(mut self, candidates: usize) -> Restarts {
        self.concurrent = candidates.max(self.next_lambda);
        self
    }

    fn start(&mut self) {
        let x0: Vec<f64> = match self.first.take() {
            Some(x) => x,
            None => {
                let (lo, hi) = self.start_box;
                (0..self.n)
                    .map(|_| lo + (hi - lo) * self.starts.next_f64())
                    .collect()
            }
        };
        let mut es = Cmaes::new(
            &x0,
            self.sigma0,
            self.next_lambda,
            self.seed.wrapping_add(self.runs as u64),
        );
        if !self.bounded {
            es = es.unbounded();
        }
        es.tol_x = self.tol_x;
        es.tol_fun = self.tol_fun;
        self.active.push(es);
        self.runs += 1;
        self.next_lambda *= 2;
    }

    /// The next batch: every active run's candidates, in the order the runs started.
    pub fn ask(&mut self) -> Vec<Vec<f64>> {
        if self.active.is_empty() {
            self.start();
        }
        while self.active.iter().map(Cmaes::population).sum::<usize>() + self.next_lambda
            <= self.concurrent
        {
            self.start();
        }
        self.active.iter_mut().flat_map(|es| es.ask()).collect()
    }

    /// The populations of the runs still active.
    pub fn active_populations(&self) -> Vec<usize> {
        self.active.iter().map(Cmaes::population).collect()
    }

    /// The step size of the oldest active run (the history's σ).
    pub fn sigma(&self) -> f64 {
        self.active.first().map_or(f64::NAN, Cmaes::sigma)
    }

    /// The fitness of the last batch, in its order; stopped runs leave the pool.
    pub fn tell(&mut self, fitness: &[f64]) {
        let mut at = 0;
        let mut kept = Vec::with_capacity(self.active.len());
        for mut es in std::mem::take(&mut self.active) {
            let lambda = es.population();
            match es.tell(&fitness[at..at + lambda]) {
                Some(stop) => self.stops.push((lambda, stop)),
                None => kept.push(es),
            }
            at += lambda;
        }
        assert_eq!(at, fitness.len(), "one fitness per candidate of the batch");
        self.active = kept;
    }
}

#[cfg(test)]
#[path = "cmaes_tests.rs"]
mod tests;
