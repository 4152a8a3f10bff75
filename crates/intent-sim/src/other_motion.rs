//! Motions that are none of the four intents: what people also do with a
//! stylus when they are not doing the task (draw circles and
//! figure-eights, scribble, rest with the hand trembling, jump the stylus
//! to another place). Every sample of them carries the ground-truth label
//! [`OTHER`](crate::operator::OTHER), a label index past the four classes
//! (the recogniser's `unknown` decision has the same index, C = 4).
//!
//! A motion is a plan of the hand's equilibrium point
//! ([`OtherPlan`]): the same [`Operator`] holds the stylus through its
//! compliant hand, with its own wander and tremor, and lets go of pushes
//! across its motion, exactly as in the task ([`Operator::with_other`]);
//! only the plan differs. The plan is open-loop: with no task there is no
//! error to correct, so the operator does not steer back against a force;
//! assistance moves the hand through the hand's impedance alone.
//!
//! # The motions and their sources
//! - **Circle** ([`OtherKind::Circle`]): a closed curve drawn freehand, an
//!   ellipse of semi-axis a ∈ [`CIRCLE_SEMI_AXIS_M`] and axis ratio b/a ∈
//!   [`CIRCLE_AXIS_RATIO`] (freehand circles are not round), one cycle per
//!   [`CIRCLE_PERIOD_S`] (about one cycle a second, mean speed about
//!   0.1–0.3 m/s, the speeds of free drawing), in a random orientation and
//!   sense. Its timing follows the two-thirds power law of drawing: angular
//!   velocity A = K·C^(2/3), i.e. tangential speed v = K·κ^(−1/3)
//!   (Lacquaniti, Terzuolo & Viviani 1983, "The law relating the kinematic
//!   and figural aspects of drawing movements", Acta Psychol. 54), so the
//!   hand slows at the ends of the long axis and speeds up along the flat
//!   sides. K is set so that a cycle lasts the drawn period.
//! - **Figure-eight** ([`OtherKind::FigureEight`]): a lemniscate of Gerono,
//!   x = a·sin θ, y = b·sin θ·cos θ, with a ∈ [`EIGHT_HALF_WIDTH_M`], b/a ∈
//!   [`EIGHT_AXIS_RATIO`], one figure per [`EIGHT_PERIOD_S`], under the same
//!   power law (Lacquaniti et al. 1983 measured it on figure-eights too).
//!   At the crossing the curvature vanishes and the law would ask for an
//!   infinite speed (it is known to fail at inflections: Viviani & Stucchi
//!   1992, J. Exp. Psychol. Hum. Percept. Perform. 18); the curvature is
//!   floored at [`EIGHT_CURVATURE_FLOOR`] of its largest value, so the speed
//!   at the crossing is at most three times the speed at the sharpest bend.
//! - **Scribble** ([`OtherKind::Scribble`]): minimum-jerk sub-movements
//!   (Flash & Hogan 1985) toward random points within
//!   [`SCRIBBLE_RADIUS_M`] of the start, of amplitude
//!   [`SCRIBBLE_STROKE_M`] and duration [`SCRIBBLE_STROKE_S`] (a few tenths
//!   of a second, strokes with no accuracy demand), each starting when the
//!   previous one has run the subject's [`Subject::overlap`] of its
//!   duration, and superposed (Flash & Henis 1991), as the task's
//!   sub-movements are.
//! - **Rest tremor** ([`OtherKind::RestTremor`]): the hand holds the stylus
//!   still with no task. Nothing is planned: what moves the stylus is the
//!   subject's own physiological tremor (8–12 Hz, a fraction of a
//!   millimetre: Elble & Koller 1990; McAuley & Marsden 2000) and the slow
//!   wander of its equilibrium at rest ([`Subject::drift_floor`]). This is
//!   what a person's hand does at rest; it is also, kinematically, what
//!   the task's stopping phases are, and only the absence of a task tells
//!   them apart.
//! - **Reposition** ([`OtherKind::Reposition`]): quick jumps of the stylus
//!   to another place (as when someone moves the stylus out of the way, or
//!   to a comfortable spot): minimum-jerk movements of
//!   [`REPOSITION_JUMP_M`] in [`REPOSITION_JUMP_S`] (a fast movement with
//!   no target to hit: peak speed 1.875·D/T, 0.15–0.5 m/s) in a random
//!   direction that keeps within [`REPOSITION_RADIUS_M`] of the start, each
//!   followed by a pause of [`REPOSITION_PAUSE_S`].
//!
//! # Where and when
//! Each motion starts from rest at a point drawn uniformly along the
//! scene's nominal path with a sideways offset within
//! [`START_OFFSET_M`] (where a person doing the task would be when they
//! start doing something else), with the task waiting for the goal at the
//! end of that path segment, and lasts [`OTHER_DURATION_S`]. A draw whose
//! planned path comes within [`OBSTACLE_CLEARANCE_M`] of an obstacle's
//! contact distance is drawn again.
//!
//! The ranges marked "ours" above are our choices within what the cited
//! work describes; none was chosen by looking at what the recogniser does.

use intent_core::geometry::{normalize, Vector};
use intent_core::Vec2;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::device::Device;
use crate::operator::{min_jerk, min_jerk_rate, EquilibriumPlan, Operator, Subject};
use crate::pool::mix;
use crate::scene::Scene;
use crate::trial::{
    Assistance, ProgressTracker, Trace, TrialConfig, TrialError, TrialLoop, TrialMetrics,
    TrialResult,
};

/// How long each motion lasts, s.
pub const OTHER_DURATION_S: f64 = 6.0;
/// Sideways offset of the start point from the nominal path, at most, m.
pub const START_OFFSET_M: f64 = 0.010;
/// Clearance beyond contact (obstacle + end-effector radius) the planned
/// path keeps from every obstacle, m.
pub const OBSTACLE_CLEARANCE_M: f64 = 0.005;
/// Semi-major axis of a circle, m (ours: a hand-sized circle within a
/// Touch's ~75 mm workspace radius).
pub const CIRCLE_SEMI_AXIS_M: [f64; 2] = [0.015, 0.035];
/// Axis ratio b/a of a circle (ours: freehand circles are slightly oval).
pub const CIRCLE_AXIS_RATIO: [f64; 2] = [0.7, 1.0];
/// Duration of one cycle of a circle, s (ours: about one a second).
pub const CIRCLE_PERIOD_S: [f64; 2] = [0.7, 1.4];
/// Half-width a of a figure-eight, m (ours).
pub const EIGHT_HALF_WIDTH_M: [f64; 2] = [0.020, 0.040];
/// Ratio b/a of a figure-eight (its lobes are b/2 high), ours.
pub const EIGHT_AXIS_RATIO: [f64; 2] = [0.6, 1.0];
/// Duration of one figure-eight (two lobes), s (ours: two circles' time).
pub const EIGHT_PERIOD_S: [f64; 2] = [1.4, 2.8];
/// Floor of the curvature in the power law, as a share of the curve's
/// largest curvature: speed at most (1/0.037)^(1/3) = 3 times the slowest.
pub const EIGHT_CURVATURE_FLOOR: f64 = 1.0 / 27.0;
/// Radius around the start that a scribble's strokes aim within, m (ours).
pub const SCRIBBLE_RADIUS_M: f64 = 0.030;
/// Amplitude of a scribble stroke, m (ours).
pub const SCRIBBLE_STROKE_M: [f64; 2] = [0.010, 0.040];
/// Duration of a scribble stroke, s (ours).
pub const SCRIBBLE_STROKE_S: [f64; 2] = [0.2, 0.4];
/// Length of a reposition jump, m (ours).
pub const REPOSITION_JUMP_M: [f64; 2] = [0.040, 0.080];
/// Duration of a reposition jump, s (ours).
pub const REPOSITION_JUMP_S: [f64; 2] = [0.3, 0.5];
/// Pause after a reposition jump, s (ours).
pub const REPOSITION_PAUSE_S: [f64; 2] = [0.3, 0.8];
/// Radius around the start that reposition jumps stay within, m (ours).
pub const REPOSITION_RADIUS_M: f64 = 0.060;
/// Time over which a drawn curve speeds up from rest, s (ours: about one
/// sub-movement's rise).
const CURVE_RAMP_S: f64 = 0.3;
/// Draws of a start point and a plan before giving up.
const MAX_DRAWS: usize = 200;

/// The kinds of motion that are none of the four (module docs).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum OtherKind {
    /// An ellipse drawn under the two-thirds power law.
    Circle,
    /// A lemniscate drawn under the two-thirds power law.
    FigureEight,
    /// Overlapping minimum-jerk strokes toward random points.
    Scribble,
    /// Holding still with no task: tremor and wander only.
    RestTremor,
    /// Quick jumps to other places, with pauses.
    Reposition,
}

impl OtherKind {
    /// Every kind, in a fixed order.
    pub const ALL: [OtherKind; 5] = [
        OtherKind::Circle,
        OtherKind::FigureEight,
        OtherKind::Scribble,
        OtherKind::RestTremor,
        OtherKind::Reposition,
    ];

    /// Lower-case name with underscores, as in JSON.
    pub fn name(self) -> &'static str {
        match self {
            OtherKind::Circle => "circle",
            OtherKind::FigureEight => "figure_eight",
            OtherKind::Scribble => "scribble",
            OtherKind::RestTremor => "rest_tremor",
            OtherKind::Reposition => "reposition",
        }
    }
}

/// One planned motion: what it is, and the hand's equilibrium point along it.
#[derive(Clone, Debug, PartialEq)]
pub struct OtherPlan {
    /// What it is.
    pub kind: OtherKind,
    /// Where the hand's equilibrium goes, step by step.
    pub hand: EquilibriumPlan,
}

impl OtherPlan {
    /// A plan of `kind` for `subject` in `scene` at servo period `dt` (s),
    /// drawn with `seed` (module docs: start point, parameters).
    ///
    /// # Errors
    /// [`TrialError::Config`] for a non-positive `dt`, or when no draw keeps
    /// clear of the obstacles.
    pub fn draw(
        kind: OtherKind,
        scene: &Scene,
        subject: &Subject,
        dt: f64,
        seed: u64,
    ) -> Result<Self, TrialError> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(TrialError::Config(format!("dt must be > 0 (got {dt})")));
        }
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let steps = (OTHER_DURATION_S / dt).round() as usize;
        let path = scene.nominal_path();
        for _ in 0..MAX_DRAWS {
            let (start, pending) = start_point(&path, &mut rng);
            let (offsets, velocities) = match kind {
                OtherKind::Circle => {
                    let a = uniform(&mut rng, CIRCLE_SEMI_AXIS_M);
                    let b = a * uniform(&mut rng, CIRCLE_AXIS_RATIO);
                    let period = uniform(&mut rng, CIRCLE_PERIOD_S);
                    let curve = Curve::ellipse(a, b, rotation(&mut rng), sense(&mut rng));
                    curve.trace(period, steps, dt, 0.0)
                }
                OtherKind::FigureEight => {
                    let a = uniform(&mut rng, EIGHT_HALF_WIDTH_M);
                    let b = a * uniform(&mut rng, EIGHT_AXIS_RATIO);
                    let period = uniform(&mut rng, EIGHT_PERIOD_S);
                    let curve = Curve::eight(a, b, rotation(&mut rng), sense(&mut rng));
                    curve.trace(period, steps, dt, EIGHT_CURVATURE_FLOOR)
                }
                OtherKind::Scribble => {
                    strokes(&scribble(subject, &mut rng, steps as f64 * dt), steps, dt)
                }
                OtherKind::RestTremor => (vec![Vec2::ZERO; steps], vec![Vec2::ZERO; steps]),
                OtherKind::Reposition => {
                    strokes(&reposition(&mut rng, steps as f64 * dt), steps, dt)
                }
            };
            let clear = offsets.iter().step_by(10).all(|&x| {
                let p = start + x;
                scene.obstacles.iter().all(|o| {
                    (p - o.center).norm()
                        >= o.radius + scene.end_effector_radius + OBSTACLE_CLEARANCE_M
                })
            });
            if clear {
                let pending = pending.min(scene.goals().len().saturating_sub(1));
                let hand = EquilibriumPlan {
                    start,
                    pending,
                    dt,
                    offsets,
                    velocities,
                };
                return Ok(Self { kind, hand });
            }
        }
        Err(TrialError::Config(format!(
            "no {} clear of the obstacles in {MAX_DRAWS} draws",
            kind.name()
        )))
    }
}

fn uniform(rng: &mut ChaCha8Rng, range: [f64; 2]) -> f64 {
    range[0] + (range[1] - range[0]) * rng.random::<f64>()
}

fn rotation(rng: &mut ChaCha8Rng) -> f64 {
    std::f64::consts::TAU * rng.random::<f64>()
}

fn sense(rng: &mut ChaCha8Rng) -> f64 {
    if rng.random::<bool>() {
        1.0
    } else {
        -1.0
    }
}

/// A point uniform by length along `path` with a sideways offset, and the
/// segment it lies on.
fn start_point(path: &[Vec2], rng: &mut ChaCha8Rng) -> (Vec2, usize) {
    let lengths: Vec<f64> = path.windows(2).map(|w| (w[1] - w[0]).norm()).collect();
    let total: f64 = lengths.iter().sum();
    let mut at = total * rng.random::<f64>();
    let side = START_OFFSET_M * (2.0 * rng.random::<f64>() - 1.0);
    for (k, (w, &len)) in path.windows(2).zip(&lengths).enumerate() {
        if at <= len || k + 2 == path.len() {
            let u = normalize(w[1] - w[0]).unwrap_or(Vec2::ZERO);
            let s = (at / len.max(1e-12)).clamp(0.0, 1.0);
            return (w[0] + (w[1] - w[0]) * s + u.perp() * side, k);
        }
        at -= len;
    }
    (path.first().copied().unwrap_or(Vec2::ZERO), 0)
}

/// A closed planar curve r(θ), θ ∈ [0, 2π), rotated and with a sense.
struct Curve {
    /// (r, r', r'') at θ, m.
    eval: Box<dyn Fn(f64) -> (Vec2, Vec2, Vec2)>,
}

impl Curve {
    fn rotated(angle: f64, sense: f64, f: impl Fn(f64) -> (Vec2, Vec2, Vec2) + 'static) -> Self {
        let (c, s) = (angle.cos(), angle.sin());
        let rot = move |v: Vec2| Vec2::new(c * v.x - s * v.y, s * v.x + c * v.y);
        Self {
            eval: Box::new(move |theta| {
                let (r, d, dd) = f(sense * theta);
                (rot(r), rot(d * sense), rot(dd))
            }),
        }
    }

    /// An ellipse of semi-axes `a`, `b` (m) starting at the end of its long
    /// axis.
    fn ellipse(a: f64, b: f64, angle: f64, sense: f64) -> Self {
        Self::rotated(angle, sense, move |t| {
            let (s, c) = t.sin_cos();
            (
                Vec2::new(a * c, b * s),
                Vec2::new(-a * s, b * c),
                Vec2::new(-a * c, -b * s),
            )
        })
    }

    /// A lemniscate of Gerono x = a sin θ, y = b sin θ cos θ, starting at
    /// its crossing.
    fn eight(a: f64, b: f64, angle: f64, sense: f64) -> Self {
        Self::rotated(angle, sense, move |t| {
            let (s, c) = t.sin_cos();
            let (s2, c2) = (2.0 * t).sin_cos();
            (
                Vec2::new(a * s, 0.5 * b * s2),
                Vec2::new(a * c, b * c2),
                Vec2::new(-a * s, -2.0 * b * s2),
            )
        })
    }

    /// Curvature at θ, 1/m.
    fn curvature(&self, theta: f64) -> f64 {
        let (_, d, dd) = (self.eval)(theta);
        let cross = (d.x * dd.y - d.y * dd.x).abs();
        cross / d.norm().powi(3).max(1e-300)
    }

    /// The curve traced from rest under the two-thirds power law v = K·κ^(−1/3)
    /// (κ floored at `floor` × its largest value), K set so one cycle lasts
    /// `period` s: (offset from the start, velocity) per step of `dt`.
    fn trace(&self, period: f64, steps: usize, dt: f64, floor: f64) -> (Vec<Vec2>, Vec<Vec2>) {
        const QUADRATURE: usize = 4096;
        let h = std::f64::consts::TAU / QUADRATURE as f64;
        let kappa: Vec<f64> = (0..QUADRATURE)
            .map(|i| self.curvature((i as f64 + 0.5) * h))
            .collect();
        let kappa_floor = floor * kappa.iter().copied().fold(0.0, f64::max);
        let effective = |k: f64| k.max(kappa_floor).max(1e-9);
        // One cycle lasts ∫ |r'| / v dθ = (1/K) ∫ |r'| κ^(1/3) dθ.
        let integral: f64 = kappa
            .iter()
            .enumerate()
            .map(|(i, &k)| (self.eval)((i as f64 + 0.5) * h).1.norm() * effective(k).cbrt() * h)
            .sum();
        let gain = integral / period;
        let rate = |theta: f64| {
            let d = (self.eval)(theta).1.norm().max(1e-12);
            gain * effective(self.curvature(theta)).powf(-1.0 / 3.0) / d
        };
        let origin = (self.eval)(0.0).0;
        let mut theta = 0.0;
        let mut offsets = Vec::with_capacity(steps);
        let mut velocities = Vec::with_capacity(steps);
        for k in 0..steps {
            let t = k as f64 * dt;
            let ramp = |t: f64| min_jerk(t / CURVE_RAMP_S);
            let (r, d, _) = (self.eval)(theta);
            offsets.push(r - origin);
            velocities.push(d * (ramp(t) * rate(theta)));
            // Midpoint step of dθ/dt = ramp(t)·v(θ)/|r'(θ)|.
            let mid = theta + 0.5 * dt * ramp(t) * rate(theta);
            theta += dt * ramp(t + 0.5 * dt) * rate(mid);
        }
        (offsets, velocities)
    }
}

/// A planned sub-movement: start time s, duration s, displacement m.
#[derive(Clone, Copy, Debug)]
struct Stroke {
    start: f64,
    duration: f64,
    displacement: Vec2,
}

/// Overlapping strokes toward random points within [`SCRIBBLE_RADIUS_M`].
fn scribble(subject: &Subject, rng: &mut ChaCha8Rng, until: f64) -> Vec<Stroke> {
    let mut out = Vec::new();
    let (mut t, mut at) = (0.0, Vec2::ZERO);
    while t < until {
        let mut target = at;
        for _ in 0..MAX_DRAWS {
            let d = uniform(rng, SCRIBBLE_STROKE_M);
            let angle = rotation(rng);
            let candidate = at + Vec2::new(angle.cos(), angle.sin()) * d;
            if candidate.norm() <= SCRIBBLE_RADIUS_M {
                target = candidate;
                break;
            }
        }
        let duration = uniform(rng, SCRIBBLE_STROKE_S);
        out.push(Stroke {
            start: t,
            duration,
            displacement: target - at,
        });
        at = target;
        t += subject.overlap * duration;
    }
    out
}

/// Jumps within [`REPOSITION_RADIUS_M`] of the start, each followed by a pause.
fn reposition(rng: &mut ChaCha8Rng, until: f64) -> Vec<Stroke> {
    let mut out = Vec::new();
    let (mut t, mut at) = (0.0, Vec2::ZERO);
    while t < until {
        let mut target = at;
        for _ in 0..MAX_DRAWS {
            let d = uniform(rng, REPOSITION_JUMP_M);
            let angle = rotation(rng);
            let candidate = at + Vec2::new(angle.cos(), angle.sin()) * d;
            if candidate.norm() <= REPOSITION_RADIUS_M {
                target = candidate;
                break;
            }
        }
        let duration = uniform(rng, REPOSITION_JUMP_S);
        out.push(Stroke {
            start: t,
            duration,
            displacement: target - at,
        });
        at = target;
        t += duration + uniform(rng, REPOSITION_PAUSE_S);
    }
    out
}

/// The superposed minimum-jerk strokes per step of `dt`.
fn strokes(list: &[Stroke], steps: usize, dt: f64) -> (Vec<Vec2>, Vec<Vec2>) {
    (0..steps)
        .map(|k| {
            let t = k as f64 * dt;
            list.iter()
                .filter(|s| t >= s.start)
                .fold((Vec2::ZERO, Vec2::ZERO), |(x, v), s| {
                    let tau = ((t - s.start) / s.duration).min(1.0);
                    (
                        x + s.displacement * min_jerk(tau),
                        v + s.displacement * (min_jerk_rate(tau) / s.duration),
                    )
                })
        })
        .unzip()
}

/// The seed of other-motion trial `i` of `kind` for subject `subject` in
/// the experiment of seed `seed` (the plan's draws and the operator's noise
/// derive from it).
pub fn other_trial_seed(seed: u64, subject: usize, kind: OtherKind, i: usize) -> u64 {
    let k = OtherKind::ALL.iter().position(|&x| x == kind).unwrap_or(0);
    mix(&[seed, PURPOSE_OTHER, subject as u64, k as u64, i as u64])
}

/// The plan of the other-motion trial of seed `trial_seed`
/// ([`other_trial_seed`]) at servo period `dt` (s), and the operator's seed
/// for it: the one split of a trial's seed into the plan's draws and the
/// operator's noise.
///
/// # Errors
/// As [`OtherPlan::draw`].
pub fn trial_plan(
    kind: OtherKind,
    scene: &Scene,
    subject: &Subject,
    dt: f64,
    trial_seed: u64,
) -> Result<(OtherPlan, u64), TrialError> {
    let plan = OtherPlan::draw(kind, scene, subject, dt, mix(&[trial_seed, 0]))?;
    Ok((plan, mix(&[trial_seed, 1])))
}

/// Seed purpose of the other-motion trials (distinct from every purpose of
/// [`crate::pool`]).
pub const PURPOSE_OTHER: u64 = 20;

/// Runs `subject` through the motion of `plan` in `scene` with
/// `assistance`, at the loop of [`crate::trial::run_trial`] (1 kHz servo,
/// [`TrialConfig::sample_every`] recognition), for the plan's duration.
/// The task stands still meanwhile: goal `plan.hand.pending` stays pending
/// and nothing is acquired. Every step's label is
/// [`OTHER`](crate::operator::OTHER). The metrics hold the assistance force
/// (peak and RMS over the whole motion), the contacts and the simulated time; `completed` is true and the path error
/// is 0 (there is no path to follow).
///
/// # Errors
/// [`TrialError::Scene`] for an invalid scene, [`TrialError::Config`] for
/// a non-positive period or sampling interval.
pub fn run_other_trial(
    scene: &Scene,
    subject: &Subject,
    plan: &OtherPlan,
    assistance: &mut dyn Assistance,
    config: &TrialConfig,
    seed: u64,
) -> Result<TrialResult, TrialError> {
    scene.validate()?;
    config.check_loop()?;
    let dt = config.device.dt;
    let steps = (plan.hand.duration() / dt).round() as usize;
    assistance.reset();
    let mut lp = TrialLoop {
        device: Device::new(scene, &config.device, subject.hand_mass, plan.hand.start),
        operator: Operator::with_other(scene, subject, dt, seed, plan.hand.clone()),
        tracker: ProgressTracker::new(scene),
        assistance,
        config,
        trace: Trace {
            steps: Vec::with_capacity(if config.record_steps { steps } else { 0 }),
            samples: Vec::with_capacity(steps / config.sample_every + 1),
            events: Vec::new(),
        },
        decided: config.initial_label,
        nonfinite: 0,
        last_sample_position: None,
        heading: TrialLoop::heading(config),
    };
    let (mut force_sq, mut force_peak, mut resisting_work) = (0.0, 0.0f64, 0.0);
    for k in 0..steps {
        let position = lp.device.position();
        let velocity = lp.device.velocity();
        let force = lp
            .step(k, position, velocity, plan.hand.pending)
            .assistance_force;
        let f = force.norm();
        resisting_work += (-force.dot(velocity)).max(0.0) * dt;
        force_sq += f * f;
        force_peak = force_peak.max(f);
    }
    let metrics = TrialMetrics {
        completed: true,
        execution_time: steps as f64 * dt,
        path_error: 0.0,
        peak_assistance_force: force_peak,
        rms_assistance_force: (force_sq / steps.max(1) as f64).sqrt(),
        resisting_work,
        contacts: lp.device.contact_starts(),
        contact_steps: lp.device.steps_in_contact(),
        goal_entries: 0,
        nonfinite_assistance_steps: lp.nonfinite,
        simulated_time: steps as f64 * dt,
    };
    Ok(TrialResult {
        trace: lp.trace,
        metrics,
        operator: lp.operator.stats(),
    })
}
