//! PSD framing (paper §3.1, eq. 3): `psd_frames` (batch) and `PsdFramer`
//! (streaming), both over the core's one kernel.

use intent_core::psd::{FrameConfig, Framer, PsdEstimator, WindowKind};
use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;

use crate::convert::{array1, array2, floats};
use crate::errors::{input_error, Failure};

/// Reads an integer size argument, refusing negative values with an
/// `InputError` (a `ValueError`) instead of an `OverflowError`.
pub fn size_arg(name: &str, value: i64) -> PyResult<usize> {
    usize::try_from(value).map_err(|_| input_error(format!("`{name}` must be >= 0, got {value}")))
}

fn window_kind(window: &str) -> PyResult<WindowKind> {
    match window {
        "hamming" => Ok(WindowKind::Symmetric),
        "hamming_periodic" => Ok(WindowKind::Periodic),
        other => Err(input_error(format!(
            "`window` must be \"hamming\" (symmetric, numpy.hamming) or \"hamming_periodic\" \
             (scipy.signal.get_window(\"hamming\", k)), got {other:?}"
        ))),
    }
}

fn window_name(kind: WindowKind) -> &'static str {
    match kind {
        WindowKind::Symmetric => "hamming",
        WindowKind::Periodic => "hamming_periodic",
    }
}

fn config(k: i64, hop: i64, window: &str) -> PyResult<FrameConfig> {
    let (k, hop) = (size_arg("k", k)?, size_arg("hop", hop)?);
    FrameConfig::new(k, hop, window_kind(window)?).map_err(|e| Failure::core("framing", e).into())
}

/// One-sided PSD of every whole frame of `x`.
#[pyfunction]
#[pyo3(signature = (x, k = 16, hop = 8, window = "hamming"))]
pub fn psd_frames<'py>(
    py: Python<'py>,
    x: &Bound<'py, PyAny>,
    k: i64,
    hop: i64,
    window: &str,
) -> PyResult<Bound<'py, PyArray2<f32>>> {
    let config = config(k, hop, window)?;
    let x = floats(x, "x")?;
    x.require(&[None], "(n_samples,)")?;
    let view = x.view()?;
    let shape = x.shape().to_vec();
    let n_bins = config.n_bins();
    let (frames, out) = py.detach(move || -> Result<_, Failure> {
        let signal = view.to_f32("x", &shape)?;
        let mut out = vec![0.0f32; config.output_len(signal.len())];
        let frames = PsdEstimator::new(config)
            .batch(&signal, &mut out)
            .map_err(|e| Failure::core("x", e))?;
        Ok((frames, out))
    })?;
    array2(py, out, frames, n_bins)
}

/// Streaming PSD framer.
#[pyclass(module = "intent_assist")]
pub struct PsdFramer {
    framer: Framer,
}

#[pymethods]
impl PsdFramer {
    #[new]
    #[pyo3(signature = (k = 16, hop = 8, window = "hamming"))]
    fn new(k: i64, hop: i64, window: &str) -> PyResult<Self> {
        Ok(Self {
            framer: Framer::new(config(k, hop, window)?),
        })
    }

    /// Frame length in samples.
    #[getter]
    fn k(&self) -> usize {
        self.framer.config().frame_len()
    }

    /// Hop in samples.
    #[getter]
    fn hop(&self) -> usize {
        self.framer.config().hop()
    }

    /// Window name.
    #[getter]
    fn window(&self) -> &'static str {
        window_name(self.framer.config().window())
    }

    /// Bins per PSD, k // 2 + 1.
    #[getter]
    fn n_bins(&self) -> usize {
        self.framer.config().n_bins()
    }

    /// Samples buffered toward the next frame.
    #[getter]
    fn buffered(&self) -> usize {
        self.framer.buffered()
    }

    /// Forgets the buffered samples.
    fn reset(&mut self) {
        self.framer.reset();
    }

    /// Pushes one sample; returns the PSD of the frame it completes, or None.
    fn push<'py>(
        &mut self,
        py: Python<'py>,
        sample: f64,
    ) -> PyResult<Option<Bound<'py, PyArray1<f32>>>> {
        let narrowed = sample as f32;
        if !narrowed.is_finite() {
            return Err(input_error(format!(
                "`sample` must be finite (and within float32's range), got {sample}"
            )));
        }
        let psd = self
            .framer
            .push(narrowed)
            .map_err(|e| Failure::core("sample", e))?;
        Ok(psd.map(|p| array1(py, p.to_vec())))
    }

    /// Pushes many samples; returns the PSDs of the frames they complete.
    fn push_many<'py>(
        &mut self,
        py: Python<'py>,
        x: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let x = floats(x, "x")?;
        x.require(&[None], "(n_samples,)")?;
        let view = x.view()?;
        let shape = x.shape().to_vec();
        let framer = &mut self.framer;
        let n_bins = framer.config().n_bins();
        let (frames, out) = py.detach(move || -> Result<_, Failure> {
            let samples = view.to_f32("x", &shape)?;
            let mut out = vec![0.0f32; framer.frames_after(samples.len()) * n_bins];
            let frames = framer
                .push_slice(&samples, &mut out)
                .map_err(|e| Failure::core("x", e))?;
            Ok((frames, out))
        })?;
        array2(py, out, frames, n_bins)
    }

    fn __repr__(&self) -> String {
        format!(
            "PsdFramer(k={}, hop={}, window={:?})",
            self.k(),
            self.hop(),
            self.window()
        )
    }
}
