//! Scenes where the goal is the person's choice (`"order": "any"`): per
//! trial the operator chooses one target (seeded, unknown to the system)
//! and, at the rate measured on people, first heads for another one and
//! changes its mind mid-reach.
//!
//! # The person's choice ([`GoalChoice::draw`])
//! - The goal: uniform over the targets.
//! - A change of mind with probability [`CHANGE_OF_MIND_RATE`]: the
//!   operator first heads for another target (uniform over the others) and
//!   turns to its goal at a fraction of the reach drawn from
//!   [`TURN_FRACTION_DECILES`] ([`crate::operator::Operator::change_mind`]).
//!   Both figures are the mousetrap tuning people's (subjects 1–30, 570
//!   reaches to one of two buttons): a change of mind is a reach whose
//!   cursor got a quarter of the way from the midline to the button not
//!   clicked (45 mm on their screen) before reaching the clicked one, 26.8 %
//!   of reaches (typical trials 20.0 %, atypical 41.7 %); the turning point
//!   is where the cursor is farthest on the wrong side, as a fraction of
//!   the movement from onset to click (`python -m intent_assist.people goals
//!   --data ../shared/data/human --out OUT --subjects 1-30`, file
//!   `changes_of_mind.json`). The operator starts its new reach at that
//!   fraction; as in people, the motion under way carries the hand on a
//!   little further before it turns (the superposition of the two
//!   reaches), so the simulated turn comes somewhat later than the
//!   measured one.
//!
//! # The trial ([`run_choice_trial`])
//! The task and every metric are those of the scene with the chosen target
//! alone ([`realised`]): the goal acquired, the path error against origin →
//! goal → origin. The assistance is built by the caller: in the scene of
//! candidates (the goal inferred, [`CandidateProgress`] relays the task's
//! progress), in the realised scene (the true goal: the oracle), or none.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::operator::{Operator, Subject};
use crate::pool::{mix, PURPOSE_CHOICE};
use crate::scene::{GoalOrder, Scene};
use crate::trial::{run_with, Assistance, TrialConfig, TrialError, TrialResult};
use intent_core::Vec2;

/// Share of reaches in which people head for the other goal first (module
/// docs).
pub const CHANGE_OF_MIND_RATE: f64 = 0.2684;

/// Deciles (0 %, 10 %, …, 100 %) of the turning point of a change of mind,
/// as a fraction of the movement (module docs).
pub const TURN_FRACTION_DECILES: [f64; 11] = [
    0.0513, 0.1979, 0.2541, 0.2891, 0.3466, 0.3780, 0.4247, 0.5093, 0.5606, 0.6393, 0.8096,
];

/// The operator's choice in one trial.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct GoalChoice {
    /// The target reached, index into the scene's targets.
    pub goal: usize,
    /// A change of mind: the target first headed for and the fraction of
    /// the reach at which the operator turns.
    pub first: Option<(usize, f64)>,
}

impl GoalChoice {
    /// The choice among `targets` (≥ 1) of the trial seeded `seed`
    /// (module docs).
    pub fn draw(targets: usize, seed: u64) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(mix(&[seed, PURPOSE_CHOICE]));
        let n = targets.max(1);
        let goal = rng.random_range(0..n);
        let changes = n > 1 && rng.random::<f64>() < CHANGE_OF_MIND_RATE;
        let first = changes.then(|| {
            let other = (goal + rng.random_range(1..n)) % n;
            (other, turn_fraction(rng.random()))
        });
        Self { goal, first }
    }
}

/// The turning fraction at quantile `u` (0 to 1) of the deciles, linear
/// between them.
pub fn turn_fraction(u: f64) -> f64 {
    let x = u.clamp(0.0, 1.0) * 10.0;
    let k = (x.floor() as usize).min(9);
    let (a, b) = (TURN_FRACTION_DECILES[k], TURN_FRACTION_DECILES[k + 1]);
    a + (b - a) * (x - k as f64)
}

/// `scene` with target `target` alone, in the fixed order: the task the
/// operator performs.
pub fn realised(scene: &Scene, target: usize) -> Scene {
    let mut one = scene.clone();
    one.targets = scene.targets.get(target).cloned().into_iter().collect();
    one.order = GoalOrder::Fixed;
    one
}

/// One trial of `subject` choosing by `choice` in `scene` (of order
/// "any") with `assistance`, the operator's noise seeded by `seed` (module
/// docs).
///
/// # Errors
/// [`TrialError::Scene`] for an invalid scene, [`TrialError::Config`] for
/// a fixed-order scene, a choice of a target it does not have, or invalid
/// trial settings.
pub fn run_choice_trial(
    scene: &Scene,
    choice: &GoalChoice,
    subject: &Subject,
    assistance: &mut dyn Assistance,
    config: &TrialConfig,
    seed: u64,
) -> Result<TrialResult, TrialError> {
    scene.validate()?;
    let n = scene.targets.len();
    if scene.order.is_fixed() {
        return Err(TrialError::Config(
            "a choice trial needs a scene of candidate goals (\"order\": \"any\")".into(),
        ));
    }
    if choice.goal >= n || choice.first.is_some_and(|(k, _)| k >= n) {
        return Err(TrialError::Config(format!(
            "the choice names a target the scene does not have ({n} targets)"
        )));
    }
    config.check()?;
    let task = realised(scene, choice.goal);
    let dt = config.device.dt;
    let operator = match choice.first {
        None => Operator::new(&task, subject, dt, seed),
        Some((first, fraction)) => {
            let mut operator = Operator::new(&realised(scene, first), subject, dt, seed);
            if let Some(goal) = task.goals().first() {
                operator.change_mind(*goal, fraction);
            }
            operator
        }
    };
    Ok(run_with(&task, operator, subject, assistance, config))
}

/// An assistance acting in the scene of candidates, told the progress of
/// the realised task: the chosen target acquired is "a candidate
/// acquired" (home is then goal `targets`), without saying which.
pub struct CandidateProgress<A> {
    /// The assistance.
    pub inner: A,
    /// Targets of the scene of candidates.
    pub candidates: usize,
}

impl<A: Assistance> Assistance for CandidateProgress<A> {
    fn reset(&mut self) {
        self.inner.reset();
    }

    fn task_progress(&mut self, goals_acquired: usize) {
        let acquired = match goals_acquired {
            0 => 0,
            k => self.candidates + k - 1,
        };
        self.inner.task_progress(acquired);
    }

    fn observe(&mut self, t: f64, p: Vec2, v: Vec2, reference: Vec2) -> Option<usize> {
        self.inner.observe(t, p, v, reference)
    }

    fn force(&mut self, t: f64, p: Vec2, v: Vec2, label: usize, dt: f64) -> Vec2 {
        self.inner.force(t, p, v, label, dt)
    }
}
