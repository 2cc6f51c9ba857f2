//! The README's parameter and metric tables are generated from the code's tables: they must be
//! what `frictionmap docs` would write today.

#[test]
fn readme_generated_sections_are_current() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("README.md");
    let text = std::fs::read_to_string(&path).unwrap();
    let fresh = frictionmap::command::docs::regenerate_readme(&text)
        .expect("README.md holds the params and metrics markers");
    assert!(
        fresh == text,
        "README.md's generated sections are stale; run `frictionmap docs`"
    );
    for (_, body) in frictionmap::command::docs::readme_sections() {
        assert!(text.contains(body.trim_matches('\n')));
    }
    assert!(text.contains("| `sprung_mass` |") && text.contains("| `body_accel_rms` |"));
}

/// The model document ships with the project and carries the same generated tables.
#[test]
fn the_model_document_is_current() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/model.md");
    let text = std::fs::read_to_string(&path).expect("docs/model.md ships with the project");
    let fresh = frictionmap::command::docs::regenerate_readme(&text)
        .expect("docs/model.md holds the params and metrics markers");
    assert!(
        fresh == text,
        "docs/model.md's generated sections are stale; run `frictionmap docs`"
    );
    for section in [
        "## 2. Equations",
        "## 3. Numerics",
        "## 4. Inputs",
        "## 8. Deviations",
    ] {
        assert!(text.contains(section), "docs/model.md lacks {section}");
    }
}
