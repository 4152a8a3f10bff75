//! Multi-stream discrete HMMs (paper §3.2; Rabiner 1989) over
//! `intent_core::hmm`: construction, Baum–Welch, scoring, Viterbi.

use intent_core::hmm::{
    self, baum_welch_workspace_len, init_random, BaumWelchSettings, HmmMut, HmmView, Sequences,
    Shape, Topology, Window, STOCHASTIC_TOLERANCE,
};
use numpy::{PyArray1, PyArray2, PyUntypedArray, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use crate::convert::{array1, array2, ints, show_shape, small_f64, IntView, Ints, Reduced};
use crate::errors::{input_error, Failure, Outcome};
use crate::psd::size_arg;

/// A multi-stream discrete HMM that owns its parameters.
#[pyclass(module = "intent_assist")]
#[derive(Clone)]
pub struct MultiStreamHmm {
    n_states: usize,
    n_symbols: Vec<usize>,
    topology: Topology,
    start: Vec<f64>,
    transition: Vec<f64>,
    emission: Vec<f64>,
    history: Vec<f64>,
    converged: bool,
    n_iter: usize,
}

/// The parameters as plain data, `Send`, for work without the GIL.
#[derive(Clone)]
struct Params {
    n_states: usize,
    n_symbols: Vec<usize>,
    start: Vec<f64>,
    transition: Vec<f64>,
    emission: Vec<f64>,
}

fn topology_name(topology: Topology) -> &'static str {
    match topology {
        Topology::LeftRight { .. } => "left-right",
        Topology::Ergodic => "ergodic",
    }
}

/// The HMM topology by name (left-right with jumps of at most `max_jump`
/// states, or ergodic).
pub(crate) fn parse_topology(name: &str, max_jump: i64) -> PyResult<Topology> {
    match name {
        "left-right" => Ok(Topology::LeftRight {
            max_jump: size_arg("max_jump", max_jump)?,
        }),
        "ergodic" => Ok(Topology::Ergodic),
        other => Err(input_error(format!(
            "`topology` must be \"left-right\" or \"ergodic\", got {other:?}"
        ))),
    }
}

/// Left-right with the largest forward jump if no transition goes backward,
/// else ergodic.
fn infer_topology(transition: &[f64], n: usize) -> Topology {
    let mut max_jump = 0;
    for i in 0..n {
        for j in 0..n {
            if transition[i * n + j] != 0.0 {
                if j < i {
                    return Topology::Ergodic;
                }
                max_jump = max_jump.max(j - i);
            }
        }
    }
    Topology::LeftRight { max_jump }
}

fn n_symbols_arg(obj: &Bound<'_, PyAny>) -> PyResult<Vec<usize>> {
    let raw: Vec<i64> = match obj.extract::<i64>() {
        Ok(one) => vec![one],
        Err(_) => obj.extract().map_err(|_| {
            input_error("`n_symbols` must be an int or a list of ints (one per stream)")
        })?,
    };
    raw.into_iter().map(|m| size_arg("n_symbols", m)).collect()
}

/// Checks that `values` (rows × cols) holds probability rows.
fn check_rows(name: &str, values: &[f64], cols: usize) -> PyResult<()> {
    for (r, row) in values.chunks_exact(cols.max(1)).enumerate() {
        if let Some(c) = row.iter().position(|&p| p < 0.0) {
            return Err(input_error(format!(
                "`{name}` has a negative probability at row {r}, column {c}"
            )));
        }
        let sum: f64 = row.iter().sum();
        if (sum - 1.0).abs() > STOCHASTIC_TOLERANCE {
            return Err(input_error(format!(
                "`{name}` row {r} sums to {sum}, not 1 (tolerance {STOCHASTIC_TOLERANCE})"
            )));
        }
    }
    Ok(())
}

/// Reads one emission matrix per stream from an (N, M) array or a sequence
/// of (N, M_s) arrays.
fn read_emissions(obj: &Bound<'_, PyAny>, n: usize) -> PyResult<(Vec<usize>, Vec<f64>)> {
    let single = match obj.cast::<PyUntypedArray>() {
        Ok(a) => a.ndim() == 2,
        Err(_) => false,
    };
    let items: Vec<Bound<'_, PyAny>> = if single {
        vec![obj.clone()]
    } else {
        obj.try_iter()
            .map_err(|_| {
                input_error("`emissionprob` must be a list of (n_states, n_symbols) arrays")
            })?
            .collect::<PyResult<_>>()?
    };
    if items.is_empty() {
        return Err(input_error("`emissionprob` must hold at least one stream"));
    }
    let mut n_symbols = Vec::with_capacity(items.len());
    let mut emission = Vec::new();
    for (s, item) in items.iter().enumerate() {
        let name = format!("emissionprob[{s}]");
        let (values, shape) =
            small_f64(item, &name, &[Some(n), None], &format!("({n}, n_symbols)"))?;
        check_rows(&name, &values, shape[1])?;
        if shape[1] == 0 {
            return Err(input_error(format!("`{name}` has no symbols")));
        }
        n_symbols.push(shape[1]);
        emission.extend_from_slice(&values);
    }
    Ok((n_symbols, emission))
}

/// One observation sequence, checked for shape (T, S) or (T,) when S = 1.
fn read_sequence<'py>(
    obj: &Bound<'py, PyAny>,
    name: &str,
    n_streams: usize,
) -> PyResult<Ints<'py>> {
    let seq = ints(obj, name)?;
    let shape = seq.shape();
    let ok = match shape {
        [_] => n_streams == 1,
        [_, s] => *s == n_streams,
        _ => false,
    };
    if !ok {
        let expected = if n_streams == 1 {
            "(T,) or (T, 1)".to_owned()
        } else {
            format!("(T, {n_streams})")
        };
        return Err(input_error(format!(
            "`{name}` must have shape {expected}, got {}",
            show_shape(shape)
        )));
    }
    if shape[0] == 0 {
        return Err(input_error(format!(
            "`{name}` is empty (a sequence needs at least one step)"
        )));
    }
    Ok(seq)
}

/// Every sequence of an iterable (an ndarray is iterated along its first axis).
fn read_sequences<'py>(obj: &Bound<'py, PyAny>, n_streams: usize) -> PyResult<Vec<Ints<'py>>> {
    let iter = obj
        .try_iter()
        .map_err(|_| input_error("`sequences` must be a list of integer arrays"))?;
    let mut out = Vec::new();
    for (i, item) in iter.enumerate() {
        out.push(read_sequence(
            &item?,
            &format!("sequences[{i}]"),
            n_streams,
        )?);
    }
    if out.is_empty() {
        return Err(input_error("`sequences` is empty"));
    }
    Ok(out)
}

/// What the data of one sequence is, for work without the GIL.
struct SeqView<'a> {
    name: String,
    view: IntView<'a>,
    shape: Vec<usize>,
}

/// A whole batch of equally long sequences given as one integer array,
/// (n, T) for one stream or (n, T, S): read with one borrow instead of one
/// per sequence.
fn read_batch<'py>(obj: &Bound<'py, PyAny>, n_streams: usize) -> PyResult<Option<Ints<'py>>> {
    let Ok(array) = obj.cast::<PyUntypedArray>() else {
        return Ok(None);
    };
    let fits = match array.shape() {
        [_, _] => n_streams == 1,
        [_, _, s] => *s == n_streams,
        _ => false,
    };
    if !fits
        || !matches!(
            numpy::PyArrayDescrMethods::kind(&array.dtype()),
            b'i' | b'u'
        )
    {
        return Ok(None);
    }
    let batch = ints(obj, "sequences")?;
    match batch.shape() {
        [0, ..] => Err(input_error("`sequences` is empty")),
        [_, 0, ..] => Err(input_error(
            "`sequences[0]` is empty (a sequence needs at least one step)",
        )),
        _ => Ok(Some(batch)),
    }
}

/// One view per row of a batch from [`read_batch`].
fn batch_views<'a>(batch: &'a Ints<'_>, n_streams: usize) -> PyResult<Vec<SeqView<'a>>> {
    let shape = batch.shape();
    let (n, t) = (shape[0], shape[1]);
    let all = batch.view("sequences")?;
    let row = t * n_streams;
    let row_shape = if shape.len() == 2 {
        vec![t]
    } else {
        vec![t, n_streams]
    };
    Ok((0..n)
        .map(|i| SeqView {
            name: format!("sequences[{i}]"),
            view: all.slice(i * row, (i + 1) * row),
            shape: row_shape.clone(),
        })
        .collect())
}

fn seq_views<'a>(
    seqs: &'a [Ints<'_>],
    names: impl Fn(usize) -> String,
) -> PyResult<Vec<SeqView<'a>>> {
    seqs.iter()
        .enumerate()
        .map(|(i, s)| {
            let name = names(i);
            Ok(SeqView {
                view: s.view(&name)?,
                shape: s.shape().to_vec(),
                name,
            })
        })
        .collect()
}

/// Checks every symbol against its stream's alphabet.
fn check_symbols(symbols: &[u16], n_symbols: &[usize], name: &str) -> Outcome<()> {
    let s_count = n_symbols.len();
    for (i, &symbol) in symbols.iter().enumerate() {
        let stream = i % s_count;
        let m = n_symbols[stream];
        if usize::from(symbol) >= m {
            return Err(Failure::input(format!(
                "`{name}` holds symbol {symbol} at step {}, stream {stream}, outside 0..{m}",
                i / s_count
            )));
        }
    }
    Ok(())
}

impl SeqView<'_> {
    /// The symbols as `u16` (borrowed when they are `uint16`), checked.
    fn symbols<'s>(&'s self, scratch: &'s mut Vec<u16>, n_symbols: &[usize]) -> Outcome<&'s [u16]> {
        let symbols: &[u16] = match self.view {
            IntView::U16(s) => s,
            other => {
                scratch.clear();
                other.append_symbols(scratch, &self.name, &self.shape)?;
                scratch
            }
        };
        check_symbols(symbols, n_symbols, &self.name)?;
        Ok(symbols)
    }
}

/// The Baum–Welch settings of `fit` from its keywords, each checked.
fn fit_settings(n_iter: i64, tol: f64, emission_floor: f64) -> PyResult<BaumWelchSettings> {
    let max_iterations = size_arg("n_iter", n_iter)?;
    if max_iterations == 0 {
        return Err(input_error("`n_iter` must be at least 1"));
    }
    if !(tol >= 0.0 && tol.is_finite()) {
        return Err(input_error(format!(
            "`tol` must be finite and >= 0, got {tol}"
        )));
    }
    if !(emission_floor >= 0.0 && emission_floor.is_finite()) {
        return Err(input_error(format!(
            "`emission_floor` must be finite and >= 0, got {emission_floor}"
        )));
    }
    Ok(BaumWelchSettings {
        max_iterations,
        tol,
        emission_pseudo_count: emission_floor,
        fixed_start: None,
    })
}

/// The symbols of all `views` back to back, each checked against
/// `n_symbols`, and their lengths in tuples: the training set of `fit`.
fn concatenate(views: &[SeqView<'_>], n_symbols: &[usize]) -> Outcome<(Vec<u16>, Vec<usize>)> {
    let s_count = n_symbols.len();
    let mut symbols = Vec::new();
    let mut lengths = Vec::with_capacity(views.len());
    for v in views {
        let before = symbols.len();
        v.view.append_symbols(&mut symbols, &v.name, &v.shape)?;
        check_symbols(&symbols[before..], n_symbols, &v.name)?;
        lengths.push((symbols.len() - before) / s_count);
    }
    Ok((symbols, lengths))
}

impl Params {
    /// Trains these parameters in place on `data`; returns the
    /// log-likelihood of every iteration and the report.
    fn baum_welch(
        &mut self,
        data: &Sequences<'_>,
        settings: &BaumWelchSettings,
    ) -> Outcome<(Vec<f64>, hmm::BaumWelchReport)> {
        let Params {
            n_states,
            n_symbols,
            start,
            transition,
            emission,
        } = self;
        let shape = Shape::new(*n_states, n_symbols).map_err(|e| Failure::core("model", e))?;
        let mut workspace = vec![0.0; baum_welch_workspace_len(&shape, data.max_len())];
        let mut history = vec![0.0; settings.max_iterations];
        let mut model = HmmMut::new(shape, start, transition, emission)
            .map_err(|e| Failure::core("model", e))?;
        let report = hmm::baum_welch(&mut model, data, settings, &mut workspace, &mut history)
            .map_err(fit_failure)?;
        history.truncate(report.iterations);
        Ok((history, report))
    }
}

/// A training error of `fit`, an impossible sequence named with what to
/// change.
fn fit_failure(e: intent_core::Error) -> Failure {
    match e {
        intent_core::Error::ImpossibleSequence { index } => Failure::input(format!(
            "fit: sequences[{index}] has probability zero under the current model \
             (it uses a symbol or transition with probability 0); start from a model \
             without zero emission probabilities or fit with emission_floor > 0"
        )),
        other => Failure::core("fit", other),
    }
}

impl MultiStreamHmm {
    /// A model of checked parameters without a training record.
    pub(crate) fn from_parts(
        n_states: usize,
        n_symbols: Vec<usize>,
        topology: Topology,
        start: Vec<f64>,
        transition: Vec<f64>,
        emission: Vec<f64>,
    ) -> Self {
        Self {
            n_states,
            n_symbols,
            topology,
            start,
            transition,
            emission,
            history: Vec::new(),
            converged: false,
            n_iter: 0,
        }
    }

    fn params(&self) -> Params {
        Params {
            n_states: self.n_states,
            n_symbols: self.n_symbols.clone(),
            start: self.start.clone(),
            transition: self.transition.clone(),
            emission: self.emission.clone(),
        }
    }

    fn n_streams(&self) -> usize {
        self.n_symbols.len()
    }

    fn view(&self) -> Outcome<HmmView<'_>> {
        let shape =
            Shape::new(self.n_states, &self.n_symbols).map_err(|e| Failure::core("model", e))?;
        HmmView::new(shape, &self.start, &self.transition, &self.emission)
            .map_err(|e| Failure::core("model", e))
    }

    fn emission_list<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let list = PyList::empty(py);
        let mut offset = 0;
        for &m in &self.n_symbols {
            let len = self.n_states * m;
            list.append(array2(
                py,
                self.emission[offset..offset + len].to_vec(),
                self.n_states,
                m,
            )?)?;
            offset += len;
        }
        Ok(list)
    }

    /// Builds a model from checked parameter arrays.
    fn from_arrays(
        startprob: &Bound<'_, PyAny>,
        transmat: &Bound<'_, PyAny>,
        emissionprob: &Bound<'_, PyAny>,
    ) -> PyResult<Self> {
        let (start, shape) = small_f64(startprob, "startprob", &[None], "(n_states,)")?;
        let n = shape[0];
        if n == 0 {
            return Err(input_error("`startprob` must have at least one state"));
        }
        check_rows("startprob", &start, n)?;
        let (transition, _) = small_f64(
            transmat,
            "transmat",
            &[Some(n), Some(n)],
            &format!("({n}, {n})"),
        )?;
        check_rows("transmat", &transition, n)?;
        let (n_symbols, emission) = read_emissions(emissionprob, n)?;
        let model = Self {
            n_states: n,
            topology: infer_topology(&transition, n),
            n_symbols,
            start,
            transition,
            emission,
            history: Vec::new(),
            converged: false,
            n_iter: 0,
        };
        model.view()?;
        Ok(model)
    }
}

#[pymethods]
impl MultiStreamHmm {
    /// A model with deterministic random parameters drawn from `seed`.
    #[new]
    #[pyo3(signature = (n_states, n_symbols, *, topology = "left-right", max_jump = 1, seed = 0))]
    fn new(
        n_states: i64,
        n_symbols: &Bound<'_, PyAny>,
        topology: &str,
        max_jump: i64,
        seed: u64,
    ) -> PyResult<Self> {
        let n = size_arg("n_states", n_states)?;
        let n_symbols = n_symbols_arg(n_symbols)?;
        let topology = parse_topology(topology, max_jump)?;
        let shape = Shape::new(n, &n_symbols).map_err(|e| Failure::core("MultiStreamHmm", e))?;
        let mut start = vec![0.0; shape.start_len()];
        let mut transition = vec![0.0; shape.transition_len()];
        let mut emission = vec![0.0; shape.emission_len()];
        init_random(
            &shape,
            topology,
            seed,
            &mut start,
            &mut transition,
            &mut emission,
        )
        .map_err(|e| Failure::core("MultiStreamHmm", e))?;
        Ok(Self {
            n_states: n,
            n_symbols,
            topology,
            start,
            transition,
            emission,
            history: Vec::new(),
            converged: false,
            n_iter: 0,
        })
    }

    /// A model with the given parameters (checked: shapes, finiteness, rows
    /// summing to one).
    #[staticmethod]
    fn from_params(
        startprob: &Bound<'_, PyAny>,
        transmat: &Bound<'_, PyAny>,
        emissionprob: &Bound<'_, PyAny>,
    ) -> PyResult<Self> {
        Self::from_arrays(startprob, transmat, emissionprob)
    }

    /// Number of hidden states N.
    #[getter]
    fn n_states(&self) -> usize {
        self.n_states
    }

    /// Alphabet size of every stream.
    #[getter(n_symbols)]
    fn n_symbols_py(&self) -> Vec<usize> {
        self.n_symbols.clone()
    }

    /// Number of streams S.
    #[getter(n_streams)]
    fn n_streams_py(&self) -> usize {
        self.n_streams()
    }

    /// "left-right" or "ergodic".
    #[getter(topology)]
    fn topology_py(&self) -> &'static str {
        topology_name(self.topology)
    }

    /// Largest forward jump of a left-right model, None for an ergodic one.
    #[getter]
    fn max_jump(&self) -> Option<usize> {
        match self.topology {
            Topology::LeftRight { max_jump } => Some(max_jump),
            Topology::Ergodic => None,
        }
    }

    /// Initial state distribution, shape (N,).
    #[getter]
    fn startprob_<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        array1(py, self.start.clone())
    }

    /// Transition matrix, shape (N, N).
    #[getter]
    fn transmat_<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        array2(py, self.transition.clone(), self.n_states, self.n_states)
    }

    /// One emission matrix per stream, shape (N, M_s) each.
    #[getter]
    fn emissionprob_<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        self.emission_list(py)
    }

    /// Total log-likelihood of every E-step of the last fit.
    #[getter]
    fn history_<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        array1(py, self.history.clone())
    }

    /// Whether the last fit reached its tolerance.
    #[getter]
    fn converged_(&self) -> bool {
        self.converged
    }

    /// Iterations of the last fit.
    #[getter]
    fn n_iter_(&self) -> usize {
        self.n_iter
    }

    /// Baum–Welch from the current parameters; returns self.
    #[pyo3(signature = (sequences, *, n_iter = 100, tol = 1e-4, emission_floor = 1e-6))]
    fn fit<'py>(
        slf: &Bound<'py, Self>,
        sequences: &Bound<'py, PyAny>,
        n_iter: i64,
        tol: f64,
        emission_floor: f64,
    ) -> PyResult<Bound<'py, Self>> {
        let py = slf.py();
        let settings = fit_settings(n_iter, tol, emission_floor)?;
        let mut params = slf.borrow().params();
        let n_streams = params.n_symbols.len();
        let batch = read_batch(sequences, n_streams)?;
        let seqs = match batch {
            Some(_) => Vec::new(),
            None => read_sequences(sequences, n_streams)?,
        };
        let views = match &batch {
            Some(b) => batch_views(b, n_streams)?,
            None => seq_views(&seqs, |i| format!("sequences[{i}]"))?,
        };
        let (params, history, report) = py.detach(move || -> Outcome<_> {
            let (symbols, lengths) = concatenate(&views, &params.n_symbols)?;
            let data = Sequences::new(&symbols, &lengths, params.n_symbols.len())
                .map_err(|e| Failure::core("sequences", e))?;
            let (history, report) = params.baum_welch(&data, &settings)?;
            Ok((params, history, report))
        })?;
        let mut this = slf.borrow_mut();
        this.start = params.start;
        this.transition = params.transition;
        this.emission = params.emission;
        this.history = history;
        this.converged = report.converged;
        this.n_iter = report.iterations;
        drop(this);
        Ok(slf.clone())
    }

    /// Natural-log likelihood ln P(seq | model).
    fn score(&self, py: Python<'_>, seq: &Bound<'_, PyAny>) -> PyResult<f64> {
        let seq = read_sequence(seq, "seq", self.n_streams())?;
        let views = seq_views(std::slice::from_ref(&seq), |_| "seq".to_owned())?;
        Ok(py.detach(|| -> Outcome<f64> {
            let model = self.view()?;
            let mut scratch = Vec::new();
            let symbols = views[0].symbols(&mut scratch, &self.n_symbols)?;
            let window =
                Window::new(symbols, self.n_streams()).map_err(|e| Failure::core("seq", e))?;
            let mut work = vec![0.0; hmm::forward_workspace_len(self.n_states)];
            hmm::log_likelihood(&model, &window, &mut work).map_err(|e| Failure::core("seq", e))
        })?)
    }

    /// One natural-log likelihood per sequence.
    fn score_samples<'py>(
        &self,
        py: Python<'py>,
        sequences: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let batch = read_batch(sequences, self.n_streams())?;
        let seqs = match batch {
            Some(_) => Vec::new(),
            None => read_sequences(sequences, self.n_streams())?,
        };
        let views = match &batch {
            Some(b) => batch_views(b, self.n_streams())?,
            None => seq_views(&seqs, |i| format!("sequences[{i}]"))?,
        };
        let out = py.detach(|| -> Outcome<Vec<f64>> {
            let model = self.view()?;
            let mut scratch = Vec::new();
            let mut work = vec![0.0; hmm::forward_workspace_len(self.n_states)];
            views
                .iter()
                .map(|v| {
                    let symbols = v.symbols(&mut scratch, &self.n_symbols)?;
                    let window = Window::new(symbols, self.n_streams())
                        .map_err(|e| Failure::core(&v.name, e))?;
                    hmm::log_likelihood(&model, &window, &mut work)
                        .map_err(|e| Failure::core(&v.name, e))
                })
                .collect()
        })?;
        Ok(array1(py, out))
    }

    /// Most likely state path: (ln P(seq, path), path).
    fn viterbi<'py>(
        &self,
        py: Python<'py>,
        seq: &Bound<'py, PyAny>,
    ) -> PyResult<(f64, Bound<'py, PyArray1<i64>>)> {
        let seq = read_sequence(seq, "seq", self.n_streams())?;
        let views = seq_views(std::slice::from_ref(&seq), |_| "seq".to_owned())?;
        let (log_prob, path) = py.detach(|| -> Outcome<_> {
            let model = self.view()?;
            let mut scratch = Vec::new();
            let symbols = views[0].symbols(&mut scratch, &self.n_symbols)?;
            let window =
                Window::new(symbols, self.n_streams()).map_err(|e| Failure::core("seq", e))?;
            let n = self.n_states;
            let t = window.len();
            let mut work = vec![0.0; hmm::viterbi_workspace_len(n)];
            let mut back = vec![0usize; hmm::viterbi_backpointers_len(n, t)];
            let mut path = vec![0usize; t];
            let log_prob = hmm::viterbi(&model, &window, &mut work, &mut back, &mut path)
                .map_err(|e| Failure::core("seq", e))?;
            Ok((
                log_prob,
                path.into_iter().map(|q| q as i64).collect::<Vec<_>>(),
            ))
        })?;
        Ok((log_prob, array1(py, path)))
    }

    /// State posteriors P(q_t = i | seq), shape (T, N).
    fn posteriors<'py>(
        &self,
        py: Python<'py>,
        seq: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let seq = read_sequence(seq, "seq", self.n_streams())?;
        let views = seq_views(std::slice::from_ref(&seq), |_| "seq".to_owned())?;
        let (t, gamma) = py.detach(|| -> Outcome<_> {
            let model = self.view()?;
            let mut scratch = Vec::new();
            let symbols = views[0].symbols(&mut scratch, &self.n_symbols)?;
            let window =
                Window::new(symbols, self.n_streams()).map_err(|e| Failure::core("seq", e))?;
            let n = self.n_states;
            let t = window.len();
            let mut work = vec![0.0; hmm::posteriors_workspace_len(n, t)];
            let mut gamma = vec![0.0; t * n];
            let ll = hmm::posteriors(&model, &window, &mut work, &mut gamma)
                .map_err(|e| Failure::core("seq", e))?;
            if ll == f64::NEG_INFINITY {
                return Err(Failure::input(
                    "`seq` has probability zero under the model, so it has no state posteriors",
                ));
            }
            Ok((t, gamma))
        })?;
        array2(py, gamma, t, self.n_states)
    }

    fn __repr__(&self) -> String {
        let topology = match self.topology {
            Topology::LeftRight { max_jump } => format!("\"left-right\", max_jump={max_jump}"),
            Topology::Ergodic => "\"ergodic\"".to_owned(),
        };
        format!(
            "MultiStreamHmm(n_states={}, n_symbols={:?}, topology={topology})",
            self.n_states, self.n_symbols
        )
    }

    /// Pickling: rebuilt by the constructor, then the parameters and the
    /// training record are set (and checked) by `__setstate__`.
    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<Reduced<'py, (usize, Vec<usize>)>> {
        let py = slf.py();
        let this = slf.borrow();
        let state = PyDict::new(py);
        state.set_item("startprob_", this.startprob_(py))?;
        state.set_item("transmat_", this.transmat_(py)?)?;
        state.set_item("emissionprob_", this.emission_list(py)?)?;
        state.set_item("history_", this.history_(py))?;
        state.set_item("converged_", this.converged)?;
        state.set_item("n_iter_", this.n_iter)?;
        state.set_item("topology", topology_name(this.topology))?;
        state.set_item("max_jump", this.max_jump())?;
        Ok((
            slf.get_type().into_any(),
            (this.n_states, this.n_symbols.clone()),
            state,
        ))
    }

    fn __setstate__(&mut self, state: &Bound<'_, PyDict>) -> PyResult<()> {
        let get = |key: &str| -> PyResult<Bound<'_, PyAny>> {
            state
                .get_item(key)?
                .ok_or_else(|| input_error(format!("MultiStreamHmm state lacks {key:?}")))
        };
        let mut model = Self::from_arrays(
            &get("startprob_")?,
            &get("transmat_")?,
            &get("emissionprob_")?,
        )?;
        if model.n_symbols != self.n_symbols || model.n_states != self.n_states {
            return Err(input_error("MultiStreamHmm state does not match its shape"));
        }
        let max_jump: Option<i64> = get("max_jump")?.extract()?;
        model.topology = parse_topology(
            &get("topology")?.extract::<String>()?,
            max_jump.unwrap_or(1),
        )?;
        model.history = get("history_")?.extract()?;
        model.converged = get("converged_")?.extract()?;
        model.n_iter = get("n_iter_")?.extract()?;
        *self = model;
        Ok(())
    }
}
