//! `frictionmap pareto`: the front of a results table equals the definition (no other row
//! better in every objective) computed here by brute force, maximised columns count negated,
//! rows without a number are left out and counted, and bad requests are refused.

mod common;

use frictionmap::explore::design::SplitMix64;
use std::path::Path;

fn dominated(a: &[f64], b: &[f64]) -> bool {
    a.iter().zip(b).all(|(x, y)| x <= y) && a.iter().zip(b).any(|(x, y)| x < y)
}

#[test]
fn the_front_of_a_table_is_the_definition() {
    let dir = common::scratch_dir("pareto", "front");
    let mut rng = SplitMix64::new(4);
    let mut text = String::from("instance,case,comfort,power,travel\n");
    let mut rows: Vec<[f64; 3]> = Vec::new();
    for i in 0..200 {
        let v = [
            rng.below(12) as f64 / 4.0,
            rng.below(12) as f64 * 10.0,
            rng.below(12) as f64 / 100.0,
        ];
        rows.push(v);
        text += &format!("{i},c,{},{},{}\n", v[0], v[1], v[2]);
    }
    // Rows without a number in an objective are left out.
    text += "200,c,,1,1\n201,c,nan,1,1\n";
    let table = dir.join("t.csv");
    std::fs::write(&table, &text).unwrap();
    let out = dir.join("front.csv");
    let s = |p: &Path| p.to_str().unwrap().to_string();
    // comfort and travel minimised, power maximised (entered negated).
    let err = common::succeed(
        common::frictionmap()
            .args(["pareto", &s(&table), "--minimise", "comfort,travel"])
            .args(["--maximise", "power", "--out", &s(&out)]),
    );
    let objective = |v: &[f64; 3]| [v[0], -v[1], v[2]];
    let want: Vec<usize> = (0..rows.len())
        .filter(|&i| {
            !rows
                .iter()
                .any(|r| dominated(&objective(r), &objective(&rows[i])))
        })
        .collect();
    let got: Vec<usize> = std::fs::read_to_string(&out)
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| l.split(',').next().unwrap().parse().unwrap())
        .collect();
    assert_eq!(got, want);
    assert!(
        err.contains(&format!("{} of 202 rows are non-dominated", want.len()))
            && err.contains("2 rows left out"),
        "{err}"
    );
    for (args, needle) in [
        (vec!["--minimise", "comfrt"], "did you mean `comfort`?"),
        (vec![], "needs objectives"),
        (
            vec!["--minimise", "comfort", "--maximise", "comfort"],
            "named twice",
        ),
        (
            vec!["--minimise", "comfort", "--out", &s(&table)],
            "is the input table",
        ),
    ] {
        common::refused(
            common::frictionmap()
                .args(["pareto", &s(&table)])
                .args(&args),
            needle,
        );
    }
    assert_eq!(
        std::fs::read_to_string(&table).unwrap(),
        text,
        "input untouched"
    );
    let dup = dir.join("dup.csv");
    std::fs::write(&dup, "a,a,b\n1,2,3\n").unwrap();
    for (file, args, needle) in [
        (&dup, vec!["--minimise", "a,b"], "more than once"),
        (&table, vec!["--minimise", ","], "empty"),
    ] {
        common::refused(
            common::frictionmap().args(["pareto", &s(file)]).args(&args),
            needle,
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}
