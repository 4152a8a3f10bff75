//! The simulator (intent-sim): the task scene and one closed-loop trial of
//! the synthetic operator on the simulated device, returned as numpy arrays;
//! the paper's whole experiment, returned as the dict of `summary.json`.

use std::path::PathBuf;
use std::sync::Arc;

use intent_core::Intent;
use intent_sim::assisted::{IntentAssistance, ObserveOnly, RecognitionSample};
use intent_sim::choice::{realised, run_choice_trial, GoalChoice};
use intent_sim::experiment::{self, ExperimentOptions};
use intent_sim::operator::Subject;
use intent_sim::population::Population;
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
    if let Ok(fields) = obj.cast::<PyDict>() {
        return subject_from_fields(fields);
    }
    if let Ok(name) = obj.cast::<PyString>() {
        let name: String = name.extract()?;
        return all
            .into_iter()
            .find(|s| s.name == name)
            .ok_or_else(|| input_error(format!("unknown subject {name:?}; see subjects()")));
    }
    let index: i64 = obj.extract().map_err(|_| {
        input_error(
            "`subject` must be an index 0..3, a name from subjects() or a dict of parameters",
        )
    })?;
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

/// The Python object (dicts, lists, floats) of a value's JSON text
/// (`serde_json::to_string` of it).
fn to_python<'py>(
    py: Python<'py>,
    json: serde_json::Result<String>,
    what: &str,
) -> PyResult<Bound<'py, PyAny>> {
    let json = json.map_err(|e| input_error(format!("{what}: {e}")))?;
    py.import("json")?.call_method1("loads", (json,))
}

/// The JSON text of a Python object, by Python's own encoder
/// (`allow_nan=False`: a NaN is refused here, naming `what`).
fn json_text(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<String> {
    let kwargs = PyDict::new(obj.py());
    kwargs.set_item("allow_nan", false)?;
    obj.py()
        .import("json")?
        .call_method("dumps", (obj,), Some(&kwargs))
        .map_err(|e| input_error(format!("`{what}` must be JSON-able: {e}")))?
        .extract()
}

/// A subject from a dict of parameters: the given fields over
/// [`Subject::base`]'s, validated.
fn subject_from_fields(fields: &Bound<'_, PyDict>) -> PyResult<Subject> {
    let json = json_text(fields.as_any(), "subject")?;
    let given: serde_json::Map<String, serde_json::Value> =
        serde_json::from_str(&json).map_err(|e| input_error(format!("`subject`: {e}")))?;
    let mut merged = match serde_json::to_value(Subject::base("subject")) {
        Ok(serde_json::Value::Object(m)) => m,
        _ => {
            return Err(input_error(
                "`subject`: the base subject does not serialise",
            ))
        }
    };
    for (key, value) in given {
        if !merged.contains_key(&key) {
            return Err(input_error(format!(
                "`subject`: unknown parameter {key:?}; see subject_parameters()"
            )));
        }
        merged.insert(key, value);
    }
    let subject: Subject = serde_json::from_value(serde_json::Value::Object(merged))
        .map_err(|e| input_error(format!("`subject`: {e}")))?;
    subject
        .validate()
        .map_err(|e| input_error(format!("`subject`: {e}")))?;
    Ok(subject)
}

/// A population of new subjects by name (`default`: the documented
/// ranges; `people`: fitted to the mousetrap tuning people) as the dict of
/// its file.
#[pyfunction]
#[pyo3(signature = (name = "default"))]
pub fn population<'py>(py: Python<'py>, name: &str) -> PyResult<Bound<'py, PyAny>> {
    let population = Population::named(name).map_err(|e| input_error(e.to_string()))?;
    to_python(py, serde_json::to_string(&population), "population")
}

/// `n` new subjects drawn from a population (a name or a population
/// dict) with `seed`, as `intent demo --new-subjects n --population ...
/// --seed seed` draws them: a list of subject dicts (`subject_parameters`).
#[pyfunction]
#[pyo3(signature = (population = None, *, seed = 0, n = 20))]
pub fn draw_subjects<'py>(
    py: Python<'py>,
    population: Option<&Bound<'py, PyAny>>,
    seed: u64,
    n: usize,
) -> PyResult<Bound<'py, PyAny>> {
    let population = match population.filter(|p| !p.is_none()) {
        Some(p) => population_arg(p)?,
        None => Population::default(),
    };
    let subjects = population
        .draw(seed, n)
        .map_err(|e| input_error(e.to_string()))?;
    to_python(py, serde_json::to_string(&subjects), "subjects")
}

/// A population by name ([`Population::named`]) or as the dict of its file.
fn population_arg(obj: &Bound<'_, PyAny>) -> PyResult<Population> {
    let population = match obj.extract::<String>() {
        Ok(name) => Population::named(&name),
        Err(_) => Population::from_json_str(&json_text(obj, "population")?),
    };
    population.map_err(|e| input_error(e.to_string()))
}

/// The parameters of a subject (an index, a name or a dict, as
/// `run_trial` takes it; default subject 1) as a dict, SI units.
#[pyfunction]
#[pyo3(signature = (subject = None))]
pub fn subject_parameters<'py>(
    py: Python<'py>,
    subject: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyAny>> {
    let subject = match subject {
        Some(s) if !s.is_none() => subject_arg(s)?,
        _ => Subject::paper_subjects().swap_remove(0),
    };
    to_python(py, serde_json::to_string(&subject), "`subject`")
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
    let choice = scene_choice(&scene, mode, seed)?;
    let task = match &choice {
        Some(c) => Arc::new(realised(&scene, c.goal)),
        None => Arc::clone(&scene),
    };
    let system = system_of(&model, Some(&task))?;
    let n_classes = model.n_classes();
    let (result, recognition) = py.detach(move || -> Outcome<_> {
        let (result, recognition) = model
            .with_views(|views| -> Outcome<(TrialResult, Vec<RecognitionSample>)> {
                let assistance = IntentAssistance::new(views, system, &task)
                    .map_err(|e| Failure::core("assistance", e))?;
                if let Some(choice) = &choice {
                    let mut a = ObserveOnly(assistance);
                    let r = run_choice_trial(&scene, choice, &subject, &mut a, &config, seed)
                        .map_err(trial_error)?;
                    Ok((r, a.0.log))
                } else if mode == Assist::Off {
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
            write_trial_record(path, &task, &result, &recognition, config.sample_every)?;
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
    let d = trial_dict(py, &result, posteriors, n_classes)?;
    if let Some(c) = choice {
        set_choice(&d, &c)?;
    }
    Ok(d)
}

/// A choice trial's goal and change of mind in its result dict.
fn set_choice(d: &Bound<'_, PyDict>, c: &GoalChoice) -> PyResult<()> {
    d.set_item("goal", c.goal)?;
    d.set_item("first_goal", c.first.map(|(k, _)| k))?;
    d.set_item("turn_fraction", c.first.map(|(_, f)| f))
}

/// Writes a trial to `path` as `intent sim --out` does.
fn write_trial_record(
    path: &std::path::Path,
    task: &SimScene,
    result: &TrialResult,
    recognition: &[RecognitionSample],
    sample_every: usize,
) -> Outcome<()> {
    let log = to_log::trial_log(task, &result.trace, Some(recognition), sample_every)
        .map_err(|e| Failure::input(format!("recording the trial: {e}")))?;
    let steps = to_log::task_samples(&result.trace);
    record::write_trial_file_with_task(path, &log, &steps).map_err(|e| match e {
        // Its message already names the file.
        RecordError::Io { .. } => Failure::file(e.to_string()),
        other => Failure::file(format!("{}: {other}", path.display())),
    })
}

/// The operator's choice in a scene of candidate goals (`"order": "any"`),
/// drawn from the trial seed as the experiment draws it; `None` for a
/// fixed order. Such a trial runs unassisted: assistance toward an
/// inferred goal is the experiment's (`intent demo`).
fn scene_choice(scene: &SimScene, mode: Assist, seed: u64) -> PyResult<Option<GoalChoice>> {
    if scene.order.is_fixed() {
        return Ok(None);
    }
    if mode != Assist::Off {
        return Err(input_error(
            "a scene of candidate goals (\"order\": \"any\") runs with assist=\"off\" only",
        ));
    }
    Ok(Some(GoalChoice::draw(scene.targets.len(), seed)))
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
            "`subjects` must be a list of subject indices 0..3, names from subjects() or subject dicts, not a string",
        ));
    }
    let items = obj.try_iter().map_err(|_| {
        input_error("`subjects` must be a list of subject indices 0..3, names from subjects() or subject dicts")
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
        // The dict may hold any JSON-able values.
        json_text(obj, "deploy")?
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
/// `--random-scenes`), `new_subjects` (`--new-subjects`), `population`
/// (`--population`: a name or a population dict), `deploy`
/// (`--set`, overrides of the deployed system's settings by field path).
#[pyfunction]
#[pyo3(signature = (*, seed = 0, quick = false, paper = false, scene = None, random_scene = None, new_subjects = 0, population = None, subjects = None, deploy = None, return_model = false))]
#[allow(clippy::too_many_arguments)]
pub fn run_experiment<'py>(
    py: Python<'py>,
    seed: u64,
    quick: bool,
    paper: bool,
    scene: Option<&Bound<'py, PyScene>>,
    random_scene: Option<u64>,
    new_subjects: usize,
    population: Option<&Bound<'py, PyAny>>,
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
        population: population.map(population_arg).transpose()?,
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
