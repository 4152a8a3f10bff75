//! The evaluation as JSON, with stable keys (docs/recordings.md), for
//! `intent eval --json` and Python.

use serde_json::{json, Map, Value};

use super::cv::Evaluation;
use super::goal::FRACTIONS;
use super::score::{GoalPooled, WithCi};
use crate::replay::ReferenceMode;

fn named<T: Into<Value> + Clone>(classes: &[String], values: &[T]) -> Map<String, Value> {
    classes
        .iter()
        .zip(values)
        .map(|(c, v)| (c.clone(), v.clone().into()))
        .collect()
}

fn ci(w: &WithCi) -> Value {
    json!({"value": w.value, "ci95": w.ci95})
}

fn goal_json(g: &GoalPooled) -> Value {
    let at: Map<String, Value> = FRACTIONS
        .iter()
        .zip(&g.accuracy_at_fraction)
        .map(|(f, w)| (f.to_string(), ci(w)))
        .collect();
    json!({
        "recordings": g.recordings,
        "accuracy_at_fraction": at,
        "time_to_stay_right_ms": {
            "median": g.time_to_stay_right_median_ms,
            "p90": g.time_to_stay_right_p90_ms,
            "never_right": g.never_right,
        },
    })
}

/// The object `intent eval --json` writes and Python's
/// `eval.cross_validate` returns, with exactly the keys of
/// docs/recordings.md: `model` names the scored model (`None`: a
/// cross-validated recipe), `group_by` the pattern.
pub fn to_json(
    e: &Evaluation,
    model: Option<&str>,
    group_by: Option<&str>,
    warnings: &[String],
) -> Value {
    let p = &e.pooled;
    let c = &p.classes;
    let by_class: Map<String, Value> = c
        .iter()
        .zip(&p.accuracy_by_class)
        .map(|(n, w)| (n.clone(), ci(w)))
        .collect();
    let mut decided = named(c, &p.decided_time_s);
    decided.insert("undecided".into(), json!(p.undecided_time_s));
    let l = &p.latency;
    let median_by_class: Map<String, Value> = c
        .iter()
        .zip(&l.median_by_class)
        .map(|(n, m)| (n.clone(), json!(m)))
        .collect();
    let per_recording: Vec<Value> = e
        .recordings
        .iter()
        .map(|r| {
            let t: u64 = r.confusion.iter().flatten().sum();
            let h: u64 = (0..c.len()).map(|k| r.confusion[k][k]).sum();
            json!({
                "file": r.path.display().to_string(),
                "group": r.group,
                "samples": r.samples,
                "labelled": r.labelled,
                "accuracy": (t > 0).then(|| h as f64 / t as f64),
                "reference": match r.reference { ReferenceMode::Scene => "scene", ReferenceMode::Heading => "heading" },
                "goal": r.goal,
            })
        })
        .collect();
    json!({
        "mode": if model.is_some() { "model" } else { "cv" },
        "model": model,
        "group_by": group_by,
        "recordings": p.recordings,
        "classes": c,
        "samples": p.samples,
        "labelled": p.labelled,
        "decided": p.decided,
        "accuracy": ci(&p.accuracy),
        "accuracy_by_class": by_class,
        "confusion": {"classes": c, "counts": p.confusion, "undecided": p.undecided},
        "latency_ms": {
            "median": l.median, "p90": l.p90, "mean": l.mean,
            "detected": l.detected, "missed": l.missed, "median_by_class": median_by_class,
        },
        "time_per_decided_class_s": decided,
        "time_per_label_s": named(c, &p.label_time_s),
        "goal": p.goal.as_ref().map(goal_json),
        "folds": e.folds,
        "per_recording": per_recording,
        "warnings": warnings,
    })
}
