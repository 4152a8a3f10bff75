//! The heading reference of a session without a scene: the direction of
//! the mean of the last `n` recognition-sample velocities (zero when the
//! mean is zero). It is `intent replay --reference heading`'s rule, with the
//! same ring and the same order of summation, so a recorded session
//! replays to the same bits (`tests/live.rs` checks this against
//! `intent::replay::References`).

use intent_core::geometry::normalize;
use intent_core::{Vec2, Vector};

/// The last `n` finite velocities, m/s.
#[derive(Debug, Clone)]
pub struct Heading {
    ring: Vec<Vec2>,
    next: usize,
    filled: usize,
}

impl Heading {
    /// A heading over `window_s` seconds at `rate_hz` samples per second
    /// (at least one sample).
    pub fn new(window_s: f64, rate_hz: f64) -> Self {
        let n = (window_s * rate_hz).round().max(1.0) as usize;
        Self {
            ring: vec![Vec2::ZERO; n],
            next: 0,
            filled: 0,
        }
    }

    /// Forgets every velocity (a new stream segment).
    pub fn reset(&mut self) {
        self.next = 0;
        self.filled = 0;
    }

    /// Takes the sample's velocity `v` (m/s; a non-finite one is skipped)
    /// and returns the unit reference direction.
    pub fn push(&mut self, v: Vec2) -> Vec2 {
        if v.is_finite() {
            if let Some(slot) = self.ring.get_mut(self.next) {
                *slot = v;
            }
            self.next = (self.next + 1) % self.ring.len().max(1);
            self.filled = (self.filled + 1).min(self.ring.len());
        }
        let sum = self
            .ring
            .get(..self.filled)
            .unwrap_or(&[])
            .iter()
            .fold(Vec2::ZERO, |a, &b| a + b);
        normalize(sum).unwrap_or(Vec2::ZERO)
    }
}
