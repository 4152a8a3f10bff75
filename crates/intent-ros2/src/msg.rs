//! The ROS 2 messages the live loop speaks, as plain serde structs whose
//! field order is the CDR (XCDR1) layout ros2-client reads and writes.
//!
//! Sources of the definitions:
//! - `builtin_interfaces/msg/Time`, `std_msgs/msg/Header`, `std_msgs/msg/String`,
//!   `std_msgs/msg/Float64MultiArray` (+ `MultiArrayLayout`,
//!   `MultiArrayDimension`) from ros2/rcl_interfaces and ros2/common_interfaces
//!   (Humble and Jazzy define them identically);
//! - `geometry_msgs/msg/{Point, Quaternion, Pose, PoseStamped, Vector3, Twist,
//!   TwistStamped, Wrench, WrenchStamped}` from ros2/common_interfaces;
//! - `omni_msgs/msg/OmniState` (`Header header, bool locked, bool
//!   close_gripper, geometry_msgs/Pose pose, geometry_msgs/Vector3 current,
//!   geometry_msgs/Vector3 velocity`) and `omni_msgs/msg/OmniFeedback`
//!   (`geometry_msgs/Vector3 force, geometry_msgs/Vector3 position`) from the
//!   `omni_common` drivers of the Geomagic Touch / PHANToM Omni.
//!
//! Units are those of the definitions: the driver's (m for `PoseStamped`, the
//! driver's `units` parameter for `OmniState`), N for forces.

use serde::{Deserialize, Serialize};

/// `builtin_interfaces/msg/Time`: seconds and nanoseconds since the epoch.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct Time {
    /// Whole seconds.
    pub sec: i32,
    /// Nanoseconds within the second (0..1e9 in valid stamps).
    pub nanosec: u32,
}

impl Time {
    /// The stamp in nanoseconds since the epoch; `None` for a zero stamp or
    /// nanoseconds out of range (a driver that does not stamp).
    pub fn to_ns(self) -> Option<i64> {
        if self.nanosec >= 1_000_000_000 || (self.sec == 0 && self.nanosec == 0) {
            return None;
        }
        Some(i64::from(self.sec) * 1_000_000_000 + i64::from(self.nanosec))
    }

    /// The stamp of `ns` nanoseconds since the epoch (seconds saturate at
    /// the range of `int32`, i.e. in 2038).
    pub fn from_ns(ns: i64) -> Self {
        let sec = ns.div_euclid(1_000_000_000);
        let nanosec = ns.rem_euclid(1_000_000_000);
        Self {
            sec: i32::try_from(sec).unwrap_or(if sec < 0 { i32::MIN } else { i32::MAX }),
            nanosec: u32::try_from(nanosec).unwrap_or(0),
        }
    }
}

/// `std_msgs/msg/Header`.
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct Header {
    /// Time of the measurement.
    pub stamp: Time,
    /// Coordinate frame.
    pub frame_id: String,
}

/// `geometry_msgs/msg/Vector3` (also the layout of `Point`).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Vector3 {
    /// x component, in the unit of the containing field.
    pub x: f64,
    /// y component.
    pub y: f64,
    /// z component.
    pub z: f64,
}

impl Vector3 {
    /// The components as an array.
    pub fn to_array(self) -> [f64; 3] {
        [self.x, self.y, self.z]
    }

    /// From an array of components.
    pub fn from_array(v: [f64; 3]) -> Self {
        let [x, y, z] = v;
        Self { x, y, z }
    }
}

/// `geometry_msgs/msg/Quaternion`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Quaternion {
    /// x.
    pub x: f64,
    /// y.
    pub y: f64,
    /// z.
    pub z: f64,
    /// w.
    pub w: f64,
}

impl Default for Quaternion {
    fn default() -> Self {
        Self {
            x: 0.0,
            y: 0.0,
            z: 0.0,
            w: 1.0,
        }
    }
}

/// `geometry_msgs/msg/Pose`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Pose {
    /// Position (`geometry_msgs/Point`), in the driver's length unit.
    pub position: Vector3,
    /// Orientation (unused by the loop).
    pub orientation: Quaternion,
}

/// `geometry_msgs/msg/PoseStamped`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct PoseStamped {
    /// Stamp and frame.
    pub header: Header,
    /// The pose.
    pub pose: Pose,
}

/// `geometry_msgs/msg/Twist`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Twist {
    /// Linear velocity, in the driver's length unit per second.
    pub linear: Vector3,
    /// Angular velocity, rad/s (unused by the loop).
    pub angular: Vector3,
}

/// `geometry_msgs/msg/TwistStamped`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct TwistStamped {
    /// Stamp and frame.
    pub header: Header,
    /// The twist.
    pub twist: Twist,
}

/// `geometry_msgs/msg/Wrench`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Wrench {
    /// Force, N.
    pub force: Vector3,
    /// Torque, N·m (always zero here).
    pub torque: Vector3,
}

/// `geometry_msgs/msg/WrenchStamped`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct WrenchStamped {
    /// Stamp (of the pose the force answers) and frame.
    pub header: Header,
    /// The wrench.
    pub wrench: Wrench,
}

/// `omni_msgs/msg/OmniState` of the `omni_common` drivers.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct OmniState {
    /// Stamp and frame.
    pub header: Header,
    /// Whether the driver's position lock is on.
    pub locked: bool,
    /// Whether the gripper button is held.
    pub close_gripper: bool,
    /// Stylus pose, in the driver's `units` parameter (default mm).
    pub pose: Pose,
    /// Motor currents (unused by the loop).
    pub current: Vector3,
    /// Stylus velocity, in the driver's unit per second.
    pub velocity: Vector3,
}

/// `omni_msgs/msg/OmniFeedback` of the `omni_common` drivers.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct OmniFeedback {
    /// Force, N, in the driver's frame.
    pub force: Vector3,
    /// Lock position, in the driver's unit (the current stylus position).
    pub position: Vector3,
}

/// `omni_msgs/msg/OmniButtonEvent` of the `omni_common` drivers (their
/// `<name>/button` topic, published when a stylus button changes).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct OmniButtonEvent {
    /// The grey (front) button: 1 held, 0 released.
    pub grey_button: i32,
    /// The white (rear) button: 1 held, 0 released.
    pub white_button: i32,
}

impl OmniButtonEvent {
    /// Whether either stylus button is held: the enable (deadman) input.
    pub fn held(&self) -> bool {
        self.grey_button != 0 || self.white_button != 0
    }
}

/// `std_msgs/msg/String`.
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct StringMsg {
    /// The text.
    pub data: String,
}

/// `std_msgs/msg/MultiArrayDimension`.
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct MultiArrayDimension {
    /// Name of the dimension.
    pub label: String,
    /// Its length.
    pub size: u32,
    /// Its stride.
    pub stride: u32,
}

/// `std_msgs/msg/MultiArrayLayout`.
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct MultiArrayLayout {
    /// The dimensions.
    pub dim: Vec<MultiArrayDimension>,
    /// Offset of the first element.
    pub data_offset: u32,
}

/// `std_msgs/msg/Float64MultiArray`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Float64MultiArray {
    /// Layout of `data`.
    pub layout: MultiArrayLayout,
    /// The values.
    pub data: Vec<f64>,
}

/// A message type as ROS 2 names it: package and type.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TypeName {
    /// Package, e.g. `geometry_msgs`.
    pub package: &'static str,
    /// Type, e.g. `PoseStamped`.
    pub name: &'static str,
}

/// `geometry_msgs/msg/PoseStamped`.
pub const POSE_STAMPED: TypeName = TypeName {
    package: "geometry_msgs",
    name: "PoseStamped",
};
/// `geometry_msgs/msg/TwistStamped`.
pub const TWIST_STAMPED: TypeName = TypeName {
    package: "geometry_msgs",
    name: "TwistStamped",
};
/// `omni_msgs/msg/OmniState`.
pub const OMNI_STATE: TypeName = TypeName {
    package: "omni_msgs",
    name: "OmniState",
};
/// `geometry_msgs/msg/WrenchStamped`.
pub const WRENCH_STAMPED: TypeName = TypeName {
    package: "geometry_msgs",
    name: "WrenchStamped",
};
/// `omni_msgs/msg/OmniFeedback`.
pub const OMNI_FEEDBACK: TypeName = TypeName {
    package: "omni_msgs",
    name: "OmniFeedback",
};
/// `omni_msgs/msg/OmniButtonEvent`.
pub const OMNI_BUTTON_EVENT: TypeName = TypeName {
    package: "omni_msgs",
    name: "OmniButtonEvent",
};
/// `std_msgs/msg/String`.
pub const STRING: TypeName = TypeName {
    package: "std_msgs",
    name: "String",
};
/// `std_msgs/msg/Float64MultiArray`.
pub const FLOAT64_MULTI_ARRAY: TypeName = TypeName {
    package: "std_msgs",
    name: "Float64MultiArray",
};
