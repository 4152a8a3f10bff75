//! The ROS 2 side: one node (ros2-client on RustDDS) with the pose
//! subscription, the force publisher and the decision publishers, and the
//! QoS of each.
//!
//! - Pose: BestEffort, KeepLast(1), volatile: a late pose is worth nothing,
//!   the newest one is all the loop wants.
//! - Force: Reliable, KeepLast(1), volatile: matches the drivers' depth-1
//!   subscriptions, and RustDDS drops samples written before a match
//!   (RustDDS issue #25), so the session waits for the match first. The
//!   force is in the frame of the pose read ([`omni_feedback`] says why
//!   that is the device's frame too).
//!
//! The node offers no parameter services: it has no parameters, and each
//! service would decode requests from anyone on the domain.
//! - Decision (`std_msgs/String`, the class name, `unknown` or
//!   `undecided`), posterior (`std_msgs/Float64MultiArray`, one value per
//!   class in the model's order, dimension label `class`) and, with the
//!   model's unknown rule, its statistic (`std_msgs/Float64MultiArray`,
//!   [statistic, threshold], dimension label `statistic_threshold`; the
//!   statistic is NaN before the first scoring): Reliable, KeepLast(10).

use std::net::IpAddr;

use ros2_client::dds::rustdds::DomainParticipantBuilder;
use ros2_client::{
    Context, MessageTypeName, Name, Node, NodeName, NodeOptions, Publisher, QosProfile,
    Subscription,
    qos::{Durability, History, WhenFull},
};

use crate::input::{Frame, InputError, PoseKind, PoseSample};
use crate::msg::{
    self, Float64MultiArray, Header, MultiArrayDimension, MultiArrayLayout, OmniButtonEvent,
    OmniFeedback, OmniState, PoseStamped, StringMsg, Time, TwistStamped, TypeName, Vector3, Wrench,
    WrenchStamped,
};

/// Which message the force topic carries.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ForceKind {
    /// `geometry_msgs/WrenchStamped` (stamp: the answered pose's).
    WrenchStamped,
    /// `omni_msgs/OmniFeedback` (the `omni_common` drivers' `force_feedback`).
    OmniFeedback,
}

/// Why the ROS 2 side failed.
#[derive(Debug, thiserror::Error)]
pub enum NodeError {
    /// A topic name is not a valid ROS 2 name.
    #[error("`{0}` is not a valid ROS 2 topic name (e.g. /phantom/pose)")]
    TopicName(String),
    /// RustDDS or ros2-client refused to create an entity.
    #[error("creating the ROS 2 {what} failed: {detail}")]
    Create {
        /// Which entity.
        what: &'static str,
        /// The library's message.
        detail: String,
    },
    /// Reading the pose topic failed for a reason other than a bad payload.
    #[error("reading the pose topic failed: {0}")]
    Read(String),
}

fn create_err(what: &'static str) -> impl FnOnce(ros2_client::CreateError) -> NodeError {
    move |e| NodeError::Create {
        what,
        detail: e.to_string(),
    }
}

/// `/a/b/c` as ros2-client's namespace and base name (`/a/b`, `c`).
fn topic_name(topic: &str) -> Result<Name, NodeError> {
    let bad = || NodeError::TopicName(topic.to_string());
    let (ns, base) = topic.rsplit_once('/').ok_or_else(bad)?;
    let ns = if ns.is_empty() { "/" } else { ns };
    Name::new(ns, base).map_err(|_| bad())
}

fn type_name(t: TypeName) -> MessageTypeName {
    MessageTypeName::new(t.package, t.name)
}

/// The participant (restricted to `topics.networks`) and the node
/// `intent_live` on it.
fn new_node(topics: &Topics) -> Result<Node, NodeError> {
    let participant = DomainParticipantBuilder::new(topics.domain)
        .with_only_networks(topics.networks.iter().copied())
        .build()
        .map_err(|e| NodeError::Create {
            what: "participant",
            detail: e.to_string(),
        })?;
    let context = Context::from_domain_participant(participant).map_err(create_err("context"))?;
    let name = NodeName::new("/", "intent_live")
        .map_err(|_| NodeError::TopicName("intent_live".into()))?;
    // No parameter services: the node has no parameters, and each
    // service would decode requests from anyone on the domain.
    let options = NodeOptions::new().start_parameter_services(false);
    context
        .new_node(name, options)
        .map_err(|e| NodeError::Create {
            what: "node",
            detail: e.to_string(),
        })
}

/// The pose subscription of the driver's message kind, with [`POSE_QOS`].
fn pose_subscription(node: &mut Node, topics: &Topics) -> Result<PoseSubscription, NodeError> {
    let pose_type = match topics.pose_kind {
        PoseKind::PoseStamped => msg::POSE_STAMPED,
        PoseKind::TwistStamped => msg::TWIST_STAMPED,
        PoseKind::OmniState => msg::OMNI_STATE,
    };
    let topic = node
        .create_topic(&topic_name(&topics.pose)?, type_name(pose_type), &POSE_QOS)
        .map_err(create_err("pose topic"))?;
    let err = create_err("pose subscription");
    Ok(match topics.pose_kind {
        PoseKind::PoseStamped => {
            PoseSubscription::Pose(node.create_subscription(&topic, None).map_err(err)?)
        }
        PoseKind::TwistStamped => {
            PoseSubscription::Twist(node.create_subscription(&topic, None).map_err(err)?)
        }
        PoseKind::OmniState => {
            PoseSubscription::Omni(node.create_subscription(&topic, None).map_err(err)?)
        }
    })
}

/// The force publisher of the driver's message kind, with [`FORCE_QOS`].
fn force_publisher(node: &mut Node, topics: &Topics) -> Result<ForcePublisher, NodeError> {
    let force_type = match topics.force_kind {
        ForceKind::WrenchStamped => msg::WRENCH_STAMPED,
        ForceKind::OmniFeedback => msg::OMNI_FEEDBACK,
    };
    let topic = node
        .create_topic(
            &topic_name(&topics.force)?,
            type_name(force_type),
            &FORCE_QOS,
        )
        .map_err(create_err("force topic"))?;
    let err = create_err("force publisher");
    Ok(match topics.force_kind {
        ForceKind::WrenchStamped => {
            ForcePublisher::Wrench(node.create_publisher(&topic, None).map_err(err)?)
        }
        ForceKind::OmniFeedback => {
            ForcePublisher::Omni(node.create_publisher(&topic, None).map_err(err)?)
        }
    })
}

/// The stylus button subscription of the enable input, with [`BUTTON_QOS`].
fn button_subscription(
    node: &mut Node,
    topic: &str,
) -> Result<Subscription<OmniButtonEvent>, NodeError> {
    let topic = node
        .create_topic(
            &topic_name(topic)?,
            type_name(msg::OMNI_BUTTON_EVENT),
            &BUTTON_QOS,
        )
        .map_err(create_err("button topic"))?;
    node.create_subscription(&topic, None)
        .map_err(create_err("button subscription"))
}

/// A publisher of one of the decision topics (`what`: its name in errors),
/// with [`DECISION_QOS`].
fn decision_publisher<M: serde::Serialize>(
    node: &mut Node,
    topic: &str,
    message: TypeName,
    what: &'static str,
) -> Result<Publisher<M>, NodeError> {
    let topic = node
        .create_topic(&topic_name(topic)?, type_name(message), &DECISION_QOS)
        .map_err(|e| NodeError::Create {
            what,
            detail: format!("topic: {e}"),
        })?;
    node.create_publisher(&topic, None)
        .map_err(|e| NodeError::Create {
            what,
            detail: format!("publisher: {e}"),
        })
}

const POSE_QOS: QosProfile = QosProfile::subscription_default()
    .reliability_best_effort()
    .durability(Durability::Volatile)
    .history(History::KeepLast { depth: 1 });

const FORCE_QOS: QosProfile = QosProfile::publisher_default()
    .reliability_reliable(WhenFull::DEFAULT)
    .durability(Durability::Volatile)
    .history(History::KeepLast { depth: 1 });

/// Button events come once per change: none may be lost.
const BUTTON_QOS: QosProfile = QosProfile::subscription_default()
    .reliability_reliable(WhenFull::DEFAULT)
    .durability(Durability::Volatile)
    .history(History::KeepLast { depth: 10 });

const DECISION_QOS: QosProfile = QosProfile::publisher_default()
    .reliability_reliable(WhenFull::DEFAULT)
    .durability(Durability::Volatile)
    .history(History::KeepLast { depth: 10 });

/// The pose subscription of one of the supported types.
pub enum PoseSubscription {
    /// `PoseStamped`.
    Pose(Subscription<PoseStamped>),
    /// `TwistStamped`.
    Twist(Subscription<TwistStamped>),
    /// `OmniState`.
    Omni(Subscription<OmniState>),
}

/// A pose taken from the topic: the sample (or why it is bad) and the
/// frame of its header.
pub type Taken = (Result<PoseSample, InputError>, String);

impl PoseSubscription {
    /// The next pose, if one is waiting.
    ///
    /// # Errors
    /// [`NodeError::Read`] when the reader itself fails; a payload that does
    /// not decode is an `Ok` with [`InputError::Decode`].
    pub fn take(&self, frame: &Frame) -> Result<Option<Taken>, NodeError> {
        fn one<M: 'static + serde::de::DeserializeOwned>(
            sub: &Subscription<M>,
            convert: impl FnOnce(&M) -> (Result<PoseSample, InputError>, String),
        ) -> Result<Option<Taken>, NodeError> {
            match sub.take() {
                Ok(Some((m, _))) => Ok(Some(convert(&m))),
                Ok(None) => Ok(None),
                Err(ros2_client::ReadError::Deserialization { .. }) => {
                    Ok(Some((Err(InputError::Decode), String::new())))
                }
                Err(e) => Err(NodeError::Read(e.to_string())),
            }
        }
        match self {
            Self::Pose(s) => one(s, |m| {
                (crate::input::from_pose(m, frame), m.header.frame_id.clone())
            }),
            Self::Twist(s) => one(s, |m| {
                (
                    crate::input::from_twist(m, frame),
                    m.header.frame_id.clone(),
                )
            }),
            Self::Omni(s) => one(s, |m| {
                (
                    crate::input::from_omni_state(m, frame),
                    m.header.frame_id.clone(),
                )
            }),
        }
    }

    fn publisher_count(&self, node: &Node) -> usize {
        match self {
            Self::Pose(s) => s.get_publisher_count(node),
            Self::Twist(s) => s.get_publisher_count(node),
            Self::Omni(s) => s.get_publisher_count(node),
        }
    }

    /// Registers the subscription with a mio 1 poll.
    ///
    /// # Errors
    /// The registry's I/O error.
    pub fn register(
        &mut self,
        registry: &ros2_client::dds::rustdds::mio1::Registry,
        token: ros2_client::dds::rustdds::mio1::Token,
    ) -> std::io::Result<()> {
        use ros2_client::dds::rustdds::mio1::Interest;
        match self {
            Self::Pose(s) => registry.register(s, token, Interest::READABLE),
            Self::Twist(s) => registry.register(s, token, Interest::READABLE),
            Self::Omni(s) => registry.register(s, token, Interest::READABLE),
        }
    }
}

/// The force publisher of one of the supported types.
pub enum ForcePublisher {
    /// `WrenchStamped`.
    Wrench(Publisher<WrenchStamped>),
    /// `OmniFeedback`.
    Omni(Publisher<OmniFeedback>),
}

impl ForcePublisher {
    /// Publishes `force` (N, in the frame of the pose read) answering the
    /// pose stamped `stamp_ns` in `frame_id` at `position` (the driver's unit).
    ///
    /// # Errors
    /// The writer's message when the sample cannot be written.
    pub fn publish(
        &self,
        force: [f64; 3],
        stamp_ns: i64,
        frame_id: &str,
        position: [f64; 3],
    ) -> Result<(), String> {
        match self {
            Self::Wrench(p) => p
                .publish(WrenchStamped {
                    header: Header {
                        stamp: Time::from_ns(stamp_ns),
                        frame_id: frame_id.to_string(),
                    },
                    wrench: Wrench {
                        force: Vector3::from_array(force),
                        torque: Vector3::default(),
                    },
                })
                .map_err(|e| e.to_string()),
            Self::Omni(p) => p
                .publish(omni_feedback(force, position))
                .map_err(|e| e.to_string()),
        }
    }

    fn subscription_count(&self, node: &Node) -> usize {
        match self {
            Self::Wrench(p) => p.get_subscription_count(node),
            Self::Omni(p) => p.get_subscription_count(node),
        }
    }
}

/// The `OmniFeedback` for `force` (N) in the frame of the pose read, with
/// the lock position `position` (the driver's unit): the force goes out in
/// the pose's frame, component for component.
///
/// No axis mapping is needed: the `omni_common` drivers publish the stylus
/// position as (x, −z, y) of the OpenHaptics device frame and apply a
/// received force as (fx, fz, −fy) in that frame (`omni_state_callback` in
/// `omni_common/src/omni_state.cpp`), the inverse rotation, so a force in
/// the pose's frame acts along the same pose axes on the stylus.
pub fn omni_feedback(force: [f64; 3], position: [f64; 3]) -> OmniFeedback {
    OmniFeedback {
        force: Vector3::from_array(force),
        position: Vector3::from_array(position),
    }
}

/// Names and types of the node's topics, and where DDS may talk.
#[derive(Debug, Clone, PartialEq)]
pub struct Topics {
    /// Pose topic (default `/phantom/pose`).
    pub pose: String,
    /// Its message type.
    pub pose_kind: PoseKind,
    /// Force topic (default `/phantom/force_feedback`).
    pub force: String,
    /// Its message type.
    pub force_kind: ForceKind,
    /// Decision topic (`std_msgs/String`).
    pub decision: String,
    /// Posterior topic (`std_msgs/Float64MultiArray`).
    pub posterior: String,
    /// Unknown-statistic topic (`std_msgs/Float64MultiArray`: statistic,
    /// threshold), published only with the model's unknown rule (default
    /// [`UNKNOWN_TOPIC`]).
    pub unknown: String,
    /// Goal-posterior topic (`std_msgs/Float64MultiArray`, one probability
    /// per target), published only in a scene of candidate goals (default
    /// [`GOAL_TOPIC`]).
    pub goal: String,
    /// The enable (deadman) input's topic (`omni_msgs/OmniButtonEvent`,
    /// the drivers' `/phantom/button`): assistance acts only while a
    /// stylus button is held. `None`: no enable source.
    pub enable: Option<String>,
    /// DDS domain id.
    pub domain: u16,
    /// Addresses DDS may use (`[127.0.0.1]`: loopback only).
    pub networks: Vec<IpAddr>,
}

impl Topics {
    /// Checks every topic name as a ROS 2 name, so that a bad name is
    /// refused before anything is created on the network.
    ///
    /// # Errors
    /// [`NodeError::TopicName`] naming the first bad topic.
    pub fn check_names(&self) -> Result<(), NodeError> {
        for topic in [
            &self.pose,
            &self.force,
            &self.decision,
            &self.posterior,
            &self.unknown,
            &self.goal,
        ]
        .into_iter()
        .chain(&self.enable)
        {
            topic_name(topic)?;
        }
        Ok(())
    }
}

/// Default unknown-statistic topic.
pub const UNKNOWN_TOPIC: &str = "/intent/unknown";

/// Default goal-posterior topic.
pub const GOAL_TOPIC: &str = "/intent/goal";

/// A one-dimensional `Float64MultiArray` of `data` with dimension `label`.
fn labelled_array(label: &str, data: &[f64]) -> Float64MultiArray {
    let n = u32::try_from(data.len()).unwrap_or(u32::MAX);
    Float64MultiArray {
        layout: MultiArrayLayout {
            dim: vec![MultiArrayDimension {
                label: label.into(),
                size: n,
                stride: n,
            }],
            data_offset: 0,
        },
        data: data.to_vec(),
    }
}

/// The node and its endpoints.
pub struct LiveNode {
    /// The ros2-client node (its spinner runs on its own thread).
    pub node: Node,
    /// The pose subscription.
    pub pose: PoseSubscription,
    /// The force publisher.
    pub force: ForcePublisher,
    /// The decision publisher.
    pub decision: Publisher<StringMsg>,
    /// The posterior publisher.
    pub posterior: Publisher<Float64MultiArray>,
    /// The unknown-statistic publisher.
    pub unknown: Publisher<Float64MultiArray>,
    /// The goal-posterior publisher.
    pub goal: Publisher<Float64MultiArray>,
    /// The button subscription of the enable input, if there is one.
    pub enable: Option<Subscription<OmniButtonEvent>>,
}

impl LiveNode {
    /// Creates the participant (restricted to `topics.networks`), the node
    /// `intent_live`, its endpoints, and starts the spinner that tracks
    /// matching.
    ///
    /// # Errors
    /// [`NodeError`] for bad names or a refused entity.
    pub fn create(topics: &Topics) -> Result<Self, NodeError> {
        topics.check_names()?;
        let mut node = new_node(topics)?;
        let pose = pose_subscription(&mut node, topics)?;
        let force = force_publisher(&mut node, topics)?;
        let decision = decision_publisher(&mut node, &topics.decision, msg::STRING, "decision")?;
        let posterior = decision_publisher(
            &mut node,
            &topics.posterior,
            msg::FLOAT64_MULTI_ARRAY,
            "posterior",
        )?;
        let unknown = decision_publisher(
            &mut node,
            &topics.unknown,
            msg::FLOAT64_MULTI_ARRAY,
            "unknown",
        )?;
        let goal = decision_publisher(&mut node, &topics.goal, msg::FLOAT64_MULTI_ARRAY, "goal")?;
        let enable = match &topics.enable {
            Some(topic) => Some(button_subscription(&mut node, topic)?),
            None => None,
        };
        let spinner = node.spinner().map_err(create_err("spinner"))?;
        std::thread::Builder::new()
            .name("intent-ros2-spin".into())
            .spawn(move || {
                // Ends when the node stops its spinner or is dropped.
                let _ = futures::executor::block_on(spinner.spin());
            })
            .map_err(|e| NodeError::Create {
                what: "spinner thread",
                detail: e.to_string(),
            })?;
        Ok(Self {
            node,
            pose,
            force,
            decision,
            posterior,
            unknown,
            goal,
            enable,
        })
    }

    /// The enable input's latest state among the button events waiting
    /// (`None`: no enable source, or no new event).
    ///
    /// # Errors
    /// [`NodeError::Read`] when the reader itself fails.
    pub fn take_enable(&self) -> Result<Option<bool>, NodeError> {
        let Some(sub) = &self.enable else {
            return Ok(None);
        };
        let mut held = None;
        loop {
            match sub.take() {
                Ok(Some((event, _))) => held = Some(event.held()),
                Ok(None) => return Ok(held),
                // A payload that does not decode cannot say the stylus is
                // held: released, the safe reading.
                Err(ros2_client::ReadError::Deserialization { .. }) => held = Some(false),
                Err(e) => return Err(NodeError::Read(e.to_string())),
            }
        }
    }

    /// Whether the pose topic has a publisher and the force topic a
    /// subscriber (the driver, or a peer, is there).
    pub fn matched(&self) -> bool {
        self.pose.publisher_count(&self.node) > 0 && self.force.subscription_count(&self.node) > 0
    }

    /// Publishes a decision (`None`: `undecided`), the posteriors, with
    /// `unknown` = (statistic, threshold) the unknown statistic, and a
    /// non-empty goal posterior.
    pub fn publish_decision(
        &self,
        decision: Option<&str>,
        posteriors: &[f64],
        unknown: Option<(f64, f64)>,
        goals: &[f64],
    ) {
        // Losing a decision message does not touch the force path.
        let _ = self.decision.publish(StringMsg {
            data: decision.unwrap_or("undecided").to_string(),
        });
        let _ = self.posterior.publish(labelled_array("class", posteriors));
        if let Some((statistic, threshold)) = unknown {
            let _ = self.unknown.publish(labelled_array(
                "statistic_threshold",
                &[statistic, threshold],
            ));
        }
        if !goals.is_empty() {
            let _ = self.goal.publish(labelled_array("goal", goals));
        }
    }
}

impl Drop for LiveNode {
    fn drop(&mut self) {
        self.node.stop_spinner();
    }
}

/// The DDS domain of a session: `flag` (`--domain`), else the
/// `ROS_DOMAIN_ID` environment variable's value `env`, else 0, as the ROS 2
/// tools choose it.
///
/// # Errors
/// `ROS_DOMAIN_ID` is set to something other than a domain id (0–232).
pub fn domain_id(flag: Option<u16>, env: Option<&str>) -> Result<u16, String> {
    match (flag, env.map(str::trim).filter(|v| !v.is_empty())) {
        (Some(d), _) => Ok(d),
        (None, Some(v)) => match v.parse::<u16>() {
            Ok(d) if d <= MAX_DOMAIN_ID => Ok(d),
            _ => Err(format!(
                "ROS_DOMAIN_ID={v:?} is not a domain id (0-{MAX_DOMAIN_ID})"
            )),
        },
        (None, None) => Ok(0),
    }
}

/// Largest DDS domain id (RTPS port mapping with the default parameters).
pub const MAX_DOMAIN_ID: u16 = 232;

#[cfg(test)]
mod domain_tests {
    use super::*;

    #[test]
    fn the_flag_wins_then_ros_domain_id_then_zero() {
        assert_eq!(domain_id(Some(7), Some("3")), Ok(7));
        assert_eq!(domain_id(None, Some("3")), Ok(3));
        assert_eq!(domain_id(None, Some(" 12 ")), Ok(12));
        assert_eq!(domain_id(None, Some("")), Ok(0));
        assert_eq!(domain_id(None, None), Ok(0));
        assert!(domain_id(None, Some("x")).is_err());
        assert!(domain_id(None, Some("233")).is_err());
    }
}
