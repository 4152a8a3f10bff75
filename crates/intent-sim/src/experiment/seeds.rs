//! Many seeds of the experiment in one summary: a row per seed and the
//! range, mean and 95 % interval (bootstrap over seeds) of every headline
//! figure. Seeds 0–19 are the tuning seeds; 1000–1019 the evaluation
//! seeds, on which no setting is chosen (README).

use std::collections::BTreeMap;
use std::fmt::Write;

use serde::{Deserialize, Serialize};

use super::stats::bootstrap_ci95;
use super::Summary;
use crate::pool::mix;

/// The headline figures of one seed.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SeedRow {
    /// The experiment seed.
    pub seed: u64,
    /// Table accuracy per `"<codebook>/<training windows>"`.
    pub table_accuracy: BTreeMap<String, f64>,
    /// Online accuracy of the deployed system on held-out trials.
    pub online_accuracy: f64,
    /// Median decision latency, ms.
    pub latency_median_ms: f64,
    /// Per subject: path error reduction, %.
    pub path_error_reduction_pct: Vec<f64>,
    /// Per subject: time reduction, %.
    pub time_reduction_pct: Vec<f64>,
    /// Per subject: the oracle's time reduction, %.
    pub oracle_time_reduction_pct: Vec<f64>,
    /// Per subject: in-loop recognition accuracy.
    pub in_loop_accuracy: Vec<f64>,
    /// Per subject: contacts per trial unassisted.
    pub contacts_unassisted: Vec<f64>,
    /// Per subject: contacts per trial assisted.
    pub contacts_assisted: Vec<f64>,
    /// The `unknown` rule's false-rejection rate on held-out known windows.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub unknown_false_rejection: Option<f64>,
    /// Share of `other` samples decided `unknown` ([`super::other`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub other_unknown_share: Option<f64>,
    /// RMS assistance force during other motion with the rule, as a share
    /// of the system's without it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub other_force_ratio: Option<f64>,
    /// With the rule: the share of the mean square force during other
    /// motion that came before each trial's first `unknown` decision.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub other_force_share_before_unknown: Option<f64>,
    /// Share of the moving kinds' `other` samples decided `unknown`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub other_moving_unknown_share: Option<f64>,
    /// p90 of the time to the first `unknown` decision of a moving kind, s.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub other_time_to_unknown_p90_s: Option<f64>,
    /// RMS force after each trial's first `unknown` decision, as a share of
    /// the system's without the rule on the same steps.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub other_force_ratio_after_unknown: Option<f64>,
    /// Share of rest tremor decided stopping or `unknown`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rest_still_share: Option<f64>,
    /// RMS assistance force during rest tremor, N.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rest_rms_force_n: Option<f64>,
    /// Online accuracy without the rule minus with it, points.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub online_accuracy_drop_pts: Option<f64>,
    /// Per subject: assisted path-error reduction with the rule minus
    /// without, points.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub path_error_reduction_change_pts: Vec<f64>,
    /// Per subject: assisted time reduction with the rule minus without,
    /// points.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub time_reduction_change_pts: Vec<f64>,
}

impl SeedRow {
    /// The row of one seed's summary.
    pub fn of(s: &Summary) -> Self {
        let subjects = &s.assistance.subjects;
        let per = |f: &dyn Fn(&super::SubjectSummary) -> f64| subjects.iter().map(f).collect();
        Self {
            seed: s.seed,
            table_accuracy: s
                .recognition
                .iter()
                .flat_map(|(k, by_n)| {
                    by_n.iter().map(move |(n, r)| {
                        (
                            format!("{k}/{}", n.trim_start_matches("train_")),
                            r.accuracy,
                        )
                    })
                })
                .collect(),
            online_accuracy: s.online.accuracy,
            latency_median_ms: s.latency_ms.median,
            path_error_reduction_pct: per(&|x| x.path_error_reduction_pct),
            time_reduction_pct: per(&|x| x.time_reduction_pct),
            oracle_time_reduction_pct: per(&|x| x.oracle_time_reduction_pct),
            in_loop_accuracy: per(&|x| x.assisted.recognition_accuracy.unwrap_or(f64::NAN)),
            contacts_unassisted: per(&|x| x.unassisted.contacts),
            contacts_assisted: per(&|x| x.assisted.contacts),
            unknown_false_rejection: s.online.unknown_false_rejection,
            other_unknown_share: s.other.as_ref().and_then(|o| o.unknown_share),
            other_force_ratio: s.other.as_ref().and_then(|o| o.force_ratio),
            other_force_share_before_unknown: s
                .other
                .as_ref()
                .and_then(|o| o.force_share_before_unknown),
            other_moving_unknown_share: s.other.as_ref().and_then(|o| o.moving_unknown_share),
            other_time_to_unknown_p90_s: s.other.as_ref().and_then(|o| o.time_to_unknown_p90_s),
            other_force_ratio_after_unknown: s
                .other
                .as_ref()
                .and_then(|o| o.force_ratio_after_unknown),
            rest_still_share: s.other.as_ref().map(|o| o.rest_still_share),
            rest_rms_force_n: s.other.as_ref().map(|o| o.rest_rms_force_n),
            online_accuracy_drop_pts: s.other.as_ref().and_then(|o| o.online_accuracy_drop_pts),
            path_error_reduction_change_pts: s
                .other
                .as_ref()
                .and_then(|o| o.path_error_reduction_change_pts.clone())
                .unwrap_or_default(),
            time_reduction_change_pts: s
                .other
                .as_ref()
                .and_then(|o| o.time_reduction_change_pts.clone())
                .unwrap_or_default(),
        }
    }
}

/// Range, mean and 95 % interval of the mean of one figure over the seeds
/// (every subject's value of every seed for the per-subject figures).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Spread {
    /// Smallest value.
    pub min: f64,
    /// Largest value.
    pub max: f64,
    /// Mean.
    pub mean: f64,
    /// Median.
    #[serde(default)]
    pub median: f64,
    /// 95 % bootstrap interval of the mean, resampling seeds (the subjects
    /// of a seed stay together).
    pub mean_ci95: [f64; 2],
}

/// The multi-seed summary (`summary.json` of `intent demo --seeds A..B`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SeedsSummary {
    /// The seeds, in order.
    pub seeds: Vec<u64>,
    /// One row per seed.
    pub rows: Vec<SeedRow>,
    /// Spread of each figure, by name (the [`SeedRow`] field; table
    /// accuracies as `table_accuracy <codebook>/<n>`).
    pub spread: BTreeMap<String, Spread>,
    /// Subject × seed pairs meeting the error target (−40 % or better) and
    /// the time target (−25 % or better), and how many there are.
    pub targets_met: TargetsMet,
    /// True when every seed was a `--quick` run.
    pub quick: bool,
}

/// How often the targets were met.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct TargetsMet {
    /// Subject × seed pairs.
    pub pairs: usize,
    /// Pairs with a path error reduction of 40 % or more.
    pub error: usize,
    /// Pairs with a time reduction of 25 % or more.
    pub time: usize,
    /// Pairs with both and fewer contacts assisted than unassisted (or none).
    pub all: usize,
    /// Pairs where assistance lowered both the path error and the time.
    #[serde(default)]
    pub improved: usize,
    /// Runs (seeds or scenes) where it lowered both for every subject.
    #[serde(default)]
    pub runs_improved: usize,
}

/// One optional figure of a row.
type Figure = fn(&SeedRow) -> Option<f64>;

fn spread(per_seed: &[Vec<f64>], seed: u64) -> Spread {
    let all: Vec<f64> = per_seed.iter().flatten().copied().collect();
    let mean_of = |idx: &[usize]| {
        let v: Vec<f64> = idx
            .iter()
            .flat_map(|&i| per_seed[i].iter().copied())
            .collect();
        v.iter().sum::<f64>() / v.len().max(1) as f64
    };
    let idx: Vec<usize> = (0..per_seed.len()).collect();
    Spread {
        min: all.iter().copied().fold(f64::INFINITY, f64::min),
        max: all.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        mean: mean_of(&idx),
        median: super::report::median(&all),
        mean_ci95: bootstrap_ci95(per_seed.len(), seed, mean_of),
    }
}

/// The spreads of a multi-seed summary as they are added: each figure's
/// bootstrap seed follows from `seed` and the order it is added in.
struct Spreads<'r> {
    rows: &'r [SeedRow],
    seed: u64,
    out: BTreeMap<String, Spread>,
}

impl Spreads<'_> {
    /// Adds the spread of figure `name`, `f` giving its values in a row.
    fn add(&mut self, name: String, f: &dyn Fn(&SeedRow) -> Vec<f64>) {
        let per: Vec<Vec<f64>> = self.rows.iter().map(f).collect();
        let k = self.out.len() as u64;
        self.out.insert(name, spread(&per, mix(&[self.seed, k])));
    }

    /// The table accuracies (the first row's keys), online accuracy,
    /// latency, the reductions, in-loop accuracy and contacts.
    fn add_headline_figures(&mut self) {
        let keys: Vec<String> = self
            .rows
            .first()
            .map(|r| r.table_accuracy.keys().cloned().collect())
            .unwrap_or_default();
        for key in keys {
            self.add(format!("table_accuracy {key}"), &|r| {
                r.table_accuracy.get(&key).copied().into_iter().collect()
            });
        }
        self.add("online_accuracy".into(), &|r| vec![r.online_accuracy]);
        self.add("latency_median_ms".into(), &|r| vec![r.latency_median_ms]);
        self.add("path_error_reduction_pct".into(), &|r| {
            r.path_error_reduction_pct.clone()
        });
        self.add("time_reduction_pct".into(), &|r| {
            r.time_reduction_pct.clone()
        });
        self.add("oracle_time_reduction_pct".into(), &|r| {
            r.oracle_time_reduction_pct.clone()
        });
        self.add("in_loop_accuracy".into(), &|r| r.in_loop_accuracy.clone());
        self.add("contacts_unassisted".into(), &|r| {
            r.contacts_unassisted.clone()
        });
        self.add("contacts_assisted".into(), &|r| r.contacts_assisted.clone());
    }

    /// The unknown rule's figures, when every run measured them.
    fn add_unknown_rule_figures(&mut self) {
        let rows = self.rows;
        let optional: [(&str, Figure); 10] = [
            ("unknown_false_rejection", |r| r.unknown_false_rejection),
            ("other_unknown_share", |r| r.other_unknown_share),
            ("other_moving_unknown_share", |r| {
                r.other_moving_unknown_share
            }),
            ("other_time_to_unknown_p90_s", |r| {
                r.other_time_to_unknown_p90_s
            }),
            ("other_force_ratio_after_unknown", |r| {
                r.other_force_ratio_after_unknown
            }),
            ("rest_still_share", |r| r.rest_still_share),
            ("rest_rms_force_n", |r| r.rest_rms_force_n),
            ("other_force_ratio", |r| r.other_force_ratio),
            ("other_force_share_before_unknown", |r| {
                r.other_force_share_before_unknown
            }),
            ("online_accuracy_drop_pts", |r| r.online_accuracy_drop_pts),
        ];
        for (name, f) in optional {
            if !rows.is_empty() && rows.iter().all(|r| f(r).is_some()) {
                self.add(name.into(), &|r| f(r).into_iter().collect());
            }
        }
        if !rows.is_empty()
            && rows
                .iter()
                .all(|r| !r.path_error_reduction_change_pts.is_empty())
        {
            self.add("path_error_reduction_change_pts".into(), &|r| {
                r.path_error_reduction_change_pts.clone()
            });
            self.add("time_reduction_change_pts".into(), &|r| {
                r.time_reduction_change_pts.clone()
            });
        }
    }
}

/// How often `rows`' subjects met the targets ([`TargetsMet`]).
fn targets_met(rows: &[SeedRow]) -> TargetsMet {
    let mut met = TargetsMet {
        pairs: 0,
        error: 0,
        time: 0,
        all: 0,
        improved: 0,
        runs_improved: 0,
    };
    for r in rows {
        let better =
            |k: usize| r.path_error_reduction_pct[k] > 0.0 && r.time_reduction_pct[k] > 0.0;
        met.runs_improved += usize::from((0..r.path_error_reduction_pct.len()).all(better));
        for k in 0..r.path_error_reduction_pct.len() {
            met.improved += usize::from(better(k));
            let (error_target, time_target) = super::report::TARGET_REDUCTIONS_PCT;
            let e = r.path_error_reduction_pct[k] >= error_target;
            let t = r.time_reduction_pct[k] >= time_target;
            let c = r.contacts_assisted[k] < r.contacts_unassisted[k]
                || r.contacts_unassisted[k] == 0.0;
            met.pairs += 1;
            met.error += usize::from(e);
            met.time += usize::from(t);
            met.all += usize::from(e && t && c);
        }
    }
    met
}

impl SeedsSummary {
    /// The summary of `summaries` (one per seed, in order).
    pub fn of(summaries: &[Summary]) -> Self {
        let rows: Vec<SeedRow> = summaries.iter().map(SeedRow::of).collect();
        let mut spreads = Spreads {
            rows: &rows,
            seed: mix(&rows.iter().map(|r| r.seed).collect::<Vec<_>>()),
            out: BTreeMap::new(),
        };
        spreads.add_headline_figures();
        spreads.add_unknown_rule_figures();
        let spread = spreads.out;
        Self {
            seeds: rows.iter().map(|r| r.seed).collect(),
            quick: summaries.iter().all(|s| s.quick),
            targets_met: targets_met(&rows),
            rows,
            spread,
        }
    }

    /// As pretty JSON.
    pub fn to_json(&self) -> String {
        // Plain data: cannot fail.
        serde_json::to_string_pretty(self).unwrap_or_default()
    }

    /// The per-seed rows and the spread as plain text.
    pub fn report(&self) -> String {
        let mut o = String::new();
        let _ = writeln!(
            o,
            "Seeds {} (a SYNTHETIC operator in simulation, not people){}",
            seed_list(&self.seeds),
            if self.quick { "; --quick runs" } else { "" }
        );
        let _ = writeln!(
            o,
            "  {:>6} {:>9} {:>9} {:>22} {:>22} {:>12}",
            "seed", "table 32", "online", "path error change", "time change", "in the loop"
        );
        for r in &self.rows {
            let last32 = r
                .table_accuracy
                .iter()
                .filter(|(k, _)| k.starts_with("32/"))
                .map(|(_, v)| *v)
                .next_back()
                .unwrap_or(f64::NAN);
            let range = |v: &[f64]| {
                let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
                let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
                format!("−{hi:.1}…−{lo:.1} %")
            };
            let _ = writeln!(
                o,
                "  {:>6} {:>8.1}% {:>8.1}% {:>22} {:>22} {:>11.1}%",
                r.seed,
                100.0 * last32,
                100.0 * r.online_accuracy,
                range(&r.path_error_reduction_pct),
                range(&r.time_reduction_pct),
                100.0 * r.in_loop_accuracy.iter().sum::<f64>()
                    / r.in_loop_accuracy.len().max(1) as f64
            );
        }
        let _ = writeln!(
            o,
            "\n  {:<32} {:>9} {:>9} {:>9} {:>9} {:>20}",
            "figure", "min", "max", "median", "mean", "95 % CI of the mean"
        );
        for (name, s) in &self.spread {
            let _ = writeln!(
                o,
                "  {:<32} {:>9.3} {:>9.3} {:>9.3} {:>9.3}   [{:.3}, {:.3}]",
                name, s.min, s.max, s.median, s.mean, s.mean_ci95[0], s.mean_ci95[1]
            );
        }
        let t = &self.targets_met;
        let _ = writeln!(
            o,
            "\n  subject × seed pairs: {} · error −40 % or better: {} · time −25 % or better: {} · both and fewer contacts: {} · error and time both lower: {}\n  runs where assistance lowered error and time for every subject: {} of {}",
            t.pairs, t.error, t.time, t.all, t.improved, t.runs_improved, self.rows.len()
        );
        o
    }
}

/// `a..b` for a contiguous list, else the list.
fn seed_list(seeds: &[u64]) -> String {
    match (seeds.first(), seeds.last()) {
        (Some(a), Some(b)) if seeds.windows(2).all(|w| w[1] == w[0] + 1) => format!("{a}..{b}"),
        _ => format!("{seeds:?}"),
    }
}
