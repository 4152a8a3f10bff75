//! The ablation table (`intent demo --ablation`): every difference of the
//! deployed system from the paper's, switched back to the paper's one at a
//! time, with its effect on online and in-loop accuracy, path error and
//! time. Each variant is a whole experiment with the same seed, trials and
//! subjects as the full system (common random numbers), without the
//! window-length curve, which no variant changes.

use std::fmt::Write;

use serde::{Deserialize, Serialize};

use super::{ExperimentConfig, Summary, TABLE_WINDOW};
use crate::deploy::DeployedContext;

/// One experiment of the ablation: its name, what it switches back, and
/// its settings.
#[derive(Clone, Debug)]
pub struct AblationVariant {
    /// Short name (`full`, `no context table`, …).
    pub name: &'static str,
    /// What this variant does instead of the deployed system.
    pub change: &'static str,
    /// The experiment.
    pub config: ExperimentConfig,
}

/// The full system and one variant per difference from the paper, each
/// from `base` (the deployed system of [`ExperimentConfig::default`] with
/// the caller's seed, scene and subjects).
pub fn variants(base: &ExperimentConfig) -> Vec<AblationVariant> {
    let full = ExperimentConfig {
        window_lengths: Vec::new(),
        other_trials: 0,
        ..base.clone()
    };
    let with = |name, change, edit: &dyn Fn(&mut ExperimentConfig)| {
        let mut config = full.clone();
        edit(&mut config);
        AblationVariant {
            name,
            change,
            config,
        }
    };
    let paper = intent_core::assist::ArbiterConfig::paper();
    vec![
        with("full", "the deployed system", &|_| {}),
        with(
            "no context table",
            "the field gate alone reads where the hand is",
            &|c| {
                if let DeployedContext::LearnedAndGate(g) = c.deploy.context {
                    c.deploy.context = DeployedContext::FieldGate(g);
                }
            },
        ),
        with(
            "no field gate",
            "the learned context table alone reads where the hand is",
            &|c| {
                if let DeployedContext::LearnedAndGate(_) = c.deploy.context {
                    c.deploy.context = DeployedContext::Learned;
                }
            },
        ),
        with(
            "raw PSD",
            "the paper's raw power spectra as features",
            &|c| {
                c.deploy.train.recognizer.features = intent_core::recognizer::Features::Power;
            },
        ),
        with(
            "W = 10 frames",
            "the table's window (0.88 s) deployed instead of 2 frames",
            &|c| {
                c.deploy.train.recognizer.window = TABLE_WINDOW;
                c.deploy.train.recognizer.min_frames = TABLE_WINDOW;
            },
        ),
        with("no hysteresis", "every decision switches at once", &|c| {
            c.deploy.train.recognizer.hysteresis_s = 0.0;
        }),
        with("no blend", "the force switches law instantly", &|c| {
            c.deploy.assistance.blend_time = paper.blend_time;
        }),
        with(
            "paper fields",
            "the paper's 20 N/m target and obstacle fields and radii",
            &|c| {
                c.deploy.assistance.target_field = paper.target_field;
                c.deploy.assistance.obstacle_field = paper.obstacle_field;
            },
        ),
        with(
            "no assisted training",
            "the deployed model trained on unassisted windows only",
            &|c| c.deploy.assisted_trials = 0,
        ),
    ]
}

/// The headline figures of one variant, means over the subjects.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AblationRow {
    /// The variant's name.
    pub name: String,
    /// What it switches back.
    pub change: String,
    /// Online accuracy on held-out trials, with its 95 % interval.
    pub online_accuracy: f64,
    /// 95 % bootstrap interval of the online accuracy.
    pub online_accuracy_ci95: [f64; 2],
    /// In-loop accuracy, mean over subjects.
    pub in_loop_accuracy: f64,
    /// Path error reduction, % (mean over subjects).
    pub path_error_reduction_pct: f64,
    /// Time reduction, % (mean over subjects).
    pub time_reduction_pct: f64,
    /// Share of time the active law matches the true intent, mean over
    /// subjects.
    pub appropriate_assistance: f64,
}

impl AblationRow {
    /// The row of `summary`, the experiment of `variant`.
    pub fn of(variant: &AblationVariant, summary: &Summary) -> Self {
        let subjects = &summary.assistance.subjects;
        let mean = |f: &dyn Fn(&super::SubjectSummary) -> f64| {
            subjects.iter().map(f).sum::<f64>() / subjects.len().max(1) as f64
        };
        Self {
            name: variant.name.into(),
            change: variant.change.into(),
            online_accuracy: summary.online.accuracy,
            online_accuracy_ci95: summary.online.accuracy_ci95,
            in_loop_accuracy: mean(&|s| s.assisted.recognition_accuracy.unwrap_or(f64::NAN)),
            path_error_reduction_pct: mean(&|s| s.path_error_reduction_pct),
            time_reduction_pct: mean(&|s| s.time_reduction_pct),
            appropriate_assistance: mean(&|s| {
                s.assisted.appropriate_assistance.unwrap_or(f64::NAN)
            }),
        }
    }
}

/// The ablation table as plain text: one row per variant, and each
/// variant's change from the full system in points.
pub fn report(seed: u64, rows: &[AblationRow]) -> String {
    let mut o = String::new();
    let _ = writeln!(
        o,
        "Ablation, seed {seed}: each difference from the paper switched back alone (a SYNTHETIC operator, not people)"
    );
    let _ = writeln!(
        o,
        "  {:<22} {:<16} {:<16} {:<16} {:<16} {:<16}",
        "variant", "online", "in loop", "error change", "time change", "appropriate"
    );
    let full = rows.first();
    for r in rows {
        let delta = |v: f64, base: f64| {
            if r.name == "full" {
                String::new()
            } else {
                format!(" ({:+.1})", v - base)
            }
        };
        let base = full.map_or(r.clone(), Clone::clone);
        let _ = writeln!(
            o,
            "  {:<22} {:>6.1} %{:<8} {:>6.1} %{:<8} {:>6.1} %{:<8} {:>6.1} %{:<8} {:>6.1} %{:<8}",
            r.name,
            100.0 * r.online_accuracy,
            delta(100.0 * r.online_accuracy, 100.0 * base.online_accuracy),
            100.0 * r.in_loop_accuracy,
            delta(100.0 * r.in_loop_accuracy, 100.0 * base.in_loop_accuracy),
            -r.path_error_reduction_pct,
            delta(-r.path_error_reduction_pct, -base.path_error_reduction_pct),
            -r.time_reduction_pct,
            delta(-r.time_reduction_pct, -base.time_reduction_pct),
            100.0 * r.appropriate_assistance,
            delta(
                100.0 * r.appropriate_assistance,
                100.0 * base.appropriate_assistance
            ),
        );
    }
    let _ = writeln!(
        o,
        "  (in brackets: the change from the full system, points; error and time changes are negative when assistance helps)"
    );
    o
}
