//! Users' own recordings (the root package's `recordings` module): read a
//! CSV recording into arrays, score a model or cross-validate a training
//! recipe on labelled recordings, with the keys of `intent eval --json`
//! (docs/recordings.md), and adapt a model to a person and measure what
//! that gains (`intent adapt`, `intent eval --adapt-first`).

use std::path::PathBuf;
use std::sync::Arc;

use intent::labels::{Intervals, LabelRules, LabelSource};
use intent::log::csv::{Column, CsvOptions, LengthUnit, TimeUnit};
use intent::log::plane::Plane;
use intent::log::{Dims, RecordingOptions};
use intent::recordings::adapt::{adapt_on_recordings, adaptation_gain, gain_to_json, GainOptions};
use intent::recordings::{self as rec, cv, Input, WalkOptions};
use intent_sim::adapt::AdaptSettings;
use intent_sim::deploy::DeploySettings;
use intent_sim::model::IntentModel;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::{array1, array2};
use crate::errors::{input_error, Failure};

/// The reading options from the Python keywords.
#[allow(clippy::too_many_arguments)]
fn options(
    columns: Option<Vec<String>>,
    header: bool,
    delimiter: &str,
    time: &str,
    units: &str,
    px_size: Option<f64>,
    plane: &str,
    dims: u8,
    rate: f64,
    max_gap: f64,
) -> PyResult<RecordingOptions> {
    let time = match time {
        "s" => TimeUnit::S,
        "ms" => TimeUnit::Ms,
        "ns" => TimeUnit::Ns,
        o => {
            return Err(input_error(format!(
                "`time` must be \"s\", \"ms\" or \"ns\", got {o:?}"
            )))
        }
    };
    let length = match (units, px_size) {
        ("m", _) => LengthUnit::M,
        ("mm", _) => LengthUnit::Mm,
        ("px", Some(s)) => LengthUnit::Px(s),
        ("px", None) => return Err(input_error("`units=\"px\"` needs `px_size` (m per pixel)")),
        (o, _) => {
            return Err(input_error(format!(
                "`units` must be \"m\", \"mm\" or \"px\", got {o:?}"
            )))
        }
    };
    let plane = match plane {
        "xy" => Plane::Xy,
        "yz" => Plane::Yz,
        "xz" => Plane::Xz,
        "fit" => Plane::Fit,
        o => {
            return Err(input_error(format!(
                "`plane` must be \"xy\", \"yz\", \"xz\" or \"fit\", got {o:?}"
            )))
        }
    };
    let dims = match dims {
        2 => Dims::Two,
        3 => Dims::Three,
        o => return Err(input_error(format!("`dims` must be 2 or 3, got {o}"))),
    };
    let delimiter = match delimiter.as_bytes() {
        [d] => *d,
        _ => return Err(input_error("`delimiter` must be one ASCII character")),
    };
    let columns = match columns.as_deref() {
        None => None,
        Some([t, x, y]) => Some(([t, x, y].map(|c| Column::parse(c)), None)),
        Some([t, x, y, z]) => Some(([t, x, y].map(|c| Column::parse(c)), Some(Column::parse(z)))),
        Some(c) => {
            return Err(input_error(format!(
                "`columns` must name 3 or 4 columns, got {}",
                c.len()
            )))
        }
    };
    Ok(RecordingOptions {
        csv: CsvOptions {
            header,
            delimiter,
            z: columns.as_ref().and_then(|c| c.1.clone()),
            columns: columns.map(|c| c.0),
            time,
            length,
        },
        plane,
        dims,
        rate_hz: rate,
        max_gap_s: max_gap,
    })
}

/// How the recordings functions read their recordings: a CSV file with a
/// header, comma-separated, in the plane (2-D), at `rate` Hz; `reference`
/// the reference direction.
fn walk_options(
    reference: Option<intent::replay::ReferenceMode>,
    time: &str,
    units: &str,
    px_size: Option<f64>,
    plane: &str,
    rate: f64,
    max_gap: f64,
) -> PyResult<WalkOptions> {
    let recording = options(
        None, true, ",", time, units, px_size, plane, 2, rate, max_gap,
    )?;
    Ok(WalkOptions {
        recording,
        reference,
        ..WalkOptions::default()
    })
}

/// The class names of `model`, or without one the simulator's.
fn class_names(model: Option<&IntentModel>) -> Vec<String> {
    model.map_or_else(
        || {
            intent_sim::operator::CLASS_NAMES
                .iter()
                .map(|c| c.to_string())
                .collect()
        },
        |m| m.classes.clone(),
    )
}

/// Reads a CSV recording at `rate` Hz: times (s since the first row),
/// segment index, positions and velocities (SI) and what the reader found.
#[pyfunction]
#[pyo3(signature = (path, *, columns = None, header = true, delimiter = ",", time = "s", units = "m", px_size = None, plane = "xy", dims = 2, rate = 100.0, max_gap = 0.1))]
#[allow(clippy::too_many_arguments)]
pub fn recordings_read_csv<'py>(
    py: Python<'py>,
    path: PathBuf,
    columns: Option<Vec<String>>,
    header: bool,
    delimiter: &str,
    time: &str,
    units: &str,
    px_size: Option<f64>,
    plane: &str,
    dims: u8,
    rate: f64,
    max_gap: f64,
) -> PyResult<Bound<'py, PyDict>> {
    let o = options(
        columns, header, delimiter, time, units, px_size, plane, dims, rate, max_gap,
    )?;
    let width = if o.dims == Dims::Three { 3 } else { 2 };
    let run = py.detach(|| {
        let (mut t, mut seg, mut p, mut v) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        let mut origin = None;
        let info = intent::log::stream_csv(&path, &o, |s| {
            let t0 = *origin.get_or_insert(s.t_ns);
            t.push((s.t_ns - t0) as f64 * 1e-9);
            seg.push(s.segment as u64);
            p.extend_from_slice(&s.position[..width]);
            v.extend_from_slice(&s.velocity[..width]);
            Ok(())
        });
        info.map(|i| (i, t, seg, p, v))
    });
    let (info, t, seg, p, v) = run.map_err(|e| PyErr::from(Failure::file(e.to_string())))?;
    let n = t.len();
    let d = PyDict::new(py);
    d.set_item("t", array1(py, t))?;
    d.set_item("segment", array1(py, seg))?;
    d.set_item("position", array2(py, p, n, width)?)?;
    d.set_item("velocity", array2(py, v, n, width)?)?;
    d.set_item("rows", info.csv.rows)?;
    d.set_item("columns", info.csv.columns)?;
    d.set_item("rate_hz", info.rate_hz)?;
    d.set_item(
        "gaps",
        info.gaps
            .iter()
            .map(|g| (g.start_s, g.end_s))
            .collect::<Vec<_>>(),
    )?;
    let projection = info.projection.map(|q| {
        let pd = PyDict::new(py);
        let _ = pd.set_item("u", q.u.to_vec());
        let _ = pd.set_item("v", q.v.to_vec());
        let _ = pd.set_item("normal", q.normal.to_vec());
        let _ = pd.set_item("rms_residual_m", q.rms_residual_m);
        pd
    });
    d.set_item("projection", projection)?;
    d.set_item("warnings", info.warnings)?;
    Ok(d)
}

/// Where each recording's labels come from, and its scene (`scene`: a
/// file pattern with `{stem}`), as the command line's flags say.
struct LabelOptions<'a> {
    labels: Option<&'a str>,
    label_from_scene: bool,
    rules: LabelRules,
    scene: Option<&'a str>,
}

impl LabelOptions<'_> {
    /// The recordings of `paths` with their label source (for `classes`,
    /// the model's class names) and scene.
    fn inputs(&self, paths: &[PathBuf], classes: &[String]) -> Result<Vec<Input>, Failure> {
        let fail = |e: &dyn std::fmt::Display| Failure::input(e.to_string());
        let mut inputs = Vec::with_capacity(paths.len());
        for p in paths {
            let labels = match (self.labels, self.label_from_scene) {
                (Some(pattern), _) => LabelSource::Intervals(
                    Intervals::load(&rec::per_recording(pattern, p), classes)
                        .map_err(|e| fail(&e))?,
                ),
                (None, true) => LabelSource::Scene(self.rules),
                (None, false) => match rec::Format::of(p) {
                    rec::Format::Csv => LabelSource::None,
                    rec::Format::Mcap => LabelSource::Log,
                },
            };
            let scene = self
                .scene
                .map(|s| intent_sim::scene::Scene::from_json_file(rec::per_recording(s, p)))
                .transpose()
                .map_err(|e| fail(&e))?;
            inputs.push(Input {
                path: p.clone(),
                labels,
                scene,
            });
        }
        Ok(inputs)
    }
}

/// The rules of the scene labeller with `v_rest` and `t_rest` (default:
/// the command line's).
fn label_rules(v_rest: Option<f64>, t_rest: Option<f64>) -> LabelRules {
    LabelRules {
        v_rest: v_rest.unwrap_or(intent::labels::rule::DEFAULT_V_REST),
        t_rest: t_rest.unwrap_or(intent::labels::rule::DEFAULT_T_REST),
        ..LabelRules::default()
    }
}

/// The groups of `paths` under the regular expression `group_by`.
fn groups_of(paths: &[PathBuf], group_by: &str) -> Result<Vec<String>, Failure> {
    let fail = |e: &dyn std::fmt::Display| Failure::input(e.to_string());
    let re = regex::Regex::new(group_by).map_err(|e| fail(&e))?;
    paths
        .iter()
        .map(|p| cv::group_of(&re, p))
        .collect::<Result<Vec<_>, _>>()
        .map_err(|e| fail(&e))
}

/// The adaptation's settings from the Python keywords (defaults: the
/// command line's, `intent_sim::adapt::AdaptSettings::default`).
fn adapt_settings(prior_weight: Option<f64>, iterations: Option<usize>) -> PyResult<AdaptSettings> {
    let d = AdaptSettings::default();
    let s = AdaptSettings {
        prior_weight: prior_weight.unwrap_or(d.prior_weight),
        iterations: iterations.unwrap_or(d.iterations),
    };
    s.validate()
        .map_err(|e| input_error(format!("`prior_weight`/`iterations`: {e}")))?;
    Ok(s)
}

/// The training recipe of the recordings functions: the deployed system's
/// defaults with the `deploy` overrides by field path (as
/// `sim.run_experiment` takes them), then the named arguments (codebook
/// size, states, W, windows per class).
fn recipe(
    deploy: Option<&Bound<'_, PyAny>>,
    (codebook, states, window, windows_per_class): (
        Option<usize>,
        Option<usize>,
        Option<usize>,
        Option<usize>,
    ),
) -> PyResult<DeploySettings> {
    let mut settings = match crate::sim::deploy_arg(deploy)? {
        Some(o) => DeploySettings::default()
            .with_overrides(&o)
            .map_err(|e| crate::errors::input_error(e.to_string()))?,
        None => DeploySettings::default(),
    };
    settings.train.codebook_size = codebook.unwrap_or(settings.train.codebook_size);
    settings.train.n_states = states.unwrap_or(settings.train.n_states);
    if let Some(w) = window {
        settings.train.recognizer.window = w;
        settings.train.recognizer.min_frames = w;
    }
    settings.windows_per_class = windows_per_class.unwrap_or(settings.windows_per_class);
    refuse_simulated_only(&settings)?;
    Ok(settings)
}

/// Refuses the deploy settings that shape simulated samples only: on
/// recordings they would be reported without having taken effect.
fn refuse_simulated_only(settings: &DeploySettings) -> PyResult<()> {
    let defaults = DeploySettings::default();
    if settings.reference != defaults.reference {
        return Err(crate::errors::input_error(
            "`deploy` sets `reference`, which applies to simulated samples only: \
             pass reference=\"scene\" or \"heading\" for recordings",
        ));
    }
    if settings.sample_velocity != defaults.sample_velocity {
        return Err(crate::errors::input_error(
            "`deploy` sets `sample_velocity`, which applies to simulated samples only: \
             a recording's velocity is differentiated from its positions",
        ));
    }
    Ok(())
}

/// The reference direction by its name (`None`: the scene's when there is
/// one, else the heading).
pub(crate) fn reference_mode(
    name: Option<&str>,
) -> PyResult<Option<intent::replay::ReferenceMode>> {
    match name {
        None => Ok(None),
        Some("scene") => Ok(Some(intent::replay::ReferenceMode::Scene)),
        Some("heading") => Ok(Some(intent::replay::ReferenceMode::Heading)),
        Some(other) => Err(crate::errors::input_error(format!(
            "reference must be \"scene\" or \"heading\", not {other:?}"
        ))),
    }
}
/// Scores a model (`model`, or the built-in one without `group_by`), or
/// cross-validates the training recipe leaving one `group_by` group out,
/// on labelled recordings; the JSON text of `intent eval --json`.
#[pyfunction]
#[pyo3(signature = (paths, *, group_by = None, model = None, labels = None, label_from_scene = false, scene = None, v_rest = None, t_rest = None, codebook = None, states = None, window = None, windows_per_class = None, deploy = None, reference = None, seed = 0, bootstrap_seed = 0, time = "s", units = "m", px_size = None, plane = "xy", max_gap = 0.1))]
#[allow(clippy::too_many_arguments)]
pub fn recordings_evaluate(
    py: Python<'_>,
    paths: Vec<PathBuf>,
    group_by: Option<String>,
    model: Option<&Bound<'_, crate::model::PyIntentModel>>,
    labels: Option<String>,
    label_from_scene: bool,
    scene: Option<String>,
    v_rest: Option<f64>,
    t_rest: Option<f64>,
    codebook: Option<usize>,
    states: Option<usize>,
    window: Option<usize>,
    windows_per_class: Option<usize>,
    deploy: Option<&Bound<'_, PyAny>>,
    reference: Option<&str>,
    seed: u64,
    bootstrap_seed: u64,
    time: &str,
    units: &str,
    px_size: Option<f64>,
    plane: &str,
    max_gap: f64,
) -> PyResult<String> {
    let cross = model.is_none() && group_by.is_some();
    let reference = reference_mode(reference)?;
    let model = model_to_score(model, cross)?;
    let settings = recipe(deploy, (codebook, states, window, windows_per_class))?;
    let rate = model
        .as_ref()
        .map_or(settings.train.recognizer.sample_rate_hz, |(m, _)| {
            m.recognizer.sample_rate_hz
        });
    let walk = walk_options(reference, time, units, px_size, plane, rate, max_gap)?
        .with_goals_of(model.as_ref().map(|(m, _)| &**m), &settings);
    let classes = class_names(model.as_ref().map(|(m, _)| &**m));
    let label_options = LabelOptions {
        labels: labels.as_deref(),
        label_from_scene,
        rules: label_rules(v_rest, t_rest),
        scene: scene.as_deref(),
    };
    let run = py.detach(|| -> Result<String, Failure> {
        let inputs = label_options.inputs(&paths, &classes)?;
        let groups = match &group_by {
            Some(r) => groups_of(&paths, r)?,
            None => Vec::new(),
        };
        let scored = model.as_ref().map(|(m, name)| (&**m, *name));
        let seeds = (seed, bootstrap_seed);
        let by = group_by.as_deref();
        evaluation_json(scored, &inputs, &groups, by, &settings, &walk, seeds)
    });
    run.map_err(PyErr::from)
}

/// The model [`recordings_evaluate`] scores and its name in the report:
/// the given one, else the built-in one; none when the recipe is
/// cross-validated instead (`cross`).
fn model_to_score(
    model: Option<&Bound<'_, crate::model::PyIntentModel>>,
    cross: bool,
) -> PyResult<Option<(Arc<IntentModel>, &'static str)>> {
    let name = if model.is_some() {
        "the given model"
    } else {
        "built-in"
    };
    let model = (!cross)
        .then(|| crate::model::model_or_builtin(model))
        .transpose()?;
    Ok(model.map(|m| (m, name)))
}

/// The JSON text of `intent eval --json`: `model` (with its name) scored
/// on `inputs`, or without one the recipe `settings` cross-validated
/// leaving one of `groups` out; `seeds` are the training and the bootstrap
/// seed.
fn evaluation_json(
    model: Option<(&IntentModel, &str)>,
    inputs: &[Input],
    groups: &[String],
    group_by: Option<&str>,
    settings: &DeploySettings,
    o: &WalkOptions,
    (seed, bootstrap_seed): (u64, u64),
) -> Result<String, Failure> {
    let fail = |e: &dyn std::fmt::Display| Failure::input(e.to_string());
    let e = match model {
        Some((m, _)) => cv::evaluate_model(m, inputs, groups, o, bootstrap_seed, &mut |_, _, _| {}),
        None => cv::leave_one_group_out(
            inputs,
            groups,
            settings,
            o,
            seed,
            |_, _, _| {},
            &mut |_, _, _| {},
        ),
    }
    .map_err(|e| fail(&e))?;
    let warnings = e.warnings();
    let name = model.map(|(_, name)| name);
    let value = rec::report::to_json(&e, name, group_by, &warnings);
    serde_json::to_string(&value).map_err(|e| fail(&e))
}

/// `model` (default: the built-in one) adapted to the person of the
/// recordings (`intent adapt`): MAP re-estimation of the emissions with
/// the model as the prior, from labelled windows or, with `unlabelled`, by
/// soft EM over the class posteriors.
#[pyfunction]
#[pyo3(signature = (paths, *, model = None, prior_weight = None, iterations = None, unlabelled = false, labels = None, label_from_scene = false, scene = None, v_rest = None, t_rest = None, time = "s", units = "m", px_size = None, plane = "xy", max_gap = 0.1))]
#[allow(clippy::too_many_arguments)]
pub fn recordings_adapt(
    py: Python<'_>,
    paths: Vec<PathBuf>,
    model: Option<&Bound<'_, crate::model::PyIntentModel>>,
    prior_weight: Option<f64>,
    iterations: Option<usize>,
    unlabelled: bool,
    labels: Option<String>,
    label_from_scene: bool,
    scene: Option<String>,
    v_rest: Option<f64>,
    t_rest: Option<f64>,
    time: &str,
    units: &str,
    px_size: Option<f64>,
    plane: &str,
    max_gap: f64,
) -> PyResult<crate::model::PyIntentModel> {
    if unlabelled && (labels.is_some() || label_from_scene) {
        return Err(input_error(
            "`unlabelled` adapts without labels: leave out `labels` and `label_from_scene`",
        ));
    }
    let settings = adapt_settings(prior_weight, iterations)?;
    let model = crate::model::model_or_builtin(model)?;
    let rate = model.recognizer.sample_rate_hz;
    let walk = walk_options(None, time, units, px_size, plane, rate, max_gap)?;
    let label_options = LabelOptions {
        labels: labels.as_deref(),
        label_from_scene,
        rules: label_rules(v_rest, t_rest),
        scene: scene.as_deref(),
    };
    let run = py.detach(|| -> Result<_, Failure> {
        let fail = |e: &dyn std::fmt::Display| Failure::input(e.to_string());
        let inputs = label_options.inputs(&paths, &model.classes)?;
        if !unlabelled {
            if let Some(i) = inputs
                .iter()
                .find(|i| matches!(i.labels, LabelSource::None))
            {
                return Err(Failure::input(format!(
                    "{}: a CSV recording has no labels: give `labels` or `label_from_scene`, \
                     or adapt without labels (`unlabelled=True`)",
                    i.path.display()
                )));
            }
        }
        let (adapted, _) =
            adapt_on_recordings(&model, &inputs, &walk, &settings, unlabelled, &mut |_| {})
                .map_err(|e| fail(&e))?;
        Ok(adapted)
    });
    Ok(crate::model::PyIntentModel::from_model(run?))
}

/// The adaptation experiment of `intent eval --adapt-first` (docs/recordings.md,
/// "Adapting to a person"): per `group_by` group, the recipe trained on
/// the other groups, adapted on the group's `first` recordings (sorted by
/// path), both scored on its other recordings; JSON text.
#[pyfunction]
#[pyo3(signature = (paths, *, group_by, first = 5, prior_weight = None, iterations = None, unlabelled = false, labels = None, label_from_scene = false, scene = None, v_rest = None, t_rest = None, codebook = None, states = None, window = None, windows_per_class = None, deploy = None, reference = None, seed = 0, bootstrap_seed = 0, time = "s", units = "m", px_size = None, plane = "xy", max_gap = 0.1))]
#[allow(clippy::too_many_arguments)]
pub fn recordings_adaptation_gain(
    py: Python<'_>,
    paths: Vec<PathBuf>,
    group_by: String,
    first: usize,
    prior_weight: Option<f64>,
    iterations: Option<usize>,
    unlabelled: bool,
    labels: Option<String>,
    label_from_scene: bool,
    scene: Option<String>,
    v_rest: Option<f64>,
    t_rest: Option<f64>,
    codebook: Option<usize>,
    states: Option<usize>,
    window: Option<usize>,
    windows_per_class: Option<usize>,
    deploy: Option<&Bound<'_, PyAny>>,
    reference: Option<&str>,
    seed: u64,
    bootstrap_seed: u64,
    time: &str,
    units: &str,
    px_size: Option<f64>,
    plane: &str,
    max_gap: f64,
) -> PyResult<String> {
    let adapt = adapt_settings(prior_weight, iterations)?;
    let settings = recipe(deploy, (codebook, states, window, windows_per_class))?;
    let reference = reference_mode(reference)?;
    let rate = settings.train.recognizer.sample_rate_hz;
    let walk = walk_options(reference, time, units, px_size, plane, rate, max_gap)?;
    let classes = class_names(None);
    let label_options = LabelOptions {
        labels: labels.as_deref(),
        label_from_scene,
        rules: label_rules(v_rest, t_rest),
        scene: scene.as_deref(),
    };
    let gain = GainOptions {
        first,
        adapt,
        unlabelled,
    };
    let run = py.detach(|| -> Result<String, Failure> {
        let fail = |e: &dyn std::fmt::Display| Failure::input(e.to_string());
        let inputs = label_options.inputs(&paths, &classes)?;
        let groups = groups_of(&paths, &group_by)?;
        let g = adaptation_gain(
            &inputs,
            &groups,
            &settings,
            &walk,
            seed,
            &gain,
            bootstrap_seed,
            |_, _, _| {},
        )
        .map_err(|e| fail(&e))?;
        serde_json::to_string(&gain_to_json(&g, Some(&group_by))).map_err(|e| fail(&e))
    });
    run.map_err(PyErr::from)
}
