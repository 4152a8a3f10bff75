//! `intent live --record FILE.mcap`: the session written as it runs, in the channels of
//! an `intent sim` log (`intent_sim::record`), so `intent replay FILE.mcap`
//! replays it:
//! - `/intent/device` (`intent.DeviceState`) and `/device/pose` at every
//!   recognition sample: the grid position and the velocity the recogniser
//!   was given;
//! - `/intent/recogniser` (`intent.RecogniserOutput`, with the model's
//!   unknown rule its statistic and threshold) and
//!   `/intent/assistance` (`intent.AssistanceForce`, the force published
//!   for the pose that completed the sample) at every sample;
//! - with a scene: `/intent/scene`, the Foxglove scene, and `/intent/task`
//!   (the goals acquired that the sample's reference used);
//! - `/intent/servo` (`intent.ServoStep`) at every pose: the arbiter's input
//!   and the published force;
//! - `/intent/live/force` ([`LIVE_FORCE`]) at every pose: the arbiter's
//!   force next to the published one and whether the pose started a
//!   segment, so that a replay's forces (the arbiter's) can be held against
//!   what went out where the safety layer (watchdog ramp, rate limit)
//!   changed them.
//!
//! Log times are the header stamps (ns); the messages' `t` fields are
//! seconds since the session's first stamp. Encoding and writing run on
//! their own thread so the force path only copies a few numbers into a
//! channel. The file is written in 64 KiB chunks: a crash loses the last
//! chunk at most.

use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::sync::mpsc;
use std::thread::JoinHandle;

use intent_core::recognizer::UnknownRule;
use intent_ros2::engine::{Observer, Sample, Step};
use intent_ros2::Recording;
use intent_sim::record::{self, ServoStep, TaskSample, TrialScene, CLASSES};

/// What the safety layer made of the arbiter's force at one pose: time (s),
/// the arbiter's force and the published force (N, the model's plane), and
/// whether the pose started a stream segment (the first pose, or the first
/// after a gap: recogniser and arbiter restarted).
pub const LIVE_FORCE: record::ChannelSpec = record::ChannelSpec {
    topic: "/intent/live/force",
    schema_name: "intent.LiveForce",
    schema: r##"{
  "$schema": "https://json-schema.org/draft/2020-12/schema",
  "title": "intent.LiveForce",
  "description": "One pose of an intent live session: the arbiter's force and the force published after the safety layer (clamp, rate limit, watchdog ramp), SI units, the model's plane.",
  "type": "object",
  "properties": {
    "t": {"type": "number", "description": "The pose's stamp in seconds since the session's first stamp"},
    "arbiter_force": {"$ref": "#/$defs/vec2", "description": "The arbiter's force in newtons"},
    "force": {"$ref": "#/$defs/vec2", "description": "The force published in newtons"},
    "segment_start": {"type": "boolean", "description": "The pose started a stream segment (recogniser and arbiter restarted)"}
  },
  "required": ["t", "arbiter_force", "force", "segment_start"],
  "$defs": {
    "vec2": {
      "type": "object",
      "properties": {"x": {"type": "number"}, "y": {"type": "number"}},
      "required": ["x", "y"]
    }
  }
}
"##,
};

fn live_force_message(t: f64, step: &Step) -> Vec<u8> {
    serde_json::json!({
        "t": t,
        "arbiter_force": {"x": step.arbiter_force.x, "y": step.arbiter_force.y},
        "force": {"x": step.force.x, "y": step.force.y},
        "segment_start": step.segment_start,
    })
    .to_string()
    .into_bytes()
}

/// A recognition sample as recorded.
#[derive(Debug, Clone, Copy)]
struct SampleEvent {
    t_ns: i64,
    position: [f64; 2],
    velocity: [f64; 2],
    reference: [f64; 2],
    decision: Option<usize>,
    posterior: [f64; CLASSES],
    log_likelihood: [f64; CLASSES],
    task: Option<(usize, f64)>,
    unknown: Option<(UnknownRule, f64)>,
}

enum Event {
    Sample(SampleEvent),
    Step(Step),
}

/// Why a recording failed.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    /// The file cannot be created or written.
    #[error("{}: {detail}", path.display())]
    Write {
        /// The file.
        path: PathBuf,
        /// What failed.
        detail: String,
    },
}

/// The recorder: an [`Observer`] that hands events to the writer thread.
pub struct Recorder {
    tx: Option<mpsc::Sender<Event>>,
    thread: Option<JoinHandle<Result<u64, RecordError>>>,
}

impl Recorder {
    /// Creates `path` and starts the writer thread; `scene` is written
    /// first when given.
    ///
    /// # Errors
    /// [`RecordError::Write`] when the file or its header cannot be written.
    pub fn create(path: &Path, scene: Option<TrialScene>) -> Result<Self, RecordError> {
        let fail = |detail: String| RecordError::Write {
            path: path.to_path_buf(),
            detail,
        };
        let file = File::create(path).map_err(|e| fail(e.to_string()))?;
        let writer =
            Writer::new(BufWriter::new(file), scene.as_ref()).map_err(|e| fail(e.to_string()))?;
        let (tx, rx) = mpsc::channel();
        let owned = path.to_path_buf();
        let thread = std::thread::Builder::new()
            .name("intent-record".into())
            .spawn(move || {
                writer.run(rx, scene).map_err(|e| RecordError::Write {
                    path: owned,
                    detail: e.to_string(),
                })
            })
            .map_err(|e| fail(e.to_string()))?;
        Ok(Self {
            tx: Some(tx),
            thread: Some(thread),
        })
    }

    /// Writes what is left and closes the file; the number of messages.
    ///
    /// # Errors
    /// [`RecordError::Write`] from the writer thread.
    pub fn finish(mut self) -> Result<u64, RecordError> {
        self.tx = None;
        match self.thread.take().map(JoinHandle::join) {
            Some(Ok(result)) => result,
            Some(Err(_)) | None => Err(RecordError::Write {
                path: PathBuf::new(),
                detail: "the writer thread stopped".into(),
            }),
        }
    }

    fn send(&self, event: Event) {
        // A failed writer reports at `finish`; the force path goes on.
        if let Some(tx) = &self.tx {
            let _ = tx.send(event);
        }
    }
}

impl Recording for Recorder {
    fn finish(self: Box<Self>) -> Result<u64, String> {
        Recorder::finish(*self).map_err(|e| e.to_string())
    }
}

impl Observer for Recorder {
    fn sample(&mut self, s: &Sample<'_>) {
        let mut posterior = [0.0; CLASSES];
        let mut log_likelihood = [f64::NEG_INFINITY; CLASSES];
        for (d, v) in posterior.iter_mut().zip(s.posteriors) {
            *d = *v;
        }
        for (d, v) in log_likelihood.iter_mut().zip(s.log_likelihoods) {
            *d = *v;
        }
        self.send(Event::Sample(SampleEvent {
            t_ns: s.t_ns,
            position: [s.position.x, s.position.y],
            velocity: [s.velocity.x, s.velocity.y],
            reference: [s.reference.x, s.reference.y],
            decision: s.decision,
            posterior,
            log_likelihood,
            task: s.task,
            unknown: s.unknown,
        }));
    }

    fn step(&mut self, step: &Step) {
        self.send(Event::Step(*step));
    }
}

/// The recording of a session to `path` (`None`: no recording), with
/// `scene` written first when given: what `intent live --record` and
/// Python's `LiveSession(record=...)` hand the session.
///
/// # Errors
/// [`RecordError::Write`] when the file or its header cannot be written.
pub fn recording(
    path: Option<&Path>,
    scene: Option<&intent_sim::scene::Scene>,
) -> Result<Option<Box<dyn Recording>>, RecordError> {
    match path {
        Some(path) => Ok(Some(Box::new(Recorder::create(
            path,
            scene.map(intent_sim::to_log::trial_scene),
        )?))),
        None => Ok(None),
    }
}

/// Channel ids of the recording.
struct Ids {
    scene: Option<(u16, u16)>,
    device: u16,
    pose: u16,
    force: u16,
    recogniser: u16,
    task: Option<u16>,
    servo: u16,
    live_force: u16,
}

struct Writer {
    out: mcap::Writer<BufWriter<File>>,
    ids: Ids,
    first_ns: Option<i64>,
    messages: u64,
    /// Samples waiting for the force of the pose that completed them.
    waiting: Vec<SampleEvent>,
}

impl Writer {
    fn new(w: BufWriter<File>, scene: Option<&TrialScene>) -> Result<Self, mcap::McapError> {
        let mut out = record::write_options().create(w)?;
        let scene_ids = match scene {
            Some(_) => Some((
                record::add_channel(&mut out, &record::SCENE)?,
                record::add_channel(&mut out, &record::FOXGLOVE_SCENE)?,
            )),
            None => None,
        };
        let ids = Ids {
            scene: scene_ids,
            device: record::add_channel(&mut out, &record::DEVICE_STATE)?,
            pose: record::add_channel(&mut out, &record::POSE)?,
            force: record::add_channel(&mut out, &record::ASSISTANCE_FORCE)?,
            recogniser: record::add_channel(&mut out, &record::RECOGNISER_OUTPUT)?,
            task: match scene {
                Some(_) => Some(record::add_channel(&mut out, &record::TASK)?),
                None => None,
            },
            servo: record::add_channel(&mut out, &record::SERVO)?,
            live_force: record::add_channel(&mut out, &LIVE_FORCE)?,
        };
        Ok(Self {
            out,
            ids,
            first_ns: None,
            messages: 0,
            waiting: Vec::with_capacity(16),
        })
    }

    fn put(&mut self, channel: u16, t_ns: i64, data: &[u8]) -> Result<(), mcap::McapError> {
        let log_time = u64::try_from(t_ns).unwrap_or(0);
        let header = mcap::records::MessageHeader {
            channel_id: channel,
            sequence: u32::try_from(self.messages).unwrap_or(u32::MAX),
            log_time,
            publish_time: log_time,
        };
        self.messages += 1;
        self.out.write_to_known_channel(&header, data)
    }

    fn seconds(&self, t_ns: i64) -> f64 {
        t_ns.saturating_sub(self.first_ns.unwrap_or(t_ns)) as f64 / 1e9
    }

    fn run(
        mut self,
        rx: mpsc::Receiver<Event>,
        scene: Option<TrialScene>,
    ) -> Result<u64, mcap::McapError> {
        for event in rx {
            let t_ns = match &event {
                Event::Sample(s) => s.t_ns,
                Event::Step(s) => s.t_ns,
            };
            if self.first_ns.is_none() {
                self.first_ns = Some(t_ns);
                if let (Some(scene), Some((a, b))) = (&scene, self.ids.scene) {
                    self.put(a, t_ns, &record::scene_message(scene))?;
                    self.put(b, t_ns, &record::foxglove_scene_message(0.0, scene))?;
                }
            }
            match event {
                Event::Sample(s) => self.waiting.push(s),
                Event::Step(step) => self.step(&step)?,
            }
        }
        self.out.finish()?;
        Ok(self.messages)
    }

    fn step(&mut self, step: &Step) -> Result<(), mcap::McapError> {
        let force = [step.force.x, step.force.y];
        let waiting = std::mem::take(&mut self.waiting);
        for s in &waiting {
            let t = self.seconds(s.t_ns);
            let ids = (
                self.ids.device,
                self.ids.pose,
                self.ids.force,
                self.ids.recogniser,
            );
            self.put(
                ids.0,
                s.t_ns,
                &record::device_state_message(t, s.position, s.velocity),
            )?;
            self.put(ids.1, s.t_ns, &record::pose_message(t, s.position))?;
            self.put(ids.2, s.t_ns, &record::force_message(t, force))?;
            self.put(
                ids.3,
                s.t_ns,
                &record::recogniser_message(
                    t,
                    s.decision,
                    &s.posterior,
                    &s.log_likelihood,
                    s.unknown,
                ),
            )?;
            if let (Some(id), Some((segment, progress))) = (self.ids.task, s.task) {
                let task = TaskSample {
                    t,
                    segment,
                    progress,
                    reference: s.reference,
                    servo: Vec::new(),
                };
                self.put(id, s.t_ns, &record::task_message(&task))?;
            }
        }
        self.waiting = waiting;
        self.waiting.clear();
        let servo = ServoStep {
            t: self.seconds(step.t_ns),
            dt: step.dt,
            position: [step.position.x, step.position.y],
            velocity: [step.velocity.x, step.velocity.y],
            goals_acquired: step.goals_acquired,
            force,
        };
        self.put(self.ids.servo, step.t_ns, &record::servo_message(&servo))?;
        let live = live_force_message(servo.t, step);
        self.put(self.ids.live_force, step.t_ns, &live)
    }
}
