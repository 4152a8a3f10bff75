//! One-sided PSD of Hamming-windowed frames through the `microfft` real FFT
//! (paper §3.1, eq. 3), for one frame or a whole signal.

use microfft::Complex32;

use super::config::{FrameConfig, MAX_FRAME_LEN};
use super::window::fill_hamming;
use crate::Error;

/// The PSD of one frame and of whole signals, for one [`FrameConfig`].
///
/// For a frame x of k samples, window h and z = FFT(h·x) (unnormalised,
/// `z_i = Σ_n h_n x_n e^{−2πi·in/k}`), bin i of the one-sided PSD is (paper
/// eq. 3, whose `f_{k/2}` is a typo for `z_{k/2}`):
///
/// - P₀ = |z₀|² / H,
/// - Pᵢ = (|zᵢ|² + |z_{k−i}|²) / H = 2|zᵢ|² / H for i = 1..k/2−1 (x is real),
/// - P_{k/2} = |z_{k/2}|² / H,
///
/// with H = k·Σh². The unit is (unit of x)² per frequency bin when the sample
/// rate is taken as k (so bins are one unit apart). This equals
/// `scipy.signal.spectrogram(x, fs=k, window=h, nperseg=k,
/// noverlap=k−hop, detrend=False, scaling="density", mode="psd")`: scipy's
/// density scaling divides by fs·Σh², which is H when fs = k. For a
/// density in (unit of x)²/Hz at a real sample rate f_s (Hz; 100 Hz in the
/// paper), multiply every bin by k/f_s.
///
/// The window is computed in f64 and stored in f32; H is the f64 sum over the
/// stored f32 window, and the scale factors 1/H and 2/H are rounded once to f32.
/// The transform and the powers are f32. The value holds about 1 KiB of window.
///
/// A finite input whose power overflows f32 (|x| above about 10¹⁷) gives
/// infinite *or NaN* bins (∞ − ∞ inside the transform; found by fuzzing);
/// no input makes it panic. The recogniser saturates its inputs at 10¹⁵ so
/// its spectra stay finite.
///
/// # Examples
/// ```
/// use intent_core::psd::{FrameConfig, PsdEstimator};
///
/// let psd = PsdEstimator::new(FrameConfig::default()); // k = 16, hop 8
/// let signal: Vec<f32> = (0..40).map(|n| (n as f32 * 0.3).sin()).collect();
/// let mut out = vec![0.0f32; psd.config().output_len(signal.len())];
/// let frames = psd.batch(&signal, &mut out)?;
/// assert_eq!(frames, 4); // frames start at 0, 8, 16, 24
/// assert_eq!(out.len(), 4 * 9);
///
/// let mut one = [0.0f32; 9];
/// psd.frame(&signal[8..24], &mut one)?;
/// assert_eq!(one, out[9..18]);
/// # Ok::<(), intent_core::Error>(())
/// ```
#[derive(Clone, Debug, PartialEq)]
pub struct PsdEstimator {
    config: FrameConfig,
    /// The window in its first k entries; the rest are zero.
    window: [f32; MAX_FRAME_LEN],
    /// H = k·Σh² (f64).
    normalisation: f64,
    scales: Scales,
}

/// The per-bin factors 1/H (DC and Nyquist) and 2/H (the paired bins).
#[derive(Clone, Copy, Debug, PartialEq)]
struct Scales {
    single: f32,
    paired: f32,
}

impl PsdEstimator {
    /// Builds the estimator: computes the window and H = k·Σh².
    pub fn new(config: FrameConfig) -> Self {
        let k = config.frame_len();
        let mut window = [0.0f32; MAX_FRAME_LEN];
        fill_hamming(config.window(), &mut window[..k]);
        let energy: f64 = window[..k]
            .iter()
            .map(|&h| f64::from(h) * f64::from(h))
            .sum();
        let normalisation = k as f64 * energy;
        Self {
            config,
            window,
            normalisation,
            scales: Scales {
                single: (1.0 / normalisation) as f32,
                paired: (2.0 / normalisation) as f32,
            },
        }
    }

    /// The framing this estimator was built for.
    #[inline]
    pub fn config(&self) -> &FrameConfig {
        &self.config
    }

    /// The window h applied to each frame (k values, dimensionless).
    #[inline]
    pub fn window(&self) -> &[f32] {
        &self.window[..self.config.frame_len()]
    }

    /// H = k·Σh², the normalisation of paper eq. 3 (f64, dimensionless).
    #[inline]
    pub fn normalisation(&self) -> f64 {
        self.normalisation
    }

    /// Writes the one-sided PSD (k/2 + 1 bins) of one frame of k samples to
    /// `out[..k/2 + 1]`.
    ///
    /// # Errors
    /// [`Error::LengthMismatch`] if `frame` does not hold exactly k samples;
    /// [`Error::BufferTooSmall`] if `out` holds fewer than k/2 + 1 values;
    /// [`Error::NonFinite`] if `frame` holds a NaN or an infinity.
    /// `out` is untouched on error.
    pub fn frame(&self, frame: &[f32], out: &mut [f32]) -> Result<(), Error> {
        let k = self.config.frame_len();
        if frame.len() != k {
            return Err(Error::LengthMismatch {
                what: "frame",
                expected: k,
                actual: frame.len(),
            });
        }
        check_out("out", self.config.n_bins(), out.len())?;
        check_finite("frame", frame)?;
        self.frame_unchecked(frame, out)
    }

    /// Writes the PSDs of every whole frame of `signal` (frames start at 0,
    /// hop, 2·hop, …) to `out` row-major, one row of k/2 + 1 bins per frame,
    /// and returns the number of frames written,
    /// [`FrameConfig::n_frames`]`(signal.len())`. A signal shorter than k
    /// gives 0 frames. Values of `out` past the rows written are untouched.
    ///
    /// The numbers are bit-identical to feeding the same samples to a
    /// [`Framer`](super::Framer): both run the same per-frame kernel.
    ///
    /// # Errors
    /// [`Error::BufferTooSmall`] if `out` holds fewer than
    /// [`FrameConfig::output_len`]`(signal.len())` values;
    /// [`Error::NonFinite`] if any sample of `signal` is NaN or infinite
    /// (the index is the sample's). Nothing is written on error.
    pub fn batch(&self, signal: &[f32], out: &mut [f32]) -> Result<usize, Error> {
        check_out("out", self.config.output_len(signal.len()), out.len())?;
        check_finite("signal", signal)?;
        dispatch!(self.config.frame_len(), K => self.batch_k::<K>(signal, out))
    }

    /// The PSD of one frame whose length (k) and values were checked, into
    /// `out`, which holds at least k/2 + 1 values.
    ///
    /// The error cannot occur for a checked frame: it stands in for the
    /// panic that a failed fixed-size conversion would otherwise need.
    #[inline]
    pub(crate) fn frame_unchecked(&self, frame: &[f32], out: &mut [f32]) -> Result<(), Error> {
        dispatch!(self.config.frame_len(), K => self.frame_k::<K>(frame, out))
    }

    /// The window as a fixed-size array and the bin scales, for a kernel
    /// generic over k = K; `None` only if K is not this estimator's k.
    #[inline]
    pub(crate) fn kernel<const K: usize>(&self) -> Option<Kernel<'_, K>> {
        if K != self.config.frame_len() {
            return None;
        }
        let window = self.window.first_chunk::<K>()?;
        Some(Kernel {
            window,
            scales: self.scales,
        })
    }

    #[inline]
    fn frame_k<const K: usize>(&self, frame: &[f32], out: &mut [f32]) -> Result<(), Error>
    where
        Size<K>: RealFft<K>,
    {
        let (Some(kernel), Some(frame)) = (self.kernel::<K>(), frame.first_chunk::<K>()) else {
            return Err(Error::UnsupportedFrameLength { frame_len: K });
        };
        let mut spectrum = [0.0f32; K];
        kernel.transform(frame, &mut spectrum);
        kernel.power(&spectrum, out);
        Ok(())
    }

    fn batch_k<const K: usize>(&self, signal: &[f32], out: &mut [f32]) -> Result<usize, Error>
    where
        Size<K>: RealFft<K>,
    {
        let Some(kernel) = self.kernel::<K>() else {
            return Err(Error::UnsupportedFrameLength { frame_len: K });
        };
        let hop = self.config.hop();
        let n_frames = self.config.n_frames(signal.len());
        let mut rows = out.chunks_exact_mut(K / 2 + 1);
        let mut pipeline = Pipeline::<K>::new();
        let mut written = 0;
        let mut emit = |spectrum: &[f32; K]| {
            if let Some(row) = rows.next() {
                kernel.power(spectrum, row);
                written += 1;
            }
        };
        for start in (0..n_frames).map(|f| f * hop) {
            let Some(frame) = signal.get(start..).and_then(<[f32]>::first_chunk::<K>) else {
                break;
            };
            if let Some(spectrum) = pipeline.push(&kernel, frame) {
                emit(spectrum);
            }
        }
        if let Some(spectrum) = pipeline.finish() {
            emit(spectrum);
        }
        Ok(written)
    }
}

/// Computes the PSDs of every whole frame of `signal` with the framing
/// `config` into `out` (row-major, `n_frames × n_bins`) and returns the
/// number of frames written. A shorthand for
/// [`PsdEstimator::new`]`(config).`[`batch`](PsdEstimator::batch)`(signal, out)`;
/// keep a [`PsdEstimator`] to avoid recomputing the window on every call.
///
/// # Errors
/// As [`PsdEstimator::batch`].
pub fn batch(config: FrameConfig, signal: &[f32], out: &mut [f32]) -> Result<usize, Error> {
    PsdEstimator::new(config).batch(signal, out)
}

/// Errors with [`Error::BufferTooSmall`] unless `actual >= required`.
#[inline]
pub(crate) fn check_out(what: &'static str, required: usize, actual: usize) -> Result<(), Error> {
    if actual < required {
        Err(Error::BufferTooSmall {
            what,
            required,
            actual,
        })
    } else {
        Ok(())
    }
}

/// Errors with [`Error::NonFinite`] at the first NaN or infinity of `values`.
///
/// Scans blocks branch-free (so the compiler vectorises the scan) and looks
/// for the index only in the block that fails: several times faster than a
/// per-element early exit on long signals.
pub(crate) fn check_finite(what: &'static str, values: &[f32]) -> Result<(), Error> {
    const BLOCK: usize = 64;
    for (b, block) in values.chunks(BLOCK).enumerate() {
        if !block.iter().fold(true, |all, v| all & v.is_finite()) {
            let within = block.iter().position(|v| !v.is_finite()).unwrap_or(0);
            return Err(Error::NonFinite {
                what,
                index: b * BLOCK + within,
            });
        }
    }
    Ok(())
}

/// The per-frame kernel of paper eq. 3 for k = K, shared by the batch and
/// the streaming paths so both give the same bits.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Kernel<'a, const K: usize> {
    window: &'a [f32; K],
    scales: Scales,
}

impl<const K: usize> Kernel<'_, K>
where
    Size<K>: RealFft<K>,
{
    /// Windows `frame` and real-FFTs it into `spectrum`, in `microfft`'s
    /// packed layout: `[re z₀, z_{k/2}, re z₁, im z₁, …]`.
    #[inline(always)]
    pub(crate) fn transform(&self, frame: &[f32; K], spectrum: &mut [f32; K]) {
        for ((x, &sample), &h) in spectrum.iter_mut().zip(frame).zip(self.window) {
            *x = sample * h;
        }
        // The FFT works in place: its output is a view of `spectrum`.
        let _ = Size::<K>::rfft(spectrum);
    }

    /// Writes the one-sided PSD of a packed `spectrum` to `out[..=K/2]`
    /// (nothing if `out` is shorter).
    #[inline(always)]
    pub(crate) fn power(&self, spectrum: &[f32; K], out: &mut [f32]) {
        let half = K / 2;
        let Some(out) = out.get_mut(..=half) else {
            return;
        };
        let Scales { single, paired } = self.scales;
        // microfft packs the real Nyquist coefficient z_{k/2} into the
        // imaginary part of the (real) DC bin.
        out[0] = spectrum[0] * spectrum[0] * single;
        out[half] = spectrum[1] * spectrum[1] * single;
        for (p, z) in out[1..half]
            .iter_mut()
            .zip(spectrum.chunks_exact(2).skip(1))
        {
            *p = (z[0] * z[0] + z[1] * z[1]) * paired;
        }
    }
}

/// Two frames in flight: the power of frame f is computed after the FFT of
/// frame f + 1. Reading an FFT's output right after it was written stalls
/// the CPU (the narrow stores cannot forward to the wide loads of the power
/// loop); one FFT in between hides that. The numbers are the same.
pub(crate) struct Pipeline<const K: usize> {
    spectra: [[f32; K]; 2],
    /// Slot the next frame goes to.
    next: usize,
    /// Whether the other slot holds a spectrum not yet handed out.
    pending: bool,
}

impl<const K: usize> Pipeline<K>
where
    Size<K>: RealFft<K>,
{
    /// An empty pipeline.
    #[inline]
    pub(crate) fn new() -> Self {
        Self {
            spectra: [[0.0; K]; 2],
            next: 0,
            pending: false,
        }
    }

    /// Transforms `frame`; returns the spectrum of the frame pushed before
    /// it, if there was one.
    #[inline(always)]
    pub(crate) fn push(&mut self, kernel: &Kernel<'_, K>, frame: &[f32; K]) -> Option<&[f32; K]> {
        let slot = self.next & 1;
        kernel.transform(frame, &mut self.spectra[slot]);
        self.next = slot ^ 1;
        let previous = core::mem::replace(&mut self.pending, true);
        previous.then_some(&self.spectra[slot ^ 1])
    }

    /// Returns the spectrum of the last frame pushed, if not handed out yet.
    #[inline]
    pub(crate) fn finish(&mut self) -> Option<&[f32; K]> {
        let pending = core::mem::replace(&mut self.pending, false);
        pending.then_some(&self.spectra[(self.next ^ 1) & 1])
    }
}

/// A frame length, as a type, so the FFT of that length can be picked at
/// compile time inside a function generic over it.
pub(crate) struct Size<const K: usize>;

/// The in-place `microfft` real FFT of length K: k/2 complex values, the
/// Nyquist coefficient in the imaginary part of the first.
pub(crate) trait RealFft<const K: usize> {
    /// Transforms `x` in place and returns the k/2 packed coefficients.
    fn rfft(x: &mut [f32; K]) -> &mut [Complex32];
}

macro_rules! real_fft {
    ($($k:literal => $f:path),* $(,)?) => {$(
        impl RealFft<$k> for Size<$k> {
            #[inline(always)]
            fn rfft(x: &mut [f32; $k]) -> &mut [Complex32] {
                $f(x)
            }
        }
    )*};
}

real_fft! {
    8 => microfft::real::rfft_8,
    16 => microfft::real::rfft_16,
    32 => microfft::real::rfft_32,
    64 => microfft::real::rfft_64,
    128 => microfft::real::rfft_128,
    256 => microfft::real::rfft_256,
}
