//! The measured tables beside the paper's, as plain text.

use std::fmt::Write;

use crate::operator::CLASS_NAMES;

use super::*;

/// The measured tables beside the paper's, as plain text (what `intent
/// demo` prints).
pub fn report(summary: &Summary) -> String {
    let mut o = String::new();
    recognition_section(&mut o, summary);
    online_section(&mut o, summary);
    assistance_section(&mut o, summary);
    population_section(&mut o, summary);
    curve_section(&mut o, summary);
    other_section(&mut o, summary);
    o
}

/// Motions that are none of the four, with and without the `unknown` rule.
fn other_section(o: &mut String, summary: &Summary) {
    let Some(x) = &summary.other else {
        return;
    };
    let rule = x.rule.map_or("none".to_string(), |r| {
        format!("{:?} below {:.4}", r.statistic, r.threshold)
    });
    let _ = writeln!(
        o,
        "\nMotions that are none of the four ({} per kind and subject, {:.0} s each, counted from {:.2} s after the start); unknown rule: {rule}",
        x.trials_per_kind, x.duration_s, x.counted_after_s
    );
    let _ = writeln!(
        o,
        "  {:<13} {:>8} {:>9} {:>11} {:>11}   without the rule: {:>6} {:>6} {:>6} {:>6}",
        "motion", "samples", "unknown", "RMS force", "without", "follow", "align", "avoid", "stop"
    );
    other_kinds_table(o, x);
    let verdict = |ok: bool| if ok { "met" } else { "NOT met" };
    if let (Some(share), Some(c)) = (x.moving_unknown_share, x.moving_unknown_share_ci95) {
        let _ = writeln!(
            o,
            "  decided unknown: {} of every kind; of the moving kinds {} {} (target ≥ {:.0} %: {})",
            x.unknown_share.map_or("-".into(), pct),
            pct(share),
            ci(c),
            100.0 * other::TARGET_MOVING_UNKNOWN_SHARE,
            verdict(share >= other::TARGET_MOVING_UNKNOWN_SHARE)
        );
    }
    let _ = writeln!(
        o,
        "  rest tremor decided stopping or unknown: {} {} (target ≥ {:.0} %: {}), RMS force {:.3} N (target ≤ {:.2} N: {})",
        pct(x.rest_still_share),
        ci(x.rest_still_share_ci95),
        100.0 * other::TARGET_REST_STILL_SHARE,
        verdict(x.rest_still_share >= other::TARGET_REST_STILL_SHARE),
        x.rest_rms_force_n,
        other::TARGET_REST_RMS_FORCE_N,
        verdict(x.rest_rms_force_n <= other::TARGET_REST_RMS_FORCE_N)
    );
    if let (Some(r), Some(c)) = (x.force_ratio, x.force_ratio_ci95) {
        let _ = writeln!(
            o,
            "  RMS assistance force during them: {:.3} N with the rule, {:.3} N without: {} {} of it",
            x.rms_force_n.unwrap_or(f64::NAN),
            x.rms_force_without_rule_n,
            pct(r),
            ci(c),
        );
    }
    if let (Some(r), Some(c)) = (
        x.force_ratio_after_unknown,
        x.force_ratio_after_unknown_ci95,
    ) {
        let _ = writeln!(
            o,
            "  after each trial's first unknown decision: {} {} of the force without the rule on the same steps (target ≤ {:.0} %: {})",
            pct(r),
            ci(c),
            100.0 * other::TARGET_FORCE_RATIO,
            verdict(r <= other::TARGET_FORCE_RATIO)
        );
    }
    if let Some(t) = x.time_to_unknown_p90_s {
        let _ = writeln!(
            o,
            "  time from a moving motion's start to its first unknown decision, p90: {t:.2} s (target ≤ {:.2} s: {})",
            other::TARGET_TIME_TO_UNKNOWN_P90_S,
            verdict(t <= other::TARGET_TIME_TO_UNKNOWN_P90_S)
        );
    }
    other_costs(o, summary, x);
}

/// Per kind of motion: samples, share decided unknown, the RMS force with
/// and without the rule, and the decisions without it.
fn other_kinds_table(o: &mut String, x: &other::OtherSummary) {
    for k in &x.kinds {
        let d = &k.decisions_without_rule;
        let at = |i: usize| {
            d.get(i)
                .map_or(String::new(), |v| format!("{:5.1}%", 100.0 * v))
        };
        let _ = writeln!(
            o,
            "  {:<13} {:>8} {:>9} {:>9} N {:>9.3} N                     {:>6} {:>6} {:>6} {:>6}",
            k.kind.name(),
            k.samples,
            k.unknown_share.map_or("-".into(), pct),
            k.rms_force_n.map_or("-".into(), |f| format!("{f:.3}")),
            k.rms_force_without_rule_n,
            at(0),
            at(1),
            at(2),
            at(3)
        );
    }
}

/// What the rule costs and leaves: the force before each trial's first
/// unknown decision, the online accuracy and the assisted reductions.
fn other_costs(o: &mut String, summary: &Summary, x: &other::OtherSummary) {
    let verdict = |ok: bool| if ok { "met" } else { "NOT met" };
    if let Some(share) = x.force_share_before_unknown {
        let per_kind = x
            .kinds
            .iter()
            .map(|k| {
                let before = k.force_share_before_unknown.map_or("-".into(), pct);
                let time = |t: Option<f64>| t.map_or("-".into(), |t| format!("{t:.2} s"));
                format!(
                    "{} {before}, {} / {}",
                    k.kind.name(),
                    time(k.median_time_to_unknown_s),
                    time(k.mean_time_to_unknown_s)
                )
            })
            .collect::<Vec<_>>()
            .join("; ");
        let _ = writeln!(
            o,
            "  of the force with the rule, before each trial's first unknown decision: {} (per motion, with the median / mean time to that decision: {per_kind})",
            pct(share)
        );
    }
    if let Some(drop) = x.online_accuracy_drop_pts {
        let _ = writeln!(
            o,
            "  online accuracy on the known classes: {} with the rule, {} without: {:+.2} points (target a fall ≤ {:.0}: {})",
            pct(summary.online.accuracy),
            pct(x.online_accuracy_without_rule),
            -drop,
            other::TARGET_ACCURACY_DROP_PTS,
            verdict(drop <= other::TARGET_ACCURACY_DROP_PTS)
        );
    }
    if let (Some(e), Some(t)) = (
        &x.path_error_reduction_change_pts,
        &x.time_reduction_change_pts,
    ) {
        let worst = e.iter().chain(t).fold(0.0f64, |m, v| m.max(v.abs()));
        let list = |v: &[f64]| {
            v.iter()
                .map(|d| format!("{d:+.1}"))
                .collect::<Vec<_>>()
                .join(", ")
        };
        let _ = writeln!(
            o,
            "  assisted reductions with the rule minus without, per subject: path error {} points, time {} points (target |change| ≤ {:.0}: {})",
            list(e),
            list(t),
            other::TARGET_REDUCTION_CHANGE_PTS,
            verdict(worst <= other::TARGET_REDUCTION_CHANGE_PTS)
        );
    }
}

/// The error target (−40 % or better) and the time target (−25 % or
/// better) of docs/evidence.md, as reductions in %.
pub const TARGET_REDUCTIONS_PCT: (f64, f64) = (40.0, 25.0);

/// Median of `values` (NaN when empty); the mean of the two middle values
/// for an even count.
pub fn median(values: &[f64]) -> f64 {
    let mut v: Vec<f64> = values.iter().copied().filter(|x| !x.is_nan()).collect();
    v.sort_by(f64::total_cmp);
    match v.len() {
        0 => f64::NAN,
        n if n % 2 == 1 => v[n / 2],
        n => 0.5 * (v[n / 2 - 1] + v[n / 2]),
    }
}

/// With new subjects: the distribution over them of the online and
/// in-loop accuracy and of the error and time changes, and how many meet
/// both targets.
fn population_section(o: &mut String, summary: &Summary) {
    if summary.new_subjects == 0 {
        return;
    }
    let subjects = &summary.assistance.subjects;
    let column = |f: &dyn Fn(usize, &SubjectSummary) -> f64| -> Vec<f64> {
        subjects.iter().enumerate().map(|(i, s)| f(i, s)).collect()
    };
    let online = column(&|i, _| {
        summary
            .online
            .accuracy_by_subject
            .get(i)
            .copied()
            .unwrap_or(f64::NAN)
    });
    let in_loop = column(&|_, s| s.assisted.recognition_accuracy.unwrap_or(f64::NAN));
    let error = column(&|_, s| -s.path_error_reduction_pct);
    let time = column(&|_, s| -s.time_reduction_pct);
    let (e, t) = TARGET_REDUCTIONS_PCT;
    let meeting = subjects
        .iter()
        .filter(|s| s.path_error_reduction_pct >= e && s.time_reduction_pct >= t)
        .count();
    let _ = writeln!(
        o,
        "\n{} new subjects (drawn from the population of seed {}; nothing was trained or tuned on them)",
        subjects.len(),
        summary.seed
    );
    let _ = writeln!(
        o,
        "  {:<24} {:>9} {:>9} {:>9}",
        "figure", "median", "min", "max"
    );
    for (name, v, scale) in [
        ("online accuracy, %", &online, 100.0),
        ("in-loop accuracy, %", &in_loop, 100.0),
        ("path error change, %", &error, 1.0),
        ("time change, %", &time, 1.0),
    ] {
        let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let _ = writeln!(
            o,
            "  {:<24} {:>9.1} {:>9.1} {:>9.1}",
            name,
            scale * median(v),
            scale * lo,
            scale * hi
        );
    }
    let _ = writeln!(
        o,
        "  subjects meeting both targets (error −{e:.0} % or better, time −{t:.0} % or better): {meeting} of {}",
        subjects.len()
    );
}

fn pct(x: f64) -> String {
    format!("{:5.1} %", 100.0 * x)
}

/// A 95 % interval of a fraction, in percent.
fn ci(x: [f64; 2]) -> String {
    format!("[{:.1}, {:.1}]", 100.0 * x[0], 100.0 * x[1])
}

/// The confusion on held-out windows of the deployed codebook's largest
/// training set, with the paper's Table 2 in brackets.
fn confusion_table(o: &mut String, summary: &Summary) {
    let deployed = summary.settings.deployed_codebook.to_string();
    if let Some(r) = summary
        .recognition
        .get(&deployed)
        .and_then(|m| m.values().last())
    {
        let _ = writeln!(
            o,
            "\nConfusion on held-out windows, codebook {deployed}, largest training set (rows: true, % of row); paper Table 2 in brackets (whole trials)"
        );
        let _ = writeln!(
            o,
            "  {:<11} {:>16} {:>16} {:>16} {:>16}",
            "", "following", "aligning", "avoiding", "stopping"
        );
        for (c, row) in r.confusion.iter().enumerate() {
            let n: usize = row.iter().sum();
            let cells: Vec<String> = row
                .iter()
                .enumerate()
                .map(|(j, &x)| {
                    format!(
                        "{:5.1} [{:5.1}]",
                        100.0 * x as f64 / n.max(1) as f64,
                        paper::TABLE2[c][j]
                    )
                })
                .collect();
            let _ = writeln!(
                o,
                "  {:<11} {:>16} {:>16} {:>16} {:>16}",
                CLASS_NAMES[c], cells[0], cells[1], cells[2], cells[3]
            );
        }
    }
}

/// The header, the recognition table and its confusion matrix.
fn recognition_section(o: &mut String, summary: &Summary) {
    let _ = writeln!(
        o,
        "Measured numbers come from a SYNTHETIC operator in simulation (seed {}), not from people;\n\
         the paper's numbers are from human subjects on a PHANToM (Yu, Dubey & Pernalete, ICRA 2005).{}",
        summary.seed,
        if summary.quick {
            "\nThis was a --quick run: smaller sets than the paper's, numbers are indicative only."
        } else {
            ""
        }
    );
    if summary.paper {
        let _ = writeln!(
            o,
            "PAPER MODE: the paper's system in the loop (raw PSD, the table's HMMs, velocity alone, no hysteresis, 20 N/m fields switched instantly)."
        );
    }
    let _ = writeln!(
        o,
        "\nRecognition accuracy on held-out windows of W = {} frames, velocity only (paper §5.3)",
        summary.settings.table_window_frames
    );
    let _ = writeln!(
        o,
        "  {:<10} {:<14} {:>9} {:>14} {:>9}",
        "codebook", "training set", "measured", "95 % CI", "paper"
    );
    for (k, by_n) in &summary.recognition {
        for (i, (n, r)) in by_n.iter().enumerate() {
            let paper = match (i, by_n.len()) {
                (0, 2) => pct(paper::ACCURACY_200),
                (1, 2) => pct(paper::ACCURACY_500),
                _ => "-".into(),
            };
            let _ = writeln!(
                o,
                "  {:<10} {:<14} {:>9} {:>14} {:>9}",
                k,
                format!("{} / class", n.trim_start_matches("train_")),
                pct(r.accuracy),
                ci(r.accuracy_ci95),
                paper
            );
        }
    }
    let _ = writeln!(
        o,
        "  (test windows per class: {}; paper: 50 in total at 200, 100 at 500; paper codebook 256 or 32, unclear)",
        summary.data.test_per_class
    );
    confusion_table(o, summary);
}

/// The online evaluation and the head of the assistance table.
fn online_section(o: &mut String, summary: &Summary) {
    let on = &summary.online;
    let context = match summary.settings.deployed_context {
        DeployedContext::None => "velocity only",
        DeployedContext::FieldGate(_) => "velocity + field gate",
        DeployedContext::Learned => "velocity + learned position table",
        DeployedContext::LearnedAndGate(_) => "velocity + learned position table + field gate",
    };
    let _ = writeln!(
        o,
        "\nOnline recognition ({context}) over {} whole held-out trials: accuracy {} {} (per sample, from the first decision on)",
        on.trials,
        pct(on.accuracy),
        ci(on.accuracy_ci95)
    );
    if let Some((a, c)) = on.deployed_window_accuracy {
        let _ = writeln!(
            o,
            "  the deployed model on held-out windows of its own W = {} (velocity only): {} {}",
            summary.settings.window_frames,
            pct(a),
            ci(c)
        );
    }
    if let Some(rate) = on.unknown_false_rejection {
        let _ = writeln!(
            o,
            "  of those known windows the `unknown` rule rejects {} (its false-rejection rate)",
            pct(rate)
        );
    }
    for (c, row) in on.confusion.iter().enumerate() {
        let n: usize = row.iter().sum();
        let _ = writeln!(
            o,
            "  {:<11} correct {:>7}   (paper Table 2: {:5.1} %)",
            CLASS_NAMES[c],
            pct(row[c] as f64 / n.max(1) as f64),
            paper::TABLE2[c][c]
        );
    }
    let l = &summary.latency_ms;
    let _ = writeln!(
        o,
        "  decision latency after a motion change: median {:.0} ms, p90 {:.0} ms ({} changes detected, {} ended before the decision caught up)",
        l.median, l.p90, l.detected, l.missed
    );

    let _ = writeln!(
        o,
        "\nPath error (mm) and execution time (s), mean ± std (paper Tables 1 and 3)"
    );
    let _ = writeln!(
        o,
        "  {:<4} {:<11} {:>13} {:>13} {:>9} {:>16} {:>16}",
        "subj", "condition", "path error", "time", "contacts", "paper error", "paper time"
    );
}

/// The decisions in the assisted loop against the true motion, all
/// subjects, with the seconds of true motion per trial.
fn in_loop_confusion(o: &mut String, summary: &Summary) {
    let loop_confusion = &summary.assistance.in_loop_confusion;
    if loop_confusion.iter().flatten().any(|&n| n > 0) {
        let _ = writeln!(
            o,
            "\nDecisions in the assisted loop, all subjects (rows: true, % of row; seconds of true motion per trial)"
        );
        let _ = writeln!(
            o,
            "  {:<11} {:>10} {:>10} {:>10} {:>10} {:>9}",
            "", "following", "aligning", "avoiding", "stopping", "s/trial"
        );
        let trials = (summary.assistance.subjects.len() * summary.settings.assist_trials).max(1);
        for (c, row) in loop_confusion.iter().enumerate() {
            let n: usize = row.iter().sum();
            let cells: Vec<String> = row
                .iter()
                .map(|&x| format!("{:5.1}", 100.0 * x as f64 / n.max(1) as f64))
                .collect();
            let _ = writeln!(
                o,
                "  {:<11} {:>10} {:>10} {:>10} {:>10} {:>9.2}",
                CLASS_NAMES.get(c).copied().unwrap_or("?"),
                cells.first().map_or("", String::as_str),
                cells.get(1).map_or("", String::as_str),
                cells.get(2).map_or("", String::as_str),
                cells.get(3).map_or("", String::as_str),
                n as f64 * summary.settings.sample_period_s / trials as f64
            );
        }
    }
}

/// The assistance rows and the in-loop confusion.
fn assistance_section(o: &mut String, summary: &Summary) {
    // The paper's rows belong to its four subjects on its scene.
    let paper_rows = summary.new_subjects == 0;
    for s in &summary.assistance.subjects {
        let p1 = paper::TABLE1
            .get(s.id.wrapping_sub(1))
            .filter(|_| paper_rows);
        let p3 = paper::TABLE3
            .get(s.id.wrapping_sub(1))
            .filter(|_| paper_rows);
        let rows: [(&str, &ConditionSummary, Option<&paper::Row>); 3] = [
            ("unassisted", &s.unassisted, p1),
            ("assisted", &s.assisted, p3),
            ("oracle", &s.oracle, None),
        ];
        for (name, c, p) in rows {
            let (pe, pt) = match p {
                Some(&(_, a, b, c, d)) => (format!("{a:.1} ± {b:.1}"), format!("{c:.1} ± {d:.1}")),
                None => ("-".into(), "-".into()),
            };
            let _ = writeln!(
                o,
                "  {:<4} {:<11} {:>13} {:>13} {:>9.1} {:>16} {:>16}",
                s.id,
                name,
                format!("{:.1} ± {:.1}", c.path_error_mm.mean, c.path_error_mm.std),
                format!("{:.1} ± {:.1}", c.time_s.mean, c.time_s.std),
                c.contacts,
                pe,
                pt
            );
        }
        let _ = writeln!(
            o,
            "       assistance: path error −{:.0} % [{:.0}, {:.0}], time −{:.1} % [{:.1}, {:.1}] (95 % CI{}); oracle time −{:.1} %; recognition in the loop {}, appropriate assistance {}",
            s.path_error_reduction_pct,
            s.path_error_reduction_ci95[0],
            s.path_error_reduction_ci95[1],
            s.time_reduction_pct,
            s.time_reduction_ci95[0],
            s.time_reduction_ci95[1],
            p1.zip(p3).map_or(String::new(), |(a, b)| format!(
                "; paper: −{:.0} %, −{:.0} %",
                100.0 * (a.1 - b.1) / a.1,
                100.0 * (a.3 - b.3) / a.3
            )),
            s.oracle_time_reduction_pct,
            s.assisted.recognition_accuracy.map_or("-".into(), pct),
            s.assisted.appropriate_assistance.map_or("-".into(), pct)
        );
    }
    in_loop_confusion(o, summary);
}

/// The window-length curve.
fn curve_section(o: &mut String, summary: &Summary) {
    let deployed = summary.settings.deployed_codebook;
    if !summary.window_curve.is_empty() {
        let _ = writeln!(
            o,
            "\nWindow length trade-off (codebook {deployed}, velocity only, unassisted training windows)"
        );
        let _ = writeln!(
            o,
            "  {:>3} {:>8} {:>9} {:>10} {:>8} {:>12} {:>9}",
            "W", "window", "train/cl", "windows", "online", "median lat.", "p90 lat."
        );
        for p in &summary.window_curve {
            let _ = writeln!(
                o,
                "  {:>3} {:>6.2} s {:>9} {:>10} {:>8} {:>9.0} ms {:>6.0} ms",
                p.frames,
                p.window_s,
                p.train_per_class,
                pct(p.window_accuracy),
                pct(p.online_accuracy),
                p.latency_ms.median,
                p.latency_ms.p90
            );
        }
    }
}
