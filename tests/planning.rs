//! Planning: the step limit that skips modes which cannot bind is the limit of every mode
//! walked; a shard plans only its own part and that part is the slice of the whole plan; a
//! run stays inside a memory cap far below what holding every instance would take.

// `!(x >= limit)` as the planner writes it: a NaN must fail it.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

mod common;

use frictionmap::engine::batch::{instance_modes, InstanceSpec};
use frictionmap::engine::stability::{step_limit, StepLimit, DT_MAX, MARGIN};
use frictionmap::explore::design::SplitMix64;
use frictionmap::model::coeffs::{self, Control, Demand, Modes, Road, Supply};
use frictionmap::model::{ModeEntry, ModelKind, Tyre};
use frictionmap::numerics::rk4::step_limit_along;

/// Every mode computed and walked, the first smallest kept: the definition the planner's
/// shortcut must reproduce bit for bit.
fn every_mode_walked(entries: &[ModeEntry]) -> StepLimit {
    let mut best = StepLimit {
        dt_max: f64::INFINITY,
        rate: 0.0,
        mode: "none",
    };
    for m in ModeEntry::all(entries) {
        let h = MARGIN * step_limit_along(m.re, m.im);
        if !(h >= best.dt_max) {
            best = StepLimit {
                dt_max: if h.is_nan() { 0.0 } else { h },
                rate: (m.re * m.re + m.im * m.im).sqrt(),
                mode: m.name,
            };
        }
    }
    best
}

#[test]
fn the_step_limit_that_skips_modes_is_every_mode_walked() {
    let mut rng = SplitMix64::new(22);
    let pick = |rng: &mut SplitMix64, n: usize| (rng.next_f64() * n as f64) as usize % n;
    let mut with_deferred = 0;
    for i in 0..6000 {
        let model = match i % 10 {
            0 => ModelKind::FullCar,
            1..=3 => ModelKind::HydraulicDrive,
            _ => ModelKind::QuarterCar,
        };
        let modes = Modes {
            model,
            control: Control::ALL[pick(&mut rng, Control::ALL.len())],
            road: Road::ALL[pick(&mut rng, Road::ALL.len())],
            supply: Supply::ALL[pick(&mut rng, Supply::ALL.len())],
            demand: Demand::ALL[pick(&mut rng, Demand::ALL.len())],
            tyre: Tyre::ALL[pick(&mut rng, Tyre::ALL.len())],
            input_wheel: pick(&mut rng, 5) as u8,
            friction_mask: pick(&mut rng, 16) as u8,
        };
        let s = InstanceSpec {
            case: String::new(),
            modes,
            params: common::random_params(&mut rng),
        };
        let window = coeffs::metrics_window(s.modes, &s.params, DT_MAX, 0.0, 1.0);
        let c = coeffs::build(s.modes, &s.params, DT_MAX, window);
        let entries = instance_modes(&s, &c);
        let fast = step_limit(&entries);
        let slow = every_mode_walked(&entries);
        assert_eq!(
            (fast.dt_max.to_bits(), fast.rate.to_bits(), fast.mode),
            (slow.dt_max.to_bits(), slow.rate.to_bits(), slow.mode),
            "instance {i}: {modes:?}"
        );
        if entries.len() < ModeEntry::all(&entries).len() {
            with_deferred += 1;
        }
    }
    // The draws exercise deferred entries (the hydraulics of most instances).
    assert!(with_deferred > 1000, "{with_deferred}");
}
