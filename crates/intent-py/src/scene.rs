//! The task scene (start, targets, obstacles, SI units) as the Python
//! class `Scene`, read from and written to the scene file's JSON.

use std::path::PathBuf;
use std::sync::Arc;

use intent_core::Vec2;
use intent_system::scene::{Scene as SimScene, SceneError, Units};
use numpy::PyArray2;
use pyo3::prelude::*;

use crate::convert::{array1, array2, rows2};
use crate::errors::{input_error, Failure};

fn scene_error(error: SceneError) -> Failure {
    match error {
        SceneError::Io { .. } | SceneError::Parse { .. } => Failure::file(error.to_string()),
        SceneError::Invalid { .. } => Failure::file(error.to_string()),
    }
}

/// A validated planar task scene (SI units).
#[pyclass(module = "intent_assist", name = "Scene", frozen)]
pub struct PyScene {
    pub(crate) scene: Arc<SimScene>,
}

impl PyScene {
    /// A copy of the scene.
    pub(crate) fn scene_value(&self) -> SimScene {
        (*self.scene).clone()
    }
}

/// Discs (centre m, radius m) as a numpy array of rows [x, y, radius].
fn disc_rows<'py>(
    py: Python<'py>,
    discs: impl Iterator<Item = (Vec2, f64)>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let values: Vec<f64> = discs.flat_map(|(c, r)| [c.x, c.y, r]).collect();
    let n = values.len() / 3;
    array2(py, values, n, 3)
}

#[pymethods]
impl PyScene {
    /// The paper's scene (§5.1).
    #[staticmethod]
    fn default() -> Self {
        Self {
            scene: Arc::new(SimScene::paper_default()),
        }
    }

    /// Reads a scene file (JSON).
    #[staticmethod]
    fn from_file(path: PathBuf) -> PyResult<Self> {
        let scene = SimScene::from_json_file(&path).map_err(|e| match e {
            SceneError::Io { .. } => scene_error(e),
            other => Failure::file(format!("{}: {other}", path.display())),
        })?;
        Ok(Self {
            scene: Arc::new(scene),
        })
    }

    /// A scene from JSON text.
    #[staticmethod]
    fn from_json(text: &str) -> PyResult<Self> {
        let scene = SimScene::from_json_str(text).map_err(|e| Failure::input(e.to_string()))?;
        Ok(Self {
            scene: Arc::new(scene),
        })
    }

    /// The scene as JSON text, lengths in "m" or "mm".
    #[pyo3(signature = (units = "m"))]
    fn to_json(&self, units: &str) -> PyResult<String> {
        let units = match units {
            "m" => Units::Metres,
            "mm" => Units::Millimetres,
            other => {
                return Err(input_error(format!(
                    "`units` must be \"m\" or \"mm\", got {other:?}"
                )))
            }
        };
        Ok(self.scene.to_json_string(units))
    }

    /// Start and end point, m, shape (2,).
    #[getter]
    fn origin<'py>(&self, py: Python<'py>) -> Bound<'py, numpy::PyArray1<f64>> {
        array1(py, vec![self.scene.origin.x, self.scene.origin.y])
    }

    /// Targets in visiting order, rows [x, y, radius], m.
    #[getter]
    fn targets<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let discs = self.scene.targets.iter().map(|t| (t.center, t.radius));
        disc_rows(py, discs)
    }

    /// Obstacles, rows [x, y, radius], m.
    #[getter]
    fn obstacles<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let discs = self.scene.obstacles.iter().map(|o| (o.center, o.radius));
        disc_rows(py, discs)
    }

    /// The nominal path: origin → targets → origin, m, shape (k, 2).
    #[getter]
    fn path<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        rows2(py, self.scene.nominal_path().into_iter())
    }

    /// Radius of the end-effector, m.
    #[getter]
    fn end_effector_radius(&self) -> f64 {
        self.scene.end_effector_radius
    }

    fn __repr__(&self) -> String {
        format!(
            "Scene(targets={}, obstacles={})",
            self.scene.targets.len(),
            self.scene.obstacles.len()
        )
    }

    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<(Bound<'py, PyAny>, (String,))> {
        let from_json = slf.get_type().getattr("from_json")?;
        Ok((from_json, (slf.get().scene.to_json_string(Units::Metres),)))
    }
}

/// The paper's scene (§5.1).
#[pyfunction]
pub fn default_scene() -> PyScene {
    PyScene::default()
}
