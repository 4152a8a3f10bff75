//! Assistance toward a goal the person chooses: a law evaluated toward each
//! candidate goal (the fixture along the straight path from the movement's
//! start to the goal, the goal's attractive field) and combined by weights
//! ([`GoalDirected`]), and the two ways of weighting a goal posterior
//! ([`GoalArbitration`]).
//!
//! With one-hot weights the law is exactly the single-goal law in the view
//! {path: start → goal, that goal as the only target}: the fixed-order
//! scene's view of its pending goal.

use super::{ActiveLaw, EffectorState, Law, LawOutput, Scene, Sphere};
use crate::geometry::{Vec2, Vector};
use crate::Error;

/// How the goal posterior weights the goal-directed laws.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "snake_case"))]
pub enum GoalArbitration {
    /// Policy blending (Dragan & Srinivasa 2013): the law toward the most
    /// probable goal alone, scaled by its confidence above chance,
    /// a = (c − 1/n)/(1 − 1/n) for its probability c among n goals (0
    /// while the posterior is uniform, 1 when certain; one goal: 1), ramped
    /// from a confidence threshold t: α = clamp((a − t)/(1 − t), 0, 1),
    /// nothing below t (Dragan & Srinivasa's "timid" arbitration). The
    /// default, chosen on the tuning seeds of the three-goal scene
    /// (docs/goals.md): with t = 0.2 against [`Posterior`](Self::Posterior)
    /// it reduced time by 30.5 % against 23.0 %, did a seventeenth of the
    /// work against the hand (4.0 against 67 mJ per trial) and pulled
    /// toward a wrong goal with 7 % of its goal-directed impulse against
    /// 50 %, for 7 points less path-error reduction (28.6 % against
    /// 35.7 %). Without the threshold (t = 0) it gained 1.6 points of time
    /// for 85 % more work against the hand and 13 % toward a wrong goal.
    #[default]
    MostProbable,
    /// Every goal's law weighted by its probability: the force expected
    /// under the posterior, which pulls toward no goal in particular while
    /// the person is undecided.
    Posterior,
}

impl GoalArbitration {
    /// The weight of each goal's law for `posterior` (one probability per
    /// goal) with the [`MostProbable`](Self::MostProbable) confidence
    /// threshold `confidence_threshold` (dimensionless, in [0, 1); the
    /// posterior arbitration ignores its value, but it is still checked),
    /// written to
    /// `out[..posterior.len()]` and returned.
    ///
    /// # Errors
    /// [`Error::Empty`] for an empty posterior; [`Error::BufferTooSmall`]
    /// when `out` is shorter than it; [`Error::NonFinite`] or
    /// [`Error::OutOfRange`] for a probability that is not finite or is
    /// negative, or a threshold outside [0, 1) (`out` is then unchanged).
    pub fn weights<'o>(
        self,
        posterior: &[f64],
        confidence_threshold: f64,
        out: &'o mut [f64],
    ) -> Result<&'o [f64], Error> {
        check_weights("goal posterior", posterior)?;
        check_confidence_threshold(confidence_threshold)?;
        let n = posterior.len();
        let available = out.len();
        let Some(out) = out.get_mut(..n) else {
            return Err(Error::BufferTooSmall {
                what: "goal weights",
                required: n,
                actual: available,
            });
        };
        match self {
            Self::Posterior => out.copy_from_slice(posterior),
            Self::MostProbable => {
                let (best, c) = crate::goal::most_probable(posterior);
                let chance = 1.0 / n as f64;
                let above_chance = if n > 1 {
                    ((c - chance) / (1.0 - chance)).clamp(0.0, 1.0)
                } else {
                    1.0
                };
                let t = confidence_threshold;
                let confidence = ((above_chance - t) / (1.0 - t)).clamp(0.0, 1.0);
                for (k, w) in out.iter_mut().enumerate() {
                    *w = if k == best { confidence } else { 0.0 };
                }
            }
        }
        Ok(out)
    }
}

/// The confidence above chance at which [`GoalArbitration::MostProbable`]
/// starts to act, dimensionless (docs/goals.md: chosen on the tuning seeds
/// of the three-goal scene).
pub const DEFAULT_CONFIDENCE_THRESHOLD: f64 = 0.2;

/// Checks a [`GoalArbitration::weights`] confidence threshold: finite, in [0, 1).
///
/// # Errors
/// [`Error::OutOfRange`] otherwise.
pub fn check_confidence_threshold(threshold: f64) -> Result<(), Error> {
    if (0.0..1.0).contains(&threshold) {
        Ok(())
    } else {
        Err(Error::OutOfRange {
            what: "goal confidence threshold (must be in [0, 1))",
        })
    }
}

/// Every weight finite and ≥ 0, at least one.
fn check_weights(what: &'static str, weights: &[f64]) -> Result<(), Error> {
    if weights.is_empty() {
        return Err(Error::Empty { what });
    }
    if let Some(index) = weights.iter().position(|w| !w.is_finite()) {
        return Err(Error::NonFinite { what, index });
    }
    if weights.iter().any(|&w| w < 0.0) {
        return Err(Error::OutOfRange { what });
    }
    Ok(())
}

/// A law toward candidate goals (module docs): `law` evaluated for each goal
/// `g` in the view {path: `start` → centre of `goals[g]`, target
/// `goals[g]`, the scene's obstacles}, the forces summed with `weights`.
///
/// The scene the arbiter passes in gives only its obstacles; its path and
/// targets are replaced by each goal's. The active law reported is the
/// heaviest goal's (ties: the lower index), with a target field's index
/// being that goal's index in `goals`, so a change of the heaviest goal
/// while aligning starts a blend; a fixture's label does not name its goal,
/// and the caller restarts the blend ([`super::Arbiter::restart_blend`])
/// when a jump of the weights (not the posterior's continuous change) moves
/// the fixture to another goal. All weights zero: no force, no law.
#[derive(Clone, Copy)]
pub struct GoalDirected<'a, V: Vector = Vec2> {
    /// The single-goal law (the fixture, a target field).
    pub law: &'a dyn Law<V>,
    /// Where the movement toward the goals began, m.
    pub start: V,
    /// The candidate goals, m.
    pub goals: &'a [Sphere<V>],
    /// One weight per goal, ≥ 0 ([`GoalArbitration::weights`]).
    pub weights: &'a [f64],
}

impl<V: Vector> Law<V> for GoalDirected<'_, V> {
    fn evaluate(
        &self,
        state: &EffectorState<V>,
        scene: &Scene<'_, V>,
    ) -> Result<LawOutput<V>, Error> {
        if self.weights.len() != self.goals.len() {
            return Err(Error::LengthMismatch {
                what: "goal weights",
                expected: self.goals.len(),
                actual: self.weights.len(),
            });
        }
        check_weights("goal weights", self.weights)?;
        let mut force = V::ZERO;
        let mut active = ActiveLaw::None;
        let mut heaviest = 0.0;
        for (index, (goal, &weight)) in self.goals.iter().zip(self.weights).enumerate() {
            if weight == 0.0 {
                continue;
            }
            let path = [self.start, goal.centre];
            let view = Scene::new(&path, core::slice::from_ref(goal), scene.obstacles);
            let out = self.law.evaluate(state, &view)?;
            force += out.force * weight;
            if weight > heaviest {
                heaviest = weight;
                active = match out.active {
                    ActiveLaw::TargetField { .. } => ActiveLaw::TargetField { index },
                    other => other,
                };
            }
        }
        Ok(LawOutput { force, active })
    }
}
