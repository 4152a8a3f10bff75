//! One live session: build the system, the node and the recorder, wait for
//! the match, then poses in and forces out until stopped or a bad message;
//! a final zero force in every case once the force topic exists.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use intent_core::Vec2;
use intent_core::goal::MAX_GOALS;
use intent_core::recognizer::MAX_CLASSES;
use intent_system::model::IntentModel;
use intent_system::scene::Scene;
use intent_system::system::System;
use ros2_client::dds::rustdds::mio1::{Events, Poll, Token};

use crate::engine::{EngineError, LiveConfig, LiveLoop, Observer, Sample, Step, Verdict};
use crate::final_zero::with_final_zero;
use crate::input::{Frame, InputError, PoseKind, PoseSample};
use crate::node::{LiveNode, NodeError, Topics};

/// Poll period of the loop when no pose arrives: the watchdog's tick, s.
pub const POLL_PERIOD: Duration = Duration::from_millis(1);

/// Time given to the reliable writer to deliver the final zero force before
/// the node goes away.
pub const FINAL_FLUSH: Duration = Duration::from_millis(200);

/// Everything a session needs besides the model and the scene.
#[derive(Debug, Clone, PartialEq)]
pub struct SessionOptions {
    /// Topics, types, domain, networks.
    pub topics: Topics,
    /// How the driver's values become SI planar values.
    pub frame: Frame,
    /// The loop's settings.
    pub config: LiveConfig,
    /// Longest wait for the driver (pose publisher and force subscriber), s.
    pub match_timeout_s: f64,
}

/// Where a session's recognition samples and arbiter steps go as it runs
/// (`intent live --record FILE.mcap` writes them as an `intent sim` log;
/// the writer lives with the MCAP code, outside this crate). It must only
/// copy a few numbers on the force path.
pub trait Recording: Observer + Send {
    /// Writes what is left and closes it: the number of messages written.
    ///
    /// # Errors
    /// What failed, said for the person running the session.
    fn finish(self: Box<Self>) -> Result<u64, String>;
}

/// Why a session failed.
#[derive(Debug, thiserror::Error)]
pub enum LiveError {
    /// The model does not give a system.
    #[error("the model cannot run: {0}")]
    Model(String),
    /// The loop rejects the system.
    #[error(transparent)]
    Engine(#[from] EngineError),
    /// The ROS 2 side failed.
    #[error(transparent)]
    Node(#[from] NodeError),
    /// The recording failed.
    #[error("the recording failed: {0}")]
    Record(String),
    /// The options do not fit together.
    #[error("{0}")]
    Options(String),
    /// Nobody matched in time.
    #[error(
        "no match within {timeout_s} s: the pose topic {pose} needs a publisher and the force topic {force} a subscriber (is the driver running, on domain {domain}, on this host?)"
    )]
    NoMatch {
        /// The wait, s.
        timeout_s: f64,
        /// Pose topic.
        pose: String,
        /// Force topic.
        force: String,
        /// Domain id.
        domain: u16,
    },
}

/// Latency from a pose taken off the reader to its force written, µs.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Latency {
    /// Poses measured.
    pub count: usize,
    /// Median, µs.
    pub p50_us: f64,
    /// 99th percentile, µs.
    pub p99_us: f64,
    /// Largest, µs.
    pub max_us: f64,
}

/// How a session ended.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Exit {
    /// Stopped by the caller (Ctrl-C, `stop()`).
    Stopped,
    /// A message that is not a usable pose (why).
    BadMessage(String),
}

/// What a session did.
#[derive(Debug, Clone, PartialEq)]
pub struct Report {
    /// Poses taken off the topic.
    pub poses: u64,
    /// Of those, used by the loop.
    pub used: u64,
    /// Of those, ignored as stale, too old, stamped ahead or jumping.
    pub ignored: u64,
    /// Of the ignored, stamped further ahead of the driver's clock offset
    /// than [`LiveConfig::max_lead_s`] (a driver clock that jumped).
    pub ahead: u64,
    /// New segments after gaps.
    pub restarts: u64,
    /// Force messages published (the final zero included).
    pub forces: u64,
    /// Recognition samples.
    pub samples: u64,
    /// Pose → force latency inside the process.
    pub latency: Latency,
    /// Messages written to the recording.
    pub recorded: Option<u64>,
    /// How it ended.
    pub exit: Exit,
}

/// The wall clock, ns since the epoch: the header stamp of the final zero
/// force only (ROS stamps are wall time), never a watchdog's time.
fn wall_ns() -> i64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| i64::try_from(d.as_nanos()).unwrap_or(i64::MAX))
}

/// Records, and remembers the latest sample for the decision topics.
struct Tap {
    recorder: Option<Box<dyn Recording>>,
    new_sample: bool,
    decision: Option<usize>,
    posteriors: [f64; MAX_CLASSES],
    n_classes: usize,
    /// With the model's unknown rule: (statistic, threshold).
    unknown: Option<(f64, f64)>,
    /// The goal posterior, in a scene of candidate goals.
    goals: [f64; MAX_GOALS],
    n_goals: usize,
    samples: u64,
}

impl Observer for Tap {
    fn sample(&mut self, s: &Sample<'_>) {
        self.new_sample = true;
        self.samples += 1;
        self.decision = s.decision;
        self.unknown = s
            .unknown
            .map(|(rule, statistic)| (statistic, rule.threshold));
        self.n_classes = s.posteriors.len().min(MAX_CLASSES);
        for (d, v) in self.posteriors.iter_mut().zip(s.posteriors) {
            *d = *v;
        }
        self.n_goals = s.goal_posterior.len().min(MAX_GOALS);
        for (d, v) in self.goals.iter_mut().zip(s.goal_posterior) {
            *d = *v;
        }
        if let Some(r) = self.recorder.as_mut() {
            r.sample(s);
        }
    }

    fn step(&mut self, step: &Step) {
        if let Some(r) = self.recorder.as_mut() {
            r.step(step);
        }
    }
}

/// Runs a session of `model` in `scene` until `stop` is set or a bad
/// message arrives; `recording` gets every sample and step; `status` hears
/// what the session is doing.
///
/// # Errors
/// [`LiveError`] when the session cannot start; once running, a bad message
/// ends it with a report ([`Exit::BadMessage`]), not an error.
pub fn run(
    model: &IntentModel,
    scene: Option<&Scene>,
    options: &SessionOptions,
    recording: Option<Box<dyn Recording>>,
    stop: &AtomicBool,
    status: &mut dyn FnMut(&str),
) -> Result<Report, LiveError> {
    if scene.is_some() && !options.topics.pose_kind.has_position() {
        return Err(LiveError::Options(
            "a scene needs positions: TwistStamped carries velocities only; drop --scene or use PoseStamped/OmniState".into(),
        ));
    }
    options.topics.check_names()?;
    let system = System::from_model(model, scene).map_err(|e| LiveError::Model(e.to_string()))?;
    let result = model.with_views(|views| -> Result<Report, LiveError> {
        let mut engine = LiveLoop::new(views, system, scene, options.config)?;
        let mut node = LiveNode::create(&options.topics)?;
        status(&format!(
            "waiting for {} (publisher) and {} (subscriber) on domain {}",
            options.topics.pose, options.topics.force, options.topics.domain
        ));
        wait_for_match(&node, options, stop)?;
        status("matched; running");
        let mut tap = Tap {
            recorder: recording,
            new_sample: false,
            decision: None,
            posteriors: [0.0; MAX_CLASSES],
            n_classes: 0,
            unknown: None,
            goals: [0.0; MAX_GOALS],
            n_goals: 0,
            samples: 0,
        };
        let mut report = serve(
            &mut engine,
            &mut node,
            &mut tap,
            model,
            options,
            stop,
            status,
        )?;
        report.samples = tap.samples;
        report.recorded = match tap.recorder.take() {
            Some(r) => Some(r.finish().map_err(LiveError::Record)?),
            None => None,
        };
        Ok(report)
    });
    result.map_err(|e| LiveError::Model(e.to_string()))?
}

fn wait_for_match(
    node: &LiveNode,
    options: &SessionOptions,
    stop: &AtomicBool,
) -> Result<(), LiveError> {
    let start = Instant::now();
    while !node.matched() {
        if stop.load(Ordering::Relaxed) {
            return Ok(());
        }
        if start.elapsed().as_secs_f64() > options.match_timeout_s {
            return Err(LiveError::NoMatch {
                timeout_s: options.match_timeout_s,
                pose: options.topics.pose.clone(),
                force: options.topics.force.clone(),
                domain: options.topics.domain,
            });
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    Ok(())
}

/// The force in the frame of the pose read (the plane's axes) for a
/// planar force, N.
fn device_force(options: &SessionOptions, f: Vec2) -> [f64; 3] {
    options.frame.plane.lift([f.x, f.y])
}

/// The loop proper: until stopped or a bad message. The safety layer runs
/// on this host's monotonic clock (ns since the loop started).
#[allow(clippy::too_many_arguments)]
fn serve(
    engine: &mut LiveLoop<'_, '_>,
    node: &mut LiveNode,
    tap: &mut Tap,
    model: &IntentModel,
    options: &SessionOptions,
    stop: &AtomicBool,
    status: &mut dyn FnMut(&str),
) -> Result<Report, LiveError> {
    let epoch = Instant::now();
    let monotonic_ns = || i64::try_from(epoch.elapsed().as_nanos()).unwrap_or(i64::MAX);
    let mut poll = Poll::new().map_err(|e| NodeError::Read(e.to_string()))?;
    node.pose
        .register(poll.registry(), Token(0))
        .map_err(|e| NodeError::Read(e.to_string()))?;
    let mut events = Events::with_capacity(8);
    let mut latencies: Vec<u32> = Vec::with_capacity(1 << 20);
    let mut report = Report {
        poses: 0,
        used: 0,
        ignored: 0,
        ahead: 0,
        restarts: 0,
        forces: 0,
        samples: 0,
        latency: Latency::default(),
        recorded: None,
        exit: Exit::Stopped,
    };
    let mut serving = Serving {
        engine,
        node,
        poll: &mut poll,
        events: &mut events,
        latencies: &mut latencies,
        report: &mut report,
        last: (0, String::new(), [0.0; 3]),
        monotonic_ns: &monotonic_ns,
    };
    let served = with_final_zero(
        &mut serving,
        |s| serve_poses(s, tap, model, options, stop, status),
        Serving::final_zero,
    );
    served?;
    report.latency = latency(&mut latencies);
    Ok(report)
}

/// The loop's state, borrowed for [`serve_poses`] and the final zero.
struct Serving<'a, 'v, 'm> {
    engine: &'a mut LiveLoop<'v, 'm>,
    node: &'a LiveNode,
    poll: &'a mut Poll,
    events: &'a mut Events,
    latencies: &'a mut Vec<u32>,
    report: &'a mut Report,
    /// Stamp, frame id and raw position of the last pose (the header of
    /// watchdog and final forces).
    last: (i64, String, [f64; 3]),
    monotonic_ns: &'a dyn Fn() -> i64,
}

impl Serving<'_, '_, '_> {
    /// The final zero force, given time to reach the driver.
    fn final_zero(&mut self) {
        self.engine.safety_mut().zero();
        if self
            .node
            .force
            .publish([0.0; 3], wall_ns(), &self.last.1, self.last.2)
            .is_ok()
        {
            self.report.forces += 1;
        }
        std::thread::sleep(FINAL_FLUSH);
    }
}

/// Poses in, forces out, until stopped, a bad message or a reader error.
#[allow(clippy::too_many_arguments)]
fn serve_poses(
    s: &mut Serving<'_, '_, '_>,
    tap: &mut Tap,
    model: &IntentModel,
    options: &SessionOptions,
    stop: &AtomicBool,
    status: &mut dyn FnMut(&str),
) -> Result<(), LiveError> {
    let node = s.node;
    if options.topics.enable.is_some() {
        // No button event yet: the stylus counts as released.
        s.engine.set_enabled(false);
    }
    'session: while !stop.load(Ordering::Relaxed) {
        // Edge-triggered: a timeout or an event, then take everything.
        let _ = s.poll.poll(s.events, Some(POLL_PERIOD));
        if let Some(held) = node.take_enable()? {
            s.engine.set_enabled(held);
        }
        while let Some((sample, frame_id)) = node.pose.take(&options.frame)? {
            let received = Instant::now();
            s.report.poses += 1;
            let pose = match sample {
                Ok(p) => p,
                Err(e) => {
                    s.report.exit = Exit::BadMessage(bad_message(e, &options.topics.pose));
                    break 'session;
                }
            };
            let (verdict, force) = s.engine.on_pose(&pose, (s.monotonic_ns)(), tap);
            count(s.report, verdict);
            if verdict == Verdict::Ahead && s.report.ahead == 1 {
                status(&format!(
                    "a pose stamped more than {} s ahead of the driver's clock offset was ignored (counted in the report)",
                    options.config.max_lead_s
                ));
            }
            publish(node, options, force, &pose, &frame_id, s.report);
            if s.latencies.len() < s.latencies.capacity() {
                s.latencies
                    .push(u32::try_from(received.elapsed().as_nanos()).unwrap_or(u32::MAX));
            }
            s.last = (pose.stamp_ns, frame_id, pose.raw_position);
            if std::mem::take(&mut tap.new_sample) {
                let name = tap.decision.map(|d| decision_name(&model.classes, d));
                node.publish_decision(
                    name,
                    tap.posteriors.get(..tap.n_classes).unwrap_or(&[]),
                    tap.unknown,
                    tap.goals.get(..tap.n_goals).unwrap_or(&[]),
                );
            }
        }
        if let Some(force) = s.engine.safety_mut().on_idle((s.monotonic_ns)()) {
            let f = device_force(options, force);
            if node.force.publish(f, s.last.0, &s.last.1, s.last.2).is_ok() {
                s.report.forces += 1;
            }
        }
    }
    Ok(())
}

/// The decision topic's name of decision `index` among `classes`: any
/// index past the classes is the unknown decision (index C of the
/// recogniser's rule).
fn decision_name(classes: &[String], index: usize) -> &str {
    classes
        .get(index)
        .map_or(intent_system::unknown::UNKNOWN_NAME, String::as_str)
}

fn bad_message(e: InputError, topic: &str) -> String {
    format!("{topic}: {e}")
}

fn count(report: &mut Report, verdict: Verdict) {
    match verdict {
        Verdict::Used => report.used += 1,
        Verdict::Restarted => {
            // The session's first segment is no restart.
            if report.used > 0 {
                report.restarts += 1;
            }
            report.used += 1;
        }
        Verdict::Ahead => {
            report.ignored += 1;
            report.ahead += 1;
        }
        Verdict::NotNewer | Verdict::TooOld | Verdict::Jumped => report.ignored += 1,
    }
}

fn publish(
    node: &LiveNode,
    options: &SessionOptions,
    force: Vec2,
    pose: &PoseSample,
    frame_id: &str,
    report: &mut Report,
) {
    let f = device_force(options, force);
    if node
        .force
        .publish(f, pose.stamp_ns, frame_id, pose.raw_position)
        .is_ok()
    {
        report.forces += 1;
    }
}

/// Percentiles of `ns` (sorted in place), µs.
fn latency(ns: &mut [u32]) -> Latency {
    ns.sort_unstable();
    let at = |q: f64| {
        let i = ((ns.len() as f64 - 1.0) * q).round() as usize;
        ns.get(i).map_or(0.0, |&v| f64::from(v) / 1e3)
    };
    Latency {
        count: ns.len(),
        p50_us: at(0.5),
        p99_us: at(0.99),
        max_us: at(1.0),
    }
}

/// The pose kind's default units unless `units` is given.
pub fn frame_for(
    kind: PoseKind,
    units: Option<crate::input::Units>,
    plane: crate::input::Plane,
) -> Frame {
    Frame {
        scale: units.unwrap_or_else(|| kind.default_units()).scale(),
        plane,
    }
}

/// A flag that Ctrl-C (SIGINT, SIGTERM) sets, for [`run`]'s `stop`.
///
/// # Errors
/// When a handler is already installed in this process.
pub fn stop_on_interrupt() -> Result<std::sync::Arc<AtomicBool>, LiveError> {
    let stop = std::sync::Arc::new(AtomicBool::new(false));
    let flag = std::sync::Arc::clone(&stop);
    ctrlc::set_handler(move || flag.store(true, Ordering::Relaxed))
        .map_err(|e| LiveError::Options(format!("cannot handle Ctrl-C: {e}")))?;
    Ok(stop)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_decision_past_the_classes_is_named_unknown() {
        let classes: Vec<String> = ["following", "aligning"].map(String::from).to_vec();
        assert_eq!(decision_name(&classes, 1), "aligning");
        assert_eq!(decision_name(&classes, 2), "unknown");
    }
}
