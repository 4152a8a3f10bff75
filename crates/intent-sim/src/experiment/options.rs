//! The experiment's front-end options, in one place: `intent demo`'s flags
//! and Python's `run_experiment` keywords both become an
//! [`ExperimentConfig`] through [`ExperimentOptions::config`].

use super::{ExperimentConfig, ExperimentError};
use crate::population::Population;
use crate::random_scene::random_scene;
use crate::scene::Scene;

/// New subjects drawn when a population is given without a count.
pub const POPULATION_SUBJECTS: usize = 20;

/// Subjects drawn from a population to train a model on (`intent train
/// --sim --population`, Python's `operator_fit.train_on_population`): as
/// many as the paper's four.
pub const POPULATION_TRAINING_SUBJECTS: usize = 4;

/// What a front end can choose about an experiment run.
#[derive(Clone, Debug, Default)]
pub struct ExperimentOptions {
    /// Experiment seed (0–19 tune, 1000–1019 evaluate).
    pub seed: u64,
    /// The reduced run of [`ExperimentConfig::quick`].
    pub quick: bool,
    /// The paper's own system in the loop ([`ExperimentConfig::paper`]).
    pub paper: bool,
    /// A scene instead of the paper's.
    pub scene: Option<Scene>,
    /// The random scene of this scene seed ([`crate::random_scene::random_scene`]) instead of
    /// the paper's (not together with `scene`).
    pub random_scene: Option<u64>,
    /// New subjects for the held-out and assistance trials
    /// ([`ExperimentConfig::new_subjects`], drawn with the experiment seed);
    /// 0 for the training subjects themselves.
    pub new_subjects: usize,
    /// The population the new subjects are drawn from; `None` for
    /// [`Population::default`]. Given with `new_subjects` 0, it draws
    /// [`POPULATION_SUBJECTS`].
    pub population: Option<Population>,
    /// Overrides of the deployed system's settings, merged onto those of
    /// the run (quick, paper) by field path
    /// ([`crate::deploy::DeploySettings::with_overrides`]); `None` or an
    /// empty object for none.
    pub deploy: Option<serde_json::Value>,
}

impl ExperimentOptions {
    /// The experiment these options describe.
    ///
    /// # Errors
    /// [`ExperimentError::Config`] for a scene given twice, a random scene
    /// that cannot be drawn, a population that cannot be drawn, or a deploy
    /// override naming no setting or out of range.
    pub fn config(&self) -> Result<ExperimentConfig, ExperimentError> {
        let base = if self.quick {
            ExperimentConfig::quick()
        } else {
            ExperimentConfig::default()
        };
        let mut config = if self.paper {
            ExperimentConfig::paper(base)
        } else {
            base
        };
        config.seed = self.seed;
        if let Some(overrides) = &self.deploy {
            config.deploy = config.deploy.with_overrides(overrides)?;
        }
        // The trials give the recogniser the velocity the deployed model is
        // trained and evaluated on.
        config.deploy.carry_samples(&mut config.trial);
        match (&self.scene, self.random_scene) {
            (Some(_), Some(_)) => {
                return Err(ExperimentError::Config(
                    "give a scene or a random scene seed, not both".into(),
                ))
            }
            (Some(scene), None) => config.scene = scene.clone(),
            (None, Some(seed)) => {
                config.scene = random_scene(seed).map_err(|e| {
                    ExperimentError::Config(format!("random scene of seed {seed}: {e}"))
                })?;
            }
            (None, None) => {}
        }
        let n = match (self.new_subjects, &self.population) {
            (0, Some(_)) => POPULATION_SUBJECTS,
            (n, _) => n,
        };
        if n > 0 {
            let default = Population::default();
            config.new_subjects = self
                .population
                .as_ref()
                .unwrap_or(&default)
                .draw(self.seed, n)
                .map_err(|e| ExperimentError::Config(format!("new subjects: {e}")))?;
        }
        Ok(config)
    }
}
