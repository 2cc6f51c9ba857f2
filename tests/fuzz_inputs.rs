//! Structured fuzzing of the readers: mutations of every shipped scenario, random `--params`
//! CSVs (rows inside the bounds, at them, just past them, malformed), and absurd command-line
//! options. Over 10⁴ cases, each must end in one of two ways: refused as bad input (exit code 2)
//! with a one-line message, or accepted with a finite cost (a step between the floor and the
//! ceiling, at least one step, a finite estimated time). Never a panic, never an abort.

mod common;

use frictionmap::engine::plan::Cost;
use frictionmap::engine::stability::{DT_MAX, DT_MIN};
use frictionmap::error::{Error, ErrorKind};
use frictionmap::explore::design::SplitMix64;
use frictionmap::explore::space::simulate_job;
use frictionmap::params::{ValueKind, PARAMS};
use frictionmap::run::choose_step;
use frictionmap::scenario::Scenario;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};
use toml::{Table, Value};

/// How one case ended.
#[derive(Default, Debug)]
struct Tally {
    accepted: usize,
    refused: usize,
    /// Every 400th refusal's message, printed to read their clarity.
    samples: Vec<String>,
    /// Cases that broke the contract, with what happened.
    broken: Vec<String>,
}

impl Tally {
    /// Reads a case's outcome: a panic, an error that is not bad input or spans lines, or a
    /// cost that is not finite breaks the contract.
    fn record(&mut self, what: &str, outcome: std::thread::Result<Result<Cost, Error>>) {
        match outcome {
            Err(panic) => {
                let msg = panic
                    .downcast_ref::<String>()
                    .cloned()
                    .or_else(|| panic.downcast_ref::<&str>().map(|s| s.to_string()))
                    .unwrap_or_default();
                self.broken.push(format!("{what}: panicked: {msg}"));
            }
            Ok(Err(e)) => {
                if e.kind != ErrorKind::Input {
                    self.broken
                        .push(format!("{what}: not an input error ({:?}): {e}", e.kind));
                } else if e.message.contains('\n') || e.message.trim().is_empty() {
                    self.broken
                        .push(format!("{what}: message not one line: {:?}", e.message));
                } else {
                    if self.refused.is_multiple_of(400) {
                        self.samples.push(e.message.clone());
                    }
                    self.refused += 1;
                }
            }
            Ok(Ok(cost)) => {
                let secs = cost.seconds_at(1e7);
                if (DT_MIN..=DT_MAX).contains(&cost.dt)
                    && cost.instance_steps >= 1
                    && cost.instances >= 1
                    && secs.is_finite()
                    && secs > 0.0
                {
                    self.accepted += 1;
                } else {
                    self.broken.push(format!("{what}: accepted with {cost:?}"));
                }
            }
        }
    }

    fn check(&self, label: &str, at_least: usize) {
        eprintln!(
            "{label}: {} cases, {} accepted with a finite cost, {} refused on one line, {} broken",
            self.accepted + self.refused + self.broken.len(),
            self.accepted,
            self.refused,
            self.broken.len()
        );
        for m in &self.samples {
            eprintln!("  refused: {m}");
        }
        assert!(
            self.broken.is_empty(),
            "{label}: {} cases broke the contract, e.g.:\n{}",
            self.broken.len(),
            self.broken
                .iter()
                .take(10)
                .cloned()
                .collect::<Vec<_>>()
                .join("\n")
        );
        // Both outcomes must occur, or the mutations are not exercising the readers.
        assert!(
            self.accepted >= at_least / 20 && self.refused >= at_least / 20,
            "{label}: {self:?}"
        );
        assert!(
            self.accepted + self.refused >= at_least,
            "{label}: {self:?}"
        );
    }
}

/// Parses, expands and costs a scenario (and `--params` file) the way `simulate` does before
/// anything runs; the plan is costed, not run.
fn plan(text: &str, params: Option<&Path>) -> Result<Cost, Error> {
    let sc = Scenario::parse(text, "fuzz.toml")?;
    let job = simulate_job(&sc, params)?;
    // A sweep of up to 10⁶ instances is legitimate, and costing it takes seconds; the fuzzing
    // keeps to plans it can cost quickly (the large ones are tested in refusals.rs).
    if job.instances.len() > 5_000 {
        return Err(Error::input("too large to cost here"));
    }
    choose_step(&job, 1 << 15).map(|p| p.cost)
}

fn shipped_scenarios() -> Vec<(String, String)> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios");
    let mut v: Vec<(String, String)> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .map(|p| {
            (
                p.file_name().unwrap().to_string_lossy().into_owned(),
                std::fs::read_to_string(&p).unwrap(),
            )
        })
        .collect();
    v.sort();
    v
}

fn pick<'a, T>(rng: &mut SplitMix64, v: &'a [T]) -> &'a T {
    &v[(rng.next_u64() % v.len() as u64) as usize]
}

/// A value meant to break a reader: wrong types, zeros, signs, extremes, non-finite floats.
fn hostile_value(rng: &mut SplitMix64) -> Value {
    let choices: Vec<Value> = vec![
        Value::Float(0.0),
        Value::Float(-0.0),
        Value::Float(-1.0),
        Value::Float(1e308),
        Value::Float(-1e308),
        Value::Float(f64::NAN),
        Value::Float(f64::INFINITY),
        Value::Float(f64::NEG_INFINITY),
        Value::Float(1e-320),
        Value::Float(1e-12),
        Value::Float(0.5),
        Value::Float(1e9),
        Value::Integer(0),
        Value::Integer(-1),
        Value::Integer(1),
        Value::Integer(7),
        Value::Integer(i64::MAX),
        Value::Integer(i64::MIN),
        Value::String(String::new()),
        Value::String("auto".into()),
        Value::String("ünïcødé ✓".into()),
        Value::String("passive".into()),
        Value::String("1e-5".into()),
        // Control characters, which a name in a table cell must not hold.
        Value::String("semi\nactive".into()),
        Value::String("tab\there".into()),
        Value::String("nul\0".into()),
        Value::String("\u{1b}[31mred".into()),
        Value::Boolean(true),
        Value::Array(vec![]),
        Value::Array(vec![Value::Float(1.0), Value::String("x".into())]),
        Value::Table(Table::new()),
    ];
    pick(rng, &choices).clone()
}

/// A parameter value at, inside or just past a bound.
fn edge_value(rng: &mut SplitMix64, min: f64, max: f64) -> f64 {
    let span = (max - min).abs().max(1e-300);
    match rng.next_u64() % 8 {
        0 => min,
        1 => max,
        2 => min - span * 1e-9 - min.abs() * 1e-12,
        3 => max + span * 1e-9 + max.abs() * 1e-12,
        4 => min + rng.next_f64() * span,
        5 => max * 10.0,
        6 => -max,
        _ => (min + max) / 2.0,
    }
}

/// Paths to every leaf value of a table (key chains through tables and arrays of tables).
fn leaves(t: &Table, prefix: &mut Vec<String>, out: &mut Vec<Vec<String>>) {
    for (k, v) in t {
        prefix.push(k.clone());
        match v {
            Value::Table(inner) => leaves(inner, prefix, out),
            Value::Array(items) if items.iter().all(Value::is_table) && !items.is_empty() => {
                for (i, item) in items.iter().enumerate() {
                    prefix.push(format!("#{i}"));
                    leaves(item.as_table().unwrap(), prefix, out);
                    prefix.pop();
                }
            }
            _ => out.push(prefix.clone()),
        }
        prefix.pop();
    }
}

/// The table holding the value at `path`, and the value's key; None where an earlier mutation
/// of the same case changed the structure above it.
fn parent<'a>(t: &'a mut Table, path: &[String]) -> Option<(&'a mut Table, String)> {
    let (last, init) = path.split_last()?;
    let mut cur = t;
    let mut i = 0;
    while i < init.len() {
        cur = match cur.get_mut(&init[i])? {
            Value::Array(items) => {
                i += 1;
                let k: usize = init.get(i)?.get(1..)?.parse().ok()?;
                items.get_mut(k)?.as_table_mut()?
            }
            v => v.as_table_mut()?,
        };
        i += 1;
    }
    Some((cur, last.clone()))
}

/// One structured mutation of a scenario, as TOML text.
fn mutate(rng: &mut SplitMix64, doc: &Table) -> String {
    let mut t = doc.clone();
    let mut paths = Vec::new();
    leaves(&t, &mut Vec::new(), &mut paths);
    let mutations = 1 + rng.next_u64() % 3;
    for _ in 0..mutations {
        match rng.next_u64() % 9 {
            // Replace a value with a hostile one.
            0 | 1 if !paths.is_empty() => {
                let p = pick(rng, &paths).clone();
                if let Some((table, key)) = parent(&mut t, &p) {
                    table.insert(key, hostile_value(rng));
                }
            }
            // Delete a value.
            2 if !paths.is_empty() => {
                let p = pick(rng, &paths).clone();
                if let Some((table, key)) = parent(&mut t, &p) {
                    table.remove(&key);
                }
                paths.retain(|q| q != &p);
            }
            // A parameter at, inside or past its bounds.
            3 | 4 => {
                let s = pick(rng, PARAMS);
                let v = edge_value(rng, s.min, s.max);
                let v = match s.kind {
                    ValueKind::Integer if v.abs() < 9e15 => Value::Integer(v.round() as i64),
                    _ => Value::Float(v),
                };
                let table = t
                    .entry("parameters")
                    .or_insert_with(|| Value::Table(Table::new()));
                if let Some(table) = table.as_table_mut() {
                    table.insert(s.name.into(), v);
                }
            }
            // A sweep over a parameter, its ends anywhere, its steps from 0 to 10⁴.
            5 => {
                let s = pick(rng, PARAMS);
                let mut axis = Table::new();
                axis.insert("from".into(), Value::Float(edge_value(rng, s.min, s.max)));
                axis.insert("to".into(), Value::Float(edge_value(rng, s.min, s.max)));
                axis.insert(
                    "steps".into(),
                    Value::Integer(*pick(rng, &[0i64, 1, 2, 3, 50, 10_000, -4])),
                );
                if rng.next_u64().is_multiple_of(3) {
                    axis.insert("scale".into(), hostile_value(rng));
                }
                let sweep = t
                    .entry("sweep")
                    .or_insert_with(|| Value::Table(Table::new()));
                if let Some(sweep) = sweep.as_table_mut() {
                    sweep.insert(s.name.into(), Value::Table(axis));
                }
            }
            // An unknown key, or a known key in the wrong table.
            6 => {
                let table = pick(
                    rng,
                    &[
                        "simulation",
                        "parameters",
                        "sweep",
                        "space",
                        "design",
                        "frobnicate",
                    ],
                )
                .to_string();
                let key = pick(
                    rng,
                    &["dt", "mu", "road", "colour", "duration", "seed", "steps"],
                )
                .to_string();
                let entry = t.entry(table).or_insert_with(|| Value::Table(Table::new()));
                if let Some(table) = entry.as_table_mut() {
                    table.insert(key, hostile_value(rng));
                }
            }
            // Timing at its edges.
            7 => {
                let sim = t
                    .entry("simulation")
                    .or_insert_with(|| Value::Table(Table::new()));
                if let Some(sim) = sim.as_table_mut() {
                    let key = pick(rng, &["duration", "settle_time", "dt"]).to_string();
                    let v = *pick(rng, &[0.0, 1e-9, 1e-7, 0.01, 0.5, 1.0, 100.0, 1e6, -1.0]);
                    sim.insert(key, Value::Float(v));
                }
            }
            // A whole table replaced by a value, or a case list emptied.
            _ => {
                let key = pick(rng, &["simulation", "parameters", "case", "sweep", "space"]);
                if t.contains_key(*key) {
                    t.insert(key.to_string(), hostile_value(rng));
                }
            }
        }
    }
    toml::to_string(&t).unwrap_or_default()
}

/// A text-level corruption: truncation, a duplicated, deleted or garbled line.
fn corrupt(rng: &mut SplitMix64, text: &str) -> String {
    let lines: Vec<&str> = text.lines().collect();
    let k = (rng.next_u64() % lines.len().max(1) as u64) as usize;
    match rng.next_u64() % 6 {
        0 => {
            let mut cut = (rng.next_u64() % (text.len() as u64 + 1)) as usize;
            while !text.is_char_boundary(cut) {
                cut -= 1;
            }
            text[..cut].to_string()
        }
        1 => {
            let mut v = lines.clone();
            v.insert(k, lines.get(k).copied().unwrap_or(""));
            v.join("\n")
        }
        2 => {
            let mut v = lines.clone();
            if k < v.len() {
                v.remove(k);
            }
            v.join("\n")
        }
        3 => {
            let mut v: Vec<String> = lines.iter().map(|l| l.to_string()).collect();
            if let Some(l) = v.get_mut(k) {
                *l = l.replace('=', "==").replace('"', "").replace('.', "..");
            }
            v.join("\n")
        }
        4 => format!("\u{feff}{}\r\n[simulation]\r\n", text.replace('\n', "\r\n")),
        // Nothing left but comments and blank lines.
        _ => text
            .lines()
            .map(|l| {
                if l.trim().is_empty() {
                    l.to_string()
                } else {
                    format!("# {l}")
                }
            })
            .collect::<Vec<_>>()
            .join("\n"),
    }
}

#[test]
fn mutated_scenarios_are_refused_on_one_line_or_costed() {
    let mut rng = SplitMix64::new(8);
    let mut tally = Tally::default();
    let shipped = shipped_scenarios();
    for (name, text) in &shipped {
        let doc: Table = toml::from_str(text).unwrap();
        // Every shipped scenario as it is first.
        tally.record(name, catch_unwind(|| plan(text, None)));
        for k in 0..500 {
            let mutated = if k % 5 == 4 {
                corrupt(&mut rng, text)
            } else {
                mutate(&mut rng, &doc)
            };
            let what = format!("{name} mutation {k}:\n{mutated}\n");
            tally.record(
                &what,
                catch_unwind(AssertUnwindSafe(|| plan(&mutated, None))),
            );
        }
    }
    tally.check("scenario mutations", shipped.len() * 500);
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("frictionmap-fuzz-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// A random `--params` CSV: a header of parameter names (now and then a wrong one or a
/// duplicate), rows inside the bounds, at them and just past them, and malformed cells.
fn random_csv(rng: &mut SplitMix64) -> String {
    let n_cols = 1 + (rng.next_u64() % 5) as usize;
    let cols: Vec<&frictionmap::params::ParamSpec> =
        (0..n_cols).map(|_| pick(rng, PARAMS)).collect();
    let mut header: Vec<String> = cols.iter().map(|s| s.name.to_string()).collect();
    if rng.next_u64().is_multiple_of(20) {
        header.push(pick(rng, &["colour", "", "mu ", "MU", "road_seed"]).to_string());
    }
    let mut out = header.join(",") + "\n";
    let rows = rng.next_u64() % 6;
    for _ in 0..rows {
        let cells: Vec<String> = cols
            .iter()
            .map(|s| match rng.next_u64() % 12 {
                0 => edge_value(rng, s.min, s.max).to_string(),
                1 => pick(
                    rng,
                    &["", "x", "nan", "inf", "-inf", "1e999", "0x10", "1,5"],
                )
                .to_string(),
                _ => common::random_value(rng, s).to_string(),
            })
            .collect();
        let mut line = cells.join(",");
        match rng.next_u64() % 15 {
            0 => line.push_str(",7"),
            1 => {
                line.pop();
            }
            // A quoted first cell, closed or left open (the rest of the file is then inside it).
            2 => line = format!("\"{line}"),
            3 => {
                if let Some((first, rest)) = line.split_once(',') {
                    line = format!("\"{first}\",{rest}");
                } else {
                    line = format!("\"{line}\"");
                }
            }
            _ => {}
        }
        out.push_str(&line);
        out.push('\n');
    }
    out
}

#[test]
fn random_params_csvs_are_refused_on_one_line_or_costed() {
    let dir = scratch("csv");
    let mut rng = SplitMix64::new(9);
    let mut tally = Tally::default();
    let base = "[simulation]\nmodel = \"quarter_car\"\nduration = 1.0\nsettle_time = 0.5\n\
                [[case]]\nname = \"semi\"\ncontrol = \"balance\"\n[[case]]\nname = \"passive\"\ncontrol = \"passive\"\n";
    for k in 0..2500 {
        let text = random_csv(&mut rng);
        let path = dir.join(format!("{k}.csv"));
        std::fs::write(&path, &text).unwrap();
        let what = format!("params CSV {k}:\n{text}");
        tally.record(&what, catch_unwind(|| plan(base, Some(&path))));
    }
    let _ = std::fs::remove_dir_all(&dir);
    tally.check("--params CSVs", 2500);
}

/// Runs the binary; expects exit 0, or exit 2 with one line starting "error: " (exit 1 where
/// writing failed on a device that cannot take it, `/dev/full`: an I/O failure, not bad input,
/// with one line naming the file). Returns whether it was accepted.
fn run_options(args: &[String]) -> Result<bool, String> {
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_frictionmap"))
        .args(args)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    match o.status.code() {
        Some(0) => Ok(true),
        Some(2) => {
            let lines: Vec<&str> = err
                .lines()
                .filter(|l| !l.starts_with("backend: "))
                .collect();
            if lines.len() == 1 && lines[0].starts_with("error: ") {
                Ok(false)
            } else {
                Err(format!("{args:?}: exit 2 but stderr {err:?}"))
            }
        }
        Some(1) if args.iter().any(|a| a == "/dev/full") => {
            let last = err.lines().last().unwrap_or("");
            if last.starts_with("error: /dev/full")
                && err.lines().filter(|l| l.starts_with("error")).count() == 1
            {
                Ok(false)
            } else {
                Err(format!("{args:?}: exit 1 but stderr {err:?}"))
            }
        }
        c => Err(format!("{args:?}: exit {c:?}, stderr {err:?}")),
    }
}

#[test]
fn absurd_options_are_refused_on_one_line() {
    let dir = scratch("options");
    let sc = dir.join("s.toml");
    std::fs::write(
        &sc,
        "[simulation]\nmodel = \"quarter_car\"\nduration = 0.2\nsettle_time = 0.1\n\
         [parameters]\nroad_frequency = 10.0\n[space]\nmu = { from = 0.2, to = 0.6 }\nb = { from = 1.0, to = 3.0 }\n\
         [[case]]\nname = \"semi\"\ncontrol = \"balance\"\n[[case]]\nname = \"passive\"\ncontrol = \"passive\"\n",
    )
    .unwrap();
    let sc = sc.to_string_lossy().into_owned();
    let out = dir.join("out").to_string_lossy().into_owned();
    let values = [
        "0",
        "-1",
        "1",
        "2",
        "3",
        "1e12",
        "18446744073709551616",
        "nan",
        "x",
        "",
        "auto",
        "/proc/x/y",
        "/",
        "/dev/full",
        "body_accel_rms",
        "passive",
        "mu",
        "b",
        "sobol",
        "morris",
        "0,0",
        "1,0",
    ];
    let commands: [(&str, &[&str]); 5] = [
        ("simulate", &["--backend", "--out", "--params", "--trace"]),
        (
            "map",
            &[
                "--x",
                "--y",
                "--metric",
                "--baseline",
                "--case",
                "--steps",
                "--out-dir",
            ],
        ),
        (
            "sensitivity",
            &[
                "--method",
                "--metric",
                "--baseline",
                "--samples",
                "--levels",
                "--seed",
                "--bootstrap",
                "--out-dir",
            ],
        ),
        (
            "bench",
            &["--sizes", "--steps", "--backends", "--workgroup-size"],
        ),
        ("params", &["--model"]),
    ];
    let mut rng = SplitMix64::new(10);
    let (mut accepted, mut refused, mut broken) = (0, 0, Vec::new());
    for k in 0..400 {
        let (cmd, flags) = pick(&mut rng, &commands);
        let mut args = vec![cmd.to_string()];
        if *cmd != "bench" && *cmd != "params" {
            args.push(sc.clone());
        }
        // The options a working call needs, most of the time, so that the mutated one is
        // what decides the outcome.
        if *cmd == "bench" || !rng.next_u64().is_multiple_of(4) {
            match *cmd {
                "simulate" => args.extend(["--backend".into(), "cpu".into()]),
                "map" => args.extend(
                    [
                        "--x",
                        "mu",
                        "--y",
                        "b",
                        "--metric",
                        "body_accel_rms",
                        "--steps",
                        "2",
                        "--backend",
                        "cpu",
                    ]
                    .map(String::from),
                ),
                "sensitivity" => args.extend(
                    [
                        "--method",
                        "morris",
                        "--metric",
                        "body_accel_rms",
                        "--samples",
                        "2",
                        "--backend",
                        "cpu",
                    ]
                    .map(String::from),
                ),
                "bench" => args.extend(
                    ["--sizes", "8", "--steps", "10", "--backends", "cpu"].map(String::from),
                ),
                _ => {}
            }
        }
        let flag = pick(&mut rng, flags).to_string();
        // The mutated option replaces its working value, if it has one.
        let mut i = 2.min(args.len());
        while i < args.len() {
            if args[i] == flag {
                args.drain(i..(i + 2).min(args.len()));
            } else {
                i += 1;
            }
        }
        args.push(flag.clone());
        if !rng.next_u64().is_multiple_of(10) {
            let v = pick(&mut rng, &values).to_string();
            args.push(if flag == "--out" || flag == "--out-dir" {
                if v.starts_with('/') {
                    v
                } else {
                    format!("{out}-{k}")
                }
            } else {
                v
            });
        }
        if !args.iter().any(|a| a == "--out-dir") && (*cmd == "map" || *cmd == "sensitivity") {
            args.extend(["--out-dir".into(), format!("{out}-{k}")]);
        }
        match run_options(&args) {
            Ok(true) => accepted += 1,
            Ok(false) => refused += 1,
            Err(e) => broken.push(e),
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
    eprintln!(
        "options: 400 cases, {accepted} accepted, {refused} refused on one line, {} broken",
        broken.len()
    );
    assert!(broken.is_empty(), "{}", broken.join("\n"));
    assert!(
        accepted >= 20 && refused >= 20,
        "accepted {accepted}, refused {refused}"
    );
}

/// Generated `RAYON_NUM_THREADS` values: digits of any length, signs, spaces, fractions, text.
/// The binary runs (the cheapest command, `params`) exactly where the value is unset-like (empty,
/// 0) or a whole number 1 to 1024, and is refused on one line naming the variable otherwise.
#[test]
fn generated_thread_counts_run_or_are_refused_on_one_line() {
    let mut rng = SplitMix64::new(11);
    let pieces = [
        "0", "1", "7", "64", "1024", "1025", "-", "+", " ", ".", "e", "x", "\t",
    ];
    let (mut accepted, mut refused) = (0, 0);
    for _ in 0..150 {
        let value: String = (0..1 + rng.next_u64() % 4)
            .map(|_| *pick(&mut rng, &pieces))
            .collect();
        let expect_ok = value.bytes().all(|b| b.is_ascii_digit())
            && value.parse::<u128>().map_or(true, |n| n <= 1024);
        let o = std::process::Command::new(env!("CARGO_BIN_EXE_frictionmap"))
            .arg("params")
            .env("RAYON_NUM_THREADS", &value)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        if expect_ok {
            assert!(o.status.success(), "{value:?}: {err}");
            accepted += 1;
        } else {
            assert_eq!(o.status.code(), Some(2), "{value:?}: {err}");
            assert_eq!(err.lines().count(), 1, "{value:?}: {err}");
            assert!(
                err.starts_with("error: RAYON_NUM_THREADS=") && err.contains("≤ 1024"),
                "{value:?}: {err}"
            );
            refused += 1;
        }
    }
    eprintln!("RAYON_NUM_THREADS: {accepted} accepted, {refused} refused on one line");
    assert!(accepted >= 10 && refused >= 10, "{accepted} {refused}");
}

/// Generated tables for `pareto`: numeric, empty, text and quoted cells in a few columns. An
/// objective column with no number in any row is refused naming it; otherwise the front is
/// written, and its count of rows left out is the rows with a cell that is not a number.
#[test]
fn generated_pareto_tables_give_a_front_or_name_the_column_without_numbers() {
    let dir = scratch("pareto");
    let mut rng = SplitMix64::new(12);
    let cells = [
        "0.5", "1", "-2e3", "", "nan", "inf", "passive", "\"3\"", "x y",
    ];
    let (mut fronts, mut refused) = (0, 0);
    for k in 0..120 {
        let rows = 1 + (rng.next_u64() % 5) as usize;
        let table: Vec<[&str; 2]> = (0..rows)
            .map(|_| [*pick(&mut rng, &cells), *pick(&mut rng, &cells)])
            .collect();
        let mut text = String::from("a,b\n");
        for r in &table {
            text += &format!("{},{}\n", r[0], r[1]);
        }
        let path = dir.join(format!("{k}.csv"));
        std::fs::write(&path, &text).unwrap();
        let number = |c: &str| {
            c.trim_matches('"')
                .parse::<f64>()
                .is_ok_and(|v| v.is_finite())
        };
        let o = std::process::Command::new(env!("CARGO_BIN_EXE_frictionmap"))
            .args(["pareto", path.to_str().unwrap(), "--minimise", "a,b"])
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        let empty_column = (0..2).find(|&c| !table.iter().any(|r| number(r[c])));
        match empty_column {
            Some(c) => {
                assert_eq!(o.status.code(), Some(2), "{text}: {err}");
                assert_eq!(err.lines().count(), 1, "{text}: {err}");
                let name = ["a", "b"][c];
                assert!(
                    err.contains(&format!("column `{name}` has no numeric value")),
                    "{text}: {err}"
                );
                refused += 1;
            }
            None => {
                assert!(o.status.success(), "{text}: {err}");
                let skipped = table
                    .iter()
                    .filter(|r| !number(r[0]) || !number(r[1]))
                    .count();
                assert_eq!(err.contains("rows left out"), skipped > 0, "{text}: {err}");
                if skipped > 0 {
                    assert!(
                        err.contains(&format!("({skipped} rows left out")),
                        "{text}: {err}"
                    );
                }
                fronts += 1;
            }
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
    eprintln!("pareto: {fronts} fronts, {refused} refused naming the column");
    assert!(fronts >= 10 && refused >= 10, "{fronts} {refused}");
}
