//! Layers that never look up: every module of `src/` belongs to one layer, and a module may use
//! only its own layer and those below it. The check reads the actual tree and maps each module
//! path to a layer by its longest matching prefix, so a module that moves inside a layer
//! (`batch` → `engine::batch`) needs no change here, and a module that fits no layer fails
//! with a message saying where to add it.

use std::path::{Path, PathBuf};

/// The layers, lowest first, each with the module-path prefixes it holds.
const LAYERS: &[(&str, &[&str])] = &[
    // `say!` (crate::say) is the crate root's logging macro, usable from every layer.
    (
        "params, error, numerics, say",
        &["params", "error", "numerics", "say"],
    ),
    ("model", &["model", "metrics"]),
    (
        "engine",
        &["engine", "batch", "stability", "plan", "reference", "gpu"],
    ),
    ("run", &["run"]),
    ("scenario", &["scenario"]),
    ("explore", &["explore"]),
    ("plot", &["plot"]),
    ("command", &["command"]),
    ("main", &["main"]),
];

/// The layer of a module path such as `engine::batch` (longest prefix, whole components).
fn layer_of(module: &str) -> Option<usize> {
    let parts: Vec<&str> = module.split("::").collect();
    let mut best: Option<(usize, usize)> = None;
    for (i, (_, prefixes)) in LAYERS.iter().enumerate() {
        for prefix in *prefixes {
            let p: Vec<&str> = prefix.split("::").collect();
            if parts.len() >= p.len()
                && parts[..p.len()] == p[..]
                && best.is_none_or(|(len, _)| p.len() > len)
            {
                best = Some((p.len(), i));
            }
        }
    }
    best.map(|(_, i)| i)
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            rust_files(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

/// `src/engine/gpu/mod.rs` → `engine::gpu`; `src/lib.rs` → None (it only declares modules).
fn module_of(src: &Path, file: &Path) -> Option<String> {
    let rel = file.strip_prefix(src).unwrap().with_extension("");
    let mut parts: Vec<String> = rel
        .components()
        .map(|c| c.as_os_str().to_string_lossy().into_owned())
        .collect();
    if parts.last().is_some_and(|p| p == "mod") {
        parts.pop();
    }
    if parts == ["lib"] {
        return None;
    }
    Some(parts.join("::"))
}

/// The module paths a line names through `crate::` (or `frictionmap::` in the binary),
/// including each item of a `crate::{a, b::c}` group.
fn imports(line: &str, root: &str) -> Vec<String> {
    let mut out = Vec::new();
    let pat = format!("{root}::");
    let mut rest = line;
    while let Some(i) = rest.find(&pat) {
        let before = rest[..i].chars().last();
        rest = &rest[i + pat.len()..];
        if before.is_some_and(|c| c.is_alphanumeric() || c == '_') {
            continue;
        }
        if let Some(group) = rest.strip_prefix('{') {
            let end = group.find('}').unwrap_or(group.len());
            out.extend(
                group[..end]
                    .split(',')
                    .filter_map(|item| path_head(item.trim())),
            );
        } else if let Some(p) = path_head(rest) {
            out.push(p);
        }
    }
    out
}

/// The module part of `a::b::Item` (lower-case components).
fn path_head(s: &str) -> Option<String> {
    let path: String = s
        .chars()
        .take_while(|c| c.is_alphanumeric() || *c == '_' || *c == ':')
        .collect();
    let parts: Vec<&str> = path
        .split("::")
        .take_while(|p| !p.is_empty() && p.chars().next().is_some_and(|c| c.is_lowercase()))
        .collect();
    (!parts.is_empty()).then(|| parts.join("::"))
}

#[test]
fn no_module_imports_from_a_layer_above_it() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    rust_files(&src, &mut files);
    files.sort();
    let mut failures = Vec::new();
    for file in &files {
        let Some(module) = module_of(&src, file) else {
            continue;
        };
        let shown = file.strip_prefix(src.parent().unwrap()).unwrap().display();
        let Some(own) = layer_of(&module) else {
            failures.push(format!(
                "{shown}: module `{module}` belongs to no layer; add its prefix to LAYERS in tests/layers.rs"
            ));
            continue;
        };
        let root = if module == "main" {
            "frictionmap"
        } else {
            "crate"
        };
        let text = std::fs::read_to_string(file).unwrap();
        for (n, line) in text.lines().enumerate() {
            if line.trim_start().starts_with("//") {
                continue;
            }
            for used in imports(line, root) {
                match layer_of(&used) {
                    None => failures.push(format!(
                        "{shown}:{}: `{root}::{used}` belongs to no layer; add its prefix to LAYERS in tests/layers.rs",
                        n + 1
                    )),
                    Some(l) if l > own => failures.push(format!(
                        "{shown}:{}: `{module}` (layer {}) uses `{used}` from the higher layer {}",
                        n + 1,
                        LAYERS[own].0,
                        LAYERS[l].0
                    )),
                    Some(_) => {}
                }
            }
        }
    }
    assert!(
        failures.is_empty(),
        "{} import(s) break the layer order:\n{}",
        failures.len(),
        failures.join("\n")
    );
}

#[test]
fn the_check_sees_what_it_should() {
    assert_eq!(layer_of("engine::batch"), layer_of("batch"));
    assert_eq!(layer_of("model::metrics"), layer_of("model"));
    assert!(layer_of("scenario::parse") < layer_of("explore::study"));
    assert_eq!(layer_of("shard"), None);
    assert_eq!(imports("use crate::run::{Backend, Job};", "crate"), ["run"]);
    assert_eq!(
        imports("use crate::{batch::Timing, error::Error};", "crate"),
        ["batch", "error"]
    );
    assert_eq!(
        imports("let x = crate::explore::study::evaluate(a);", "crate"),
        ["explore::study::evaluate"]
    );
    assert!(imports("use frictionmap_crate::x;", "crate").is_empty());
}
