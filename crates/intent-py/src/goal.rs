//! Goal inference (`intent_core::goal`): `GoalInference`, the posterior over
//! candidate goals from the hand's positions and velocities.

use intent_core::goal::{GoalInference as CoreInference, GoalInferenceConfig, MAX_GOALS};
use intent_core::Vec2;
use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;

use crate::convert::{array1, array2, small_f64};
use crate::errors::{input_error, Failure, Outcome};

/// Points of an (n, 2) array argument.
fn points(obj: &Bound<'_, PyAny>, name: &str, rows: Option<usize>) -> PyResult<Vec<Vec2>> {
    let spelled = rows.map_or("(n, 2)".to_owned(), |n| format!("({n}, 2)"));
    let (values, _) = small_f64(obj, name, &[rows, Some(2)], &spelled)?;
    Ok(values
        .chunks_exact(2)
        .map(|p| Vec2::new(p[0], p[1]))
        .collect())
}

/// Which of several candidate goals the hand is heading for (docs/goals.md).
#[pyclass(module = "intent_assist")]
pub struct GoalInference {
    goals: Vec<Vec2>,
    state: CoreInference,
}

impl GoalInference {
    fn run_all(&mut self, positions: &[Vec2], velocities: &[Vec2]) -> Outcome<Vec<f64>> {
        self.state.reset();
        let mut out = Vec::with_capacity(positions.len() * self.goals.len());
        for (&x, &v) in positions.iter().zip(velocities) {
            self.state
                .update(&self.goals, x, v)
                .map_err(|e| Failure::core("positions and velocities", e))?;
            out.extend_from_slice(self.state.posterior());
        }
        Ok(out)
    }
}

#[pymethods]
impl GoalInference {
    #[new]
    #[pyo3(signature = (goals, prior = None, lookahead_s = None, rationality = None))]
    fn new(
        goals: &Bound<'_, PyAny>,
        prior: Option<Vec<f64>>,
        lookahead_s: Option<f64>,
        rationality: Option<f64>,
    ) -> PyResult<Self> {
        let goals = points(goals, "goals", None)?;
        if goals.is_empty() || goals.len() > MAX_GOALS {
            return Err(input_error(format!(
                "`goals` must hold 1 to {MAX_GOALS} goals, got {}",
                goals.len()
            )));
        }
        let defaults = GoalInferenceConfig::default();
        let config = GoalInferenceConfig {
            lookahead_s: lookahead_s.unwrap_or(defaults.lookahead_s),
            rationality: rationality.unwrap_or(defaults.rationality),
        };
        let prior = prior.unwrap_or_else(|| vec![1.0; goals.len()]);
        if prior.len() != goals.len() {
            return Err(input_error(format!(
                "`prior` has {} weights for {} goals",
                prior.len(),
                goals.len()
            )));
        }
        let state =
            CoreInference::new(config, &prior).map_err(|e| Failure::core("goal inference", e))?;
        Ok(Self { goals, state })
    }

    /// τ, s.
    #[getter]
    fn lookahead_s(&self) -> f64 {
        self.state.config().lookahead_s
    }

    /// β, 1/m.
    #[getter]
    fn rationality(&self) -> f64 {
        self.state.config().rationality
    }

    /// The goals, (n_goals, 2), m.
    #[getter]
    fn goals<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        crate::convert::rows2(py, self.goals.iter().copied())
    }

    /// P(goal | motion so far), (n_goals,).
    #[getter]
    fn posterior<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        array1(py, self.state.posterior().to_vec())
    }

    /// Starts a new movement: the next position is its start.
    fn reset(&mut self) {
        self.state.reset();
    }

    /// One update from a position (m) and velocity (m/s); returns the posterior.
    fn update<'py>(
        &mut self,
        py: Python<'py>,
        position: (f64, f64),
        velocity: (f64, f64),
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let (x, v) = (
            Vec2::new(position.0, position.1),
            Vec2::new(velocity.0, velocity.1),
        );
        self.state
            .update(&self.goals, x, v)
            .map_err(|e| Failure::core("update", e))?;
        Ok(self.posterior(py))
    }

    /// A whole movement: resets, then updates at every row of `positions`
    /// (n, 2; m) and `velocities` (n, 2; m/s); the posteriors, (n, n_goals).
    fn run<'py>(
        &mut self,
        py: Python<'py>,
        positions: &Bound<'py, PyAny>,
        velocities: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let x = points(positions, "positions", None)?;
        let v = points(velocities, "velocities", Some(x.len()))?;
        let out = py.detach(|| self.run_all(&x, &v))?;
        array2(py, out, x.len(), self.goals.len())
    }

    fn __repr__(&self) -> String {
        format!(
            "GoalInference(goals={}, lookahead_s={}, rationality={})",
            self.goals.len(),
            self.lookahead_s(),
            self.rationality()
        )
    }
}
