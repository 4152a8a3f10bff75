//! `intent demo --scene FILE` for a scene of candidate goals (`"order":
//! "any"`): the choice experiment (`intent::sim::experiment::choice`) of
//! the seed, or of every seed of `--seeds A..B`, its table, and
//! `DIR/choice.json` (with a range: each seed's in `DIR/seed-<N>/` and
//! model.json beside it, and in `DIR/choice.json` every seed with the
//! mean over seeds of each reduction and gap, with 95 % intervals over
//! seeds).

use std::time::Instant;

use anyhow::{Context, Result};
use intent::sim::experiment::choice::{choice_report, name, run_choice_experiment, ChoiceSummary};
use intent::sim::experiment::stats::bootstrap_ci95;
use intent::sim::experiment::ExperimentConfig;
use serde_json::json;

use super::demo::{write_file, Args, Bars};
use super::Outcome;

/// Runs the choice experiment of every seed of `args`, each configured by
/// `config_for`.
pub fn run(args: &Args, config_for: &dyn Fn(u64) -> Result<ExperimentConfig>) -> Result<Outcome> {
    let bars = Bars::start(&args.out)?;
    let started = Instant::now();
    let (first, last) = args.seeds.unwrap_or((args.seed, args.seed));
    let mut summaries = Vec::new();
    for seed in first..=last {
        eprintln!("intent demo: candidate goals, seed {seed}");
        let (summary, model) = run_choice_experiment(&config_for(seed)?, &|p| bars.report(p))?;
        println!("{}", choice_report(&summary));
        let dir = if args.seeds.is_some() {
            args.out.join(format!("seed-{seed}"))
        } else {
            args.out.clone()
        };
        std::fs::create_dir_all(&dir)
            .with_context(|| format!("cannot create output folder {}", dir.display()))?;
        let text = serde_json::to_string_pretty(&summary).context("cannot encode the summary")?;
        write_file(&dir.join("choice.json"), &(text + "\n"))?;
        let path = dir.join("model.json");
        model
            .save(&path)
            .with_context(|| format!("cannot write {}", path.display()))?;
        summaries.push(summary);
    }
    if args.seeds.is_some() {
        let all = over_seeds(&summaries);
        println!("{}", over_seeds_report(&all));
        let text = serde_json::to_string_pretty(&all).context("cannot encode the summary")?;
        write_file(&args.out.join("choice.json"), &(text + "\n"))?;
    }
    println!(
        "\nThe choice experiment took {:.1} s. Files in {}.",
        started.elapsed().as_secs_f64(),
        args.out.display()
    );
    Ok(Outcome::Success)
}

/// The figures compared over seeds: name → the seed's value.
fn figures(s: &ChoiceSummary) -> Vec<(String, f64)> {
    let conditions = [
        ("inferred", &s.inferred),
        ("other arbitration", &s.inferred_other),
        ("oracle goal", &s.oracle_goal),
    ];
    let mut out = Vec::new();
    for (name, c) in conditions {
        let [time, error] = c.decided_trials_reduction_pct;
        out.extend([
            (
                format!("{name}, time reduction %"),
                c.time_reduction_pct.value,
            ),
            (
                format!("{name}, path error reduction %"),
                c.path_error_reduction_pct.value,
            ),
            (
                format!("{name}, decided trials, time reduction %"),
                time.value,
            ),
            (
                format!("{name}, decided trials, path error reduction %"),
                error.value,
            ),
            (
                format!("{name}, against motion, mJ"),
                c.resisting_work_mj.mean,
            ),
        ]);
        if let Some(share) = c.wrong_goal_impulse_share {
            out.push((format!("{name}, wrong-goal impulse share %"), 100.0 * share));
        }
    }
    let [time, error] = s.gap_to_oracle_points;
    out.extend([
        ("gap to oracle, time, points".to_string(), time.value),
        ("gap to oracle, path error, points".to_string(), error.value),
    ]);
    out
}

/// Every seed's summary and each figure's mean over seeds with its 95 %
/// bootstrap interval over seeds.
fn over_seeds(summaries: &[ChoiceSummary]) -> serde_json::Value {
    let names: Vec<String> = summaries.first().map_or_else(Vec::new, |s| {
        figures(s).into_iter().map(|(n, _)| n).collect()
    });
    let mean =
        |v: &[f64], idx: &[usize]| idx.iter().map(|&i| v[i]).sum::<f64>() / idx.len().max(1) as f64;
    let rows: Vec<serde_json::Value> = names
        .iter()
        .enumerate()
        .map(|(k, n)| {
            let v: Vec<f64> = summaries.iter().map(|s| figures(s)[k].1).collect();
            let all: Vec<usize> = (0..v.len()).collect();
            json!({"figure": n, "mean": mean(&v, &all), "ci95": bootstrap_ci95(v.len(), 0, |idx| mean(&v, idx))})
        })
        .collect();
    json!({
        "arbitration": summaries.first().map(|s| name(s.arbitration)),
        "seeds": summaries.iter().map(|s| s.seed).collect::<Vec<_>>(),
        "over_seeds": rows,
        "per_seed": summaries,
    })
}

fn over_seeds_report(all: &serde_json::Value) -> String {
    let mut out = format!(
        "Over seeds {} (arbitration {}): mean [95 % interval over seeds]\n",
        all["seeds"],
        all["arbitration"].as_str().unwrap_or("?")
    );
    for row in all["over_seeds"].as_array().into_iter().flatten() {
        let ci = &row["ci95"];
        out += &format!(
            "  {:58} {:7.2} [{:.2}, {:.2}]\n",
            row["figure"].as_str().unwrap_or(""),
            row["mean"].as_f64().unwrap_or(f64::NAN),
            ci[0].as_f64().unwrap_or(f64::NAN),
            ci[1].as_f64().unwrap_or(f64::NAN)
        );
    }
    out
}
