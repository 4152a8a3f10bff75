//! Streaming PSD framing: one sample in, a PSD out whenever a frame completes.

use super::config::{FrameConfig, MAX_BINS, MAX_FRAME_LEN};
use super::spectrum::{check_finite, check_out, Kernel, Pipeline, PsdEstimator, RealFft, Size};
use crate::Error;

/// Cuts a sample stream into overlapping frames and returns the one-sided
/// PSD of each frame as soon as its last sample arrives (paper §3.1).
///
/// The first frame completes with sample k, then one every hop samples, so
/// the framer emits exactly the frames a [`PsdEstimator::batch`] over the
/// same samples would, with bit-identical values (the same kernel). All
/// storage is inline and sized for k ≤ 256 (about 3 KiB); nothing allocates.
/// The slice forms also use 3·k values of stack (3 KiB at k = 256).
///
/// # Errors and state
/// A NaN or infinite sample is rejected: the call returns
/// [`Error::NonFinite`] and the framer is left exactly as before the call
/// (the bad sample, or the whole slice for the slice forms, is not
/// consumed). Framing then continues as if the rejected samples never
/// existed; call [`Framer::reset`] instead if a gap in time must not be
/// bridged by a frame.
///
/// # Examples
/// ```
/// use intent_core::psd::{FrameConfig, Framer};
///
/// let mut framer = Framer::new(FrameConfig::default()); // k = 16, hop 8
/// let mut frames = 0;
/// for n in 0..40 {
///     let v = (n as f32 * 0.3).sin(); // a velocity sample, m/s
///     if let Some(psd) = framer.push(v)? {
///         assert_eq!(psd.len(), 9);
///         frames += 1;
///     }
/// }
/// assert_eq!(frames, 4); // after samples 16, 24, 32 and 40
///
/// // Many samples at once, into a caller buffer of whole rows.
/// framer.reset();
/// let samples = [0.25f32; 100];
/// let mut out = [0.0f32; 11 * 9];
/// assert_eq!(framer.push_slice(&samples, &mut out)?, 11);
/// # Ok::<(), intent_core::Error>(())
/// ```
#[derive(Clone, Debug)]
pub struct Framer {
    psd: PsdEstimator,
    /// The samples of the frame being filled, oldest first, in `buffer[..filled]`.
    buffer: [f32; MAX_FRAME_LEN],
    /// Samples held; always below k between calls.
    filled: usize,
    /// The PSD of the last completed frame in its first k/2 + 1 values.
    output: [f32; MAX_BINS],
}

impl Framer {
    /// A framer with an empty buffer.
    pub fn new(config: FrameConfig) -> Self {
        Self::with_estimator(PsdEstimator::new(config))
    }

    /// A framer with an empty buffer that uses `psd` (and its framing).
    pub fn with_estimator(psd: PsdEstimator) -> Self {
        Self {
            psd,
            buffer: [0.0; MAX_FRAME_LEN],
            filled: 0,
            output: [0.0; MAX_BINS],
        }
    }

    /// The framing in use.
    #[inline]
    pub fn config(&self) -> &FrameConfig {
        self.psd.config()
    }

    /// The per-frame estimator (window, normalisation).
    #[inline]
    pub fn estimator(&self) -> &PsdEstimator {
        &self.psd
    }

    /// Forgets every buffered sample: the next frame starts with the next sample.
    #[inline]
    pub fn reset(&mut self) {
        self.filled = 0;
    }

    /// Samples held toward the next frame (0..k).
    #[inline]
    pub fn buffered(&self) -> usize {
        self.filled
    }

    /// How many frames pushing `n_samples` more samples would complete;
    /// times [`FrameConfig::n_bins`] it sizes the output of [`Framer::push_slice`].
    #[inline]
    pub fn frames_after(&self, n_samples: usize) -> usize {
        let config = self.psd.config();
        let total = self.filled.saturating_add(n_samples);
        if total < config.frame_len() {
            0
        } else {
            (total - config.frame_len()) / config.hop() + 1
        }
    }

    /// Pushes one sample; returns the PSD (k/2 + 1 bins) of the frame it
    /// completes, or `None` if no frame completes.
    ///
    /// # Errors
    /// [`Error::NonFinite`] (index 0) if `sample` is NaN or infinite; the
    /// framer is unchanged (see the type's documentation).
    #[inline]
    pub fn push(&mut self, sample: f32) -> Result<Option<&[f32]>, Error> {
        if !sample.is_finite() {
            return Err(Error::NonFinite {
                what: "sample",
                index: 0,
            });
        }
        let k = self.psd.config().frame_len();
        self.buffer[self.filled] = sample;
        self.filled += 1;
        if self.filled < k {
            return Ok(None);
        }
        if let Err(error) = self
            .psd
            .frame_unchecked(&self.buffer[..k], &mut self.output)
        {
            self.filled -= 1;
            return Err(error);
        }
        self.advance();
        Ok(Some(&self.output[..self.psd.config().n_bins()]))
    }

    /// Pushes many samples and writes the PSD of every frame they complete
    /// to `out`, row-major (k/2 + 1 bins a row), oldest first; returns the
    /// number of frames written, [`Framer::frames_after`]`(samples.len())`.
    /// Values of `out` past the rows written are untouched.
    ///
    /// # Errors
    /// [`Error::BufferTooSmall`] if `out` holds fewer than
    /// `frames_after(samples.len()) × n_bins` values; [`Error::NonFinite`]
    /// (with the sample's index in `samples`) if any sample is NaN or
    /// infinite. The whole slice is checked first: on error nothing is
    /// consumed, nothing is written and the framer is unchanged.
    pub fn push_slice(&mut self, samples: &[f32], out: &mut [f32]) -> Result<usize, Error> {
        let n_bins = self.psd.config().n_bins();
        let frames = self.frames_after(samples.len());
        check_out("out", frames.saturating_mul(n_bins), out.len())?;
        check_finite("samples", samples)?;
        dispatch!(self.psd.config().frame_len(), K => self.push_slice_k::<K>(samples, out))
    }

    /// Pushes many samples and calls `on_frame` with the PSD (k/2 + 1 bins)
    /// of every frame they complete, oldest first; returns the number of
    /// frames completed.
    ///
    /// # Errors
    /// [`Error::NonFinite`] (with the sample's index in `samples`) if any
    /// sample is NaN or infinite. The whole slice is checked first: on error
    /// nothing is consumed, `on_frame` is not called and the framer is
    /// unchanged.
    pub fn push_slice_with<F>(&mut self, samples: &[f32], on_frame: F) -> Result<usize, Error>
    where
        F: FnMut(&[f32]),
    {
        check_finite("samples", samples)?;
        dispatch!(self.psd.config().frame_len(), K => self.push_slice_with_k::<K, F>(samples, on_frame))
    }

    fn push_slice_k<const K: usize>(
        &mut self,
        samples: &[f32],
        out: &mut [f32],
    ) -> Result<usize, Error>
    where
        Size<K>: RealFft<K>,
    {
        let Self {
            psd,
            buffer,
            filled,
            ..
        } = self;
        let (Some(kernel), Some(frame)) = (psd.kernel::<K>(), buffer.first_chunk_mut::<K>()) else {
            return Err(Error::UnsupportedFrameLength { frame_len: K });
        };
        let mut rows = out.chunks_exact_mut(K / 2 + 1);
        let completed = feed(
            &kernel,
            psd.config().hop(),
            frame,
            filled,
            samples,
            |spectrum| {
                if let Some(row) = rows.next() {
                    kernel.power(spectrum, row);
                }
            },
        );
        Ok(completed)
    }

    fn push_slice_with_k<const K: usize, F>(
        &mut self,
        samples: &[f32],
        mut on_frame: F,
    ) -> Result<usize, Error>
    where
        Size<K>: RealFft<K>,
        F: FnMut(&[f32]),
    {
        let Self {
            psd,
            buffer,
            filled,
            output,
        } = self;
        let (Some(kernel), Some(frame)) = (psd.kernel::<K>(), buffer.first_chunk_mut::<K>()) else {
            return Err(Error::UnsupportedFrameLength { frame_len: K });
        };
        let psd_out = &mut output[..K / 2 + 1];
        let completed = feed(
            &kernel,
            psd.config().hop(),
            frame,
            filled,
            samples,
            |spectrum| {
                kernel.power(spectrum, psd_out);
                on_frame(psd_out);
            },
        );
        Ok(completed)
    }

    /// Keeps the last k − hop samples of a completed frame as the start of the next.
    #[inline]
    fn advance(&mut self) {
        let config = self.psd.config();
        let (k, hop) = (config.frame_len(), config.hop());
        self.buffer.copy_within(hop..k, 0);
        self.filled = k - hop;
    }
}

/// Frames the stream `buffer[..*filled] ++ samples` (the buffer holds the
/// start of the next frame), hands the packed spectrum of every frame it
/// completes to `sink` (through a [`Pipeline`], all before it returns),
/// keeps the start of the following frame in the buffer and returns the
/// number of frames completed.
///
/// Frames that lie wholly inside `samples` are read from it in place; only
/// the few that straddle the buffer and `samples` are assembled, so a long
/// slice costs about what a batch over it does.
#[inline(always)]
fn feed<const K: usize>(
    kernel: &Kernel<'_, K>,
    hop: usize,
    buffer: &mut [f32; K],
    filled: &mut usize,
    samples: &[f32],
    mut sink: impl FnMut(&[f32; K]),
) -> usize
where
    Size<K>: RealFft<K>,
{
    let held = *filled;
    let total = held + samples.len();
    if total < K {
        buffer[held..total].copy_from_slice(samples);
        *filled = total;
        return 0;
    }
    // Positions below count from the start of the buffer: frame j starts at
    // j·hop; those starting before `held` straddle the buffer and `samples`.
    let n_frames = (total - K) / hop + 1;
    let mut pipeline = Pipeline::<K>::new();
    let mut assembled = [0.0f32; K];
    for start in (0..n_frames).map(|j| j * hop) {
        let frame = if start >= held {
            match samples
                .get(start - held..)
                .and_then(<[f32]>::first_chunk::<K>)
            {
                Some(frame) => frame,
                None => break,
            }
        } else {
            let from_buffer = held - start;
            assembled[..from_buffer].copy_from_slice(&buffer[start..held]);
            assembled[from_buffer..].copy_from_slice(&samples[..K - from_buffer]);
            &assembled
        };
        if let Some(spectrum) = pipeline.push(kernel, frame) {
            sink(spectrum);
        }
    }
    if let Some(spectrum) = pipeline.finish() {
        sink(spectrum);
    }
    // Keep everything from the next frame's start (fewer than K samples).
    let next = n_frames * hop;
    let keep = total - next;
    if next >= held {
        buffer[..keep].copy_from_slice(&samples[next - held..]);
    } else {
        buffer.copy_within(next..held, 0);
        buffer[held - next..keep].copy_from_slice(samples);
    }
    *filled = keep;
    n_frames
}
