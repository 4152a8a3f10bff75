//! A driver's pose stamps against this host's monotonic receive clock.
//!
//! Drivers stamp poses with their own clock, often on another host, so a
//! stamp is never compared with this host's wall clock. The offset
//! `stamp − receive time` is tracked instead: its baseline is the largest
//! offset of the accepted poses (the least delayed), let fall by at most
//! [`DRIFT`] of receive time so two clocks that drift apart stay in step.
//! A pose whose offset is more than the loop's lead tolerance above the
//! baseline is stamped in the future; one more than the age limit below it
//! is too old. When the offset moves for good (the driver's clock stepped,
//! or the first pose was the odd one), [`REBASE_POSES`] refused poses in a
//! row within the tolerance of one another make their offset the baseline.

/// Largest fall of the baseline per second of receive time (1 ms/s, far
/// above the drift of quartz clocks, 1e-4 at worst).
pub const DRIFT: f64 = 1e-3;

/// Refused poses in a row, consistent with one another, after which their
/// offset becomes the baseline (100 ms at 1 kHz).
pub const REBASE_POSES: u32 = 100;

/// Where a pose's stamp falls against the baseline.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StampCheck {
    /// Within the limits (or the first pose, or a new baseline).
    Fresh,
    /// Ahead of the baseline by more than the lead tolerance.
    Ahead,
    /// Behind the baseline by more than the age limit.
    Old,
}

/// The tracked offset.
#[derive(Debug, Clone, Default)]
pub struct StampClock {
    /// Baseline of `stamp − receive`, ns, and the receive time it was set at.
    baseline: Option<(i64, i64)>,
    /// Refused poses in a row and the offset of the first of them, ns.
    refused: Option<(u32, i64)>,
}

impl StampClock {
    /// A clock that has seen no pose.
    pub fn new() -> Self {
        Self::default()
    }

    /// Checks a pose stamped `stamp_ns` (driver clock) received at
    /// `receive_ns` (this host's monotonic clock), with the age limit
    /// `max_age_s` and the lead tolerance `max_lead_s`, and takes it into
    /// the baseline when it is fresh.
    pub fn check(
        &mut self,
        stamp_ns: i64,
        receive_ns: i64,
        max_age_s: f64,
        max_lead_s: f64,
    ) -> StampCheck {
        let offset = stamp_ns.saturating_sub(receive_ns);
        let Some((base, set_ns)) = self.baseline else {
            self.baseline = Some((offset, receive_ns));
            return StampCheck::Fresh;
        };
        let fallen = (receive_ns.saturating_sub(set_ns).max(0) as f64 * DRIFT) as i64;
        let base = base.saturating_sub(fallen);
        let ahead_s = offset.saturating_sub(base) as f64 * 1e-9;
        let verdict = if ahead_s > max_lead_s {
            StampCheck::Ahead
        } else if -ahead_s > max_age_s {
            StampCheck::Old
        } else {
            StampCheck::Fresh
        };
        if verdict == StampCheck::Fresh {
            self.refused = None;
            self.baseline = Some((offset.max(base), receive_ns));
            return verdict;
        }
        let tolerance_ns = (max_lead_s.min(max_age_s) * 1e9) as i64;
        self.refused = match self.refused {
            Some((n, first)) if offset.abs_diff(first) <= tolerance_ns.unsigned_abs() => {
                Some((n + 1, first))
            }
            _ => Some((1, offset)),
        };
        if self.refused.is_some_and(|(n, _)| n >= REBASE_POSES) {
            self.refused = None;
            self.baseline = Some((offset, receive_ns));
            return StampCheck::Fresh;
        }
        verdict
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MS: i64 = 1_000_000;

    #[test]
    fn a_clock_on_another_host_is_judged_by_its_offset_not_its_value() {
        let mut c = StampClock::new();
        // The driver's clock is an hour ahead of this host's: no matter.
        let hour = 3_600_000 * MS;
        for k in 0..10 {
            assert_eq!(
                c.check(hour + k * MS, k * MS, 0.05, 0.05),
                StampCheck::Fresh
            );
        }
        // A pose stamped 200 ms ahead of the others is in the future.
        assert_eq!(
            c.check(hour + 210 * MS, 10 * MS, 0.05, 0.05),
            StampCheck::Ahead
        );
        // One that took 100 ms to arrive is too old.
        assert_eq!(
            c.check(hour + 11 * MS, 111 * MS, 0.05, 0.05),
            StampCheck::Old
        );
        assert_eq!(
            c.check(hour + 112 * MS, 112 * MS, 0.05, 0.05),
            StampCheck::Fresh
        );
    }

    #[test]
    fn slow_drift_is_followed_and_a_lasting_step_is_rebased() {
        let mut c = StampClock::new();
        // The driver's clock runs 100 ppm slow: 1 s of poses, 0.1 ms behind.
        for k in 0..10_000i64 {
            let t = k * MS;
            assert_eq!(
                c.check(t - t / 10_000, t, 0.05, 0.05),
                StampCheck::Fresh,
                "{k}"
            );
        }
        // Its clock steps back a second: refused, then taken after the rebase.
        let t0 = 10_000 * MS;
        let mut verdicts = Vec::new();
        for k in 0..REBASE_POSES as i64 + 5 {
            verdicts.push(c.check(t0 + k * MS - 1_000 * MS, t0 + k * MS, 0.05, 0.05));
        }
        let rebased = verdicts.iter().position(|v| *v == StampCheck::Fresh);
        assert_eq!(rebased, Some(REBASE_POSES as usize - 1), "{verdicts:?}");
        assert!(
            verdicts[..REBASE_POSES as usize - 1]
                .iter()
                .all(|v| *v == StampCheck::Old)
        );
        assert!(
            verdicts[REBASE_POSES as usize..]
                .iter()
                .all(|v| *v == StampCheck::Fresh)
        );
    }
}
