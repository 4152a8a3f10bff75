//! Stillness: how long the hand has been holding still.
//!
//! A hand at rest is stopping whatever else is around it (the paper: "when
//! stopping, both velocity components are close to zero"), but its
//! spectra are not always read so: the sub-millimetre physiological tremor
//! of a resting hand (8–12 Hz) and its slow wander look, to the HMMs, like
//! the pauses of aligning near a target or a slow start of following, and
//! an aligning decision then pulls a resting hand toward the target. The
//! [`StillRule`] decides its class (stopping) while the hand has been still
//! for long enough, whatever the HMMs score.
//!
//! # Definition
//! The 100 Hz velocity (m/s) is averaged over blocks of `block` samples
//! (one frame hop, so the statistic is fresh at every scoring;
//! [`crate::block_mean`], as the goal progress does), which damps the
//! tremor while keeping any movement that goes somewhere. A block is *still* when the speed of its mean velocity
//! is below the rule's `speed_mps`; [`Stillness::still_s`] is the length of
//! the run of consecutive still blocks ending at the latest complete block,
//! s. It is the same quantity the real-people labelling rule of
//! docs/people.md thresholds (a speed below 0.01 m/s for at least 0.2 s).

use crate::block_mean::{rate_or_default, BlockMean};
use crate::error::Error;
use crate::math::hypot;

/// When the decision is `class` whatever the scores: the hand has been
/// still (every block-mean speed below `speed_mps`) for at least
/// `duration_s`. Checked at every scoring, before the unknown rule (holding
/// still is task motion); the decision then goes through the same
/// hysteresis as any class.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct StillRule {
    /// A block whose mean velocity is slower than this is still, m/s.
    pub speed_mps: f64,
    /// The still run needed, s (whole blocks of one frame hop each, at
    /// least one).
    pub duration_s: f64,
    /// The class decided (the stopping class: index 3 in the paper's order).
    pub class: usize,
}

impl StillRule {
    /// Checks the settings (the class is checked against the model by the
    /// recogniser).
    ///
    /// # Errors
    /// [`Error::OutOfRange`] for a speed that is not finite and > 0, or a
    /// duration that is not finite and ≥ 0.
    pub fn validate(&self) -> Result<(), Error> {
        if !(self.speed_mps.is_finite() && self.speed_mps > 0.0) {
            return Err(Error::OutOfRange {
                what: "still.speed_mps (must be finite and > 0)",
            });
        }
        if !(self.duration_s.is_finite() && self.duration_s >= 0.0) {
            return Err(Error::OutOfRange {
                what: "still.duration_s (must be finite and >= 0)",
            });
        }
        Ok(())
    }
}

/// The running stillness statistic (module docs). Fixed size, no
/// allocation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Stillness {
    blocks: BlockMean,
    block_s: f64,
    speed_mps: f64,
    still_blocks: u64,
}

impl Stillness {
    /// A tracker over blocks of `block_samples` samples (0 counts as 1) at
    /// `sample_rate_hz` (a non-finite or non-positive rate counts as
    /// 100 Hz), a block being still below `speed_mps` (m/s).
    pub fn new(block_samples: usize, sample_rate_hz: f64, speed_mps: f64) -> Self {
        let blocks = BlockMean::new(block_samples);
        Self {
            block_s: blocks.block() as f64 / rate_or_default(sample_rate_hz),
            blocks,
            speed_mps,
            still_blocks: 0,
        }
    }

    /// Forgets everything pushed (no still run).
    pub fn reset(&mut self) {
        self.blocks.reset();
        self.still_blocks = 0;
    }

    /// Pushes one velocity sample's components, m/s. A non-finite
    /// component counts as 0.
    pub fn push(&mut self, x: f64, y: f64) {
        let Some((mean_x, mean_y)) = self.blocks.push(x, y) else {
            return;
        };
        // NaN compares false: an undefined speed is not still.
        self.still_blocks = if hypot(mean_x, mean_y) < self.speed_mps {
            self.still_blocks.saturating_add(1)
        } else {
            0
        };
    }

    /// The run of still blocks ending at the latest complete block, s.
    pub fn still_s(&self) -> f64 {
        self.still_blocks as f64 * self.block_s
    }

    /// True when the run is at least `duration_s` long (to within a
    /// nanosecond, so that a duration of whole blocks is met exactly) and
    /// at least one block.
    pub fn is_still_for(&self, duration_s: f64) -> bool {
        self.still_blocks > 0 && self.still_s() >= duration_s - 1e-9
    }
}
