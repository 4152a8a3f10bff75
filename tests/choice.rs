//! Simulated scenes of candidate goals (`intent_sim::choice`): the
//! operator's choice at the documented rates, a change of mind that heads
//! for the other goal first, a trial without one identical to the
//! fixed-order trial of the goal alone, the work against the hand's
//! motion, and the choice experiment's conditions.

use intent::core::geometry::{Vec2, Vector};
use intent::sim::choice::{
    realised, run_choice_trial, turn_fraction, GoalChoice, CHANGE_OF_MIND_RATE,
    TURN_FRACTION_DECILES,
};
use intent::sim::operator::Subject;
use intent::sim::trial::{run_trial, Assistance, Event, NoAssistance, TrialConfig};

use super::util::three_goals;

#[test]
fn choices_follow_the_documented_rates() {
    let n = 4000;
    let draws: Vec<GoalChoice> = (0..n).map(|seed| GoalChoice::draw(3, seed)).collect();
    let changes = draws.iter().filter(|c| c.first.is_some()).count() as f64 / n as f64;
    // Three binomial standard errors.
    let se = (CHANGE_OF_MIND_RATE * (1.0 - CHANGE_OF_MIND_RATE) / n as f64).sqrt();
    assert!(
        (changes - CHANGE_OF_MIND_RATE).abs() < 3.0 * se,
        "{changes}"
    );
    for g in 0..3 {
        let share = draws.iter().filter(|c| c.goal == g).count() as f64 / n as f64;
        assert!((share - 1.0 / 3.0).abs() < 0.03, "goal {g}: {share}");
    }
    for c in &draws {
        if let Some((first, fraction)) = c.first {
            assert_ne!(first, c.goal);
            assert!((TURN_FRACTION_DECILES[0]..=TURN_FRACTION_DECILES[10]).contains(&fraction));
        }
    }
    assert_eq!(turn_fraction(0.0), TURN_FRACTION_DECILES[0]);
    assert_eq!(turn_fraction(1.0), TURN_FRACTION_DECILES[10]);
    assert!((turn_fraction(0.5) - TURN_FRACTION_DECILES[5]).abs() < 1e-15);
    assert!(
        (turn_fraction(0.25) - 0.5 * (TURN_FRACTION_DECILES[2] + TURN_FRACTION_DECILES[3])).abs()
            < 1e-12
    );
    // One target: never a change of mind.
    assert!((0..200).all(|seed| GoalChoice::draw(1, seed)
        == GoalChoice {
            goal: 0,
            first: None
        }));
}

fn config() -> TrialConfig {
    TrialConfig {
        record_steps: true,
        ..TrialConfig::default()
    }
}

#[test]
fn without_a_change_of_mind_the_trial_is_the_goals_own() {
    let scene = three_goals();
    let subject = Subject::paper_subjects()[1].clone();
    for goal in 0..3 {
        let choice = GoalChoice { goal, first: None };
        let chosen =
            run_choice_trial(&scene, &choice, &subject, &mut NoAssistance, &config(), 7).unwrap();
        let alone = run_trial(
            &realised(&scene, goal),
            &subject,
            &mut NoAssistance,
            &config(),
            7,
        )
        .unwrap();
        assert_eq!(chosen.trace.digest(), alone.trace.digest(), "goal {goal}");
        assert_eq!(chosen.metrics, alone.metrics);
    }
}

#[test]
fn a_change_of_mind_heads_for_the_other_goal_first() {
    let scene = three_goals();
    let subject = Subject::paper_subjects()[0].clone();
    let (left, right) = (0, 2);
    let choice = GoalChoice {
        goal: right,
        first: Some((left, 0.5)),
    };
    let r = run_choice_trial(&scene, &choice, &subject, &mut NoAssistance, &config(), 3).unwrap();
    assert!(r.metrics.completed);
    let xs: Vec<f64> = r.trace.steps.iter().map(|s| s.position.x).collect();
    let leftmost = xs.iter().cloned().fold(f64::INFINITY, f64::min);
    assert!(leftmost < -0.02, "it heads left first: {leftmost}");
    let first_acquired = r.trace.events.iter().find_map(|e| match e {
        Event::Acquired { t, goal: 0 } => Some(*t),
        _ => None,
    });
    let at = first_acquired.expect("the goal is acquired");
    let k = (at / 0.001).round() as usize;
    let p = r.trace.steps[k.min(r.trace.steps.len() - 1)].position;
    assert!((p - scene.targets[right].center).norm() <= scene.targets[right].radius);
    // The turn comes after the leftmost point's time: never back left later.
    let turn = xs.iter().position(|&x| x == leftmost).unwrap();
    assert!(xs[turn..].windows(2).filter(|w| w[1] < w[0] - 1e-4).count() < 50);
}

/// Pushes against the hand's velocity: F = −b·v.
struct Brake(f64);

impl Assistance for Brake {
    fn reset(&mut self) {}
    fn observe(&mut self, _: f64, _: Vec2, _: Vec2, _: Vec2) -> Option<usize> {
        None
    }
    fn force(&mut self, _: f64, _: Vec2, v: Vec2, _: usize, _: f64) -> Vec2 {
        v * -self.0
    }
}

#[test]
fn the_work_against_the_hand_is_its_integral() {
    let scene = three_goals();
    let subject = Subject::paper_subjects()[2].clone();
    let choice = GoalChoice {
        goal: 1,
        first: None,
    };
    let free =
        run_choice_trial(&scene, &choice, &subject, &mut NoAssistance, &config(), 1).unwrap();
    assert_eq!(free.metrics.resisting_work, 0.0);
    let braked =
        run_choice_trial(&scene, &choice, &subject, &mut Brake(2.0), &config(), 1).unwrap();
    // The execution interval: the first step outside home to the last entry home.
    let steps = &braked.trace.steps;
    let start = steps
        .iter()
        .position(|s| (s.position - scene.origin).norm() > scene.home_radius)
        .unwrap();
    let home = realised(&scene, 1).goals().len() - 1;
    let end_t = braked.trace.events.iter().rev().find_map(|e| match e {
        Event::Entered { t, goal } if *goal == home => Some(*t),
        _ => None,
    });
    let end = (end_t.unwrap() / 0.001).round() as usize;
    let want: f64 = steps[start..end]
        .iter()
        .map(|s| (-s.assistance_force.dot(s.velocity)).max(0.0) * 0.001)
        .sum();
    assert!(want > 0.0);
    assert!(
        (braked.metrics.resisting_work - want).abs() <= 1e-12 * want.max(1.0),
        "{} vs {want}",
        braked.metrics.resisting_work
    );
}

#[test]
fn the_choice_experiment_reports_every_condition_on_the_same_trials() {
    let mut config = intent::sim::experiment::ExperimentConfig::quick();
    config.scene = three_goals();
    let (s, model) =
        intent::sim::experiment::choice::run_choice_experiment(&config, &|_| {}).unwrap();
    let trials = config.subjects.len() * config.assist_trials;
    for c in [
        &s.unassisted,
        &s.inferred,
        &s.inferred_other,
        &s.oracle_goal,
    ] {
        assert_eq!(c.trials, trials);
    }
    assert_eq!(s.arbitration, model.goals.arbitration);
    assert_ne!(s.arbitration, s.other_arbitration);
    assert_eq!(s.unassisted.resisting_work_mj.mean, 0.0);
    assert_eq!(s.unassisted.time_reduction_pct.value, 0.0);
    assert!(
        s.unassisted.wrong_goal_impulse_share.is_none()
            && s.oracle_goal.wrong_goal_impulse_share.is_none()
    );
    let share = s.inferred.wrong_goal_impulse_share.unwrap();
    assert!((0.0..=1.0).contains(&share));
    let changes = (0..config.subjects.len())
        .flat_map(|subject| (0..config.assist_trials).map(move |i| (subject, i)))
        .filter(|&(subject, i)| {
            let seed = intent::sim::experiment::assist_trial_seed(config.seed, subject, i);
            GoalChoice::draw(3, seed).first.is_some()
        })
        .count();
    assert_eq!(s.changes_of_mind, changes);
    // A fixed-order scene is refused.
    let fixed = intent::sim::experiment::ExperimentConfig::quick();
    assert!(intent::sim::experiment::choice::run_choice_experiment(&fixed, &|_| {}).is_err());
}
