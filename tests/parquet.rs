//! Parquet output (`simulate --format parquet` or an `.parquet` --out): read back with the
//! `parquet` crate, it holds the CSV's columns with types, the same values cell for cell (an
//! empty CSV cell a null), and the units in the file's metadata; on the CPU reference and on
//! the GPU.

mod common;

use common::{frictionmap, scratch_dir, succeed};
use parquet::file::reader::{FileReader, SerializedFileReader};
use parquet::record::Field;

const SCENARIO: &str = r#"
[simulation]
model = "quarter_car"
road = "sine"
duration = 3.0
settle_time = 1.5
[sweep]
road_frequency = [1.0, 2.0, 4.0]
mu = [0.2, 0.6]
"#;

#[test]
fn parquet_and_csv_of_one_run_hold_the_same_values() {
    let dir = scratch_dir("parquet", "values");
    let sc = dir.join("s.toml");
    std::fs::write(&sc, format!("{SCENARIO}{}", common::FRICTION_VS_PASSIVE)).unwrap();
    let s = |p: &std::path::Path| p.to_str().unwrap().to_string();
    let mut backends = vec!["cpu"];
    if common::gpu().is_some() {
        backends.push("gpu");
    }
    for backend in backends {
        let csv_path = dir.join(format!("{backend}.csv"));
        // A stem of its own: FILE.csv and FILE.parquet would share FILE.meta.json.
        let pq_path = dir.join(format!("{backend}-pq.parquet"));
        for out in [&csv_path, &pq_path] {
            succeed(frictionmap().args([
                "simulate",
                &s(&sc),
                "--backend",
                backend,
                "--out",
                &s(out),
            ]));
        }
        let mut r = csv::Reader::from_path(&csv_path).unwrap();
        let header: Vec<String> = r.headers().unwrap().iter().map(String::from).collect();
        let rows: Vec<csv::StringRecord> = r.records().map(|x| x.unwrap()).collect();
        let reader = SerializedFileReader::new(std::fs::File::open(&pq_path).unwrap()).unwrap();
        let meta = reader.metadata().file_metadata();
        let names: Vec<String> = meta
            .schema_descr()
            .columns()
            .iter()
            .map(|c| c.name().to_string())
            .collect();
        assert_eq!(
            names, header,
            "{backend}: the same columns in the same order"
        );
        let units = meta
            .key_value_metadata()
            .unwrap()
            .iter()
            .find(|kv| kv.key == "frictionmap.units")
            .and_then(|kv| kv.value.clone())
            .unwrap();
        let units: serde_json::Value = serde_json::from_str(&units).unwrap();
        assert_eq!(units["body_accel_rms"], "m/s²");
        assert_eq!(units["road_frequency"], "Hz");
        let mut nulls = 0;
        let mut n = 0;
        for (row, rec) in reader.get_row_iter(None).unwrap().zip(&rows) {
            let row = row.unwrap();
            for ((name, field), cell) in row.get_column_iter().zip(rec.iter()) {
                match field {
                    Field::Long(v) => assert_eq!(v.to_string(), cell, "{name}"),
                    Field::Str(v) => assert_eq!(v, cell, "{name}"),
                    Field::Double(v) => {
                        assert_eq!(*v, cell.parse::<f64>().unwrap(), "{backend} {name}")
                    }
                    Field::Null => {
                        assert_eq!(cell, "", "{name}: a null is an empty cell");
                        nulls += 1;
                    }
                    other => panic!("{name}: unexpected {other:?}"),
                }
            }
            n += 1;
        }
        assert_eq!(n, rows.len());
        assert!(nulls > 0, "the passive car's hydraulic metrics are nulls");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn parquet_is_refused_where_it_cannot_go() {
    let dir = scratch_dir("parquet", "refusals");
    let sc = dir.join("s.toml");
    std::fs::write(&sc, format!("{SCENARIO}{}", common::FRICTION_VS_PASSIVE)).unwrap();
    let sc = sc.to_str().unwrap().to_string();
    common::refused(
        frictionmap().args(["simulate", &sc, "--format", "parquet", "--backend", "cpu"]),
        "give --out FILE.parquet",
    );
    common::refused(
        frictionmap().args(["simulate", &sc, "--format", "xlsx", "--backend", "cpu"]),
        "expected csv or parquet",
    );
    let _ = std::fs::remove_dir_all(&dir);
}
