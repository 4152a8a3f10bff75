//! Frame length, hop and window of the PSD framing.

use super::window::WindowKind;
use crate::Error;

/// The frame lengths `microfft` transforms here, in samples.
pub const SUPPORTED_FRAME_LENS: [usize; 6] = [8, 16, 32, 64, 128, 256];

/// The longest supported frame, in samples; fixed-size storage is sized for it.
pub const MAX_FRAME_LEN: usize = 256;

/// The most bins a one-sided PSD can have (`MAX_FRAME_LEN / 2 + 1`).
pub const MAX_BINS: usize = MAX_FRAME_LEN / 2 + 1;

/// How a sample stream is cut into frames: frame length k, hop and window.
///
/// Frames start at samples 0, hop, 2·hop, … and each holds k consecutive
/// samples; a frame exists only if all k samples do (no padding). The paper
/// (§3.1) uses k = 16 with 50 % overlap (hop 8) on velocity sampled at
/// 100 Hz, which is [`FrameConfig::default`]. A value of this type is always
/// valid: it is only made by [`FrameConfig::new`] (or deserialised through it).
///
/// # Examples
/// ```
/// use intent_core::psd::{FrameConfig, WindowKind};
///
/// let config = FrameConfig::default();
/// assert_eq!((config.frame_len(), config.hop(), config.n_bins()), (16, 8, 9));
/// // 100 samples: frames start at 0, 8, …, 80.
/// assert_eq!(config.n_frames(100), 11);
///
/// let wide = FrameConfig::new(64, 16, WindowKind::Periodic)?;
/// assert_eq!(wide.n_bins(), 33);
/// assert!(FrameConfig::new(20, 8, WindowKind::Symmetric).is_err());
/// # Ok::<(), intent_core::Error>(())
/// ```
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(try_from = "FrameConfigFields")
)]
pub struct FrameConfig {
    frame_len: usize,
    hop: usize,
    window: WindowKind,
}

impl FrameConfig {
    /// Checks and builds a configuration: `frame_len` (k, samples) one of
    /// [`SUPPORTED_FRAME_LENS`], `hop` (samples) in 1..=k.
    ///
    /// # Errors
    /// [`Error::UnsupportedFrameLength`] if k is not supported;
    /// [`Error::InvalidHop`] if `hop` is 0 or larger than k.
    pub const fn new(frame_len: usize, hop: usize, window: WindowKind) -> Result<Self, Error> {
        if !is_supported_frame_len(frame_len) {
            return Err(Error::UnsupportedFrameLength { frame_len });
        }
        if hop == 0 || hop > frame_len {
            return Err(Error::InvalidHop { hop, frame_len });
        }
        Ok(Self {
            frame_len,
            hop,
            window,
        })
    }

    /// Frame length k, in samples.
    #[inline]
    pub const fn frame_len(&self) -> usize {
        self.frame_len
    }

    /// Distance between the starts of consecutive frames, in samples.
    #[inline]
    pub const fn hop(&self) -> usize {
        self.hop
    }

    /// The Hamming window applied to every frame.
    #[inline]
    pub const fn window(&self) -> WindowKind {
        self.window
    }

    /// Number of bins of one one-sided PSD: k/2 + 1 (DC to Nyquist).
    #[inline]
    pub const fn n_bins(&self) -> usize {
        self.frame_len / 2 + 1
    }

    /// Number of whole frames in a signal of `signal_len` samples:
    /// 0 if `signal_len < k`, else `(signal_len − k) / hop + 1`.
    #[inline]
    pub const fn n_frames(&self, signal_len: usize) -> usize {
        if signal_len < self.frame_len {
            0
        } else {
            (signal_len - self.frame_len) / self.hop + 1
        }
    }

    /// Length of the row-major output (`n_frames × n_bins` values) that a
    /// batch over `signal_len` samples writes.
    #[inline]
    pub const fn output_len(&self, signal_len: usize) -> usize {
        self.n_frames(signal_len) * self.n_bins()
    }
}

impl Default for FrameConfig {
    /// The paper's framing (§3.1): k = 16, hop 8, symmetric Hamming window.
    fn default() -> Self {
        Self {
            frame_len: 16,
            hop: 8,
            window: WindowKind::Symmetric,
        }
    }
}

/// Whether `frame_len` is one of [`SUPPORTED_FRAME_LENS`].
const fn is_supported_frame_len(frame_len: usize) -> bool {
    matches!(frame_len, 8 | 16 | 32 | 64 | 128 | 256)
}

/// The unchecked serialised form; deserialisation goes through
/// [`FrameConfig::new`] so an invalid file gives an error, not an invalid value.
#[cfg(feature = "serde")]
#[derive(serde::Deserialize)]
struct FrameConfigFields {
    frame_len: usize,
    hop: usize,
    #[serde(default)]
    window: WindowKind,
}

#[cfg(feature = "serde")]
impl TryFrom<FrameConfigFields> for FrameConfig {
    type Error = Error;

    fn try_from(fields: FrameConfigFields) -> Result<Self, Error> {
        Self::new(fields.frame_len, fields.hop, fields.window)
    }
}

#[cfg(all(test, feature = "serde"))]
mod tests {
    use super::*;
    use serde::de::value::{Error as DeError, MapDeserializer};
    use serde::Deserialize;

    fn from_map(entries: [(&'static str, usize); 2]) -> Result<FrameConfig, DeError> {
        FrameConfig::deserialize(MapDeserializer::<_, DeError>::new(entries.into_iter()))
    }

    #[test]
    fn deserialising_validates_and_defaults_the_window() {
        let config = from_map([("frame_len", 32), ("hop", 8)]);
        assert_eq!(
            config.ok(),
            FrameConfig::new(32, 8, WindowKind::Symmetric).ok()
        );
        assert!(from_map([("frame_len", 16), ("hop", 0)]).is_err());
        assert!(from_map([("frame_len", 20), ("hop", 4)]).is_err());
    }
}
