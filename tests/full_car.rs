//! The seven-DOF car (eq. 4, docs/model.md §7) against things that cannot be fudged: the undamped
//! modes (eigenvalues of M⁻¹PᵀKP, by a nonsymmetric Schur decomposition independent of the
//! library's symmetric form) seen in the free response, the complex steady state seen in the
//! RK4 response to a sine road, exact left-right symmetry, and the exact quarter-car transfer
//! function of docs/model.md §6 in the limit where the car falls apart into four quarter cars.

use frictionmap::model::full_car::{
    assemble, modes, natural_frequencies, rhs, simulate_free, simulate_road, simulate_sine,
    steady_state, Coords, FullCarParams, Matrices, RoadInput, FL, FR, N_Q, Q_AXLE_ROLL, Q_ROLL,
    Q_WHEEL_FL, Q_WHEEL_FR, RL, RR,
};
use nalgebra::{Complex, SMatrix};
use std::f64::consts::PI;

const NO_FRICTION: [bool; 4] = [false; 4];

fn undamped() -> FullCarParams {
    FullCarParams {
        damper_coefficient: 0.0,
        tyre_damping: 0.0,
        ..FullCarParams::default()
    }
}

/// √eig(M⁻¹PᵀKP)/2π, Hz, ascending, straight from the nonsymmetric matrix.
fn frequencies_from_m_inverse_k(mats: &Matrices) -> Vec<f64> {
    let a = mats.mass_inverse() * mats.stiffness();
    let mut f: Vec<f64> = a
        .complex_eigenvalues()
        .iter()
        .map(|l| {
            assert!(l.im.abs() < 1e-9 * l.re.abs(), "eigenvalue {l} not real");
            l.re.sqrt() / (2.0 * PI)
        })
        .collect();
    f.sort_by(f64::total_cmp);
    f
}

/// Frequency (Hz) of a sampled oscillation from its zero crossings, each located by linear
/// interpolation, over all the half periods between the first and the last.
fn zero_crossing_frequency(t: &[f64], x: &[f64]) -> f64 {
    let mut crossings = Vec::new();
    for k in 0..x.len() - 1 {
        if x[k] != 0.0 && x[k] * x[k + 1] <= 0.0 {
            crossings.push(t[k] + (t[k + 1] - t[k]) * x[k] / (x[k] - x[k + 1]));
        }
    }
    assert!(crossings.len() > 20, "only {} crossings", crossings.len());
    let n = crossings.len();
    (n - 1) as f64 / (2.0 * (crossings[n - 1] - crossings[0]))
}

#[test]
fn free_response_along_each_mode_oscillates_at_its_natural_frequency() {
    let mats = assemble(&undamped(), NO_FRICTION);
    let expected = frequencies_from_m_inverse_k(&mats);
    let lib = natural_frequencies(&mats);
    for (l, e) in lib.iter().zip(&expected) {
        assert!(
            (l - e).abs() < 1e-9 * e,
            "symmetric form {l} Hz vs M⁻¹K {e} Hz"
        );
    }
    let mut worst_freq: f64 = 0.0;
    let mut worst_purity: f64 = 0.0;
    for (mode, f_expected) in modes(&mats).iter().zip(&expected) {
        let period = 1.0 / mode.frequency;
        let dt = period / 200.0;
        let mut t = Vec::new();
        let mut q = Vec::new();
        simulate_free(
            &mats,
            &mode.shape,
            &Coords::zeros(),
            dt,
            50.0 * period,
            |tk, qk, _| {
                t.push(tk);
                q.push(*qk);
            },
        );
        let scale = mode.shape.amax();
        let omega = 2.0 * PI * f_expected;
        // A mode stays a mode: q(t) = shape · cos ωt in every coordinate.
        let purity = t
            .iter()
            .zip(&q)
            .map(|(tk, qk)| (qk - mode.shape * (omega * tk).cos()).amax() / scale)
            .fold(0.0, f64::max);
        assert!(
            purity < 1e-4,
            "mode at {f_expected:.4} Hz: departs from its shape by {purity:e}"
        );
        worst_purity = worst_purity.max(purity);
        for j in 0..N_Q {
            if mode.shape[j].abs() < 1e-2 * scale {
                continue;
            }
            let x: Vec<f64> = q.iter().map(|qk| qk[j]).collect();
            let f = zero_crossing_frequency(&t, &x);
            let rel = (f - f_expected).abs() / f_expected;
            assert!(
                rel < 0.005,
                "mode at {f_expected:.4} Hz, coordinate {j}: oscillates at {f:.6} Hz"
            );
            worst_freq = worst_freq.max(rel);
        }
    }
    println!(
        "modes {expected:.4?} Hz: worst frequency error {worst_freq:.2e}, worst departure from \
         the shape {worst_purity:.2e}"
    );
}

/// Least-squares fit of x ≈ s sin ωt + c cos ωt, returned as Q = s + jc (so x = Im(Q e^{jωt})).
fn fit_sine(t: &[f64], x: &[f64], omega: f64) -> Complex<f64> {
    let (mut ss, mut sc, mut cc, mut xs, mut xc) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for (tk, xk) in t.iter().zip(x) {
        let (s, c) = (omega * tk).sin_cos();
        ss += s * s;
        sc += s * c;
        cc += c * c;
        xs += xk * s;
        xc += xk * c;
    }
    let det = ss * cc - sc * sc;
    Complex::new((xs * cc - xc * sc) / det, (xc * ss - xs * sc) / det)
}

#[test]
fn one_wheel_sine_settles_to_the_steady_state() {
    let mats = assemble(&FullCarParams::default(), NO_FRICTION);
    // The slowest transient: the smallest decay rate −Re λ of the first-order system.
    let mut a = SMatrix::<f64, 14, 14>::zeros();
    let minv = mats.mass_inverse();
    a.fixed_view_mut::<7, 7>(0, 7)
        .copy_from(&SMatrix::<f64, 7, 7>::identity());
    a.fixed_view_mut::<7, 7>(7, 0)
        .copy_from(&(-minv * mats.stiffness()));
    a.fixed_view_mut::<7, 7>(7, 7)
        .copy_from(&(-minv * mats.damping()));
    let slowest = a
        .complex_eigenvalues()
        .iter()
        .copied()
        .min_by(|x, y| (-x.re).total_cmp(&-y.re))
        .expect("14 eigenvalues");
    let sigma = -slowest.re;
    // 16 s of settling leaves e^{−16σ} of the start-up transient (σ ≈ 0.86 /s here: ≈ 1e-6).
    let settle = 16.0;
    assert!(
        sigma > 0.0 && (-sigma * settle).exp() < 1e-5,
        "σ_min = {sigma} /s"
    );
    let dt = 1e-3;
    let amplitude = 0.007;
    let freqs: Vec<f64> = (0..24).map(|i| 0.5 * 30f64.powf(i as f64 / 23.0)).collect();
    let (mut worst_amp, mut worst_complex): (f64, f64) = (0.0, 0.0);
    for f in freqs {
        let omega = 2.0 * PI * f;
        let periods = (2.0 * f).max(4.0).ceil();
        let t_end = settle + periods / f;
        let (k0, k1) = (
            (settle / dt).round() as usize,
            (t_end / dt).round() as usize,
        );
        let mut t = Vec::new();
        let mut q = Vec::new();
        simulate_sine(&mats, RR, amplitude, f, dt, t_end, |tk, qk, _| {
            t.push(tk);
            q.push(*qk);
        });
        let exact = steady_state(&mats, RR, omega);
        for j in 0..N_Q {
            let x: Vec<f64> = q[k0..k1].iter().map(|qk| qk[j]).collect();
            let got = fit_sine(&t[k0..k1], &x, omega);
            let want = exact[j] * amplitude;
            let amp = (got.norm() - want.norm()).abs() / want.norm();
            let cplx = (got - want).norm() / want.norm();
            assert!(
                amp < 0.003,
                "f = {f:.3} Hz, coordinate {j}: amplitude {:.6e} vs steady state {:.6e}",
                got.norm(),
                want.norm()
            );
            assert!(
                cplx < 0.003,
                "f = {f:.3} Hz, coordinate {j}: {got} vs steady state {want}"
            );
            worst_amp = worst_amp.max(amp);
            worst_complex = worst_complex.max(cplx);
        }
    }
    println!(
        "σ_min = {sigma:.3} /s (a mode ringing at {:.3} Hz); worst amplitude error {worst_amp:.2e}, worst complex error \
         {worst_complex:.2e}",
        slowest.im.abs() / (2.0 * PI)
    );
}

/// Sine roads, one per axle, the same on both wheels of it; `rr_gain` scales the rear right one.
fn axle_road(rr_gain: f64) -> impl FnMut(f64) -> RoadInput {
    move |t: f64| {
        let (wf, wr) = (2.0 * PI * 1.3, 2.0 * PI * 2.1);
        let (front, front_d) = (0.005 * (wf * t).sin(), 0.005 * wf * (wf * t).cos());
        let (rear, rear_d) = (
            0.007 * (wr * t + 0.5).sin(),
            0.007 * wr * (wr * t + 0.5).cos(),
        );
        let mut r = RoadInput::default();
        r.z0[FL] = front;
        r.z0[FR] = front;
        r.z0[RL] = rear;
        r.z0[RR] = rear * rr_gain;
        r.z0d[FL] = front_d;
        r.z0d[FR] = front_d;
        r.z0d[RL] = rear_d;
        r.z0d[RR] = rear_d * rr_gain;
        r
    }
}

#[test]
fn symmetric_car_on_a_symmetric_road_does_not_roll() {
    let zero = Coords::zeros();
    // Viscous dampers everywhere, and friction dampers (here: no damper) on both rear corners.
    for corners in [NO_FRICTION, [false, false, true, true]] {
        let mats = assemble(&FullCarParams::default(), corners);
        let (mut roll, mut axle_roll, mut wheels): (f64, f64, f64) = (0.0, 0.0, 0.0);
        simulate_road(&mats, &zero, &zero, 1e-3, 5.0, axle_road(1.0), |_, q, _| {
            roll = roll.max(q[Q_ROLL].abs());
            axle_roll = axle_roll.max(q[Q_AXLE_ROLL].abs());
            wheels = wheels.max((q[Q_WHEEL_FL] - q[Q_WHEEL_FR]).abs());
        });
        assert!(
            roll < 1e-12 && axle_roll < 1e-12 && wheels < 1e-12,
            "{corners:?}: |φ| = {roll:e} rad, |φ_ax| = {axle_roll:e} rad, |z_fl − z_fr| = {wheels:e} m"
        );
        println!("{corners:?}: |φ| ≤ {roll:e}, |φ_ax| ≤ {axle_roll:e}, |z_fl − z_fr| ≤ {wheels:e}");
        // The test can fail: a 1 % asymmetry in the road rolls the car measurably.
        let mut roll_asym: f64 = 0.0;
        simulate_road(
            &mats,
            &zero,
            &zero,
            1e-3,
            5.0,
            axle_road(1.01),
            |_, q, _| {
                roll_asym = roll_asym.max(q[Q_ROLL].abs());
            },
        );
        assert!(
            roll_asym > 1e-7,
            "{corners:?}: asymmetric road, |φ| = {roll_asym:e}"
        );
    }
}

/// The exact quarter car (docs/model.md §6, with tyre damping c_t): body and wheel over road,
/// X₁/Z₀ = (cs + k)(k_t + c_t s)/D, X₂/Z₀ = (M₁s² + cs + k)(k_t + c_t s)/D,
/// D = (M₁s² + cs + k)(M₂s² + cs + k + k_t + c_t s) − (cs + k)².
fn quarter_car(
    m1: f64,
    m2: f64,
    k: f64,
    c: f64,
    kt: f64,
    ct: f64,
    omega: f64,
) -> (Complex<f64>, Complex<f64>) {
    let s = Complex::new(0.0, omega);
    let susp = s * c + k;
    let tyre = s * ct + kt;
    let body = s * s * m1 + susp;
    let d = body * (s * s * m2 + susp + tyre) - susp * susp;
    (susp * tyre / d, body * tyre / d)
}

// The quarter-car limit. With a = b, equal springs and dampers front and rear, body mass 4M₁,
// J_pitch = 4M₁a², J_roll = 4M₁h², front wheels M₂ and a rear axle of 2M₂ with J_axle = 2M₂h²
// (two point wheels at its ends), the kinetic energy of body and axle is exactly that of point
// masses M₁ at the four body corners and M₂ at the four contact points (the cross terms
// Σx_i, Σy_i, Σx_i y_i vanish). The rigid body only forbids the warp pattern z1 − z2 − z3 + z4,
// so for road patterns without warp (bounce, pitch, roll) every corner is the quarter car of
// eq. 1. At ω → 0 this also fixes the sign of eq. 4's right-hand side: the car rises with the road.
#[test]
fn quarter_car_limit_equals_the_exact_quarter_car() {
    let (m1, m2, ks, kt, ct): (f64, f64, f64, f64, f64) = (165.0, 20.0, 12000.0, 143000.0, 20.0);
    let c = 2.0 * 0.25 * (ks / m1).sqrt() * m1;
    let (a, h) = (1.3, 0.7);
    let p = FullCarParams {
        body_mass: 4.0 * m1,
        wheel_mass: m2,
        axle_mass: 2.0 * m2,
        pitch_inertia: 4.0 * m1 * a * a,
        roll_inertia: 4.0 * m1 * h * h,
        axle_roll_inertia: 2.0 * m2 * h * h,
        front_spring_rate: ks,
        rear_spring_rate: ks,
        damper_coefficient: c,
        tyre_stiffness: kt,
        tyre_damping: ct,
        cg_to_front_axle: a,
        cg_to_rear_axle: a,
        track: 2.0 * h,
    };
    let mats = assemble(&p, NO_FRICTION);
    let patterns = [
        [1.0, 1.0, 1.0, 1.0],
        [1.0, 1.0, -1.0, -1.0],
        [1.0, -1.0, 1.0, -1.0],
    ];
    let mut worst: f64 = 0.0;
    for f in [0.01, 0.3, 1.0, 1.5, 3.0, 8.0, 12.0, 25.0] {
        let omega = 2.0 * PI * f;
        let (x1, x2) = quarter_car(m1, m2, ks, c, kt, ct, omega);
        for pattern in patterns {
            let mut q = [Complex::new(0.0, 0.0); 7];
            for (w, pw) in pattern.iter().enumerate() {
                let qw = steady_state(&mats, w, omega);
                for j in 0..N_Q {
                    q[j] += qw[j] * *pw;
                }
            }
            for i in 0..8 {
                let zi: Complex<f64> = (0..N_Q).map(|j| q[j] * mats.p[(i, j)]).sum();
                let want = if i < 4 { x1 } else { x2 } * pattern[i % 4];
                let err = (zi - want).norm() / want.norm();
                assert!(
                    err < 1e-9,
                    "f = {f} Hz, pattern {pattern:?}, z{}: {zi} vs quarter car {want}",
                    i + 1
                );
                worst = worst.max(err);
            }
        }
        if f == 0.01 {
            assert!((x1 - 1.0).norm() < 1e-3, "quasi-static body over road {x1}");
        }
    }
    println!("quarter-car limit: worst relative error {worst:.2e}");
}

#[test]
fn corner_forces_push_the_body_up_and_the_wheel_down() {
    // Static balance PᵀKP q = G F, and rhs at that state accelerates nothing.
    let mats = assemble(&FullCarParams::default(), NO_FRICTION);
    let g = mats.corner_force_map();
    let minv = mats.mass_inverse();
    let f_rr = [0.0, 0.0, 0.0, 1000.0];
    let q = mats
        .stiffness()
        .lu()
        .solve(&(g * nalgebra::Vector4::from(f_rr)))
        .expect("PᵀKP is positive definite");
    let z = mats.p * q;
    let ws = mats.working_space(&q);
    assert!(ws[RR] > 0.0, "working space {ws:?}");
    assert!(
        z[3] > 0.0 && z[7] < 0.0,
        "body corner {} m, axle end {} m",
        z[3],
        z[7]
    );
    let (_, qdd) = rhs(&mats, &minv, &q, &Coords::zeros(), [0.0; 4], [0.0; 4], f_rr);
    assert!(qdd.amax() < 1e-9, "q̈ = {qdd}");
    // Only the friction corner loses its viscous damper.
    let with = assemble(&FullCarParams::default(), [false, false, false, true]);
    let diff = mats.c - with.c;
    let c = FullCarParams::default().damper_coefficient;
    for i in 0..8 {
        for j in 0..8 {
            let want = match (i, j) {
                (3, 3) | (7, 7) => c,
                (3, 7) | (7, 3) => -c,
                _ => 0.0,
            };
            assert_eq!(diff[(i, j)], want, "C difference at ({i}, {j})");
        }
    }
    assert_eq!(mats.k, with.k);
}
