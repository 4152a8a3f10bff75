//! `ServoLoop`: the deployed system's one servo loop with its safety layer
//! (`intent_system::device::DeviceLoop`, what the C ABI's
//! `intent_servo_step` is), for a device driven from Python or a recorded
//! stream stepped at its own stamps.

use std::sync::Arc;

use intent_core::Vec2;
use intent_sim::model::IntentModel as SimModel;
use intent_system::device::{DeviceLoop, Enable};
use intent_system::heading::DEFAULT_HEADING_WINDOW_S;
use intent_system::rating::{DeviceRating, DEFAULT_DEVICE};
use intent_system::servo::{ServoError, ServoSample};
use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::{array1, array2, floats, i64_array};
use crate::errors::{input_error, Failure, Outcome};
use crate::model::{model_error, model_or_builtin, system_of, PyIntentModel};
use crate::scene::PyScene;

/// Status of a step: 0 ran, 1 rejected (NaN or infinite values), 2
/// rejected (a stamp not after the previous one).
const STATUS_OK: i8 = 0;
const STATUS_NON_FINITE: i8 = 1;
const STATUS_TIME: i8 = 2;

/// The servo loop and its safety layer of a model's deployed system.
#[pyclass(module = "intent_assist")]
pub struct ServoLoop {
    model: Arc<SimModel>,
    device: DeviceLoop,
}

fn enable_arg(value: Option<&str>) -> PyResult<Enable> {
    match value {
        None | Some("none") => Ok(Enable::None),
        Some("held") => Ok(Enable::Held),
        Some("released") => Ok(Enable::Released),
        Some(other) => Err(input_error(format!(
            "enable must be None, 'none', 'held' or 'released', not {other:?}"
        ))),
    }
}

fn max_force_arg(value: Option<f64>) -> PyResult<Option<f64>> {
    match value {
        Some(f) if f.is_nan() || f < 0.0 => Err(input_error(
            "max_force must be a number of newtons >= 0 (None: the model's limit)",
        )),
        Some(f) if f.is_infinite() => Ok(None),
        other => Ok(other),
    }
}

/// `device`: None or "touch" (the default: the Touch's rating), "none"
/// (no device clamp) or (peak N, continuous N).
pub(crate) fn device_arg(device: Option<&Bound<'_, PyAny>>) -> PyResult<Option<DeviceRating>> {
    const EXPECTED: &str =
        "device must be None or 'touch' (the default), 'none' or (peak N, continuous N)";
    let Some(device) = device.filter(|d| !d.is_none()) else {
        return Ok(DEFAULT_DEVICE);
    };
    if let Ok(name) = device.extract::<String>() {
        return match name.as_str() {
            "touch" => Ok(Some(DeviceRating::TOUCH)),
            "none" => Ok(None),
            other => Err(input_error(format!("{EXPECTED}, not {other:?}"))),
        };
    }
    let (peak, continuous): (f64, f64) = device.extract().map_err(|_| input_error(EXPECTED))?;
    let rating = DeviceRating {
        peak_force_n: peak,
        continuous_force_n: continuous,
        ..DeviceRating::TOUCH
    };
    if !rating.is_valid() {
        return Err(input_error(format!(
            "device rating ({peak}, {continuous}) N: needs 0 < continuous <= peak < inf"
        )));
    }
    Ok(Some(rating))
}

fn status_of(step: &Result<intent_system::servo::ServoStep, ServoError>) -> i8 {
    match step {
        Ok(_) => STATUS_OK,
        Err(ServoError::NonFinite) => STATUS_NON_FINITE,
        Err(ServoError::Time) => STATUS_TIME,
    }
}

/// What `run` steps give: forces (x, y per step), labels (-1 when
/// rejected), recognised flags and statuses.
#[derive(Default)]
struct Steps {
    forces: Vec<f64>,
    labels: Vec<i64>,
    recognised: Vec<bool>,
    status: Vec<i8>,
}

impl ServoLoop {
    /// Steps `samples` (enable per sample) with the views built once:
    /// forces (x, y per step), labels (-1 when rejected), recognised flags
    /// and statuses.
    fn run_samples(&mut self, samples: &[ServoSample], enable: &[Enable]) -> Outcome<Steps> {
        let mut steps = Steps::default();
        let device = &mut self.device;
        self.model
            .with_views(|views| {
                for (sample, &e) in samples.iter().zip(enable) {
                    let out = device.step(views, sample, e);
                    steps.forces.extend([out.force.x, out.force.y]);
                    steps
                        .labels
                        .push(out.step.as_ref().map_or(-1, |s| s.label as i64));
                    steps
                        .recognised
                        .push(out.step.as_ref().is_ok_and(|s| s.recognised));
                    steps.status.push(status_of(&out.step));
                }
            })
            .map_err(|e| model_error(e, false))?;
        Ok(steps)
    }
}

#[pymethods]
impl ServoLoop {
    /// The servo loop of `model`'s deployed system (default: the built-in
    /// model) in `scene` (default: none, the heading reference), with the
    /// operator's force cap `max_force` (N; it only lowers the model's
    /// limit) and the device's force rating `device` (None or "touch", the
    /// default: 3.3 N peak falling toward 0.88 N continuous under sustained
    /// force; "none": no device clamp, an ideal device as the simulator's;
    /// or (peak N, continuous N)).
    #[new]
    #[pyo3(signature = (model = None, scene = None, *, max_force = None, device = None))]
    fn new(
        model: Option<&Bound<'_, PyIntentModel>>,
        scene: Option<&Bound<'_, PyScene>>,
        max_force: Option<f64>,
        device: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let device_rating = device_arg(device)?;
        let model = model_or_builtin(model)?;
        let scene = scene.map(|s| s.get().scene_value());
        let system = system_of(&model, scene.as_ref())?;
        let mut device = DeviceLoop::new(system, scene.as_ref(), DEFAULT_HEADING_WINDOW_S)
            .map_err(|e| PyErr::from(Failure::core("servo loop", e)))?;
        device.set_max_force(max_force_arg(max_force)?);
        device.set_device(device_rating);
        Ok(Self { model, device })
    }

    /// Steps the loop at every row: `times_ns` (int, strictly increasing,
    /// any epoch), `positions` (m, (n, 2)), optionally `velocities` (m/s,
    /// (n, 2); default: estimated from the positions) and `enable` (one of
    /// None, "none", "held", "released" for every row). Returns a dict of
    /// arrays: ``force`` (N, (n, 2): what the device gets), ``label`` (the
    /// class the arbiter acted on, -1 for a rejected row), ``recognised``
    /// (a recognition sample was taken), ``status`` (0 ran, 1 rejected as
    /// non-finite, 2 rejected as not after the previous stamp). The GIL is
    /// released while it runs.
    #[pyo3(signature = (times_ns, positions, velocities = None, enable = None))]
    fn run<'py>(
        &mut self,
        py: Python<'py>,
        times_ns: &Bound<'py, PyAny>,
        positions: &Bound<'py, PyAny>,
        velocities: Option<&Bound<'py, PyAny>>,
        enable: Option<&str>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let times = i64_array(times_ns, "times_ns")?;
        let times = times
            .as_slice()
            .map_err(|_| input_error("`times_ns` is not contiguous"))?;
        let n = times.len();
        let p = floats(positions, "positions")?;
        p.require(&[Some(n), Some(2)], &format!("({n}, 2) like times_ns"))?;
        let p = p.view()?.to_f64_lenient().into_owned();
        let v = match velocities {
            Some(v) => {
                let v = floats(v, "velocities")?;
                v.require(&[Some(n), Some(2)], &format!("({n}, 2) like times_ns"))?;
                Some(v.view()?.to_f64_lenient().into_owned())
            }
            None => None,
        };
        let samples: Vec<ServoSample> = (0..n)
            .map(|k| ServoSample {
                time_ns: times[k],
                position: Vec2::new(p[2 * k], p[2 * k + 1]),
                velocity: v.as_ref().map(|v| Vec2::new(v[2 * k], v[2 * k + 1])),
            })
            .collect();
        let enable = vec![enable_arg(enable)?; n];
        let steps = py.detach(|| self.run_samples(&samples, &enable))?;
        let out = PyDict::new(py);
        let f: Bound<'py, PyArray2<f64>> = array2(py, steps.forces, n, 2)?;
        out.set_item("force", f)?;
        out.set_item("label", array1(py, steps.labels))?;
        let r: Bound<'py, PyArray1<bool>> = array1(py, steps.recognised);
        out.set_item("recognised", r)?;
        out.set_item("status", array1(py, steps.status))?;
        Ok(out)
    }

    /// One step: time (ns), position (m, 2 values), optionally velocity
    /// (m/s) and enable; returns (force (fx, fy) in N, status as in `run`).
    #[pyo3(signature = (time_ns, position, velocity = None, enable = None))]
    fn step(
        &mut self,
        time_ns: i64,
        position: &Bound<'_, PyAny>,
        velocity: Option<&Bound<'_, PyAny>>,
        enable: Option<&str>,
    ) -> PyResult<((f64, f64), i8)> {
        let p = lenient_pair(position, "position")?;
        let v = velocity.map(|v| lenient_pair(v, "velocity")).transpose()?;
        let sample = ServoSample {
            time_ns,
            position: Vec2::new(p[0], p[1]),
            velocity: v.map(|v| Vec2::new(v[0], v[1])),
        };
        let steps = self.run_samples(&[sample], &[enable_arg(enable)?])?;
        match (steps.forces.as_slice(), steps.status.first()) {
            (&[fx, fy], Some(&status)) => Ok(((fx, fy), status)),
            _ => Err(input_error("the step gave no force")),
        }
    }

    /// Sets the operator's force cap, N (None or inf: the model's limit).
    #[pyo3(signature = (max_force))]
    fn set_max_force(&mut self, max_force: Option<f64>) -> PyResult<()> {
        self.device.set_max_force(max_force_arg(max_force)?);
        Ok(())
    }

    /// Back to the state after construction (the cap kept).
    fn reset(&mut self) {
        self.device.reset();
    }

    /// The latest decision's class name (None before the first; "unknown"
    /// past the model's classes).
    #[getter]
    fn decision(&self) -> Option<String> {
        self.device.servo().decided().map(|d| {
            self.model
                .classes
                .get(d)
                .cloned()
                .unwrap_or_else(|| intent_system::unknown::UNKNOWN_NAME.to_string())
        })
    }

    /// The goal the arbiter acts for (index into the scene's goals; None
    /// without a scene or before the first step).
    #[getter]
    fn pending_goal(&self) -> Option<usize> {
        self.device.servo().pending()
    }

    /// In a scene of candidate goals (`"order": "any"`): P(goal | motion
    /// so far) per target, in the scene's order (None otherwise).
    #[getter]
    fn goal_posterior<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray1<f64>>> {
        let (posterior, _) = self.device.servo().goals()?;
        Some(array1(py, posterior.to_vec()))
    }

    /// In a scene of candidate goals: the weight of each target's fixture
    /// and field in the force (the model's `goals.arbitration` and
    /// `goals.confidence_threshold`; None otherwise).
    #[getter]
    fn goal_weights<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray1<f64>>> {
        let (_, weights) = self.device.servo().goals()?;
        Some(array1(py, weights.to_vec()))
    }

    /// Posteriors of the latest scored window, in model class order.
    #[getter]
    fn posteriors<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        array1(py, self.device.servo().recognizer().posteriors().to_vec())
    }

    fn __repr__(&self) -> String {
        format!(
            "ServoLoop(classes={:?}, pending_goal={:?})",
            self.model.classes,
            self.device.servo().pending()
        )
    }
}

/// Two values (NaN and infinity allowed: the loop rejects them itself).
fn lenient_pair(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<[f64; 2]> {
    let a = floats(obj, name)?;
    a.require(&[Some(2)], "(2,)")?;
    let v = a.view()?.to_f64_lenient();
    Ok([v[0], v[1]])
}
