//! The trained intent model (intent-sim's `IntentModel`, model file version
//! 2: two codebooks, one HMM per class, the recogniser settings, the scene
//! context and the assistance), its training (from windows, or the deployed
//! system from simulated trials), window classification, and the online
//! `Recognizer`. Every recogniser and arbiter built from a model goes
//! through `System::from_model` ([`system_of`]). The scikit-learn-style
//! `IntentClassifier` is Python (`classifier.py`) over these.

use std::path::PathBuf;
use std::sync::{Arc, OnceLock};

use intent_core::assist::{ArbiterConfig, ContextPrior};
use intent_core::decompose::decompose_planar;
use intent_core::hmm::{BaumWelchSettings, Topology};
use intent_core::psd::{FrameConfig, WindowKind};
use intent_core::recognizer::{
    Features, Recognizer as CoreRecognizer, RecognizerConfig, UnknownRule,
};
use intent_core::vq::LbgParams;
use intent_core::Vec2;
use intent_sim::assisted::SceneContext;
use intent_sim::deploy::{self, DeploySettings, DeployedContext};
use intent_sim::experiment::ExperimentConfig;
use intent_sim::model::{
    self, ContextSettings, IntentModel as SimModel, ModelError, TrainSettings, TrainingWindow,
};
use intent_sim::scene::Scene as SimScene;
use intent_sim::system::System;
use intent_system::servo::recognise_sample;
use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use crate::convert::{array1, array2, floats, i64_array, show_shape, small_f64, FloatView};
use crate::errors::{input_error, Failure, Outcome};
use crate::hmm::parse_topology;
use crate::psd::size_arg;

/// The built-in model, parsed once.
static BUILTIN: OnceLock<Arc<SimModel>> = OnceLock::new();

/// The built-in model (intent-sim's `builtin_model`: the deployed system of
/// the default demo for seed 0).
pub(crate) fn builtin() -> Outcome<Arc<SimModel>> {
    if let Some(m) = BUILTIN.get() {
        return Ok(Arc::clone(m));
    }
    let model = intent_sim::builtin::builtin_model()
        .map_err(|e| Failure::input(format!("the built-in model: {e}")))?;
    Ok(Arc::clone(BUILTIN.get_or_init(|| Arc::new(model))))
}

/// The model argument, or the built-in model when it is None.
pub(crate) fn model_or_builtin(model: Option<&Bound<'_, PyIntentModel>>) -> Outcome<Arc<SimModel>> {
    match model {
        Some(m) => Ok(Arc::clone(&m.get().model)),
        None => builtin(),
    }
}

/// The deployed system of `model` in `scene`: the one constructor
/// (`System::from_model`), its errors as `InputError`.
pub(crate) fn system_of(model: &SimModel, scene: Option<&SimScene>) -> Outcome<System> {
    System::from_model(model, scene).map_err(|e| model_error(e, false))
}

pub(crate) fn model_error(error: ModelError, reading_file: bool) -> Failure {
    match error {
        ModelError::Io { .. } => Failure::file(error.to_string()),
        ModelError::Format(_) | ModelError::Field(_) | ModelError::Invalid(_) if reading_file => {
            Failure::file(error.to_string())
        }
        other => Failure::input(other.to_string()),
    }
}

/// Reads a list of (T, 2) windows of (v_p, v_o) components.
struct Windows<'py> {
    arrays: Vec<crate::convert::Floats<'py>>,
}

fn read_windows<'py>(obj: &Bound<'py, PyAny>, name: &str) -> PyResult<Windows<'py>> {
    let iter = obj
        .try_iter()
        .map_err(|_| input_error(format!("`{name}` must be a list of (T, 2) arrays")))?;
    let mut arrays = Vec::new();
    for (i, item) in iter.enumerate() {
        let a = floats(&item?, &format!("{name}[{i}]"))?;
        a.require(&[None, Some(2)], "(T, 2) as [v_parallel, v_orthogonal]")?;
        arrays.push(a);
    }
    Ok(Windows { arrays })
}

/// The views of every window, for work without the GIL.
fn window_views<'a>(
    w: &'a Windows<'_>,
    name: &str,
) -> PyResult<Vec<(String, FloatView<'a>, Vec<usize>)>> {
    w.arrays
        .iter()
        .enumerate()
        .map(|(i, a)| Ok((format!("{name}[{i}]"), a.view()?, a.shape().to_vec())))
        .collect()
}

/// Splits checked (T, 2) rows into the two component signals.
fn split_columns(
    name: &str,
    view: FloatView<'_>,
    shape: &[usize],
) -> Outcome<(Vec<f64>, Vec<f64>)> {
    let values = view.to_f64(name, shape)?;
    Ok(values.chunks_exact(2).map(|r| (r[0], r[1])).unzip())
}

fn features(name: &str, log_floor: f32) -> PyResult<Features> {
    match name {
        "power" => Ok(Features::Power),
        "log_power" => Ok(Features::LogPower { floor: log_floor }),
        other => Err(input_error(format!(
            "`features` must be \"power\" or \"log_power\", got {other:?}"
        ))),
    }
}

/// The scene context of a deployed model (`train_sim`'s `context`), the
/// gate with `gate`'s settings.
fn deployed_context(name: &str, gate: ContextPrior) -> PyResult<DeployedContext> {
    match name {
        "none" => Ok(DeployedContext::None),
        "gate" => Ok(DeployedContext::FieldGate(gate)),
        "learned" => Ok(DeployedContext::Learned),
        "learned_and_gate" => Ok(DeployedContext::LearnedAndGate(gate)),
        other => Err(input_error(format!(
            "`context` must be \"none\", \"gate\", \"learned\" or \"learned_and_gate\", got {other:?}"
        ))),
    }
}

/// The context section as a dict: `gate` and `learned`, each None or a dict.
fn context_dict<'py>(py: Python<'py>, c: &ContextSettings) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    match &c.gate {
        Some(g) => {
            let gate = PyDict::new(py);
            gate.set_item("lead", g.lead)?;
            gate.set_item("edge", g.edge)?;
            gate.set_item("outside", g.outside)?;
            d.set_item("gate", gate)?;
        }
        None => d.set_item("gate", py.None())?,
    }
    match &c.learned {
        Some(t) => {
            let learned = PyDict::new(py);
            learned.set_item("cell", t.cell)?;
            learned.set_item("cells", t.cells)?;
            learned.set_item("shrinkage", t.shrinkage)?;
            learned.set_item("weight", t.weight)?;
            let width = t.offsets.first().map_or(0, |row| row.len());
            let values: Vec<f64> = t.offsets.iter().flatten().copied().collect();
            learned.set_item("offsets", array2(py, values, t.offsets.len(), width)?)?;
            d.set_item("learned", learned)?;
        }
        None => d.set_item("learned", py.None())?,
    }
    Ok(d)
}

/// The name of an `unknown` decision.
const UNKNOWN_NAME: &str = intent::replay::UNKNOWN_NAME;

/// An unknown rule as Python sees it: `statistic` (the model file's name)
/// and `threshold` (the statistic's unit); None without a rule.
pub(crate) fn unknown_rule_dict<'py>(
    py: Python<'py>,
    rule: Option<&UnknownRule>,
) -> PyResult<Option<Bound<'py, PyDict>>> {
    let Some(rule) = rule else {
        return Ok(None);
    };
    let d = PyDict::new(py);
    d.set_item("statistic", intent::replay::statistic_name(rule.statistic))?;
    d.set_item("threshold", rule.threshold)?;
    d.set_item("unit", intent::replay::statistic_unit(rule.statistic))?;
    Ok(Some(d))
}

/// A trained intent model: two codebooks, one HMM per class and the
/// recogniser settings, as in the JSON model file.
#[pyclass(module = "intent_assist", name = "IntentModel", frozen)]
pub struct PyIntentModel {
    pub(crate) model: Arc<SimModel>,
}

impl PyIntentModel {
    /// The Python object of `model`.
    pub(crate) fn from_model(model: SimModel) -> Self {
        Self {
            model: Arc::new(model),
        }
    }
}

#[pymethods]
impl PyIntentModel {
    /// A model from the text of a model file (JSON).
    #[new]
    fn new(text: &str) -> PyResult<Self> {
        let model = SimModel::from_json(text).map_err(|e| model_error(e, false))?;
        Ok(Self {
            model: Arc::new(model),
        })
    }

    /// Trains a model from labelled windows of velocity components.
    #[staticmethod]
    #[pyo3(signature = (windows, labels, classes, *, codebook_size = 32, n_states = 5,
        topology = "left-right", max_jump = 1, n_iter = 50, tol = 1e-4, emission_floor = 1e-2,
        window = 8, features = "power", log_floor = 1e-6, k = 16, hop = 8,
        sample_rate = 100.0, hysteresis = 0.16, lbg_tol = 1e-4, lbg_max_iter = 100, seed = 0,
        context = "none", assistance = None))]
    #[allow(clippy::too_many_arguments)]
    fn train(
        py: Python<'_>,
        windows: &Bound<'_, PyAny>,
        labels: &Bound<'_, PyAny>,
        classes: Vec<String>,
        codebook_size: i64,
        n_states: i64,
        topology: &str,
        max_jump: i64,
        n_iter: i64,
        tol: f64,
        emission_floor: f64,
        window: i64,
        features: &str,
        log_floor: f64,
        k: i64,
        hop: i64,
        sample_rate: f64,
        hysteresis: f64,
        lbg_tol: f64,
        lbg_max_iter: i64,
        seed: u64,
        context: &str,
        assistance: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let gate = window_context(context)?;
        let assistance = match assistance.filter(|a| !a.is_none()) {
            Some(a) => {
                crate::arbiter_settings::config_with(ArbiterConfig::default(), a, "assistance")?
            }
            None => ArbiterConfig::default(),
        };
        let features = self::features(features, log_floor as f32)?;
        let window = size_arg("window", window)?;
        let recognizer = window_recognizer((k, hop), features, window, sample_rate, hysteresis)?;
        let topology = parse_topology(topology, max_jump)?;
        let codebook_size = size_arg("codebook_size", codebook_size)?;
        let lbg = LbgParams {
            size: codebook_size,
            max_iter: size_arg("lbg_max_iter", lbg_max_iter)?,
            tol: lbg_tol,
            seed,
            ..LbgParams::default()
        };
        let baum_welch = BaumWelchSettings {
            max_iterations: size_arg("n_iter", n_iter)?,
            tol,
            emission_pseudo_count: emission_floor,
            fixed_start: matches!(topology, Topology::LeftRight { .. }).then_some(0),
        };
        let (n_states, hmm) = (size_arg("n_states", n_states)?, (topology, baum_welch));
        let settings = window_train_settings(recognizer, lbg, n_states, hmm, seed);
        if classes.is_empty() {
            return Err(input_error("`classes` is empty"));
        }
        let w = read_windows(windows, "windows")?;
        let labels = i64_array(labels, "labels")?;
        let label_values = labels
            .as_slice()
            .map_err(|_| input_error("`labels` is not contiguous"))?;
        check_window_labels(label_values, w.arrays.len(), classes.len())?;
        let views = window_views(&w, "windows")?;
        let context = ContextSettings {
            gate,
            learned: None,
        };
        let model = py.detach(|| {
            let mut model = train_on_windows(&views, label_values, &classes, &settings)?;
            model.context = context;
            model.assistance = assistance;
            model.validate().map_err(|e| model_error(e, false))?;
            Ok::<_, Failure>(model)
        })?;
        Ok(Self {
            model: Arc::new(model),
        })
    }

    /// Trains the deployed system from simulated trials, as `intent train
    /// --sim` and `intent demo` do (intent-sim's `deploy::train_deployed`
    /// with `DeploySettings::default()` and the keywords given).
    #[staticmethod]
    #[pyo3(signature = (seed = 0, scene = None, *, features = "log_power", log_floor = 1e-8,
        window = 2, hysteresis = 0.08, codebook = 32, states = 5, context = "learned_and_gate",
        unassisted_trials = 256, assisted_trials = 32, windows_per_class = 500,
        assistance = None))]
    #[allow(clippy::too_many_arguments)]
    fn train_sim(
        py: Python<'_>,
        seed: u64,
        scene: Option<&Bound<'_, crate::scene::PyScene>>,
        features: &str,
        log_floor: f64,
        window: i64,
        hysteresis: f64,
        codebook: i64,
        states: i64,
        context: &str,
        unassisted_trials: i64,
        assisted_trials: i64,
        windows_per_class: i64,
        assistance: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let defaults = DeploySettings::default();
        let mut s = defaults.clone();
        let window = size_arg("window", window)?;
        let r = &mut s.train.recognizer;
        r.features = self::features(features, log_floor as f32)?;
        r.window = window;
        r.min_frames = window;
        r.hysteresis_s = hysteresis;
        r.validate()
            .map_err(|e| Failure::core("recogniser settings", e))?;
        s.train.codebook_size = size_arg("codebook", codebook)?;
        s.train.n_states = size_arg("states", states)?;
        s.unassisted_trials = size_arg("unassisted_trials", unassisted_trials)?;
        s.assisted_trials = size_arg("assisted_trials", assisted_trials)?;
        s.windows_per_class = size_arg("windows_per_class", windows_per_class)?;
        let gate = match defaults.context {
            DeployedContext::FieldGate(p) | DeployedContext::LearnedAndGate(p) => p,
            DeployedContext::None | DeployedContext::Learned => ContextPrior::default(),
        };
        s.context = deployed_context(context, gate)?;
        if let Some(a) = assistance.filter(|a| !a.is_none()) {
            s.assistance = crate::arbiter_settings::config_with(s.assistance, a, "assistance")?;
        }
        let scene = scene.map_or_else(SimScene::paper_default, |s| s.get().scene_value());
        let env = ExperimentConfig {
            seed,
            scene,
            ..ExperimentConfig::default()
        }
        .pool_env();
        let deployed = py
            .detach(|| deploy::train_deployed(&s, &env, &|_| {}))
            .map_err(|e| Failure::input(format!("train_sim: {e}")))?;
        Ok(Self {
            model: Arc::new(deployed.model),
        })
    }

    /// The built-in model: the deployed system of the default demo for seed 0.
    #[staticmethod]
    fn builtin() -> PyResult<Self> {
        Ok(Self { model: builtin()? })
    }

    /// Reads a model file (JSON).
    #[staticmethod]
    fn load(path: PathBuf) -> PyResult<Self> {
        let model = SimModel::load(&path).map_err(|e| model_error(e, true))?;
        Ok(Self {
            model: Arc::new(model),
        })
    }

    /// Writes the model file (JSON) atomically.
    fn save(&self, path: PathBuf) -> PyResult<()> {
        self.model
            .save(&path)
            .map_err(|e| model_error(e, true).into())
    }

    /// The model as the JSON text of a model file.
    fn to_json(&self) -> String {
        self.model.to_json()
    }

    /// Class names, in model order.
    #[getter]
    fn classes(&self) -> Vec<String> {
        self.model.classes.clone()
    }

    /// Class priors, in model order.
    #[getter]
    fn priors<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        array1(py, self.model.priors.clone())
    }

    /// The recogniser settings stored in the model.
    #[getter]
    fn settings<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let c = &self.model.recognizer;
        let d = PyDict::new(py);
        d.set_item("k", c.framing.frame_len())?;
        d.set_item("hop", c.framing.hop())?;
        d.set_item(
            "features",
            match c.features {
                Features::Power => "power",
                Features::LogPower { .. } => "log_power",
            },
        )?;
        if let Features::LogPower { floor } = c.features {
            d.set_item("log_floor", f64::from(floor))?;
        }
        d.set_item("window", c.window)?;
        d.set_item("min_frames", c.min_frames)?;
        d.set_item("sample_rate", c.sample_rate_hz)?;
        d.set_item("hysteresis", c.hysteresis_s)?;
        d.set_item("window_samples", c.window_samples())?;
        Ok(d)
    }

    /// The unknown rule stored in the model (`statistic`, `threshold`), or
    /// None.
    #[getter]
    fn unknown_rule<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        unknown_rule_dict(py, self.model.recognizer.unknown.as_ref())
    }

    /// The scene context of the decision: `gate` and `learned`, each None or
    /// a dict of its settings (SI units).
    #[getter]
    fn context<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        context_dict(py, &self.model.context)
    }

    /// The arbiter's settings of the deployed system, keyed as `Arbiter`'s
    /// constructor arguments (SI units).
    #[getter]
    fn assistance<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        crate::arbiter_settings::config_dict(py, &self.model.assistance)
    }

    /// The adaptations of the emissions to a person, oldest first (the
    /// model file's `adaptations`, docs/model.md): per adaptation a dict of
    /// `prior_weight`, `iterations`, `labelled_windows`,
    /// `unlabelled_windows`, `windows_per_class`, `frames_per_class`;
    /// empty for a model as trained.
    #[getter]
    fn adaptations<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let list = PyList::empty(py);
        for a in &self.model.adaptations {
            let d = PyDict::new(py);
            d.set_item("prior_weight", a.prior_weight)?;
            d.set_item("iterations", a.iterations)?;
            d.set_item("labelled_windows", a.labelled_windows)?;
            d.set_item("unlabelled_windows", a.unlabelled_windows)?;
            d.set_item("windows_per_class", a.windows_per_class.clone())?;
            d.set_item("frames_per_class", a.frames_per_class.clone())?;
            list.append(d)?;
        }
        Ok(list)
    }

    /// The two codebooks (parallel stream, then orthogonal), as Codebooks.
    #[getter]
    fn codebooks<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let list = PyList::empty(py);
        for c in &self.model.codebooks {
            list.append(crate::vq::Codebook::from_parts(c.codewords.clone(), c.dim))?;
        }
        Ok(list)
    }

    /// The class models, as MultiStreamHmms.
    #[getter]
    fn hmms<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let list = PyList::empty(py);
        for h in &self.model.hmms {
            list.append(crate::hmm::MultiStreamHmm::from_parts(
                h.n_states,
                h.n_symbols.clone(),
                h.topology,
                h.start.clone(),
                h.transition.clone(),
                h.emission.clone(),
            ))?;
        }
        Ok(list)
    }

    /// Scores whole windows: (log_likelihoods, posteriors, predicted index).
    #[allow(clippy::type_complexity)]
    fn classify<'py>(
        &self,
        py: Python<'py>,
        windows: &Bound<'py, PyAny>,
    ) -> PyResult<(
        Bound<'py, PyArray2<f64>>,
        Bound<'py, PyArray2<f64>>,
        Bound<'py, PyArray1<i64>>,
    )> {
        let w = read_windows(windows, "windows")?;
        let views = window_views(&w, "windows")?;
        let model = Arc::clone(&self.model);
        let scores = py.detach(move || -> Outcome<_> {
            let columns = views
                .iter()
                .map(|(name, view, shape)| split_columns(name, *view, shape))
                .collect::<Outcome<Vec<_>>>()?;
            let pairs: Vec<(&[f64], &[f64])> = columns
                .iter()
                .map(|(p, o)| (p.as_slice(), o.as_slice()))
                .collect();
            model
                .classify_windows(&pairs)
                .map_err(|e| model_error(e, false))
        })?;
        let c = self.model.n_classes();
        let n = scores.len();
        let mut lls = Vec::with_capacity(n * c);
        let mut posts = Vec::with_capacity(n * c);
        let mut predicted = Vec::with_capacity(n);
        for s in &scores {
            lls.extend_from_slice(&s.log_likelihoods);
            posts.extend_from_slice(&s.posteriors);
            predicted.push(s.class.map_or(-1, |k| k as i64));
        }
        Ok((
            array2(py, lls, n, c)?,
            array2(py, posts, n, c)?,
            array1(py, predicted),
        ))
    }

    fn __repr__(&self) -> String {
        format!(
            "IntentModel(classes={:?}, codebook_sizes={:?})",
            self.model.classes,
            self.model
                .codebooks
                .iter()
                .map(|c| c.size())
                .collect::<Vec<_>>()
        )
    }

    /// Pickling: rebuilt from the JSON text.
    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> (Bound<'py, PyAny>, (String,)) {
        (slf.get_type().into_any(), (slf.get().model.to_json(),))
    }
}

/// Splits velocities against reference directions (paper eq. 8-10).
#[pyfunction]
pub fn velocity_components<'py>(
    py: Python<'py>,
    velocities: &Bound<'py, PyAny>,
    references: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let v = floats(velocities, "velocities")?;
    v.require(&[None, Some(2)], "(n, 2)")?;
    let n = v.shape()[0];
    let d = floats(references, "references")?;
    d.require(&[Some(n), Some(2)], &format!("({n}, 2) like velocities"))?;
    let (vv, dv) = (v.view()?, d.view()?);
    let shape = v.shape().to_vec();
    let out = py.detach(move || -> Outcome<Vec<f64>> {
        let velocities = vv.to_f64("velocities", &shape)?;
        let references = dv.to_f64_lenient();
        let mut out = Vec::with_capacity(2 * n);
        for (u, r) in velocities.chunks_exact(2).zip(references.chunks_exact(2)) {
            let c = decompose_planar(Vec2::new(u[0], u[1]), Vec2::new(r[0], r[1]));
            out.push(c.parallel);
            out.push(c.orthogonal);
        }
        Ok(out)
    })?;
    array2(py, out, n, 2)
}

/// The online recogniser of a model's deployed system.
#[pyclass(module = "intent_assist")]
pub struct Recognizer {
    model: Arc<SimModel>,
    state: CoreRecognizer,
    /// The system's scene context (None without a scene or a context section).
    context: Option<Arc<dyn SceneContext>>,
}

impl Recognizer {
    fn class_name(&self, decision: Option<usize>) -> Option<String> {
        decision.and_then(|c| match self.model.classes.get(c) {
            Some(name) => Some(name.clone()),
            None if c == self.state.unknown_class() => Some(UNKNOWN_NAME.to_string()),
            None => None,
        })
    }

    /// The context, or why `argument` cannot be used.
    fn context_for(&self, argument: &str) -> PyResult<Arc<dyn SceneContext>> {
        self.context.clone().ok_or_else(|| {
            input_error(format!(
                "`{argument}` applies the model's scene context, and this Recognizer has none \
                 (the model has no context section, or no `scene` was given)"
            ))
        })
    }
}

/// A pending-goal index: None or -1 for unknown, else >= 0.
fn pending_arg(value: Option<i64>, name: &str) -> PyResult<Option<usize>> {
    match value {
        None | Some(-1) => Ok(None),
        Some(v) => usize::try_from(v).map(Some).map_err(|_| {
            input_error(format!(
                "`{name}` must be a goal index >= 0 (or -1 / None for unknown), got {v}"
            ))
        }),
    }
}

#[pymethods]
impl Recognizer {
    /// A fresh recogniser of `model`'s deployed system in `scene`
    /// (`System::from_model`); with a scene and a model that has a context
    /// section, `push` applies that context at the given position.
    #[new]
    #[pyo3(signature = (model, scene = None))]
    fn new(
        model: &Bound<'_, PyIntentModel>,
        scene: Option<&Bound<'_, crate::scene::PyScene>>,
    ) -> PyResult<Self> {
        let model = Arc::clone(&model.get().model);
        let scene = scene.map(|s| s.get().scene_value());
        let system = system_of(&model, scene.as_ref())?;
        Ok(Self {
            model,
            state: system.recognizer,
            context: system.context,
        })
    }

    /// Whether the recogniser has a scene context (a scene and a model with
    /// a context section), so `push` takes a `position`.
    #[getter]
    fn has_context(&self) -> bool {
        self.context.is_some()
    }

    /// Class names, in model order.
    #[getter]
    fn classes(&self) -> Vec<String> {
        self.model.classes.clone()
    }

    /// The current decision (class name), or None.
    #[getter]
    fn decision(&self) -> Option<String> {
        self.class_name(self.state.decision())
    }

    /// Whether the current decision is `unknown` (the model's unknown rule
    /// found the window to be none of the classes).
    #[getter]
    fn is_unknown(&self) -> bool {
        self.state.is_unknown()
    }

    /// The model's unknown rule (`statistic`, `threshold` in the
    /// statistic's unit), or None.
    #[getter]
    fn unknown_rule<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        unknown_rule_dict(py, self.state.config().unknown.as_ref())
    }

    /// The unknown rule's statistic at the latest scoring (nats per frame,
    /// a share 0 to 1, or −1 to 1 for the goal progress); NaN without a
    /// rule or before the first scoring.
    #[getter]
    fn unknown_statistic(&self) -> f64 {
        self.state.unknown_statistic()
    }

    /// Class posteriors of the latest scored window.
    #[getter]
    fn posteriors_<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        array1(py, self.state.posteriors().to_vec())
    }

    /// Class log-likelihoods of the latest scored window.
    #[getter]
    fn log_likelihoods_<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        array1(py, self.state.log_likelihoods().to_vec())
    }

    /// Samples pushed since construction or the last reset.
    #[getter]
    fn samples(&self) -> u64 {
        self.state.samples()
    }

    /// Per-class log-prior offsets in use (scene context; zeros without).
    #[getter]
    fn context_<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        array1(py, self.state.context().to_vec())
    }

    /// Sets per-class log-prior offsets (natural log, one per class, -inf
    /// rules a class out; an empty array clears them) that scene context
    /// adds to the model's priors at every scoring from now on.
    fn set_context(&mut self, offsets: &Bound<'_, PyAny>) -> PyResult<()> {
        let o = floats(offsets, "offsets")?;
        o.require(&[None], "(n_classes,)")?;
        let o = o.view()?.to_f64_lenient();
        self.state
            .set_context(&o)
            .map_err(|e| Failure::core("set_context", e))?;
        Ok(())
    }

    /// Forgets everything heard so far (call it across a gap in the data).
    fn reset(&mut self) {
        self.state.reset();
    }

    /// Pushes one velocity sample with its reference direction (and, with a
    /// scene context, the end-effector position in m and the pending goal,
    /// which set the context's offsets first); returns (decided class name
    /// or None, its posterior).
    #[pyo3(signature = (velocity, reference, position = None, pending = None))]
    fn push(
        &mut self,
        velocity: &Bound<'_, PyAny>,
        reference: &Bound<'_, PyAny>,
        position: Option<&Bound<'_, PyAny>>,
        pending: Option<i64>,
    ) -> PyResult<(Option<String>, f64)> {
        let v = small_f64(velocity, "velocity", &[Some(2)], "(2,)")?.0;
        let d = floats(reference, "reference")?;
        d.require(&[Some(2)], "(2,)")?;
        let d = d.view()?.to_f64_lenient();
        let pending = pending_arg(pending, "pending")?;
        let at = match position.filter(|p| !p.is_none()) {
            Some(p) => {
                let context = self.context_for("position")?;
                let p = small_f64(p, "position", &[Some(2)], "(2,)")?.0;
                Some((context, Vec2::new(p[0], p[1])))
            }
            None if pending.is_some() => {
                return Err(input_error("`pending` needs a `position`"));
            }
            None => None,
        };
        let velocity = Vec2::new(v[0], v[1]);
        let (context, position) = at.unzip();
        let state = &mut self.state;
        let out = self
            .model
            .with_views(|m| {
                let reference = Vec2::new(d[0], d[1]);
                let context = context.as_deref();
                recognise_sample(state, context, m, position, pending, velocity, reference)
            })
            .map_err(|e| model_error(e, false))?
            .map_err(|e| Failure::core("push", e))?;
        Ok((self.class_name(out.decision), out.posterior))
    }

    /// Pushes many samples (rows), with positions (m) and pending goals
    /// (-1: unknown) for the scene context if given; returns (decision
    /// index per sample, -1 for none; posterior of the decision per sample).
    #[pyo3(signature = (velocities, references, positions = None, pending = None))]
    #[allow(clippy::type_complexity)]
    fn push_many<'py>(
        &mut self,
        py: Python<'py>,
        velocities: &Bound<'py, PyAny>,
        references: &Bound<'py, PyAny>,
        positions: Option<&Bound<'py, PyAny>>,
        pending: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<(Bound<'py, PyArray1<i64>>, Bound<'py, PyArray1<f64>>)> {
        let v = floats(velocities, "velocities")?;
        v.require(&[None, Some(2)], "(n, 2)")?;
        let n = v.shape()[0];
        let d = floats(references, "references")?;
        if d.shape() != [n, 2] {
            return Err(input_error(format!(
                "`references` must have shape ({n}, 2) like velocities, got {}",
                show_shape(d.shape())
            )));
        }
        let (positions, pending) = (
            positions.filter(|p| !p.is_none()),
            pending.filter(|p| !p.is_none()),
        );
        let located = match positions {
            Some(p) => {
                let context = self.context_for("positions")?;
                let (p, _) = small_f64(
                    p,
                    "positions",
                    &[Some(n), Some(2)],
                    &format!("({n}, 2) like velocities"),
                )?;
                let goals = pending_goals(pending, n)?;
                Some((context, p, goals))
            }
            None if pending.is_some() => {
                return Err(input_error("`pending` needs `positions`"));
            }
            None => None,
        };
        let (vv, dv) = (v.view()?, d.view()?);
        let shape = v.shape().to_vec();
        let model = Arc::clone(&self.model);
        let state = &mut self.state;
        let (decisions, posteriors) = py.detach(move || -> Outcome<_> {
            let velocities = vv.to_f64("velocities", &shape)?;
            let references = dv.to_f64_lenient();
            model
                .with_views(|m| -> Outcome<_> {
                    let mut decisions = Vec::with_capacity(n);
                    let mut posteriors = Vec::with_capacity(n);
                    for (i, (u, r)) in velocities
                        .chunks_exact(2)
                        .zip(references.chunks_exact(2))
                        .enumerate()
                    {
                        let (context, at, goal) = match &located {
                            Some((context, p, goals)) => (
                                Some(context.as_ref()),
                                Some(Vec2::new(p[2 * i], p[2 * i + 1])),
                                goals[i],
                            ),
                            None => (None, None, None),
                        };
                        let (velocity, reference) = (Vec2::new(u[0], u[1]), Vec2::new(r[0], r[1]));
                        let out =
                            recognise_sample(state, context, m, at, goal, velocity, reference)
                                .map_err(|e| Failure::core("push_many", e))?;
                        decisions.push(out.decision.map_or(-1, |c| c as i64));
                        posteriors.push(out.posterior);
                    }
                    Ok((decisions, posteriors))
                })
                .map_err(|e| model_error(e, false))?
        })?;
        Ok((array1(py, decisions), array1(py, posteriors)))
    }

    fn __repr__(&self) -> String {
        format!("Recognizer(classes={:?})", self.model.classes)
    }
}

/// The scene context of a model trained on windows: none or the field gate
/// (a learned table needs positions in a scene, which windows lack).
fn window_context(context: &str) -> PyResult<Option<ContextPrior>> {
    match context {
        "none" => Ok(None),
        "gate" => Ok(Some(ContextPrior::default())),
        "learned" | "learned_and_gate" => Err(input_error(format!(
            "`context` {context:?} is learned from positions in a scene, which windows do not \
             carry; use IntentModel.train_sim, or \"none\" or \"gate\" here"
        ))),
        other => Err(input_error(format!(
            "`context` must be \"none\" or \"gate\", got {other:?}"
        ))),
    }
}

/// One label per window, each a class index.
fn check_window_labels(labels: &[i64], windows: usize, classes: usize) -> PyResult<()> {
    if labels.len() != windows {
        return Err(input_error(format!(
            "`labels` has {} entries for {windows} windows",
            labels.len()
        )));
    }
    if let Some(i) = labels.iter().position(|&l| l < 0 || l as usize >= classes) {
        return Err(input_error(format!(
            "`labels[{i}]` = {} is not a class index (0..{classes})",
            labels[i]
        )));
    }
    Ok(())
}

/// The recogniser settings of a model trained on windows (frames of `k`
/// samples every `hop`), checked.
fn window_recognizer(
    (k, hop): (i64, i64),
    features: Features,
    window: usize,
    sample_rate_hz: f64,
    hysteresis_s: f64,
) -> PyResult<RecognizerConfig> {
    let framing = FrameConfig::new(
        size_arg("k", k)?,
        size_arg("hop", hop)?,
        WindowKind::Symmetric,
    )
    .map_err(|e| Failure::core("framing", e))?;
    let recognizer = RecognizerConfig {
        framing,
        features,
        window,
        min_frames: window,
        sample_rate_hz,
        hysteresis_s,
        unknown: None,
        still: None,
    };
    recognizer
        .validate()
        .map_err(|e| Failure::core("recogniser settings", e))?;
    Ok(recognizer)
}

/// Trains on the windows' component columns (`views`, one per window)
/// with their `labels` (run without the GIL).
fn train_on_windows(
    views: &[(String, FloatView<'_>, Vec<usize>)],
    labels: &[i64],
    classes: &[String],
    settings: &TrainSettings,
) -> Outcome<SimModel> {
    let columns = views
        .iter()
        .map(|(name, view, shape)| split_columns(name, *view, shape))
        .collect::<Outcome<Vec<_>>>()?;
    let training: Vec<TrainingWindow<'_>> = columns
        .iter()
        .zip(labels)
        .map(|((p, o), &label)| TrainingWindow {
            parallel: p,
            orthogonal: o,
            label: label as usize,
        })
        .collect();
    let names: Vec<&str> = classes.iter().map(String::as_str).collect();
    model::train(&training, &names, settings).map_err(|e| model_error(e, false))
}

/// The training settings of a model trained on windows.
fn window_train_settings(
    recognizer: RecognizerConfig,
    lbg: LbgParams,
    n_states: usize,
    (topology, baum_welch): (Topology, BaumWelchSettings),
    seed: u64,
) -> TrainSettings {
    TrainSettings {
        recognizer,
        codebook_size: lbg.size,
        lbg,
        n_states,
        topology,
        baum_welch,
        seed,
    }
}

/// The pending goal of each of `n` rows (-1 or none: unknown).
fn pending_goals(pending: Option<&Bound<'_, PyAny>>, n: usize) -> PyResult<Vec<Option<usize>>> {
    let Some(g) = pending else {
        return Ok(vec![None; n]);
    };
    let g = i64_array(g, "pending")?;
    let values = g
        .as_slice()
        .map_err(|_| input_error("`pending` is not contiguous"))?;
    if values.len() != n {
        return Err(input_error(format!(
            "`pending` has {} entries, expected {n} (one per row of velocities)",
            values.len()
        )));
    }
    values
        .iter()
        .enumerate()
        .map(|(i, &k)| pending_arg(Some(k), &format!("pending[{i}]")))
        .collect()
}
