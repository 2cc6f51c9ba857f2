//! Convergence of every metric on every road and demand (docs/model.md §3–§5), on the f64 CPU
//! reference: as dt → 0, pathwise on every road (the random roads are functions of seed and
//! time alone) and both demands, and as the friction smoothing v_ε → 0 toward the Coulomb
//! limit.

mod common;

use common::{run_cpu_at, spec, timing};
use frictionmap::engine::batch::{choose_dt, InstanceResult, InstanceSpec, Timing};
use frictionmap::model::metrics::Metric;
use frictionmap::model::{Control, Demand, Modes, Road, Supply};
use frictionmap::params::Param;

/// The automatic step of `instances`, and a half and a quarter of it.
fn steps(instances: &[InstanceSpec], t: &Timing) -> [f64; 3] {
    let dt = choose_dt(instances, t).unwrap();
    [dt, dt / 2.0, dt / 4.0]
}

fn value(r: &InstanceResult, m: Metric) -> Option<f64> {
    r.metrics[m.index()]
}

/// The scale a metric's change is measured against: its own size, or for a quantity that can
/// be near zero (a signed extreme, a phase) the size of what it is an extreme or a phase of.
fn scale(r: &InstanceResult, m: Metric) -> f64 {
    let own = value(r, m).unwrap_or(0.0).abs();
    match m {
        Metric::BodyAccelMax | Metric::BodyAccelMin => {
            own.max(value(r, Metric::BodyAccelPeak).unwrap_or(0.0))
        }
        Metric::PressurePhaseDeg => 180.0,
        // A share of the window's samples moves by about one sample per crossing of its
        // threshold (the wheel leaving the road) as dt falls: measured against the whole
        // window (measured 8e-6 from dt/2 to dt/4, 1e-3 of the share).
        Metric::TyreContactLossFraction => 1.0,
        _ => own,
    }
    .max(1e-12)
}

/// Runs `instances` at the automatic dt, dt/2 and dt/4 and checks that every metric of every
/// instance settles: the change from dt/2 to dt/4 is within `tolerance` of the metric and no
/// larger than the change from dt to dt/2 (the error falls as dt falls; a metric that grew as
/// dt fell, like a white-noise force growing as 1/√dt, fails both).
fn converges_pathwise(label: &str, instances: &[InstanceSpec], t: &Timing, tolerance: f64) {
    let dts = steps(instances, t);
    let runs: Vec<Vec<InstanceResult>> =
        dts.iter().map(|&dt| run_cpu_at(instances, t, dt)).collect();
    let mut checked = 0;
    let mut worst = (0.0, String::new());
    for i in 0..instances.len() {
        for &m in Metric::ALL {
            let v: Vec<Option<f64>> = runs.iter().map(|r| value(&r[i], m)).collect();
            let (Some(a), Some(b), Some(c)) = (v[0], v[1], v[2]) else {
                assert!(
                    v.iter().all(Option::is_none),
                    "{label} #{i} {}: present at some steps only: {v:?}",
                    m.name()
                );
                continue;
            };
            let s = scale(&runs[2][i], m);
            let (d1, d2) = ((a - b).abs() / s, (b - c).abs() / s);
            if d2 > worst.0 {
                worst = (d2, format!("#{i} {} {a:e} {b:e} {c:e}", m.name()));
            }
            assert!(
                d2 <= tolerance,
                "{label} #{i} {}: {a:e} at dt = {:e}, {b:e} at dt/2, {c:e} at dt/4: changed {d2:.2e} \
                 relative from dt/2 to dt/4 (tolerance {tolerance:e})",
                m.name(),
                dts[0]
            );
            // Below half the tolerance a change may wander either way instead of falling. The
            // inputs and the control switch: the friction force jumps where x·ẋ changes sign, the
            // relief valve opens and closes, the bump's acceleration jumps at its ends. A metric
            // then converges at O(dt) with a sign set by where the jumps fall between samples:
            // measured, a peak at a jump 8.5e-5 then 1.06e-4; the mean pressure on the physical
            // supply 4.6e-7 then 4.4e-5; the bump's road_accel_rms 1e-10 then 1.5e-4 (the
            // sample at its start counted at dt/4 and not at dt/2); control_active_fraction,
            // which counts samples, a few samples per switching instant. A fraction that counts
            // samples (control_active_fraction, tyre_contact_loss_fraction) moves by a sample at
            // every crossing whichever side of the threshold it falls: measured, the seven-DOF
            // car's tyre_contact_loss_fraction_rl on the random road (contact lost 17 % of the
            // time) changed 2.3e-4 then 3.4e-4 of the window; such a fraction may wander up to
            // the whole tolerance.
            let wander = if m.name().contains("_fraction") {
                tolerance
            } else {
                tolerance / 2.0
            };
            assert!(
                d2 <= d1.max(wander),
                "{label} #{i} {}: {a:e}, {b:e}, {c:e} at dt = {:e}, dt/2, dt/4: the change grew \
                 ({d1:.2e} then {d2:.2e})",
                m.name(),
                dts[0]
            );
            checked += 1;
        }
    }
    eprintln!(
        "{label}: dt = {:e}, {checked} metric values settle; largest change dt/2 → dt/4 {:.2e} ({})",
        dts[0], worst.0, worst.1
    );
    // The drive alone has the fewest metrics: five under a pressure demand, three under spool.
    assert!(
        checked >= instances.len() * 3,
        "{label}: only {checked} values"
    );
}

#[test]
fn every_metric_converges_as_dt_falls_on_the_sine_and_bump_roads_and_both_demands() {
    // Semi-active (both supplies) and passive quarter cars on the sine road below, at and above
    // the body resonance; the bump road; the bump is a 30 mm sin² of 1/bump_frequency s.
    let mut quarter = Vec::new();
    for control in [Control::Balance, Control::Passive] {
        for supply in [Supply::Paper, Supply::Physical] {
            for f in [1.4, 4.0, 9.0] {
                let mut modes = Modes::quarter_car(control, Road::Sine);
                modes.supply = supply;
                quarter.push(spec(modes, &[(Param::RoadFrequency, f)]));
            }
        }
        quarter.push(spec(Modes::quarter_car(control, Road::Bump), &[]));
    }
    // Switching makes the friction force (and so the body acceleration) kink at every change
    // of sign of x·ẋ: first-order convergence of the peaks and the active fraction, hence a
    // tolerance of 5e-4 rather than RK4's 1e-8.
    converges_pathwise("quarter car", &quarter, &timing(3.0, 1.5), 5e-4);

    // The hydraulic drive alone under both demands, at 5 and 40 Hz.
    let drive: Vec<InstanceSpec> = [Demand::Pressure, Demand::Spool]
        .iter()
        .flat_map(|&d| {
            [5.0, 40.0].map(|f| spec(Modes::hydraulic_drive(d), &[(Param::DemandFrequency, f)]))
        })
        .collect();
    converges_pathwise("hydraulic drive", &drive, &timing(0.6, 0.4), 5e-4);

    // The seven-DOF car with friction dampers at the front, sine and bump at the front left.
    let full: Vec<InstanceSpec> = [Road::Sine, Road::Bump]
        .iter()
        .map(|&r| {
            spec(
                Modes::full_car(r, 0, 0b0011),
                &[(Param::RoadFrequency, 2.0)],
            )
        })
        .collect();
    converges_pathwise("full car", &full, &timing(2.0, 1.0), 5e-4);
}

#[test]
fn every_metric_converges_pathwise_on_the_random_and_iso8608_roads() {
    // A random road is a function of (seed, time) alone (random_road.rs), so one seed is one
    // road at every step and each metric must converge as on a deterministic input. Its
    // interpolant has kinks at the grid points (z̈ jumps on the random road, ż on the ISO one),
    // which leave first-order terms: 5e-4 as for the switching above.
    for road in [Road::Random, Road::Iso8608] {
        let quarter: Vec<InstanceSpec> = [
            (Control::Balance, 1.0),
            (Control::Balance, 7.0),
            (Control::Passive, 3.0),
        ]
        .iter()
        .map(|&(control, seed)| {
            spec(
                Modes::quarter_car(control, road),
                &[(Param::RoadSeed, seed)],
            )
        })
        .collect();
        converges_pathwise(
            &format!("quarter car, {road:?}"),
            &quarter,
            &timing(4.0, 1.0),
            5e-4,
        );
        let full = vec![spec(
            Modes::full_car(road, frictionmap::model::coeffs::ALL_WHEELS, 0b1111),
            &[(Param::RoadSeed, 2.0)],
        )];
        converges_pathwise(
            &format!("full car, {road:?}"),
            &full,
            &timing(2.0, 1.0),
            5e-4,
        );
    }
}

#[test]
fn metrics_converge_toward_the_coulomb_limit_as_v_eps_falls() {
    // docs/model.md §3: sgn_ε(v) = tanh(v/v_ε) tends to sgn(v) as v_ε → 0. Halve v_ε from 1 cm/s to
    // 0.156 mm/s on the default semi-active car, each at its own automatic dt (the friction
    // slope μF_n/v_ε sets the step), and check that the metrics settle geometrically; then
    // extrapolate the limit from the last three points.
    let t = timing(6.0, 3.0);
    let v_eps: Vec<f64> = (0..7).map(|k| 0.01 / 2f64.powi(k)).collect();
    let runs: Vec<InstanceResult> = v_eps
        .iter()
        .map(|&v| {
            let s = spec(
                Modes::quarter_car(Control::Balance, Road::Sine),
                &[(Param::FrictionVelocityScale, v)],
            );
            let dt = choose_dt(std::slice::from_ref(&s), &t).unwrap();
            run_cpu_at(&[s], &t, dt).remove(0)
        })
        .collect();
    for m in [
        Metric::BodyAccelRms,
        Metric::WorkingSpaceRms,
        Metric::FrictionPowerMean,
        Metric::HydraulicPowerMean,
    ] {
        let x: Vec<f64> = runs.iter().map(|r| value(r, m).unwrap()).collect();
        let changes: Vec<f64> = x.windows(2).map(|w| (w[1] - w[0]).abs()).collect();
        // Below v_ε ≈ 1 mm/s the change per halving shrinks by at least 0.7 each time (about
        // 0.56 measured: the approach is close to first order in v_ε).
        let n = changes.len();
        for k in n - 3..n {
            assert!(
                changes[k] <= 0.7 * changes[k - 1],
                "{} does not settle as v_ε halves: {x:?}",
                m.name()
            );
        }
        // Geometric extrapolation: after the last point the remaining error is its change
        // times r / (1 − r), r the ratio of the last two changes.
        let r = changes[n - 1] / changes[n - 2];
        let limit = x[n] + (x[n] - x[n - 1]) * r / (1.0 - r);
        let off = |k: usize| (x[k] - limit).abs() / limit.abs();
        eprintln!(
            "{:<22} {x:.6?}: Coulomb limit ≈ {limit:.6}; default v_ε off by {:.3} %, 1 cm/s by {:.3} %",
            m.name(),
            off(2) * 100.0,
            off(0) * 100.0
        );
        // The model's first specification put the default within ≈ 0.3 % of the limit for body_accel_rms; hold
        // every metric here to 1 % at the default and 0.3 % at the finest v_ε.
        if m == Metric::BodyAccelRms {
            assert!(
                off(2) < 3e-3,
                "{}: default v_ε {:.3} % off",
                m.name(),
                off(2) * 100.0
            );
        }
        assert!(
            off(2) < 1e-2,
            "{}: default v_ε {:.3} % off",
            m.name(),
            off(2) * 100.0
        );
        assert!(
            off(n) < 3e-3,
            "{}: finest v_ε {:.3} % off",
            m.name(),
            off(n) * 100.0
        );
    }
}

/// The shipped random-road scenario is converged in the friction smoothing: every instance's
/// body_accel_rms at v_ε/8 (0.3125 mm/s, a step about 7 times smaller) is within 0.5 % of the
/// default's (measured 0.08 %; docs/model.md §3 has the study over every shipped scenario,
/// including the sine points where the damper sticks and the smoothing is not converged).
#[test]
fn the_random_road_scenario_is_converged_in_v_eps() {
    use frictionmap::engine::batch::choose_steps;
    use frictionmap::run::{run_instances, Backend};
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/scenarios/random_road.toml");
    let sc = frictionmap::scenario::Scenario::load(std::path::Path::new(path)).unwrap();
    let job = sc.job(None).unwrap();
    let instances = job.instances.instances(0..job.instances.len()).unwrap();
    let run = |scale: f64| {
        let mut inst = instances.clone();
        for i in &mut inst {
            i.params[Param::FrictionVelocityScale] *= scale;
        }
        let steps = choose_steps(&inst, &sc.timing).unwrap();
        run_instances(&inst, &steps, &sc.timing, &Backend::Cpu, &|_| {})
            .unwrap()
            .results
    };
    let (default, fine) = (run(1.0), run(0.125));
    let m = Metric::BodyAccelRms.index();
    for (i, (a, b)) in default.iter().zip(&fine).enumerate() {
        let (a, b) = (a.metrics[m].unwrap(), b.metrics[m].unwrap());
        assert!(
            (a - b).abs() <= 0.005 * b,
            "instance {i} ({}): {a} at the default v_ε against {b} at v_ε/8",
            instances[i].case
        );
    }
}
