//! The friction laws (docs/model.md §2.1): the smooth tanh law and Karnopp's stick–slip law. At
//! the paper's stuck point (0.8 Hz, 7 mm, no viscous damping) the damper sticks for most of each
//! cycle; there the smooth law's transmissibility moves with v_ε, while Karnopp's converges as
//! the step and the stick band shrink together; where the damper slides, the two agree.

mod common;

use common::spec;
use frictionmap::engine::batch::InstanceSpec;
use frictionmap::model::metrics::Metric;
use frictionmap::model::{Control, FrictionLaw, Modes, Road};
use frictionmap::params::Param;

fn car(friction: FrictionLaw, frequency: f64, band: f64) -> InstanceSpec {
    spec(
        Modes {
            friction,
            ..Modes::quarter_car(Control::Balance, Road::Sine)
        },
        &[
            (Param::DampingRatio, 0.0),
            (Param::RoadFrequency, frequency),
            (Param::FrictionVelocityScale, band),
        ],
    )
}

fn transmissibility(friction: FrictionLaw, frequency: f64, band: f64, dt: f64) -> f64 {
    let r = common::run_cpu_at(
        &[car(friction, frequency, band)],
        &common::timing(10.0, 5.0),
        dt,
    );
    common::metric(&r[0], Metric::Transmissibility)
}

/// The stuck point: the step and the stick band halved together three times (band 2.5 mm/s at
/// 12 µs down to 0.31 mm/s at 1.5 µs) change Karnopp's transmissibility by at most 0.2 % a
/// halving (measured: 1.4e-4, 3.7e-5, 1.0e-5 relative, towards 1.1860). The smooth law over the
/// same halvings of v_ε moves by 1.4 % and not monotonically (1.0374, 1.0347, 1.0340, 1.0351,
/// 1.0468): it creeps where the damper should stick.
#[test]
fn karnopp_converges_at_the_stuck_point() {
    let values: Vec<f64> = (0..4)
        .map(|k| {
            let h = 0.5f64.powi(k);
            transmissibility(FrictionLaw::Karnopp, 0.8, 2.5e-3 * h, 1.2e-5 * h)
        })
        .collect();
    eprintln!("stuck point, Karnopp: {values:?}");
    for w in values.windows(2) {
        let change = (w[1] - w[0]).abs() / w[0];
        assert!(change <= 2e-3, "{values:?}: {change:e} in one halving");
    }
}

/// Where the smooth law has converged (its last halving of v_ε moves it by at most 0.2 %), the
/// two laws agree within 0.5 % (measured: 0.13 % at 3 Hz, 0.18 % at 5 Hz, 0.05 % at 8 Hz): the
/// smooth law's creep vanishes with v_ε, and what is left is the same friction.
#[test]
fn where_the_smooth_law_converges_the_two_laws_agree() {
    for f in [3.0, 5.0, 8.0] {
        let smooth: Vec<f64> = [6.25e-4, 3.125e-4]
            .iter()
            .map(|&v| transmissibility(FrictionLaw::Smooth, f, v, 4.8 * v * 1e-3))
            .collect();
        let converged = (smooth[1] - smooth[0]).abs() / smooth[0];
        assert!(
            converged <= 2e-3,
            "{f} Hz: the smooth law {smooth:?} has not converged"
        );
        let karnopp = transmissibility(FrictionLaw::Karnopp, f, 6.25e-4, 3e-6);
        let apart = (karnopp - smooth[1]).abs() / smooth[1];
        eprintln!("{f} Hz: smooth {smooth:?}, Karnopp {karnopp}: {apart:.2e} apart");
        assert!(
            apart <= 5e-3,
            "{f} Hz: Karnopp {karnopp} against smooth {}",
            smooth[1]
        );
    }
}

/// The holding force by hand: inside the band the force that keeps the velocity less the
/// slope term, at most μF_n either way; outside it the sliding force; and the control laws read
/// a velocity inside the band as zero under Karnopp's law only.
#[test]
fn the_holding_force_is_capped_and_the_stuck_damper_reads_as_still() {
    use frictionmap::model::coeffs::build;
    use frictionmap::model::friction::{control_velocity, karnopp_force};
    let modes = |friction| Modes {
        friction,
        ..Modes::quarter_car(Control::Balance, Road::Sine)
    };
    let p = common::params(&[]);
    let c = build(modes(FrictionLaw::Karnopp), &p, 1e-5, (0, 10));
    let (v_eps, mu) = (p[Param::FrictionVelocityScale], p[Param::Mu]);
    let f_n = 1000.0;
    let cap = mu * f_n;
    // At rest inside the band: the holding force itself, within the cap.
    assert_eq!(karnopp_force(&c, f_n, 0.0, 150.0), 150.0);
    assert_eq!(karnopp_force(&c, f_n, 0.0, 1e4), cap);
    assert_eq!(karnopp_force(&c, f_n, 0.0, -1e4), -cap);
    // Moving inside the band: less μF_n ẋ/v_ε.
    let xd = 0.5 * v_eps;
    let got = karnopp_force(&c, f_n, xd, 100.0);
    assert!((got - (100.0 - 0.5 * cap)).abs() < 1e-9, "{got}");
    // Sliding: −μF_n sgn(ẋ), whatever would hold it.
    assert_eq!(karnopp_force(&c, f_n, 2.0 * v_eps, 0.0), -cap);
    assert_eq!(karnopp_force(&c, f_n, -2.0 * v_eps, 0.0), cap);
    assert_eq!(control_velocity(&c, 0.5 * v_eps), 0.0);
    assert_eq!(control_velocity(&c, 2.0 * v_eps), 2.0 * v_eps);
    let smooth = build(modes(FrictionLaw::Smooth), &p, 1e-5, (0, 10));
    assert_eq!(control_velocity(&smooth, 0.5 * v_eps), 0.5 * v_eps);
}

/// The seven-DOF car refuses Karnopp's law with a line that says why, and the hydraulic drive
/// refuses `friction` altogether.
#[test]
fn karnopp_is_refused_where_it_is_not_written() {
    let dir = common::scratch_dir("friction_laws", "refusals");
    let cases = [
        (
            "model = \"full_car\"\nfriction = \"karnopp\"",
            "coupled through the body",
        ),
        (
            "model = \"hydraulic_drive\"\nfriction = \"smooth\"",
            "has no friction damper",
        ),
        ("friction = \"coulomb\"", "smooth | karnopp"),
    ];
    for (i, (sim, needle)) in cases.iter().enumerate() {
        let path = dir.join(format!("s{i}.toml"));
        std::fs::write(
            &path,
            format!("[simulation]\n{sim}\nduration = 1.0\nsettle_time = 0.5\n"),
        )
        .unwrap();
        common::refused(
            common::frictionmap()
                .args(["simulate", path.to_str().unwrap(), "--out"])
                .arg(dir.join(format!("s{i}.csv"))),
            needle,
        );
    }
}
