//! From a driver's message to the loop's planar sample: units to metres,
//! the chosen plane's two axes, the header stamp; and the CDR decoding the
//! subscription does, as a function the fuzz target and the bench call.

use serde::de::DeserializeOwned;

use crate::msg::{OmniState, PoseStamped, Time, TwistStamped};

/// Which message the pose topic carries.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PoseKind {
    /// `geometry_msgs/PoseStamped`: position only; the velocity is the
    /// backward difference on the recognition grid.
    PoseStamped,
    /// `geometry_msgs/TwistStamped`: velocity only (no scene can be used).
    TwistStamped,
    /// `omni_msgs/OmniState`: position and velocity.
    OmniState,
}

impl PoseKind {
    /// The driver's length unit when the user names none: metres for the
    /// geometry messages, millimetres for `OmniState` (the `omni_common`
    /// drivers' default `units` parameter).
    pub fn default_units(self) -> Units {
        match self {
            Self::PoseStamped | Self::TwistStamped => Units::Metres,
            Self::OmniState => Units::Millimetres,
        }
    }

    /// Whether the message carries a position.
    pub fn has_position(self) -> bool {
        !matches!(self, Self::TwistStamped)
    }
}

/// Length unit of the driver's messages.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Units {
    /// Metres.
    Metres,
    /// Millimetres.
    Millimetres,
}

impl Units {
    /// Factor to metres.
    pub fn scale(self) -> f64 {
        match self {
            Self::Metres => 1.0,
            Self::Millimetres => 1e-3,
        }
    }
}

/// The two axes of the device frame that are the model's plane.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Plane {
    /// x and y.
    Xy,
    /// x and z.
    Xz,
    /// y and z.
    Yz,
}

impl Plane {
    /// Indices of the plane's two axes in (x, y, z).
    pub fn axes(self) -> [usize; 2] {
        match self {
            Self::Xy => [0, 1],
            Self::Xz => [0, 2],
            Self::Yz => [1, 2],
        }
    }

    /// The planar components of `v`.
    pub fn project(self, v: [f64; 3]) -> [f64; 2] {
        let [a, b] = self.axes();
        [
            v.get(a).copied().unwrap_or(0.0),
            v.get(b).copied().unwrap_or(0.0),
        ]
    }

    /// The 3-D vector whose plane components are `f` (zero off the plane).
    pub fn lift(self, f: [f64; 2]) -> [f64; 3] {
        let mut out = [0.0; 3];
        for (&axis, value) in self.axes().iter().zip(f) {
            if let Some(slot) = out.get_mut(axis) {
                *slot = value;
            }
        }
        out
    }
}

/// One pose as the loop takes it, SI.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PoseSample {
    /// Header stamp, ns since the epoch.
    pub stamp_ns: i64,
    /// Planar position, m (`None`: the message has none).
    pub position: Option<[f64; 2]>,
    /// Planar velocity, m/s (`None`: estimated by the loop).
    pub velocity: Option<[f64; 2]>,
    /// Position in the driver's own unit and frame (for `OmniFeedback`'s
    /// lock position).
    pub raw_position: [f64; 3],
}

/// Why a message cannot be used (a bad message ends the session).
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum InputError {
    /// The header stamp is zero or its nanoseconds are out of range.
    #[error("the header stamp is zero or invalid (the driver must stamp its messages)")]
    NoStamp,
    /// A position or velocity component is NaN or infinite.
    #[error("a position or velocity component is not finite")]
    NonFinite,
    /// The CDR payload does not decode as the topic's type.
    #[error("the payload does not decode as the topic's message type")]
    Decode,
}

/// How the driver's values become SI planar values.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Frame {
    /// Factor to metres.
    pub scale: f64,
    /// The model's plane.
    pub plane: Plane,
}

impl Frame {
    fn planar(&self, v: [f64; 3]) -> Result<[f64; 2], InputError> {
        let [x, y] = self.plane.project(v);
        let out = [x * self.scale, y * self.scale];
        if out.iter().all(|c| c.is_finite()) && v.iter().all(|c| c.is_finite()) {
            Ok(out)
        } else {
            Err(InputError::NonFinite)
        }
    }
}

fn stamp(t: Time) -> Result<i64, InputError> {
    t.to_ns().ok_or(InputError::NoStamp)
}

/// A `PoseStamped` as a sample.
///
/// # Errors
/// [`InputError::NoStamp`], [`InputError::NonFinite`].
pub fn from_pose(m: &PoseStamped, frame: &Frame) -> Result<PoseSample, InputError> {
    let raw = m.pose.position.to_array();
    Ok(PoseSample {
        stamp_ns: stamp(m.header.stamp)?,
        position: Some(frame.planar(raw)?),
        velocity: None,
        raw_position: raw,
    })
}

/// A `TwistStamped` as a sample.
///
/// # Errors
/// [`InputError::NoStamp`], [`InputError::NonFinite`].
pub fn from_twist(m: &TwistStamped, frame: &Frame) -> Result<PoseSample, InputError> {
    Ok(PoseSample {
        stamp_ns: stamp(m.header.stamp)?,
        position: None,
        velocity: Some(frame.planar(m.twist.linear.to_array())?),
        raw_position: [0.0; 3],
    })
}

/// An `OmniState` as a sample.
///
/// # Errors
/// [`InputError::NoStamp`], [`InputError::NonFinite`].
pub fn from_omni_state(m: &OmniState, frame: &Frame) -> Result<PoseSample, InputError> {
    let raw = m.pose.position.to_array();
    Ok(PoseSample {
        stamp_ns: stamp(m.header.stamp)?,
        position: Some(frame.planar(raw)?),
        velocity: Some(frame.planar(m.velocity.to_array())?),
        raw_position: raw,
    })
}

/// Decodes a serialized payload (the 4-byte encapsulation header, then
/// CDR) as `T`, the way the subscription does: rustdds'
/// `CDRDeserializerAdapter` accepts CDR_BE, CDR_LE and PL_CDR_LE (which it
/// reads as little-endian CDR) and hands the body to `cdr_encoding`.
///
/// # Errors
/// [`InputError::Decode`] for an unknown encapsulation or a payload that
/// is not a `T`.
pub fn decode_cdr<T: DeserializeOwned>(payload: &[u8]) -> Result<T, InputError> {
    use ros2_client::dds::rustdds::cdr_encoding::CdrDeserializer;
    let (head, body) = payload.split_at_checked(4).ok_or(InputError::Decode)?;
    let value = match head {
        [0x00, 0x01 | 0x03, _, _] => {
            T::deserialize(&mut CdrDeserializer::<byteorder::LittleEndian>::new(body))
        }
        [0x00, 0x00, _, _] => {
            T::deserialize(&mut CdrDeserializer::<byteorder::BigEndian>::new(body))
        }
        _ => return Err(InputError::Decode),
    };
    value.map_err(|_| InputError::Decode)
}

/// A payload of `value`: the little-endian CDR encapsulation header and
/// CDR, as a publisher sends it.
///
/// # Errors
/// [`InputError::Decode`] if the value cannot be serialized.
pub fn encode_cdr<T: serde::Serialize>(value: &T) -> Result<Vec<u8>, InputError> {
    use ros2_client::dds::rustdds::cdr_encoding;
    let body = cdr_encoding::to_vec::<T, byteorder::LittleEndian>(value)
        .map_err(|_| InputError::Decode)?;
    let mut out = Vec::with_capacity(body.len() + 4);
    out.extend_from_slice(&[0x00, 0x01, 0x00, 0x00]);
    out.extend_from_slice(&body);
    Ok(out)
}
