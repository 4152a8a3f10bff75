//! `intent live`: the model's system in a live ROS 2 loop with a haptic
//! device's driver (crate `intent-ros2`; built with `--features live`).
//!
//! Exit codes: 0 stopped by Ctrl-C, 1 error (no match, bad options) or a
//! bad message from the driver (after the final zero force), 2 usage.

use std::net::{IpAddr, Ipv4Addr};
use std::path::PathBuf;

use anyhow::{bail, Result};
use intent_ros2::input::{Plane, PoseKind, Units};
use intent_ros2::{Exit, ForceKind, LiveConfig, SessionOptions, Topics};
use intent_system::rating::{DeviceRating, DEFAULT_DEVICE};

use super::common;
use super::Outcome;

/// Message type of the pose topic.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum PoseMsgArg {
    /// geometry_msgs/PoseStamped (the omni_common drivers' `<name>/pose`, m).
    Pose,
    /// geometry_msgs/TwistStamped (velocity only; no scene).
    Twist,
    /// omni_msgs/OmniState (`<name>/state`: pose and velocity, default mm).
    OmniState,
}

/// Message type of the force topic.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ForceMsgArg {
    /// geometry_msgs/WrenchStamped (stamped with the answered pose's stamp).
    Wrench,
    /// omni_msgs/OmniFeedback (the omni_common drivers' `<name>/force_feedback`).
    OmniFeedback,
}

/// Where the enable (deadman) input comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum EnableArg {
    /// No enable source: assistance acts whether or not the stylus is held.
    None,
    /// The stylus buttons (`--button-topic`, omni_msgs/OmniButtonEvent):
    /// assistance only while one is held; zero force before the first event.
    Button,
}

/// The device's force rating.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum DeviceArg {
    /// The Geomagic (3D Systems) Touch: 3.3 N peak, 0.88 N continuous.
    Touch,
    /// No device clamp: the model's limit and the operator's cap alone.
    None,
}

impl DeviceArg {
    /// The choice that is the library's default ([`DEFAULT_DEVICE`]).
    fn default_choice() -> Self {
        if DEFAULT_DEVICE == Some(DeviceRating::TOUCH) {
            Self::Touch
        } else {
            Self::None
        }
    }

    fn rating(self) -> Option<DeviceRating> {
        match self {
            Self::Touch => Some(DeviceRating::TOUCH),
            Self::None => None,
        }
    }
}

/// Length unit of the driver.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum UnitsArg {
    /// Metres.
    M,
    /// Millimetres.
    Mm,
}

/// The device axes that are the model's plane.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum PlaneArg {
    /// x and y.
    Xy,
    /// x and z.
    Xz,
    /// y and z.
    Yz,
}

/// Arguments of `intent live`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Model file from `intent train`; default: the built-in model.
    #[arg(long, value_name = "MODEL.json")]
    pub model: Option<PathBuf>,
    /// Scene file (JSON, as for `intent sim`). Without one assistance has no
    /// geometry (only the stopping law's damping acts): refused unless
    /// `--no-scene` says so.
    #[arg(long, value_name = "FILE", conflicts_with = "no_scene")]
    pub scene: Option<PathBuf>,
    /// Run without a scene on purpose: the heading reference, no path,
    /// targets or obstacles, so only damping acts.
    #[arg(long)]
    pub no_scene: bool,
    /// Pose topic.
    #[arg(long, value_name = "T", default_value = "/phantom/pose")]
    pub pose_topic: String,
    /// Message type of the pose topic.
    #[arg(long, value_enum, default_value_t = PoseMsgArg::Pose)]
    pub pose_msg: PoseMsgArg,
    /// Force topic.
    #[arg(long, value_name = "T", default_value = "/phantom/force_feedback")]
    pub force_topic: String,
    /// Message type of the force topic.
    #[arg(long, value_enum, default_value_t = ForceMsgArg::OmniFeedback)]
    pub force_msg: ForceMsgArg,
    /// Decision topic (std_msgs/String: class name or `undecided`).
    #[arg(long, value_name = "T", default_value = "/intent/decision")]
    pub decision_topic: String,
    /// Posterior topic (std_msgs/Float64MultiArray, one value per class).
    #[arg(long, value_name = "T", default_value = "/intent/posterior")]
    pub posterior_topic: String,
    /// Unknown-statistic topic (std_msgs/Float64MultiArray: the unknown
    /// rule's statistic and threshold), published only when the model has
    /// an unknown rule.
    #[arg(long, value_name = "T", default_value = intent_ros2::node::UNKNOWN_TOPIC)]
    pub unknown_topic: String,
    /// Goal-posterior topic (std_msgs/Float64MultiArray, one probability
    /// per target), published only in a scene of candidate goals
    /// (`"order": "any"`).
    #[arg(long, value_name = "T", default_value = intent_ros2::node::GOAL_TOPIC)]
    pub goal_topic: String,
    /// Length unit of the driver's positions and velocities; default m for
    /// PoseStamped/TwistStamped, mm for OmniState (the drivers' default).
    #[arg(long, value_enum)]
    pub units: Option<UnitsArg>,
    /// The two device axes that are the model's plane.
    #[arg(long, value_enum, default_value_t = PlaneArg::Xy)]
    pub plane: PlaneArg,
    /// DDS domain id; default: the ROS_DOMAIN_ID environment variable, else 0.
    #[arg(long, value_name = "N")]
    pub domain: Option<u16>,
    /// Talk DDS on 127.0.0.1 only (the default; kept for explicitness).
    #[arg(long, conflicts_with = "network")]
    pub localhost: bool,
    /// Also talk DDS on this local address (a driver on another host);
    /// repeat for more. Without it nothing leaves this host.
    #[arg(long, value_name = "IP")]
    pub network: Vec<IpAddr>,
    /// Oldest pose stamp accepted, s behind the freshest offset between the
    /// driver's stamps and this host's monotonic clock (`inf`: any age).
    #[arg(long, value_name = "S", default_value_t = LiveConfig::default().max_age_s)]
    pub max_pose_age: f64,
    /// The operator's force cap, N: lowers the model's `force_limit`, never
    /// raises it.
    #[arg(long, value_name = "N")]
    pub max_force: Option<f64>,
    /// The device's force rating: `touch` holds the force under the Touch's
    /// 3.3 N peak, falling toward its 0.88 N continuous rating under
    /// sustained force; `none` leaves the model's limit alone (a device
    /// rated above it).
    #[arg(long, value_enum, default_value_t = DeviceArg::default_choice())]
    pub device: DeviceArg,
    /// The enable (deadman) input: with `button`, assistance acts only
    /// while a stylus button is held, and a released stylus gets no force.
    #[arg(long, value_enum, default_value_t = EnableArg::None)]
    pub enable: EnableArg,
    /// The button topic of `--enable button` (the omni_common drivers').
    #[arg(long, value_name = "T", default_value = "/phantom/button")]
    pub button_topic: String,
    /// Longest wait for the driver (pose publisher and force subscriber), s.
    #[arg(long, value_name = "S", default_value_t = 60.0)]
    pub match_timeout: f64,
    /// Record the session to this MCAP file (intent sim's channels; replays
    /// with `intent replay`).
    #[arg(long, value_name = "FILE.mcap")]
    pub record: Option<PathBuf>,
}

impl Args {
    fn options(&self) -> Result<SessionOptions> {
        if self.max_pose_age.is_nan() || self.max_pose_age <= 0.0 {
            bail!("--max-pose-age must be positive (inf accepts any age)");
        }
        if !(self.match_timeout.is_finite() && self.match_timeout >= 0.0) {
            bail!("--match-timeout must be a finite number of seconds ≥ 0");
        }
        if self.max_force.is_some_and(|f| !(f.is_finite() && f >= 0.0)) {
            bail!("--max-force must be a finite number of newtons ≥ 0");
        }
        if self.scene.is_none() && !self.no_scene {
            bail!(
                "no --scene: assistance would have no path, targets or obstacles, and only \
                 damping would act; give --scene FILE, or --no-scene to run so on purpose"
            );
        }
        let pose_kind = match self.pose_msg {
            PoseMsgArg::Pose => PoseKind::PoseStamped,
            PoseMsgArg::Twist => PoseKind::TwistStamped,
            PoseMsgArg::OmniState => PoseKind::OmniState,
        };
        let units = self.units.map(|u| match u {
            UnitsArg::M => Units::Metres,
            UnitsArg::Mm => Units::Millimetres,
        });
        let plane = match self.plane {
            PlaneArg::Xy => Plane::Xy,
            PlaneArg::Xz => Plane::Xz,
            PlaneArg::Yz => Plane::Yz,
        };
        let mut networks = vec![IpAddr::V4(Ipv4Addr::LOCALHOST)];
        networks.extend(self.network.iter().copied());
        Ok(SessionOptions {
            topics: Topics {
                pose: self.pose_topic.clone(),
                pose_kind,
                force: self.force_topic.clone(),
                force_kind: match self.force_msg {
                    ForceMsgArg::Wrench => ForceKind::WrenchStamped,
                    ForceMsgArg::OmniFeedback => ForceKind::OmniFeedback,
                },
                decision: self.decision_topic.clone(),
                posterior: self.posterior_topic.clone(),
                unknown: self.unknown_topic.clone(),
                goal: self.goal_topic.clone(),
                enable: (self.enable == EnableArg::Button).then(|| self.button_topic.clone()),
                domain: intent_ros2::node::domain_id(
                    self.domain,
                    std::env::var("ROS_DOMAIN_ID").ok().as_deref(),
                )
                .map_err(anyhow::Error::msg)?,
                networks,
            },
            frame: intent_ros2::session::frame_for(pose_kind, units, plane),
            config: LiveConfig {
                max_age_s: self.max_pose_age,
                max_force: self.max_force,
                device: self.device.rating(),
                ..LiveConfig::default()
            },
            match_timeout_s: self.match_timeout,
        })
    }
}

/// Runs `intent live` until Ctrl-C.
pub fn run(args: &Args) -> Result<Outcome> {
    let options = args.options()?;
    let (model, model_name) = common::load_model(args.model.as_deref())?;
    let scene = args
        .scene
        .as_ref()
        .map(|p| common::load_scene(p))
        .transpose()?;
    let stop = intent_ros2::session::stop_on_interrupt()?;
    eprintln!("intent live: model {model_name}");
    let recording = intent::live_record::recording(args.record.as_deref(), scene.as_ref())?;
    let report = intent_ros2::run(
        &model,
        scene.as_ref(),
        &options,
        recording,
        &stop,
        &mut |s| eprintln!("intent live: {s}"),
    )?;
    let l = report.latency;
    println!(
        "poses {} (used {}, ignored {} of which {} stamped ahead, restarts {}), samples {}, forces {}",
        report.poses,
        report.used,
        report.ignored,
        report.ahead,
        report.restarts,
        report.samples,
        report.forces
    );
    println!(
        "latency pose->force (in process): p50 {:.1} us, p99 {:.1} us, max {:.1} us over {} poses",
        l.p50_us, l.p99_us, l.max_us, l.count
    );
    if let (Some(path), Some(n)) = (&args.record, report.recorded) {
        println!("recorded {n} messages to {}", path.display());
    }
    match report.exit {
        Exit::Stopped => Ok(Outcome::Success),
        Exit::BadMessage(why) => bail!("bad message, final zero force sent: {why}"),
    }
}
