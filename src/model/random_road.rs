//! The random roads as functions of (seed, time) alone: a road realisation never depends on the
//! step, on the batch or on the backend's step count (docs/model.md, "Roads").
//!
//! Each road is a linear filter of white noise (docs/model.md §4), sampled *exactly* on a fixed grid
//! of its own and interpolated in between:
//!
//! - `random`: the 2nd-order Butterworth low-pass z̈ + √2 ω_c ż + ω_c² z = ω_c² g w(t) of
//!   unit-intensity white noise w, g = road_rms √(2√2/ω_c) so that the stationary RMS is
//!   `road_rms`. Grid spacing h = 1/(32 f_c) in time; the state x = (z, ż) at the grid points
//!   follows the exact discretisation x_{m+1} = Φ x_m + L n_m, Φ = e^{Ah}, L Lᵀ = ∫₀^h e^{As} B
//!   Bᵀ e^{Aᵀs} ds (Van Loan's method), n_m two standard normals; between grid points the road
//!   is the cubic Hermite interpolant of (z, ż) at both ends, so z and ż are continuous and z̈
//!   is piecewise linear.
//! - `iso8608`: the first-order shaping filter ż = −2π n_c V z + π n₀ √(2 G_d(n₀) V) w(t) on a
//!   spatial grid of 0.05 m (10 cycles/m, the top of ISO 8608's band), i.e. h = 0.05 m / V in
//!   time; exact discretisation z_{m+1} = φ z_m + s n_m with φ = e^{−ah}, s = b √((1 − φ²)/2a);
//!   linear interpolation in between (the filter's path has no derivative).
//!
//! Both start at rest, x₀ = 0, at t = 0 (the settle time removes the transient) and are zero
//! before it (the rear wheels of the seven-DOF car read the front profile a wheelbase later,
//! t − (a + b)/V). The normals are the counter-based [`white_noise`] of (seed, stream, m): the
//! quarter car and the left track use streams 0 and 1, the right track streams 2 and 3.
//!
//! Times become grid positions in 32.64 fixed point ([`grid_position`]): step k's stage time
//! (k + stage)·dt is k·(dt/h) + stage·(dt/h) formed in integers, so that the same time at dt
//! and dt/2 lands on the same position to 2⁻⁵³, whatever k.

use super::coeffs::{Coeffs, Road};
use super::road::white_noise;
use crate::params::{Param, ParamValues};
use nalgebra::{Matrix2, Matrix4};

/// Grid points per period of the random road's cut-off.
pub const RANDOM_GRID_PER_CUTOFF: f64 = 32.0;
/// The ISO 8608 road's grid spacing along the road, m.
pub const ISO_GRID_SPACING: f64 = 0.05;

/// One track's position on its grid: the interval j and the fraction τ ∈ [0, 1) into it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GridPosition {
    pub j: u32,
    pub tau: f64,
}

/// A 32.64 fixed-point number of grid intervals, as the (integer, high, low) words of Coeffs.
pub fn fixed_words(x: f64) -> (u32, u32, u32) {
    if x.is_nan() || x < 0.0 || x >= u32::MAX as f64 {
        return (u32::MAX, u32::MAX, u32::MAX);
    }
    let whole = x.floor();
    let frac = ((x - whole) * 2f64.powi(64)).min(u64::MAX as f64) as u64;
    (whole as u32, (frac >> 32) as u32, frac as u32)
}

fn fixed(int: u32, hi: u32, lo: u32) -> u128 {
    ((int as u128) << 64) | ((hi as u128) << 32) | lo as u128
}

/// The grid position of step k's stage time (stage ∈ {0, ½, 1}), `lagged` by the rear
/// wheels' delay; None before t = 0.
pub fn grid_position(c: &Coeffs, k: u64, stage: f64, lagged: bool) -> Option<GridPosition> {
    let rate = fixed(c.road_grid_int, c.road_grid_hi, c.road_grid_lo);
    let offset = if stage == 1.0 {
        rate
    } else if stage == 0.5 {
        rate >> 1
    } else {
        0
    };
    // Modulo 2⁹⁶, as the GPU's three words: j fits a u32 for every window the plan allows.
    let mask = (1u128 << 96) - 1;
    let pos = ((k as u128 * rate) & mask) + offset;
    let lag = if lagged {
        fixed(c.road_lag_int, c.road_lag_hi, c.road_lag_lo)
    } else {
        0
    };
    let p = pos.checked_sub(lag)?;
    Some(GridPosition {
        j: (p >> 64) as u32,
        tau: (p as u64) as f64 * 2f64.powi(-64),
    })
}

/// The grid spacing of a random road in seconds (its time grid, or its spatial grid at the
/// vehicle speed).
pub fn grid_spacing(road: Road, p: &ParamValues) -> f64 {
    match road {
        Road::Iso8608 => ISO_GRID_SPACING / p[Param::VehicleSpeed],
        _ => 1.0 / (RANDOM_GRID_PER_CUTOFF * p[Param::RoadCutoff]),
    }
}

/// The largest step at which a random road's stage samples are never more than one grid
/// interval apart (stage times advance by dt/2): 2h. Part of every instance's step limit, so
/// that the step resolves the road (and the GPU advances its generator by at most one interval
/// per sample, without a loop).
pub fn max_step(road: Road, p: &ParamValues) -> Option<f64> {
    matches!(road, Road::Random | Road::Iso8608).then(|| 2.0 * grid_spacing(road, p))
}

/// The one-sided power spectral density (m²/Hz) of a random road's displacement at frequency
/// f (Hz), as its shaping filter defines it for unit-intensity white noise (two-sided density 1,
/// one-sided 2): `random`, 2g² / (1 + (f/f_c)⁴) with g as above, whose integral is road_rms²;
/// `iso8608`, 2b² / (a² + (2πf)²), which is ISO 8608's G_d(n₀)(n/n₀)⁻² / V at n = f/V above the
/// cut-on. `None` for the deterministic roads. The grid's interpolation departs from it only
/// near the grid's own frequency, 1/h.
pub fn spectral_density(road: Road, p: &ParamValues, f: f64) -> Option<f64> {
    use std::f64::consts::PI;
    match road {
        Road::Random => {
            let fc = p[Param::RoadCutoff];
            let g2 = p[Param::RoadRms].powi(2) * 2.0 * 2f64.sqrt() / (2.0 * PI * fc);
            Some(2.0 * g2 / (1.0 + (f / fc).powi(4)))
        }
        Road::Iso8608 => {
            let speed = p[Param::VehicleSpeed];
            let a = 2.0 * PI * p[Param::RoadCutOn] * speed;
            let b2 = (PI * super::coeffs::ISO_N0).powi(2)
                * 2.0
                * super::coeffs::iso8608_gd0(p[Param::RoadClass])
                * speed;
            Some(2.0 * b2 / (a * a + (2.0 * PI * f).powi(2)))
        }
        Road::Sine | Road::Bump => None,
    }
}

/// The exact one-interval recursion of a random road: Φ (row-major) and the Cholesky factor of
/// the interval's noise covariance, (l00, l10, l11).
pub fn recursion(road: Road, p: &ParamValues, h: f64) -> ([f64; 4], [f64; 3]) {
    match road {
        Road::Iso8608 => {
            let speed = p[Param::VehicleSpeed];
            let a = 2.0 * std::f64::consts::PI * p[Param::RoadCutOn] * speed;
            let b = std::f64::consts::PI
                * super::coeffs::ISO_N0
                * (2.0 * super::coeffs::iso8608_gd0(p[Param::RoadClass]) * speed).sqrt();
            let phi = (-a * h).exp();
            // (1 − φ²) without cancellation where a·h is small.
            let s = b * (-(-2.0 * a * h).exp_m1() / (2.0 * a)).sqrt();
            ([phi, 0.0, 0.0, 0.0], [s, 0.0, 0.0])
        }
        _ => {
            let wc = 2.0 * std::f64::consts::PI * p[Param::RoadCutoff];
            let g = p[Param::RoadRms] * (2.0 * 2f64.sqrt() / wc).sqrt();
            let a = Matrix2::new(0.0, 1.0, -wc * wc, -2f64.sqrt() * wc);
            let q = wc * wc * g;
            // Van Loan: exp([[−A, B Bᵀ], [0, Aᵀ]] h) = [[·, Φ⁻¹Q], [0, Φᵀ]].
            let mut m = Matrix4::zeros();
            m.fixed_view_mut::<2, 2>(0, 0).copy_from(&(-a * h));
            m[(1, 3)] = q * q * h;
            m.fixed_view_mut::<2, 2>(2, 2)
                .copy_from(&(a.transpose() * h));
            let e = m.exp();
            let phi: Matrix2<f64> = e.fixed_view::<2, 2>(2, 2).transpose();
            let cov = phi * e.fixed_view::<2, 2>(0, 2);
            // Symmetrise the rounding before the factor.
            let (c00, c10, c11) = (cov[(0, 0)], 0.5 * (cov[(1, 0)] + cov[(0, 1)]), cov[(1, 1)]);
            let l00 = c00.max(0.0).sqrt();
            let l10 = if l00 > 0.0 { c10 / l00 } else { 0.0 };
            let l11 = (c11 - l10 * l10).max(0.0).sqrt();
            (
                [phi[(0, 0)], phi[(0, 1)], phi[(1, 0)], phi[(1, 1)]],
                [l00, l10, l11],
            )
        }
    }
}

/// One track's generator: the grid interval j it stands on and the road state (z, ż) at its
/// two ends.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Track {
    pub j: u32,
    pub a: [f64; 2],
    pub b: [f64; 2],
}

/// x_{m+1} = Φ x_m + L n_m for the noise streams of `track` (0 or 1).
fn next(c: &Coeffs, x: [f64; 2], track: u32, m: u32) -> [f64; 2] {
    let n0 = white_noise(c.road_seed, 2 * track, m);
    let n1 = if c.road == Road::Random as u32 {
        white_noise(c.road_seed, 2 * track + 1, m)
    } else {
        0.0
    };
    [
        c.road_phi00 * x[0] + c.road_phi01 * x[1] + c.road_l00 * n0,
        c.road_phi10 * x[0] + c.road_phi11 * x[1] + c.road_l10 * n0 + c.road_l11 * n1,
    ]
}

/// The generator at interval 0: x₀ = 0 and x₁.
pub fn track_start(c: &Coeffs, track: u32) -> Track {
    Track {
        j: 0,
        a: [0.0; 2],
        b: next(c, [0.0; 2], track, 0),
    }
}

/// The road (z, ż, z̈) at a grid position, advancing the generator to it (positions only grow).
/// Within the step limit ([`max_step`]) a sample is at most one interval past the previous
/// one, and the GPU twin (`road_sample`, `road_advance`) advances once with an `if`, and not at
/// all at stage 0 (`stage_samples` in road.wgsl); this loop gives the same road there and stays
/// right at any step (a batch built without the stability check).
pub fn sample(c: &Coeffs, g: &mut Track, track: u32, at: Option<GridPosition>) -> [f64; 3] {
    let Some(pos) = at else {
        return [0.0; 3];
    };
    while g.j < pos.j {
        g.j += 1;
        g.a = g.b;
        g.b = next(c, g.b, track, g.j);
    }
    between(c, g.a, g.b, pos.tau)
}

/// The road at fraction t of the interval from grid point a to grid point b: cubic Hermite for
/// `random`, linear for `iso8608` (twin of `road_between` in road.wgsl).
pub fn between(c: &Coeffs, a: [f64; 2], b: [f64; 2], t: f64) -> [f64; 3] {
    // 1/h is precomputed: no step divides by it.
    let (h, inv_h) = (c.road_h, c.road_inv_h);
    if c.road == Road::Iso8608 as u32 {
        let (z0, z1) = (a[0], b[0]);
        return [z0 + t * (z1 - z0), (z1 - z0) * inv_h, 0.0];
    }
    // Cubic Hermite basis on [0, 1] and its derivatives.
    let (t2, t3) = (t * t, t * t * t);
    let (h00, h10, h01, h11) = (
        2.0 * t3 - 3.0 * t2 + 1.0,
        t3 - 2.0 * t2 + t,
        -2.0 * t3 + 3.0 * t2,
        t3 - t2,
    );
    let (d00, d10, d01, d11) = (
        6.0 * t2 - 6.0 * t,
        3.0 * t2 - 4.0 * t + 1.0,
        -6.0 * t2 + 6.0 * t,
        3.0 * t2 - 2.0 * t,
    );
    let (s00, s10, s01, s11) = (
        12.0 * t - 6.0,
        6.0 * t - 4.0,
        -12.0 * t + 6.0,
        6.0 * t - 2.0,
    );
    let (za, va, zb, vb) = (a[0], a[1], b[0], b[1]);
    [
        h00 * za + h10 * h * va + h01 * zb + h11 * h * vb,
        (d00 * za + d01 * zb) * inv_h + d10 * va + d11 * vb,
        ((s00 * za + s01 * zb) * inv_h + s10 * va + s11 * vb) * inv_h,
    ]
}

/// Which of the three stage times (0, ½, 1) an RK4 stage is at.
pub fn stage_index(stage: f64) -> usize {
    if stage == 0.0 {
        0
    } else if stage == 1.0 {
        2
    } else {
        1
    }
}

/// The road of one track at the three stage times of step k (0, ½, 1), advancing its generator.
pub fn stage_samples(c: &Coeffs, g: &mut Track, track: u32, k: u64, lagged: bool) -> [[f64; 3]; 3] {
    [0.0, 0.5, 1.0].map(|stage| sample(c, g, track, grid_position(c, k, stage, lagged)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fixed_point_positions_agree_at_dt_and_half_dt() {
        let modes = crate::model::Modes::quarter_car(crate::model::Control::Passive, Road::Random);
        let mut c = super::super::coeffs::build(modes, &ParamValues::default(), 1e-4, (0, 10));
        let rate = 0.037_123_456_789;
        (c.road_grid_int, c.road_grid_hi, c.road_grid_lo) = fixed_words(rate);
        let mut half = c;
        (half.road_grid_int, half.road_grid_hi, half.road_grid_lo) = fixed_words(rate / 2.0);
        for k in [0u64, 1, 17, 99_999, 9_999_999] {
            let a = grid_position(&c, k, 0.5, false).unwrap();
            let b = grid_position(&half, 2 * k + 1, 0.0, false).unwrap();
            assert_eq!(a.j, b.j);
            assert!((a.tau - b.tau).abs() < 1e-12, "{k}: {} {}", a.tau, b.tau);
            let exact = (k as f64 + 0.5) * rate;
            assert_eq!(a.j, exact.floor() as u32);
            assert!((a.tau - exact.fract()).abs() < 1e-6);
        }
    }

    #[test]
    fn a_step_starts_where_the_last_one_ended_so_stage_zero_never_advances() {
        // The GPU kernel samples stage 0 without advancing the generator (road.wgsl,
        // stage_samples) because stage 0 of step k is stage 1 of step k − 1, the same integers,
        // and the generator already holds that interval. This checks the identity on the
        // positions as the reference forms them, and that the reference's generator, advanced
        // stage by stage, never moves at a stage 0 and never by more than one interval at a
        // stage (what the kernel's `if` allows); rates up to the step limit's 2 intervals per
        // step, lagged or not, from t = 0 and deep into a long run. The kernel's own 96-bit
        // arithmetic is held to this by the GPU tests (a skipped advance samples the wrong
        // interval).
        let modes = crate::model::Modes::quarter_car(crate::model::Control::Passive, Road::Random);
        let mut c = super::super::coeffs::build(modes, &ParamValues::default(), 1e-4, (0, 10));
        let mut seed = 0x2545_f491_4f6c_dd1du64;
        let mut uniform = || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut advances_at_stage_zero = 0;
        let mut samples = 0;
        for case in 0..200 {
            let rate = if case == 0 { 2.0 } else { 2.0 * uniform() };
            (c.road_grid_int, c.road_grid_hi, c.road_grid_lo) = fixed_words(rate);
            (c.road_lag_int, c.road_lag_hi, c.road_lag_lo) = fixed_words(3.0 * uniform());
            let first = if case % 2 == 0 {
                0
            } else {
                1_000_000 + (uniform() * 1e6) as u64
            };
            for lagged in [false, true] {
                let mut g = track_start(&c, 0);
                if let Some(p) = grid_position(&c, first, 0.0, lagged) {
                    // A generator resumed mid-run holds its stage-0 interval (as a dispatch
                    // loads it); its points' values do not matter to this test.
                    g.j = p.j;
                }
                for k in first..first + 300 {
                    if k > 0 {
                        let end = grid_position(&c, k - 1, 1.0, lagged);
                        let start = grid_position(&c, k, 0.0, lagged);
                        assert_eq!(
                            end.map(|p| (p.j, p.tau.to_bits())),
                            start.map(|p| (p.j, p.tau.to_bits())),
                            "rate {rate}, step {k}"
                        );
                    }
                    for stage in [0.0, 0.5, 1.0] {
                        let before = g.j;
                        let pos = grid_position(&c, k, stage, lagged);
                        sample(&c, &mut g, 0, pos);
                        samples += 1;
                        if stage == 0.0 && g.j != before {
                            advances_at_stage_zero += 1;
                        }
                        // And no stage is more than one interval past the one before.
                        assert!(g.j - before <= 1, "rate {rate}, step {k}, stage {stage}");
                    }
                }
            }
        }
        assert_eq!(advances_at_stage_zero, 0, "of {samples} samples");
    }

    #[test]
    fn the_random_road_recursion_keeps_the_stationary_variance() {
        // P = Φ P Φᵀ + L Lᵀ holds for the stationary covariance of the continuous filter,
        // whose z variance is road_rms² (the recursion is exact, not an approximation).
        let mut p = ParamValues::default();
        p[Param::RoadRms] = 0.004;
        p[Param::RoadCutoff] = 20.0;
        let h = grid_spacing(Road::Random, &p);
        let (f, l) = recursion(Road::Random, &p, h);
        let phi = Matrix2::new(f[0], f[1], f[2], f[3]);
        let ll = Matrix2::new(l[0], 0.0, l[1], l[2]);
        let q = ll * ll.transpose();
        let mut cov = Matrix2::zeros();
        for _ in 0..20_000 {
            cov = phi * cov * phi.transpose() + q;
        }
        let rel = (cov[(0, 0)].sqrt() - 0.004).abs() / 0.004;
        assert!(rel < 1e-9, "stationary rms off by {rel:e}");
        // The Lyapunov equation A P + P Aᵀ + B Bᵀ = 0 of this filter gives P_żż = ω_c² P_zz
        // and P_zż = 0.
        let wc = 2.0 * std::f64::consts::PI * 20.0;
        let rel_v = (cov[(1, 1)] - wc * wc * cov[(0, 0)]).abs() / cov[(1, 1)];
        assert!(rel_v < 1e-9, "ż variance off by {rel_v:e}");
        assert!(cov[(0, 1)].abs() < 1e-9 * cov[(1, 1)].sqrt() * cov[(0, 0)].sqrt());
    }
}
