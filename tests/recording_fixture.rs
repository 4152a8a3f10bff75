//! A generated recording for the long-recording checks (the import
//! bench and the memory test): a hand on a slow Lissajous figure at
//! 1 kHz with a rest every 10 s, and its interval labels.

use std::io::Write;
use std::path::Path;

/// Rows of an hour at 1 kHz.
pub const HOUR_ROWS: u64 = 3_600_000;

/// Writes `rows` rows `t,x,y` at 1 kHz of a hand moving on a slow
/// Lissajous figure with a rest every 10 s (10 cm across, up to about
/// 0.2 m/s), as a recording would look.
pub fn write_recording(path: &Path, rows: u64) {
    let mut w = std::io::BufWriter::new(std::fs::File::create(path).unwrap());
    writeln!(w, "t,x,y").unwrap();
    for i in 0..rows {
        let t = i as f64 * 1e-3;
        let phase = if (t % 10.0) < 1.0 {
            (t / 10.0).floor() * 10.0
        } else {
            t
        };
        let (x, y) = (0.05 * (0.9 * phase).sin(), 0.04 * (1.3 * phase).cos());
        writeln!(w, "{t:.3},{x:.6},{y:.6}").unwrap();
    }
}

/// The interval file of `write_recording`: stopping in each rest, following otherwise.
pub fn write_labels(path: &Path, seconds: u64) {
    let mut w = std::io::BufWriter::new(std::fs::File::create(path).unwrap());
    writeln!(w, "start_s,end_s,label").unwrap();
    for k in 0..seconds / 10 {
        let t = k * 10;
        writeln!(w, "{t},{},stopping\n{},{},following", t + 1, t + 1, t + 10).unwrap();
    }
}
