//! The assistance laws (paper §4, eq. 11–13) vectorised over arrays of
//! states, and the stateful `Arbiter` over sequences of servo ticks.

use intent_core::assist::{
    self, ActiveLaw, Arbiter as CoreArbiter, ArbiterConfig, ArbiterOutput, ContextPrior,
    EffectorState, FieldParams, Intent, Scene, Sphere,
};
use intent_core::{Vec2, Vec3, Vector};
use numpy::PyUntypedArrayMethods;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyString};

use crate::arbiter_settings::config_dict;
use crate::convert::{array1, array2, floats, i64_array, small_f64, FloatView};
use crate::errors::{input_error, Failure, Outcome};

// The Python signatures spell the core's defaults as literals (so that
// `inspect.signature` and the stubs show numbers); these keep them equal.
const _: () = {
    assert!(assist::DEFAULT_FIXTURE_STIFFNESS == 500.0);
    assert!(assist::DEFAULT_FIELD_STIFFNESS == 20.0);
    assert!(assist::DEFAULT_TARGET_FIELD_MARGIN == 0.012);
    assert!(assist::DEFAULT_OBSTACLE_FIELD_MARGIN == 0.015);
    assert!(assist::DEFAULT_CORE_RADIUS == 0.002);
    assert!(assist::DEFAULT_BLEND_TIME == 0.05);
    assert!(assist::DEFAULT_FORCE_LIMIT == 3.3);
};

/// Names of [`ActiveLaw`] codes, in code order.
pub const ACTIVE_LAWS: [&str; 7] = [
    "none",
    "path_fixture",
    "fixture_suspended",
    "target_field",
    "obstacle_field",
    "damping",
    "custom",
];

/// (code, index) of an active law; index −1 when it has none.
fn active_code(active: ActiveLaw) -> (i8, i64) {
    match active {
        ActiveLaw::None => (0, -1),
        ActiveLaw::PathFixture => (1, -1),
        ActiveLaw::FixtureSuspended { obstacle } => (2, obstacle as i64),
        ActiveLaw::TargetField { index } => (3, index as i64),
        ActiveLaw::ObstacleField { index } => (4, index as i64),
        ActiveLaw::Damping => (5, -1),
        ActiveLaw::Custom { id } => (6, i64::from(id)),
    }
}

/// Vectors read from and written to rows of f64.
trait Row: Vector + Send {
    fn from_row(row: &[f64]) -> Self;
    fn write_row(self, out: &mut Vec<f64>) {
        out.extend_from_slice(&self.to_array3()[..Self::DIM]);
    }
}

impl Row for Vec2 {
    fn from_row(row: &[f64]) -> Self {
        Vec2::new(row[0], row[1])
    }
}

impl Row for Vec3 {
    fn from_row(row: &[f64]) -> Self {
        Vec3::new(row[0], row[1], row[2])
    }
}

/// An array of points: shape (d,) or (n, d) with d = 2 or 3.
struct Points<'py> {
    array: crate::convert::Floats<'py>,
    dim: usize,
    rows: usize,
    single: bool,
}

fn points<'py>(obj: &Bound<'py, PyAny>, name: &str, dim: Option<usize>) -> PyResult<Points<'py>> {
    let array = floats(obj, name)?;
    let shape = array.shape().to_vec();
    let (rows, d, single) = match shape.as_slice() {
        [d] => (1, *d, true),
        [n, d] => (*n, *d, false),
        _ => (0, 0, false),
    };
    let fits = match dim {
        Some(want) => d == want && !shape.is_empty() && shape.len() <= 2,
        None => (d == 2 || d == 3) && shape.len() <= 2 && !shape.is_empty(),
    };
    if !fits {
        let spelled = match dim {
            Some(want) => format!("({want},) or (n, {want})"),
            None => "(2,), (n, 2), (3,) or (n, 3)".to_owned(),
        };
        return Err(input_error(format!(
            "`{name}` must have shape {spelled}, got {}",
            crate::convert::show_shape(&shape)
        )));
    }
    Ok(Points {
        array,
        dim: d,
        rows,
        single,
    })
}

/// Returns `values` (rows × dim) shaped like the input points.
fn shaped<'py>(py: Python<'py>, values: Vec<f64>, p: &Points<'_>) -> PyResult<Bound<'py, PyAny>> {
    if p.single {
        Ok(array1(py, values).into_any())
    } else {
        Ok(array2(py, values, p.rows, p.dim)?.into_any())
    }
}

/// Applies `law` to every row of `data` (checked finite first).
fn per_row<V: Row>(
    data: FloatView<'_>,
    name: &str,
    shape: &[usize],
    law: impl Fn(V) -> Result<V, intent_core::Error>,
) -> Outcome<Vec<f64>> {
    let values = data.to_f64(name, shape)?;
    let mut out = Vec::with_capacity(values.len());
    for row in values.chunks_exact(V::DIM) {
        law(V::from_row(row))
            .map_err(|e| Failure::core(name, e))?
            .write_row(&mut out);
    }
    Ok(out)
}

fn single_point<V: Row>(values: &[f64], name: &str, dim: usize) -> PyResult<V> {
    if values.len() != dim {
        return Err(input_error(format!("`{name}` must have {dim} components")));
    }
    Ok(V::from_row(values))
}

/// The path fixture force k_o·(c − p) toward the closest path point (eq. 11).
#[pyfunction]
#[pyo3(signature = (positions, path, stiffness = 500.0))]
pub fn path_fixture_force<'py>(
    py: Python<'py>,
    positions: &Bound<'py, PyAny>,
    path: &Bound<'py, PyAny>,
    stiffness: f64,
) -> PyResult<Bound<'py, PyAny>> {
    let p = points(positions, "positions", None)?;
    let dim = p.dim;
    let (path, _) = small_f64(
        path,
        "path",
        &[None, Some(dim)],
        &format!("(n_vertices, {dim})"),
    )?;
    let view = p.array.view()?;
    let shape = p.array.shape().to_vec();
    let out = py.detach(|| -> Outcome<Vec<f64>> {
        if dim == 2 {
            let path: Vec<Vec2> = path.chunks_exact(2).map(Vec2::from_row).collect();
            per_row(view, "positions", &shape, |x: Vec2| {
                assist::path_fixture_force(x, &path, stiffness)
            })
        } else {
            let path: Vec<Vec3> = path.chunks_exact(3).map(Vec3::from_row).collect();
            per_row(view, "positions", &shape, |x: Vec3| {
                assist::path_fixture_force(x, &path, stiffness)
            })
        }
    })?;
    shaped(py, out, &p)
}

fn field<'py>(
    py: Python<'py>,
    positions: &Bound<'py, PyAny>,
    centre: &Bound<'py, PyAny>,
    radius: f64,
    stiffness: f64,
    core_radius: f64,
    repulsive: bool,
) -> PyResult<Bound<'py, PyAny>> {
    let p = points(positions, "positions", None)?;
    let dim = p.dim;
    let (c, _) = small_f64(centre, "centre", &[Some(dim)], &format!("({dim},)"))?;
    let view = p.array.view()?;
    let shape = p.array.shape().to_vec();
    let law = if repulsive {
        assist::repulsive_field::<Vec3>
    } else {
        assist::attractive_field::<Vec3>
    };
    let law2 = if repulsive {
        assist::repulsive_field::<Vec2>
    } else {
        assist::attractive_field::<Vec2>
    };
    let out = py.detach(|| -> Outcome<Vec<f64>> {
        if dim == 2 {
            let centre: Vec2 = single_point(&c, "centre", 2)
                .map_err(|_| Failure::input("`centre` must have 2 components"))?;
            per_row(view, "positions", &shape, |x: Vec2| {
                law2(x, centre, radius, stiffness, core_radius)
            })
        } else {
            let centre: Vec3 = single_point(&c, "centre", 3)
                .map_err(|_| Failure::input("`centre` must have 3 components"))?;
            per_row(view, "positions", &shape, |x: Vec3| {
                law(x, centre, radius, stiffness, core_radius)
            })
        }
    })?;
    shaped(py, out, &p)
}

/// The attractive field of eq. 12 (toward `centre` within `radius`).
#[pyfunction]
#[pyo3(signature = (positions, centre, radius, stiffness = 20.0, core_radius = 0.002))]
pub fn attractive_field<'py>(
    py: Python<'py>,
    positions: &Bound<'py, PyAny>,
    centre: &Bound<'py, PyAny>,
    radius: f64,
    stiffness: f64,
    core_radius: f64,
) -> PyResult<Bound<'py, PyAny>> {
    field(py, positions, centre, radius, stiffness, core_radius, false)
}

/// The repulsive field of eq. 13 (away from `centre` within `radius`).
#[pyfunction]
#[pyo3(signature = (positions, centre, radius, stiffness = 20.0, core_radius = 0.002))]
pub fn repulsive_field<'py>(
    py: Python<'py>,
    positions: &Bound<'py, PyAny>,
    centre: &Bound<'py, PyAny>,
    radius: f64,
    stiffness: f64,
    core_radius: f64,
) -> PyResult<Bound<'py, PyAny>> {
    field(py, positions, centre, radius, stiffness, core_radius, true)
}

/// Viscous damping −b·v.
#[pyfunction]
pub fn damping_force<'py>(
    py: Python<'py>,
    velocities: &Bound<'py, PyAny>,
    coefficient: f64,
) -> PyResult<Bound<'py, PyAny>> {
    let p = points(velocities, "velocities", None)?;
    let view = p.array.view()?;
    let shape = p.array.shape().to_vec();
    let dim = p.dim;
    let out = py.detach(|| -> Outcome<Vec<f64>> {
        if dim == 2 {
            per_row(view, "velocities", &shape, |v: Vec2| {
                assist::damping_force(v, coefficient)
            })
        } else {
            per_row(view, "velocities", &shape, |v: Vec3| {
                assist::damping_force(v, coefficient)
            })
        }
    })?;
    shaped(py, out, &p)
}

/// Reads an (n, 3) array of spheres [x, y, radius].
fn spheres(obj: Option<&Bound<'_, PyAny>>, name: &str) -> PyResult<Vec<Sphere<Vec2>>> {
    let Some(obj) = obj.filter(|o| !o.is_none()) else {
        return Ok(Vec::new());
    };
    let (values, _) = small_f64(obj, name, &[None, Some(3)], "(n, 3) as [x, y, radius]")?;
    let spheres: Vec<Sphere<Vec2>> = values
        .chunks_exact(3)
        .map(|r| Sphere::new(Vec2::new(r[0], r[1]), r[2]))
        .collect();
    if let Some(i) = spheres.iter().position(|s| s.radius < 0.0) {
        return Err(input_error(format!(
            "`{name}` row {i} has a negative radius"
        )));
    }
    Ok(spheres)
}

fn path_arg(obj: Option<&Bound<'_, PyAny>>) -> PyResult<Vec<Vec2>> {
    let Some(obj) = obj.filter(|o| !o.is_none()) else {
        return Ok(Vec::new());
    };
    let (values, _) = small_f64(obj, "path", &[None, Some(2)], "(n_vertices, 2)")?;
    Ok(values.chunks_exact(2).map(Vec2::from_row).collect())
}

/// An intent from None, an index 0..=3 (−1 = None) or a class name.
fn parse_intent(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<Option<Intent>> {
    if obj.is_none() {
        return Ok(None);
    }
    if let Ok(s) = obj.cast::<PyString>() {
        let s: String = s.extract()?;
        let s = s.as_str();
        return Intent::from_name(s).map(Some).ok_or_else(|| {
            input_error(format!(
                "`{name}` must be one of \"following\", \"aligning\", \"avoiding\", \"stopping\" or None, got {s:?}"
            ))
        });
    }
    let index: i64 = obj.extract().map_err(|_| {
        input_error(format!(
            "`{name}` must be None, a class name or an index 0..3 (-1 = none)"
        ))
    })?;
    intent_from_index(index, name).map_err(Into::into)
}

fn intent_from_index(index: i64, name: &str) -> Outcome<Option<Intent>> {
    if index == -1 {
        return Ok(None);
    }
    usize::try_from(index)
        .ok()
        .and_then(Intent::from_index)
        .map(Some)
        .ok_or_else(|| {
            Failure::input(format!(
                "`{name}` holds {index}, not an intent index (0..3, or -1 for none)"
            ))
        })
}

/// The arbiter: decided intent → law → one safe force per tick.
#[pyclass(module = "intent_assist")]
pub struct Arbiter {
    arbiter: CoreArbiter<Vec2>,
}

#[pymethods]
impl Arbiter {
    /// An arbiter with the given settings (SI units), starting from zero force.
    #[new]
    #[pyo3(signature = (*, fixture_stiffness = 500.0,
        target_stiffness = 20.0,
        target_margin = 0.012,
        obstacle_stiffness = 20.0,
        obstacle_margin = 0.015,
        target_core_radius = 0.002,
        obstacle_core_radius = 0.002,
        stopping_damping = 0.0, damping = 0.0,
        blend_time = 0.05,
        force_limit = 3.3,
        rate_limit = None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        fixture_stiffness: f64,
        target_stiffness: f64,
        target_margin: f64,
        obstacle_stiffness: f64,
        obstacle_margin: f64,
        target_core_radius: f64,
        obstacle_core_radius: f64,
        stopping_damping: f64,
        damping: f64,
        blend_time: f64,
        force_limit: f64,
        rate_limit: Option<f64>,
    ) -> PyResult<Self> {
        let config = ArbiterConfig {
            fixture_stiffness,
            target_field: FieldParams {
                stiffness: target_stiffness,
                margin: target_margin,
                core_radius: target_core_radius,
            },
            obstacle_field: FieldParams {
                stiffness: obstacle_stiffness,
                margin: obstacle_margin,
                core_radius: obstacle_core_radius,
            },
            stopping_damping,
            damping,
            blend_time,
            force_limit,
            rate_limit,
        };
        Ok(Self {
            arbiter: CoreArbiter::new(config).map_err(|e| Failure::core("Arbiter", e))?,
        })
    }

    /// The paper's assistance: the default laws switched instantly.
    #[staticmethod]
    fn paper() -> PyResult<Self> {
        Ok(Self {
            arbiter: CoreArbiter::new(ArbiterConfig::paper())
                .map_err(|e| Failure::core("Arbiter", e))?,
        })
    }

    /// An arbiter with the assistance settings of `model`'s deployed system
    /// (its `assistance` section), as `System::from_model` builds it for
    /// `scene` (default: no scene; the settings do not depend on it).
    #[staticmethod]
    #[pyo3(signature = (model, scene = None))]
    fn from_model(
        model: &Bound<'_, crate::model::PyIntentModel>,
        scene: Option<&Bound<'_, crate::scene::PyScene>>,
    ) -> PyResult<Self> {
        let scene = scene.map(|s| s.get().scene_value());
        let system = crate::model::system_of(&model.get().model, scene.as_ref())?;
        Ok(Self {
            arbiter: CoreArbiter::new(system.arbiter)
                .map_err(|e| Failure::core("Arbiter.from_model", e))?,
        })
    }

    /// The settings as a dict.
    #[getter]
    fn config<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        config_dict(py, self.arbiter.config())
    }

    /// Force of the last tick, N, shape (2,).
    #[getter]
    fn force<'py>(&self, py: Python<'py>) -> Bound<'py, numpy::PyArray1<f64>> {
        let f = self.arbiter.force();
        array1(py, vec![f.x, f.y])
    }

    /// Scene-context log-prior offsets for the recogniser
    /// (`Recognizer.set_context`), one per intent in index order: aligning
    /// only within this arbiter's target field of `targets`, avoiding only
    /// within its obstacle field of `obstacles` (intent_core's ContextPrior).
    #[pyo3(signature = (position, targets = None, obstacles = None, *, lead = 0.0, edge = 0.002, outside = 1e-6))]
    #[allow(clippy::too_many_arguments)]
    fn context_offsets<'py>(
        &self,
        py: Python<'py>,
        position: &Bound<'py, PyAny>,
        targets: Option<&Bound<'py, PyAny>>,
        obstacles: Option<&Bound<'py, PyAny>>,
        lead: f64,
        edge: f64,
        outside: f64,
    ) -> PyResult<Bound<'py, numpy::PyArray1<f64>>> {
        let (p, _) = small_f64(position, "position", &[Some(2)], "(2,)")?;
        let (targets, obstacles) = (
            spheres(targets, "targets")?,
            spheres(obstacles, "obstacles")?,
        );
        let scene = Scene::new(&[], &targets, &obstacles);
        let prior = ContextPrior {
            lead,
            edge,
            outside,
        };
        let mut offsets = [0.0; Intent::COUNT];
        prior
            .log_offsets(
                Vec2::from_row(&p),
                &scene,
                self.arbiter.config(),
                &mut offsets,
            )
            .map_err(|e| Failure::core("context_offsets", e))?;
        Ok(array1(py, offsets.to_vec()))
    }

    /// Back to zero force; the next force ramps in.
    fn reset(&mut self) {
        self.arbiter.reset();
    }

    /// The scene passed to `update` changed (a new path segment or target):
    /// blend from the present force over `blend_time`, as on a switch of law.
    fn restart_blend(&mut self) {
        self.arbiter.restart_blend();
    }

    /// One servo tick; returns the force and what produced it.
    #[pyo3(signature = (intent, position, velocity, dt, *, path = None, targets = None, obstacles = None))]
    #[allow(clippy::too_many_arguments)]
    fn update<'py>(
        &mut self,
        py: Python<'py>,
        intent: &Bound<'py, PyAny>,
        position: &Bound<'py, PyAny>,
        velocity: &Bound<'py, PyAny>,
        dt: f64,
        path: Option<&Bound<'py, PyAny>>,
        targets: Option<&Bound<'py, PyAny>>,
        obstacles: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let intent = parse_intent(intent, "intent")?;
        let p = lenient_point(position, "position")?;
        let v = lenient_point(velocity, "velocity")?;
        let (path, targets, obstacles) = (
            path_arg(path)?,
            spheres(targets, "targets")?,
            spheres(obstacles, "obstacles")?,
        );
        let scene = Scene::new(&path, &targets, &obstacles);
        let state = EffectorState::new(Vec2::from_row(&p), Vec2::from_row(&v));
        let out = self.arbiter.update(intent, &state, &scene, dt);
        let d = PyDict::new(py);
        let (code, index) = active_code(out.active);
        d.set_item("force", array1(py, vec![out.force.x, out.force.y]))?;
        d.set_item("active", ACTIVE_LAWS[code as usize])?;
        d.set_item("active_index", index)?;
        d.set_item("blend", out.blend)?;
        d.set_item("saturated", out.flags.saturated)?;
        d.set_item("rate_limited", out.flags.rate_limited)?;
        d.set_item("blending", out.flags.blending)?;
        d.set_item("fault", out.flags.fault.map(|e| e.to_string()))?;
        Ok(d)
    }

    /// Many servo ticks in order (one per row); returns arrays.
    #[pyo3(signature = (intents, positions, velocities, dt, *, path = None, targets = None, obstacles = None))]
    #[allow(clippy::too_many_arguments)]
    fn update_many<'py>(
        &mut self,
        py: Python<'py>,
        intents: &Bound<'py, PyAny>,
        positions: &Bound<'py, PyAny>,
        velocities: &Bound<'py, PyAny>,
        dt: f64,
        path: Option<&Bound<'py, PyAny>>,
        targets: Option<&Bound<'py, PyAny>>,
        obstacles: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let p = floats(positions, "positions")?;
        p.require(&[None, Some(2)], "(n, 2)")?;
        let n = p.shape()[0];
        let v = floats(velocities, "velocities")?;
        v.require(&[Some(n), Some(2)], &format!("({n}, 2) like positions"))?;
        let decided = read_intents(intents, n)?;
        let (path, targets, obstacles) = (
            path_arg(path)?,
            spheres(targets, "targets")?,
            spheres(obstacles, "obstacles")?,
        );
        let (pv, vv) = (p.view()?, v.view()?);
        let arbiter = &mut self.arbiter;
        let outputs = py.detach(move || -> Outcome<Vec<ArbiterOutput<Vec2>>> {
            let positions = pv.to_f64_lenient();
            let velocities = vv.to_f64_lenient();
            let scene = Scene::new(&path, &targets, &obstacles);
            Ok(positions
                .chunks_exact(2)
                .zip(velocities.chunks_exact(2))
                .zip(&decided)
                .map(|((x, u), &intent)| {
                    let state = EffectorState::new(Vec2::from_row(x), Vec2::from_row(u));
                    arbiter.update(intent, &state, &scene, dt)
                })
                .collect())
        })?;
        tick_arrays(py, &outputs, n)
    }

    fn __repr__(&self) -> String {
        let c = self.arbiter.config();
        format!(
            "Arbiter(fixture_stiffness={}, blend_time={}, force_limit={})",
            c.fixture_stiffness, c.blend_time, c.force_limit
        )
    }
}

/// The dictionary `update_many` returns: per key of `update`, one array
/// over the `n` ticks of `outputs`.
fn tick_arrays<'py>(
    py: Python<'py>,
    outputs: &[ArbiterOutput<Vec2>],
    n: usize,
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let mut force = Vec::with_capacity(2 * n);
    for o in outputs {
        force.push(o.force.x);
        force.push(o.force.y);
    }
    d.set_item("force", array2(py, force, n, 2)?)?;
    d.set_item("active", column(py, outputs, |o| active_code(o.active).0))?;
    d.set_item(
        "active_index",
        column(py, outputs, |o| active_code(o.active).1),
    )?;
    d.set_item("blend", column(py, outputs, |o| o.blend))?;
    d.set_item("saturated", column(py, outputs, |o| o.flags.saturated))?;
    d.set_item(
        "rate_limited",
        column(py, outputs, |o| o.flags.rate_limited),
    )?;
    d.set_item("blending", column(py, outputs, |o| o.flags.blending))?;
    d.set_item("fault", column(py, outputs, |o| o.flags.fault.is_some()))?;
    Ok(d)
}

/// One value per tick of `outputs`, as an array.
fn column<'py, T: numpy::Element>(
    py: Python<'py>,
    outputs: &[ArbiterOutput<Vec2>],
    value: impl Fn(&ArbiterOutput<Vec2>) -> T,
) -> Bound<'py, numpy::PyArray1<T>> {
    array1(py, outputs.iter().map(value).collect())
}

/// A (2,) point, NaN allowed (the arbiter turns it into a fault flag).
fn lenient_point(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<Vec<f64>> {
    let a = floats(obj, name)?;
    a.require(&[Some(2)], "(2,)")?;
    Ok(a.view()?.to_f64_lenient().into_owned())
}

/// One intent per tick: an integer array (−1 = none) or a sequence of
/// names / None / indices.
fn read_intents(obj: &Bound<'_, PyAny>, n: usize) -> PyResult<Vec<Option<Intent>>> {
    let is_int_array = obj
        .cast::<numpy::PyUntypedArray>()
        .map(|a| matches!(numpy::PyArrayDescrMethods::kind(&a.dtype()), b'i' | b'u'))
        .unwrap_or(false);
    let decided: Vec<Option<Intent>> = if is_int_array {
        let a = i64_array(obj, "intents")?;
        let values = a
            .as_slice()
            .map_err(|_| input_error("`intents` is not contiguous"))?;
        values
            .iter()
            .map(|&i| intent_from_index(i, "intents"))
            .collect::<Outcome<_>>()?
    } else {
        obj.try_iter()
            .map_err(|_| input_error("`intents` must be a sequence of intents"))?
            .enumerate()
            .map(|(i, item)| parse_intent(&item?, &format!("intents[{i}]")))
            .collect::<PyResult<_>>()?
    };
    if decided.len() != n {
        return Err(input_error(format!(
            "`intents` has {} entries, expected {n} (one per row of positions)",
            decided.len()
        )));
    }
    Ok(decided)
}
