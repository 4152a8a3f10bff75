//! A generated ROS 2 bag for the long-log checks (the log benches and the
//! memory test): PoseStamped at 1 kHz in zstd chunks of 1 MiB, as rosbag2
//! writes them, of a hand on a slow planar circle with jittered stamps.

use std::collections::BTreeMap;
use std::io::BufWriter;
use std::path::Path;

/// Messages of an hour at 1 kHz.
pub const HOUR_MESSAGES: u64 = 3_600_000;
/// Sample period of the generated log, ns.
const PERIOD_NS: u64 = 1_000_000;
/// First stamp, ns (2023-11-14, like the synthetic sample file).
const T0_NS: u64 = 1_700_000_000_000_000_000;

/// Little-endian CDR PoseStamped with frame_id "world" (84 bytes), laid out
/// as the Python `mcap-ros2-support` writer does (see tests/data).
fn pose_cdr(out: &mut Vec<u8>, t_ns: u64, p: [f64; 3]) {
    out.clear();
    out.extend_from_slice(&[0, 1, 0, 0]);
    out.extend_from_slice(&((t_ns / 1_000_000_000) as i32).to_le_bytes());
    out.extend_from_slice(&((t_ns % 1_000_000_000) as u32).to_le_bytes());
    out.extend_from_slice(&6u32.to_le_bytes());
    out.extend_from_slice(b"world\0");
    out.extend_from_slice(&[0; 6]); // align the float64s to 8 (body offset 24)
    for v in p.into_iter().chain([0.0, 0.0, 0.0, 1.0]) {
        out.extend_from_slice(&v.to_le_bytes());
    }
}

/// Writes `messages` poses at 1 kHz on `/device/pose` (stamps ±0.2 ms
/// around the grid, log time = stamp); `tilt` adds a z that follows x, so
/// the motion is 3-D.
pub fn write_pose_bag(path: &Path, messages: u64, tilt: f64) {
    write_poses(path, messages, |i| {
        let jitter = (i * 7919 % 401) as i64 - 200;
        let t = (T0_NS + i * PERIOD_NS).wrapping_add_signed(jitter * 1000);
        let s = i as f64 * 1e-3;
        let x = 0.05 * (0.5 * s).cos();
        (t, [x, 0.05 * (0.5 * s).sin(), 0.001 + tilt * x])
    });
}

/// Writes `messages` poses on `/device/pose`: message `i` is `pose(i)`,
/// its stamp (ns, also the log time) and position (m).
pub fn write_poses(path: &Path, messages: u64, pose: impl Fn(u64) -> (u64, [f64; 3])) {
    let file = std::fs::File::create(path).unwrap();
    let mut w = mcap::WriteOptions::new()
        .profile("ros2")
        .compression(Some(mcap::Compression::Zstd))
        .compression_threads(0)
        .create(BufWriter::new(file))
        .unwrap();
    let schema = w
        .add_schema(
            "geometry_msgs/msg/PoseStamped",
            "ros2msg",
            b"std_msgs/Header header\ngeometry_msgs/Pose pose\n",
        )
        .unwrap();
    let ch = w
        .add_channel(schema, "/device/pose", "cdr", &BTreeMap::new())
        .unwrap();
    let mut buf = Vec::with_capacity(84);
    for i in 0..messages {
        let (t, p) = pose(i);
        pose_cdr(&mut buf, t, p);
        let header = mcap::records::MessageHeader {
            channel_id: ch,
            sequence: i as u32,
            log_time: t,
            publish_time: t,
        };
        w.write_to_known_channel(&header, &buf).unwrap();
    }
    w.finish().unwrap();
}
