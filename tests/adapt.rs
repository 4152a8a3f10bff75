//! Adapting a model to one person (`intent adapt`): the core's expected
//! emission counts against brute-force enumeration of every state path of
//! tiny models, the MAP estimate's limits (τ → 0: the data's own
//! frequencies; τ = ∞ or no evidence: the prior bit for bit; never a zero
//! probability), the model-level adaptation (valid, deterministic, classes
//! without windows untouched, a weak class not erased by the unlabelled
//! soft EM), the command line on a simulated log and a CSV with interval
//! labels, and the experiment of docs/recordings.md "Adapting to a person".
//!
//! The brute-force references are written independently of the crate
//! (enumeration of N^T paths with `rand`'s StdRng models).

// The references are written in the textbook's index notation on purpose.
#![allow(clippy::needless_range_loop)]

use std::path::{Path, PathBuf};

use intent::core::hmm::*;
use intent::core::Error;
use intent::labels::LabelSource;
use intent::recordings::adapt::{
    adapt_on_recordings, adaptation_gain, person_windows, GainOptions,
};
use intent::recordings::cv::evaluate_model;
use intent::recordings::{Input, WalkOptions};
use intent::sim::adapt::{adapt, AdaptSettings, AdaptWindow, DEFAULT_PRIOR_WEIGHT};
use intent::sim::builtin;
use intent::sim::model::IntentModel;
use intent::sim::operator::{Subject, CLASS_NAMES};
use intent::sim::record;
use intent::sim::scene::Scene;
use intent::sim::to_log;
use intent::sim::trial::{run_trial, NoAssistance, TrialConfig, TrialResult};
use proptest::prelude::*;
use rand::rngs::StdRng;
use rand::Rng;

use crate::cli::{code, intent, stderr, stdout};
use crate::util::rng;

// --- tiny models and the brute-force reference ------------------------------

/// An owned model in the crate's layout.
#[derive(Clone, Debug)]
struct Tiny {
    n: usize,
    ms: Vec<usize>,
    start: Vec<f64>,
    trans: Vec<f64>,
    emis: Vec<f64>,
}

impl Tiny {
    fn view(&self) -> HmmView<'_> {
        HmmView::new(
            Shape::new(self.n, &self.ms).unwrap(),
            &self.start,
            &self.trans,
            &self.emis,
        )
        .unwrap()
    }
    fn s(&self) -> usize {
        self.ms.len()
    }
    fn offset(&self, s: usize) -> usize {
        self.n * self.ms[..s].iter().sum::<usize>()
    }
    fn b(&self, s: usize, j: usize, k: usize) -> f64 {
        self.emis[self.offset(s) + j * self.ms[s] + k]
    }
    fn emit(&self, j: usize, tuple: &[u16]) -> f64 {
        (0..self.s())
            .map(|s| self.b(s, j, tuple[s] as usize))
            .product()
    }
}

fn random_row(r: &mut StdRng, len: usize, allowed: impl Fn(usize) -> bool) -> Vec<f64> {
    let mut row: Vec<f64> = (0..len)
        .map(|k| {
            if allowed(k) {
                r.random_range(0.05..1.0)
            } else {
                0.0
            }
        })
        .collect();
    let sum: f64 = row.iter().sum();
    row.iter_mut().for_each(|x| *x /= sum);
    row
}

fn tiny_model(r: &mut StdRng, n: usize, ms: &[usize], left_right: bool) -> Tiny {
    let allows = |i: usize, j: usize| !left_right || (j >= i && j - i <= 1);
    let start = if left_right {
        (0..n).map(|i| if i == 0 { 1.0 } else { 0.0 }).collect()
    } else {
        random_row(r, n, |_| true)
    };
    let mut trans = Vec::new();
    for i in 0..n {
        trans.extend(random_row(r, n, |j| allows(i, j)));
    }
    let mut emis = Vec::new();
    for &m in ms {
        for _ in 0..n {
            emis.extend(random_row(r, m, |_| true));
        }
    }
    Tiny {
        n,
        ms: ms.to_vec(),
        start,
        trans,
        emis,
    }
}

fn random_symbols(r: &mut StdRng, t: usize, ms: &[usize]) -> Vec<u16> {
    (0..t)
        .flat_map(|_| {
            ms.iter()
                .map(|&m| r.random_range(0..m) as u16)
                .collect::<Vec<_>>()
        })
        .collect()
}

/// The expected emission counts of `obs` under `model`, weight `w`, by
/// enumerating every state path: n^s_jk = w Σ_paths P(path | O)
/// · #{t : path_t = j, O_t^s = k}.
fn brute_counts(model: &Tiny, obs: &[u16], w: f64) -> Vec<f64> {
    let s = model.s();
    let t = obs.len() / s;
    let n = model.n;
    let mut joint = Vec::new();
    for code in 0..n.pow(t as u32) {
        let path: Vec<usize> = (0..t).map(|k| (code / n.pow(k as u32)) % n).collect();
        let mut p = model.start[path[0]] * model.emit(path[0], &obs[..s]);
        for k in 1..t {
            p *= model.trans[path[k - 1] * n + path[k]]
                * model.emit(path[k], &obs[k * s..(k + 1) * s]);
        }
        joint.push((path, p));
    }
    let total: f64 = joint.iter().map(|(_, p)| p).sum();
    let mut counts = vec![0.0; model.emis.len()];
    for (path, p) in &joint {
        for k in 0..t {
            for st in 0..s {
                let sym = obs[k * s + st] as usize;
                counts[model.offset(st) + path[k] * model.ms[st] + sym] += w * p / total;
            }
        }
    }
    counts
}

fn counts_of(model: &Tiny, windows: &[(Vec<u16>, f64)]) -> Vec<f64> {
    let mut counts = vec![0.0; model.emis.len()];
    let t_max = windows
        .iter()
        .map(|(o, _)| o.len() / model.s())
        .max()
        .unwrap();
    let mut work = vec![0.0; emission_counts_workspace_len(model.n, t_max)];
    for (obs, w) in windows {
        let window = Window::new(obs, model.s()).unwrap();
        let ll =
            accumulate_emission_counts(&model.view(), &window, *w, &mut work, &mut counts).unwrap();
        assert!(ll.is_finite());
    }
    counts
}

/// Counts against the enumeration agree to this absolute error: sums of
/// at most 3^4 products of O(1) factors, a few dozen roundings.
const BRUTE_ABS: f64 = 1e-12;

#[test]
fn adapt_expected_counts_equal_brute_force_enumeration() {
    let mut r = rng(7101);
    for (n, ms, t, left_right) in [
        (2usize, vec![3usize, 3], 3usize, false),
        (3, vec![3, 3], 4, true),
        (3, vec![3, 2], 4, false),
        (1, vec![3], 4, true),
    ] {
        let model = tiny_model(&mut r, n, &ms, left_right);
        let windows: Vec<(Vec<u16>, f64)> = (0..4)
            .map(|_| (random_symbols(&mut r, t, &ms), r.random_range(0.0..2.0)))
            .collect();
        let got = counts_of(&model, &windows);
        let mut want = vec![0.0; model.emis.len()];
        for (obs, w) in &windows {
            for (a, b) in want.iter_mut().zip(brute_counts(&model, obs, *w)) {
                *a += b;
            }
        }
        for (k, (g, w)) in got.iter().zip(&want).enumerate() {
            assert!(
                (g - w).abs() < BRUTE_ABS,
                "n {n} ms {ms:?} entry {k}: {g} vs {w}"
            );
        }
        // N_j is the same for every stream: Σ_t γ_t(j), weighted.
        for j in 0..n {
            let occupancy: Vec<f64> = (0..ms.len())
                .map(|s| {
                    let o = model.offset(s) + j * ms[s];
                    got[o..o + ms[s]].iter().sum()
                })
                .collect();
            for o in &occupancy {
                assert!((o - occupancy[0]).abs() < BRUTE_ABS);
            }
        }
    }
}

/// τ → 0 on data covering every symbol of every state: the estimate is the
/// data's own n_jk / N_j, with n from the enumeration.
#[test]
fn adapt_map_tends_to_the_data_frequencies_as_tau_goes_to_zero() {
    let mut r = rng(7102);
    let ms = [3usize, 3];
    let model = tiny_model(&mut r, 2, &ms, false);
    // Every symbol pair at every position over the windows, so every
    // state sees every symbol of both streams with positive weight.
    let mut windows = Vec::new();
    for a in 0..3u16 {
        for b in 0..3u16 {
            windows.push((vec![a, b, (a + 1) % 3, (b + 2) % 3, b, a], 1.0));
        }
    }
    let mut want = vec![0.0; model.emis.len()];
    for (obs, w) in &windows {
        for (a, b) in want.iter_mut().zip(brute_counts(&model, obs, *w)) {
            *a += b;
        }
    }
    let counts = counts_of(&model, &windows);
    for tau in [1e-12, 1e-9] {
        let mut out = vec![0.0; model.emis.len()];
        map_emissions(&model.view(), &counts, tau, &mut out).unwrap();
        for s in 0..2 {
            for j in 0..2 {
                let o = model.offset(s) + j * 3;
                let total: f64 = want[o..o + 3].iter().sum();
                assert!(total > 1.0, "state {j} has evidence");
                for k in 0..3 {
                    let ml = want[o + k] / total;
                    assert!(want[o + k] > 0.0);
                    // The prior's share is τ/(τ + N) < 1e-9.
                    assert!(
                        (out[o + k] - ml).abs() < 1e-9,
                        "τ {tau} s {s} j {j} k {k}: {} vs {ml}",
                        out[o + k]
                    );
                }
            }
        }
    }
    // And at τ = N_j the estimate is halfway between prior and data.
    let o = model.offset(1) + 3;
    let occupancy: f64 = counts[o..o + 3].iter().sum();
    let mut out = vec![0.0; model.emis.len()];
    map_emissions(&model.view(), &counts, occupancy, &mut out).unwrap();
    for k in 0..3 {
        let half = 0.5 * (model.emis[o + k] + counts[o + k] / occupancy);
        assert!((out[o + k] - half).abs() < 1e-12);
    }
}

#[test]
fn adapt_map_without_evidence_or_with_infinite_tau_is_the_prior_bit_for_bit() {
    let mut r = rng(7103);
    let ms = [4usize, 3];
    let model = tiny_model(&mut r, 3, &ms, true);
    // Left-right from state 0: a window of two frames never reaches state 2.
    let windows = vec![(random_symbols(&mut r, 2, &ms), 1.0)];
    let counts = counts_of(&model, &windows);
    let mut out = vec![0.0; model.emis.len()];
    // A τ for which (τ·b + 0) / (τ + 0) is not b for some entry of state
    // 2's rows: only a copy gives the prior back.
    let rows: Vec<f64> = (0..2)
        .flat_map(|s| {
            let o = model.offset(s) + 2 * ms[s];
            model.emis[o..o + ms[s]].to_vec()
        })
        .collect();
    let tau = (1..1000)
        .map(|k| 0.1 * f64::from(k))
        .find(|&t| rows.iter().any(|&b| (t * b) / t != b))
        .expect("a τ that rounds");
    map_emissions(&model.view(), &counts, tau, &mut out).unwrap();
    for s in 0..2 {
        let o = model.offset(s) + 2 * ms[s];
        assert_eq!(&out[o..o + ms[s]], &model.emis[o..o + ms[s]], "stream {s}");
        let o = model.offset(s);
        assert_ne!(&out[o..o + ms[s]], &model.emis[o..o + ms[s]]);
    }
    map_emissions(&model.view(), &counts, f64::INFINITY, &mut out).unwrap();
    assert_eq!(out, model.emis);
    map_emissions(&model.view(), &vec![0.0; counts.len()], 1e-12, &mut out).unwrap();
    assert_eq!(out, model.emis);
}

/// (τ·b + 0) / (τ + N) underflows for b = 1e-300, τ = 1e-12, N = 1e12:
/// the entry stays the smallest positive double, not zero.
#[test]
fn adapt_map_keeps_an_underflowing_entry_positive() {
    let ms = [2usize];
    let shape = Shape::new(1, &ms).unwrap();
    let emis = [1e-300, 1.0 - 1e-300];
    let prior = HmmView::new(shape, &[1.0], &[1.0], &emis).unwrap();
    let mut out = [0.0; 2];
    map_emissions(&prior, &[0.0, 1e12], 1e-12, &mut out).unwrap();
    assert_eq!(
        (1e-12 * 1e-300) / (1e-12 + 1e12),
        0.0,
        "the quotient underflows"
    );
    assert_eq!(out[0], f64::from_bits(1));
    assert_eq!(out[1], 1.0);
}

#[test]
fn adapt_core_routines_refuse_bad_inputs() {
    let mut r = rng(7104);
    let ms = [3usize];
    let model = tiny_model(&mut r, 2, &ms, false);
    let view = model.view();
    let obs = [0u16, 1, 2];
    let w = Window::new(&obs, 1).unwrap();
    let mut work = vec![0.0; emission_counts_workspace_len(2, 3)];
    let mut counts = vec![0.0; 6];
    for bad in [-1.0, f64::NAN, f64::INFINITY] {
        assert!(matches!(
            accumulate_emission_counts(&view, &w, bad, &mut work, &mut counts),
            Err(Error::OutOfRange { .. })
        ));
    }
    assert!(matches!(
        accumulate_emission_counts(&view, &w, 1.0, &mut work, &mut counts[..5]),
        Err(Error::LengthMismatch { .. })
    ));
    assert!(matches!(
        accumulate_emission_counts(&view, &w, 1.0, &mut work[..5], &mut counts),
        Err(Error::BufferTooSmall { .. })
    ));
    let beyond = [3u16];
    assert!(matches!(
        accumulate_emission_counts(
            &view,
            &Window::new(&beyond, 1).unwrap(),
            1.0,
            &mut work,
            &mut counts
        ),
        Err(Error::SymbolOutOfRange { .. })
    ));
    assert_eq!(counts, vec![0.0; 6], "nothing added on an error");
    let mut out = vec![0.0; 6];
    for tau in [0.0, -1.0, f64::NAN, f64::NEG_INFINITY] {
        assert!(matches!(
            map_emissions(&view, &counts, tau, &mut out),
            Err(Error::OutOfRange { .. })
        ));
    }
    let mut bad = counts.clone();
    bad[2] = -1.0;
    assert!(matches!(
        map_emissions(&view, &bad, 1.0, &mut out),
        Err(Error::OutOfRange { .. })
    ));
    bad[2] = f64::NAN;
    assert!(matches!(
        map_emissions(&view, &bad, 1.0, &mut out),
        Err(Error::NonFinite { index: 2, .. })
    ));
    assert!(matches!(
        map_emissions(&view, &counts, 1.0, &mut out[..5]),
        Err(Error::LengthMismatch { .. })
    ));
    // An impossible window adds nothing and says so.
    let zero = Tiny {
        emis: vec![1.0, 0.0, 0.0, 1.0, 0.0, 0.0],
        ..model.clone()
    };
    let obs = [2u16];
    let ll = accumulate_emission_counts(
        &zero.view(),
        &Window::new(&obs, 1).unwrap(),
        1.0,
        &mut work,
        &mut counts,
    )
    .unwrap();
    assert_eq!(ll, f64::NEG_INFINITY);
    assert_eq!(counts, vec![0.0; 6]);
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// Arbitrary small models (1–3 states, 1–2 streams of 2–3 symbols,
    /// windows of 1–4 frames, either topology): the counts are the
    /// enumeration's.
    #[test]
    fn adapt_expected_counts_equal_brute_force_for_small_models(
        seed in any::<u64>(),
        n in 1usize..4,
        streams in 1usize..3,
        t in 1usize..5,
        left_right in any::<bool>(),
        weight in 0.0f64..3.0,
    ) {
        let mut r = rng(seed);
        let ms: Vec<usize> = (0..streams).map(|_| r.random_range(2..4)).collect();
        let model = tiny_model(&mut r, n, &ms, left_right);
        let obs = random_symbols(&mut r, t, &ms);
        let got = counts_of(&model, &[(obs.clone(), weight)]);
        let want = brute_counts(&model, &obs, weight);
        for (g, w) in got.iter().zip(&want) {
            prop_assert!((g - w).abs() < BRUTE_ABS, "{g} vs {w}");
        }
        // Σ n = weight · T for every stream.
        for s in 0..streams {
            let o = model.offset(s);
            let total: f64 = got[o..o + n * ms[s]].iter().sum();
            prop_assert!((total - weight * t as f64).abs() < 1e-12);
        }
    }

    /// For every finite τ > 0, however small or large, and any counts, no
    /// emission probability the prior allows becomes zero, and rows stay
    /// distributions.
    #[test]
    fn adapt_map_never_makes_an_emission_probability_zero(
        seed in any::<u64>(),
        log_tau in -12.0f64..12.0,
        log_count in -12.0f64..12.0,
        tiny_entry in any::<bool>(),
    ) {
        let mut r = rng(seed);
        let ms = [5usize, 4];
        let mut model = tiny_model(&mut r, 3, &ms, true);
        if tiny_entry {
            // A prior entry near the bottom of the doubles' range.
            model.emis[0] = 1e-300;
            model.emis[1] = 1.0 - model.emis[2..5].iter().sum::<f64>() - 1e-300;
        }
        let tau = 10f64.powf(log_tau);
        let scale = 10f64.powf(log_count);
        let counts: Vec<f64> = (0..model.emis.len())
            .map(|_| if r.random_bool(0.5) { 0.0 } else { scale * r.random::<f64>() })
            .collect();
        let mut out = vec![0.0; model.emis.len()];
        map_emissions(&model.view(), &counts, tau, &mut out).unwrap();
        for (k, (&o, &b)) in out.iter().zip(&model.emis).enumerate() {
            prop_assert!(o > 0.0 && b > 0.0, "entry {k}: {o} (prior {b}, τ {tau})");
        }
        let shape = Shape::new(3, &ms).unwrap();
        prop_assert!(HmmView::new(shape, &model.start, &model.trans, &out).is_ok());
    }
}

// --- the model: adaptation of a trained model --------------------------------

/// Tuning seeds only (0–19): the trials these tests simulate.
fn trial(subject: &Subject, seed: u64) -> TrialResult {
    run_trial(
        &Scene::paper_default(),
        subject,
        &mut NoAssistance,
        &TrialConfig::default(),
        seed,
    )
    .unwrap()
}

/// `trial` as the MCAP log `intent sim` writes (labels, scene and task
/// channels), at `dir/name`.
fn write_log(dir: &Path, name: &str, r: &TrialResult) -> PathBuf {
    let scene = Scene::paper_default();
    let log = to_log::trial_log(&scene, &r.trace, None, 10).unwrap();
    let task = to_log::task_samples(&r.trace);
    let path = dir.join(name);
    record::write_trial_file_with_task(&path, &log, &task).unwrap();
    path
}

fn log_input(path: &Path) -> Input {
    Input {
        path: path.to_path_buf(),
        labels: LabelSource::Log,
        scene: None,
    }
}

/// The labelled windows of a paper subject's trials (tuning seeds).
fn labelled_windows(model: &IntentModel, seeds: &[u64]) -> Vec<AdaptWindow> {
    let dir = tempfile::tempdir().unwrap();
    let subject = &Subject::paper_subjects()[1];
    let inputs: Vec<Input> = seeds
        .iter()
        .map(|&s| {
            log_input(&write_log(
                dir.path(),
                &format!("t{s}.mcap"),
                &trial(subject, s),
            ))
        })
        .collect();
    person_windows(model, &inputs, &WalkOptions::default(), false, &mut |_| {})
        .unwrap()
        .into_iter()
        .flatten()
        .collect()
}

#[test]
fn adapt_without_windows_or_with_infinite_tau_returns_the_model_bit_for_bit() {
    let model = builtin::builtin_model().unwrap();
    let windows = labelled_windows(&model, &[3]);
    assert!(!windows.is_empty());
    let none = adapt(&model, &[], &AdaptSettings::default()).unwrap();
    assert!(none.1.is_none());
    assert_eq!(none.0.to_json(), model.to_json());
    assert_eq!(none.0, model);
    let infinite = AdaptSettings {
        prior_weight: f64::INFINITY,
        ..AdaptSettings::default()
    };
    let (same, record) = adapt(&model, &windows, &infinite).unwrap();
    assert!(record.is_none());
    assert_eq!(same.to_json(), model.to_json());
    // The built-in model's file is exactly what saving it writes.
    assert_eq!(
        same.to_json(),
        std::fs::read_to_string(
            Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("crates/intent-system/data/builtin_model.json")
        )
        .unwrap()
    );
}

#[test]
fn adapt_labelled_is_valid_deterministic_and_moves_only_the_emissions() {
    let model = builtin::builtin_model().unwrap();
    let windows = labelled_windows(&model, &[3, 4]);
    let settings = AdaptSettings::default();
    let (a, record) = adapt(&model, &windows, &settings).unwrap();
    let (b, _) = adapt(&model, &windows, &settings).unwrap();
    assert_eq!(a.to_json(), b.to_json(), "two runs, bit for bit");
    a.validate().unwrap();
    let back = IntentModel::from_json(&a.to_json()).unwrap();
    assert_eq!(back, a);
    let record = record.unwrap();
    assert_eq!(a.adaptations, vec![record.clone()]);
    assert_eq!(record.prior_weight, DEFAULT_PRIOR_WEIGHT);
    assert_eq!(record.labelled_windows, windows.len());
    assert_eq!(record.unlabelled_windows, 0);
    for (c, h) in a.hmms.iter().enumerate() {
        let n = windows.iter().filter(|w| w.label == Some(c)).count();
        assert_eq!(record.windows_per_class[c], n as f64);
        assert_eq!(
            record.frames_per_class[c],
            (n * model.recognizer.window) as f64
        );
        assert!(n > 0, "{}: the trials hold every class", CLASS_NAMES[c]);
        assert_ne!(h.emission, model.hmms[c].emission);
        assert!(h.emission.iter().all(|&p| p > 0.0));
        let p = &model.hmms[c];
        assert_eq!(
            (&h.start, &h.transition, h.n_states, &h.n_symbols),
            (&p.start, &p.transition, p.n_states, &p.n_symbols)
        );
    }
    let strip = |m: &IntentModel| IntentModel {
        hmms: Vec::new(),
        adaptations: Vec::new(),
        ..m.clone()
    };
    assert_eq!(strip(&a), strip(&model), "everything but the emissions");
    // A second adaptation stacks a second record.
    let (twice, _) = adapt(&a, &windows[..10], &settings).unwrap();
    assert_eq!(twice.adaptations.len(), 2);
}

#[test]
fn adapt_class_without_windows_keeps_its_population_emissions_bit_for_bit() {
    let model = builtin::builtin_model().unwrap();
    let windows: Vec<AdaptWindow> = labelled_windows(&model, &[3])
        .into_iter()
        .filter(|w| w.label != Some(2))
        .collect();
    let (a, record) = adapt(&model, &windows, &AdaptSettings::default()).unwrap();
    assert_eq!(record.unwrap().windows_per_class[2], 0.0);
    assert_eq!(a.hmms[2], model.hmms[2]);
    assert_ne!(a.hmms[0], model.hmms[0]);
}

#[test]
fn adapt_refuses_bad_settings_and_labels() {
    let model = builtin::builtin_model().unwrap();
    let windows = labelled_windows(&model, &[3]);
    for tau in [0.0, -1.0, f64::NAN] {
        let s = AdaptSettings {
            prior_weight: tau,
            ..AdaptSettings::default()
        };
        let e = adapt(&model, &windows, &s).unwrap_err().to_string();
        assert!(e.contains("prior weight"), "{e}");
    }
    let bad = [AdaptWindow {
        symbols: windows[0].symbols.clone(),
        label: Some(4),
    }];
    let e = adapt(&model, &bad, &AdaptSettings::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("window 0: label 4"), "{e}");
    let bad = [AdaptWindow {
        symbols: vec![40, 0, 1, 1],
        label: None,
    }];
    let e = adapt(&model, &bad, &AdaptSettings::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("window 0"), "{e}");
}

#[test]
fn adapt_model_files_without_the_record_load_and_a_bad_record_is_refused() {
    let model = builtin::builtin_model().unwrap();
    assert!(model.adaptations.is_empty());
    assert!(!model.to_json().contains("adaptations"));
    let windows = labelled_windows(&model, &[3]);
    let (a, _) = adapt(&model, &windows, &AdaptSettings::default()).unwrap();
    let mut v: serde_json::Value = serde_json::from_str(&a.to_json()).unwrap();
    v["adaptations"][0]["prior_weight"] = serde_json::json!(-2.0);
    let e = IntentModel::from_json(&v.to_string())
        .unwrap_err()
        .to_string();
    assert!(e.contains("adaptations[0].prior_weight"), "{e}");
    v["adaptations"][0]["prior_weight"] = serde_json::json!(20.0);
    v["adaptations"][0]["windows_per_class"] = serde_json::json!([1.0]);
    let e = IntentModel::from_json(&v.to_string())
        .unwrap_err()
        .to_string();
    assert!(e.contains("adaptations[0].windows_per_class"), "{e}");
}

/// The unlabelled soft EM does not erase a weak class: with a prior so
/// small that no window's argmax is the class (hard self-labelling would
/// give it nothing, and its windows to the others), it still gets its
/// posterior share of every window, exactly; its prior is untouched; and
/// its emissions move, by no more than its evidence allows:
/// |b̂ − b| ≤ F / (τ + F), F its expected frames.
#[test]
fn adapt_unlabelled_soft_em_gives_a_weak_class_its_posterior_share() {
    let mut model = builtin::builtin_model().unwrap();
    let weak = 1; // aligning, the class most often taken for another
    let p = 1e-5;
    let rest: f64 = (0..4).filter(|&c| c != weak).map(|c| model.priors[c]).sum();
    for c in 0..4 {
        model.priors[c] = if c == weak {
            p
        } else {
            model.priors[c] * (1.0 - p) / rest
        };
    }
    let windows: Vec<AdaptWindow> = labelled_windows(&model, &[3, 4])
        .into_iter()
        .map(|w| AdaptWindow { label: None, ..w })
        .collect();
    // The posteriors under the model, independently of the adaptation.
    let (mut share, mut argmax) = (0.0, 0);
    model
        .with_views(|rm| {
            let classifier = rm.classifier();
            let mut work = vec![0.0; classifier.workspace_len()];
            let (mut lls, mut posts) = (vec![0.0; 4], vec![0.0; 4]);
            for w in &windows {
                let window = Window::new(&w.symbols, 2).unwrap();
                let best = classifier
                    .classify(&window, &mut work, &mut lls, &mut posts)
                    .unwrap();
                share += posts[weak];
                argmax += usize::from(best == Some(weak));
            }
        })
        .unwrap();
    assert_eq!(argmax, 0, "the argmax never picks the weak class");
    assert!(share > 0.05, "yet it has posterior mass: {share}");
    let tau = 5.0;
    let settings = AdaptSettings {
        prior_weight: tau,
        ..AdaptSettings::default()
    };
    let (adapted, record) = adapt(&model, &windows, &settings).unwrap();
    let record = record.unwrap();
    assert_eq!(record.unlabelled_windows, windows.len());
    assert!(
        (record.windows_per_class[weak] - share).abs() < 1e-9 * share.max(1.0),
        "{} vs {share}",
        record.windows_per_class[weak]
    );
    let total: f64 = record.windows_per_class.iter().sum();
    assert!((total - windows.len() as f64).abs() < 1e-9, "{total}");
    assert_eq!(adapted.priors, model.priors, "priors untouched");
    let frames = record.frames_per_class[weak];
    let bound = frames / (tau + frames);
    let change = adapted.hmms[weak]
        .emission
        .iter()
        .zip(&model.hmms[weak].emission)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(change > 0.0, "its emissions move");
    assert!(change <= bound, "change {change} beyond {bound}");
}

// --- the command line --------------------------------------------------------

/// The built-in model as a model file.
fn model_file(dir: &Path) -> PathBuf {
    let path = dir.join("model.json");
    std::fs::copy(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("crates/intent-system/data/builtin_model.json"),
        &path,
    )
    .unwrap();
    path
}

/// `r` as a CSV recording (t, x, y in s and m) with an interval file of
/// its labels: `dir/name.csv`, `dir/labels/name.csv`.
fn write_csv(dir: &Path, name: &str, r: &TrialResult) -> PathBuf {
    let csv = dir.join(format!("{name}.csv"));
    let mut text = String::from("t,x,y\n");
    let t0 = r.trace.samples[0].t;
    for s in &r.trace.samples {
        text.push_str(&format!("{},{},{}\n", s.t - t0, s.position.x, s.position.y));
    }
    std::fs::write(&csv, text).unwrap();
    let labels: Vec<Option<u8>> = r
        .trace
        .samples
        .iter()
        .map(|s| Some(s.label as u8))
        .collect();
    let classes: Vec<String> = CLASS_NAMES.iter().map(|c| c.to_string()).collect();
    std::fs::create_dir_all(dir.join("labels")).unwrap();
    std::fs::write(
        dir.join("labels").join(format!("{name}.csv")),
        intent::labels::intervals::runs_as_intervals(&labels, 100.0, &classes),
    )
    .unwrap();
    csv
}

#[test]
fn adapt_cli_on_a_simulated_log_and_a_csv_with_interval_labels() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let model = model_file(d);
    let m = model.to_str().unwrap();
    let log = d.join("t.mcap");
    let o = intent(&[
        "sim",
        "--assist",
        "off",
        "--seed",
        "3",
        "--out",
        log.to_str().unwrap(),
    ]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let l = log.to_str().unwrap();
    let out = |name: &str| d.join(name).to_str().unwrap().to_string();

    // A simulated log with its own labels.
    let o = intent(&["adapt", "--model", m, l, "--out", &out("a.json")]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    assert!(
        stdout(&o).contains("labelled: each for its class"),
        "{}",
        stdout(&o)
    );
    let a = IntentModel::load(&d.join("a.json")).unwrap();
    assert_eq!(a.adaptations.len(), 1);
    assert!(a.adaptations[0].labelled_windows > 0 && a.adaptations[0].unlabelled_windows == 0);
    assert_eq!(a.adaptations[0].prior_weight, DEFAULT_PRIOR_WEIGHT);
    let o = intent(&["adapt", "--model", m, l, "--out", &out("b.json")]);
    assert_eq!(code(&o), 0);
    assert_eq!(
        std::fs::read(d.join("a.json")).unwrap(),
        std::fs::read(d.join("b.json")).unwrap(),
        "two runs, bit for bit"
    );
    // τ = ∞: the model file as it was, bit for bit.
    let o = intent(&[
        "adapt",
        "--model",
        m,
        l,
        "--prior-weight",
        "inf",
        "--out",
        &out("same.json"),
    ]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    assert_eq!(
        std::fs::read(&model).unwrap(),
        std::fs::read(d.join("same.json")).unwrap()
    );
    // Unlabelled: the log's labels are ignored; more iterations.
    let o = intent(&[
        "adapt",
        "--model",
        m,
        l,
        "--unlabelled",
        "--adapt-iterations",
        "2",
        "--out",
        &out("u.json"),
    ]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let u = IntentModel::load(&d.join("u.json")).unwrap();
    assert_eq!(u.adaptations[0].labelled_windows, 0);
    assert_eq!(u.adaptations[0].iterations, 2);
    assert!(u.adaptations[0].unlabelled_windows >= a.adaptations[0].labelled_windows);

    // A CSV with interval labels and a scene file.
    let r = trial(&Subject::paper_subjects()[2], 4);
    let csv = write_csv(d, "trial", &r);
    let scene = d.join("scene.json");
    std::fs::write(
        &scene,
        Scene::paper_default().to_json_string(intent::sim::scene::Units::Metres),
    )
    .unwrap();
    let labels = d.join("labels/{stem}.csv");
    let c = csv.to_str().unwrap();
    let o = intent(&[
        "adapt",
        "--model",
        m,
        c,
        "--labels",
        labels.to_str().unwrap(),
        "--scene",
        scene.to_str().unwrap(),
        "--out",
        &out("c.json"),
    ]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let c_model = IntentModel::load(&d.join("c.json")).unwrap();
    assert!(c_model.adaptations[0].labelled_windows > 0);
    // The glob form, for shells that do not expand it.
    let pattern = d.join("*.csv");
    let o = intent(&[
        "adapt",
        "--model",
        m,
        pattern.to_str().unwrap(),
        "--labels",
        labels.to_str().unwrap(),
        "--scene",
        scene.to_str().unwrap(),
        "--out",
        &out("g.json"),
    ]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    assert_eq!(
        std::fs::read(d.join("c.json")).unwrap(),
        std::fs::read(d.join("g.json")).unwrap()
    );

    // A CSV without labels needs --unlabelled; without a scene it warns.
    let o = intent(&["adapt", "--model", m, c, "--out", &out("x.json")]);
    assert_eq!(code(&o), 1);
    assert!(stderr(&o).contains("--unlabelled"), "{}", stderr(&o));
    assert!(!d.join("x.json").exists());
    let o = intent(&[
        "adapt",
        "--model",
        m,
        c,
        "--unlabelled",
        "--out",
        &out("x.json"),
    ]);
    assert_eq!(code(&o), 3, "{}", stderr(&o));
    assert!(stderr(&o).contains("no scene"), "{}", stderr(&o));
    IntentModel::load(&d.join("x.json")).unwrap();

    // Bad settings and outputs: exit 1, nothing written; usage: exit 2.
    for bad in ["0", "-1", "nan"] {
        let flag = format!("--prior-weight={bad}");
        let o = intent(&["adapt", "--model", m, l, &flag, "--out", &out("y.json")]);
        assert_eq!(code(&o), 1, "{bad}: {}", stderr(&o));
        assert!(stderr(&o).contains("--prior-weight"), "{}", stderr(&o));
    }
    let o = intent(&["adapt", "--model", m, l, "--out", m]);
    assert_eq!(code(&o), 1);
    assert!(
        stderr(&o).contains("the output is the input file"),
        "{}",
        stderr(&o)
    );
    assert!(!d.join("y.json").exists());
    let o = intent(&[
        "adapt",
        "--model",
        m,
        l,
        "--unlabelled",
        "--label-from-scene",
        "--out",
        &out("y.json"),
    ]);
    assert_eq!(code(&o), 2);
    let o = intent(&["adapt", "--model", m, "--out", &out("y.json")]);
    assert_eq!(code(&o), 2);
    assert_eq!(
        std::fs::read(&model).unwrap(),
        std::fs::read(d.join("same.json")).unwrap()
    );
}

// --- the experiment ------------------------------------------------------------

/// Three new simulated people (a population draw), three trials each: the
/// experiment's folds, gains and JSON keys; a person with too few trials
/// is left out with a warning.
#[test]
fn adapt_gain_experiment_on_simulated_people() {
    let dir = tempfile::tempdir().unwrap();
    let people = Subject::population(12, 4);
    let mut inputs = Vec::new();
    let mut groups = Vec::new();
    for (i, person) in people.iter().enumerate() {
        let trials = if i == 3 { 2 } else { 3 };
        for s in 0..trials {
            let name = format!("person{i}-t{s}.mcap");
            inputs.push(log_input(&write_log(dir.path(), &name, &trial(person, s))));
            groups.push(format!("person{i}"));
        }
    }
    let settings = intent::sim::deploy::DeploySettings {
        windows_per_class: 60,
        ..Default::default()
    };
    let options = GainOptions {
        first: 2,
        ..GainOptions::default()
    };
    let run = || {
        adaptation_gain(
            &inputs,
            &groups,
            &settings,
            &WalkOptions::default(),
            0,
            &options,
            0,
            |_, _, _| {},
        )
        .unwrap()
    };
    let g = run();
    assert_eq!(g.skipped, vec!["person3".to_string()]);
    assert!(
        g.warnings.iter().any(|w| w.contains("person3")),
        "{:?}",
        g.warnings
    );
    assert_eq!(g.groups.len(), 3);
    for gg in &g.groups {
        assert_eq!((gg.adapt_recordings, gg.test_recordings), (2, 1));
        // Trained on the other people: 3 + 3 + 2 recordings less its own 3.
        assert_eq!(gg.train_recordings, 8);
        assert!(gg.adapt_windows > 0);
        let (p, a) = (
            gg.population_accuracy.unwrap(),
            gg.adapted_accuracy.unwrap(),
        );
        assert!((gg.gain.unwrap() - (a - p)).abs() < 1e-15);
    }
    let mean = g.mean_gain.value.unwrap();
    let gains: Vec<f64> = g.groups.iter().map(|x| x.gain.unwrap()).collect();
    assert!((mean - gains.iter().sum::<f64>() / 3.0).abs() < 1e-15);
    let [lo, hi] = g.mean_gain.ci95.unwrap();
    assert!(lo <= mean + 1e-12 && mean <= hi + 1e-12, "{lo} {mean} {hi}");
    // Both models are scored on the same samples.
    assert_eq!(g.population.pooled.labelled, g.adapted.pooled.labelled);
    assert_eq!(g.population.recordings.len(), 3);
    let v = intent::recordings::adapt::gain_to_json(&g, Some("(person\\d)"));
    for key in [
        "mode",
        "group_by",
        "first",
        "prior_weight",
        "iterations",
        "labelled",
        "groups",
        "mean_gain",
        "population",
        "adapted",
        "skipped",
        "warnings",
    ] {
        assert!(v.get(key).is_some(), "{key}");
    }
    assert_eq!(v["groups"][0]["group"], "person0");
    assert_eq!(v["population"]["folds"].as_array().unwrap().len(), 3);
    assert_eq!(run().groups, g.groups, "deterministic");
}

/// The measurement of docs/recordings.md "Adapting to a person": τ scanned
/// on six new simulated people (population seed 11, trial seeds 0–9, all
/// tuning seeds) against the built-in model, adapting on each person's
/// first five trials, scoring the other five (`cargo test --test tests --
/// --ignored adapt_prior_weight_scan --nocapture`).
#[test]
#[ignore]
fn adapt_prior_weight_scan_on_new_simulated_people() {
    let model = builtin::builtin_model().unwrap();
    let dir = tempfile::tempdir().unwrap();
    let people = Subject::population(11, 6);
    let taus = [2.0, 5.0, 10.0, 20.0, 50.0, 100.0, 300.0];
    let mut gains = vec![[0.0; 2]; taus.len()];
    for (i, person) in people.iter().enumerate() {
        let inputs: Vec<Input> = (0..10u64)
            .map(|s| {
                log_input(&write_log(
                    dir.path(),
                    &format!("p{i}-t{s}.mcap"),
                    &trial(person, s),
                ))
            })
            .collect();
        let (adapt_set, test) = inputs.split_at(5);
        let o = WalkOptions::default();
        let accuracy = |m: &IntentModel| {
            evaluate_model(m, test, &[], &o, 0, &mut |_, _, _| {})
                .unwrap()
                .pooled
                .accuracy
                .value
                .unwrap()
        };
        let base = accuracy(&model);
        let mut line = format!(
            "person {i}: population {:.1} %, gain labelled/unlabelled",
            100.0 * base
        );
        for (k, &tau) in taus.iter().enumerate() {
            let s = AdaptSettings {
                prior_weight: tau,
                ..AdaptSettings::default()
            };
            let mut pair = [0.0; 2];
            for (u, unlabelled) in [false, true].into_iter().enumerate() {
                let (m, _) =
                    adapt_on_recordings(&model, adapt_set, &o, &s, unlabelled, &mut |_| {})
                        .unwrap();
                pair[u] = accuracy(&m) - base;
                gains[k][u] += pair[u] / people.len() as f64;
            }
            line.push_str(&format!(
                " τ {tau}: {:+.2}/{:+.2}",
                100.0 * pair[0],
                100.0 * pair[1]
            ));
        }
        println!("{line}");
    }
    for (k, tau) in taus.iter().enumerate() {
        println!(
            "τ {tau:>5}: mean gain labelled {:+.2} points, unlabelled {:+.2} points",
            100.0 * gains[k][0],
            100.0 * gains[k][1]
        );
    }
}

/// The experiment of docs/recordings.md "Adapting to a person" on six new
/// simulated people (population seed 11, trial seeds 0–9, all tuning
/// seeds), the deployed recipe: per person, the model trained on the
/// other five (50 trials), adapted on the person's first five trials,
/// both scored on the other five (`cargo test --test tests -- --ignored
/// adapt_gain_on_six --nocapture`).
#[test]
#[ignore]
fn adapt_gain_on_six_new_simulated_people() {
    let dir = tempfile::tempdir().unwrap();
    let people = Subject::population(11, 6);
    let (mut inputs, mut groups) = (Vec::new(), Vec::new());
    for (i, person) in people.iter().enumerate() {
        for s in 0..10u64 {
            let name = format!("person{i}-t{s}.mcap");
            inputs.push(log_input(&write_log(dir.path(), &name, &trial(person, s))));
            groups.push(format!("person{i}"));
        }
    }
    let settings = intent::sim::deploy::DeploySettings::default();
    for unlabelled in [false, true] {
        let options = GainOptions {
            unlabelled,
            ..GainOptions::default()
        };
        let g = adaptation_gain(
            &inputs,
            &groups,
            &settings,
            &WalkOptions::default(),
            0,
            &options,
            0,
            |_, _, _| {},
        )
        .unwrap();
        println!("unlabelled: {unlabelled}");
        for x in &g.groups {
            println!(
                "  {}: population {:.1} %, adapted {:.1} %, gain {:+.1} points ({} windows)",
                x.group,
                100.0 * x.population_accuracy.unwrap(),
                100.0 * x.adapted_accuracy.unwrap(),
                100.0 * x.gain.unwrap(),
                x.adapt_windows
            );
        }
        let [lo, hi] = g.mean_gain.ci95.unwrap();
        println!(
            "  mean gain {:+.2} points [{:+.2}, {:+.2}]",
            100.0 * g.mean_gain.value.unwrap(),
            100.0 * lo,
            100.0 * hi
        );
        for (k, c) in g.population.pooled.classes.iter().enumerate() {
            println!(
                "  {c}: population {:.1} %, adapted {:.1} %",
                100.0
                    * g.population.pooled.accuracy_by_class[k]
                        .value
                        .unwrap_or(f64::NAN),
                100.0
                    * g.adapted.pooled.accuracy_by_class[k]
                        .value
                        .unwrap_or(f64::NAN)
            );
        }
    }
}
