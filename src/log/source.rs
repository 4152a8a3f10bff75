//! Which channels of a log can feed the recogniser, and choosing one.
//!
//! Supported sources (by schema name, schema encoding and message encoding):
//! - the project's own `intent.DeviceState` (`jsonschema`, `json`): position
//!   and velocity, used directly;
//! - ROS 2 (`ros2msg` or `ros2idl`, `cdr`) `geometry_msgs/msg/PoseStamped`
//!   (positions, differentiated), `TwistStamped` (linear velocity used
//!   directly) and `Vector3Stamped` (taken as a velocity). The ROS 1 style
//!   names without `/msg/` are accepted too.
//!
//! Choice without a topic name: the project's own device-state channel if
//! there is one; otherwise the single ROS candidate. Candidates without
//! messages are only considered when every candidate is empty. More than one
//! candidate is an [`LogError::Ambiguous`] error listing them.

use std::path::Path;

use serde::Serialize;

use super::read::{ChannelInfo, ReadReport};
use super::LogError;

/// What a channel carries, as far as the replay is concerned.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum SourceKind {
    /// The project's `intent.DeviceState` JSON (position and velocity).
    DeviceState,
    /// ROS 2 `geometry_msgs/msg/PoseStamped` (position → velocity by differentiation).
    PoseStamped,
    /// ROS 2 `geometry_msgs/msg/TwistStamped` (linear velocity).
    TwistStamped,
    /// ROS 2 `geometry_msgs/msg/Vector3Stamped` (taken as a velocity).
    Vector3Stamped,
    /// A CSV recording of positions ([`super::csv`]); never an MCAP channel.
    Csv,
}

impl SourceKind {
    /// Human-readable list of what is supported (for error messages).
    pub const SUPPORTED: &'static str = "intent.DeviceState (json), geometry_msgs/msg/PoseStamped, TwistStamped, Vector3Stamped (ros2msg, cdr)";

    /// The kind of a channel with this schema name, schema encoding and
    /// message encoding, if supported.
    pub fn classify(
        schema_name: &str,
        schema_encoding: &str,
        message_encoding: &str,
    ) -> Option<Self> {
        if schema_name == intent_sim::record::DEVICE_STATE.schema_name {
            return (schema_encoding == "jsonschema" && message_encoding == "json")
                .then_some(Self::DeviceState);
        }
        if !matches!(schema_encoding, "ros2msg" | "ros2idl") || message_encoding != "cdr" {
            return None;
        }
        match schema_name {
            "geometry_msgs/msg/PoseStamped" | "geometry_msgs/PoseStamped" => {
                Some(Self::PoseStamped)
            }
            "geometry_msgs/msg/TwistStamped" | "geometry_msgs/TwistStamped" => {
                Some(Self::TwistStamped)
            }
            "geometry_msgs/msg/Vector3Stamped" | "geometry_msgs/Vector3Stamped" => {
                Some(Self::Vector3Stamped)
            }
            _ => None,
        }
    }

    /// The kind of a channel of `report`, if supported.
    pub fn of_channel(report: &ReadReport, channel: &ChannelInfo) -> Option<Self> {
        let schema = report.schema_of(channel)?;
        Self::classify(&schema.name, &schema.encoding, &channel.message_encoding)
    }

    /// Whether the channel carries positions (differentiated to velocity).
    pub fn is_position(self) -> bool {
        matches!(self, Self::PoseStamped | Self::Csv)
    }

    /// Short name, as in `--json` output.
    pub fn name(self) -> &'static str {
        match self {
            Self::DeviceState => "device_state",
            Self::PoseStamped => "pose_stamped",
            Self::TwistStamped => "twist_stamped",
            Self::Vector3Stamped => "vector3_stamped",
            Self::Csv => "csv",
        }
    }
}

/// A topic that could feed the recogniser.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct Candidate {
    /// Topic name.
    pub topic: String,
    /// What it carries.
    pub kind: SourceKind,
    /// Channel ids with this topic (normally one).
    pub channel_ids: Vec<u16>,
    /// Messages on those channels.
    pub messages: u64,
}

impl Candidate {
    fn describe(&self) -> String {
        format!(
            "{} ({}, {} messages)",
            self.topic,
            self.kind.name(),
            self.messages
        )
    }
}

/// Every supported topic of the log, in channel-id order.
pub fn candidates(report: &ReadReport) -> Vec<Candidate> {
    let mut out: Vec<Candidate> = Vec::new();
    for channel in report.channels.values() {
        let Some(kind) = SourceKind::of_channel(report, channel) else {
            continue;
        };
        match out
            .iter_mut()
            .find(|c| c.topic == channel.topic && c.kind == kind)
        {
            Some(c) => {
                c.channel_ids.push(channel.id);
                c.messages += channel.messages;
            }
            None => out.push(Candidate {
                topic: channel.topic.clone(),
                kind,
                channel_ids: vec![channel.id],
                messages: channel.messages,
            }),
        }
    }
    out
}

/// `topic (schema, encoding)` of every channel (for error messages).
pub fn describe_channels(report: &ReadReport) -> Vec<String> {
    report
        .channels
        .values()
        .map(|c| {
            let schema = report.schema_of(c).map_or("no schema", |s| s.name.as_str());
            format!("{} ({schema}, {})", c.topic, c.message_encoding)
        })
        .collect()
}

/// Chooses the source topic: `topic` if given, else as described in the
/// module docs.
///
/// # Errors
/// [`LogError::TopicNotFound`], [`LogError::UnsupportedTopic`],
/// [`LogError::NoSource`] or [`LogError::Ambiguous`].
pub fn choose(
    path: &Path,
    report: &ReadReport,
    topic: Option<&str>,
) -> Result<Candidate, LogError> {
    let all = candidates(report);
    if let Some(topic) = topic {
        let mut matching = all.into_iter().filter(|c| c.topic == topic);
        return match (matching.next(), matching.next()) {
            (Some(c), None) => Ok(c),
            (Some(a), Some(b)) => Err(LogError::Ambiguous {
                path: path.to_path_buf(),
                candidates: vec![a.describe(), b.describe()],
            }),
            (None, _) => match report.channels.values().find(|c| c.topic == topic) {
                Some(c) => Err(LogError::UnsupportedTopic {
                    path: path.to_path_buf(),
                    topic: topic.to_string(),
                    schema: report
                        .schema_of(c)
                        .map_or_else(|| "(none)".to_string(), |s| s.name.clone()),
                    encoding: c.message_encoding.clone(),
                }),
                None => Err(LogError::TopicNotFound {
                    path: path.to_path_buf(),
                    topic: topic.to_string(),
                    available: report.channels.values().map(|c| c.topic.clone()).collect(),
                }),
            },
        };
    }
    let own: Vec<&Candidate> = all
        .iter()
        .filter(|c| c.kind == SourceKind::DeviceState)
        .collect();
    let pool: Vec<&Candidate> = if own.is_empty() {
        all.iter().collect()
    } else {
        own
    };
    let with_messages: Vec<&Candidate> = pool.iter().copied().filter(|c| c.messages > 0).collect();
    let pool = if with_messages.is_empty() {
        pool
    } else {
        with_messages
    };
    match pool.as_slice() {
        [] => Err(LogError::NoSource {
            path: path.to_path_buf(),
            available: describe_channels(report),
        }),
        [one] => Ok((*one).clone()),
        many => Err(LogError::Ambiguous {
            path: path.to_path_buf(),
            candidates: many.iter().map(|c| c.describe()).collect(),
        }),
    }
}
