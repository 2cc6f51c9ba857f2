//! Test helpers shared by the figure tests, and the tests that cover every figure at once.

use std::path::{Path, PathBuf};

use super::*;

pub(super) fn linspace(a: f64, b: f64, n: usize) -> Vec<f64> {
    (0..n)
        .map(|i| a + (b - a) * i as f64 / (n - 1) as f64)
        .collect()
}

pub(super) fn geomspace(a: f64, b: f64, n: usize) -> Vec<f64> {
    linspace(a.ln(), b.ln(), n)
        .into_iter()
        .map(f64::exp)
        .collect()
}

/// A fresh folder for one test's pictures.
pub(super) fn out_dir(test: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("frictionmap-plot-{}-{test}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

pub(super) fn check_files(stem: &Path, texts: &[&str]) {
    let png = std::fs::read(stem.with_extension("png")).unwrap();
    assert!(png.len() > 1000, "PNG too small: {} bytes", png.len());
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    let svg = std::fs::read_to_string(stem.with_extension("svg")).unwrap();
    assert!(svg.starts_with("<svg"), "{}", &svg[..svg.len().min(80)]);
    for t in texts {
        assert!(svg.contains(t), "SVG lacks {t:?}");
    }
}

pub(super) fn sample_map() -> (Vec<f64>, Vec<f64>, Vec<Vec<f64>>) {
    let x = geomspace(2e-6, 5e-4, 25);
    let y = linspace(500.0, 3000.0, 20);
    let z = y
        .iter()
        .enumerate()
        .map(|(iy, &yv)| {
            x.iter()
                .enumerate()
                .map(|(ix, &xv)| {
                    if ix == 3 && iy == 4 {
                        f64::NAN
                    } else {
                        0.4 + 0.25 * (xv / 2e-5).ln() * (yv / 1500.0)
                    }
                })
                .collect()
        })
        .collect();
    (x, y, z)
}

pub(super) fn sample_indices() -> (Vec<String>, Vec<IndexGroup>) {
    let params: Vec<String> = ["body_mass", "spring_rate", "actuator_volume", "valve_gain"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    let s1 = vec![0.42, 0.1, -0.02, 0.3];
    let st = vec![0.5, 0.15, 0.05, 0.38];
    let ci = |v: &[f64]| v.iter().map(|a| (a - 0.04, a + 0.05)).collect::<Vec<_>>();
    let groups = vec![
        ("S1".to_string(), s1.clone(), ci(&s1)),
        ("ST".to_string(), st.clone(), ci(&st)),
    ];
    (params, groups)
}

#[test]
fn bad_input_is_refused() {
    let d = out_dir("bad");
    let stem = d.join("bad");
    let (x, y, z) = sample_map();
    let lx = Axis::linear("x");
    let ly = Axis::linear("y");
    // Mismatched lengths.
    assert!(heatmap(&stem, &x[1..], &y, &z, &lx, &ly, "z", None, "").is_err());
    assert!(heatmap(&stem, &x, &y[1..], &z, &lx, &ly, "z", None, "").is_err());
    // Non-positive value on a log axis.
    let mut xn = x.clone();
    xn[0] = 0.0;
    let e = heatmap(&stem, &xn, &y, &z, &Axis::log("x"), &ly, "z", None, "").unwrap_err();
    assert_eq!(e.kind, crate::error::ErrorKind::Input);
    // Not monotonic, no finite z.
    let mut xs = x.clone();
    xs.swap(0, 1);
    assert!(heatmap(&stem, &xs, &y, &z, &lx, &ly, "z", None, "").is_err());
    let nan = vec![vec![f64::NAN; x.len()]; y.len()];
    assert!(heatmap(&stem, &x, &y, &nan, &lx, &ly, "z", None, "").is_err());
    // Stem with a picture extension.
    assert!(heatmap(&d.join("m.png"), &x, &y, &z, &lx, &ly, "z", None, "").is_err());

    let s = vec![("a".to_string(), vec![(1.0, 0.0), (2.0, 1.0)])];
    assert!(lines(&stem, &s, &lx, &Axis::log("y"), "").is_err());
    assert!(lines(&stem, &[], &lx, &ly, "").is_err());
    let empty = vec![("a".to_string(), vec![])];
    assert!(lines(&stem, &empty, &lx, &ly, "").is_err());
    let nan = vec![("a".to_string(), vec![(f64::NAN, 1.0)])];
    assert!(lines(&stem, &nan, &lx, &ly, "").is_err());

    let (params, mut groups) = sample_indices();
    assert!(index_bars(&stem, &params[1..], &groups, "S", "").is_err());
    groups[0].2.pop();
    assert!(index_bars(&stem, &params, &groups, "S", "").is_err());
    let (params, mut groups) = sample_indices();
    groups[1].2[0] = (0.5, 0.1);
    assert!(index_bars(&stem, &params, &groups, "S", "").is_err());
    assert!(index_bars(&stem, &[], &groups, "S", "").is_err());

    // Nothing was written.
    assert_eq!(std::fs::read_dir(&d).unwrap().count(), 0);
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn a_picture_in_a_missing_folder_is_refused_as_input() {
    let (x, y, z) = sample_map();
    let stem = std::env::temp_dir()
        .join(format!("frictionmap-plot-missing-{}", std::process::id()))
        .join("no-such-dir")
        .join("map");
    let e = heatmap(
        &stem,
        &x,
        &y,
        &z,
        &Axis::log("x"),
        &Axis::linear("y"),
        "z",
        None,
        "",
    )
    .unwrap_err();
    // A picture path whose folder does not exist is bad input (exit 2), refused before
    // drawing with the system's reason.
    assert_eq!(e.kind, crate::error::ErrorKind::Input);
    assert!(e.message.contains("map.png"), "{}", e.message);
    assert!(e.message.contains("no-such-dir"), "{}", e.message);
}
