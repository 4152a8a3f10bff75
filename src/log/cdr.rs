//! A small hand decoder for the three fixed ROS 2 geometry messages the
//! replay reads: `geometry_msgs/msg/PoseStamped`, `TwistStamped` and
//! `Vector3Stamped`.
//!
//! Format (OMG CDR as used by ROS 2 / Fast DDS): a 4-byte encapsulation
//! header (`00 00` = big-endian CDR, `00 01` = little-endian CDR, then two
//! option bytes), then the fields in declaration order, each aligned to its
//! own size relative to the first byte after the header. A string is a
//! `uint32` length that counts the terminating NUL, the bytes, then the NUL.
//! `std_msgs/Header` = `builtin_interfaces/Time stamp {int32 sec, uint32
//! nanosec}` + `string frame_id`; the payloads that follow are float64s,
//! so after the string the decoder aligns to 8. Trailing padding is ignored.
//! Tested against bytes written by the Python `mcap-ros2-support` package
//! (tests/data/make_cdr_fixtures.py).

use std::fmt;

/// Byte order announced by the encapsulation header.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Endian {
    /// `00 01`: little-endian CDR.
    Little,
    /// `00 00`: big-endian CDR.
    Big,
}

/// Why a payload could not be decoded.
#[derive(Debug, Clone, PartialEq, Eq)]
#[non_exhaustive]
pub enum CdrError {
    /// The payload ends before the field at byte `at` (of the body after the
    /// 4-byte header) that needs `need` bytes.
    TooShort {
        /// Body offset of the field.
        at: usize,
        /// Bytes the field needs.
        need: usize,
        /// Body length.
        len: usize,
    },
    /// The encapsulation is not plain CDR (e.g. parameter-list or XCDR2).
    UnsupportedEncapsulation([u8; 2]),
    /// `frame_id` is not UTF-8.
    FrameIdNotUtf8,
}

impl fmt::Display for CdrError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::TooShort { at, need, len } => write!(
                f,
                "CDR payload too short: {need} bytes needed at body offset {at}, body has {len}"
            ),
            Self::UnsupportedEncapsulation(k) => write!(
                f,
                "unsupported CDR encapsulation {:02x} {:02x} (only plain CDR 00 00 / 00 01)",
                k[0], k[1]
            ),
            Self::FrameIdNotUtf8 => write!(f, "frame_id is not UTF-8"),
        }
    }
}

impl std::error::Error for CdrError {}

/// `std_msgs/msg/Header`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Header<'a> {
    /// Stamp seconds.
    pub sec: i32,
    /// Stamp nanoseconds.
    pub nanosec: u32,
    /// Coordinate frame.
    pub frame_id: &'a str,
}

impl Header<'_> {
    /// The stamp in nanoseconds since the epoch.
    pub fn stamp_ns(&self) -> i64 {
        i64::from(self.sec) * 1_000_000_000 + i64::from(self.nanosec)
    }

    /// Whether the stamp is zero (the publisher did not set it).
    pub fn stamp_is_zero(&self) -> bool {
        self.sec == 0 && self.nanosec == 0
    }
}

/// `geometry_msgs/msg/PoseStamped` (position in the log's units).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PoseStamped<'a> {
    /// Header.
    pub header: Header<'a>,
    /// Position x, y, z.
    pub position: [f64; 3],
    /// Orientation quaternion x, y, z, w.
    pub orientation: [f64; 4],
}

/// `geometry_msgs/msg/TwistStamped` (linear velocity in the log's units per second).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TwistStamped<'a> {
    /// Header.
    pub header: Header<'a>,
    /// Linear velocity x, y, z.
    pub linear: [f64; 3],
    /// Angular velocity x, y, z (rad/s).
    pub angular: [f64; 3],
}

/// `geometry_msgs/msg/Vector3Stamped`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Vector3Stamped<'a> {
    /// Header.
    pub header: Header<'a>,
    /// Vector x, y, z.
    pub vector: [f64; 3],
}

struct Cursor<'a> {
    body: &'a [u8],
    pos: usize,
    endian: Endian,
}

impl<'a> Cursor<'a> {
    fn new(data: &'a [u8]) -> Result<Self, CdrError> {
        if data.len() < 4 {
            return Err(CdrError::TooShort {
                at: 0,
                need: 4,
                len: data.len(),
            });
        }
        let endian = match [data[0], data[1]] {
            [0, 0] => Endian::Big,
            [0, 1] => Endian::Little,
            k => return Err(CdrError::UnsupportedEncapsulation(k)),
        };
        Ok(Self {
            body: &data[4..],
            pos: 0,
            endian,
        })
    }

    fn take<const N: usize>(&mut self) -> Result<[u8; N], CdrError> {
        // Align to the field's size, relative to the body start.
        let at = self.pos.next_multiple_of(N);
        let bytes = self.body.get(at..at + N).ok_or(CdrError::TooShort {
            at,
            need: N,
            len: self.body.len(),
        })?;
        let mut out = [0u8; N];
        out.copy_from_slice(bytes);
        self.pos = at + N;
        Ok(out)
    }

    fn u32(&mut self) -> Result<u32, CdrError> {
        let b = self.take::<4>()?;
        Ok(match self.endian {
            Endian::Little => u32::from_le_bytes(b),
            Endian::Big => u32::from_be_bytes(b),
        })
    }

    fn i32(&mut self) -> Result<i32, CdrError> {
        let b = self.take::<4>()?;
        Ok(match self.endian {
            Endian::Little => i32::from_le_bytes(b),
            Endian::Big => i32::from_be_bytes(b),
        })
    }

    fn f64(&mut self) -> Result<f64, CdrError> {
        let b = self.take::<8>()?;
        Ok(match self.endian {
            Endian::Little => f64::from_le_bytes(b),
            Endian::Big => f64::from_be_bytes(b),
        })
    }

    fn f64s<const N: usize>(&mut self) -> Result<[f64; N], CdrError> {
        let mut out = [0.0; N];
        for v in &mut out {
            *v = self.f64()?;
        }
        Ok(out)
    }

    fn string(&mut self) -> Result<&'a str, CdrError> {
        let len = self.u32()? as usize;
        let at = self.pos;
        let bytes = at
            .checked_add(len)
            .and_then(|end| self.body.get(at..end))
            .ok_or(CdrError::TooShort {
                at,
                need: len,
                len: self.body.len(),
            })?;
        self.pos = at + len;
        // The length counts the NUL; some writers send 0 for an empty string.
        let text = bytes.strip_suffix(&[0]).unwrap_or(bytes);
        std::str::from_utf8(text).map_err(|_| CdrError::FrameIdNotUtf8)
    }

    fn header(&mut self) -> Result<Header<'a>, CdrError> {
        Ok(Header {
            sec: self.i32()?,
            nanosec: self.u32()?,
            frame_id: self.string()?,
        })
    }
}

/// The byte order of a CDR payload, from its encapsulation header.
///
/// # Errors
/// [`CdrError`] if the header is short or not plain CDR.
pub fn endian(data: &[u8]) -> Result<Endian, CdrError> {
    Cursor::new(data).map(|c| c.endian)
}

/// Decodes a `geometry_msgs/msg/PoseStamped` CDR payload.
///
/// # Errors
/// [`CdrError`] for a short payload, a non-CDR encapsulation or a non-UTF-8 frame id.
pub fn decode_pose_stamped(data: &[u8]) -> Result<PoseStamped<'_>, CdrError> {
    let mut c = Cursor::new(data)?;
    Ok(PoseStamped {
        header: c.header()?,
        position: c.f64s()?,
        orientation: c.f64s()?,
    })
}

/// Decodes a `geometry_msgs/msg/TwistStamped` CDR payload.
///
/// # Errors
/// As [`decode_pose_stamped`].
pub fn decode_twist_stamped(data: &[u8]) -> Result<TwistStamped<'_>, CdrError> {
    let mut c = Cursor::new(data)?;
    Ok(TwistStamped {
        header: c.header()?,
        linear: c.f64s()?,
        angular: c.f64s()?,
    })
}

/// Decodes a `geometry_msgs/msg/Vector3Stamped` CDR payload.
///
/// # Errors
/// As [`decode_pose_stamped`].
pub fn decode_vector3_stamped(data: &[u8]) -> Result<Vector3Stamped<'_>, CdrError> {
    let mut c = Cursor::new(data)?;
    Ok(Vector3Stamped {
        header: c.header()?,
        vector: c.f64s()?,
    })
}
