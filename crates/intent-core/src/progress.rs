//! Goal progress: how much of the hand's recent path went along the task's
//! reference direction (toward the goal the task waits for, paper eq. 8).
//!
//! Task motion makes progress: following a path, moving to a target and
//! going around an obstacle all carry the hand toward the pending goal, and
//! a virtual fixture only straightens that path. Motion that is not the
//! task does not: a circle, a figure-eight or a scribble covers a long path
//! and returns to where it began, and a reposition jump goes in any
//! direction. The velocity spectra the HMMs see cannot tell these apart
//! (a power spectrum drops the sign of the along-reference velocity, so
//! moving away from the goal looks like moving toward it); this statistic
//! keeps the sign.
//!
//! # Definition
//! The 100 Hz velocity components (v_p along the reference, v_o across
//! it, m/s) are averaged over blocks of `block` samples (one frame hop, so
//! the statistic is fresh at every scoring). A block's mean velocity
//! (v̄_p, v̄_o) damps physiological tremor (8–12 Hz: a 0.08 s mean keeps
//! about 45 % of an 8 Hz tremor's speed, 24 % at 10 Hz and none at
//! 12.5 Hz). Two exponential moving averages over the blocks,
//! with time constant τ = [`GoalProgress::TIME_CONSTANT_S`], give the
//! recent speed toward the goal A = EMA(v̄_p) and the recent speed along
//! the path S = EMA(|v̄|), m/s. With the slack d₀ = [`GoalProgress::SLACK_M`]:
//!
//! ```text
//! progress = (τ·A + d₀) / (τ·S + d₀)      (−1 ≤ progress ≤ 1)
//! ```
//!
//! τ·A and τ·S are the exponentially weighted distance gained toward the
//! goal and path length over about the last τ seconds, m. Moving straight
//! at the goal gives 1; a closed curve gives about d₀ / (τ·S + d₀), near 0;
//! moving away gives about −1. A hand at rest has τ·S of the order of d₀
//! or below and stays well above 0 (about 0.55 with a 0.2 mm tremor at
//! 10 Hz, closer to 1 with less): holding still is stopping, which is task
//! motion (the paper: "when stopping, both velocity components are close
//! to zero").
//!
//! d₀ was chosen on a scan of the tuning seeds 0–1, τ on closed-loop runs
//! of the tuning seeds 0–9 (docs/unknown.md);
//! before the first block, progress is 1.

use crate::block_mean::{rate_or_default, BlockMean};
use crate::math::{exp, hypot};

/// The running goal-progress statistic (module docs). Fixed size, no
/// allocation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GoalProgress {
    blocks: BlockMean,
    decay: f64,
    toward_goal: f64,
    along_path: f64,
}

impl GoalProgress {
    /// τ, the time constant of the moving averages, s.
    pub const TIME_CONSTANT_S: f64 = 1.5;
    /// d₀, the slack added to both distances, m: a path much shorter than
    /// it counts as holding still.
    pub const SLACK_M: f64 = 0.005;
    /// A tracker over blocks of `block_samples` samples (0 counts as 1) at
    /// `sample_rate_hz` (a non-finite or non-positive rate counts as 100 Hz).
    pub fn new(block_samples: usize, sample_rate_hz: f64) -> Self {
        let blocks = BlockMean::new(block_samples);
        let block_s = blocks.block() as f64 / rate_or_default(sample_rate_hz);
        Self {
            blocks,
            decay: exp(-block_s / Self::TIME_CONSTANT_S),
            toward_goal: 0.0,
            along_path: 0.0,
        }
    }

    /// Forgets everything pushed (progress 1 again).
    pub fn reset(&mut self) {
        self.blocks.reset();
        self.toward_goal = 0.0;
        self.along_path = 0.0;
    }

    /// Pushes one sample's components along (`parallel`) and across
    /// (`orthogonal`) the reference, m/s. A non-finite component counts
    /// as 0.
    pub fn push(&mut self, parallel: f64, orthogonal: f64) {
        let Some((p, o)) = self.blocks.push(parallel, orthogonal) else {
            return;
        };
        let speed = hypot(p, o);
        let keep = self.decay;
        self.toward_goal = keep * self.toward_goal + (1.0 - keep) * p;
        self.along_path = keep * self.along_path + (1.0 - keep) * speed;
    }

    /// The statistic, −1 to 1 (module docs).
    pub fn value(&self) -> f64 {
        let tau = Self::TIME_CONSTANT_S;
        (tau * self.toward_goal + Self::SLACK_M) / (tau * self.along_path + Self::SLACK_M)
    }
}
