//! Reference tables printed by the command line and pasted into the README between markers,
//! generated from the same tables the code reads, so the docs cannot drift from them.

use crate::model::metrics::Metric;

/// The metric table as Markdown (for `frictionmap metrics --markdown` and the README).
pub fn metrics_markdown() -> String {
    let mut s = String::from("| name | unit | meaning |\n|---|---|---|\n");
    for m in Metric::ALL {
        s.push_str(&format!(
            "| `{}` | {} | {} |\n",
            m.name(),
            m.unit(),
            m.doc()
        ));
    }
    s
}

/// The metric table as aligned plain text (for `frictionmap metrics`).
pub fn metrics_text() -> String {
    Metric::ALL
        .iter()
        .map(|m| format!("  {:<28} {:<8} {}\n", m.name(), m.unit(), m.doc()))
        .collect()
}

/// The README's generated sections: (marker name, contents).
pub fn readme_sections() -> Vec<(&'static str, String)> {
    vec![
        ("params", crate::params::table_markdown()),
        ("metrics", metrics_markdown()),
    ]
}

/// `text` with every generated section (between `<!-- NAME:begin -->` and `<!-- NAME:end -->`)
/// replaced by its current contents; None if a marker is missing.
pub fn regenerate_readme(text: &str) -> Option<String> {
    let mut out = text.to_string();
    for (name, body) in readme_sections() {
        let begin = format!("<!-- {name}:begin (generated: frictionmap docs --readme) -->\n");
        let end = format!("<!-- {name}:end -->");
        let a = out.find(&begin)? + begin.len();
        let b = a + out[a..].find(&end)?;
        out.replace_range(a..b, &format!("{}\n", body.trim_matches('\n')));
    }
    Some(out)
}
