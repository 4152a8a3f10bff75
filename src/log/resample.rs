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
