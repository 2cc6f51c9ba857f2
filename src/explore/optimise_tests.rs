//! Tests of [`super`] (optimise.rs).

use super::*;

#[test]
fn constraints_parse_with_their_implied_aggregates() {
    let c = Constraint::parse("working_space_peak<=0.03").unwrap();
    assert_eq!(
        (c.aggregate, c.upper, c.limit),
        (Aggregate::Max, true, 0.03)
    );
    let c = Constraint::parse("hydraulic_power_mean <= 300").unwrap();
    assert_eq!(c.aggregate, Aggregate::Mean);
    let c = Constraint::parse("rms(body_accel_rms)>=0.1").unwrap();
    assert_eq!((c.aggregate, c.upper), (Aggregate::Rms, false));
    assert_eq!(c.violation(0.05), 0.5);
    assert_eq!(c.violation(0.2), 0.0);
    assert_eq!(c.violation(f64::NAN), f64::INFINITY);
    for bad in [
        "working_space_peak",
        "working_space_peek<=1",
        "working_space_peak<=x",
        "avg(working_space_peak)<=1",
        "max(working_space_peak<=1",
        "working_space_peak<=inf",
    ] {
        assert!(Constraint::parse(bad).is_err(), "{bad}");
    }
    // Quantiles, a safety margin and the chance constraint.
    let c = Constraint::parse("p95(tyre_load_ratio)<=0.4").unwrap();
    assert_eq!(c.aggregate, Aggregate::Percentile(95.0));
    assert_eq!(c.value_name(), "p95_tyre_load_ratio");
    let c = Constraint::parse("mean+2sd(hydraulic_power_mean)<=300").unwrap();
    assert_eq!(c.aggregate, Aggregate::MeanPlusSd(2.0));
    assert_eq!(c.label(), "mean+2sd(hydraulic_power_mean)<=300");
    let c = Constraint::parse("P(tyre_load_ratio>0.4)<=0.05").unwrap();
    assert_eq!(
        (c.metric.name(), c.aggregate, c.limit),
        (
            "tyre_load_ratio",
            Aggregate::Share {
                above: true,
                threshold: 0.4
            },
            0.05
        )
    );
    assert_eq!(c.label(), "P(tyre_load_ratio>0.4)<=0.05");
    assert_eq!(c.value_name(), "share_tyre_load_ratio_above_0.4");
    assert_eq!(Constraint::parse(&c.label()).unwrap(), c);
    assert_eq!(c.margin(0.03), 0.05 - 0.03);
    for (bad, needle) in [
        ("P(tyre_load_ratio>0.4)<=2", "0 ≤ p ≤ 1"),
        ("P(tyre_load_ratio)<=0.1", "needs a threshold"),
        ("tyre_load_ratio>0.4<=0.1", "belongs in P("),
        ("p200(tyre_load_ratio)<=0.1", "outside 0 ≤ p ≤ 100"),
    ] {
        let e = Constraint::parse(bad).unwrap_err();
        assert!(e.message.contains(needle), "{bad}: {}", e.message);
    }
    let e = Constraint::parse("working_space_peek<=1").unwrap_err();
    assert!(
        e.message.contains("did you mean `working_space_peak`?"),
        "{}",
        e.message
    );
}

#[test]
fn aggregates_and_feasibility_ranking() {
    assert_eq!(Aggregate::Mean.of(&[1.0, 3.0]), 2.0);
    assert_eq!(Aggregate::Max.of(&[1.0, 3.0]), 3.0);
    assert_eq!(Aggregate::Rms.of(&[3.0, 4.0]), (12.5f64).sqrt());
    assert!(Aggregate::Mean.of(&[1.0, f64::NAN]).is_nan());
    let e = |objective: f64, violation: f64| Evaluated {
        unit: vec![],
        objective,
        per_condition: vec![],
        constraint_values: vec![],
        extra: vec![],
        reported: vec![],
        violation,
    };
    // Feasible by objective, then infeasible by violation, then no value.
    let gen = [
        e(5.0, 0.0),
        e(1.0, 0.2),
        e(2.0, 0.0),
        e(0.5, 0.1),
        e(f64::NAN, f64::INFINITY),
    ];
    let f = fitness(&gen);
    let mut order: Vec<usize> = (0..5).collect();
    order.sort_by(|&a, &b| f[a].total_cmp(&f[b]));
    assert_eq!(order, vec![2, 0, 3, 1, 4]);
}
