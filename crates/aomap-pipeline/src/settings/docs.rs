//! The README's table of settings, written from the schema (a test keeps README in step).

use super::{Kind, Settings, Spec, Uses, Value};

/// The Markdown rows of every setting: flag and values, default, the methods that read it,
/// and its help with the valid range. A table header precedes them.
pub fn markdown_table() -> String {
    let mut out =
        String::from("| option | default | methods | what it does |\n| --- | --- | --- | --- |\n");
    for spec in Settings::specs() {
        out.push_str(&row(spec));
        out.push('\n');
    }
    let height: Vec<String> = Settings::specs()
        .filter(|s| s.meta.height_command)
        .map(|s| format!("`--{}`", s.flag()))
        .collect();
    out.push_str(&format!(
        "\n`aomap height` reads {} and `--preset`; the others do not apply to it.\n",
        height.join(", ")
    ));
    out
}

fn row(spec: &Spec) -> String {
    let values = match spec.kind {
        Kind::Choice => spec.choices().join("\\|"),
        Kind::Bool => String::new(),
        _ => spec.meta.value_name.to_owned(),
    };
    let option = if values.is_empty() {
        format!("`--{}`", spec.flag())
    } else {
        format!("`--{} {values}`", spec.flag())
    };
    let default = match spec.default_value() {
        Value::Bool(false) => "off".to_owned(),
        Value::Bool(true) => "on".to_owned(),
        Value::Text(t) => format!("`{t}`"),
        v => v.to_string(),
    };
    let methods = match spec.meta.uses {
        Uses::All => "all".to_owned(),
        Uses::Only(list) => list.iter().map(|m| m.name()).collect::<Vec<_>>().join(", "),
    };
    let what = spec.help_text();
    format!(
        "| {option} | {default} | {methods} | {} |",
        what.replace('|', "\\|")
    )
}
