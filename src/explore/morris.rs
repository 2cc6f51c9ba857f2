//! Morris (1991) elementary-effects screening: random one-at-a-time trajectories on a
//! p-level grid of the unit hypercube, and μ, μ* (Campolongo et al. 2007) and σ of the
//! elementary effects with a bootstrap interval for μ*, as SALib's `morris.analyze`.

use super::design::SplitMix64;
use crate::error::Error;

/// Standard normal 97.5 % quantile (scipy's `norm.ppf(0.975)`), for the 95 % μ* interval.
const Z_975: f64 = 1.959963984540054;

/// One step of a trajectory: which factor moved and in which direction.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct MorrisStep {
    /// Index of the factor that changed (0..d).
    pub factor: usize,
    /// +1 when the factor went up by Δ, −1 when it went down by Δ.
    pub sign: i8,
}

/// A Morris design: `trajectories` trajectories of d + 1 points each, stored one after the
/// other in `points`; step j of trajectory t goes from point j to point j + 1 of it.
#[derive(Clone, Debug, PartialEq)]
pub struct MorrisDesign {
    /// All points in [0, 1]^d, trajectory by trajectory (trajectories · (d + 1) rows).
    pub points: Vec<Vec<f64>>,
    /// Number of trajectories r.
    pub trajectories: usize,
    /// Number of factors d.
    pub d: usize,
    /// Number of grid levels p per factor (levels at k / (p − 1)).
    pub levels: usize,
    /// Step Δ = p / (2 (p − 1)) in unit-cube coordinates.
    pub delta: f64,
    /// `steps[t][j]`: the factor changed between points j and j + 1 of trajectory t.
    pub steps: Vec<Vec<MorrisStep>>,
}

impl MorrisDesign {
    /// Number of rows to evaluate: trajectories · (d + 1).
    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// True when the design has no rows.
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// The samples.csv label of row `row`: (trajectory index, step index), step 0 being the
    /// trajectory's starting point.
    pub fn label(&self, row: usize) -> (usize, usize) {
        let per = self.d + 1;
        (row / per, row % per)
    }

    /// Labels of all rows in order (see [`label`](Self::label)).
    pub fn labels(&self) -> impl Iterator<Item = (usize, usize)> + '_ {
        (0..self.len()).map(|row| self.label(row))
    }
}

/// Builds `r` Morris (1991) trajectories for `d` factors on a grid of `levels` = p levels
/// {0, 1/(p − 1), …, 1} with Δ = p / (2 (p − 1)).
///
/// Each trajectory is the randomised orientation matrix B* of Morris (1991): a base point
/// x* with every coordinate drawn from {0, 1/(p − 1), …, 1 − Δ}, a random direction ±1 per
/// factor (a factor starts at x*_i when it will go up and at x*_i + Δ when it will go down)
/// and a random order in which the factors move, one per step, by ±Δ. All points stay on
/// the grid in [0, 1]. Needs r ≥ 2 (σ uses ddof = 1), d ≥ 1 and p even ≥ 2.
pub fn morris(r: usize, d: usize, levels: usize, seed: u64) -> Result<MorrisDesign, Error> {
    if levels < 2 || !levels.is_multiple_of(2) {
        return Err(Error::input(format!(
            "morris: levels = {levels}; the number of grid levels p must be even and ≥ 2 \
             (e.g. 4), so that Δ = p/(2(p − 1)) lands on the grid"
        )));
    }
    if r < 2 {
        return Err(Error::input(format!(
            "morris: r = {r} trajectories; need at least 2 (σ uses ddof = 1)"
        )));
    }
    if d == 0 {
        return Err(Error::input("morris: d = 0 factors; need at least 1"));
    }
    let rows = r
        .checked_mul(d + 1)
        .and_then(|rows| rows.checked_mul(d).map(|_| rows))
        .ok_or_else(|| {
            Error::input(format!(
                "morris: r = {r} trajectories of d = {d} factors is too large"
            ))
        })?;
    // Work in integer level indices L (coordinate L / (p − 1)), where Δ is p/2 levels, so
    // that every point is exactly a grid level.
    let half = levels / 2;
    let scale = (levels - 1) as f64;
    let mut rng = SplitMix64::new(seed);
    let mut points = Vec::with_capacity(rows);
    let mut steps = Vec::with_capacity(r);
    let mut order: Vec<usize> = (0..d).collect();
    for _ in 0..r {
        let up: Vec<bool> = (0..d).map(|_| rng.next_u64() >> 63 == 1).collect();
        let mut level: Vec<usize> = up
            .iter()
            .map(|&u| rng.below(half) + if u { 0 } else { half })
            .collect();
        rng.shuffle(&mut order);
        let to_point = |level: &[usize]| level.iter().map(|&l| l as f64 / scale).collect();
        points.push(to_point(&level));
        let mut trajectory = Vec::with_capacity(d);
        for &factor in &order {
            if up[factor] {
                level[factor] += half;
            } else {
                level[factor] -= half;
            }
            points.push(to_point(&level));
            trajectory.push(MorrisStep {
                factor,
                sign: if up[factor] { 1 } else { -1 },
            });
        }
        steps.push(trajectory);
    }
    Ok(MorrisDesign {
        points,
        trajectories: r,
        d,
        levels,
        delta: levels as f64 / (2.0 * scale),
        steps,
    })
}

/// Morris screening measures of each factor.
#[derive(Clone, Debug, PartialEq)]
pub struct MorrisIndices {
    /// μ: mean of the elementary effects.
    pub mu: Vec<f64>,
    /// μ*: mean of the absolute elementary effects (Campolongo et al. 2007).
    pub mu_star: Vec<f64>,
    /// σ: standard deviation of the elementary effects (ddof = 1, as SALib).
    pub sigma: Vec<f64>,
    /// 95 % interval of μ*: μ* ± 1.96 · (std of the bootstrap μ* values), as SALib.
    pub mu_star_ci: Vec<(f64, f64)>,
}

/// Computes μ, μ* and σ from outputs `y` of the rows of `design` (in order).
///
/// The elementary effect of the factor i moved in a step is
/// EE = (y(x + Δ e_i) − y(x)) / Δ in unit-cube coordinates, i.e.
/// sign · (y_after − y_before) / Δ, one per factor and trajectory. The μ* interval
/// follows SALib: `bootstrap` resamples of the trajectories with replacement give μ*
/// values whose standard deviation s (ddof = 0) yields the normal-approximation interval
/// μ* ± 1.959964 · s (symmetric, so it can reach below 0); with `bootstrap` = 0 it is NaN.
/// Errors when `y` does not have one finite value per row or the design is inconsistent.
pub fn morris_analyze(
    design: &MorrisDesign,
    y: &[f64],
    bootstrap: usize,
    seed: u64,
) -> Result<MorrisIndices, Error> {
    check_design(design)?;
    if y.len() != design.len() {
        return Err(Error::input(format!(
            "morris: {} outputs for a design of {} rows; need one output per row",
            y.len(),
            design.len()
        )));
    }
    if let Some((j, v)) = y.iter().enumerate().find(|(_, v)| !v.is_finite()) {
        return Err(Error::input(format!(
            "morris: output {j} = {v}; all outputs must be finite"
        )));
    }
    let (r, d) = (design.trajectories, design.d);
    // ee[i][t]: elementary effect of factor i in trajectory t.
    let mut ee = vec![vec![0.0; r]; d];
    for (t, trajectory) in design.steps.iter().enumerate() {
        let y_t = &y[t * (d + 1)..(t + 1) * (d + 1)];
        for (j, step) in trajectory.iter().enumerate() {
            ee[step.factor][t] = f64::from(step.sign) * (y_t[j + 1] - y_t[j]) / design.delta;
        }
    }
    let rf = r as f64;
    let mu: Vec<f64> = ee.iter().map(|e| e.iter().sum::<f64>() / rf).collect();
    let mu_star: Vec<f64> = ee
        .iter()
        .map(|e| e.iter().map(|x| x.abs()).sum::<f64>() / rf)
        .collect();
    let sigma = ee
        .iter()
        .zip(&mu)
        .map(|(e, m)| (e.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (rf - 1.0)).sqrt())
        .collect();

    let mut boot = vec![Vec::with_capacity(bootstrap); d];
    let mut rng = SplitMix64::new(seed);
    let mut idx = vec![0usize; r];
    for _ in 0..bootstrap {
        for k in idx.iter_mut() {
            *k = rng.below(r);
        }
        for (b, e) in boot.iter_mut().zip(&ee) {
            b.push(idx.iter().map(|&t| e[t].abs()).sum::<f64>() / rf);
        }
    }
    let mu_star_ci = boot
        .iter()
        .zip(&mu_star)
        .map(|(b, &m)| {
            if b.is_empty() {
                return (f64::NAN, f64::NAN);
            }
            let n = b.len() as f64;
            let mean = b.iter().sum::<f64>() / n;
            let s = (b.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n).sqrt();
            (m - Z_975 * s, m + Z_975 * s)
        })
        .collect();
    Ok(MorrisIndices {
        mu,
        mu_star,
        sigma,
        mu_star_ci,
    })
}

/// Checks the invariants `morris_analyze` relies on, since the design's fields are public.
fn check_design(m: &MorrisDesign) -> Result<(), Error> {
    let bad = |what: String| Err(Error::input(format!("morris: inconsistent design: {what}")));
    if m.trajectories < 2 || m.d == 0 {
        return bad(format!(
            "{} trajectories of {} factors; need ≥ 2 trajectories and ≥ 1 factor",
            m.trajectories, m.d
        ));
    }
    if !(m.delta.is_finite() && m.delta > 0.0) {
        return bad(format!("Δ = {}; need a finite Δ > 0", m.delta));
    }
    if m.trajectories.checked_mul(m.d + 1) != Some(m.points.len()) {
        return bad(format!(
            "{} points for {} trajectories of {} factors; need trajectories · (d + 1)",
            m.points.len(),
            m.trajectories,
            m.d
        ));
    }
    if m.steps.len() != m.trajectories {
        return bad(format!(
            "{} step lists for {} trajectories",
            m.steps.len(),
            m.trajectories
        ));
    }
    for (t, trajectory) in m.steps.iter().enumerate() {
        let mut seen = vec![false; m.d];
        if trajectory.len() != m.d {
            return bad(format!(
                "trajectory {t} has {} steps; need d = {}",
                trajectory.len(),
                m.d
            ));
        }
        for s in trajectory {
            if s.factor >= m.d || seen[s.factor] || s.sign.abs() != 1 {
                return bad(format!(
                    "trajectory {t}: step {s:?}; each factor 0..{} must move once, sign ±1",
                    m.d
                ));
            }
            seen[s.factor] = true;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn trajectories_are_one_at_a_time_on_the_grid() {
        let (r, d, p) = (20, 5, 6);
        let m = morris(r, d, p, 3).unwrap();
        assert_eq!(
            (m.len(), m.trajectories, m.d, m.levels),
            (r * (d + 1), r, d, p)
        );
        assert!((m.delta - 0.6).abs() < 1e-15);
        for x in m.points.iter().flatten() {
            let k = x * (p - 1) as f64;
            assert!(
                (0.0..=1.0).contains(x) && (k - k.round()).abs() < 1e-12,
                "{x}"
            );
        }
        for t in 0..r {
            let pts = &m.points[t * (d + 1)..(t + 1) * (d + 1)];
            let mut moved = vec![false; d];
            for (j, s) in m.steps[t].iter().enumerate() {
                for (i, (after, before)) in pts[j + 1].iter().zip(&pts[j]).enumerate() {
                    let change = after - before;
                    if i == s.factor {
                        assert!((change - f64::from(s.sign) * m.delta).abs() < 1e-12);
                    } else {
                        assert_eq!(change, 0.0);
                    }
                }
                moved[s.factor] = true;
            }
            assert!(moved.iter().all(|&b| b));
        }
        assert_eq!(m.label(0), (0, 0));
        assert_eq!(m.label(d + 1), (1, 0));
        assert_eq!(m.labels().last(), Some((r - 1, d)));
        assert_eq!(m, morris(r, d, p, 3).unwrap());
        assert_ne!(m, morris(r, d, p, 4).unwrap());
    }

    #[test]
    fn two_levels_toggle_between_the_corners() {
        let m = morris(4, 3, 2, 1).unwrap();
        assert_eq!(m.delta, 1.0);
        assert!(m.points.iter().flatten().all(|&x| x == 0.0 || x == 1.0));
    }

    #[test]
    fn linear_function_gives_exact_effects() {
        let c = [1.5, -2.0, 0.0, 3.25, -0.125];
        let m = morris(12, c.len(), 4, 7).unwrap();
        let y: Vec<f64> = m
            .points
            .iter()
            .map(|x| x.iter().zip(&c).map(|(x, c)| x * c).sum())
            .collect();
        let s = morris_analyze(&m, &y, 100, 1).unwrap();
        for (i, &c) in c.iter().enumerate() {
            assert!(
                (s.mu_star[i] - c.abs()).abs() < 1e-12,
                "mu*[{i}] = {}",
                s.mu_star[i]
            );
            assert!((s.mu[i] - c).abs() < 1e-12, "mu[{i}] = {}", s.mu[i]);
            assert!(s.sigma[i].abs() < 1e-12, "sigma[{i}] = {}", s.sigma[i]);
            let (lo, hi) = s.mu_star_ci[i];
            assert!((lo - c.abs()).abs() < 1e-12 && (hi - c.abs()).abs() < 1e-12);
        }
        // The ignored factor.
        assert_eq!(s.mu_star[2], 0.0);
    }

    #[test]
    fn interaction_gives_spread_and_an_interval() {
        // y = x0 x1 + x2: EE of x0 is x1 (varies), of x2 is 1 (constant).
        let m = morris(50, 3, 4, 11).unwrap();
        let y: Vec<f64> = m.points.iter().map(|x| x[0] * x[1] + x[2]).collect();
        let s = morris_analyze(&m, &y, 1000, 2).unwrap();
        assert!(s.sigma[0] > 0.1 && s.sigma[1] > 0.1, "{:?}", s.sigma);
        assert!(s.sigma[2] < 1e-12 && (s.mu_star[2] - 1.0).abs() < 1e-12);
        // E|EE_0| = E[x1] over the levels visited, 0.5 by symmetry of the design.
        assert!((s.mu_star[0] - 0.5).abs() < 0.15, "{}", s.mu_star[0]);
        let (lo, hi) = s.mu_star_ci[0];
        assert!(
            lo < s.mu_star[0] && s.mu_star[0] < hi && hi - lo < 0.5,
            "{lo} {hi}"
        );
        assert_eq!(s, morris_analyze(&m, &y, 1000, 2).unwrap());
        let s0 = morris_analyze(&m, &y, 0, 2).unwrap();
        assert!(s0.mu_star_ci[0].0.is_nan());
    }

    #[test]
    fn bad_inputs_are_errors() {
        for p in [0, 1, 3, 5] {
            let e = morris(10, 3, p, 0).unwrap_err();
            assert!(
                e.message.contains(&format!("levels = {p}")),
                "{}",
                e.message
            );
        }
        assert!(morris(1, 3, 4, 0).unwrap_err().message.contains("r = 1"));
        assert!(morris(10, 0, 4, 0).is_err());
        assert!(morris(usize::MAX, 3, 4, 0).is_err());
        let m = morris(3, 2, 4, 0).unwrap();
        let e = morris_analyze(&m, &[0.0; 8], 10, 0).unwrap_err();
        assert!(e.message.contains("8 outputs"), "{}", e.message);
        let mut y = vec![0.0; 9];
        y[4] = f64::INFINITY;
        assert!(morris_analyze(&m, &y, 10, 0)
            .unwrap_err()
            .message
            .contains("output 4"));
        let mut broken = m.clone();
        broken.steps[1][0].factor = broken.steps[1][1].factor;
        assert!(morris_analyze(&broken, &[0.0; 9], 10, 0).is_err());
        let mut broken = m.clone();
        broken.points.pop();
        assert!(morris_analyze(&broken, &[0.0; 8], 10, 0).is_err());
    }
}
