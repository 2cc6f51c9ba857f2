//! Sampling designs in the unit hypercube: full grids, plain random, Latin hypercube,
//! Owen-scrambled Sobol' points and the Saltelli (A, B, AB) design, plus the seedable
//! SplitMix64 generator they share and [`map_unit`] to map a coordinate onto a range.

use crate::error::Error;
use std::fmt;

/// Largest sample index `sobol_burley::sample` supports: its sequences have at most 2^16 points.
pub const SOBOL_MAX_POINTS: usize = 1 << 16;

/// Number of dimensions `sobol_burley::sample` provides (it panics beyond them).
pub const SOBOL_MAX_DIMENSIONS: usize = sobol_burley::NUM_DIMENSIONS as usize;

/// Most points [`grid`] builds; a larger full grid could never be evaluated anyway.
pub const GRID_MAX_POINTS: usize = u32::MAX as usize;

pub use crate::numerics::unit::{map_unit, unit_of};

/// Checks that [`map_unit`] can map onto `from`..`to`: finite ends and, for a log scale,
/// both ends > 0. `name` names the range in the error message.
pub fn check_range(name: &str, from: f64, to: f64, log: bool) -> Result<(), Error> {
    if !from.is_finite() || !to.is_finite() {
        return Err(Error::input(format!(
            "{name}: range from = {from} to = {to} must have finite ends"
        )));
    }
    if log && (from <= 0.0 || to <= 0.0) {
        return Err(Error::input(format!(
            "{name}: a log-scale range needs both ends > 0, got from = {from}, to = {to}"
        )));
    }
    Ok(())
}

/// SplitMix64 (Steele, Lea & Flood 2014): a tiny, seedable, deterministic 64-bit generator,
/// used for the random and Latin hypercube designs, Morris trajectories and bootstraps.
#[derive(Clone, Debug)]
pub struct SplitMix64 {
    state: u64,
}

impl SplitMix64 {
    /// A generator whose whole stream is fixed by `seed`.
    pub fn new(seed: u64) -> SplitMix64 {
        SplitMix64 { state: seed }
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// A uniform number in [0, 1) with 53 random bits.
    pub fn next_f64(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// A uniform integer in 0..n without modulo bias (Lemire 2019); 0 when `n` is 0.
    pub fn below(&mut self, n: usize) -> usize {
        let n = n as u64;
        if n == 0 {
            return 0;
        }
        // 2^64 mod n: products whose low half falls below it are rejected.
        let threshold = n.wrapping_neg() % n;
        loop {
            let m = u128::from(self.next_u64()) * u128::from(n);
            if (m as u64) >= threshold {
                return (m >> 64) as usize;
            }
        }
    }

    /// Shuffles `v` uniformly in place (Fisher–Yates).
    pub fn shuffle<T>(&mut self, v: &mut [T]) {
        for i in (1..v.len()).rev() {
            let j = self.below(i + 1);
            v.swap(i, j);
        }
    }
}

/// The largest f64 below 1, so that stratified points stay in [0, 1).
const BELOW_ONE: f64 = 1.0 - f64::EPSILON / 2.0;

/// Full cartesian grid with `steps` points per dimension at i/(steps − 1) (0.5 when
/// `steps` = 1), the first dimension varying slowest. Errors when `steps` or `d` is 0 or
/// the grid would have more than [`GRID_MAX_POINTS`] points.
pub fn grid(steps: usize, d: usize) -> Result<Vec<Vec<f64>>, Error> {
    if steps == 0 {
        return Err(Error::input(
            "grid: steps = 0; need at least 1 step per dimension",
        ));
    }
    if d == 0 {
        return Err(Error::input("grid: d = 0 dimensions; need at least 1"));
    }
    let total = u32::try_from(d)
        .ok()
        .and_then(|e| steps.checked_pow(e))
        .filter(|&t| t <= GRID_MAX_POINTS)
        .ok_or_else(|| {
            Error::input(format!(
                "grid: steps = {steps} in d = {d} dimensions gives steps^d points, more than \
                 the {GRID_MAX_POINTS} allowed"
            ))
        })?;
    let level = |i: usize| {
        if steps == 1 {
            0.5
        } else {
            i as f64 / (steps - 1) as f64
        }
    };
    let mut points = Vec::with_capacity(total);
    for k in 0..total {
        let mut point = vec![0.0; d];
        let mut rest = k;
        // The last dimension is the fastest digit of k in base `steps`.
        for x in point.iter_mut().rev() {
            *x = level(rest % steps);
            rest /= steps;
        }
        points.push(point);
    }
    Ok(points)
}

/// `n` independent uniform points in [0, 1)^d from a SplitMix64 stream seeded with `seed`.
pub fn random(n: usize, d: usize, seed: u64) -> Vec<Vec<f64>> {
    let mut rng = SplitMix64::new(seed);
    (0..n)
        .map(|_| (0..d).map(|_| rng.next_f64()).collect())
        .collect()
}

/// Latin hypercube of `n` points in [0, 1)^d: in every dimension each of the n bins
/// [k/n, (k+1)/n) holds exactly one point, bins are matched across dimensions by independent
/// random permutations and each point lies uniformly at random inside its bin.
pub fn lhs(n: usize, d: usize, seed: u64) -> Vec<Vec<f64>> {
    let mut rng = SplitMix64::new(seed);
    let mut points = vec![vec![0.0; d]; n];
    let mut bins: Vec<usize> = (0..n).collect();
    for j in 0..d {
        rng.shuffle(&mut bins);
        for (point, &bin) in points.iter_mut().zip(&bins) {
            let x = (bin as f64 + rng.next_f64()) / n as f64;
            point[j] = x.min(BELOW_ONE);
        }
    }
    points
}

/// Folds a 64-bit seed into the 32-bit seed `sobol_burley` takes (seeds below 2^32 are
/// passed unchanged).
fn sobol_seed(seed: u64) -> u32 {
    (seed ^ (seed >> 32)) as u32
}

fn check_sobol_size(what: &str, n: usize, dims: usize) -> Result<(), Error> {
    if n > SOBOL_MAX_POINTS {
        return Err(Error::input(format!(
            "{what}: n = {n} points is more than the Sobol' sequence provides (at most \
             {SOBOL_MAX_POINTS} = 2^16)"
        )));
    }
    if dims > SOBOL_MAX_DIMENSIONS {
        return Err(Error::input(format!(
            "{what}: needs {dims} Sobol' dimensions, more than the {SOBOL_MAX_DIMENSIONS} \
             the sequence provides"
        )));
    }
    Ok(())
}

/// The first `n` points of an Owen-scrambled Sobol' sequence in [0, 1)^d (Burley 2020,
/// `sobol_burley`), scrambled by `seed`. Needs 1 ≤ d ≤ [`SOBOL_MAX_DIMENSIONS`] and
/// n ≤ [`SOBOL_MAX_POINTS`]; powers of two give the best balance.
pub fn sobol(n: usize, d: usize, seed: u64) -> Result<Vec<Vec<f64>>, Error> {
    if d == 0 {
        return Err(Error::input("sobol: d = 0 dimensions; need at least 1"));
    }
    check_sobol_size("sobol", n, d)?;
    Ok(sobol_block(n, 0, d, sobol_seed(seed)))
}

/// Points 0..n of Sobol' dimensions `first..first + d` (sizes already checked).
fn sobol_block(n: usize, first: usize, d: usize, seed: u32) -> Vec<Vec<f64>> {
    (0..n)
        .map(|i| {
            (first..first + d)
                .map(|j| f64::from(sobol_burley::sample(i as u32, j as u32, seed)))
                .collect()
        })
        .collect()
}

/// The Saltelli (2010) design for first- and total-order Sobol' indices: N base points A,
/// N independent points B and, for each input i, AB\[i\] = A with column i taken from B.
#[derive(Clone, Debug, PartialEq)]
pub struct SaltelliDesign {
    /// Matrix A: N rows of d coordinates.
    pub a: Vec<Vec<f64>>,
    /// Matrix B: N rows of d coordinates.
    pub b: Vec<Vec<f64>>,
    /// `ab[i]`: A with column i replaced by column i of B (d matrices of N rows).
    pub ab: Vec<Vec<Vec<f64>>>,
}

/// Which of the Saltelli matrices a row belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SaltelliBlock {
    /// Matrix A.
    A,
    /// Matrix B.
    B,
    /// Matrix AB with the given column taken from B.
    Ab(usize),
}

impl fmt::Display for SaltelliBlock {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SaltelliBlock::A => f.write_str("A"),
            SaltelliBlock::B => f.write_str("B"),
            SaltelliBlock::Ab(i) => write!(f, "AB:{i}"),
        }
    }
}

/// One row of a Saltelli design in batch order, with where it came from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SaltelliRow<'a> {
    /// The matrix; its `Display` is the samples.csv label `"A"`, `"B"` or `"AB:<index>"`.
    pub block: SaltelliBlock,
    /// Row index inside that matrix (0..N).
    pub row: usize,
    /// The point in [0, 1)^d.
    pub point: &'a [f64],
}

impl SaltelliRow<'_> {
    /// The samples.csv label: `"A"`, `"B"` or `"AB:<index>"`.
    pub fn label(&self) -> String {
        self.block.to_string()
    }
}

/// Output values of a Saltelli batch split back into the matrices (see
/// [`SaltelliDesign::split_outputs`]).
pub type SaltelliOutputs = (Vec<f64>, Vec<f64>, Vec<Vec<f64>>);

impl SaltelliDesign {
    /// Number of base points N.
    pub fn n(&self) -> usize {
        self.a.len()
    }

    /// Number of inputs d.
    pub fn d(&self) -> usize {
        self.ab.len()
    }

    /// Number of rows to evaluate: N (d + 2).
    pub fn len(&self) -> usize {
        self.a.len() + self.b.len() + self.ab.iter().map(Vec::len).sum::<usize>()
    }

    /// True when the design has no rows.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// All rows in batch order A, B, AB:0, AB:1, …, each with its label.
    pub fn rows(&self) -> impl Iterator<Item = SaltelliRow<'_>> + '_ {
        tag_rows(SaltelliBlock::A, &self.a)
            .chain(tag_rows(SaltelliBlock::B, &self.b))
            .chain(
                self.ab
                    .iter()
                    .enumerate()
                    .flat_map(|(i, m)| tag_rows(SaltelliBlock::Ab(i), m)),
            )
    }

    /// Splits outputs `y` of the rows in [`rows`](Self::rows) order into (f_A, f_B, f_AB),
    /// ready for `sobol_analyze`. Errors when `y` does not have [`len`](Self::len) values.
    pub fn split_outputs(&self, y: &[f64]) -> Result<SaltelliOutputs, Error> {
        let n = self.n();
        if y.len() != self.len() || self.b.len() != n || self.ab.iter().any(|m| m.len() != n) {
            return Err(Error::input(format!(
                "saltelli: {} outputs for a design of {} rows (N = {n}, d = {}); need one \
                 output per row",
                y.len(),
                self.len(),
                self.d()
            )));
        }
        let f_a = y[..n].to_vec();
        let f_b = y[n..2 * n].to_vec();
        let f_ab = y[2 * n..].chunks(n).map(<[f64]>::to_vec).collect();
        Ok((f_a, f_b, f_ab))
    }
}

/// The rows of one Saltelli matrix, tagged with the matrix they belong to.
fn tag_rows(block: SaltelliBlock, m: &[Vec<f64>]) -> impl Iterator<Item = SaltelliRow<'_>> + '_ {
    m.iter().enumerate().map(move |(row, p)| SaltelliRow {
        block,
        row,
        point: p.as_slice(),
    })
}

/// Builds the Saltelli design from one 2d-dimensional Owen-scrambled Sobol' sequence
/// (A = its first d dimensions, B = the last d). Needs N a power of two in 2..=2^16 and
/// 1 ≤ d ≤ [`SOBOL_MAX_DIMENSIONS`]/2.
pub fn saltelli(n: usize, d: usize, seed: u64) -> Result<SaltelliDesign, Error> {
    if !n.is_power_of_two() || n < 2 {
        return Err(Error::input(format!(
            "saltelli: N = {n} base points; N must be a power of two, e.g. 1024 \
             (2 ..= {SOBOL_MAX_POINTS})"
        )));
    }
    if d == 0 {
        return Err(Error::input("saltelli: d = 0 inputs; need at least 1"));
    }
    if d > SOBOL_MAX_DIMENSIONS / 2 {
        return Err(Error::input(format!(
            "saltelli: d = {d} inputs needs 2d = {} Sobol' dimensions; at most {} inputs \
             (the sequence has {SOBOL_MAX_DIMENSIONS} dimensions)",
            2 * d,
            SOBOL_MAX_DIMENSIONS / 2
        )));
    }
    check_sobol_size("saltelli", n, 2 * d)?;
    let seed = sobol_seed(seed);
    let a = sobol_block(n, 0, d, seed);
    let b = sobol_block(n, d, d, seed);
    let ab = (0..d)
        .map(|i| {
            a.iter()
                .zip(&b)
                .map(|(ra, rb)| {
                    let mut row = ra.clone();
                    row[i] = rb[i];
                    row
                })
                .collect()
        })
        .collect();
    Ok(SaltelliDesign { a, b, ab })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn in_unit(points: &[Vec<f64>]) -> bool {
        points.iter().flatten().all(|&x| (0.0..1.0).contains(&x))
    }

    #[test]
    fn unit_of_inverts_map_unit() {
        for (from, to, log) in [(2e-5, 1e-3, true), (-1.0, 3.0, false)] {
            for u in [0.0, 0.3, 1.0, 1.7, -0.4] {
                let v = map_unit(u, from, to, log);
                assert!(
                    (unit_of(v, from, to, log) - u).abs() < 1e-12,
                    "{u} {from} {to}"
                );
            }
        }
        assert!(unit_of(-1.0, 1.0, 2.0, true).is_nan());
    }

    #[test]
    fn map_unit_linear_and_log() {
        assert_eq!(map_unit(0.0, 2.0, 10.0, false), 2.0);
        assert_eq!(map_unit(1.0, 2.0, 10.0, false), 10.0);
        assert!((map_unit(0.25, 2.0, 10.0, false) - 4.0).abs() < 1e-15);
        assert_eq!(map_unit(0.0, 0.01, 100.0, true), 0.01);
        assert_eq!(map_unit(1.0, 0.01, 100.0, true), 100.0);
        assert!((map_unit(0.5, 0.01, 100.0, true) - 1.0).abs() < 1e-12);
        assert!((map_unit(0.75, 0.01, 100.0, true) - 10.0).abs() < 1e-12);
        // Reversed ranges are allowed.
        assert!((map_unit(0.25, 10.0, 2.0, false) - 8.0).abs() < 1e-15);
        assert!(map_unit(0.5, -1.0, 1.0, true).is_nan());
        assert!(check_range("k", -1.0, 1.0, true).is_err());
        assert!(check_range("k", 1.0, f64::INFINITY, false).is_err());
        assert!(check_range("k", -1.0, 1.0, false).is_ok());
    }

    #[test]
    fn splitmix_known_values_and_below() {
        // The published SplitMix64 stream for seed 0 (Vigna's splitmix64.c).
        let mut rng = SplitMix64::new(0);
        assert_eq!(rng.next_u64(), 0xE220_A839_7B1D_CDAF);
        assert_eq!(rng.next_u64(), 0x6E78_9E6A_A1B9_65F4);
        assert_eq!(rng.next_u64(), 0x06C4_5D18_8009_454F);
        let mut rng = SplitMix64::new(7);
        let mut counts = [0usize; 3];
        for _ in 0..30_000 {
            counts[rng.below(3)] += 1;
        }
        assert!(
            counts.iter().all(|&c| (9_000..11_000).contains(&c)),
            "{counts:?}"
        );
        assert_eq!(rng.below(0), 0);
        let u = SplitMix64::new(3).next_f64();
        assert!((0.0..1.0).contains(&u));
    }

    #[test]
    fn grid_order_and_levels() {
        let g = grid(3, 2).unwrap();
        assert_eq!(g.len(), 9);
        assert_eq!(g[0], vec![0.0, 0.0]);
        assert_eq!(g[1], vec![0.0, 0.5]);
        assert_eq!(g[2], vec![0.0, 1.0]);
        assert_eq!(g[3], vec![0.5, 0.0]);
        assert_eq!(g[8], vec![1.0, 1.0]);
        assert_eq!(grid(1, 3).unwrap(), vec![vec![0.5; 3]]);
        assert!(grid(0, 2).is_err());
        assert!(grid(2, 0).is_err());
        let e = grid(10, 40).unwrap_err();
        assert!(e.message.contains("steps = 10"), "{}", e.message);
    }

    #[test]
    fn random_is_seeded_and_in_unit_cube() {
        let a = random(100, 4, 9);
        assert_eq!(a.len(), 100);
        assert!(a.iter().all(|p| p.len() == 4));
        assert!(in_unit(&a));
        assert_eq!(a, random(100, 4, 9));
        assert_ne!(a, random(100, 4, 10));
        let mean = a.iter().flatten().sum::<f64>() / 400.0;
        assert!((mean - 0.5).abs() < 0.05, "{mean}");
    }

    #[test]
    fn lhs_stratifies_every_dimension() {
        let n = 50;
        let pts = lhs(n, 3, 5);
        assert!(in_unit(&pts));
        assert_eq!(pts, lhs(n, 3, 5));
        for j in 0..3 {
            let mut bins: Vec<usize> = pts.iter().map(|p| (p[j] * n as f64) as usize).collect();
            bins.sort_unstable();
            assert_eq!(bins, (0..n).collect::<Vec<_>>(), "dimension {j}");
        }
        // Different dimensions get different permutations.
        assert_ne!(
            pts.iter()
                .map(|p| (p[0] * 50.0) as usize)
                .collect::<Vec<_>>(),
            pts.iter()
                .map(|p| (p[1] * 50.0) as usize)
                .collect::<Vec<_>>()
        );
        assert!(lhs(0, 3, 1).is_empty());
    }

    #[test]
    fn sobol_points_are_balanced_and_limited() {
        let pts = sobol(256, 5, 3).unwrap();
        assert!(in_unit(&pts));
        assert_eq!(pts, sobol(256, 5, 3).unwrap());
        assert_ne!(pts, sobol(256, 5, 4).unwrap());
        // A (0, m, s)-net property in 1D: every interval [k/256, (k+1)/256) holds one point.
        for j in 0..5 {
            let mut bins: Vec<usize> = pts.iter().map(|p| (p[j] * 256.0) as usize).collect();
            bins.sort_unstable();
            assert_eq!(bins, (0..256).collect::<Vec<_>>(), "dimension {j}");
        }
        let e = sobol(10, SOBOL_MAX_DIMENSIONS + 1, 0).unwrap_err();
        assert!(e.message.contains("257"), "{}", e.message);
        assert!(sobol(SOBOL_MAX_POINTS + 1, 2, 0).is_err());
        assert!(sobol(4, 0, 0).is_err());
        assert!(sobol(SOBOL_MAX_POINTS, SOBOL_MAX_DIMENSIONS, 0).is_ok());
    }

    #[test]
    fn saltelli_structure_and_order() {
        let s = saltelli(8, 3, 11).unwrap();
        assert_eq!((s.n(), s.d(), s.len()), (8, 3, 40));
        assert!(in_unit(&s.a) && in_unit(&s.b));
        for (i, m) in s.ab.iter().enumerate() {
            for (r, row) in m.iter().enumerate() {
                for (j, &x) in row.iter().enumerate() {
                    let want = if j == i { s.b[r][j] } else { s.a[r][j] };
                    assert_eq!(x, want);
                }
            }
        }
        let rows: Vec<_> = s.rows().collect();
        assert_eq!(rows.len(), 40);
        assert_eq!(rows[0].label(), "A");
        assert_eq!(rows[8].label(), "B");
        assert_eq!(rows[16].label(), "AB:0");
        assert_eq!(rows[39].label(), "AB:2");
        assert_eq!((rows[39].row, rows[39].point), (7, s.ab[2][7].as_slice()));
        let y: Vec<f64> = (0..40).map(f64::from).collect();
        let (fa, fb, fab) = s.split_outputs(&y).unwrap();
        assert_eq!((fa[0], fb[0], fab[0][0], fab[2][7]), (0.0, 8.0, 16.0, 39.0));
        assert!(s.split_outputs(&y[1..]).is_err());
    }

    #[test]
    fn saltelli_rejects_bad_sizes() {
        let e = saltelli(1000, 3, 0).unwrap_err();
        assert!(e.message.contains("1000"), "{}", e.message);
        assert!(
            e.message.contains("a power of two, e.g. 1024"),
            "{}",
            e.message
        );
        assert!(saltelli(1, 3, 0).is_err());
        assert!(saltelli(0, 3, 0).is_err());
        assert!(saltelli(1 << 17, 3, 0).is_err());
        assert!(saltelli(8, 0, 0).is_err());
        assert!(saltelli(8, 129, 0).unwrap_err().message.contains("129"));
        assert!(saltelli(8, 128, 0).is_ok());
    }
}
