//! Vector quantisation: LBG codebook training (Linde, Buzo & Gray 1980) and
//! nearest-codeword encoding, over `intent_core::vq`.

use intent_core::vq::{
    self, Codebook as CoreCodebook, LbgParams, LbgStep, LbgWorkspace, PreparedCodebook,
    SplitSchedule,
};
use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::{array1, array2, floats, Floats, Reduced};
use crate::errors::{input_error, Failure};
use crate::psd::size_arg;

/// From this many codewords on, large batches are encoded with the core's
/// norm-sorted `PreparedCodebook` (same results bit for bit; its pruning
/// pays off on large codebooks, while the tiled scan is faster on small ones).
const PREPARED_MIN_SIZE: usize = 64;
/// Batches at least this large amortise preparing (sorting) the codebook.
const PREPARED_MIN_VECTORS: usize = 1024;

/// A trained (or given) codebook of `size` codewords of `dim` components.
#[pyclass(module = "intent_assist")]
pub struct Codebook {
    codewords: Vec<f32>,
    dim: usize,
    history_sizes: Vec<usize>,
    history: Vec<f64>,
    converged: bool,
    n_iter: usize,
    dead_codewords: usize,
}

fn schedule(split: &str) -> PyResult<SplitSchedule> {
    match split {
        "worst-half" => Ok(SplitSchedule::WorstHalf),
        "double" => Ok(SplitSchedule::Double),
        other => Err(input_error(format!(
            "`split` must be \"worst-half\" or \"double\", got {other:?}"
        ))),
    }
}

/// Reads `vectors` as an (n, dim) array.
fn vectors<'py>(obj: &Bound<'py, PyAny>, dim: Option<usize>) -> PyResult<Floats<'py>> {
    let v = floats(obj, "vectors")?;
    match dim {
        Some(d) => v.require(&[None, Some(d)], &format!("(n_vectors, {d})"))?,
        None => v.require(&[None, None], "(n_vectors, dim)")?,
    }
    Ok(v)
}

impl Codebook {
    /// A codebook of checked codewords without a training record.
    pub(crate) fn from_parts(codewords: Vec<f32>, dim: usize) -> Self {
        Self {
            codewords,
            dim,
            history_sizes: Vec::new(),
            history: Vec::new(),
            converged: true,
            n_iter: 0,
            dead_codewords: 0,
        }
    }

    fn view(&self) -> Result<CoreCodebook<'_>, Failure> {
        CoreCodebook::new(&self.codewords, self.dim).map_err(|e| Failure::core("codewords", e))
    }

    fn size(&self) -> usize {
        self.codewords.len() / self.dim.max(1)
    }
}

#[pymethods]
impl Codebook {
    /// A codebook with the given codewords, shape (size, dim).
    #[new]
    fn new(codewords: &Bound<'_, PyAny>) -> PyResult<Self> {
        let c = floats(codewords, "codewords")?;
        c.require(&[None, None], "(size, dim)")?;
        let (size, dim) = (c.shape()[0], c.shape()[1]);
        let shape = c.shape().to_vec();
        let values = c.view()?.to_f32("codewords", &shape)?.into_owned();
        CoreCodebook::new(&values, dim).map_err(|e| Failure::core("codewords", e))?;
        if size == 0 {
            return Err(input_error("`codewords` must hold at least one codeword"));
        }
        Ok(Self {
            codewords: values,
            dim,
            history_sizes: Vec::new(),
            history: Vec::new(),
            converged: true,
            n_iter: 0,
            dead_codewords: 0,
        })
    }

    /// Trains a codebook by LBG splitting and Lloyd iterations.
    #[staticmethod]
    #[pyo3(signature = (vectors, size, *, seed = 0, tol = 1e-3, max_iter = 100, split = "worst-half", split_epsilon = 0.01))]
    #[allow(clippy::too_many_arguments)]
    fn train(
        py: Python<'_>,
        vectors: &Bound<'_, PyAny>,
        size: i64,
        seed: u64,
        tol: f64,
        max_iter: i64,
        split: &str,
        split_epsilon: f64,
    ) -> PyResult<Self> {
        let params = LbgParams {
            size: size_arg("size", size)?,
            max_iter: size_arg("max_iter", max_iter)?,
            tol,
            split_epsilon: split_epsilon as f32,
            seed,
            schedule: schedule(split)?,
        };
        if params.max_iter == 0 {
            return Err(input_error("`max_iter` must be at least 1"));
        }
        let v = self::vectors(vectors, None)?;
        let dim = v.shape()[1];
        let shape = v.shape().to_vec();
        let view = v.view()?;
        let trained = py.detach(move || -> Result<_, Failure> {
            let data = view.to_f32("vectors", &shape)?;
            let n = shape[0];
            let need = LbgWorkspace::required_len(n, dim, params.size);
            let mut f64s = vec![0.0f64; need.f64s];
            let mut f32s = vec![0.0f32; need.f32s];
            let mut u16s = vec![0u16; need.u16s];
            let mut codebook = vec![0.0f32; params.size.saturating_mul(dim)];
            let mut history = vec![LbgStep::default(); vq::required_history_len(&params)];
            let report = vq::train(
                &data,
                dim,
                &params,
                &mut codebook,
                LbgWorkspace {
                    f64s: &mut f64s,
                    f32s: &mut f32s,
                    u16s: &mut u16s,
                },
                &mut history,
            )
            .map_err(|e| Failure::core("Codebook.train", e))?;
            history.truncate(report.history_len);
            Ok(Codebook {
                codewords: codebook,
                dim,
                history_sizes: history.iter().map(|s| s.codewords).collect(),
                history: history.iter().map(|s| s.distortion).collect(),
                converged: report.converged,
                n_iter: report.iterations,
                dead_codewords: report.dead_codewords,
            })
        })?;
        Ok(trained)
    }

    /// Number of codewords.
    #[getter(size)]
    fn size_py(&self) -> usize {
        self.size()
    }

    /// Components per codeword.
    #[getter]
    fn dim(&self) -> usize {
        self.dim
    }

    /// The codewords, shape (size, dim), float32 (a copy).
    #[getter]
    fn codewords<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f32>>> {
        array2(py, self.codewords.clone(), self.size(), self.dim)
    }

    /// Mean distortion after every assignment of training, float64.
    #[getter]
    fn distortion_history_<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        array1(py, self.history.clone())
    }

    /// Codebook size at every entry of `distortion_history_`.
    #[getter]
    fn history_sizes_<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<i64>> {
        array1(py, self.history_sizes.iter().map(|&s| s as i64).collect())
    }

    /// Whether every size reached the tolerance within max_iter.
    #[getter]
    fn converged_(&self) -> bool {
        self.converged
    }

    /// Lloyd iterations run over all sizes.
    #[getter]
    fn n_iter_(&self) -> usize {
        self.n_iter
    }

    /// Codewords no training vector was nearest to.
    #[getter]
    fn dead_codewords_(&self) -> usize {
        self.dead_codewords
    }

    /// Index of the nearest codeword of every vector, uint16.
    fn encode<'py>(
        &self,
        py: Python<'py>,
        vectors: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<u16>>> {
        let v = self::vectors(vectors, Some(self.dim))?;
        let shape = v.shape().to_vec();
        let view = v.view()?;
        let symbols = py.detach(|| -> Result<_, Failure> {
            let data = view.to_f32("vectors", &shape)?;
            let mut symbols = vec![0u16; shape[0]];
            let view = self.view()?;
            let result = if self.size() >= PREPARED_MIN_SIZE && shape[0] >= PREPARED_MIN_VECTORS {
                let mut buffer =
                    vec![0.0f32; PreparedCodebook::required_len(self.size(), self.dim)];
                PreparedCodebook::prepare(&view, &mut buffer)
                    .and_then(|prepared| prepared.encode(&data, &mut symbols))
            } else {
                view.encode(&data, &mut symbols)
            };
            result.map_err(|e| Failure::core("vectors", e))?;
            Ok(symbols)
        })?;
        Ok(array1(py, symbols))
    }

    /// Mean squared distance of the vectors to their nearest codewords.
    fn distortion(&self, py: Python<'_>, vectors: &Bound<'_, PyAny>) -> PyResult<f64> {
        let v = self::vectors(vectors, Some(self.dim))?;
        let shape = v.shape().to_vec();
        let view = v.view()?;
        Ok(py.detach(|| -> Result<_, Failure> {
            let data = view.to_f32("vectors", &shape)?;
            self.view()?
                .distortion(&data)
                .map_err(|e| Failure::core("vectors", e))
        })?)
    }

    fn __len__(&self) -> usize {
        self.size()
    }

    fn __repr__(&self) -> String {
        format!("Codebook(size={}, dim={})", self.size(), self.dim)
    }

    /// Pickling: rebuilt from the codewords, then the training record.
    fn __reduce__<'py>(
        slf: &Bound<'py, Self>,
    ) -> PyResult<Reduced<'py, (Bound<'py, PyArray2<f32>>,)>> {
        let py = slf.py();
        let this = slf.borrow();
        let state = PyDict::new(py);
        state.set_item("distortion_history_", this.distortion_history_(py))?;
        state.set_item("history_sizes_", this.history_sizes_(py))?;
        state.set_item("converged_", this.converged)?;
        state.set_item("n_iter_", this.n_iter)?;
        state.set_item("dead_codewords_", this.dead_codewords)?;
        Ok((slf.get_type().into_any(), (this.codewords(py)?,), state))
    }

    fn __setstate__(&mut self, state: &Bound<'_, PyDict>) -> PyResult<()> {
        let get = |key: &str| -> PyResult<Bound<'_, PyAny>> {
            state
                .get_item(key)?
                .ok_or_else(|| input_error(format!("Codebook state lacks {key:?}")))
        };
        self.history = get("distortion_history_")?.extract()?;
        self.history_sizes = get("history_sizes_")?.extract()?;
        self.converged = get("converged_")?.extract()?;
        self.n_iter = get("n_iter_")?.extract()?;
        self.dead_codewords = get("dead_codewords_")?.extract()?;
        Ok(())
    }
}
