//! A model given as its arrays ([`crate::IntentModelArrays`]), turned into
//! the same [`IntentModel`] a model file gives, then checked by the model
//! file's own validation (`IntentModel::validate`): one set of rules and
//! messages for both paths.

use intent_core::assist::{ArbiterConfig, ContextPrior, FieldParams};
use intent_core::hmm::Topology;
use intent_core::psd::{FrameConfig, WindowKind};
use intent_core::recognizer::{Features, RecognizerConfig, UnknownRule, UnknownStatistic};
use intent_system::classes::{CLASS_NAMES, NUM_CLASSES};
use intent_system::context::LearnedTable;
use intent_system::model::{
    CodebookData, ContextSettings, HmmData, IntentModel, MODEL_FORMAT, MODEL_VERSION,
};

use crate::load::LoadError;
use crate::status::INTENT_ERR_MODEL_INVALID;
use crate::{
    IntentAssistSettings, IntentContextSettings, IntentRecognizerSettings,
    INTENT_FEATURES_LOG_POWER, INTENT_FEATURES_POWER, INTENT_TOPOLOGY_ERGODIC,
    INTENT_UNKNOWN_BEST_LOG_LIKELIHOOD_PER_FRAME, INTENT_UNKNOWN_GOAL_PROGRESS,
    INTENT_UNKNOWN_NONE, INTENT_UNKNOWN_POSTERIOR_CERTAINTY, INTENT_UNKNOWN_POSTERIOR_MARGIN,
    INTENT_WINDOW_PERIODIC, INTENT_WINDOW_SYMMETRIC,
};

/// One class model's arrays, read from the caller's pointers.
pub(crate) struct HmmSlices<'a> {
    pub n_states: usize,
    pub n_symbols: [usize; 2],
    pub start: &'a [f64],
    pub transition: &'a [f64],
    pub emission: &'a [f64],
    pub max_jump: i32,
}

/// A model's arrays as slices (the pointers of [`crate::IntentModelArrays`]
/// with the lengths their sizes imply).
pub(crate) struct ModelSlices<'a> {
    pub priors: &'a [f64],
    pub hmms: Vec<HmmSlices<'a>>,
    pub codebooks: [(&'a [f32], usize); 2],
    pub recognizer: IntentRecognizerSettings,
    pub assistance: IntentAssistSettings,
    pub context: IntentContextSettings,
    pub learned_offsets: &'a [f64],
}

fn invalid(message: String) -> LoadError {
    (INTENT_ERR_MODEL_INVALID, message)
}

/// `a · b`, or the error naming `what` when it overflows.
pub(crate) fn product(what: &str, a: usize, b: usize) -> Result<usize, LoadError> {
    a.checked_mul(b)
        .ok_or_else(|| invalid(format!("{what}: {a} × {b} overflows")))
}

fn recognizer_config(r: &IntentRecognizerSettings) -> Result<RecognizerConfig, LoadError> {
    let window = match r.frame_window {
        INTENT_WINDOW_SYMMETRIC => WindowKind::Symmetric,
        INTENT_WINDOW_PERIODIC => WindowKind::Periodic,
        other => {
            return Err(invalid(format!(
                "recognizer.frame_window = {other} is none of INTENT_WINDOW_*"
            )))
        }
    };
    let framing = FrameConfig::new(r.frame_len, r.hop, window)
        .map_err(|e| invalid(format!("recognizer.framing: {e}")))?;
    let features = match r.features {
        INTENT_FEATURES_POWER => Features::Power,
        INTENT_FEATURES_LOG_POWER => Features::LogPower {
            floor: r.log_power_floor,
        },
        other => {
            return Err(invalid(format!(
                "recognizer.features = {other} is none of INTENT_FEATURES_*"
            )))
        }
    };
    let statistic = match r.unknown_statistic {
        INTENT_UNKNOWN_NONE => None,
        INTENT_UNKNOWN_BEST_LOG_LIKELIHOOD_PER_FRAME => {
            Some(UnknownStatistic::BestLogLikelihoodPerFrame)
        }
        INTENT_UNKNOWN_POSTERIOR_MARGIN => Some(UnknownStatistic::PosteriorMargin),
        INTENT_UNKNOWN_POSTERIOR_CERTAINTY => Some(UnknownStatistic::PosteriorCertainty),
        INTENT_UNKNOWN_GOAL_PROGRESS => Some(UnknownStatistic::GoalProgress),
        other => {
            return Err(invalid(format!(
                "recognizer.unknown_statistic = {other} is none of INTENT_UNKNOWN_*"
            )))
        }
    };
    Ok(RecognizerConfig {
        framing,
        features,
        window: r.window,
        min_frames: r.min_frames,
        sample_rate_hz: r.sample_rate_hz,
        hysteresis_s: r.hysteresis_s,
        unknown: statistic.map(|statistic| UnknownRule {
            statistic,
            threshold: r.unknown_threshold,
        }),
        // The arrays carry no still rule (docs/capi.md): a model file does.
        still: None,
    })
}

fn arbiter_config(a: &IntentAssistSettings) -> ArbiterConfig {
    ArbiterConfig {
        fixture_stiffness: a.fixture_stiffness,
        target_field: FieldParams {
            stiffness: a.target_stiffness,
            margin: a.target_margin,
            core_radius: a.target_core_radius,
        },
        obstacle_field: FieldParams {
            stiffness: a.obstacle_stiffness,
            margin: a.obstacle_margin,
            core_radius: a.obstacle_core_radius,
        },
        stopping_damping: a.stopping_damping,
        damping: a.damping,
        blend_time: a.blend_time,
        force_limit: a.force_limit,
        // 0 is no limit (a zero limit is not a valid setting).
        rate_limit: (a.rate_limit != 0.0).then_some(a.rate_limit),
    }
}

fn context_settings(c: &IntentContextSettings, offsets: &[f64]) -> ContextSettings {
    ContextSettings {
        gate: (c.has_gate != 0).then_some(ContextPrior {
            lead: c.gate_lead,
            edge: c.gate_edge,
            outside: c.gate_outside,
        }),
        learned: (c.learned_cells != 0).then(|| LearnedTable {
            cell: c.learned_cell,
            cells: c.learned_cells,
            shrinkage: c.learned_shrinkage,
            weight: c.learned_weight,
            offsets: offsets
                .chunks_exact(NUM_CLASSES)
                .map(|row| {
                    let mut out = [0.0; NUM_CLASSES];
                    out.copy_from_slice(row);
                    out
                })
                .collect(),
        }),
    }
}

/// The model file these arrays stand for, checked as a model file is
/// (`IntentModel::validate`: sizes, probabilities, topology, settings).
pub(crate) fn model_from_slices(m: &ModelSlices<'_>) -> Result<IntentModel, LoadError> {
    let mut hmms = Vec::with_capacity(m.hmms.len());
    for (c, h) in m.hmms.iter().enumerate() {
        let topology = match h.max_jump {
            INTENT_TOPOLOGY_ERGODIC => Topology::Ergodic,
            j => Topology::LeftRight {
                max_jump: usize::try_from(j).map_err(|_| {
                    invalid(format!(
                        "hmms[{c}].max_jump = {j} is neither >= 0 nor INTENT_TOPOLOGY_ERGODIC"
                    ))
                })?,
            },
        };
        hmms.push(HmmData {
            n_states: h.n_states,
            n_symbols: h.n_symbols.to_vec(),
            topology,
            start: h.start.to_vec(),
            transition: h.transition.to_vec(),
            emission: h.emission.to_vec(),
        });
    }
    let model = IntentModel {
        format: MODEL_FORMAT.to_owned(),
        version: MODEL_VERSION,
        recognizer: recognizer_config(&m.recognizer)?,
        classes: (0..m.hmms.len())
            .map(|c| {
                CLASS_NAMES
                    .get(c)
                    .map_or_else(|| format!("class{c}"), |s| (*s).to_owned())
            })
            .collect(),
        priors: m.priors.to_vec(),
        codebooks: m
            .codebooks
            .iter()
            .map(|&(codewords, dim)| CodebookData {
                dim,
                codewords: codewords.to_vec(),
            })
            .collect(),
        hmms,
        context: context_settings(&m.context, m.learned_offsets),
        assistance: arbiter_config(&m.assistance),
        training: None,
        goals: Default::default(),
        adaptations: Vec::new(),
    };
    model.validate().map_err(|e| invalid(e.to_string()))?;
    Ok(model)
}
