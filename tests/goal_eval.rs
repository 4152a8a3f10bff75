//! Scenes of candidate goals (`"order": "any"`): the scene field, which
//! trial runs them, the labeller, the reference
//! toward the inferred goal, and `intent eval`'s `goal` metrics against a
//! computation written out here.

use intent::core::Vec2;
use intent::recordings::goal::{GoalSamples, FRACTIONS, ONSET_M};
use intent::sim::scene::{GoalOrder, Scene};

use super::cli::{code, intent, stdout};

/// Two buttons 0.3 m apart, 0.2 m above the start, in metres.
fn two_buttons(order: &str) -> String {
    format!(
        r#"{{"units": "m", "origin": [0, 0], "home_radius": 0.02, "home_dwell": 0,
            "end_effector_radius": 0.0005, {order}
            "targets": [{{"name": "left", "center": [-0.15, 0.2], "radius": 0.03, "dwell": 60}},
                        {{"name": "right", "center": [0.15, 0.2], "radius": 0.03, "dwell": 60}}]}}"#
    )
}

fn scene(order: &str) -> Scene {
    Scene::from_json_str(&two_buttons(order)).unwrap()
}

#[test]
fn the_order_field_defaults_to_fixed_round_trips_and_bounds_the_targets() {
    assert_eq!(scene("").order, GoalOrder::Fixed);
    let any = scene(r#""order": "any","#);
    assert_eq!(any.order, GoalOrder::Any);
    let text = any.to_json_string(intent::sim::scene::Units::Metres);
    assert!(text.contains(r#""order": "any""#), "{text}");
    assert_eq!(Scene::from_json_str(&text).unwrap(), any);
    // A fixed-order scene writes no order field: files stay as they were.
    assert!(!scene("")
        .to_json_string(intent::sim::scene::Units::Metres)
        .contains("order"));
    assert!(Scene::from_json_str(&two_buttons(r#""order": "some","#)).is_err());
    let mut many = any.clone();
    many.targets = (0..9)
        .map(|i| intent::sim::scene::Target {
            name: format!("t{i}"),
            center: Vec2::new(-0.2 + 0.05 * i as f64, 0.2),
            radius: 0.01,
            dwell: 0.0,
        })
        .collect();
    let e = many.validate().unwrap_err().to_string();
    assert!(e.contains("at most 8"), "{e}");
    many.order = GoalOrder::Fixed;
    assert!(many.validate().is_ok());
}

#[test]
fn the_plain_trial_refuses_candidate_goals_and_the_choice_trial_fixed_ones() {
    let any = scene(r#""order": "any","#);
    let config = intent::sim::trial::TrialConfig::default();
    let subject = intent::sim::operator::Subject::paper_subjects()[0].clone();
    let r = intent::sim::trial::run_trial(
        &any,
        &subject,
        &mut intent::sim::trial::NoAssistance,
        &config,
        0,
    );
    assert!(r.unwrap_err().to_string().contains("run_choice_trial"));
    let choice = intent::sim::choice::GoalChoice {
        goal: 0,
        first: None,
    };
    let fixed = scene("");
    let r = intent::sim::choice::run_choice_trial(
        &fixed,
        &choice,
        &subject,
        &mut intent::sim::trial::NoAssistance,
        &config,
        0,
    );
    assert!(r.unwrap_err().to_string().contains("\"any\""));
    let beyond = intent::sim::choice::GoalChoice {
        goal: 2,
        first: None,
    };
    let r = intent::sim::choice::run_choice_trial(
        &any,
        &beyond,
        &subject,
        &mut intent::sim::trial::NoAssistance,
        &config,
        0,
    );
    assert!(r.is_err());
}

/// Straight to the right button at 0.25 m/s after 0.2 s at rest, with a
/// detour toward the left one first when `change_mind`, then 0.3 s on it.
fn reach(change_mind: bool) -> Vec<(f64, Vec2)> {
    let mut out = Vec::new();
    let mut p = Vec2::new(0.0, 0.0);
    let mut t = 0.0;
    let mut push = |p: Vec2, t: &mut f64| {
        out.push((*t, p));
        *t += 0.01;
    };
    for _ in 0..20 {
        push(p, &mut t);
    }
    if change_mind {
        for _ in 0..30 {
            p += Vec2::new(-0.0015, 0.0015);
            push(p, &mut t);
        }
    }
    let goal = Vec2::new(0.15, 0.2);
    while (goal - p).x.hypot((goal - p).y) > 0.0025 {
        let d = goal - p;
        let n = d.x.hypot(d.y);
        p += Vec2::new(d.x / n * 0.0025, d.y / n * 0.0025);
        push(p, &mut t);
    }
    for _ in 0..30 {
        push(p, &mut t);
    }
    out
}

#[test]
fn a_goal_score_is_its_definition() {
    let any = scene(r#""order": "any","#);
    // Predictions: wrong (0) until sample 60, right (1) after.
    let samples = reach(false);
    let mut g = GoalSamples::default();
    for (i, (t, p)) in samples.iter().enumerate() {
        g.push(*t, *p, usize::from(i >= 60));
    }
    let s = g.score(&any, None).unwrap();
    assert_eq!(s.reached, 1);
    let onset = samples
        .iter()
        .position(|(_, p)| p.x.hypot(p.y) >= ONSET_M)
        .unwrap();
    assert_eq!(onset, 21);
    let end = samples.len() - 1;
    for (k, f) in FRACTIONS.iter().enumerate() {
        let i = onset + (f * (end - onset) as f64).round() as usize;
        assert_eq!(s.right_at_fraction[k], i >= 60, "fraction {f}");
    }
    let settle = s.time_to_stay_right_s.unwrap();
    assert!((settle - (samples[60].0 - samples[onset].0)).abs() < 1e-12);
    // Wrong at the end: no time; never in a target: not scored.
    let mut wrong = GoalSamples::default();
    for (t, p) in &samples {
        wrong.push(*t, *p, 0);
    }
    assert_eq!(wrong.score(&any, None).unwrap().time_to_stay_right_s, None);
    let mut short = GoalSamples::default();
    for (t, p) in samples.iter().take(40) {
        short.push(*t, *p, 1);
    }
    assert!(short.score(&any, None).is_none());
}

fn write_recording(path: &std::path::Path, samples: &[(f64, Vec2)]) {
    let mut text = String::from("t,x,y\n");
    for (t, p) in samples {
        text.push_str(&format!("{t:.2},{},{}\n", p.x, p.y));
    }
    std::fs::write(path, text).unwrap();
}

/// Runs `intent` with `args` (paths as they are) and checks it finished
/// (exit 0, or 3 with warnings); its stdout.
fn run_ok(args: &[&dyn AsRef<std::ffi::OsStr>]) -> String {
    let args: Vec<&str> = args.iter().map(|a| a.as_ref().to_str().unwrap()).collect();
    let o = intent(&args);
    assert!(
        matches!(code(&o), 0 | 3),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    stdout(&o)
}

#[test]
fn intent_eval_reports_which_goal_and_points_the_reference_at_it() {
    let dir = tempfile::tempdir().unwrap();
    let scene_path = dir.path().join("any.json");
    std::fs::write(&scene_path, two_buttons(r#""order": "any","#)).unwrap();
    let (straight, detour) = (
        dir.path().join("straight.csv"),
        dir.path().join("detour.csv"),
    );
    write_recording(&straight, &reach(false));
    write_recording(&detour, &reach(true));
    let json = dir.path().join("eval.json");
    let samples = dir.path().join("samples.csv");
    let text = run_ok(&[
        &"eval",
        &straight,
        &detour,
        &"--scene",
        &scene_path,
        &"--label-from-scene",
        &"--json",
        &json,
        &"--samples",
        &samples,
    ]);
    assert!(text.contains("goal:"), "{text}");
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let goal = &v["goal"];
    assert_eq!(goal["recordings"], 2);
    for f in ["0.25", "0.5", "0.75", "0.9"] {
        assert!(
            goal["accuracy_at_fraction"][f]["value"].is_number(),
            "{goal}"
        );
    }
    // The straight reach is right from its onset; the detour is wrong
    // while it heads left, then right to the end.
    let per: Vec<&serde_json::Value> = v["per_recording"].as_array().unwrap().iter().collect();
    assert_eq!(
        per[0]["goal"]["right_at_fraction"],
        serde_json::json!([true, true, true, true])
    );
    assert_eq!(per[0]["goal"]["time_to_stay_right_s"], 0.0);
    assert_eq!(per[1]["goal"]["right_at_fraction"][3], true);
    assert!(per[1]["goal"]["time_to_stay_right_s"].as_f64().unwrap() > 0.1);
    // The scene reference points at the inferred goal: left during the
    // detour's first steps toward the left button, right at the end.
    let text = std::fs::read_to_string(&samples).unwrap();
    let detour_rows: Vec<Vec<&str>> = text
        .lines()
        .skip(1)
        .map(|l| l.split(',').collect::<Vec<_>>())
        .filter(|r| r[0].ends_with("detour.csv"))
        .collect();
    let ref_x = |row: &Vec<&str>| row[8].parse::<f64>().unwrap();
    assert!(ref_x(&detour_rows[45]) < 0.0, "{:?}", detour_rows[45]);
    assert!(ref_x(detour_rows.last().unwrap()) >= 0.0);
    // Aligning inside either button's field radius, by the labeller's rule.
    let last = detour_rows.last().unwrap();
    assert!(last[11] == "aligning" || last[11] == "stopping", "{last:?}");
    // The goal is inferred with the evaluated model's settings: without
    // lookahead the detour stays wrong for longer.
    let mut model = intent::system::builtin::builtin_model().unwrap();
    model.goals.inference.lookahead_s = 0.0;
    let model_path = dir.path().join("no-lookahead.json");
    model.save(&model_path).unwrap();
    let slow = dir.path().join("slow.json");
    run_ok(&[
        &"eval",
        &straight,
        &detour,
        &"--scene",
        &scene_path,
        &"--label-from-scene",
        &"--model",
        &model_path,
        &"--json",
        &slow,
    ]);
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&slow).unwrap()).unwrap();
    let settle = |v: &serde_json::Value| {
        v["per_recording"][1]["goal"]["time_to_stay_right_s"]
            .as_f64()
            .unwrap()
    };
    assert!(settle(&s) > settle(&v), "{} vs {}", settle(&s), settle(&v));
}

#[test]
fn the_labels_goal_column_is_the_truth_and_a_goal_the_scene_lacks_is_a_warning() {
    let dir = tempfile::tempdir().unwrap();
    let scene_path = dir.path().join("any.json");
    std::fs::write(&scene_path, two_buttons(r#""order": "any","#)).unwrap();
    let straight = dir.path().join("straight.csv");
    let samples = reach(false);
    write_recording(&straight, &samples);
    let end = samples.last().unwrap().0 + 0.01;
    let eval = |goal: &str| {
        let labels = dir.path().join("labels.csv");
        std::fs::write(
            &labels,
            format!(
                "start_s,end_s,label,goal\n0,0.2,stopping,{goal}\n0.2,{end},following,{goal}\n"
            ),
        )
        .unwrap();
        let json = dir.path().join("eval.json");
        let o = intent(&[
            "eval",
            straight.to_str().unwrap(),
            "--scene",
            scene_path.to_str().unwrap(),
            "--labels",
            labels.to_str().unwrap(),
            "--json",
            json.to_str().unwrap(),
        ]);
        assert!(
            matches!(code(&o), 0 | 3),
            "{}",
            String::from_utf8_lossy(&o.stderr)
        );
        let v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
        (v, String::from_utf8_lossy(&o.stderr).into_owned())
    };
    // The reach ends in the right button; labelled "left", the inference
    // heading right is wrong throughout.
    let (left, _) = eval("left");
    assert_eq!(left["per_recording"][0]["goal"]["reached"], 0);
    assert_eq!(
        left["per_recording"][0]["goal"]["right_at_fraction"],
        serde_json::json!([false, false, false, false])
    );
    let (right, _) = eval("right");
    assert_eq!(right["per_recording"][0]["goal"]["reached"], 1);
    let (none, stderr) = eval("middle");
    assert!(none["per_recording"][0]["goal"].is_null(), "{none}");
    assert!(
        stderr.contains("goal `middle` is no target of the scene"),
        "{stderr}"
    );
}

#[test]
fn an_interval_files_goals_must_agree() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("labels.csv");
    let classes: Vec<String> = ["following", "stopping"].map(String::from).to_vec();
    std::fs::write(
        &path,
        "0,1,stopping,left\n1,2,following\n2,3,following,left\n",
    )
    .unwrap();
    let i = intent::labels::Intervals::load(&path, &classes).unwrap();
    assert_eq!(i.goal(), Some("left"));
    std::fs::write(&path, "0,1,stopping,left\n1,2,following,right\n").unwrap();
    let e = intent::labels::Intervals::load(&path, &classes).unwrap_err();
    assert_eq!(e.line, 2);
    assert!(
        e.problem
            .contains("goal `right` differs from line 1's `left`"),
        "{e}"
    );
    std::fs::write(&path, "0,1,stopping\n").unwrap();
    assert_eq!(
        intent::labels::Intervals::load(&path, &classes)
            .unwrap()
            .goal(),
        None
    );
}

#[test]
fn an_annotated_replay_carries_the_goal_posterior() {
    let dir = tempfile::tempdir().unwrap();
    let scene_path = dir.path().join("any.json");
    std::fs::write(&scene_path, two_buttons(r#""order": "any","#)).unwrap();
    let detour = dir.path().join("detour.csv");
    let samples = reach(true);
    write_recording(&detour, &samples);
    let out = dir.path().join("annotated.mcap");
    run_ok(&[&"replay", &detour, &"--scene", &scene_path, &"--out", &out]);
    let (messages, _) = super::cli::all_messages(&out);
    let goal: Vec<serde_json::Value> = messages
        .iter()
        .filter(|m| m.0 == "/intent/replay/goal")
        .map(|m| serde_json::from_slice(&m.5).unwrap())
        .collect();
    assert_eq!(goal.len(), samples.len());
    for m in &goal {
        let p: Vec<f64> = serde_json::from_value(m["posterior"].clone()).unwrap();
        assert_eq!(p.len(), 2);
        assert!((p[0] + p[1] - 1.0).abs() < 1e-12);
        let best = m["most_probable"].as_u64().unwrap() as usize;
        assert_eq!(m["confidence"].as_f64().unwrap(), p[best]);
    }
    assert_eq!(
        goal[45]["most_probable"], 0,
        "heading left during the detour"
    );
    assert_eq!(goal.last().unwrap()["most_probable"], 1);
    // The replayed arbiter acts toward the inferred goal: on the final
    // approach to the right button it never pushes away from it.
    let force: Vec<[f64; 2]> = messages
        .iter()
        .filter(|m| m.0 == "/intent/replay/force")
        .map(|m| {
            let v: serde_json::Value = serde_json::from_slice(&m.5).unwrap();
            [
                v["force"]["x"].as_f64().unwrap(),
                v["force"]["y"].as_f64().unwrap(),
            ]
        })
        .collect();
    assert_eq!(force.len(), samples.len());
    let right = Vec2::new(0.15, 0.2);
    let approach: Vec<f64> = samples
        .iter()
        .zip(&force)
        .zip(&goal)
        .filter(|((s, _), g)| {
            g["most_probable"] == 1 && (right - s.1).x.hypot((right - s.1).y) < 0.05
        })
        .map(|((s, f), _)| f[0] * (right - s.1).x + f[1] * (right - s.1).y)
        .collect();
    assert!(
        approach.len() > 10 && approach.iter().all(|&d| d >= -1e-9),
        "{approach:?}"
    );
    // A fixed-order scene gets no goal channel.
    std::fs::write(&scene_path, two_buttons("")).unwrap();
    let fixed = dir.path().join("fixed.mcap");
    run_ok(&[
        &"replay",
        &detour,
        &"--scene",
        &scene_path,
        &"--out",
        &fixed,
    ]);
    assert!(!super::cli::all_messages(&fixed)
        .0
        .iter()
        .any(|m| m.0.ends_with("/goal")));
}
