//! Which goal? Goal inference scored on recordings in a scene of
//! candidate goals (`"order": "any"`).
//!
//! The truth is the goal the labels name (an interval file's `goal`
//! field), else the last goal entered: the target whose disc held the last
//! sample that was inside any target (for a mouse reach, the button
//! clicked). It is an outcome and feeds nothing the inference sees. Per
//! recording, from the movement's onset (the first sample at least
//! [`ONSET_M`] from the first) to its last sample:
//! - whether the most probable goal is the reached one at each of
//!   [`FRACTIONS`] of that time (the sample nearest onset + f·(end − onset)
//!   in sample count);
//! - the time from onset to the sample from which the prediction stays
//!   right to the end (0 when right from onset; none when it is wrong at
//!   the end).
//!
//! Recordings that never enter a target, or never move [`ONSET_M`], are
//! not scored. Pooled over recordings: the share right at each fraction
//! with its 95 % bootstrap interval over recordings, and the median and
//! 90th percentile (nearest rank) of the times to stay right
//! ([`super::score::pool_goals`]).
//!
//! The score needs the whole movement (its end fixes the fractions), so
//! [`GoalSamples`] keeps every sample's time, position and prediction (32
//! bytes a sample) for recordings in scenes of candidate goals only.

use intent_core::{Vec2, Vector};
use intent_sim::scene::Scene;
use serde::Serialize;

/// Movement onset: the hand this far from its first position, m (10 px of
/// the mousetrap screen at 0.27 mm per pixel).
pub const ONSET_M: f64 = 0.0027;

/// Fractions of each movement (onset → last sample) at which the
/// prediction is scored.
pub const FRACTIONS: [f64; 4] = [0.25, 0.5, 0.75, 0.9];

/// One recording's goal score (module docs).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct GoalScore {
    /// The goal reached (target index).
    pub reached: usize,
    /// Whether the most probable goal was the reached one at each of [`FRACTIONS`].
    pub right_at_fraction: [bool; FRACTIONS.len()],
    /// From onset to staying right, s (none: wrong at the end).
    pub time_to_stay_right_s: Option<f64>,
}

/// The samples of one recording the score needs, gathered while walking.
#[derive(Debug, Default)]
pub struct GoalSamples {
    t_s: Vec<f64>,
    positions: Vec<Vec2>,
    predicted: Vec<usize>,
}

impl GoalSamples {
    /// One sample with a position and an inferred goal.
    pub fn push(&mut self, t_s: f64, position: Vec2, predicted: usize) {
        self.t_s.push(t_s);
        self.positions.push(position);
        self.predicted.push(predicted);
    }

    /// The score in `scene` (module docs) with the truth the target named
    /// `truth` (none: the last goal entered), or `None` when the recording
    /// cannot be scored.
    pub fn score(&self, scene: &Scene, truth: Option<usize>) -> Option<GoalScore> {
        let reached = truth.or_else(|| self.last_goal_entered(scene))?;
        let first = *self.positions.first()?;
        let onset = self
            .positions
            .iter()
            .position(|p| (*p - first).norm() >= ONSET_M)?;
        let end = self.positions.len() - 1;
        let at = |f: f64| onset + (f * (end - onset) as f64).round() as usize;
        let right_at_fraction = FRACTIONS.map(|f| self.predicted[at(f)] == reached);
        let last_wrong = (onset..=end).rev().find(|&i| self.predicted[i] != reached);
        let time_to_stay_right_s = match last_wrong {
            None => Some(0.0),
            Some(i) if i == end => None,
            Some(i) => Some(self.t_s[i + 1] - self.t_s[onset]),
        };
        Some(GoalScore {
            reached,
            right_at_fraction,
            time_to_stay_right_s,
        })
    }

    fn last_goal_entered(&self, scene: &Scene) -> Option<usize> {
        self.positions.iter().rev().find_map(|p| {
            scene
                .targets
                .iter()
                .position(|t| (*p - t.center).norm() <= t.radius)
        })
    }
}
