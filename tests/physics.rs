//! Physics of docs/model.md §2–§6 on the f64 CPU reference, against things that cannot be fudged:
//! the exact linear transfer function, the closed-form static valve characteristic, the exact
//! solution of a linear ODE, convergence under dt, and the stationary statistics of the roads.

mod common;

use common::{metric, params, passive_transfer, run_cpu, run_cpu_at, spec, timing};
use frictionmap::engine::batch::{build_batch, InstanceSpec};
use frictionmap::engine::reference::integrate;
use frictionmap::model::coeffs::{build, iso8608_gd0, metrics_window, ISO_N0};
use frictionmap::model::equilibrium::initial_state;
use frictionmap::model::friction::balance_demand;
use frictionmap::model::hydraulics::{orifice_flow, orifice_flows, static_pressure, valve_command};
use frictionmap::model::metrics::{Metric, Status};
use frictionmap::model::quarter_car::{quarter_car_rhs, PA, PS, V1};
use frictionmap::model::{Control, Demand, Modes, Road};
use frictionmap::params::Param;
use std::f64::consts::PI;

#[test]
fn passive_transmissibility_equals_the_exact_transfer_function() {
    let freqs: Vec<f64> = (0..16)
        .map(|i| 0.5 * (40f64).powf(i as f64 / 15.0))
        .collect(); // 0.5–20 Hz
    let modes = Modes::quarter_car(Control::Passive, Road::Sine);
    let instances: Vec<InstanceSpec> = freqs
        .iter()
        .map(|&f| spec(modes, &[(Param::RoadFrequency, f)]))
        .collect();
    let results = run_cpu(&instances, &timing(8.0, 4.0));
    let mut worst: f64 = 0.0;
    for (f, r) in freqs.iter().zip(&results) {
        let exact = passive_transfer(&params(&[]), *f);
        let got = metric(r, Metric::Transmissibility);
        let rel = (got - exact).abs() / exact;
        worst = worst.max(rel);
        assert!(
            rel < 0.002,
            "f = {f:.3} Hz: transmissibility {got:.6} vs exact {exact:.6} ({:.3} %)",
            rel * 100.0
        );
    }
    eprintln!("passive transmissibility, 0.5–20 Hz: worst relative error {worst:.2e}");
}

/// The passive car is linear: in steady state on a sine road its body acceleration is a sine,
/// and the comfort filter scales it by |W_k(f)| (ISO 2631-1's transfer function). The VDV of a
/// sine of amplitude A over T is A (3T/8)^¼.
#[test]
fn weighted_body_acceleration_of_the_linear_car_is_scaled_by_the_standards_weighting() {
    use frictionmap::model::weighting::wk_magnitude;
    let freqs = [0.5, 0.8, 1.5, 3.0, 5.0, 8.0, 12.0, 20.0];
    let modes = Modes::quarter_car(Control::Passive, Road::Sine);
    let instances: Vec<InstanceSpec> = freqs
        .iter()
        .map(|&f| spec(modes, &[(Param::RoadFrequency, f)]))
        .collect();
    // The body mode and the 0.4 Hz high pass both decay as e^(−1.8 t): 8 s leaves e^(−14).
    let (settle, duration) = (8.0, 14.0);
    let results = run_cpu(&instances, &timing(duration, settle));
    for (&f, r) in freqs.iter().zip(&results) {
        let (plain, weighted, vdv) = (
            metric(r, Metric::BodyAccelRms),
            metric(r, Metric::BodyAccelWkRms),
            metric(r, Metric::BodyAccelVdv),
        );
        let ratio = weighted / plain;
        assert!(
            (ratio / wk_magnitude(f) - 1.0).abs() < 1e-3,
            "{f} Hz: weighted/plain {ratio} against |W_k| {}",
            wk_magnitude(f)
        );
        // The window is a whole number of road periods (docs/model.md §5).
        let window = ((duration - settle) * f + 1e-9).floor() / f;
        let expected = weighted * 2f64.sqrt() * (3.0 * window / 8.0).powf(0.25);
        assert!(
            (vdv / expected - 1.0).abs() < 1e-3,
            "{f} Hz: VDV {vdv} against {expected}"
        );
    }
}

#[test]
fn static_characteristic_inverse_round_trips() {
    let c = build(
        Modes::hydraulic_drive(Demand::Spool),
        &params(&[]),
        1e-4,
        (0, 1),
    );
    let p_s = 60e5;
    for i in 0..=200 {
        let z = c.u * (-1.0 + 2.0 * i as f64 / 200.0);
        let p = static_pressure(&c, z, p_s);
        let back = valve_command(&c, p, p_s);
        assert!(
            (back - z).abs() < 1e-9 * c.u,
            "z = {z:e}: Z(P_ss(z)) = {back:e}"
        );
    }
    // Demands outside (P_ss(−u), P_ss(u)) saturate.
    assert!((valve_command(&c, 0.0, p_s) + c.u).abs() < 1e-12 * c.u);
    assert!((valve_command(&c, p_s, p_s) - c.u).abs() < 1e-12 * c.u);
}

/// Both orifices with one shared division (1/√s₁ = √s₁·s₃/(s₁s₃)) are the orifice law of each
/// (eq. 12, q = C_q A √(2/ρ) Δp / (Δp² + p_tr²)^¼), from the laminar blend to 10⁹ Pa either
/// way, to a few ulp (the two forms round differently: 1e-14 relative).
#[test]
fn both_orifices_at_once_are_the_orifice_law_of_each() {
    let c = build(
        Modes::hydraulic_drive(Demand::Spool),
        &params(&[]),
        1e-4,
        (0, 1),
    );
    // 0.3 Pa to 3·10⁸ Pa by decades, and 10⁹ Pa, either sign; 0 and ±p_tr.
    let dps: Vec<f64> = (0..10)
        .map(|e| 0.3 * 10f64.powi(e))
        .chain([1e9, c.p_tr])
        .flat_map(|m| [m, -m])
        .chain([0.0])
        .collect();
    let (a1, a3) = (3e-6, 7e-7);
    for &dp1 in &dps {
        for &dp3 in &dps {
            let (q1, q3) = orifice_flows(&c, a1, dp1, a3, dp3);
            for (q, want) in [
                (q1, orifice_flow(&c, a1, dp1)),
                (q3, orifice_flow(&c, a3, dp3)),
            ] {
                assert!(
                    (q - want).abs() <= 1e-14 * want.abs(),
                    "Δp = ({dp1:e}, {dp3:e}): {q:e} against {want:e}"
                );
            }
        }
    }
}

/// The saturation fractions precomputed in Coeffs (from r(u) = 2(1 + k_ls)) give the static
/// characteristic's own end pressures P_ss(∓u), over the leakage and underlap range.
#[test]
fn precomputed_saturation_pressures_equal_the_static_characteristic_at_its_ends() {
    for k_ls in [0.0, 0.05, 0.3, 1.0, 5.0] {
        for u in [1e-5, 5e-5, 1e-3] {
            let c = build(
                Modes::hydraulic_drive(Demand::Spool),
                &params(&[(Param::KLs, k_ls), (Param::Underlap, u)]),
                1e-4,
                (0, 1),
            );
            for p_s in [2e5, 60e5, 3e7] {
                let lo = c.p_t + (p_s - c.p_t) * c.sat_lo;
                let hi = c.p_t + (p_s - c.p_t) * c.sat_hi;
                let (p_lo, p_hi) = (
                    static_pressure(&c, -c.u, p_s),
                    static_pressure(&c, c.u, p_s),
                );
                assert!(
                    (lo - p_lo).abs() <= 1e-12 * p_s,
                    "k_ls {k_ls}, u {u}: {lo} vs {p_lo}"
                );
                assert!(
                    (hi - p_hi).abs() <= 1e-12 * p_s,
                    "k_ls {k_ls}, u {u}: {hi} vs {p_hi}"
                );
            }
        }
    }
}

#[test]
fn drive_held_at_fixed_spool_positions_settles_to_the_static_characteristic() {
    let u = params(&[])[Param::Underlap];
    for frac in [-1.0, -0.6, -0.2, 0.0, 0.3, 0.7, 1.0] {
        let modes = Modes::hydraulic_drive(Demand::Spool);
        let p = params(&[
            (Param::SpoolMean, frac * u),
            (Param::SpoolAmplitude, 0.0),
            (Param::DemandFrequency, 1.0),
        ]);
        let dt = 5e-5;
        let window = metrics_window(modes, &p, dt, 0.0, 1.0);
        let c = build(modes, &p, dt, window);
        // Start far from equilibrium: chamber empty, supply at cracking pressure.
        let mut y0 = initial_state(&c);
        y0[PA] = 0.0;
        y0[PS] = c.p_c;
        let (y, status) = integrate(&c, dt, 4, &y0, |_, _, _| {});
        assert_eq!(status, Status::Ok);
        let expected = static_pressure(&c, frac * u, y[PS]);
        let rel = (y[PA] - expected).abs() / expected;
        eprintln!(
            "spool held at {frac:+.1}u: P_A {:.1} Pa, P_ss {expected:.1} Pa ({rel:.2e})",
            y[PA]
        );
        assert!(
            rel < 0.005,
            "z = {frac}u: P_A = {:.1} Pa, P_ss = {expected:.1} Pa",
            y[PA]
        );
    }
}

#[test]
fn zero_demand_gives_the_residual_pressure() {
    let modes = Modes::hydraulic_drive(Demand::Pressure);
    let inst = spec(
        modes,
        &[
            (Param::DemandMean, 0.0),
            (Param::DemandAmplitude, 0.0),
            (Param::DemandFrequency, 2.0),
        ],
    );
    let r = &run_cpu(std::slice::from_ref(&inst), &timing(1.0, 0.5))[0];
    let p_mean = metric(r, Metric::ActuatorPressureMean);
    let c = build(modes, &inst.params, 1e-4, (0, 1));
    let y0 = initial_state(&c);
    let p_ss = static_pressure(&c, -c.u, y0[PS]);
    // The blended orifice law adds ≈ 0.1 % to the turbulent P_ss(−u) (docs/model.md §6).
    assert!(
        (p_mean - p_ss).abs() / p_ss < 0.005,
        "mean {p_mean} vs P_ss(−u) {p_ss}"
    );
    eprintln!(
        "zero demand: mean P_A {p_mean:.1} Pa, P_ss(−u) {p_ss:.1} Pa, P_s {:.1} Pa",
        y0[PS]
    );
    assert!(
        (p_mean - 2.34e5).abs() < 0.02e5,
        "residual pressure {p_mean} Pa, docs/model.md §6 says ≈ 2.34 bar"
    );
    assert!((y0[PS] - 60.8e5).abs() < 0.1e5, "supply {} Pa", y0[PS]);
    // No pressure gain without a demand amplitude: an empty cell, not a division by zero.
    assert_eq!(r.metrics[Metric::PressureGain.index()], None);
}

fn drive_gain(f: f64, volume: f64) -> f64 {
    let modes = Modes::hydraulic_drive(Demand::Pressure);
    let inst = spec(
        modes,
        &[(Param::DemandFrequency, f), (Param::ActuatorVolume, volume)],
    );
    metric(
        &run_cpu(&[inst], &timing(3.0, 1.0))[0],
        Metric::PressureGain,
    )
}

#[test]
fn drive_pressure_gain_matches_figs_9_and_10() {
    let g1 = drive_gain(1.0, 1e-4);
    assert!((g1 - 1.0).abs() < 0.01, "gain at 1 Hz = {g1}");
    let g20 = drive_gain(20.0, 1e-4);
    assert!((0.62..=0.78).contains(&g20), "gain at 20 Hz = {g20}");
    // −3 dB point at V_t = 1e-3 m³: bracket it on a log grid and interpolate.
    let target = 0.5f64.sqrt();
    let freqs: Vec<f64> = (0..=12)
        .map(|i| 0.5 * 20f64.powf(i as f64 / 12.0))
        .collect();
    let gains: Vec<f64> = freqs.iter().map(|&f| drive_gain(f, 1e-3)).collect();
    let i = gains
        .iter()
        .position(|&g| g < target)
        .expect("gain falls below −3 dB");
    assert!(i > 0);
    let s = (gains[i - 1] - target) / (gains[i - 1] - gains[i]);
    let f3 = (freqs[i - 1].ln() + s * (freqs[i].ln() - freqs[i - 1].ln())).exp();
    eprintln!(
        "drive: gain {g1:.4} at 1 Hz, {g20:.4} at 20 Hz; −3 dB at {f3:.3} Hz with V_t = 1e-3"
    );
    assert!(
        (1.5..=3.0).contains(&f3),
        "−3 dB at {f3:.3} Hz with V_t = 1e-3"
    );
}

#[test]
fn balance_law_cancels_the_spring_on_the_return_stroke() {
    // μb = 1, no viscous damper, no delay: the normal force equals the demand, and on a return
    // stroke (x ẋ < 0) the net force on the sprung mass, F_f − k_s x, is zero.
    let modes = Modes::quarter_car(Control::Balance, Road::Sine);
    let p = params(&[
        (Param::Mu, 0.5),
        (Param::B, 2.0),
        (Param::DampingRatio, 0.0),
        (Param::FrictionDelay, 0.0),
    ]);
    let c = build(modes, &p, 1e-4, (0, 1));
    let mut checked = 0;
    for i in 0..400 {
        let x = 0.03 * ((i as f64 * 0.37).sin());
        let xd = -x.signum() * (0.05 + 0.5 * ((i as f64 * 0.11).cos()).abs());
        if x == 0.0 {
            continue;
        }
        let mut y = initial_state(&c);
        y[0] = x; // x₂ = 0, so x = x₁
        y[V1] = xd;
        let f_n = balance_demand(&c, c.k_s, x, xd);
        assert!(f_n > 0.0);
        let (dy, _) = quarter_car_rhs(&c, &y, 0, 0.0, &[0.0; 3], f_n);
        let net = dy[V1] * c.m1;
        assert!(
            net.abs() < 1e-9 * c.k_s * x.abs(),
            "x = {x}, ẋ = {xd}: net force {net} N"
        );
        checked += 1;
    }
    assert!(checked > 300);
    // On the compression-extension stroke (x ẋ > 0) the law demands nothing.
    assert_eq!(balance_demand(&c, c.k_s, 0.01, 0.1), 0.0);
}

#[test]
fn halving_dt_changes_no_semi_active_metric_by_more_than_0_1_percent() {
    let modes = Modes::quarter_car(Control::Balance, Road::Sine);
    let instances: Vec<InstanceSpec> = [1.4, 2.5, 4.0]
        .iter()
        .map(|&f| {
            spec(
                modes,
                &[(Param::DampingRatio, 0.0), (Param::RoadFrequency, f)],
            )
        })
        .collect();
    let t = timing(6.0, 3.0);
    let coarse = run_cpu_at(&instances, &t, 5e-5);
    let fine = run_cpu_at(&instances, &t, 2.5e-5);
    let mut worst = (0.0, "");
    for (k, (a, b)) in coarse.iter().zip(&fine).enumerate() {
        for &m in Metric::ALL {
            if let (Some(x), Some(y)) = (a.metrics[m.index()], b.metrics[m.index()]) {
                let rel = (x - y).abs() / y.abs().max(1e-12);
                if rel > worst.0 {
                    worst = (rel, m.name());
                }
                assert!(
                    rel < 1e-3,
                    "instance {k}: {} {x} at dt vs {y} at dt/2 ({:.4} %)",
                    m.name(),
                    rel * 100.0
                );
            }
        }
    }
    eprintln!(
        "halving dt: largest metric change {:.2e} ({})",
        worst.0, worst.1
    );
}

/// The passive quarter car under a sine road as a linear ODE y' = A y, with the sine generated by
/// two extra states (s' = ω c, c' = −ω s, z₀ = a s), solved exactly by the matrix exponential.
#[test]
fn rk4_error_falls_sixteen_fold_per_halving() {
    use nalgebra::{SMatrix, SVector};
    let p = params(&[(Param::RoadFrequency, 3.0)]);
    let modes = Modes::quarter_car(Control::Passive, Road::Sine);
    let (m1, m2, ks, kt) = (
        p[Param::SprungMass],
        p[Param::UnsprungMass],
        p[Param::SpringRate],
        p[Param::TyreStiffness],
    );
    let c = 2.0 * p[Param::DampingRatio] * (ks / m1).sqrt() * m1;
    let (a, w) = (p[Param::RoadAmplitude], 2.0 * PI * p[Param::RoadFrequency]);
    #[rustfmt::skip]
    let mat = SMatrix::<f64, 6, 6>::from_row_slice(&[
        0.0, 1.0, 0.0, 0.0, 0.0, 0.0,
        -ks / m1, -c / m1, ks / m1, c / m1, 0.0, 0.0,
        0.0, 0.0, 0.0, 1.0, 0.0, 0.0,
        ks / m2, c / m2, -(ks + kt) / m2, -c / m2, kt * a / m2, 0.0,
        0.0, 0.0, 0.0, 0.0, 0.0, w,
        0.0, 0.0, 0.0, 0.0, -w, 0.0,
    ]);
    let t_end = 0.5;
    let exact =
        (mat * t_end).exp() * SVector::<f64, 6>::from_column_slice(&[0.0, 0.0, 0.0, 0.0, 0.0, 1.0]);
    let error = |dt: f64| {
        let n = (t_end / dt).round() as u64;
        let mut cf = build(modes, &p, dt, (0, n));
        cf.k_end = n as u32;
        let (y, _) = integrate(&cf, dt, 4, &initial_state(&cf), |_, _, _| {});
        (0..4).map(|i| (y[i] - exact[i]).abs()).fold(0.0, f64::max)
    };
    let e: Vec<f64> = [2e-3, 1e-3, 5e-4].iter().map(|&dt| error(dt)).collect();
    eprintln!(
        "RK4 errors at dt = 2e-3, 1e-3, 5e-4: {e:?}, ratios {:.2}, {:.2}",
        e[0] / e[1],
        e[1] / e[2]
    );
    for k in 0..2 {
        let ratio = e[k] / e[k + 1];
        assert!(
            (14.0..18.5).contains(&ratio),
            "errors {e:?}: ratio {ratio} (fourth order gives 16)"
        );
    }
}

#[test]
fn semi_active_beats_passive_at_1_to_5_hz() {
    let fd = Modes::quarter_car(Control::Balance, Road::Sine);
    let pa = Modes::quarter_car(Control::Passive, Road::Sine);
    let freqs = [1.0, 2.0, 3.0, 4.0, 5.0];
    let mut instances = Vec::new();
    for &f in &freqs {
        instances.push(spec(
            fd,
            &[(Param::DampingRatio, 0.0), (Param::RoadFrequency, f)],
        ));
        instances.push(spec(
            pa,
            &[(Param::DampingRatio, 0.25), (Param::RoadFrequency, f)],
        ));
    }
    let r = run_cpu(&instances, &timing(8.0, 4.0));
    for (i, f) in freqs.iter().enumerate() {
        let semi = metric(&r[2 * i], Metric::BodyAccelRms);
        let passive = metric(&r[2 * i + 1], Metric::BodyAccelRms);
        eprintln!("{f} Hz: body_accel_rms friction damper {semi:.4}, passive {passive:.4} m/s²");
        assert!(
            semi < passive,
            "{f} Hz: friction damper {semi:.4} m/s² vs passive {passive:.4} m/s²"
        );
    }
}

#[test]
fn random_road_rms_equals_road_rms() {
    let modes = Modes::quarter_car(Control::Passive, Road::Random);
    let r = &run_cpu(
        &[spec(modes, &[(Param::RoadRms, 0.004)])],
        &timing(61.0, 1.0),
    )[0];
    let rms = metric(r, Metric::RoadDisplacementRms);
    eprintln!("random road over 60 s: displacement RMS {rms:.6} m for road_rms 0.004");
    assert!(
        (rms - 0.004).abs() / 0.004 < 0.03,
        "road displacement RMS {rms} m over 60 s"
    );
    // The dynamic tyre load over the static one, (M₁ + M₂)g with g = 9.80665 m/s².
    let p = params(&[]);
    let static_load = (p[Param::SprungMass] + p[Param::UnsprungMass]) * 9.80665;
    let ratio = metric(r, Metric::TyreForceRms) / static_load;
    assert!((metric(r, Metric::TyreLoadRatio) - ratio).abs() <= 1e-14 * ratio);
    // The random road's z̈₀ is white above its cut-off (its RMS would measure the grid), and
    // the ISO 8608 road, linear between its grid points, has none: those cells are empty.
    assert_eq!(r.metrics[Metric::Transmissibility.index()], None);
    assert_eq!(r.metrics[Metric::RoadAccelRms.index()], None);
    let iso = &run_cpu(
        &[spec(
            Modes::quarter_car(Control::Passive, Road::Iso8608),
            &[],
        )],
        &timing(3.0, 1.0),
    )[0];
    assert_eq!(iso.metrics[Metric::Transmissibility.index()], None);
    assert_eq!(iso.metrics[Metric::RoadAccelRms.index()], None);
}

#[test]
fn iso8608_road_psd_has_slope_minus_two_and_the_class_level() {
    let modes = Modes::quarter_car(Control::Passive, Road::Iso8608);
    let p = params(&[(Param::RoadClass, 4.0), (Param::VehicleSpeed, 20.0)]);
    let dt = 1e-4;
    let duration = 120.0;
    let n_steps = (duration / dt) as u64;
    let batch = build_batch(
        &[spec(modes, &[(Param::RoadClass, 4.0)])],
        &timing(duration, 0.0),
        dt,
    )
    .unwrap();
    let c = batch.coeffs[0];
    // Record z₀ at 1 kHz (every 10th step): the f⁻² spectrum leaves little to alias.
    let mut z0 = Vec::with_capacity((n_steps / 10) as usize);
    let (_, status) = integrate(
        &c,
        dt,
        batch.ring_len,
        &batch.initial_state::<frictionmap::model::quarter_car::QuarterCar>(0),
        |k, _, obs| {
            if k % 10 == 0 {
                z0.push(obs.z0);
            }
        },
    );
    assert_eq!(status, Status::Ok);
    // Welch estimate (Hann, 4096 samples, 50 % overlap) at the bins in 1–10 Hz.
    let fs = 1000.0;
    let n = 4096;
    let win: Vec<f64> = (0..n)
        .map(|i| 0.5 - 0.5 * (2.0 * PI * i as f64 / n as f64).cos())
        .collect();
    let w2: f64 = win.iter().map(|w| w * w).sum();
    let bins: Vec<usize> = (0..n / 2)
        .filter(|&k| (1.0..=10.0).contains(&(k as f64 * fs / n as f64)))
        .collect();
    let mut psd = vec![0.0; bins.len()];
    let mut segments = 0;
    let mut start = 0;
    while start + n <= z0.len() {
        let seg = &z0[start..start + n];
        let mean = seg.iter().sum::<f64>() / n as f64;
        for (b, &k) in bins.iter().enumerate() {
            let (mut re, mut im) = (0.0, 0.0);
            for (i, &x) in seg.iter().enumerate() {
                let ph = 2.0 * PI * (k * i % n) as f64 / n as f64;
                re += (x - mean) * win[i] * ph.cos();
                im -= (x - mean) * win[i] * ph.sin();
            }
            psd[b] += 2.0 * (re * re + im * im) / (fs * w2);
        }
        segments += 1;
        start += n / 2;
    }
    let freqs: Vec<f64> = bins.iter().map(|&k| k as f64 * fs / n as f64).collect();
    let psd: Vec<f64> = psd.iter().map(|v| v / segments as f64).collect();
    // Least-squares slope of log G against log f.
    let xs: Vec<f64> = freqs.iter().map(|f| f.ln()).collect();
    let ys: Vec<f64> = psd.iter().map(|g| g.ln()).collect();
    let (mx, my) = (
        xs.iter().sum::<f64>() / xs.len() as f64,
        ys.iter().sum::<f64>() / ys.len() as f64,
    );
    let slope = xs
        .iter()
        .zip(&ys)
        .map(|(x, y)| (x - mx) * (y - my))
        .sum::<f64>()
        / xs.iter().map(|x| (x - mx) * (x - mx)).sum::<f64>();
    eprintln!("ISO 8608 class D: PSD slope {slope:.3} over 1–10 Hz");
    assert!(
        (slope + 2.0).abs() <= 0.15,
        "PSD slope {slope} over 1–10 Hz"
    );
    // Level: temporal one-sided PSD G(f) = G_d(n₀) n₀² V / (f² + (n_c V)²) (docs/model.md §4).
    let v = p[Param::VehicleSpeed];
    let nc_v = p[Param::RoadCutOn] * v;
    let ratio: f64 = freqs
        .iter()
        .zip(&psd)
        .map(|(f, g)| g / (iso8608_gd0(4.0) * ISO_N0 * ISO_N0 * v / (f * f + nc_v * nc_v)))
        .sum::<f64>()
        / freqs.len() as f64;
    eprintln!("ISO 8608 class D: measured / specified level {ratio:.3}");
    assert!(
        (ratio - 1.0).abs() < 0.1,
        "measured/ISO 8608 class D level = {ratio}"
    );
}

/// docs/model.md §6 on the 7 mm sine sweep: the friction damper's first resonance peak is smaller
/// and higher (≈ 2.0 near 1.4 Hz) than the passive car's (≈ 2.5 near 1.2–1.3 Hz), and it wins
/// at 0.8 Hz and, narrowly, at 1.8 Hz (1.126 against 1.142).
#[test]
fn first_resonance_peaks_and_the_0_8_and_1_8_hz_points_match_model_md() {
    let fd = Modes::quarter_car(Control::Balance, Road::Sine);
    let pa = Modes::quarter_car(Control::Passive, Road::Sine);
    let freqs: Vec<f64> = (0..=16)
        .map(|i| 1.0 + 0.05 * i as f64)
        .chain([0.8])
        .collect();
    let mut instances = Vec::new();
    for &f in &freqs {
        instances.push(spec(
            fd,
            &[(Param::DampingRatio, 0.0), (Param::RoadFrequency, f)],
        ));
        instances.push(spec(
            pa,
            &[(Param::DampingRatio, 0.25), (Param::RoadFrequency, f)],
        ));
    }
    let r = run_cpu(&instances, &timing(8.0, 4.0));
    let t = |i: usize| metric(&r[i], Metric::Transmissibility);
    let peak = |offset: usize| {
        (0..17)
            .map(|j| (freqs[j], t(2 * j + offset)))
            .fold((0.0, 0.0), |a, b| if b.1 > a.1 { b } else { a })
    };
    let (f_semi, semi) = peak(0);
    let (f_pass, pass) = peak(1);
    eprintln!("first peak: friction damper {semi:.3} at {f_semi:.2} Hz, passive {pass:.3} at {f_pass:.2} Hz");
    assert!(
        (1.35..=1.45).contains(&f_semi) && (1.9..=2.1).contains(&semi),
        "{semi} at {f_semi}"
    );
    assert!(
        (1.2..=1.3).contains(&f_pass) && (2.4..=2.6).contains(&pass),
        "{pass} at {f_pass}"
    );
    let at = |f: f64| freqs.iter().position(|&g| (g - f).abs() < 1e-9).unwrap();
    for f in [0.8, 1.8] {
        let (s, p) = (t(2 * at(f)), t(2 * at(f) + 1));
        eprintln!("{f} Hz: transmissibility friction damper {s:.4}, passive {p:.4}");
        assert!(s < p, "{f} Hz: {s} vs {p}");
    }
    let (s, p) = (t(2 * at(1.8)), t(2 * at(1.8) + 1));
    assert!(
        (s - 1.126).abs() < 0.005 && (p - 1.142).abs() < 0.005,
        "1.8 Hz: {s}, {p}"
    );
}

/// The unilateral tyre is the linear one wherever the wheel keeps its load: on a gentle sine
/// every metric is bit-identical and no sample loses contact. On a 30 mm, 12 Hz bump with no
/// viscous damping the linear tyre pulls the wheel down through a negative load while the
/// unilateral one lets it leave the road: both count the loss, and their motions differ.
#[test]
fn the_unilateral_tyre_lets_the_wheel_leave_the_road_and_only_then_differs() {
    use frictionmap::model::Tyre;
    let t = timing(4.0, 2.0);
    let gentle = |tyre| {
        let mut modes = Modes::quarter_car(Control::Passive, Road::Sine);
        modes.tyre = tyre;
        spec(
            modes,
            &[(Param::RoadAmplitude, 0.005), (Param::RoadFrequency, 1.5)],
        )
    };
    let r = run_cpu(&[gentle(Tyre::Linear), gentle(Tyre::Unilateral)], &t);
    assert_eq!(r[0].metrics, r[1].metrics);
    assert_eq!(metric(&r[0], Metric::TyreContactLossFraction), 0.0);

    let t = timing(3.0, 1.0);
    let bump = |tyre| {
        let mut modes = Modes::quarter_car(Control::Passive, Road::Bump);
        modes.tyre = tyre;
        spec(
            modes,
            &[(Param::DampingRatio, 0.0), (Param::BumpHeight, 0.05)],
        )
    };
    let r = run_cpu(&[bump(Tyre::Linear), bump(Tyre::Unilateral)], &t);
    let (linear, unilateral) = (
        metric(&r[0], Metric::TyreContactLossFraction),
        metric(&r[1], Metric::TyreContactLossFraction),
    );
    eprintln!("contact lost: linear tyre {linear:.4}, unilateral {unilateral:.4} of the window");
    assert!(linear > 0.0 && unilateral > 0.0, "{linear} {unilateral}");
    assert_ne!(
        metric(&r[0], Metric::BodyAccelRms),
        metric(&r[1], Metric::BodyAccelRms)
    );
    // While airborne the unilateral tyre's force is the static load's negative: the total
    // load never goes below zero, so no tyre force below −(M₁ + M₂)g is ever applied.
    let c = frictionmap::model::coeffs::build(
        bump(Tyre::Unilateral).modes,
        &bump(Tyre::Unilateral).params,
        1e-4,
        (0, 1),
    );
    let w = c.wheel_load;
    assert_eq!(frictionmap::model::quarter_car::tyre_force(&c, 1.0), -w);
    assert_eq!(
        frictionmap::model::quarter_car::tyre_force(&c, -0.001),
        c.k_t * 0.001
    );
}

/// Bump stops (docs/model.md, "Travel limits"): the force is k_bs times the travel beyond the
/// clearance and nothing inside it; a car that never reaches a stop is the car without them,
/// bit for bit at one step; a bump that would overrun the clearance is held near it.
#[test]
fn bump_stops_act_beyond_their_clearance_only() {
    use frictionmap::model::quarter_car::bump_stop_force;
    use frictionmap::model::Modes;
    let p = params(&[
        (Param::BumpStopStiffness, 2e5),
        (Param::BumpStopClearance, 0.03),
    ]);
    let modes = Modes::quarter_car(Control::Passive, Road::Sine);
    let c = build(modes, &p, 1e-4, (0, 1));
    for (x, f) in [
        (0.0, 0.0),
        (0.029, 0.0),
        (-0.029, 0.0),
        (0.04, 2e3),
        (-0.05, -4e3),
    ] {
        let got = bump_stop_force(&c, x);
        assert!((got - f).abs() < 1e-9, "x = {x}: {got} against {f}");
    }
    // Within the clearance: a 7 mm sine moves the suspension by ≈ 10 mm at most.
    let sine = |stops: bool| {
        let mut s = spec(modes, &[(Param::RoadFrequency, 1.4)]);
        if stops {
            s.params[Param::BumpStopStiffness] = 2e5;
            s.params[Param::BumpStopClearance] = 0.03;
        }
        s
    };
    let t = timing(6.0, 3.0);
    let r = run_cpu_at(&[sine(false), sine(true)], &t, 5e-5);
    assert!(metric(&r[0], Metric::WorkingSpacePeak) < 0.03);
    assert_eq!(
        r[0].metrics, r[1].metrics,
        "a stop never reached changes nothing"
    );

    // A 120 mm bump on the passive car: without stops the suspension travels well past 30 mm;
    // with them the overrun beyond the clearance shrinks several-fold.
    let bump = |stops: bool| {
        let mut s = spec(
            Modes::quarter_car(Control::Passive, Road::Bump),
            &[(Param::BumpHeight, 0.12), (Param::BumpFrequency, 4.0)],
        );
        if stops {
            s.params[Param::BumpStopStiffness] = 2e6;
            s.params[Param::BumpStopClearance] = 0.03;
        }
        s
    };
    let t = timing(3.0, 0.5);
    let r = run_cpu(&[bump(false), bump(true)], &t);
    let (free, stopped) = (
        metric(&r[0], Metric::WorkingSpacePeak),
        metric(&r[1], Metric::WorkingSpacePeak),
    );
    assert!(free > 0.06, "free travel {free}");
    assert!(
        stopped - 0.03 < (free - 0.03) / 3.0,
        "overrun {} with stops against {} without",
        stopped - 0.03,
        free - 0.03
    );
    // The stops make the step limit stiffer (k_s + k_bs), never looser. Below about 1e7 N/m the
    // passive car's binding mode is the comfort filter's 100 Hz low pass, so the stops are
    // taken stiffer than that, where the wheel hop binds.
    let stiff = |k_bs: f64| {
        let mut s = bump(true);
        s.params[Param::BumpStopStiffness] = k_bs;
        s
    };
    let limits =
        frictionmap::engine::batch::step_limits(&[bump(false), stiff(1e7), stiff(4e7)], &t);
    let dt: Vec<f64> = limits.iter().map(|l| l.dt_max).collect();
    assert!(dt[2] < dt[1] && dt[1] < dt[0], "step limits {dt:?}");
    assert_eq!(limits[0].mode, "comfort weighting filter");
    assert_eq!((limits[1].mode, limits[2].mode), ("wheel hop", "wheel hop"));
}
