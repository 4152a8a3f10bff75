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

enum Stage<'s, T> {
    None,
    Log,
    Intervals(IntervalCursor<'s>),
    Scene(SceneLabeller<'s, T>),
}

/// [`label_stream`] sample by sample, for callers that stream: items of
/// type `T` travel with their sample and come out with its label, in
/// order (with the scene labeller up to its `t_rest` late).
pub struct StreamLabeller<'s, T> {
    stage: Stage<'s, T>,
}

impl<'s, T> StreamLabeller<'s, T> {
    /// The labels of `source` for a stream in `scene`, with or without
    /// positions.
    ///
    /// # Errors
    /// As [`label_stream`]: the scene labeller with bad thresholds, without
    /// a scene or without positions.
    pub fn new(
        source: &'s LabelSource,
        scene: Option<&'s intent_sim::scene::Scene>,
        has_positions: bool,
    ) -> Result<Self, String> {
        let stage = match source {
            LabelSource::None => Stage::None,
            LabelSource::Log => Stage::Log,
            LabelSource::Intervals(intervals) => Stage::Intervals(intervals.cursor()),
            LabelSource::Scene(rules) => {
                rules.validate()?;
                let scene = scene.ok_or("--label-from-scene needs a scene (--scene FILE, or a log with an intent.Scene channel)")?;
                if !has_positions {
                    return Err(
                        "--label-from-scene needs positions; this source carries velocities only"
                            .into(),
                    );
                }
                Stage::Scene(SceneLabeller::new(scene, *rules))
            }
        };
        Ok(Self { stage })
    }

    /// Whether the samples get labels (`log_has_labels`: the log's own
    /// label channel has some).
    pub fn has_labels(&self, log_has_labels: bool) -> bool {
        match self.stage {
            Stage::None => false,
            Stage::Log => log_has_labels,
            Stage::Intervals(_) | Stage::Scene(_) => true,
        }
    }

    /// The next sample, `t_ns` after the stream's first (`segment_start`
    /// after a gap), with its position (m), velocity (m/s) and the log's own
    /// label; `out` gets every item whose label is now known.
    #[allow(clippy::too_many_arguments)]
    pub fn push(
        &mut self,
        segment_start: bool,
        t_ns: i64,
        position: Option<intent_core::Vec2>,
        velocity: intent_core::Vec2,
        log_label: Option<u8>,
        item: T,
        out: &mut impl FnMut(T, Option<u8>),
    ) {
        match &mut self.stage {
            Stage::None => out(item, None),
            Stage::Log => out(item, log_label),
            Stage::Intervals(cursor) => out(item, cursor.at(t_ns)),
            Stage::Scene(labeller) => {
                let mut put = |it: T, l: u8| out(it, Some(l));
                if segment_start {
                    labeller.segment_start(&mut put);
                }
                let p = position.unwrap_or(<intent_core::Vec2 as intent_core::Vector>::ZERO);
                labeller.push(t_ns as f64 * 1e-9, p, velocity, item, &mut put);
            }
        }
    }

    /// Hands out what is still held (the end of the stream).
    pub fn finish(&mut self, out: &mut impl FnMut(T, Option<u8>)) {
        if let Stage::Scene(labeller) = &mut self.stage {
            labeller.finish(&mut |it: T, l: u8| out(it, Some(l)));
        }
    }
}
