//! The evidence behind docs/unknown.md's "what a longer horizon or a filler
//! model would buy" table: an ignored test that writes, for tuning seeds,
//! the statistics of every window (one per hop) of held-out known trials
//! (unassisted), of the deployed system's assisted trials and of the
//! other motions, under the deployed model and under a filler model (the
//! deployed training windows plus other-motion windows from seeds of their
//! own, as a fifth class). `scripts/unknown_scan.py` turns the file into
//! the table. Windows are scored offline (no scene context, no hysteresis).
//!
//! ```sh
//! INTENT_SCAN_OUT=/tmp/scan.csv INTENT_SCAN_SEEDS=0,1,2,3 \
//!   cargo test --release -p intent-sim --lib unknown_scan -- --ignored
//! python3 scripts/unknown_scan.py /tmp/scan.csv
//! ```

use std::io::Write;

use intent_core::decompose::decompose_planar;
use rand::seq::SliceRandom;
use rand::SeedableRng;

use super::assistance::{assist_trial, assist_trial_seed, Condition, Deployed};
use super::*;
use crate::assisted::IntentAssistance;
use crate::model::{train, TrainingWindow};
use crate::operator::OTHER;
use crate::other_motion::{other_trial_seed, run_other_trial, trial_plan, OtherKind};
use crate::pool::{mix, Pool, PURPOSE_TEST};
use crate::system::System;
use crate::trial::{NoAssistance, TrialResult};

/// Other-motion trials per kind and subject for the filler model, and the
/// seed offset that keeps them apart from the scanned ones.
const FILLER_TRIALS: usize = 6;
const FILLER_SEED_OFFSET: u64 = 7_000_000;
/// Filler training windows (as many as the deployed model has per class).
const FILLER_WINDOWS: usize = 500;

/// (parallel, orthogonal, label) per sample of a trial.
fn components(r: &TrialResult) -> (Vec<f64>, Vec<f64>, Vec<usize>) {
    let mut out = (Vec::new(), Vec::new(), Vec::new());
    for s in &r.trace.samples {
        let c = decompose_planar(s.velocity, s.reference);
        out.0.push(c.parallel);
        out.1.push(c.orthogonal);
        out.2.push(s.label);
    }
    out
}

/// The windows of `len` samples every `hop` from `from` on, and each one's
/// label (that of its last sample; 99 when the window straddles a change).
fn windows<'a>(
    p: &'a [f64],
    o: &'a [f64],
    l: &[usize],
    from: usize,
    len: usize,
    hop: usize,
) -> Vec<(&'a [f64], &'a [f64], usize)> {
    (from..)
        .step_by(hop)
        .take_while(|s| s + len <= l.len())
        .map(|s| {
            let last = l[s + len - 1];
            let label = if l[s..s + len].iter().all(|&x| x == last) {
                last
            } else {
                99
            };
            (&p[s..s + len], &o[s..s + len], label)
        })
        .collect()
}

/// Other-motion windows of every kind and subject with no assistance, on
/// seeds of their own.
fn filler_windows(config: &ExperimentConfig, len: usize, hop: usize) -> Vec<(Vec<f64>, Vec<f64>)> {
    let subjects = config.evaluated_subjects();
    let mut out = Vec::new();
    for (s, subject) in subjects.iter().enumerate() {
        for kind in OtherKind::ALL {
            for i in 0..FILLER_TRIALS {
                let seed = other_trial_seed(config.seed + FILLER_SEED_OFFSET, s, kind, i);
                let dt = config.trial.device.dt;
                let (plan, operator_seed) =
                    trial_plan(kind, &config.scene, subject, dt, seed).expect("plan");
                let r = run_other_trial(
                    &config.scene,
                    subject,
                    &plan,
                    &mut NoAssistance,
                    &config.trial,
                    operator_seed,
                )
                .expect("trial");
                let (p, o, l) = components(&r);
                let from = l.iter().position(|&x| x == OTHER).unwrap_or(l.len());
                for (wp, wo, label) in windows(&p, &o, &l, from, len, hop) {
                    if label == OTHER {
                        out.push((wp.to_vec(), wo.to_vec()));
                    }
                }
            }
        }
    }
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(mix(&[config.seed, 77]));
    out.shuffle(&mut rng);
    out.truncate(FILLER_WINDOWS);
    out
}

/// A five-class model: up to the deployed number of windows per class
/// from the deployed model's training trials (shuffled; the scanned
/// windows come from other trials), plus `other` as class 4.
fn filler_model(
    config: &ExperimentConfig,
    deployed: &crate::deploy::Deployed,
    other: &[(Vec<f64>, Vec<f64>)],
) -> IntentModel {
    let spec = config.deploy.window_spec();
    let len = spec.samples();
    let pools = [&deployed.unassisted, &deployed.assisted];
    let index = [
        deployed.unassisted.index(&spec).expect("index"),
        deployed.assisted.index(&spec).expect("index"),
    ];
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(mix(&[config.seed, 78]));
    let mut train_windows: Vec<TrainingWindow<'_>> = Vec::new();
    for (c, per_pool) in index[0].iter().zip(&index[1]).enumerate() {
        let mut list: Vec<(usize, usize, usize)> = [per_pool.0, per_pool.1]
            .iter()
            .enumerate()
            .flat_map(|(p, l)| l.iter().map(move |&(t, s)| (p, t, s)))
            .collect();
        list.shuffle(&mut rng);
        list.truncate(config.deploy.windows_per_class);
        train_windows.extend(list.into_iter().map(|(p, t, s)| {
            let trial = &pools[p].trials[t];
            TrainingWindow {
                parallel: &trial.parallel[s..s + len],
                orthogonal: &trial.orthogonal[s..s + len],
                label: c,
            }
        }));
    }
    train_windows.extend(other.iter().map(|(p, o)| TrainingWindow {
        parallel: p,
        orthogonal: o,
        label: OTHER,
    }));
    let names = ["following", "aligning", "avoiding", "stopping", "other"];
    train(
        &train_windows,
        &names,
        &config.deploy.train_settings(config.seed),
    )
    .expect("filler model")
}

/// One row per 100 Hz sample when `INTENT_SCAN_SAMPLES` names a file:
/// seed, group, trial, label, parallel and orthogonal velocity (m/s).
fn write_samples(
    out: &mut Option<impl Write>,
    head: (u64, &str, usize),
    (p, o, l): (&[f64], &[f64], &[usize]),
) {
    let Some(out) = out else { return };
    for ((p, o), l) in p.iter().zip(o).zip(l) {
        writeln!(out, "{},{},{},{l},{p},{o}", head.0, head.1, head.2).expect("write");
    }
}

/// One row per window: seed, group, trial, window, label, the deployed
/// model's 4 log-likelihoods and 4 posteriors, the filler model's 5
/// log-likelihoods, frames.
fn write_rows(
    out: &mut impl Write,
    head: (u64, &str, usize),
    w: &[(&[f64], &[f64], usize)],
    models: (&IntentModel, &IntentModel),
) {
    let pairs: Vec<(&[f64], &[f64])> = w.iter().map(|&(p, o, _)| (p, o)).collect();
    let deployed = models.0.classify_windows(&pairs).expect("scores");
    let filler = models.1.classify_windows(&pairs).expect("scores");
    for (k, ((d, f), win)) in deployed.iter().zip(&filler).zip(w).enumerate() {
        write!(out, "{},{},{},{k},{}", head.0, head.1, head.2, win.2).expect("write");
        for v in d
            .log_likelihoods
            .iter()
            .chain(&d.posteriors)
            .chain(&f.log_likelihoods)
        {
            write!(out, ",{v}").expect("write");
        }
        writeln!(out, ",{}", d.frames).expect("write");
    }
}

#[test]
#[ignore = "writes the scan of docs/unknown.md's horizon and filler table (minutes)"]
fn unknown_scan() {
    let path = std::env::var("INTENT_SCAN_OUT").unwrap_or_else(|_| "unknown_scan.csv".into());
    let seeds = scan_seeds();
    let mut out = std::io::BufWriter::new(std::fs::File::create(&path).expect("output"));
    let mut samples = std::env::var("INTENT_SCAN_SAMPLES")
        .ok()
        .map(|p| std::io::BufWriter::new(std::fs::File::create(p).expect("samples output")));
    for seed in seeds {
        scan_seed(seed, &mut out, &mut samples);
    }
}

/// The tuning seeds of `INTENT_SCAN_SEEDS` (comma-separated; 0–3 when
/// unset).
fn scan_seeds() -> Vec<u64> {
    let seeds: Vec<u64> = std::env::var("INTENT_SCAN_SEEDS")
        .unwrap_or_else(|_| "0,1,2,3".into())
        .split(',')
        .map(|s| s.trim().parse().expect("a tuning seed"))
        .collect();
    assert!(
        seeds.iter().all(|&s| s < 1000),
        "evaluation seeds are not for tuning"
    );
    seeds
}

/// Where and how one seed's trials are written.
struct Scan<'a, W: Write, S: Write> {
    out: &'a mut W,
    samples: &'a mut Option<S>,
    seed: u64,
    /// Window length and hop, samples.
    len: usize,
    hop: usize,
    /// The deployed model and the filler model.
    models: (&'a IntentModel, &'a IntentModel),
}

impl<W: Write, S: Write> Scan<'_, W, S> {
    /// Writes trial `trial` of `group`: its windows from sample `from` on,
    /// and its samples.
    fn trial(&mut self, group: &str, trial: usize, pol: (&[f64], &[f64], &[usize]), from: usize) {
        let head = (self.seed, group, trial);
        let (p, o, l) = pol;
        let w = windows(p, o, l, from, self.len, self.hop);
        write_rows(self.out, head, &w, self.models);
        write_samples(self.samples, head, pol);
    }
}

/// The scan of one tuning seed: held-out known trials, assisted trials and
/// other motions (module docs).
fn scan_seed(seed: u64, out: &mut impl Write, samples: &mut Option<impl Write>) {
    let mut config = ExperimentOptions {
        seed,
        ..Default::default()
    }
    .config()
    .expect("config");
    config.deploy.unknown = None;
    let env = config.pool_env();
    let deployed = crate::deploy::train_deployed(&config.deploy, &env, &|_| {}).expect("model");
    let spec = config.deploy.window_spec();
    let (len, hop) = (spec.samples(), config.deploy.train.recognizer.framing.hop());
    let filler = filler_model(&config, &deployed, &filler_windows(&config, len, hop));
    let model = &deployed.model;
    let mut scan = Scan {
        out,
        samples,
        seed,
        len,
        hop,
        models: (model, &filler),
    };
    let mut test = Pool::new(PURPOSE_TEST);
    test.simulate(&config.test_env(), 48, &|_| {})
        .expect("test trials");
    for (k, t) in test.trials.iter().enumerate() {
        scan.trial("test", k, (&t.parallel, &t.orthogonal, &t.labels), 0);
    }
    let system = System::from_model(model, Some(&config.scene)).expect("system");
    model
        .with_views(|views| {
            let d = Deployed {
                views,
                system: &system,
            };
            for s in 0..config.evaluated_subjects().len() {
                scan_assisted(&config, d, s, &mut scan);
                scan_other(&config, d, s, &mut scan);
            }
        })
        .expect("views");
}

/// Subject `s`'s first six assistance trials with the deployed system.
fn scan_assisted(
    config: &ExperimentConfig,
    d: Deployed<'_, '_>,
    s: usize,
    scan: &mut Scan<'_, impl Write, impl Write>,
) {
    for i in 0..6 {
        let seed_i = assist_trial_seed(scan.seed, s, i);
        let (run, _) =
            assist_trial(config, d, s, Condition::Assisted, seed_i, false).expect("assisted trial");
        let (p, o, l) = components(&run.result);
        scan.trial("assisted", s * 100 + i, (&p, &o, &l), 0);
    }
}

/// Subject `s`'s first three trials of every other motion with the
/// deployed system, from the motion's start on.
fn scan_other(
    config: &ExperimentConfig,
    d: Deployed<'_, '_>,
    s: usize,
    scan: &mut Scan<'_, impl Write, impl Write>,
) {
    let subject = &config.evaluated_subjects()[s];
    for (k, kind) in OtherKind::ALL.iter().enumerate() {
        for i in 0..3 {
            let ts = other_trial_seed(scan.seed, s, *kind, i);
            let dt = config.trial.device.dt;
            let (plan, operator_seed) =
                trial_plan(*kind, &config.scene, subject, dt, ts).expect("plan");
            let mut a = IntentAssistance::new(d.views, d.system.clone(), &config.scene).expect("a");
            let r = run_other_trial(
                &config.scene,
                subject,
                &plan,
                &mut a,
                &config.trial,
                operator_seed,
            )
            .expect("other trial");
            let (p, o, l) = components(&r);
            let from = l.iter().position(|&x| x == OTHER).unwrap_or(l.len());
            scan.trial(kind.name(), s * 100 + k * 10 + i, (&p, &o, &l), from);
        }
    }
}
