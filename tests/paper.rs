//! The paper's experiments that the model reproduces, held as tests (README, "The paper's
//! experiments"): Fig. 23's measured levels on the shipped seven-DOF random-road scenario.

use frictionmap::engine::batch::choose_steps;
use frictionmap::model::metrics::Metric;
use frictionmap::params::Param;
use frictionmap::run::{run_instances, Backend};
use frictionmap::scenario::Scenario;

/// Fig. 23: rear-right body acceleration RMS 0.58 m/s² with the friction damper, 0.75 m/s² for
/// the original car, on 25 Hz filtered white noise. The defaults (cg_to_rear_axle = 1.5 m)
/// with the scenario's 2.2 mm give both levels and their ratio within 15 %, averaged over four
/// road realisations (their scatter is about 3 %).
#[test]
fn the_seven_dof_defaults_reproduce_fig_23() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/scenarios/full_car_random_road.toml"
    );
    let sc = Scenario::load(std::path::Path::new(path)).unwrap();
    let mut instances = Vec::new();
    for seed in 1..=4 {
        let mut p = sc.fixed;
        p[Param::RoadSeed] = seed as f64;
        instances.extend(sc.instances_from_points(&[p]));
    }
    let steps = choose_steps(&instances, &sc.timing).unwrap();
    let run = run_instances(&instances, &steps, &sc.timing, &Backend::Cpu, &|_| {}).unwrap();
    let m = Metric::from_name("body_accel_rms_rr").unwrap();
    let mean = |case: &str| {
        let v: Vec<f64> = instances
            .iter()
            .zip(&run.results)
            .filter(|(i, _)| i.case == case)
            .map(|(_, r)| r.metrics[m.index()].unwrap())
            .collect();
        assert_eq!(v.len(), 4);
        v.iter().sum::<f64>() / 4.0
    };
    let (semi, passive) = (mean("friction_damper_rr"), mean("passive"));
    let within = |got: f64, paper: f64| (got / paper - 1.0).abs() <= 0.15;
    assert!(
        within(semi, 0.58),
        "friction damper {semi} m/s² against 0.58"
    );
    assert!(
        within(passive, 0.75),
        "original car {passive} m/s² against 0.75"
    );
    assert!(
        within(semi / passive, 0.58 / 0.75),
        "ratio {} against {}",
        semi / passive,
        0.58 / 0.75
    );
}
