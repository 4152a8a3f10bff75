//! From a simulated trial to the recorder's [`TrialLog`], and back from a
//! recorded scene to a [`Scene`].
//!
//! [`trial_log`] joins the trial's 100 Hz samples, the assistance force of
//! the servo step each sample was taken at, and (when the recogniser ran)
//! the per-sample recognition log of [`crate::assisted::IntentAssistance`].
//! [`task_samples`] gives the task channel: the path segment and reference
//! direction the live recogniser was fed, so a replay can rebuild the same
//! recogniser input, and, when the trial kept its per-step records, the servo
//! channel: every 1 ms step's arbiter input and force, so a replay can run
//! the arbiter at the live rate (`intent replay`, `docs/mcap.md`).

use intent_core::Vec2;

use crate::assisted::RecognitionSample;
use crate::record::{Circle, ServoStep, TaskSample, TrialLog, TrialSample, TrialScene, CLASSES};
use crate::scene::{GoalOrder, Obstacle, Scene, SceneError, Target};
use crate::trial::Trace;

/// Why a trace could not be turned into a log.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum ToLogError {
    /// The recognition log does not have one entry per sample.
    #[error("recognition log has {actual} entries for {expected} samples")]
    RecognitionLength {
        /// Samples in the trace.
        expected: usize,
        /// Entries in the recognition log.
        actual: usize,
    },
    /// A recognition entry is not at its sample's time.
    #[error("recognition entry {index} is at {t_recognition} s, its sample at {t_sample} s")]
    RecognitionTime {
        /// Sample index.
        index: usize,
        /// Time of the recognition entry, s.
        t_recognition: f64,
        /// Time of the sample, s.
        t_sample: f64,
    },
    /// The recogniser scored another number of classes than the log holds.
    #[error("recognition entry {index} has {actual} classes; a trial log holds {CLASSES}")]
    Classes {
        /// Sample index.
        index: usize,
        /// Classes in the entry.
        actual: usize,
    },
}

fn xy(v: Vec2) -> [f64; 2] {
    [v.x, v.y]
}

/// The recorded form of a scene: the nominal path, the targets and the
/// obstacles (dwell times and the home radius are not recorded).
pub fn trial_scene(scene: &Scene) -> TrialScene {
    TrialScene {
        path: scene.nominal_path().into_iter().map(xy).collect(),
        targets: scene
            .targets
            .iter()
            .map(|t| Circle {
                name: t.name.clone(),
                centre: xy(t.center),
                radius: t.radius,
            })
            .collect(),
        obstacles: scene
            .obstacles
            .iter()
            .map(|o| Circle {
                name: o.name.clone(),
                centre: xy(o.center),
                radius: o.radius,
            })
            .collect(),
        end_effector_radius: scene.end_effector_radius,
    }
}

/// A [`Scene`] from its recorded form: the origin is the first path vertex,
/// targets and obstacles as recorded. What the log does not hold is
/// assumed: every target's dwell and the home dwell are `dwell` (s), the home
/// radius is the first target's radius.
///
/// # Errors
/// [`SceneError::Invalid`] for an empty path or targets list, or whatever
/// [`Scene::validate`] rejects.
pub fn scene_from_trial_scene(s: &TrialScene, dwell: f64) -> Result<Scene, SceneError> {
    let invalid = |field: &str, message: &str| SceneError::Invalid {
        field: field.into(),
        message: message.into(),
    };
    let origin = s
        .path
        .first()
        .ok_or_else(|| invalid("path", "is empty in the recorded scene"))?;
    let home_radius = s
        .targets
        .first()
        .map(|t| t.radius)
        .ok_or_else(|| invalid("targets", "is empty in the recorded scene"))?;
    let v = |p: [f64; 2]| Vec2::new(p[0], p[1]);
    let scene = Scene {
        origin: v(*origin),
        home_radius,
        home_dwell: dwell,
        end_effector_radius: s.end_effector_radius,
        targets: s
            .targets
            .iter()
            .map(|c| Target {
                name: c.name.clone(),
                center: v(c.centre),
                radius: c.radius,
                dwell,
            })
            .collect(),
        obstacles: s
            .obstacles
            .iter()
            .map(|c| Obstacle {
                name: c.name.clone(),
                center: v(c.centre),
                radius: c.radius,
            })
            .collect(),
        paths: Vec::new(),
        order: GoalOrder::Fixed,
    };
    scene.validate()?;
    Ok(scene)
}

/// The trial log of a trace: per 100 Hz sample its time, position and
/// velocity (exactly what the recogniser was given), the assistance force
/// of the servo step taken at that sample (`trace.steps[i · sample_every]`;
/// zero when steps were not recorded), the ground-truth label and, when
/// `recognition` is given, the recogniser's decision, posteriors and
/// log-likelihoods (else no decision, zero posteriors, −∞ log-likelihoods).
///
/// # Errors
/// [`ToLogError`] when `recognition` does not match the samples one to one
/// or scores another number of classes than [`CLASSES`].
pub fn trial_log(
    scene: &Scene,
    trace: &Trace,
    recognition: Option<&[RecognitionSample]>,
    sample_every: usize,
) -> Result<TrialLog, ToLogError> {
    if let Some(r) = recognition {
        if r.len() != trace.samples.len() {
            return Err(ToLogError::RecognitionLength {
                expected: trace.samples.len(),
                actual: r.len(),
            });
        }
    }
    let mut samples = Vec::with_capacity(trace.samples.len());
    for (i, s) in trace.samples.iter().enumerate() {
        let force = trace
            .steps
            .get(i.saturating_mul(sample_every))
            .filter(|step| step.t.to_bits() == s.t.to_bits())
            .map_or([0.0; 2], |step| xy(step.assistance_force));
        let (decision, posterior, log_likelihood) = match recognition.map(|r| &r[i]) {
            Some(r) => {
                if r.t.to_bits() != s.t.to_bits() {
                    return Err(ToLogError::RecognitionTime {
                        index: i,
                        t_recognition: r.t,
                        t_sample: s.t,
                    });
                }
                let (Ok(p), Ok(l)) = (
                    <[f64; CLASSES]>::try_from(&r.posteriors[..]),
                    <[f64; CLASSES]>::try_from(&r.log_likelihoods[..]),
                ) else {
                    return Err(ToLogError::Classes {
                        index: i,
                        actual: r.posteriors.len(),
                    });
                };
                (r.decision, p, l)
            }
            None => (None, [0.0; CLASSES], [f64::NEG_INFINITY; CLASSES]),
        };
        samples.push(TrialSample {
            t: s.t,
            position: xy(s.position),
            velocity: xy(s.velocity),
            force,
            // Labels are class indices < 4 (the operator's classes).
            label: u8::try_from(s.label).unwrap_or(u8::MAX),
            decision,
            posterior,
            log_likelihood,
        });
    }
    Ok(TrialLog {
        scene: trial_scene(scene),
        samples,
    })
}

/// The task channel of a trace: per sample the path segment, the progress
/// and the reference direction the trial handed to the assistance, with the
/// servo steps from that sample up to the next ([`servo_steps`]; none when
/// the trace has no per-step records).
pub fn task_samples(trace: &Trace) -> Vec<TaskSample> {
    let mut servo = servo_steps(trace).into_iter().peekable();
    // Steps before the first sample have no sample to go with.
    let first = trace.samples.first().map_or(f64::INFINITY, |s| s.t);
    while servo.next_if(|step| step.t < first).is_some() {}
    trace
        .samples
        .iter()
        .enumerate()
        .map(|(i, s)| {
            let end = trace.samples.get(i + 1).map_or(f64::INFINITY, |n| n.t);
            let mut steps = Vec::new();
            while let Some(step) = servo.next_if(|step| step.t < end) {
                steps.push(step);
            }
            TaskSample {
                t: s.t,
                segment: s.segment,
                progress: s.progress,
                reference: xy(s.reference),
                servo: steps,
            }
        })
        .collect()
}

/// The servo steps of a trace's per-step records, each with the step length
/// of the trace's servo loop: the time of its second step minus that of its
/// first, which is the trial's period exactly (step k of
/// [`crate::trial::run_trial`] is at `k as f64 * dt`, so step 0 is at 0 and
/// step 1 at `dt`). Empty for fewer than two steps (no period to tell) or a
/// period that is not positive and finite.
pub fn servo_steps(trace: &Trace) -> Vec<ServoStep> {
    let dt = match trace.steps.as_slice() {
        [a, b, ..] => b.t - a.t,
        _ => return Vec::new(),
    };
    if !(dt.is_finite() && dt > 0.0) {
        return Vec::new();
    }
    trace
        .steps
        .iter()
        .map(|s| ServoStep {
            t: s.t,
            dt,
            position: xy(s.position),
            velocity: xy(s.velocity),
            goals_acquired: s.goals_acquired,
            force: xy(s.assistance_force),
        })
        .collect()
}
