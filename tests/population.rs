//! The subject population: seeded draws from documented ranges around the
//! four subjects, every draw valid, and drawn subjects that do the task.

use std::path::{Path, PathBuf};

use intent::sim::operator::{Subject, SubjectError, MIN_START_DELAY};
use intent::sim::population::{
    ParamRange, Population, PopulationError, Spread, BASE_DAMPING_RATIO, PEOPLE_POPULATION,
};
use intent::sim::scene::Scene;
use intent::sim::trial::{run_trial, NoAssistance, TrialConfig};

/// f64 rounding of a product and a square root.
const ROUNDING: f64 = 1e-12;

/// Draws for the median test. The sample median of n uniform draws has an
/// SD of about half the range / √n: 1.1 % of the range at n = 2000.
const MEDIAN_DRAWS: usize = 2000;

/// Allowed distance of a sample median from its target, as a share of the
/// range: four and a half SDs of the sample median at [`MEDIAN_DRAWS`].
const MEDIAN_TOLERANCE: f64 = 0.05;

/// The value of `field` (a name from [`Population::ranges`]) in `s`.
fn value(s: &Subject, field: &str) -> f64 {
    match field {
        "fitts_a" => s.fitts_a,
        "fitts_b" => s.fitts_b,
        "endpoint_noise" => s.endpoint_noise,
        "lateral_ratio" => s.lateral_ratio,
        "drift_noise" => s.drift_noise,
        "tremor_amplitude" => s.tremor_amplitude,
        "tremor_frequency" => s.tremor_frequency,
        "governor_gain" => s.governor_gain,
        "governor_time" => s.governor_time,
        "feedback_delay" => s.feedback_delay,
        "reaction_time" => s.reaction_time,
        "hand_mass" => s.hand_mass,
        "hand_stiffness" => s.hand_stiffness,
        other => panic!("no drawn field {other}"),
    }
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

#[test]
fn a_seed_gives_the_same_subjects_and_subject_population_is_the_default() {
    let p = Population::default();
    let a = p.draw(5, 8).unwrap();
    assert_eq!(a, p.draw(5, 8).unwrap());
    assert_eq!(a, Subject::population(5, 8));
    assert_eq!(a[3], p.subject(5, 3).unwrap());
    assert_eq!(a[0].name, "new subject 1");
}

#[test]
fn a_longer_draw_starts_with_the_shorter_one() {
    let p = Population::default();
    assert_eq!(p.draw(7, 10).unwrap()[..5], p.draw(7, 5).unwrap()[..]);
}

#[test]
fn different_seeds_and_indices_give_different_subjects() {
    let p = Population::default();
    let (a, b) = (p.draw(1, 4).unwrap(), p.draw(2, 4).unwrap());
    for (x, y) in a.iter().zip(&b) {
        for (field, _) in p.ranges() {
            assert_ne!(value(x, field), value(y, field), "{field} of {}", x.name);
        }
    }
    for (field, _) in p.ranges() {
        assert_ne!(value(&a[0], field), value(&a[1], field), "{field}");
    }
}

#[test]
fn every_draw_is_valid_in_range_and_keeps_the_rest_of_the_base_subject() {
    let p = Population::default();
    p.validate().unwrap();
    let base = Subject::base("x");
    for seed in 0..50 {
        for s in p.draw(seed, 20).unwrap() {
            s.validate().unwrap();
            for (field, r) in p.ranges() {
                let v = value(&s, field);
                assert!(r.lo <= v && v <= r.hi, "{}: {field} = {v}", s.name);
            }
            let zeta = s.hand_damping / (2.0 * (s.hand_stiffness * s.hand_mass).sqrt());
            assert!((zeta - BASE_DAMPING_RATIO).abs() < ROUNDING, "{}", s.name);
            let kept = |x: &Subject| {
                [
                    x.start_delay,
                    x.overlap,
                    x.drift_floor,
                    x.drift_time,
                    x.path_tolerance,
                    x.target_margin,
                    x.obstacle_margin,
                    x.align_distance,
                    x.slack_time,
                ]
            };
            assert_eq!(
                kept(&s),
                kept(&base),
                "{}: a parameter that is not drawn changed",
                s.name
            );
        }
    }
}

#[test]
fn the_base_damping_ratio_gives_the_base_hand() {
    let b = Subject::base("b");
    let damping = 2.0 * BASE_DAMPING_RATIO * (b.hand_stiffness * b.hand_mass).sqrt();
    assert!((damping - b.hand_damping).abs() < ROUNDING * b.hand_damping);
}

#[test]
fn the_four_subjects_lie_in_the_ranges_and_the_medians_among_the_four() {
    let p = Population::default();
    let four = Subject::paper_subjects();
    let drawn = p.draw(0, MEDIAN_DRAWS).unwrap();
    for (field, r) in p.ranges() {
        let theirs: Vec<f64> = four.iter().map(|s| value(s, field)).collect();
        let lo = theirs.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = theirs.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        assert!(
            r.lo <= lo && hi <= r.hi,
            "{field}: the four subjects' [{lo}, {hi}] is not inside [{}, {}]",
            r.lo,
            r.hi
        );
        let tol = MEDIAN_TOLERANCE * (r.hi - r.lo);
        let m = median(drawn.iter().map(|s| value(s, field)).collect());
        assert!(
            (m - r.median()).abs() <= tol,
            "{field}: sample median {m}, documented {}",
            r.median()
        );
        assert!(
            lo - tol <= m && m <= hi + tol,
            "{field}: median {m} is not among the four subjects' [{lo}, {hi}]"
        );
    }
}

#[test]
fn log_uniform_ranges_spread_by_a_factor() {
    let r = ParamRange::log_uniform(1.0, 4.0);
    assert_eq!(r.spread, Spread::LogUniform);
    assert!((r.median() - 2.0).abs() < ROUNDING);
    assert!((r.quantile(0.25) - 2f64.sqrt()).abs() < ROUNDING);
    let u = ParamRange::uniform(1.0, 4.0);
    assert!((u.median() - 2.5).abs() < ROUNDING);
    assert_eq!((u.quantile(0.0), u.quantile(1.0)), (1.0, 4.0));
}

#[test]
fn subject_validate_accepts_the_subjects_and_names_what_is_wrong() {
    Subject::base("b").validate().unwrap();
    for s in Subject::paper_subjects() {
        s.validate().unwrap();
    }
    let field_of = |s: &Subject| match s.validate() {
        Err(SubjectError::Invalid { field, .. }) => field,
        Ok(()) => panic!("accepted"),
    };
    let mut s = Subject::base("b");
    s.fitts_b = f64::NAN;
    assert_eq!(field_of(&s), "fitts_b");
    let mut s = Subject::base("b");
    s.start_delay = MIN_START_DELAY - 0.01;
    assert_eq!(field_of(&s), "start_delay");
    s.start_delay = MIN_START_DELAY;
    s.validate().unwrap();
    let mut s = Subject::base("b");
    s.tremor_frequency = 40.0;
    assert_eq!(field_of(&s), "tremor_frequency");
    let mut s = Subject::base("b");
    s.hand_mass = 0.0;
    assert_eq!(field_of(&s), "hand_mass");
    let mut s = Subject::base("b");
    s.slack_time = 0.0;
    s.validate().unwrap();
    s.slack_time = 0.01;
    assert_eq!(field_of(&s), "slack_time");
    s.slack_time = f64::INFINITY;
    assert_eq!(field_of(&s), "slack_time");
}

#[test]
fn malformed_populations_are_refused() {
    let p = Population {
        fitts_b: ParamRange::uniform(0.8, 0.5),
        ..Population::default()
    };
    assert!(matches!(
        p.draw(0, 1),
        Err(PopulationError::Range {
            field: "fitts_b",
            ..
        })
    ));
    let p = Population {
        hand_stiffness: ParamRange::log_uniform(0.0, 100.0),
        ..Population::default()
    };
    assert!(matches!(
        p.validate(),
        Err(PopulationError::Range {
            field: "hand_stiffness",
            ..
        })
    ));
    let p = Population {
        tremor_frequency: ParamRange::uniform(8.0, 40.0),
        ..Population::default()
    };
    assert!(matches!(
        p.validate(),
        Err(PopulationError::Subject(SubjectError::Invalid {
            field: "tremor_frequency",
            ..
        }))
    ));
    let p = Population {
        hand_damping_ratio: -1.0,
        ..Population::default()
    };
    assert!(p.validate().is_err());
}

/// A drawn subject's unassisted execution time may differ from the four
/// subjects' mean on the same trial seed by this share: the ranges double
/// the four subjects' spans, and one trial's time varies by 9–16 % (SD)
/// for the paper's own subjects (Table 1), so two SDs of that plus twice
/// the four subjects' spread (±4.5 % in Table 1) is about 35 %.
const TIME_BAND: f64 = 0.35;

#[test]
fn drawn_subjects_complete_unassisted_trials_at_the_four_subjects_pace() {
    let scene = Scene::paper_default();
    let config = TrialConfig {
        record_steps: false,
        ..Default::default()
    };
    let time = |s: &Subject, seed| {
        let r = run_trial(&scene, s, &mut NoAssistance, &config, seed).unwrap();
        assert!(r.metrics.completed, "{} (trial seed {seed})", s.name);
        assert!(r.metrics.simulated_time < config.time_cap);
        r.metrics.execution_time
    };
    let four: f64 = Subject::paper_subjects()
        .iter()
        .map(|s| time(s, 0))
        .sum::<f64>()
        / 4.0;
    for s in Subject::population(0, 6) {
        let t = time(&s, 0);
        assert!(
            (t / four - 1.0).abs() <= TIME_BAND,
            "{}: {t:.2} s against the four subjects' {four:.2} s",
            s.name
        );
    }
}

/// The shared human aiming data (a public GoFitts trace no one here wrote):
/// the folder named by `INTENT_GOFITTS_DATA`, else
/// `shared/data/human/gofitts` beside the repository or one level further
/// up, else `/work/shared/data/human/gofitts`. The test fails loudly if
/// none exists.
fn gofitts_dir() -> PathBuf {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut candidates: Vec<PathBuf> = Vec::new();
    if let Some(dir) = std::env::var_os("INTENT_GOFITTS_DATA") {
        candidates.push(PathBuf::from(dir));
    }
    candidates.push(root.join("../shared/data/human/gofitts"));
    candidates.push(root.join("../../shared/data/human/gofitts"));
    candidates.push(PathBuf::from("/work/shared/data/human/gofitts"));
    match candidates.iter().find(|d| d.join("SOURCES.md").is_file()) {
        Some(dir) => dir.clone(),
        None => panic!(
            "GoFitts sample data not found (looked in {candidates:?}); set INTENT_GOFITTS_DATA"
        ),
    }
}

/// The population docs quote the GoFitts fit to two decimals.
const QUOTED_ROUNDING: f64 = 0.005;

#[test]
fn the_gofitts_fit_quoted_in_the_population_docs_holds() {
    let path = gofitts_dir().join("FittsTask-P50-C00-S00-G00-2D-MB-B02.sd3");
    let text = std::fs::read_to_string(&path).unwrap();
    // (A, W) -> movement times, s. Key fields: A = 9, W = 10, Trial = 11;
    // the trial's samples follow the `t=` marker (field 16), in ms.
    let mut times: std::collections::BTreeMap<(u32, u32), Vec<f64>> = Default::default();
    let mut trials = 0;
    for line in text.lines().skip(2) {
        let f: Vec<&str> = line.trim_end_matches(',').split(',').collect();
        if f.len() < 18 || f[16] != "t=" {
            continue;
        }
        trials += 1;
        // A sequence's first trial starts from wherever the pointer was.
        if f[11] == "0" {
            continue;
        }
        let (a, w): (u32, u32) = (f[9].parse().unwrap(), f[10].parse().unwrap());
        let last: f64 = f.last().unwrap().parse().unwrap();
        times.entry((a, w)).or_default().push(last / 1000.0);
    }
    assert_eq!((trials, times.len()), (81, 9));
    let points: Vec<(f64, f64)> = times
        .iter()
        .map(|(&(a, w), t)| {
            let id = (f64::from(a) / f64::from(w) + 1.0).log2();
            (id, t.iter().sum::<f64>() / t.len() as f64)
        })
        .collect();
    let n = points.len() as f64;
    let mx = points.iter().map(|p| p.0).sum::<f64>() / n;
    let my = points.iter().map(|p| p.1).sum::<f64>() / n;
    let b = points.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum::<f64>()
        / points.iter().map(|p| (p.0 - mx).powi(2)).sum::<f64>();
    let a = my - b * mx;
    assert!((a - 0.38).abs() <= QUOTED_ROUNDING, "a = {a}");
    assert!((b - 0.45).abs() <= QUOTED_ROUNDING, "b = {b}");
}

#[test]
fn the_people_population_parses_validates_and_draws_the_default_but_where_it_was_fitted() {
    let people = Population::named("people").unwrap();
    people.validate().unwrap();
    let provenance = people
        .provenance
        .as_ref()
        .expect("a fitted population says how");
    assert!(provenance.method.contains("mousetrap subjects 1-30"));
    let devices: Vec<&str> = provenance.devices.iter().map(|d| d.name.as_str()).collect();
    assert_eq!(devices, ["stylus", "mouse"]);
    let default = Population::default();
    let fitted = ["drift_noise", "overlap", "target_margin", "start_delay"];
    for ((name, a), (_, b)) in people.ranges().iter().zip(default.ranges().iter()) {
        assert!(
            a == b || fitted.contains(name),
            "{name} changed but was not fitted"
        );
    }
    // Same seed, same streams: the subjects differ from the default's only
    // in the fitted parameters.
    for (p, d) in people
        .draw(3, 5)
        .unwrap()
        .iter()
        .zip(Population::default().draw(3, 5).unwrap())
    {
        let mut p = p.clone();
        p.drift_noise = d.drift_noise;
        assert_eq!(p, d);
    }
    assert!(matches!(
        Population::named("nobody"),
        Err(PopulationError::Name(_))
    ));
    // A population file is parsed and validated in one place.
    assert!(matches!(
        Population::from_json_str("{}"),
        Err(PopulationError::Json(_))
    ));
    let mut text: serde_json::Value = serde_json::from_str(PEOPLE_POPULATION).unwrap();
    text["start_delay"] = serde_json::json!({"lo": 0.1, "hi": 0.2, "spread": "Uniform"});
    assert!(matches!(
        Population::from_json_str(&text.to_string()),
        Err(PopulationError::Subject(_))
    ));
}

#[test]
fn an_optional_range_is_drawn_on_its_own_stream_position_and_checked() {
    let mut p = Population {
        overlap: Some(ParamRange::uniform(0.4, 0.6)),
        ..Population::default()
    };
    let (with, without) = (
        p.draw(9, 4).unwrap(),
        Population::default().draw(9, 4).unwrap(),
    );
    for (a, b) in with.iter().zip(&without) {
        assert!((0.4..=0.6).contains(&a.overlap));
        let mut a = a.clone();
        a.overlap = b.overlap;
        assert_eq!(&a, b, "the 13 drawn before it are unchanged");
    }
    p.start_delay = Some(ParamRange::uniform(0.5, 1.0));
    assert!(matches!(p.validate(), Err(PopulationError::Subject(_))));
}
