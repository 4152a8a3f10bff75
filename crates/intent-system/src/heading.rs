//! The heading reference of a stream without a scene: the unit direction of
//! the mean of the last `n` recognition-sample velocities, zero when the
//! mean is zero. An approximation: the paper's reference is the task
//! direction, which a stream without a scene does not have; along the
//! heading nearly all motion is "parallel".
//!
//! One ring, one order of summation, for every front end (replay, the servo
//! loop, the live loop, training from logs), so their references agree bit
//! for bit.

use intent_core::geometry::normalize;
use intent_core::Vector;

/// Default averaging time of the heading reference, s (`intent replay
/// --heading-window`, the C set-up, the live loop).
pub const DEFAULT_HEADING_WINDOW_S: f64 = 0.25;

/// The samples a heading over `window_s` seconds holds at `rate_hz`
/// recognition samples per second: at least one.
pub fn heading_samples(window_s: f64, rate_hz: f64) -> usize {
    let n = (window_s * rate_hz).round();
    if n.is_finite() && n >= 1.0 {
        n as usize
    } else {
        1
    }
}

/// The last `n` finite velocities (m/s), planar or 3-D.
#[derive(Debug, Clone)]
pub struct Heading<V> {
    ring: Vec<V>,
    next: usize,
    filled: usize,
}

impl<V: Vector> Heading<V> {
    /// The mean over the last `n` (at least 1) velocities. The only
    /// allocation; pushing never allocates.
    pub fn new(n: usize) -> Self {
        Self {
            ring: vec![V::ZERO; n.max(1)],
            next: 0,
            filled: 0,
        }
    }

    /// Forgets every velocity (a new stream segment).
    pub fn reset(&mut self) {
        self.next = 0;
        self.filled = 0;
    }

    /// Adds `v` (m/s; a non-finite one is skipped) and returns the unit
    /// direction of the mean, zero when the mean is zero.
    pub fn push(&mut self, v: V) -> V {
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
            .fold(V::ZERO, |a, &b| a + b);
        normalize(sum).unwrap_or(V::ZERO)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use intent_core::Vec2;

    #[test]
    fn the_heading_is_the_direction_of_the_last_n_finite_velocities() {
        let mut h = Heading::new(2);
        assert_eq!(h.push(Vec2::ZERO), Vec2::ZERO);
        assert_eq!(h.push(Vec2::new(3.0, 0.0)), Vec2::new(1.0, 0.0));
        // A non-finite velocity is skipped: the ring still holds 0 and 3 x̂.
        assert_eq!(h.push(Vec2::new(f64::NAN, 1.0)), Vec2::new(1.0, 0.0));
        // The zero velocity has left the ring: (3, 0) + (0, 3) → 45°.
        let d = h.push(Vec2::new(0.0, 3.0));
        assert!((d.x - d.y).abs() < 1e-15 && (d.norm() - 1.0).abs() < 1e-15);
        // Opposite velocities: the mean is zero, and so is the heading.
        let mut h = Heading::new(2);
        h.push(Vec2::new(1.0, 0.0));
        assert_eq!(h.push(Vec2::new(-1.0, 0.0)), Vec2::ZERO);
        h.reset();
        assert_eq!(h.push(Vec2::new(0.0, -2.0)), Vec2::new(0.0, -1.0));
    }

    #[test]
    fn a_window_holds_at_least_one_sample() {
        assert_eq!(heading_samples(0.25, 100.0), 25);
        assert_eq!(heading_samples(0.0, 100.0), 1);
        assert_eq!(heading_samples(f64::NAN, 100.0), 1);
        assert_eq!(heading_samples(0.25, f64::INFINITY), 1);
    }
}
