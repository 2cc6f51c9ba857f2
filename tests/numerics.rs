//! The numerical edges of the engine, on the CPU reference: no state however wild aborts a run
//! (property test through every model's right-hand side and driver), the frictional memory's
//! interpolation against hand-computed values, the dt floor and the step-count ceiling, and a
//! dead pump that must stay a quiet system rather than diverge.

mod common;

use common::{spec, timing};
use frictionmap::engine::batch::{build_batch, choose_dt, StepChoice, Timing};
use frictionmap::engine::reference::{integrate_model, run_batch};
use frictionmap::explore::design::SplitMix64;
use frictionmap::model::coeffs::{build, metrics_window};
use frictionmap::model::friction::delayed_normal_force;
use frictionmap::model::hydraulic_drive::HydraulicDrive;
use frictionmap::model::quarter_car::QuarterCar;
use frictionmap::model::vehicle::FullCar;
use frictionmap::model::{Control, Demand, Model, Modes, Road, Status, Supply};
use frictionmap::params::{Param, ParamValues};

/// A value from a distribution meant to break things: huge, tiny, signed, zero, NaN, ±inf.
fn wild(rng: &mut SplitMix64) -> f64 {
    let u = rng.next_f64();
    match (u * 10.0) as u32 {
        0 => f64::NAN,
        1 => f64::INFINITY,
        2 => f64::NEG_INFINITY,
        3 => 0.0,
        4 => (rng.next_f64() - 0.5) * 1e300,
        5 => (rng.next_f64() - 0.5) * 1e-300,
        6 => -1e8 * rng.next_f64(),
        _ => (rng.next_f64() - 0.5) * 10f64.powf(rng.next_f64() * 20.0 - 10.0),
    }
}

/// Parameters drawn over the whole box (log-uniform where the bounds span two decades).
fn random_params(rng: &mut SplitMix64) -> ParamValues {
    let mut p = common::random_params(rng);
    p[Param::ReturnPressure] = rng.next_f64() * 0.5 * p[Param::CrackingPressure];
    p
}

/// Drives `n` wild states through a model's right-hand side (every stage offset) and through
/// a few driver steps: nothing panics, and a run from a non-finite or out-of-bounds state ends
/// as diverged.
fn wild_states_never_abort<M: Model>(modes: impl Fn(&mut SplitMix64) -> Modes, n: usize) {
    let mut rng = SplitMix64::new(7);
    let mut diverged = 0;
    for _ in 0..n {
        let m = modes(&mut rng);
        let p = random_params(&mut rng);
        let dt = 1e-5;
        let mut c = build(m, &p, dt, (0, 4));
        c.k_end = 4;
        let data = M::instance_data(m, &p);
        let mut y = M::zero_state();
        for v in y.as_mut() {
            *v = wild(&mut rng);
        }
        let f_n = [
            wild(&mut rng),
            wild(&mut rng),
            wild(&mut rng),
            wild(&mut rng),
        ];
        for stage in [0.0, 0.5, 1.0] {
            let inputs = M::step_inputs(&c, 3, &mut M::road_start(&c));
            let _ = M::rhs(&c, &data, &y, 3, stage, &inputs, &f_n);
        }
        let (_, status) = integrate_model::<M>(&c, &data, dt, 3, &y, |_, _, _| {});
        let finite = y.as_ref().iter().all(|v| v.is_finite());
        if !finite {
            assert_eq!(status, Status::Diverged { step: 0 }, "a non-finite start");
        }
        if status != Status::Ok {
            diverged += 1;
        }
    }
    eprintln!("{n} wild states: {diverged} diverged, none aborted");
    assert!(diverged > n / 4, "the wild states should mostly diverge");
}

fn pick<T: Copy>(rng: &mut SplitMix64, v: &[T]) -> T {
    v[(rng.next_f64() * v.len() as f64) as usize % v.len()]
}

#[test]
fn no_state_however_wild_aborts_the_quarter_car() {
    wild_states_never_abort::<QuarterCar>(
        |rng| {
            let mut m = Modes::quarter_car(pick(rng, Control::ALL), pick(rng, Road::ALL));
            m.supply = pick(rng, Supply::ALL);
            m
        },
        20_000,
    );
}

#[test]
fn no_state_however_wild_aborts_the_hydraulic_drive() {
    wild_states_never_abort::<HydraulicDrive>(
        |rng| {
            let mut m = Modes::hydraulic_drive(pick(rng, Demand::ALL));
            m.supply = pick(rng, Supply::ALL);
            m
        },
        20_000,
    );
}

#[test]
fn no_state_however_wild_aborts_the_full_car() {
    wild_states_never_abort::<FullCar>(
        |rng| {
            let mask = (rng.next_f64() * 16.0) as u8 % 16;
            let wheel = (rng.next_f64() * 5.0) as u8 % 5;
            Modes::full_car(pick(rng, Road::ALL), wheel, mask)
        },
        4_000,
    );
}

#[test]
fn delayed_normal_force_interpolates_holds_and_clamps_as_specified() {
    // Samples of steps 0..=5 in a ring of 8: F_n(k) = 10 k + 1.
    let mut h = vec![0.0; 8];
    for k in 0..=5u64 {
        h[(k % 8) as usize] = 10.0 * k as f64 + 1.0;
    }
    let f = |k: u64, stage: f64, delay: f64| delayed_normal_force(&h, k, stage, delay);
    // T = 2.25 steps at stage ½ of step 5: t − T = 3.25 steps → 10·3.25 + 1.
    assert!((f(5, 0.5, 2.25) - 33.5).abs() < 1e-12);
    // Whole-step delay at a step boundary reads the sample itself.
    assert_eq!(f(5, 0.0, 2.0), 31.0);
    // T < dt: a query later than the newest sample takes the newest (a one-step hold).
    assert_eq!(f(5, 1.0, 0.25), 51.0);
    assert_eq!(f(5, 0.5, 0.0), 51.0);
    // Times before t = 0 read F_n(0).
    assert_eq!(f(1, 0.0, 3.5), 1.0);
    assert_eq!(f(2, 0.5, 2.5), 1.0);
    // Exactly at t = 0 with a fraction: between samples 0 and 1.
    assert!((f(2, 0.5, 2.0) - 6.0).abs() < 1e-12);
}

#[test]
fn a_dead_pump_on_the_physical_supply_is_a_quiet_system_not_a_divergence() {
    for model in ["quarter_car", "hydraulic_drive"] {
        let modes = if model == "quarter_car" {
            Modes {
                supply: Supply::Physical,
                ..Modes::quarter_car(Control::Balance, Road::Sine)
            }
        } else {
            Modes {
                supply: Supply::Physical,
                ..Modes::hydraulic_drive(Demand::Pressure)
            }
        };
        let inst = spec(
            modes,
            &[(Param::PumpFlow, 0.0), (Param::DemandFrequency, 5.0)],
        );
        let t = timing(1.2, 0.4);
        let batch = build_batch(
            std::slice::from_ref(&inst),
            &t,
            choose_dt(std::slice::from_ref(&inst), &t).unwrap(),
        )
        .unwrap();
        let r = run_batch(&batch, &|_| {});
        assert_eq!(r[0].status, Status::Ok, "{model} with pump_flow = 0");
    }
}

#[test]
fn a_step_below_the_floor_and_a_count_past_the_ceiling_are_refused() {
    let inst = spec(Modes::quarter_car(Control::Passive, Road::Sine), &[]);
    let fixed = |dt: f64, duration: f64| Timing {
        step: StepChoice::Fixed(dt),
        duration,
        settle_time: 0.0,
    };
    let e = choose_dt(std::slice::from_ref(&inst), &fixed(1e-9, 1.0)).unwrap_err();
    assert!(e.message.contains("below the floor"), "{}", e.message);
    assert_eq!(e.exit_code(), 2);
    // 3600 s at 1e-6 s is 3.6e9 steps: more than one instance may take.
    let e = build_batch(std::slice::from_ref(&inst), &fixed(1e-6, 3600.0), 1e-6).unwrap_err();
    assert!(e.message.contains("more than"), "{}", e.message);
    let w = metrics_window(inst.modes, &inst.params, 1e-6, 0.0, 3600.0);
    assert!(
        w.1 > u32::MAX as u64 / 2,
        "the window itself is computed in u64: {w:?}"
    );
    // A stiff instance whose automatic step would fall below the floor names its mode.
    let stiff = spec(
        Modes::quarter_car(Control::Balance, Road::Sine),
        &[
            (Param::FrictionVelocityScale, 1e-6),
            (Param::Mu, 1.0),
            (Param::UnsprungMass, 1.0),
            (Param::PistonArea, 1e-2),
        ],
    );
    if let Err(e) = choose_dt(&[stiff], &timing(1.0, 0.0)) {
        assert!(e.message.contains("mode"), "{}", e.message);
    }
}
