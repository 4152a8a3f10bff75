//! `LiveSession`: `intent live`'s loop (crate `intent-ros2`) on a thread of
//! its own. The thread never touches Python, so the GIL stays free while
//! the session runs; `stop()` and `wait()` release it while they join.

use std::net::{IpAddr, Ipv4Addr};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;

use intent_ros2::input::{Plane, PoseKind, Units};
use intent_ros2::{Exit, ForceKind, LiveConfig, Report, SessionOptions, Topics};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::errors::{input_error, Failure};
use crate::model::{model_or_builtin, PyIntentModel};
use crate::scene::PyScene;

type Outcome = Result<Report, String>;

/// A running live session (start with `LiveSession(...)`, end with `stop()`).
#[pyclass(module = "intent_assist._intent")]
pub struct LiveSession {
    stop: Arc<AtomicBool>,
    thread: Mutex<Option<JoinHandle<Outcome>>>,
    status: Arc<Mutex<String>>,
}

fn pose_kind(name: &str) -> PyResult<PoseKind> {
    match name {
        "pose" => Ok(PoseKind::PoseStamped),
        "twist" => Ok(PoseKind::TwistStamped),
        "omni-state" => Ok(PoseKind::OmniState),
        other => Err(input_error(format!(
            "pose_msg must be 'pose', 'twist' or 'omni-state', not {other:?}"
        ))),
    }
}

fn force_kind(name: &str) -> PyResult<ForceKind> {
    match name {
        "wrench" => Ok(ForceKind::WrenchStamped),
        "omni-feedback" => Ok(ForceKind::OmniFeedback),
        other => Err(input_error(format!(
            "force_msg must be 'wrench' or 'omni-feedback', not {other:?}"
        ))),
    }
}

fn units(name: Option<&str>) -> PyResult<Option<Units>> {
    match name {
        None => Ok(None),
        Some("m") => Ok(Some(Units::Metres)),
        Some("mm") => Ok(Some(Units::Millimetres)),
        Some(other) => Err(input_error(format!(
            "units must be 'm' or 'mm', not {other:?}"
        ))),
    }
}

fn plane(name: &str) -> PyResult<Plane> {
    match name {
        "xy" => Ok(Plane::Xy),
        "xz" => Ok(Plane::Xz),
        "yz" => Ok(Plane::Yz),
        other => Err(input_error(format!(
            "plane must be 'xy', 'xz' or 'yz', not {other:?}"
        ))),
    }
}

fn report_dict<'py>(py: Python<'py>, r: &Report) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("poses", r.poses)?;
    d.set_item("used", r.used)?;
    d.set_item("ignored", r.ignored)?;
    d.set_item("ahead", r.ahead)?;
    d.set_item("restarts", r.restarts)?;
    d.set_item("forces", r.forces)?;
    d.set_item("samples", r.samples)?;
    d.set_item("latency_p50_us", r.latency.p50_us)?;
    d.set_item("latency_p99_us", r.latency.p99_us)?;
    d.set_item("latency_max_us", r.latency.max_us)?;
    d.set_item("recorded", r.recorded)?;
    d.set_item(
        "exit",
        match &r.exit {
            Exit::Stopped => "stopped".to_string(),
            Exit::BadMessage(why) => format!("bad message: {why}"),
        },
    )?;
    Ok(d)
}

#[pymethods]
impl LiveSession {
    /// Starts the session on its own thread (see intent_assist.live).
    #[new]
    #[pyo3(signature = (model=None, scene=None, *, pose_topic="/phantom/pose",
        pose_msg="pose", force_topic="/phantom/force_feedback",
        force_msg="omni-feedback", decision_topic="/intent/decision",
        posterior_topic="/intent/posterior", unknown_topic=None, goal_topic=None, units=None, plane="xy", domain=None,
        networks=None, max_pose_age=0.05, match_timeout=60.0, record=None, max_force=None,
        enable=None, button_topic="/phantom/button", device=None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        model: Option<&Bound<'_, PyIntentModel>>,
        scene: Option<&Bound<'_, PyScene>>,
        pose_topic: &str,
        pose_msg: &str,
        force_topic: &str,
        force_msg: &str,
        decision_topic: &str,
        posterior_topic: &str,
        unknown_topic: Option<&str>,
        goal_topic: Option<&str>,
        units: Option<&str>,
        plane: &str,
        domain: Option<u16>,
        networks: Option<Vec<IpAddr>>,
        max_pose_age: f64,
        match_timeout: f64,
        record: Option<PathBuf>,
        max_force: Option<f64>,
        enable: Option<&str>,
        button_topic: &str,
        device: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let device = crate::servo::device_arg(device)?;
        let enable = enable_topic(enable, button_topic)?;
        check_limits(max_force, max_pose_age, match_timeout)?;
        let domain =
            intent_ros2::node::domain_id(domain, std::env::var("ROS_DOMAIN_ID").ok().as_deref())
                .map_err(input_error)?;
        let kind = pose_kind(pose_msg)?;
        let mut nets = vec![IpAddr::V4(Ipv4Addr::LOCALHOST)];
        nets.extend(networks.unwrap_or_default());
        let options = SessionOptions {
            topics: Topics {
                pose: pose_topic.to_string(),
                pose_kind: kind,
                force: force_topic.to_string(),
                force_kind: force_kind(force_msg)?,
                decision: decision_topic.to_string(),
                posterior: posterior_topic.to_string(),
                unknown: unknown_topic
                    .unwrap_or(intent_ros2::node::UNKNOWN_TOPIC)
                    .to_string(),
                goal: goal_topic
                    .unwrap_or(intent_ros2::node::GOAL_TOPIC)
                    .to_string(),
                enable,
                domain,
                networks: nets,
            },
            frame: intent_ros2::session::frame_for(kind, self::units(units)?, self::plane(plane)?),
            config: LiveConfig {
                max_age_s: max_pose_age,
                max_force,
                device,
                ..LiveConfig::default()
            },
            match_timeout_s: match_timeout,
        };
        let model = model_or_builtin(model).map_err(PyErr::from)?;
        let scene = scene.map(|s| s.get().scene_value());
        let recording = intent::live_record::recording(record.as_deref(), scene.as_ref())
            .map_err(|e| PyErr::from(Failure::input(e.to_string())))?;
        Self::start(model, scene, options, recording)
    }

    /// What the session is doing ("waiting for ...", "matched; running").
    #[getter]
    fn status(&self) -> String {
        self.status.lock().map(|s| s.clone()).unwrap_or_default()
    }

    /// Whether the session thread is still running.
    #[getter]
    fn running(&self) -> bool {
        self.thread
            .lock()
            .ok()
            .and_then(|g| g.as_ref().map(|t| !t.is_finished()))
            .unwrap_or(false)
    }

    /// Stops the session (final zero force) and returns its report.
    fn stop<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        self.stop.store(true, Ordering::Relaxed);
        self.wait(py)
    }

    /// Waits for the session to end (a bad message, or `stop()` from another
    /// thread) and returns its report.
    fn wait<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let handle = self.thread.lock().ok().and_then(|mut g| g.take());
        let Some(handle) = handle else {
            return Err(input_error("the session has already been stopped"));
        };
        let outcome = py.detach(|| handle.join());
        match outcome {
            Ok(Ok(report)) => report_dict(py, &report),
            Ok(Err(e)) => Err(PyErr::from(Failure::input(e))),
            Err(_) => Err(PyErr::from(Failure::input("the session thread panicked"))),
        }
    }
}

impl Drop for LiveSession {
    /// A session dropped without `stop()` still ends with its final zero
    /// force before the object is gone: stop, then join (the thread never
    /// touches Python, so joining with the GIL held cannot deadlock).
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(handle) = self.thread.get_mut().ok().and_then(Option::take) {
            let _ = handle.join();
        }
    }
}

impl LiveSession {
    /// Starts the session thread.
    fn start(
        model: Arc<intent_sim::model::IntentModel>,
        scene: Option<intent_sim::scene::Scene>,
        options: SessionOptions,
        recording: Option<Box<dyn intent_ros2::Recording>>,
    ) -> PyResult<Self> {
        let stop = Arc::new(AtomicBool::new(false));
        let status = Arc::new(Mutex::new(String::from("starting")));
        let (flag, said) = (Arc::clone(&stop), Arc::clone(&status));
        let thread = std::thread::Builder::new()
            .name("intent-live".into())
            .spawn(move || {
                let mut tell = |s: &str| {
                    if let Ok(mut g) = said.lock() {
                        *g = s.to_string();
                    }
                };
                intent_ros2::run(
                    &model,
                    scene.as_ref(),
                    &options,
                    recording,
                    &flag,
                    &mut tell,
                )
                .map_err(|e| e.to_string())
            })
            .map_err(|e| PyErr::from(Failure::input(format!("cannot start the thread: {e}"))))?;
        Ok(Self {
            stop,
            thread: Mutex::new(Some(thread)),
            status,
        })
    }
}

/// The button topic of the enable input (`None`: no enable source).
fn enable_topic(enable: Option<&str>, button_topic: &str) -> PyResult<Option<String>> {
    match enable {
        None | Some("none") => Ok(None),
        Some("button") => Ok(Some(button_topic.to_string())),
        Some(other) => Err(input_error(format!(
            "enable must be None, 'none' or 'button', not {other:?}"
        ))),
    }
}

/// The operator's cap (N), the oldest pose accepted and the wait for the
/// driver (s) must be usable.
fn check_limits(max_force: Option<f64>, max_pose_age: f64, match_timeout: f64) -> PyResult<()> {
    if max_force.is_some_and(|f| !(f.is_finite() && f >= 0.0)) {
        return Err(input_error(
            "max_force must be a finite number of newtons >= 0",
        ));
    }
    if max_pose_age.is_nan()
        || max_pose_age <= 0.0
        || !(match_timeout.is_finite() && match_timeout >= 0.0)
    {
        return Err(input_error(
            "max_pose_age must be positive and match_timeout finite and >= 0 (seconds)",
        ));
    }
    Ok(())
}
