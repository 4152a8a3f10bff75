//! The simulator (intent-sim): the task scene and one closed-loop trial of
//! the synthetic operator on the simulated device, returned as numpy arrays;
//! the paper's whole experiment, returned as the dict of `summary.json`.

use std::path::PathBuf;
use std::sync::Arc;

use intent_core::Intent;
use intent_sim::assisted::{IntentAssistance, ObserveOnly, RecognitionSample};
use intent_sim::experiment::{self, ExperimentOptions};
use intent_sim::operator::Subject;
use intent_sim::record::{self, RecordError};
use intent_sim::scene::Scene as SimScene;
use intent_sim::to_log;
use intent_sim::trial::{run_trial as sim_run_trial, TrialConfig, TrialError, TrialResult};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyString, PyTuple};

use crate::convert::{array1, array2, rows2};
use crate::errors::{input_error, Failure, Outcome};
use crate::model::{model_error, model_or_builtin, system_of, PyIntentModel};
use crate::scene::PyScene;

/// Names of the four simulated subjects, in index order.
#[pyfunction]
pub fn subjects() -> Vec<String> {
    Subject::paper_subjects()
        .into_iter()
        .map(|s| s.name)
        .collect()
}

fn subject_arg(obj: &Bound<'_, PyAny>) -> PyResult<Subject> {
    let all = Subject::paper_subjects();
    if let Ok(name) = obj.cast::<PyString>() {
        let name: String = name.extract()?;
        return all
            .into_iter()
            .find(|s| s.name == name)
            .ok_or_else(|| input_error(format!("unknown subject {name:?}; see subjects()")));
    }
    let index: i64 = obj
        .extract()
        .map_err(|_| input_error("`subject` must be an index 0..3 or a name from subjects()"))?;
    usize::try_from(index)
        .ok()
        .and_then(|i| all.get(i).cloned())
        .ok_or_else(|| {
            input_error(format!(
                "`subject` {index} is not an index 0..{}",
                all.len() - 1
            ))
        })
}

fn trial_error(e: TrialError) -> Failure {
    Failure::input(e.to_string())
}

/// How a trial is assisted (`run_trial`'s `assist`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Assist {
    /// No force; the recogniser still runs and is recorded.
    Off,
    /// The deployed system: its recogniser decides, its arbiter pushes.
    On,
    /// The ground-truth intent to the system's arbiter; the recogniser
    /// still runs and is recorded.
    Oracle,
}

/// Runs one closed-loop trial of a model's deployed system, as `intent sim`
/// does; returns arrays and metrics.
#[pyfunction]
#[pyo3(signature = (scene = None, subject = None, assist = "off", seed = 0, *, model = None, time_cap = 60.0, record_steps = true, record = None))]
#[allow(clippy::too_many_arguments)]
pub fn run_trial<'py>(
    py: Python<'py>,
    scene: Option<&Bound<'py, PyScene>>,
    subject: Option<&Bound<'py, PyAny>>,
    assist: &str,
    seed: u64,
    model: Option<&Bound<'py, PyIntentModel>>,
    time_cap: f64,
    record_steps: bool,
    record: Option<PathBuf>,
) -> PyResult<Bound<'py, PyDict>> {
    let scene = scene.map_or_else(
        || Arc::new(SimScene::paper_default()),
        |s| Arc::clone(&s.get().scene),
    );
    let subject = match subject {
        Some(s) if !s.is_none() => subject_arg(s)?,
        _ => Subject::paper_subjects().swap_remove(0),
    };
    let mode = assist_arg(assist)?;
    let model = model_or_builtin(model)?;
    // The experiment's trial settings (`intent sim`), with the caller's cap
    // and step recording.
    let config = TrialConfig {
        oracle_labels: mode == Assist::Oracle,
        record_steps,
        time_cap,
        ..intent_sim::experiment::bulk_trial()
    };
    check_trial_model(&model, &config, mode, record.is_some())?;
    let system = system_of(&model, Some(&scene))?;
    let n_classes = model.n_classes();
    let (result, recognition) = py.detach(move || -> Outcome<_> {
        let (result, recognition) = model
            .with_views(|views| -> Outcome<(TrialResult, Vec<RecognitionSample>)> {
                let assistance = IntentAssistance::new(views, system, &scene)
                    .map_err(|e| Failure::core("assistance", e))?;
                if mode == Assist::Off {
                    let mut a = ObserveOnly(assistance);
                    let r = sim_run_trial(&scene, &subject, &mut a, &config, seed)
                        .map_err(trial_error)?;
                    Ok((r, a.0.log))
                } else {
                    let mut a = assistance;
                    let r = sim_run_trial(&scene, &subject, &mut a, &config, seed)
                        .map_err(trial_error)?;
                    Ok((r, a.log))
                }
            })
            .map_err(|e| model_error(e, false))??;
        if let Some(path) = &record {
            let log = to_log::trial_log(
                &scene,
                &result.trace,
                Some(&recognition),
                config.sample_every,
            )
            .map_err(|e| Failure::input(format!("recording the trial: {e}")))?;
            let task = to_log::task_samples(&result.trace);
            record::write_trial_file_with_task(path, &log, &task).map_err(|e| match e {
                // Its message already names the file.
                RecordError::Io { .. } => Failure::file(e.to_string()),
                other => Failure::file(format!("{}: {other}", path.display())),
            })?;
        }
        Ok((result, recognition))
    })?;
    let posteriors: Vec<f64> = recognition
        .iter()
        .flat_map(|s| {
            let mut row = s.posteriors.clone();
            row.resize(n_classes, 0.0);
            row
        })
        .collect();
    trial_dict(py, &result, posteriors, n_classes)
}

/// The assistance condition by name.
fn assist_arg(assist: &str) -> PyResult<Assist> {
    match assist {
        "off" => Ok(Assist::Off),
        "on" => Ok(Assist::On),
        "oracle" => Ok(Assist::Oracle),
        other => Err(input_error(format!(
            "`assist` must be \"off\", \"on\" or \"oracle\", got {other:?}"
        ))),
    }
}

/// The model fits the trial: the simulator's sample rate, the intents in
/// the paper's order when it drives the assistance, and the classes a
/// trial log records when the trial is recorded.
fn check_trial_model(
    model: &intent_sim::model::IntentModel,
    config: &TrialConfig,
    mode: Assist,
    recorded: bool,
) -> PyResult<()> {
    let trial_rate = 1.0 / (config.device.dt * config.sample_every as f64);
    let model_rate = model.recognizer.sample_rate_hz;
    if (trial_rate - model_rate).abs() > 1e-9 * trial_rate {
        return Err(input_error(format!(
            "the model's `sample_rate` is {model_rate} Hz; the simulator samples at {trial_rate} Hz"
        )));
    }
    if mode == Assist::On {
        let in_order = model.classes.len() <= Intent::COUNT
            && model.classes.iter().enumerate().all(|(i, name)| {
                Intent::from_index(i).is_some_and(|intent| intent.name() == name)
                    || *name == i.to_string()
            });
        if !in_order {
            return Err(input_error(format!(
                "assist=\"on\": the model's classes {:?} must be the intents in the paper's order \
                 (following, aligning, avoiding, stopping), since class k drives the law of intent k",
                model.classes
            )));
        }
    }
    if recorded && model.classes.len() != record::CLASSES {
        return Err(input_error(format!(
            "`record`: the model has {} classes; a trial log records {}",
            model.classes.len(),
            record::CLASSES
        )));
    }
    Ok(())
}

/// The subjects of `run_experiment`: a sequence of indices or names.
fn subjects_arg(obj: &Bound<'_, PyAny>) -> PyResult<Vec<Subject>> {
    if obj.is_instance_of::<PyString>() {
        return Err(input_error(
            "`subjects` must be a list of subject indices 0..3 or names from subjects(), not a string",
        ));
    }
    let items = obj.try_iter().map_err(|_| {
        input_error("`subjects` must be a list of subject indices 0..3 or names from subjects()")
    })?;
    let mut chosen: Vec<Subject> = Vec::new();
    for item in items {
        let subject = subject_arg(&item?)?;
        if chosen.iter().any(|s| s.name == subject.name) {
            return Err(input_error(format!(
                "`subjects` names {:?} twice",
                subject.name
            )));
        }
        chosen.push(subject);
    }
    if chosen.is_empty() {
        return Err(input_error("`subjects` must name at least one subject"));
    }
    Ok(chosen)
}

/// The deploy overrides of `run_experiment` / `deploy_settings` (a dict or
/// its JSON text) as JSON; `None` for none.
pub(crate) fn deploy_arg(obj: Option<&Bound<'_, PyAny>>) -> PyResult<Option<serde_json::Value>> {
    let Some(obj) = obj.filter(|o| !o.is_none()) else {
        return Ok(None);
    };
    let text: String = if obj.is_instance_of::<PyString>() {
        obj.extract()?
    } else if obj.is_instance_of::<PyDict>() {
        // Python's own encoder: the dict may hold any JSON-able values;
        // allow_nan=False so a NaN is refused here, naming the argument.
        let kwargs = PyDict::new(obj.py());
        kwargs.set_item("allow_nan", false)?;
        obj.py()
            .import("json")?
            .call_method("dumps", (obj,), Some(&kwargs))
            .map_err(|e| input_error(format!("`deploy` must be JSON-able: {e}")))?
            .extract()?
    } else {
        return Err(input_error(
            "`deploy` must be a dict of deploy settings by field path (or its JSON text)",
        ));
    };
    serde_json::from_str(&text)
        .map(Some)
        .map_err(|e| input_error(format!("`deploy` is not JSON: {e}")))
}

/// The deployed system's settings of a run (`quick`, `paper`) with the
/// `deploy` overrides merged in, as the dict of the settings JSON (field
/// paths and units: docs/study.md).
#[pyfunction]
#[pyo3(signature = (deploy = None, *, quick = false, paper = false))]
pub fn deploy_settings<'py>(
    py: Python<'py>,
    deploy: Option<&Bound<'py, PyAny>>,
    quick: bool,
    paper: bool,
) -> PyResult<Bound<'py, PyAny>> {
    let options = ExperimentOptions {
        quick,
        paper,
        deploy: deploy_arg(deploy)?,
        ..ExperimentOptions::default()
    };
    let config = options
        .config()
        .map_err(|e| input_error(format!("experiment: {e}")))?;
    let text = config.deploy.to_json_value().to_string();
    py.import("json")?.call_method1("loads", (text,))
}

/// Runs the paper's experiment in simulation, as `intent demo` does, and
/// returns the dict of its `summary.json` (with `return_model`: a tuple of
/// it and the deployed model, the `model.json` of `intent demo`). The
/// keywords are `intent demo`'s flags: `paper` (`--paper`), `scene`
/// (`--scene`), `random_scene` (the scene of one scene seed, as each run of
/// `--random-scenes`), `new_subjects` (`--new-subjects`), `deploy`
/// (`--set`, overrides of the deployed system's settings by field path).
#[pyfunction]
#[pyo3(signature = (*, seed = 0, quick = false, paper = false, scene = None, random_scene = None, new_subjects = 0, subjects = None, deploy = None, return_model = false))]
#[allow(clippy::too_many_arguments)]
pub fn run_experiment<'py>(
    py: Python<'py>,
    seed: u64,
    quick: bool,
    paper: bool,
    scene: Option<&Bound<'py, PyScene>>,
    random_scene: Option<u64>,
    new_subjects: usize,
    subjects: Option<&Bound<'py, PyAny>>,
    deploy: Option<&Bound<'py, PyAny>>,
    return_model: bool,
) -> PyResult<Bound<'py, PyAny>> {
    // The same configuration as `intent demo` with the same flags.
    let options = ExperimentOptions {
        seed,
        quick,
        paper,
        scene: scene.map(|s| s.get().scene_value()),
        random_scene,
        new_subjects,
        deploy: deploy_arg(deploy)?,
    };
    let mut config = options
        .config()
        .map_err(|e| input_error(format!("experiment: {e}")))?;
    if let Some(list) = subjects.filter(|s| !s.is_none()) {
        config.subjects = subjects_arg(list)?;
    }
    let (json, model) = py.detach(move || -> Outcome<_> {
        experiment::run_experiment(&config, &|_| {})
            .map(|output| (output.summary.to_json(), output.model))
            .map_err(|e| Failure::input(format!("experiment: {e}")))
    })?;
    // The very text `intent demo` writes to summary.json, parsed by Python.
    let summary = py.import("json")?.call_method1("loads", (json,))?;
    if !return_model {
        return Ok(summary);
    }
    let model = Bound::new(py, PyIntentModel::from_model(model))?;
    Ok(PyTuple::new(py, [summary, model.into_any()])?.into_any())
}

fn trial_dict<'py>(
    py: Python<'py>,
    result: &TrialResult,
    posteriors: Vec<f64>,
    n_classes: usize,
) -> PyResult<Bound<'py, PyDict>> {
    let s = &result.trace.samples;
    let d = PyDict::new(py);
    d.set_item("time", array1(py, s.iter().map(|r| r.t).collect()))?;
    d.set_item("position", rows2(py, s.iter().map(|r| r.position))?)?;
    d.set_item("velocity", rows2(py, s.iter().map(|r| r.velocity))?)?;
    d.set_item("reference", rows2(py, s.iter().map(|r| r.reference))?)?;
    d.set_item(
        "label",
        array1(py, s.iter().map(|r| r.label as i64).collect()),
    )?;
    d.set_item(
        "decision",
        array1(
            py,
            s.iter()
                .map(|r| r.decision.map_or(-1, |c| c as i64))
                .collect(),
        ),
    )?;
    d.set_item(
        "segment",
        array1(py, s.iter().map(|r| r.segment as i64).collect()),
    )?;
    d.set_item(
        "progress",
        array1(py, s.iter().map(|r| r.progress).collect()),
    )?;
    if let Some(rows) = posteriors.len().checked_div(n_classes) {
        d.set_item("posteriors", array2(py, posteriors, rows, n_classes)?)?;
    }
    let st = &result.trace.steps;
    let steps = PyDict::new(py);
    steps.set_item("time", array1(py, st.iter().map(|r| r.t).collect()))?;
    steps.set_item("position", rows2(py, st.iter().map(|r| r.position))?)?;
    steps.set_item("velocity", rows2(py, st.iter().map(|r| r.velocity))?)?;
    steps.set_item("force", rows2(py, st.iter().map(|r| r.assistance_force))?)?;
    steps.set_item(
        "operator_force",
        rows2(py, st.iter().map(|r| r.operator_force))?,
    )?;
    steps.set_item(
        "label",
        array1(py, st.iter().map(|r| i64::from(r.label)).collect()),
    )?;
    steps.set_item(
        "assist_label",
        array1(py, st.iter().map(|r| i64::from(r.assist_label)).collect()),
    )?;
    steps.set_item(
        "in_contact",
        array1(py, st.iter().map(|r| r.in_contact).collect()),
    )?;
    d.set_item("steps", steps)?;
    let m = &result.metrics;
    let metrics = PyDict::new(py);
    metrics.set_item("completed", m.completed)?;
    metrics.set_item("execution_time", m.execution_time)?;
    metrics.set_item("path_error", m.path_error)?;
    metrics.set_item("peak_assistance_force", m.peak_assistance_force)?;
    metrics.set_item("rms_assistance_force", m.rms_assistance_force)?;
    metrics.set_item("contacts", m.contacts)?;
    metrics.set_item("contact_steps", m.contact_steps)?;
    metrics.set_item("goal_entries", m.goal_entries)?;
    metrics.set_item("nonfinite_assistance_steps", m.nonfinite_assistance_steps)?;
    metrics.set_item("simulated_time", m.simulated_time)?;
    metrics.set_item("planned_submovements", result.operator.planned)?;
    metrics.set_item("corrective_submovements", result.operator.corrections)?;
    d.set_item("metrics", metrics)?;
    d.set_item("digest", result.trace.digest_hex())?;
    Ok(d)
}
