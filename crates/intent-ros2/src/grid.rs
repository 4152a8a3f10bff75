//! The recognition grid of a stream segment, fed one pose at a time: point
//! `k` lies at `start + round(k · 1e9 / rate)` ns on the header stamps
//! (the grid of `intent::log::resample`, which `tests/live.rs` compares
//! point for point), and values between two poses are interpolated
//! linearly, so the recogniser sees the samples `intent replay` would
//! compute from the same stamps.

/// A segment's grid.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Grid {
    start_ns: i64,
    next_k: u64,
    period_ns: f64,
}

/// One grid point that fell due.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GridPoint {
    /// Its time, ns on the header stamps.
    pub t_ns: i64,
    /// Interpolation weight of the newer pose (1: exactly at its stamp).
    pub weight: f64,
    /// Whether the point is the newer pose's own stamp.
    pub at_pose: bool,
}

impl Grid {
    /// A grid starting at `start_ns` (the segment's first stamp) at
    /// `rate_hz` samples per second (> 0).
    pub fn new(start_ns: i64, rate_hz: f64) -> Self {
        Self {
            start_ns,
            next_k: 0,
            period_ns: 1e9 / rate_hz,
        }
    }

    fn point(&self, k: u64) -> i64 {
        self.start_ns + (k as f64 * self.period_ns).round() as i64
    }

    /// The next grid point in `(t0_ns, t1_ns]` (the previous pose's stamp
    /// and the new one's), or `None` when the rest lies after `t1_ns`.
    /// Call until `None` for each new pose.
    pub fn next_in(&mut self, t0_ns: i64, t1_ns: i64) -> Option<GridPoint> {
        let t = self.point(self.next_k);
        if t > t1_ns {
            return None;
        }
        self.next_k += 1;
        let weight = if t1_ns > t0_ns && t < t1_ns {
            (t - t0_ns) as f64 / (t1_ns - t0_ns) as f64
        } else {
            1.0
        };
        Some(GridPoint {
            t_ns: t,
            weight,
            at_pose: t == t1_ns,
        })
    }
}

/// `a + w · (b − a)` per component: the interpolation of
/// `intent::log::resample::interpolate`.
pub fn lerp(a: [f64; 2], b: [f64; 2], w: f64) -> [f64; 2] {
    [a[0] + w * (b[0] - a[0]), a[1] + w * (b[1] - a[1])]
}
