//! `intent eval --reference-classifier`: a general-purpose classifier
//! (`python -m intent_assist.reference`, scikit-learn's
//! `HistGradientBoostingClassifier`) cross-validated leave one group out
//! on exactly the samples, labels and groups the recogniser was scored on
//! (the `--samples` rows), reported beside it.

use std::process::Command;

use anyhow::{Context, Result};
use serde_json::Value;

use super::common::say;
use super::study::interpreter;
use super::UsageError;

/// What to install when the interpreter lacks the module or scikit-learn.
const INSTALL: &str = "pip install 'intent-assist[reference]' (scikit-learn)";

/// Cross-validates the reference on the samples `rows` (the `--samples`
/// CSV text), with the goal's distance as a feature when `goal`; the
/// module's JSON (`reference`, `recogniser`, `majority`, `folds`, …).
///
/// # Errors
/// [`UsageError`] when the interpreter cannot run the module (it names
/// what to install); reading its output.
pub fn cross_validate(rows: &str, goal: bool, seed: u64) -> Result<Value> {
    let dir = tempfile::tempdir().context("a temporary folder for the reference classifier")?;
    let (samples, out) = (
        dir.path().join("samples.csv"),
        dir.path().join("reference.json"),
    );
    std::fs::write(&samples, rows).context("writing the samples for the reference classifier")?;
    let python = interpreter();
    let mut cmd = Command::new(&python);
    cmd.args(["-m", "intent_assist.reference"])
        .arg(&samples)
        .arg("--json")
        .arg(&out)
        .args(["--seed", &seed.to_string()]);
    if goal {
        cmd.arg("--goal");
    }
    let shown = std::path::PathBuf::from(&python).display().to_string();
    let done = cmd.output().map_err(|e| {
        UsageError(format!(
            "--reference-classifier: cannot run the Python interpreter {shown:?} ({e}); set \
             INTENT_PYTHON to a Python with intent_assist: {INSTALL}"
        ))
    })?;
    if !done.status.success() {
        let stderr = String::from_utf8_lossy(&done.stderr);
        let last = stderr.lines().last().unwrap_or("").trim();
        return Err(UsageError(format!(
            "--reference-classifier: {shown} -m intent_assist.reference failed ({last}): {INSTALL}, \
             or set INTENT_PYTHON to a Python that has it"
        ))
        .into());
    }
    let text =
        std::fs::read_to_string(&out).context("reading the reference classifier's result")?;
    Ok(serde_json::from_str(&text)?)
}

/// `value [lo, hi]` in % of a `{value, ci95}` object.
fn pct(w: &Value) -> String {
    match (w["value"].as_f64(), w["ci95"].as_array()) {
        (Some(v), Some(ci)) if ci.len() == 2 => format!(
            "{:.1} % [{:.1}, {:.1}]",
            100.0 * v,
            100.0 * ci[0].as_f64().unwrap_or(f64::NAN),
            100.0 * ci[1].as_f64().unwrap_or(f64::NAN)
        ),
        (Some(v), _) => format!("{:.1} %", 100.0 * v),
        _ => "-".into(),
    }
}

/// The reference's lines of the eval table: accuracy and per class of the
/// reference and of the majority baseline (intervals over groups).
pub fn table(result: &Value, classes: &[String]) -> String {
    let mut o = String::new();
    say!(
        o,
        "reference classifier ({}, leave one group out on the same samples; features: {}):",
        result["classifier"].as_str().unwrap_or("?"),
        result["features"]
            .as_array()
            .map(|f| f
                .iter()
                .filter_map(Value::as_str)
                .collect::<Vec<_>>()
                .join(", "))
            .unwrap_or_default()
    );
    for (name, key) in [
        ("reference", "reference"),
        ("majority", "majority"),
        ("recogniser", "recogniser"),
    ] {
        let r = &result[key];
        let by_class: Vec<String> = classes
            .iter()
            .filter(|c| r["accuracy_by_class"][c.as_str()]["value"].is_number())
            .map(|c| format!("{c} {}", pct(&r["accuracy_by_class"][c.as_str()])))
            .collect();
        say!(
            o,
            "  {name:<10} {} ({})",
            pct(&r["accuracy"]),
            by_class.join(", ")
        );
    }
    say!(o, "  (95 % intervals: bootstrap over groups)");
    o
}
