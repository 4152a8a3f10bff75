//! Where the labels of a recording come from: an interval file
//! ([`intervals`]), the scene's geometry ([`rule`]), or the project's own
//! `intent.Label` channel of an MCAP log.

pub mod intervals;
pub mod rule;

pub use intervals::{IntervalCursor, IntervalError, Intervals};
pub use rule::{LabelRules, SceneLabeller};

/// The labels of a recording.
#[derive(Debug, Clone, PartialEq)]
pub enum LabelSource {
    /// No labels (a recording can then be replayed, not scored or trained on).
    None,
    /// The log's own `intent.Label` channel (simulated logs).
    Log,
    /// An interval file, read.
    Intervals(Intervals),
    /// The rule-based labeller over the recording's scene.
    Scene(LabelRules),
}

/// Puts the labels of `source` into the segments of `stream` (for
/// `replay`, which scores and annotates with them): intervals by each
/// sample's time since the stream's first sample; the scene labeller over
/// each sample's position and velocity in `scene`. [`LabelSource::Log`]
/// keeps the log's own, [`LabelSource::None`] removes them.
///
/// # Errors
/// The scene labeller without a scene or without positions.
pub fn label_stream(
    stream: &mut crate::log::VelocityStream,
    source: &LabelSource,
    scene: Option<&intent_sim::scene::Scene>,
) -> Result<(), String> {
    use intent_core::Vec2;
    let rate = stream.rate_hz;
    let origin = stream.origin_ns;
    match source {
        LabelSource::Log => {}
        LabelSource::None => stream.segments.iter_mut().for_each(|s| s.labels = None),
        LabelSource::Intervals(intervals) => {
            let mut cursor = intervals.cursor();
            for seg in &mut stream.segments {
                let labels = (0..seg.len() as u64)
                    .map(|k| {
                        cursor.at(crate::log::resample::grid_point(seg.start_ns, k, rate) - origin)
                    })
                    .collect();
                seg.labels = Some(labels);
            }
        }
        LabelSource::Scene(rules) => {
            rules.validate()?;
            let scene = scene.ok_or("--label-from-scene needs a scene (--scene FILE, or a log with an intent.Scene channel)")?;
            let mut labeller = SceneLabeller::new(scene, *rules);
            for seg in &mut stream.segments {
                let positions = seg.position.as_ref().ok_or(
                    "--label-from-scene needs positions; this source carries velocities only",
                )?;
                let mut labels = vec![None; seg.len()];
                let mut put = |k: usize, l: u8| labels[k] = Some(l);
                labeller.segment_start(&mut put);
                for (k, (p, v)) in positions.iter().zip(&seg.velocity).enumerate() {
                    let t = (crate::log::resample::grid_point(seg.start_ns, k as u64, rate)
                        - origin) as f64
                        * 1e-9;
                    labeller.push(t, Vec2::new(p[0], p[1]), Vec2::new(v[0], v[1]), k, &mut put);
                }
                labeller.finish(&mut put);
                seg.labels = Some(labels);
            }
        }
    }
    Ok(())
}
