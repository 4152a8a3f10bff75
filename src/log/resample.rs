//! Resampling irregular timestamps to the model rate, and splitting at gaps.
//!
//! Times are integer nanoseconds so grid points and label changes compare
//! exactly. The grid of a segment starts at its first sample time and steps
//! by `1/rate` (point `k` at `start + round(k · 1e9 / rate)`); values are
//! linearly interpolated between the two neighbouring samples (no
//! anti-aliasing filter: the same point sampling the simulator uses for its
//! 100 Hz recognition stream). Labels are held (the last label at or before
//! a grid point). Positions are differentiated on the grid by central
//! differences (one-sided at the segment ends).

use std::ops::Range;

/// Splits sorted sample times into segments wherever consecutive samples are
/// more than `max_gap_ns` apart; returns index ranges (never empty).
pub fn split_at_gaps(times_ns: &[i64], max_gap_ns: i64) -> Vec<Range<usize>> {
    let mut out = Vec::new();
    let mut start = 0;
    for i in 1..times_ns.len() {
        if times_ns[i] - times_ns[i - 1] > max_gap_ns {
            out.push(start..i);
            start = i;
        }
    }
    if start < times_ns.len() {
        out.push(start..times_ns.len());
    }
    out
}

/// Point `k` of the grid that starts at `start_ns` with rate `rate_hz`:
/// `start + round(k · 1e9 / rate)` ns.
pub fn grid_point(start_ns: i64, k: u64, rate_hz: f64) -> i64 {
    start_ns + (k as f64 * (1e9 / rate_hz)).round() as i64
}

/// Grid times from `start_ns` to `end_ns` inclusive at `rate_hz` (> 0).
pub fn grid(start_ns: i64, end_ns: i64, rate_hz: f64) -> Vec<i64> {
    let mut out = Vec::new();
    let mut k = 0u64;
    loop {
        let t = grid_point(start_ns, k, rate_hz);
        if t > end_ns {
            break;
        }
        out.push(t);
        k += 1;
    }
    out
}

/// Linear interpolation of `values` sampled at sorted, strictly increasing
/// `times_ns`, at sorted `grid_ns` points inside `[times[0], times[last]]`
/// (points outside are clamped to the end values).
pub fn interpolate<const N: usize>(
    times_ns: &[i64],
    values: &[[f64; N]],
    grid_ns: &[i64],
) -> Vec<[f64; N]> {
    let mut out = Vec::with_capacity(grid_ns.len());
    let Some((&first, &last)) = values.first().zip(values.last()) else {
        return out;
    };
    let mut i = 0;
    for &t in grid_ns {
        while i + 1 < times_ns.len() && times_ns[i + 1] <= t {
            i += 1;
        }
        if t <= times_ns[0] {
            out.push(first);
        } else if i + 1 >= times_ns.len() {
            out.push(last);
        } else {
            let (t0, t1) = (times_ns[i], times_ns[i + 1]);
            let w = (t - t0) as f64 / (t1 - t0) as f64;
            let (a, b) = (values[i], values[i + 1]);
            let mut v = [0.0; N];
            for k in 0..N {
                v[k] = a[k] + w * (b[k] - a[k]);
            }
            out.push(v);
        }
    }
    out
}

/// Zero-order hold: for each grid point the last value at or before it
/// (`None` before the first). `times_ns` sorted.
pub fn hold<T: Copy>(times_ns: &[i64], values: &[T], grid_ns: &[i64]) -> Vec<Option<T>> {
    let mut out = Vec::with_capacity(grid_ns.len());
    let mut next = 0;
    for &t in grid_ns {
        while next < times_ns.len() && times_ns[next] <= t {
            next += 1;
        }
        out.push(if next == 0 {
            None
        } else {
            Some(values[next - 1])
        });
    }
    out
}

/// Velocity from positions on a uniform grid of spacing `dt_s`: central
/// differences inside, one-sided differences at the ends; empty for fewer
/// than two points.
pub fn central_difference(positions: &[[f64; 2]], dt_s: f64) -> Vec<[f64; 2]> {
    let n = positions.len();
    if n < 2 {
        return Vec::new();
    }
    let diff = |a: [f64; 2], b: [f64; 2], h: f64| [(b[0] - a[0]) / h, (b[1] - a[1]) / h];
    let mut out = Vec::with_capacity(n);
    out.push(diff(positions[0], positions[1], dt_s));
    for i in 1..n - 1 {
        out.push(diff(positions[i - 1], positions[i + 1], 2.0 * dt_s));
    }
    out.push(diff(positions[n - 2], positions[n - 1], dt_s));
    out
}

/// One point of the grid of a [`StreamResampler`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GridPoint<const N: usize> {
    /// Segment index (0-based; a gap starts the next).
    pub segment: usize,
    /// Index of the point in its segment.
    pub k: u64,
    /// Time, ns ([`grid_point`] of the segment's first sample).
    pub t_ns: i64,
    /// The interpolated value.
    pub value: [f64; N],
}

/// The streaming form of [`split_at_gaps`], [`grid`] and [`interpolate`]:
/// samples in, grid points out as soon as they are known, with the same
/// values bit for bit and memory that does not grow with the length. Call
/// [`StreamResampler::finish`] after the last sample.
#[derive(Debug, Clone)]
pub struct StreamResampler<const N: usize> {
    rate_hz: f64,
    max_gap_ns: i64,
    prev: Option<(i64, [f64; N])>,
    start_ns: i64,
    k: u64,
    segment: usize,
}

impl<const N: usize> StreamResampler<N> {
    /// A resampler to `rate_hz` (> 0) that starts a segment after a gap of
    /// more than `max_gap_ns`.
    pub fn new(rate_hz: f64, max_gap_ns: i64) -> Self {
        Self {
            rate_hz,
            max_gap_ns,
            prev: None,
            start_ns: 0,
            k: 0,
            segment: 0,
        }
    }

    /// The next sample, at a time after the previous one's; calls `out`
    /// for every grid point before it (the point at its own time comes with
    /// the next sample or [`Self::finish`]). Returns the gap `(last before, this)`
    /// in ns when this sample starts a new segment.
    pub fn push(
        &mut self,
        t_ns: i64,
        value: [f64; N],
        out: &mut impl FnMut(GridPoint<N>),
    ) -> Option<(i64, i64)> {
        let mut gap = None;
        match self.prev {
            // A grid point at a sample's own time waits for the next sample,
            // as the batch form interpolates it from that sample (weight 0):
            // the same bits, signed zeros and NaN neighbours included.
            Some((pt, pv)) if t_ns - pt <= self.max_gap_ns => loop {
                let g = grid_point(self.start_ns, self.k, self.rate_hz);
                if g >= t_ns {
                    break;
                }
                let w = (g - pt) as f64 / (t_ns - pt) as f64;
                let value = std::array::from_fn(|i| pv[i] + w * (value[i] - pv[i]));
                self.emit(g, value, out);
            },
            prev => {
                if let Some((pt, _)) = prev {
                    self.end_segment(out);
                    self.segment += 1;
                    gap = Some((pt, t_ns));
                }
                self.start_ns = t_ns;
                self.k = 0;
                self.emit(t_ns, value, out);
            }
        }
        self.prev = Some((t_ns, value));
        gap
    }

    /// Ends the stream: the grid point at the last sample's time, if the
    /// grid has one there. Call it once after the last [`Self::push`].
    pub fn finish(&mut self, out: &mut impl FnMut(GridPoint<N>)) {
        self.end_segment(out);
    }

    /// The grid point at the current segment's last sample, which the
    /// batch form takes as that sample's value.
    fn end_segment(&mut self, out: &mut impl FnMut(GridPoint<N>)) {
        if let Some((pt, pv)) = self.prev {
            if self.k > 0 && grid_point(self.start_ns, self.k, self.rate_hz) == pt {
                self.emit(pt, pv, out);
            }
        }
    }

    fn emit(&mut self, t_ns: i64, value: [f64; N], out: &mut impl FnMut(GridPoint<N>)) {
        out(GridPoint {
            segment: self.segment,
            k: self.k,
            t_ns,
            value,
        });
        self.k += 1;
    }
}

/// The streaming form of [`central_difference`] over the grid points of a
/// [`StreamResampler`]: each point comes out one point late with its
/// velocity (same arithmetic, bit for bit); a segment of one point gives
/// nothing (it is counted in [`Differentiator::dropped`]).
#[derive(Debug, Clone)]
pub struct Differentiator<const N: usize> {
    dt_s: f64,
    /// The last two points of the current segment (older first).
    last: [Option<GridPoint<N>>; 2],
    /// Segments of one point, dropped.
    pub dropped: usize,
}

impl<const N: usize> Differentiator<N> {
    /// Differences on a grid of spacing `dt_s`.
    pub fn new(dt_s: f64) -> Self {
        Self {
            dt_s,
            last: [None, None],
            dropped: 0,
        }
    }

    fn diff(a: [f64; N], b: [f64; N], h: f64) -> [f64; N] {
        std::array::from_fn(|i| (b[i] - a[i]) / h)
    }

    /// The next grid point; calls `out(point, velocity)` for the point
    /// before it (and ends the previous segment when this one starts a new).
    pub fn push(&mut self, p: GridPoint<N>, out: &mut impl FnMut(GridPoint<N>, [f64; N])) {
        if self.last[1].is_some_and(|q| q.segment != p.segment) {
            self.finish(out);
        }
        match self.last {
            [None, Some(q)] => out(q, Self::diff(q.value, p.value, self.dt_s)),
            [Some(a), Some(q)] => out(q, Self::diff(a.value, p.value, 2.0 * self.dt_s)),
            _ => {}
        }
        self.last = [self.last[1], Some(p)];
    }

    /// Ends the current segment: its last point with a one-sided difference.
    pub fn finish(&mut self, out: &mut impl FnMut(GridPoint<N>, [f64; N])) {
        match self.last {
            [Some(a), Some(q)] => out(q, Self::diff(a.value, q.value, self.dt_s)),
            [None, Some(_)] => self.dropped += 1,
            _ => {}
        }
        self.last = [None, None];
    }
}
