//! MCAP recording of trials: JSON messages with JSON schemas, plus the
//! Foxglove schemas `foxglove.SceneUpdate` and `foxglove.PoseInFrame`, so the
//! Foxglove app shows the scene and the motion without plugins.
//!
//! A trial is handed over as a plain [`TrialLog`]; [`write_trial`] turns it
//! into an MCAP stream and [`write_trial_file`] writes it atomically to a path.
//! Every channel and schema is documented in `docs/mcap.md`; the topic, schema
//! name and schema text of each channel are the [`ChannelSpec`] constants
//! below, so readers (the root package's `log` module) use the same names.
//!
//! Units: metres, seconds, newtons. Time `t` of a sample becomes the MCAP log
//! and publish time `round(t · 1e9)` nanoseconds (so t = 0 is the Unix epoch;
//! Foxglove shows it as 1970-01-01) and is also stored as the exact `f64` in
//! every per-sample message. Chunks are small ([`CHUNK_SIZE`]) and chunk CRCs
//! are on, so a crash loses little and corruption is detected.

use std::collections::BTreeMap;
use std::fmt;
use std::fs::{self, File};
use std::io::{BufWriter, Seek, Write};
use std::path::{Path, PathBuf};

use intent_core::recognizer::UnknownRule;
use serde_json::{json, Value};

/// Number of intent classes in a recorded trial (paper §2: following,
/// aligning, avoiding, stopping).
pub const CLASSES: usize = 4;

/// Class names by label index (0 following, 1 aligning, 2 avoiding, 3 stopping).
pub const CLASS_NAMES: [&str; CLASSES] = ["following", "aligning", "avoiding", "stopping"];

/// Target uncompressed chunk size in bytes: a crash loses at most about this much.
pub const CHUNK_SIZE: u64 = 64 * 1024;

/// The coordinate frame every recorded pose and scene entity is in.
pub const FRAME_ID: &str = "world";

/// Schema encoding of every channel written here.
pub const SCHEMA_ENCODING: &str = "jsonschema";

/// Message encoding of every channel written here.
pub const MESSAGE_ENCODING: &str = "json";

/// One channel of a trial log: topic, schema name and the JSON Schema text.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ChannelSpec {
    /// MCAP topic.
    pub topic: &'static str,
    /// MCAP schema name (the JSON Schema's `title`).
    pub schema_name: &'static str,
    /// JSON Schema text stored as the schema data.
    pub schema: &'static str,
}

/// Device state per sample: time (s), position (m), velocity (m/s).
pub const DEVICE_STATE: ChannelSpec = ChannelSpec {
    topic: "/intent/device",
    schema_name: "intent.DeviceState",
    schema: r##"{
  "$schema": "https://json-schema.org/draft/2020-12/schema",
  "title": "intent.DeviceState",
  "description": "Planar end-effector state of the haptic device at one sample (SI units, frame 'world').",
  "type": "object",
  "properties": {
    "t": {"type": "number", "description": "Sample time in seconds since the start of the trial"},
    "position": {"$ref": "#/$defs/vec2", "description": "End-effector position in metres"},
    "velocity": {"$ref": "#/$defs/vec2", "description": "End-effector velocity in metres per second"}
  },
  "required": ["t", "position", "velocity"],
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

/// Assistance force per sample: time (s), force (N) applied by the device.
pub const ASSISTANCE_FORCE: ChannelSpec = ChannelSpec {
    topic: "/intent/force",
    schema_name: "intent.AssistanceForce",
    schema: r##"{
  "$schema": "https://json-schema.org/draft/2020-12/schema",
  "title": "intent.AssistanceForce",
  "description": "Planar assistance force commanded to the haptic device at one sample (frame 'world').",
  "type": "object",
  "properties": {
    "t": {"type": "number", "description": "Sample time in seconds since the start of the trial"},
    "force": {
      "type": "object",
      "description": "Force in newtons",
      "properties": {"x": {"type": "number"}, "y": {"type": "number"}},
      "required": ["x", "y"]
    }
  },
  "required": ["t", "force"]
}
"##,
};

/// The posterior over a scene's candidate goals per sample (scenes of
/// `"order": "any"`; `intent_core::goal`).
pub const GOAL_POSTERIOR: ChannelSpec = ChannelSpec {
    topic: "/intent/goal",
    schema_name: "intent.GoalPosterior",
    schema: r##"{
  "$schema": "https://json-schema.org/draft/2020-12/schema",
  "title": "intent.GoalPosterior",
  "description": "Which of the scene's candidate goals the hand is heading for, inferred from the motion so far, at one sample.",
  "type": "object",
  "properties": {
    "t": {"type": "number", "description": "Sample time in seconds since the start of the trial"},
    "posterior": {"type": "array", "items": {"type": "number", "minimum": 0, "maximum": 1}, "description": "P(goal | motion so far) per target, in the scene's order"},
    "most_probable": {"type": "integer", "minimum": 0, "description": "Index of the most probable target"},
    "confidence": {"type": "number", "minimum": 0, "maximum": 1, "description": "Its probability"}
  },
  "required": ["t", "posterior", "most_probable", "confidence"]
}
"##,
};

/// The `intent.GoalPosterior` message for one sample (JSON bytes); the
/// first of equally probable goals is the most probable.
pub fn goal_message(t: f64, posterior: &[f64]) -> Vec<u8> {
    let (best, confidence) = intent_core::goal::most_probable(posterior);
    json!({"t": t, "posterior": posterior, "most_probable": best, "confidence": confidence})
        .to_string()
        .into_bytes()
}

/// Ground-truth intent label per sample: class index and name.
pub const LABEL: ChannelSpec = ChannelSpec {
    topic: "/intent/label",
    schema_name: "intent.Label",
    schema: r##"{
  "$schema": "https://json-schema.org/draft/2020-12/schema",
  "title": "intent.Label",
  "description": "Ground-truth motion intention of the (synthetic) operator at one sample.",
  "type": "object",
  "properties": {
    "t": {"type": "number", "description": "Sample time in seconds since the start of the trial"},
    "class": {"type": "integer", "minimum": 0, "maximum": 3, "description": "0 following, 1 aligning, 2 avoiding, 3 stopping"},
    "name": {"enum": ["following", "aligning", "avoiding", "stopping"]}
  },
  "required": ["t", "class", "name"]
}
"##,
};

/// Recogniser output per sample: decision, posterior, per-class log-likelihood.
pub const RECOGNISER_OUTPUT: ChannelSpec = ChannelSpec {
    topic: "/intent/recogniser",
    schema_name: "intent.RecogniserOutput",
    schema: r##"{
  "$schema": "https://json-schema.org/draft/2020-12/schema",
  "title": "intent.RecogniserOutput",
  "description": "Output of the online HMM recogniser at one sample. Decisions: 0 following, 1 aligning, 2 avoiding, 3 stopping, 4 unknown (none of the four: the model's unknown rule).",
  "type": "object",
  "properties": {
    "t": {"type": "number", "description": "Sample time in seconds since the start of the trial"},
    "decision": {"type": ["integer", "null"], "minimum": 0, "maximum": 4, "description": "Recognised class (4: unknown), null before the first decision"},
    "decision_name": {"type": ["string", "null"]},
    "posterior": {"type": "array", "items": {"type": "number"}, "minItems": 4, "maxItems": 4, "description": "Posterior probability per class"},
    "log_likelihood": {"type": "array", "items": {"type": ["number", "null"]}, "minItems": 4, "maxItems": 4, "description": "Natural-log likelihood of the current window per class; null means -infinity (probability zero)"},
    "unknown_statistic": {"type": ["number", "null"], "description": "Only with an unknown rule: the rule's statistic at the latest scoring (nats per frame, a share 0 to 1, or -1 to 1 for goal progress); null before the first scoring"},
    "unknown_threshold": {"type": "number", "description": "Only with an unknown rule: its threshold; a window whose statistic is below it is unknown"}
  },
  "required": ["t", "decision", "posterior", "log_likelihood"]
}
"##,
};

/// Scene geometry in the project's own exact form (read back by `replay`).
pub const SCENE: ChannelSpec = ChannelSpec {
    topic: "/intent/scene",
    schema_name: "intent.Scene",
    schema: r##"{
  "$schema": "https://json-schema.org/draft/2020-12/schema",
  "title": "intent.Scene",
  "description": "Planar task scene of a trial (metres, frame 'world').",
  "type": "object",
  "properties": {
    "frame_id": {"type": "string"},
    "path": {"type": "array", "items": {"$ref": "#/$defs/vec2"}, "description": "Nominal path vertices"},
    "targets": {"type": "array", "items": {"$ref": "#/$defs/circle"}, "description": "Object and destination"},
    "obstacles": {"type": "array", "items": {"$ref": "#/$defs/circle"}},
    "end_effector_radius": {"type": "number", "description": "Radius of the end-effector in metres"}
  },
  "required": ["frame_id", "path", "targets", "obstacles", "end_effector_radius"],
  "$defs": {
    "vec2": {
      "type": "object",
      "properties": {"x": {"type": "number"}, "y": {"type": "number"}},
      "required": ["x", "y"]
    },
    "circle": {
      "type": "object",
      "properties": {
        "name": {"type": "string"},
        "centre": {"$ref": "#/$defs/vec2"},
        "radius": {"type": "number", "description": "metres"}
      },
      "required": ["name", "centre", "radius"]
    }
  }
}
"##,
};

/// The scene for Foxglove's 3D panel: targets, obstacles (spheres) and the path (line strip).
pub const FOXGLOVE_SCENE: ChannelSpec = ChannelSpec {
    topic: "/scene",
    schema_name: "foxglove.SceneUpdate",
    schema: include_str!("../schemas/foxglove.SceneUpdate.json"),
};

/// The end-effector pose per sample for Foxglove's 3D panel.
pub const POSE: ChannelSpec = ChannelSpec {
    topic: "/device/pose",
    schema_name: "foxglove.PoseInFrame",
    schema: include_str!("../schemas/foxglove.PoseInFrame.json"),
};

/// Task progress per sample: what the recogniser's reference direction was
/// computed from in the live run (see `intent_sim::trial::ProgressTracker`).
/// Written only by [`write_trial_with_task`], after the [`CHANNELS`].
pub const TASK: ChannelSpec = ChannelSpec {
    topic: "/intent/task",
    schema_name: "intent.TaskProgress",
    schema: r##"{
  "$schema": "https://json-schema.org/draft/2020-12/schema",
  "title": "intent.TaskProgress",
  "description": "Progress of the task along the nominal path at one sample, and the reference direction the recogniser was given.",
  "type": "object",
  "properties": {
    "t": {"type": "number", "description": "Sample time in seconds since the start of the trial"},
    "segment": {"type": "integer", "minimum": 0, "description": "Current nominal path segment; segment i ends at goal i (targets in order, then home); equals the number of goals acquired"},
    "progress": {"type": "number", "minimum": 0, "description": "Progress along the path: segment + projection parameter on it (monotone)"},
    "reference": {
      "type": "object",
      "description": "Unit reference direction handed to the recogniser (zero when undefined)",
      "properties": {"x": {"type": "number"}, "y": {"type": "number"}},
      "required": ["x", "y"]
    }
  },
  "required": ["t", "segment", "progress", "reference"]
}
"##,
};

/// The servo loop per 1 ms step: what the live arbiter was given and what it
/// returned, so a replay can run it at the servo rate and reproduce the
/// recorded forces (`intent::replay`). Written only by
/// [`write_trial_with_task`] when the task samples carry servo steps, after
/// [`TASK`].
pub const SERVO: ChannelSpec = ChannelSpec {
    topic: "/intent/servo",
    schema_name: "intent.ServoStep",
    schema: r##"{
  "$schema": "https://json-schema.org/draft/2020-12/schema",
  "title": "intent.ServoStep",
  "description": "One servo step (1 kHz) of the closed loop: the end-effector state before the step, the task progress the assistance was told and the assistance force applied during the step (SI units, frame 'world').",
  "type": "object",
  "properties": {
    "t": {"type": "number", "description": "Time at the start of the step in seconds since the start of the trial"},
    "dt": {"type": "number", "exclusiveMinimum": 0, "description": "Length of the step in seconds (the period handed to the arbiter)"},
    "position": {"$ref": "#/$defs/vec2", "description": "End-effector position before the step in metres"},
    "velocity": {"$ref": "#/$defs/vec2", "description": "End-effector velocity before the step in metres per second"},
    "goals_acquired": {"type": "integer", "minimum": 0, "description": "Goals acquired before the step (targets in order, then home); goal goals_acquired is the pending one"},
    "force": {"$ref": "#/$defs/vec2", "description": "Assistance force applied during the step in newtons"}
  },
  "required": ["t", "dt", "position", "velocity", "goals_acquired", "force"],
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

/// Every channel of a trial log, in the order they are registered.
pub const CHANNELS: [ChannelSpec; 7] = [
    SCENE,
    FOXGLOVE_SCENE,
    DEVICE_STATE,
    POSE,
    ASSISTANCE_FORCE,
    LABEL,
    RECOGNISER_OUTPUT,
];

/// A circle of the scene (target or obstacle).
#[derive(Debug, Clone, PartialEq)]
pub struct Circle {
    /// Name shown in Foxglove and kept in the log (e.g. "object", "destination").
    pub name: String,
    /// Centre in metres.
    pub centre: [f64; 2],
    /// Radius in metres (> 0).
    pub radius: f64,
}

/// The planar scene geometry of a trial.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TrialScene {
    /// Nominal path vertices in metres.
    pub path: Vec<[f64; 2]>,
    /// Targets (object, destination).
    pub targets: Vec<Circle>,
    /// Obstacles.
    pub obstacles: Vec<Circle>,
    /// End-effector radius in metres.
    pub end_effector_radius: f64,
}

/// One sample of a trial.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrialSample {
    /// Time in seconds since the start of the trial (≥ 0, non-decreasing).
    pub t: f64,
    /// End-effector position in metres.
    pub position: [f64; 2],
    /// End-effector velocity in metres per second.
    pub velocity: [f64; 2],
    /// Assistance force in newtons.
    pub force: [f64; 2],
    /// Ground-truth class index: 0 following, 1 aligning, 2 avoiding, 3 stopping.
    pub label: u8,
    /// Recogniser decision (class index), `None` before the first decision.
    pub decision: Option<usize>,
    /// Posterior probability per class.
    pub posterior: [f64; CLASSES],
    /// Natural-log likelihood per class; `f64::NEG_INFINITY` is allowed
    /// (recorded as JSON `null`).
    pub log_likelihood: [f64; CLASSES],
}

/// One servo step of the live loop (the [`SERVO`] channel).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ServoStep {
    /// Time at the start of the step in seconds.
    pub t: f64,
    /// Length of the step in seconds (> 0): the period the arbiter was given.
    pub dt: f64,
    /// End-effector position before the step in metres.
    pub position: [f64; 2],
    /// End-effector velocity before the step in metres per second.
    pub velocity: [f64; 2],
    /// Goals acquired before the step (goal `goals_acquired` is pending).
    pub goals_acquired: usize,
    /// Assistance force applied during the step in newtons.
    pub force: [f64; 2],
}

/// Task progress at one sample (the [`TASK`] channel), with the servo steps
/// that followed it (the [`SERVO`] channel).
#[derive(Debug, Clone, PartialEq)]
pub struct TaskSample {
    /// Sample time in seconds; equal to the matching [`TrialSample::t`].
    pub t: f64,
    /// Nominal path segment (= goals acquired so far).
    pub segment: usize,
    /// Progress along the path, segment + s.
    pub progress: f64,
    /// Unit reference direction given to the recogniser (zero when undefined).
    pub reference: [f64; 2],
    /// The servo steps from this sample up to the next one, in time order,
    /// the step taken at this sample first; empty when the trial kept no
    /// per-step records (then no [`SERVO`] channel is written).
    pub servo: Vec<ServoStep>,
}

/// A whole trial: scene and samples.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TrialLog {
    /// Scene geometry.
    pub scene: TrialScene,
    /// Samples in time order.
    pub samples: Vec<TrialSample>,
}

/// Why a trial could not be recorded.
#[derive(Debug)]
#[non_exhaustive]
pub enum RecordError {
    /// The trial log itself is invalid (non-finite value, label out of range,
    /// time going backwards); the text says which sample and field.
    InvalidLog(String),
    /// The MCAP writer failed.
    Mcap(mcap::McapError),
    /// Creating, writing or renaming the output file failed.
    Io {
        /// The file concerned.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
}

impl fmt::Display for RecordError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::InvalidLog(why) => write!(f, "invalid trial log: {why}"),
            Self::Mcap(e) => write!(f, "MCAP writer: {e}"),
            Self::Io { path, source } => write!(f, "{}: {source}", path.display()),
        }
    }
}

impl std::error::Error for RecordError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            Self::InvalidLog(_) => None,
            Self::Mcap(e) => Some(e),
            Self::Io { source, .. } => Some(source),
        }
    }
}

impl From<mcap::McapError> for RecordError {
    fn from(e: mcap::McapError) -> Self {
        Self::Mcap(e)
    }
}

fn vec2(v: [f64; 2]) -> Value {
    json!({"x": v[0], "y": v[1]})
}

fn finite_or_null(v: f64) -> Value {
    if v.is_finite() {
        json!(v)
    } else {
        Value::Null
    }
}

/// Converts a time in seconds to MCAP nanoseconds (rounded); the caller has
/// checked `t` is finite and ≥ 0.
fn nanos(t: f64) -> u64 {
    // Saturating float-to-int conversion: times beyond ~584 years clamp.
    (t * 1e9).round() as u64
}

fn timestamp(t: f64) -> Value {
    let ns = nanos(t);
    json!({"sec": ns / 1_000_000_000, "nsec": ns % 1_000_000_000})
}

/// The `intent.DeviceState` message for one sample (JSON bytes).
pub fn device_state_message(t: f64, position: [f64; 2], velocity: [f64; 2]) -> Vec<u8> {
    json!({"t": t, "position": vec2(position), "velocity": vec2(velocity)})
        .to_string()
        .into_bytes()
}

/// The `intent.AssistanceForce` message for one sample (JSON bytes, force in N).
pub fn force_message(t: f64, force: [f64; 2]) -> Vec<u8> {
    json!({"t": t, "force": vec2(force)})
        .to_string()
        .into_bytes()
}

/// The `intent.Label` message for one sample (JSON bytes). `class` must be < 4.
pub fn label_message(t: f64, class: u8) -> Vec<u8> {
    let name = CLASS_NAMES.get(usize::from(class)).copied().unwrap_or("");
    json!({"t": t, "class": class, "name": name})
        .to_string()
        .into_bytes()
}

/// The `intent.RecogniserOutput` message for one sample (JSON bytes);
/// non-finite log-likelihoods are written as `null` (meaning −∞). With
/// `unknown` = (the model's rule, its statistic at the latest scoring) the
/// message also carries `unknown_statistic` (null when not finite) and
/// `unknown_threshold`.
pub fn recogniser_message(
    t: f64,
    decision: Option<usize>,
    posterior: &[f64; CLASSES],
    log_likelihood: &[f64; CLASSES],
    unknown: Option<(UnknownRule, f64)>,
) -> Vec<u8> {
    let name = decision.and_then(crate::unknown::decision_name);
    let mut message = json!({
        "t": t,
        "decision": decision,
        "decision_name": name,
        "posterior": posterior.to_vec(),
        "log_likelihood": log_likelihood.iter().map(|&v| finite_or_null(v)).collect::<Vec<_>>(),
    });
    if let Some((rule, statistic)) = unknown {
        message["unknown_statistic"] = finite_or_null(statistic);
        message["unknown_threshold"] = json!(rule.threshold);
    }
    message.to_string().into_bytes()
}

/// The `foxglove.PoseInFrame` message of the end-effector at time `t` (s),
/// position in metres (z = 0, identity orientation).
pub fn pose_message(t: f64, position: [f64; 2]) -> Vec<u8> {
    json!({
        "timestamp": timestamp(t),
        "frame_id": FRAME_ID,
        "pose": planar_pose(position),
    })
    .to_string()
    .into_bytes()
}

fn circle_json(c: &Circle) -> Value {
    json!({"name": c.name, "centre": vec2(c.centre), "radius": c.radius})
}

/// The `intent.Scene` message (JSON bytes).
pub fn scene_message(scene: &TrialScene) -> Vec<u8> {
    json!({
        "frame_id": FRAME_ID,
        "path": scene.path.iter().map(|&p| vec2(p)).collect::<Vec<_>>(),
        "targets": scene.targets.iter().map(circle_json).collect::<Vec<_>>(),
        "obstacles": scene.obstacles.iter().map(circle_json).collect::<Vec<_>>(),
        "end_effector_radius": scene.end_effector_radius,
    })
    .to_string()
    .into_bytes()
}

/// The `intent.TaskProgress` message for one sample (JSON bytes).
pub fn task_message(task: &TaskSample) -> Vec<u8> {
    json!({
        "t": task.t,
        "segment": task.segment,
        "progress": task.progress,
        "reference": vec2(task.reference),
    })
    .to_string()
    .into_bytes()
}

/// The `intent.ServoStep` message of one servo step (JSON bytes).
pub fn servo_message(step: &ServoStep) -> Vec<u8> {
    json!({
        "t": step.t,
        "dt": step.dt,
        "position": vec2(step.position),
        "velocity": vec2(step.velocity),
        "goals_acquired": step.goals_acquired,
        "force": vec2(step.force),
    })
    .to_string()
    .into_bytes()
}

/// A Foxglove pose at (x, y, 0) with the identity orientation.
fn planar_pose(p: [f64; 2]) -> Value {
    json!({
        "position": {"x": p[0], "y": p[1], "z": 0.0},
        "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0},
    })
}

fn sphere_entity(t: f64, id: &str, c: &Circle, rgba: [f64; 4]) -> Value {
    let d = 2.0 * c.radius;
    entity(
        t,
        id,
        vec![json!({
            "pose": planar_pose(c.centre),
            "size": {"x": d, "y": d, "z": d},
            "color": {"r": rgba[0], "g": rgba[1], "b": rgba[2], "a": rgba[3]},
        })],
        vec![],
    )
}

fn entity(t: f64, id: &str, spheres: Vec<Value>, lines: Vec<Value>) -> Value {
    json!({
        "timestamp": timestamp(t),
        "frame_id": FRAME_ID,
        "id": id,
        "lifetime": {"sec": 0, "nsec": 0},
        "frame_locked": false,
        "metadata": [],
        "arrows": [], "cubes": [], "spheres": spheres, "cylinders": [],
        "lines": lines, "triangles": [], "texts": [], "models": [],
    })
}

/// The `foxglove.SceneUpdate` message showing the scene at time `t` (s):
/// targets as translucent green spheres, obstacles as red spheres, the path
/// as a grey line strip (lifetime 0 = forever).
pub fn foxglove_scene_message(t: f64, scene: &TrialScene) -> Vec<u8> {
    let mut entities = Vec::new();
    let path_points: Vec<Value> = scene
        .path
        .iter()
        .map(|p| json!({"x": p[0], "y": p[1], "z": 0.0}))
        .collect();
    entities.push(entity(
        t,
        "path",
        vec![],
        vec![json!({
            "type": 0,
            "pose": planar_pose([0.0, 0.0]),
            "thickness": 0.001,
            "scale_invariant": false,
            "points": path_points,
            "color": {"r": 0.6, "g": 0.6, "b": 0.6, "a": 1.0},
            "colors": [],
            "indices": [],
        })],
    ));
    for (i, c) in scene.targets.iter().enumerate() {
        entities.push(sphere_entity(
            t,
            &format!("target/{i}/{}", c.name),
            c,
            [0.2, 0.8, 0.3, 0.5],
        ));
    }
    for (i, c) in scene.obstacles.iter().enumerate() {
        entities.push(sphere_entity(
            t,
            &format!("obstacle/{i}/{}", c.name),
            c,
            [0.9, 0.2, 0.2, 0.7],
        ));
    }
    json!({"deletions": [], "entities": entities})
        .to_string()
        .into_bytes()
}

fn check_finite(what: &str, i: usize, v: &[f64]) -> Result<(), RecordError> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(RecordError::InvalidLog(format!(
            "sample {i}: {what} is not finite ({v:?})"
        )))
    }
}

/// Checks the log can be recorded exactly (see [`RecordError::InvalidLog`]).
///
/// # Errors
/// [`RecordError::InvalidLog`] naming the first offending sample and field.
pub fn validate(log: &TrialLog) -> Result<(), RecordError> {
    let s = &log.scene;
    let bad_scene = |why: String| Err(RecordError::InvalidLog(format!("scene: {why}")));
    if !(s.end_effector_radius.is_finite() && s.end_effector_radius >= 0.0) {
        return bad_scene(format!("end-effector radius {} m", s.end_effector_radius));
    }
    if s.path.iter().flatten().any(|v| !v.is_finite()) {
        return bad_scene("path vertex not finite".into());
    }
    for c in s.targets.iter().chain(&s.obstacles) {
        if !(c.centre.iter().all(|v| v.is_finite()) && c.radius.is_finite() && c.radius > 0.0) {
            return bad_scene(format!("circle `{}` has a bad centre or radius", c.name));
        }
    }
    let mut last_t = 0.0;
    for (i, x) in log.samples.iter().enumerate() {
        if !(x.t.is_finite() && x.t >= last_t) {
            return Err(RecordError::InvalidLog(format!(
                "sample {i}: time {} s is not finite, negative or before {last_t} s",
                x.t
            )));
        }
        last_t = x.t;
        check_finite("position", i, &x.position)?;
        check_finite("velocity", i, &x.velocity)?;
        check_finite("force", i, &x.force)?;
        check_finite("posterior", i, &x.posterior)?;
        if usize::from(x.label) >= CLASSES {
            return Err(RecordError::InvalidLog(format!(
                "sample {i}: label {} is not a class index (0..4)",
                x.label
            )));
        }
        if x.decision.is_some_and(|d| d > CLASSES) {
            return Err(RecordError::InvalidLog(format!(
                "sample {i}: decision {:?} is neither a class index (0..4) nor unknown (4)",
                x.decision
            )));
        }
        if x.log_likelihood
            .iter()
            .any(|&v| v.is_nan() || v == f64::INFINITY)
        {
            return Err(RecordError::InvalidLog(format!(
                "sample {i}: log-likelihood {:?} is NaN or +inf",
                x.log_likelihood
            )));
        }
    }
    Ok(())
}

/// Checks that `task` is empty or holds one finite sample per log sample,
/// at the same times, and that the servo steps of each lie between its time
/// and the next sample's, in increasing time, with finite values and a
/// positive finite step length.
///
/// # Errors
/// [`RecordError::InvalidLog`] naming the first offending task sample or
/// servo step.
pub fn validate_task(log: &TrialLog, task: &[TaskSample]) -> Result<(), RecordError> {
    if task.is_empty() {
        return Ok(());
    }
    if task.len() != log.samples.len() {
        return Err(RecordError::InvalidLog(format!(
            "{} task samples for {} samples",
            task.len(),
            log.samples.len()
        )));
    }
    for (i, (k, s)) in task.iter().zip(&log.samples).enumerate() {
        if k.t.to_bits() != s.t.to_bits() {
            return Err(RecordError::InvalidLog(format!(
                "task sample {i}: time {} s differs from the sample's {} s",
                k.t, s.t
            )));
        }
        check_finite("task progress", i, &[k.progress])?;
        check_finite("task reference", i, &k.reference)?;
    }
    validate_servo(task)
}

fn validate_servo(task: &[TaskSample]) -> Result<(), RecordError> {
    let mut last: Option<f64> = None;
    for (i, k) in task.iter().enumerate() {
        let end = task.get(i + 1).map_or(f64::INFINITY, |next| next.t);
        for (j, step) in k.servo.iter().enumerate() {
            let bad = |why: String| {
                Err(RecordError::InvalidLog(format!(
                    "sample {i}: servo step {j} at {} s: {why}",
                    step.t
                )))
            };
            if !(step.t.is_finite() && step.t >= k.t && step.t < end) {
                return bad(format!(
                    "time is not finite or outside the sample's interval [{} s, {end} s)",
                    k.t
                ));
            }
            if last.is_some_and(|l| step.t <= l) {
                return bad("time does not increase".into());
            }
            last = Some(step.t);
            if !(step.dt.is_finite() && step.dt > 0.0) {
                return bad(format!("step length {} s is not positive", step.dt));
            }
            check_finite("servo position", i, &step.position)?;
            check_finite("servo velocity", i, &step.velocity)?;
            check_finite("servo force", i, &step.force)?;
        }
    }
    Ok(())
}

/// Writer options used for every trial log: zstd, [`CHUNK_SIZE`] chunks,
/// chunk CRCs on, single-threaded compression (deterministic bytes).
pub fn write_options() -> mcap::WriteOptions {
    mcap::WriteOptions::new()
        .profile("")
        .library(concat!("intent-sim/", env!("CARGO_PKG_VERSION")))
        .compression(Some(mcap::Compression::Zstd))
        .compression_threads(0)
        .chunk_size(Some(CHUNK_SIZE))
        .calculate_chunk_crcs(true)
}

/// Registers a [`ChannelSpec`] on a writer; returns its channel id.
///
/// # Errors
/// The MCAP writer's error.
pub fn add_channel<W: Write + Seek>(
    writer: &mut mcap::Writer<W>,
    spec: &ChannelSpec,
) -> Result<u16, mcap::McapError> {
    let schema = writer.add_schema(spec.schema_name, SCHEMA_ENCODING, spec.schema.as_bytes())?;
    writer.add_channel(schema, spec.topic, MESSAGE_ENCODING, &BTreeMap::new())
}

/// Writes a trial as MCAP to `w` (see the module docs for the layout).
///
/// # Errors
/// [`RecordError::InvalidLog`] before anything is written if the log is
/// invalid; [`RecordError::Mcap`] if writing fails.
pub fn write_trial<W: Write + Seek>(w: W, log: &TrialLog) -> Result<(), RecordError> {
    write_trial_with_task(w, log, &[])
}

/// Writes a trial as [`write_trial`] does, plus the [`TASK`] channel (one
/// message per sample, after the sample's other messages) when `task` is not
/// empty, and the [`SERVO`] channel (each sample's servo steps, after its
/// task message) when any task sample has servo steps. With an empty `task`
/// the bytes are those of [`write_trial`].
///
/// # Errors
/// As [`write_trial`]; [`RecordError::InvalidLog`] when [`validate_task`] fails.
pub fn write_trial_with_task<W: Write + Seek>(
    w: W,
    log: &TrialLog,
    task: &[TaskSample],
) -> Result<(), RecordError> {
    validate(log)?;
    validate_task(log, task)?;
    let mut out = write_options().create(w)?;
    // One message per channel per sample, in the order of `CHANNELS`, then
    // TASK, then the sample's SERVO steps; registering TASK and SERVO last
    // keeps the ids of the other channels those of `write_trial`.
    const TASK_K: usize = CHANNELS.len();
    const SERVO_K: usize = CHANNELS.len() + 1;
    let mut ids = [0u16; CHANNELS.len() + 2];
    for (id, spec) in ids.iter_mut().zip(CHANNELS.iter()) {
        *id = add_channel(&mut out, spec)?;
    }
    if !task.is_empty() {
        ids[TASK_K] = add_channel(&mut out, &TASK)?;
    }
    if task.iter().any(|k| !k.servo.is_empty()) {
        ids[SERVO_K] = add_channel(&mut out, &SERVO)?;
    }
    let mut sequence = [0u32; CHANNELS.len() + 2];
    let mut put = |out: &mut mcap::Writer<W>, k: usize, t: f64, data: &[u8]| {
        let header = mcap::records::MessageHeader {
            channel_id: ids[k],
            sequence: sequence[k],
            log_time: nanos(t),
            publish_time: nanos(t),
        };
        sequence[k] = sequence[k].wrapping_add(1);
        out.write_to_known_channel(&header, data)
    };
    let t0 = log.samples.first().map_or(0.0, |s| s.t);
    put(&mut out, 0, t0, &scene_message(&log.scene))?;
    put(&mut out, 1, t0, &foxglove_scene_message(t0, &log.scene))?;
    for (i, s) in log.samples.iter().enumerate() {
        let ll = &s.log_likelihood;
        put(
            &mut out,
            2,
            s.t,
            &device_state_message(s.t, s.position, s.velocity),
        )?;
        put(&mut out, 3, s.t, &pose_message(s.t, s.position))?;
        put(&mut out, 4, s.t, &force_message(s.t, s.force))?;
        put(&mut out, 5, s.t, &label_message(s.t, s.label))?;
        put(
            &mut out,
            6,
            s.t,
            &recogniser_message(s.t, s.decision, &s.posterior, ll, None),
        )?;
        if let Some(k) = task.get(i) {
            put(&mut out, TASK_K, s.t, &task_message(k))?;
            for step in &k.servo {
                put(&mut out, SERVO_K, step.t, &servo_message(step))?;
            }
        }
    }
    out.finish()?;
    Ok(())
}

/// Writes a trial to `path` atomically: into a temporary file in the same
/// folder, flushed and synced, then renamed over `path`. On any error the
/// temporary file is removed and `path` is left as it was.
///
/// # Errors
/// See [`write_trial`]; [`RecordError::Io`] for file-system errors.
pub fn write_trial_file(path: &Path, log: &TrialLog) -> Result<(), RecordError> {
    write_trial_file_with_task(path, log, &[])
}

/// Writes a trial with its task and servo channels (see
/// [`write_trial_with_task`]) to `path` atomically, as [`write_trial_file`]
/// does.
///
/// # Errors
/// As [`write_trial_with_task`]; [`RecordError::Io`] for file-system errors.
pub fn write_trial_file_with_task(
    path: &Path,
    log: &TrialLog,
    task: &[TaskSample],
) -> Result<(), RecordError> {
    validate(log)?;
    validate_task(log, task)?;
    let io = |source| RecordError::Io {
        path: path.to_path_buf(),
        source,
    };
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let name = path.file_name().ok_or_else(|| {
        io(std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            "output path has no file name",
        ))
    })?;
    let tmp = dir.join(format!(
        ".{}.{}.tmp",
        name.to_string_lossy(),
        std::process::id()
    ));
    let result = (|| {
        let file = File::create(&tmp).map_err(io)?;
        let mut buf = BufWriter::new(file);
        write_trial_with_task(&mut buf, log, task)?;
        let file = buf.into_inner().map_err(|e| io(e.into_error()))?;
        file.sync_all().map_err(io)?;
        fs::rename(&tmp, path).map_err(io)
    })();
    if result.is_err() {
        // Best effort: the temporary file may not exist if creation failed.
        let _ = fs::remove_file(&tmp);
    }
    result
}
