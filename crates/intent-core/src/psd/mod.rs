//! PSD framing of a velocity stream (paper §3.1, eq. 3).
//!
//! Each velocity component (sampled at 100 Hz in the paper) is cut into
//! frames of k samples (paper: 16) that start every hop samples (paper: 8,
//! 50 % overlap). Each frame is multiplied by a Hamming window, transformed
//! by the `microfft` real FFT, and reduced to a one-sided power spectral
//! density of k/2 + 1 bins (paper: 9), normalised by H = k·Σh².
//!
//! - [`hamming`], [`WindowKind`]: the window (symmetric by default, as
//!   MATLAB's `hamming(k)` / `np.hamming(k)`; periodic as an option).
//! - [`FrameConfig`]: frame length, hop and window, validated.
//! - [`PsdEstimator`]: the PSD of one frame, or of a whole signal into a
//!   row-major matrix ([`batch`] is the one-call form).
//! - [`Framer`]: the streaming form, one sample (or a slice) at a time.
//!
//! Streaming and batch results are bit-identical: both run one kernel.
//!
//! # Examples
//! ```
//! use intent_core::psd::{FrameConfig, Framer, PsdEstimator};
//!
//! let config = FrameConfig::default();
//! let signal: Vec<f32> = (0..64).map(|n| 0.01 * (n as f32 * 0.7).cos()).collect();
//!
//! let mut batch = vec![0.0f32; config.output_len(signal.len())];
//! let frames = PsdEstimator::new(config).batch(&signal, &mut batch)?;
//!
//! let mut framer = Framer::new(config);
//! let mut streamed = Vec::new();
//! for &v in &signal {
//!     if let Some(psd) = framer.push(v)? {
//!         streamed.extend_from_slice(psd);
//!     }
//! }
//! assert_eq!(streamed.len(), frames * config.n_bins());
//! assert_eq!(streamed, batch);
//! # Ok::<(), intent_core::Error>(())
//! ```

/// Runs `$call` with the const generic `$k` bound to the frame length; any
/// other length (a checked [`FrameConfig`] never has one) gives
/// [`Error::UnsupportedFrameLength`](crate::Error::UnsupportedFrameLength).
macro_rules! dispatch {
    ($frame_len:expr, $k:ident => $call:expr) => {
        match $frame_len {
            8 => {
                const $k: usize = 8;
                $call
            }
            16 => {
                const $k: usize = 16;
                $call
            }
            32 => {
                const $k: usize = 32;
                $call
            }
            64 => {
                const $k: usize = 64;
                $call
            }
            128 => {
                const $k: usize = 128;
                $call
            }
            256 => {
                const $k: usize = 256;
                $call
            }
            frame_len => Err(Error::UnsupportedFrameLength { frame_len }),
        }
    };
}

mod config;
mod framer;
mod spectrum;
mod window;

pub use config::{FrameConfig, MAX_BINS, MAX_FRAME_LEN, SUPPORTED_FRAME_LENS};
pub use framer::Framer;
pub use spectrum::{batch, PsdEstimator};
pub use window::{hamming, WindowKind};
