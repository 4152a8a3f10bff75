//! The synthetic operator: plans sub-movements through the task, holds the
//! stylus through a compliant hand, and adapts its speed to the error it
//! perceives.
//!
//! Everything it does comes from what it perceives (the end-effector
//! position, delayed by a visual feedback latency, and the task's
//! "target acquired" events; and, for effort only, the force it feels
//! itself exert through the hand) and from its own plan. It never knows whether
//! any assistance is on: assistance forces change the end-effector motion
//! through the hand's impedance, the operator sees the result, and its
//! speed, corrections and dwell success follow from that closed loop.
//!
//! # Mechanisms and their sources
//! - **Sub-movements.** Each movement is a minimum-jerk displacement of the
//!   hand's equilibrium point (Flash & Hogan 1985, "The coordination of arm
//!   movements", J. Neurosci. 5), and successive sub-movements overlap and
//!   superpose (Flash & Henis 1991, "Arm trajectory modifications during
//!   reaching towards visual targets", J. Cogn. Neurosci. 3; Morasso &
//!   Mussa-Ivaldi 1982): the next planned sub-movement starts when the
//!   previous one has run [`Subject::overlap`] of its duration.
//! - **Plan of a path segment.** A transport reach along the nominal segment
//!   to an approach point [`Subject::align_distance`] short of the goal
//!   (following), then a homing reach into the goal (aligning): the
//!   two-component model of aiming (Woodworth 1899; Elliott, Helsen & Chua
//!   2001, "A century later: Woodworth's two-component model of goal-directed
//!   aiming", Psychol. Bull. 127). An obstacle within reach of the segment
//!   gets a detour (avoiding): from an entry point on the segment one
//!   clearance before the obstacle's projection, through three via-points on
//!   the clearance circle (`obstacle radius + end-effector radius + `
//!   [`Subject::obstacle_margin`]) at 135°, 90° and 45° from the segment
//!   direction on the side the segment passes, to an exit point one
//!   clearance after it.
//! - **Movement time.** Fitts' law in its Shannon form, T = a + b·log2(1 +
//!   D/W) (Fitts 1954; MacKenzie 1992), with W the accuracy the sub-movement
//!   needs (path tolerance, target size, obstacle margin), paced by the
//!   governor below. The legs of a detour form one via-point
//!   movement (Flash & Hogan 1985): Fitts' time is taken for the whole
//!   chain of legs and each leg gets its share by length ([`Leg::chain`]);
//!   timing each short leg on its own would make the detour a crawl of
//!   separately aimed 20 mm reaches, each paying the intercept a.
//! - **Speed–accuracy governor.** The operator keeps leaky averages ē (time
//!   constant [`Subject::governor_time`]) of the distance it perceives
//!   between the end-effector and its planned route through the segment
//!   (the polyline of the segment's nominal start, the previous goal's
//!   centre, and every leg's end): one while its current leg is a following
//!   leg, one while it is a detour leg. It paces every running path
//!   sub-movement by g = 1 + [`Subject::governor_gain`]·ē / [`Subject::path_tolerance`],
//!   with the ē of the sub-movement's own kind (the tunnel of the path and
//!   the way round the obstacle are different steering tasks: Accot & Zhai
//!   1997 find the speed set by each part's own width): the
//!   minimum-jerk phase advances at dτ/dt = 1/(T·g) at every step, so the
//!   operator slows down *during* a movement when it sees itself drift off
//!   and speeds up again when the error goes (the steering law's speed ∝
//!   tunnel width, Accot & Zhai 1997, "Beyond Fitts' law: models for
//!   trajectory-based HCI tasks", CHI; with signal-dependent noise the
//!   optimised-submovement trade-off of Meyer, Abrams, Kornblum, Wright &
//!   Smith 1988, "Optimality in human motor performance", Psychol. Rev. 95).
//!   A fixture that keeps the error small therefore lets it move faster,
//!   without the operator knowing about the fixture. (Stretching only each
//!   *new* sub-movement, by the error of the previous ones, measured against
//!   the current leg's line alone, does not work: with one transport reach
//!   per segment the fixture's effect comes one segment late, and the
//!   overlap of legs plus the feedback delay counts as error.
//!   A single ē shared by both kinds let the detour's error slow the following
//!   after it, and a route starting at the perceived start point instead of
//!   the drawn path's vertex hid the start offset from the operator.)
//! - **Corrective sub-movements.** While following or avoiding, a perceived
//!   deviation beyond the current leg's tolerance (half its Fitts width:
//!   [`Subject::path_tolerance`] following, [`Subject::obstacle_margin`]
//!   avoiding) triggers a corrective
//!   sub-movement back to the line, at most one at a time and only once the
//!   previous one's result can be seen (after the feedback delay). While
//!   homing, once all sub-movements have ended and the feedback delay has
//!   passed, a perceived position farther than [`Subject::target_margin`] of
//!   the goal radius from its centre triggers a corrective sub-movement to
//!   the centre (Meyer et al. 1988; Elliott et al. 2001). Otherwise it holds.
//! - **Visual feedback delay.** Position is perceived [`Subject::feedback_delay`]
//!   late (about 100–150 ms for visually guided corrections: Saunders & Knill
//!   2003, "Humans use continuous visual feedback from the hand to control
//!   fast reaching movements", Exp. Brain Res. 152; Keele & Posner 1968).
//! - **Dwell.** A goal counts only after the end-effector centre stays inside
//!   for the scene's dwell time; leaving resets it (the trial enforces this;
//!   the operator just sees the acquisition event, after its feedback delay,
//!   and starts the next segment [`Subject::reaction_time`] later).
//! - **Hand impedance.** The hand is a spring–damper between the planned
//!   equilibrium point and the stylus (the equilibrium-point view of Flash
//!   1987, "The control of hand equilibrium trajectories in multi-joint arm
//!   movements", Biol. Cybern. 57; Hogan 1984): F = K (x_eq − x) +
//!   B (v_eq − v), and the hand's effective mass moves with the stylus. Arm
//!   endpoint stiffness is a few hundred N/m (Mussa-Ivaldi, Hogan & Bizzi
//!   1985, J. Neurosci. 5; Tsuji, Morasso, Goto & Ito 1995, Biol. Cybern.
//!   72), so a device force of 1 N moves the hand by millimetres.
//! - **Signal-dependent noise.** Harris & Wolpert 1998 ("Signal-dependent
//!   noise determines motor planning", Nature 394): motor noise grows with the
//!   command. Two forms: (1) each sub-movement's executed displacement errs
//!   by a Gaussian with SD [`Subject::endpoint_noise`]·D/T along the movement
//!   and [`Subject::lateral_ratio`] times that across it (Meyer et al. 1988;
//!   errors elongated along the movement: Gordon, Ghilardi & Ghez 1994,
//!   Exp. Brain Res. 99); (2) a slowly wandering offset of the equilibrium
//!   point: a leaky random walk (leak [`Subject::drift_time`]) whose
//!   increments have SD [`Subject::drift_noise`]·(|v_eq| +
//!   [`Subject::drift_floor`])·√dt, i.e. proportional to the planned speed,
//!   so it grows with the distance covered and the speed.
//! - **Physiological tremor.** An 8–12 Hz narrow-band oscillation of the
//!   equilibrium point (Elble & Koller 1990, "Tremor"; McAuley & Marsden
//!   2000, "Physiological and pathological tremors and rhythmic central motor
//!   control", Brain 123): white noise through a lightly damped resonator at
//!   [`Subject::tremor_frequency`] with RMS [`Subject::tremor_amplitude`] per
//!   axis.
//!
//! - **What is felt.** Device forces (assistance, contact) reach the
//!   operator mechanically, through the hand impedance: they move the hand
//!   and so change what it then sees. The planner's cues are the perceived
//!   end-effector position and the task events (the accuracy constraint of
//!   Fitts and Meyer et al. is on the end-effector position); the force it
//!   feels itself exert is used for effort alone (next item). Not modelled:
//!   stiffening of the arm in response to felt perturbations (Burdet et al.
//!   2001, Nature 414).
//! - **Effort: letting go of a push that does nothing for the task.** The
//!   operator feels the stretch of its hand spring (equilibrium point minus
//!   stylus position, i.e. the force it exerts, smoothed over
//!   [`FELT_SMOOTHING`] so tremor and the transients of a movement are not
//!   felt), and lets go of the part across its planned motion (the
//!   direction of the superposed sub-movements' velocity; all of it while it
//!   holds still) by moving its equilibrium toward the stylus with time
//!   constant [`Subject::slack_time`]. The stylus position it feels is the
//!   present one (proprioception, through the hand), not the delayed
//!   position the planner sees. Along the movement the
//!   stretch is what drives the hand forward, and it keeps that. A
//!   controller that pays for effort does not keep pushing where the push
//!   neither moves the hand nor is needed by the task (Todorov & Jordan 2002,
//!   "Optimal feedback control as a theory of motor coordination", Nat.
//!   Neurosci. 5), and people let a robot that helps them take over part of
//!   the work (Emken, Benitez, Sideris, Bobrow & Reinkensmeyer 2007, "Motor
//!   adaptation as a greedy optimization of error and effort", J.
//!   Neurophysiol. 97, who measure it from one movement to the next; the
//!   within-movement time constant is ours). Moving freely, the hand follows
//!   its equilibrium and there is almost nothing across the movement to let
//!   go of. Held by a fixture or a field against the slow wander of its
//!   equilibrium, the operator would otherwise keep a hidden push of several
//!   millimetres of spring stretch, and the hand sprang off the path as soon
//!   as the field let go (at the detour, at the homing reach, at an
//!   acquisition). It reads the force, not whether assistance is on: a
//!   contact with the obstacle is let go of in the same way.
//!
//! # Ground-truth labels
//! Every servo step carries one class index ([`FOLLOWING`], [`ALIGNING`],
//! [`AVOIDING`], [`STOPPING`], the order of the paper's Table 2):
//! - while at least one sub-movement is running, the label of the one that
//!   contributes the largest planned speed |D|·ṡ(τ)/T at that instant (the
//!   later one on a tie): transport reaches along a path segment and their
//!   corrections are *following*; reaches to and from the via-points beside
//!   an obstacle and their corrections are *avoiding*; the homing reach into
//!   a goal (object, destination, or the home zone) and the corrective
//!   sub-movements into it are *aligning*. Overlapping sub-movements
//!   superpose (Flash & Henis 1991), so during an overlap the motion one
//!   sees is mostly the dominant one's. (Labelling by the most recently
//!   *started* sub-movement instead switches to *aligning* while the
//!   transport reach is still at about 70 % of its peak speed, 30–45 mm
//!   from the goal, so the first part of every "aligning" stretch would be
//!   the transport's deceleration, indistinguishable from following.)
//! - while homing with nothing running but the operator not yet content
//!   (waiting to see the result of a correction, or about to correct):
//!   *aligning*;
//! - otherwise (before the start, holding still in a goal during the dwell,
//!   the reaction before the next segment, the final stop): *stopping*.
//!
//! An operator performing a motion that is none of the four
//! ([`Operator::with_other`], [`crate::other_motion`]) labels every step
//! [`OTHER`].

use intent_core::geometry::{closest_point_on_segment, normalize, Vector};
use intent_core::Vec2;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

use crate::scene::{Goal, Scene};

pub use intent_system::classes::{
    ALIGNING, AVOIDING, CLASS_NAMES, FOLLOWING, NUM_CLASSES, STOPPING,
};

/// Ground-truth label index of a motion that is none of the four classes
/// (one past the last class, the recogniser's `unknown` index).
pub const OTHER: usize = NUM_CLASSES;

/// Number of ground-truth labels: the four classes and [`OTHER`].
pub const NUM_LABELS: usize = NUM_CLASSES + 1;

/// Label names in index order: the four classes, then "other".
pub const LABEL_NAMES: [&str; NUM_LABELS] =
    ["following", "aligning", "avoiding", "stopping", "other"];

/// An open-loop plan of the hand's equilibrium point, relative to where the
/// stylus rests when it starts, at every servo step: what the operator
/// performs instead of the task ([`Operator::with_other`]; the motions
/// that are none of the four are drawn by [`crate::other_motion`]).
#[derive(Clone, Debug, PartialEq)]
pub struct EquilibriumPlan {
    /// Where the stylus rests when it starts, m.
    pub start: Vec2,
    /// The goal the task waits for meanwhile (index into [`Scene::goals`]).
    pub pending: usize,
    /// Servo period of the plan, s.
    pub dt: f64,
    /// Planned equilibrium offset from `start` per servo step, m.
    pub offsets: Vec<Vec2>,
    /// Planned equilibrium velocity per servo step, m/s.
    pub velocities: Vec<Vec2>,
}

impl EquilibriumPlan {
    /// The planned (offset m, velocity m/s) at time `t` (s) from the start;
    /// the last step's offset at rest after the end.
    pub fn at(&self, t: f64) -> (Vec2, Vec2) {
        let k = (t / self.dt).round().max(0.0) as usize;
        match (self.offsets.get(k), self.velocities.get(k)) {
            (Some(&x), Some(&v)) => (x, v),
            _ => (
                self.offsets.last().copied().unwrap_or(Vec2::ZERO),
                Vec2::ZERO,
            ),
        }
    }

    /// Duration of the plan, s.
    pub fn duration(&self) -> f64 {
        self.offsets.len() as f64 * self.dt
    }
}

/// Parameters of one synthetic subject. SI units; see the module docs for
/// what each mechanism is and where it comes from.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Subject {
    /// Label, e.g. "subject 1".
    pub name: String,
    /// Effective hand mass moving with the stylus, kg.
    pub hand_mass: f64,
    /// Hand endpoint stiffness, N/m.
    pub hand_stiffness: f64,
    /// Hand endpoint damping, N·s/m.
    pub hand_damping: f64,
    /// Fitts intercept a, s.
    pub fitts_a: f64,
    /// Fitts slope b, s/bit.
    pub fitts_b: f64,
    /// Fraction of a planned sub-movement's duration after which the next
    /// planned one starts (0 < overlap ≤ 1).
    pub overlap: f64,
    /// Visual feedback latency, s.
    pub feedback_delay: f64,
    /// Time from perceiving a goal acquired to starting the next segment, s.
    pub reaction_time: f64,
    /// Rest at the origin before the first movement, s.
    pub start_delay: f64,
    /// Endpoint noise coefficient k, s: SD of the along-movement endpoint
    /// error is k·D/T (m).
    pub endpoint_noise: f64,
    /// Ratio of the across-movement to the along-movement endpoint SD.
    pub lateral_ratio: f64,
    /// Wander coefficient σ, √s: the equilibrium offset is a leaky random
    /// walk with increments of SD σ·(|v_eq| + drift_floor)·√dt (m), so a
    /// movement of length D and duration T ≪ drift_time wanders by about
    /// σ·D/√T, and steady motion at speed v by σ·v·√(drift_time/2).
    pub drift_noise: f64,
    /// Speed-equivalent floor of the wander at rest, m/s.
    pub drift_floor: f64,
    /// Leak time constant of the wander, s.
    pub drift_time: f64,
    /// RMS of the tremor of the equilibrium point per axis, m.
    pub tremor_amplitude: f64,
    /// Tremor centre frequency, Hz (8–12).
    pub tremor_frequency: f64,
    /// Perceived deviation from the intended line that triggers a
    /// correction while following or avoiding, m; also the Fitts width
    /// (W = 2·tolerance) of transport reaches.
    pub path_tolerance: f64,
    /// Fraction of a goal's radius the operator wants to be within before
    /// it holds still.
    pub target_margin: f64,
    /// Clearance the operator keeps beyond contact with an obstacle, m.
    pub obstacle_margin: f64,
    /// Distance before a goal's centre where the transport reach ends and
    /// the homing reach begins, m.
    pub align_distance: f64,
    /// Governor gain: duration factor per unit of ē / path_tolerance.
    pub governor_gain: f64,
    /// Time constant of the governor's perceived-deviation average, s.
    pub governor_time: f64,
    /// Time constant, s, with which the operator lets go of the force it
    /// feels itself exert across its planned motion (module docs,
    /// "Effort"); 0, negative or not finite: never. With the felt smoothing
    /// [`FELT_SMOOTHING`] it makes a second-order loop with damping ratio
    /// ½·√(slack_time / FELT_SMOOTHING): 0.79 at the default 0.5 s; values
    /// well below [`FELT_SMOOTHING`] make the equilibrium ring.
    #[serde(default = "default_slack_time")]
    pub slack_time: f64,
}

/// [`Subject::slack_time`] of [`Subject::base`], s (for subjects written
/// before the field existed).
fn default_slack_time() -> f64 {
    0.5
}

impl Subject {
    /// The base subject the four paper subjects vary (values are ours,
    /// chosen to give the paper's order of time and error unassisted).
    ///
    /// Hand stiffness 150 N/m: a light precision grip on a stylus, below the
    /// few hundred N/m of a braced arm holding a handle (Mussa-Ivaldi, Hogan
    /// & Bizzi 1985), which are an upper bound. The wander (drift_noise
    /// 0.15 √s, drift_time 4 s, smoothed over [`DRIFT_SMOOTHING`]) and the
    /// Fitts slope (0.675 s/bit) were set in the experiment's tuning
    /// (docs/evidence.md): a rougher, faster-leaking wander made following windows look
    /// like detours and held recognition near 80 %.
    ///
    /// The governor averages the perceived deviation over 3 s, about one
    /// path segment, so its pace follows the error the operator has been
    /// making on this and the last segment rather than the swing of each
    /// reach, and its gain is 4 (g = 2 at a quarter of the path tolerance,
    /// 3.75 mm): the speed of steering through a tunnel is proportional to
    /// its width (Accot & Zhai 1997), and people keep their speed down while
    /// they see themselves miss. Averaged over 1 s, a gain above 2 makes the
    /// pace swing within a reach and costs 4–10 points of held-out window
    /// accuracy; averaged over 3 s, gain 4 costs about one.
    /// The operator wants to be within 30 % of a goal's radius (2.4 mm of
    /// 8 mm) before it holds still, the care of the paper's expert user, and
    /// that also sets the Fitts width of its homing reach.
    pub fn base(name: &str) -> Self {
        Subject {
            name: name.to_string(),
            hand_mass: 0.5,
            hand_stiffness: 150.0,
            hand_damping: 10.0,
            fitts_a: 0.30,
            fitts_b: 0.675,
            overlap: 0.7,
            feedback_delay: 0.12,
            reaction_time: 0.25,
            start_delay: 1.0,
            endpoint_noise: 0.05,
            lateral_ratio: 0.5,
            drift_noise: 0.15,
            drift_floor: 0.005,
            drift_time: 4.0,
            tremor_amplitude: 0.15e-3,
            tremor_frequency: 10.0,
            path_tolerance: 0.015,
            target_margin: 0.3,
            obstacle_margin: 0.010,
            align_distance: 0.015,
            governor_gain: 4.0,
            governor_time: 3.0,
            slack_time: default_slack_time(),
        }
    }

    /// The four subjects of the experiment: different speed (Fitts slope),
    /// noise and tremor frequency.
    pub fn paper_subjects() -> Vec<Subject> {
        let mut s = Vec::with_capacity(4);
        let mut a = Subject::base("subject 1");
        a.tremor_frequency = 9.0;
        s.push(a);
        let mut b = Subject::base("subject 2");
        b.fitts_b = 0.63;
        b.drift_noise = 0.13;
        b.endpoint_noise = 0.04;
        b.tremor_frequency = 10.5;
        s.push(b);
        let mut c = Subject::base("subject 3");
        c.fitts_b = 0.75;
        c.drift_noise = 0.17;
        c.endpoint_noise = 0.06;
        c.tremor_amplitude = 0.2e-3;
        c.tremor_frequency = 8.5;
        s.push(c);
        let mut d = Subject::base("subject 4");
        d.fitts_b = 0.66;
        d.drift_noise = 0.15;
        d.endpoint_noise = 0.05;
        d.tremor_frequency = 11.5;
        s.push(d);
        s
    }
}

/// Shortest rest at the origin before the first movement that
/// [`Subject::validate`] accepts, s. The task starts with a rest (1 s for
/// [`Subject::base`]), and the experiment's recognition table takes its
/// stopping windows from it: a window of 10 frames of 16 samples at a hop of
/// 8 covers 16 + 9·8 = 88 samples at 100 Hz, 0.88 s, and a shorter rest holds
/// no such window. This is a constraint of the task, not of the person.
pub const MIN_START_DELAY: f64 = 0.88;

/// Why a subject's parameters are not usable.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SubjectError {
    /// A parameter is not finite or outside the range [`Subject::validate`]
    /// accepts.
    #[error("subject {name:?}: {field} {message}")]
    Invalid {
        /// The subject's name.
        name: String,
        /// The offending field, e.g. `tremor_frequency`.
        field: &'static str,
        /// What is wrong with it, e.g. `must be in [3, 15] (got 40)`.
        message: String,
    },
}

impl Subject {
    /// Checks that every parameter is finite and in a sane range, so that a
    /// subject drawn or read from a file gives a well-posed trial.
    ///
    /// The ranges (SI units) are wide bounds on what the mechanisms in the
    /// module docs are meant for, not the population's ranges
    /// ([`crate::population`]):
    /// - `hand_mass` in (0, 5] kg, `hand_stiffness` in (0, 2000] N/m (a braced
    ///   arm is a few hundred N/m: Mussa-Ivaldi, Hogan & Bizzi 1985),
    ///   `hand_damping` in [0, 200] N·s/m;
    /// - `fitts_a` in [0, 2] s, `fitts_b` in (0, 3] s/bit, `overlap` in (0, 1];
    /// - `feedback_delay` in [0, 0.5] s, `reaction_time` in [0, 2] s,
    ///   `start_delay` from [`MIN_START_DELAY`] to 60 s (a task constraint:
    ///   the rest before the start must hold the experiment's stopping
    ///   windows);
    /// - `endpoint_noise` in [0, 0.5] s, `lateral_ratio` in [0, 2],
    ///   `drift_noise` in [0, 2] √s, `drift_floor` in [0, 0.1] m/s,
    ///   `drift_time` in (0, 1000] s;
    /// - `tremor_amplitude` in [0, 5] mm, `tremor_frequency` in [3, 15] Hz
    ///   (physiological tremor 8–12 Hz, pathological tremors down to 3 Hz:
    ///   McAuley & Marsden 2000);
    /// - `path_tolerance` in (0, 0.1] m, `target_margin` in (0, 1],
    ///   `obstacle_margin` in [0, 0.05] m, `align_distance` in [0, 0.1] m;
    /// - `governor_gain` in [0, 100], `governor_time` in (0, 60] s;
    /// - `slack_time` 0 (never let go) or in [0.05, 60] s: below a quarter
    ///   of [`FELT_SMOOTHING`] the let-go loop's damping ratio falls under
    ///   0.25 and the equilibrium rings.
    ///
    /// # Errors
    /// [`SubjectError::Invalid`] naming the first offending field.
    pub fn validate(&self) -> Result<(), SubjectError> {
        // (field, value, lower bound, lower bound included, upper bound)
        let checks: [(&'static str, f64, f64, bool, f64); 23] = [
            ("hand_mass", self.hand_mass, 0.0, false, 5.0),
            ("hand_stiffness", self.hand_stiffness, 0.0, false, 2000.0),
            ("hand_damping", self.hand_damping, 0.0, true, 200.0),
            ("fitts_a", self.fitts_a, 0.0, true, 2.0),
            ("fitts_b", self.fitts_b, 0.0, false, 3.0),
            ("overlap", self.overlap, 0.0, false, 1.0),
            ("feedback_delay", self.feedback_delay, 0.0, true, 0.5),
            ("reaction_time", self.reaction_time, 0.0, true, 2.0),
            ("start_delay", self.start_delay, MIN_START_DELAY, true, 60.0),
            ("endpoint_noise", self.endpoint_noise, 0.0, true, 0.5),
            ("lateral_ratio", self.lateral_ratio, 0.0, true, 2.0),
            ("drift_noise", self.drift_noise, 0.0, true, 2.0),
            ("drift_floor", self.drift_floor, 0.0, true, 0.1),
            ("drift_time", self.drift_time, 0.0, false, 1000.0),
            ("tremor_amplitude", self.tremor_amplitude, 0.0, true, 5e-3),
            ("tremor_frequency", self.tremor_frequency, 3.0, true, 15.0),
            ("path_tolerance", self.path_tolerance, 0.0, false, 0.1),
            ("target_margin", self.target_margin, 0.0, false, 1.0),
            ("obstacle_margin", self.obstacle_margin, 0.0, true, 0.05),
            ("align_distance", self.align_distance, 0.0, true, 0.1),
            ("governor_gain", self.governor_gain, 0.0, true, 100.0),
            ("governor_time", self.governor_time, 0.0, false, 60.0),
            ("slack_time", self.slack_time, 0.0, true, 60.0),
        ];
        let invalid = |field, message: String| SubjectError::Invalid {
            name: self.name.clone(),
            field,
            message,
        };
        for (field, v, lo, lo_included, hi) in checks {
            let above = if lo_included { v >= lo } else { v > lo };
            if !(v.is_finite() && above && v <= hi) {
                let open = if lo_included { '[' } else { '(' };
                return Err(invalid(
                    field,
                    format!("must be in {open}{lo}, {hi}] (got {v})"),
                ));
            }
        }
        let min_slack = 0.25 * FELT_SMOOTHING;
        if self.slack_time != 0.0 && self.slack_time < min_slack {
            return Err(invalid(
                "slack_time",
                format!(
                    "must be 0 (never let go) or >= {min_slack} s (got {}): \
                     shorter makes the equilibrium ring",
                    self.slack_time
                ),
            ));
        }
        Ok(())
    }
}

/// What the operator senses at one servo step.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Sensed {
    /// End-effector position now, m (the hand is mechanically coupled to it;
    /// the planner sees it only after the feedback delay).
    pub position: Vec2,
    /// End-effector velocity now, m/s.
    pub velocity: Vec2,
    /// How many goals the task has counted as acquired so far.
    pub goals_acquired: usize,
}

/// The operator's output at one servo step.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Command {
    /// Force the hand applies to the stylus, N.
    pub force: Vec2,
    /// Ground-truth intent class of this step.
    pub label: usize,
    /// The hand's equilibrium point (plan, moved by what the operator let go
    /// of, + noise + tremor), m.
    pub equilibrium: Vec2,
}

/// Counts of what the operator did in a trial.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct OperatorStats {
    /// Planned (non-corrective) sub-movements started.
    pub planned: usize,
    /// Corrective sub-movements started.
    pub corrections: usize,
}

#[derive(Clone, Copy, Debug)]
struct SubMovement {
    /// Serial number, to find the leg whose progress schedules the next.
    id: u64,
    /// Normalised time τ ∈ [0, 1] of the minimum-jerk profile.
    tau: f64,
    /// Fitts' duration at the governor's factor 1, s.
    duration: f64,
    displacement: Vec2,
    label: usize,
    corrective: bool,
    /// Paced by the speed–accuracy governor (path movements) or not (homing).
    governed: bool,
}

impl SubMovement {
    /// The duration factor this sub-movement runs at, given the governor's
    /// `pace` for following (0) and avoiding (1): 1 if not governed.
    fn pace(&self, pace: [f64; 2]) -> f64 {
        match (self.governed, self.label) {
            (false, _) => 1.0,
            (true, AVOIDING) => pace[1],
            (true, _) => pace[0],
        }
    }
}

/// The planned part of the equilibrium point at one step.
struct Superposed {
    /// Base plus the running sub-movements' displacements so far, m.
    position: Vec2,
    /// Their superposed planned velocity, m/s.
    velocity: Vec2,
    /// Label of the sub-movement with the largest planned speed, if any runs.
    dominant: Option<usize>,
}

/// Minimum-jerk position profile s(τ) = 10τ³ − 15τ⁴ + 6τ⁵ (Flash & Hogan 1985).
pub fn min_jerk(tau: f64) -> f64 {
    let t = tau.clamp(0.0, 1.0);
    t * t * t * (10.0 + t * (-15.0 + 6.0 * t))
}

/// Derivative ds/dτ = 30τ²(1 − τ)² of [`min_jerk`].
pub fn min_jerk_rate(tau: f64) -> f64 {
    if !(0.0..=1.0).contains(&tau) {
        return 0.0;
    }
    30.0 * tau * tau * (1.0 - tau) * (1.0 - tau)
}

/// Fitts' movement time in the Shannon form, a + b·log2(1 + D/W) (s).
pub fn fitts_time(a: f64, b: f64, distance: f64, width: f64) -> f64 {
    a + b * (1.0 + distance.max(0.0) / width.max(1e-6)).log2()
}

/// One planned leg: a sub-movement to an intended via-point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Leg {
    /// Intended end point, m.
    pub to: Vec2,
    /// Class of the leg.
    pub label: usize,
    /// Fitts width for its duration, m.
    pub width: f64,
    /// Length of the via-point chain the leg belongs to, m, or 0 for a leg
    /// timed on its own. A chained leg of length D gets the share D/L of
    /// Fitts' time for the whole chain of length L: a movement through
    /// via-points is planned as one movement (Flash & Hogan 1985, via-point
    /// movements), not as a string of separately aimed reaches.
    pub chain: f64,
}

/// (cos, sin) of the detour via-points' angles from the segment direction
/// (135°, 90°, 45°): three points on the clearance circle; the chords
/// between them stay within cos 22.5° ≈ 0.92 of the clearance.
const DETOUR_ARC: [(f64, f64); 3] = [
    (
        -core::f64::consts::FRAC_1_SQRT_2,
        core::f64::consts::FRAC_1_SQRT_2,
    ),
    (0.0, 1.0),
    (
        core::f64::consts::FRAC_1_SQRT_2,
        core::f64::consts::FRAC_1_SQRT_2,
    ),
];

/// Which classes the operator's plan produces in `scene` for any of
/// `subjects` (indexed by class): stopping always (the rest before the
/// start and every dwell), the others when a planned leg of some segment
/// has that label: following for a transport reach, aligning for a homing
/// reach, avoiding only when a segment detours round an obstacle. A scene
/// whose obstacles all lie clear of the path has no avoiding.
pub fn classes_that_occur(scene: &Scene, subjects: &[Subject]) -> [bool; NUM_CLASSES] {
    let mut occurs = [false; NUM_CLASSES];
    occurs[STOPPING] = true;
    let path = scene.nominal_path();
    for subject in subjects {
        for (goal, &from) in scene.goals().iter().zip(&path) {
            for leg in plan_segment(scene, subject, from, goal) {
                if let Some(o) = occurs.get_mut(leg.label) {
                    *o = true;
                }
            }
        }
    }
    occurs
}

/// The legs the operator plans for the path segment from `from` to `goal`
/// (module docs: transport, detour around obstacles, homing).
pub fn plan_segment(scene: &Scene, subject: &Subject, from: Vec2, goal: &Goal) -> Vec<Leg> {
    let mut legs = Vec::new();
    let Some(u) = normalize(goal.center - from) else {
        legs.push(homing_leg(subject, goal));
        return legs;
    };
    let segment = Segment {
        from,
        to: goal.center,
        u,
        length: (goal.center - from).norm(),
    };
    let mut cursor = 0.0;
    for obstacle in blocking_obstacles(scene, subject, &segment) {
        let entry = (obstacle.along - obstacle.clearance).max(cursor);
        if entry > cursor + subject.path_tolerance {
            legs.push(following_leg(subject, from + u * entry));
        }
        cursor = push_detour(&mut legs, subject, &segment, &obstacle, entry);
    }
    let approach = (segment.length - subject.align_distance).max(cursor);
    if approach > cursor + subject.path_tolerance {
        legs.push(following_leg(subject, from + u * approach));
    }
    legs.push(homing_leg(subject, goal));
    legs
}

/// A straight path segment of the plan.
#[derive(Clone, Copy)]
struct Segment {
    /// Start, m.
    from: Vec2,
    /// End, m.
    to: Vec2,
    /// Unit direction.
    u: Vec2,
    /// Length, m.
    length: f64,
}

/// An obstacle within reach of a segment, which the plan detours round.
struct Blocking {
    /// Distance along the segment of the obstacle centre's projection, m.
    along: f64,
    /// Obstacle centre, m.
    center: Vec2,
    /// Unit normal of the segment on the side the detour passes.
    side: Vec2,
    /// Radius of the clearance circle the detour's via-points lie on, m.
    clearance: f64,
}

/// The obstacles within reach of `segment`'s interior, in order along it.
fn blocking_obstacles(scene: &Scene, subject: &Subject, segment: &Segment) -> Vec<Blocking> {
    let Segment {
        from,
        to,
        u,
        length,
    } = *segment;
    let n = u.perp();
    let mut blocking: Vec<Blocking> = scene
        .obstacles
        .iter()
        .filter_map(|o| {
            let clearance = o.radius + scene.end_effector_radius + subject.obstacle_margin;
            let (q, s) = closest_point_on_segment(o.center, from, to);
            let along = s * length;
            let interior = along > 0.0 && along < length;
            ((o.center - q).norm() < clearance && interior).then(|| {
                // Pass on the side of the segment (the shorter detour).
                let side = if (q - o.center).dot(n) >= 0.0 { n } else { -n };
                Blocking {
                    along,
                    center: o.center,
                    side,
                    clearance,
                }
            })
        })
        .collect();
    blocking.sort_by(|a, b| a.along.total_cmp(&b.along));
    blocking
}

/// Appends the detour round `obstacle` to `legs`: from the entry point
/// `entry` (m along `segment`) through the via-points on the clearance
/// circle to the exit point, all legs one via-point movement. Returns the
/// exit point's distance along the segment, m.
fn push_detour(
    legs: &mut Vec<Leg>,
    subject: &Subject,
    segment: &Segment,
    obstacle: &Blocking,
    entry: f64,
) -> f64 {
    let Segment {
        from, u, length, ..
    } = *segment;
    let avoid_w = 2.0 * subject.obstacle_margin;
    let first = legs.len();
    let mut prev = from + u * entry;
    let mut chain = 0.0;
    for (c, s) in DETOUR_ARC {
        let to = obstacle.center + (u * c + obstacle.side * s) * obstacle.clearance;
        chain += (to - prev).norm();
        prev = to;
        legs.push(Leg {
            to,
            label: AVOIDING,
            width: avoid_w,
            chain: 0.0,
        });
    }
    let exit = (obstacle.along + obstacle.clearance).min(length);
    chain += (from + u * exit - prev).norm();
    legs.push(Leg {
        to: from + u * exit,
        label: AVOIDING,
        width: avoid_w,
        chain: 0.0,
    });
    for leg in &mut legs[first..] {
        leg.chain = chain;
    }
    exit
}

/// A transport reach along the segment to `to` (m), timed on its own.
fn following_leg(subject: &Subject, to: Vec2) -> Leg {
    Leg {
        to,
        label: FOLLOWING,
        width: 2.0 * subject.path_tolerance,
        chain: 0.0,
    }
}

/// The homing reach into `goal`'s centre, as wide as the operator's
/// target margin.
fn homing_leg(subject: &Subject, goal: &Goal) -> Leg {
    Leg {
        to: goal.center,
        label: ALIGNING,
        width: 2.0 * subject.target_margin * goal.radius,
        chain: 0.0,
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Mode {
    /// Before the start or after an acquisition: waiting to plan the next segment.
    Waiting { until_step: u64 },
    /// Executing the planned legs of a segment.
    Transport,
    /// All legs started; the homing reach and its corrections.
    Homing { content: bool },
    /// The last goal has been acquired.
    Done,
}

/// Second-order narrow-band tremor generator for one axis.
#[derive(Clone, Copy, Debug, Default)]
struct Resonator {
    x: f64,
    v: f64,
}

/// Time constant of the stage that smooths the wander, s. It removes the
/// white-noise roughness of the walk above about 0.4 Hz without changing its
/// slow course: reaching deviations are smooth, low-frequency departures
/// from the straight line (hand paths are straight or gently curved: Morasso
/// 1981, Exp. Brain Res. 42; Flash & Hogan 1985), at most about one sideways
/// swing over a 1–2 s reach, not a jitter of lateral velocity. A walk of
/// increment intensity σ·v smoothed over τ has a lateral velocity of RMS
/// σ·v/√(2τ) per axis: 0.17 of the forward speed at τ = 0.4 s, against 0.27
/// at 0.15 s and about the forward speed itself at 50 ms, where following
/// looks like the sideways motion of a detour. Its position wander (set by
/// the leak) hardly depends on τ: unassisted path error differs by under
/// 0.5 mm between 0.15 s and 0.4 s, while held-out window accuracy is
/// 89–92 % at 0.15 s and 93–98 % at 0.4 s over tuning seeds 0–9 (the
/// docs/evidence.md's tuning notes).
const DRIFT_SMOOTHING: f64 = 0.4;

/// Time constant, s, of the smoothing of the felt hand-spring stretch
/// ([`Subject::slack_time`]): slower than tremor (8–12 Hz) and the rise of a
/// sub-movement, faster than the wander.
pub const FELT_SMOOTHING: f64 = 0.2;

/// Damping ratio of the tremor resonator: Q = 1/(2ζ) = 5, a peak about 2 Hz
/// wide, like the 8–12 Hz band of physiological tremor.
const TREMOR_DAMPING_RATIO: f64 = 0.1;

/// The synthetic operator of one trial.
pub struct Operator {
    subject: Subject,
    scene: Scene,
    goals: Vec<Goal>,
    path: Vec<Vec2>,
    rng: ChaCha8Rng,
    dt: f64,
    step: u64,
    history: Vec<(Vec2, usize)>,
    mode: Mode,
    goal_index: usize,
    legs: Vec<Leg>,
    /// The segment's planned route: its start and every leg's end point.
    route: Vec<Vec2>,
    next_leg: usize,
    /// Serial of the last planned leg started, if any.
    leg_id: Option<u64>,
    next_id: u64,
    last_via: Vec2,
    current_line: (Vec2, Vec2),
    current_label: usize,
    current_tolerance: f64,
    base: Vec2,
    active: Vec<SubMovement>,
    last_end_time: f64,
    correction_ready_time: f64,
    /// Leaky averages of the perceived off-route distance while following
    /// and while avoiding, m.
    deviation_avg: [f64; 2],
    drift: Vec2,
    drift_source: Vec2,
    /// The felt hand-spring stretch, smoothed over [`FELT_SMOOTHING`], m.
    felt: Vec2,
    tremor: [Resonator; 2],
    stats: OperatorStats,
    /// A motion that is none of the four, instead of the task
    /// ([`Operator::with_other`]).
    other: Option<Box<EquilibriumPlan>>,
    /// A change of mind to come ([`Operator::change_mind`]).
    change: Option<MindChange>,
    /// After a change of mind, the sub-movement of the old plan that was
    /// under way: while it runs the operator is turning, not steering.
    turning: Option<u64>,
}

/// A change of mind during the first reach ([`Operator::change_mind`]).
#[derive(Clone, Copy, Debug)]
struct MindChange {
    /// The goal the operator turns to.
    goal: Goal,
    /// When, as a fraction of the first reach's nominal Fitts time.
    fraction: f64,
    /// When, s (set once the first reach starts).
    at: Option<f64>,
}

impl Operator {
    /// A fresh operator at rest at the scene's origin, with its own seeded
    /// noise (ChaCha8: the same seed gives the same stream on every
    /// platform and `rand` version).
    pub fn new(scene: &Scene, subject: &Subject, dt: f64, seed: u64) -> Self {
        let delay_steps = (subject.feedback_delay / dt).round().max(0.0) as usize;
        let reaction_steps = (subject.start_delay / dt).round().max(0.0) as u64;
        Operator {
            subject: subject.clone(),
            scene: scene.clone(),
            goals: scene.goals(),
            path: scene.nominal_path(),
            rng: ChaCha8Rng::seed_from_u64(seed),
            dt,
            step: 0,
            history: vec![(scene.origin, 0); delay_steps.max(1)],
            mode: Mode::Waiting {
                until_step: reaction_steps,
            },
            goal_index: 0,
            legs: Vec::new(),
            route: Vec::new(),
            next_leg: 0,
            leg_id: None,
            next_id: 0,
            last_via: scene.origin,
            current_line: (scene.origin, scene.origin),
            current_label: STOPPING,
            current_tolerance: subject.path_tolerance,
            base: scene.origin,
            active: Vec::with_capacity(8),
            last_end_time: 0.0,
            correction_ready_time: 0.0,
            deviation_avg: [0.0; 2],
            drift: Vec2::ZERO,
            drift_source: Vec2::ZERO,
            felt: Vec2::ZERO,
            tremor: [Resonator::default(); 2],
            stats: OperatorStats::default(),
            other: None,
            change: None,
            turning: None,
        }
    }

    /// Schedules a change of mind: `fraction` of the way through the
    /// nominal duration of the first reach (Fitts' time for the distance
    /// from the origin to the first goal at the goal's width, counted from
    /// the reach's start), the first goal becomes `goal`. The operator then
    /// plans the segment into `goal` from the end point of the legs already
    /// planned and starts it at once, superposed on the movement under way,
    /// which runs on unchanged: the superposition Flash & Henis (1991)
    /// found in people's responses to a target that jumps mid-reach
    /// (Henis & Flash 1995, "Mechanisms underlying the generation of
    /// averaged modified trajectories", Biol. Cybern. 72).
    pub fn change_mind(&mut self, goal: Goal, fraction: f64) {
        self.change = Some(MindChange {
            goal,
            fraction,
            at: None,
        });
    }

    /// A fresh operator at rest at `plan.start` that performs `plan`, a
    /// motion that is none of the four ([`crate::other_motion`]), instead
    /// of the task: the same hand, wander, tremor and letting go as
    /// [`Operator::new`] with the same `seed`, its equilibrium moved along
    /// the plan, every step labelled [`OTHER`].
    pub fn with_other(
        scene: &Scene,
        subject: &Subject,
        dt: f64,
        seed: u64,
        plan: EquilibriumPlan,
    ) -> Self {
        let mut op = Self::new(scene, subject, dt, seed);
        op.base = plan.start;
        op.last_via = plan.start;
        op.current_line = (plan.start, plan.start);
        op.history.fill((plan.start, plan.pending));
        op.goal_index = plan.pending;
        op.mode = Mode::Done;
        op.other = Some(Box::new(plan));
        op
    }

    /// What the operator has done so far.
    pub fn stats(&self) -> OperatorStats {
        self.stats
    }

    /// The subject's parameters.
    pub fn subject(&self) -> &Subject {
        &self.subject
    }

    /// The governor's current duration factor g ≥ 1 for a sub-movement of
    /// class `label` (avoiding: the detour's ē; any other class: the path's).
    pub fn governor_factor(&self, label: usize) -> f64 {
        let e = if label == AVOIDING {
            self.deviation_avg[1]
        } else {
            self.deviation_avg[0]
        };
        1.0 + self.subject.governor_gain * e / self.subject.path_tolerance
    }

    fn gauss(&mut self) -> f64 {
        StandardNormal.sample(&mut self.rng)
    }

    fn start(
        &mut self,
        displacement: Vec2,
        width: f64,
        label: usize,
        corrective: bool,
        chain: f64,
    ) {
        let d = displacement.norm();
        // The governor paces path movements (following, avoiding); homing
        // into a goal is paced by the goal's size alone.
        let governed = label != ALIGNING;
        let pace = if governed {
            self.governor_factor(label)
        } else {
            1.0
        };
        let duration = if chain > d {
            fitts_time(self.subject.fitts_a, self.subject.fitts_b, chain, width) * (d / chain)
        } else {
            fitts_time(self.subject.fitts_a, self.subject.fitts_b, d, width)
        };
        // Signal-dependent endpoint noise, SD ∝ mean speed D/T (Meyer et al.
        // 1988), at the pace the movement starts with.
        let sd = self.subject.endpoint_noise * d / (duration * pace);
        let (along, across) = (
            self.gauss() * sd,
            self.gauss() * sd * self.subject.lateral_ratio,
        );
        let executed = match normalize(displacement) {
            Some(u) => displacement + u * along + u.perp() * across,
            None => displacement,
        };
        let id = self.next_id;
        self.next_id += 1;
        self.active.push(SubMovement {
            id,
            tau: 0.0,
            duration,
            displacement: executed,
            label,
            corrective,
            governed,
        });
        if corrective {
            self.stats.corrections += 1;
            // Set again when it ends: its result is seen a feedback delay later.
            self.correction_ready_time = f64::INFINITY;
        } else {
            self.stats.planned += 1;
            self.leg_id = Some(id);
        }
    }

    fn begin_segment(&mut self, perceived: Vec2) {
        let Some(goal) = self.goals.get(self.goal_index).copied() else {
            self.mode = Mode::Done;
            return;
        };
        let from = self.path.get(self.goal_index).copied().unwrap_or(perceived);
        self.legs = plan_segment(&self.scene, &self.subject, from, &goal);
        self.route.clear();
        self.route.push(from);
        self.route.extend(self.legs.iter().map(|l| l.to));
        self.next_leg = 0;
        self.last_via = perceived;
        self.leg_id = None;
        self.mode = Mode::Transport;
    }

    /// Advances the operator by one servo step at time `t` (s).
    pub fn step(&mut self, t: f64, sensed: Sensed) -> Command {
        let (perceived, perceived_acquired) = self.perceive(sensed);
        // The pace is read once, before planning updates the governor's
        // averages: the running sub-movements advance and contribute at the
        // same pace within a step.
        let pace = [
            self.governor_factor(FOLLOWING),
            self.governor_factor(AVOIDING),
        ];
        self.advance(t, pace);
        self.apply_change_of_mind(t, perceived);
        self.plan(t, perceived, perceived_acquired);
        let planned = self.superposed(pace);
        let (mut x_eq, mut v_eq) = (planned.position, planned.velocity);
        let mut label = match (planned.dominant, self.mode) {
            (Some(l), _) => l,
            (None, Mode::Homing { content: false }) => ALIGNING,
            _ => STOPPING,
        };
        if let Some(plan) = &self.other {
            let (offset, velocity) = plan.at(t);
            x_eq += offset;
            v_eq += velocity;
            label = OTHER;
        }
        self.wander(v_eq);
        let tremor = self.tremor_offset();
        let equilibrium = x_eq + self.drift + tremor;
        // Across the planned motion (the superposed sub-movements' velocity):
        // along it the stretch drives the hand; at rest, all of it.
        let heading = normalize(v_eq).unwrap_or(Vec2::ZERO);
        self.let_go(equilibrium - sensed.position, heading);
        let force = (equilibrium - sensed.position) * self.subject.hand_stiffness
            + (v_eq - sensed.velocity) * self.subject.hand_damping;
        Command {
            force,
            label,
            equilibrium,
        }
    }

    /// Perception through the feedback delay: records what is sensed now and
    /// returns the position (m) and acquisition count sensed one delay ago.
    fn perceive(&mut self, sensed: Sensed) -> (Vec2, usize) {
        let slot = (self.step as usize) % self.history.len();
        let seen = self.history[slot];
        self.history[slot] = (sensed.position, sensed.goals_acquired);
        self.step += 1;
        seen
    }

    /// Advances the running sub-movements by one step, the governed ones at
    /// `pace` (module docs), and retires the finished ones into the base.
    fn advance(&mut self, t: f64, pace: [f64; 2]) {
        let mut finished = false;
        for m in &mut self.active {
            let factor = m.pace(pace);
            m.tau = (m.tau + self.dt / (m.duration * factor)).min(1.0);
            finished |= m.tau >= 1.0;
        }
        if !finished {
            return;
        }
        let mut base = self.base;
        let mut corrective_done = false;
        self.active.retain(|m| {
            if m.tau >= 1.0 {
                base += m.displacement;
                corrective_done |= m.corrective;
                false
            } else {
                true
            }
        });
        self.base = base;
        self.last_end_time = t;
        if corrective_done {
            self.correction_ready_time = t + self.subject.feedback_delay;
        }
    }

    /// The planned equilibrium: the base plus the superposed running
    /// sub-movements at `pace`, and the label of the dominant one.
    fn superposed(&self, pace: [f64; 2]) -> Superposed {
        let mut position = self.base;
        let mut velocity = Vec2::ZERO;
        // The running sub-movement that contributes the largest planned
        // speed labels the step (ties go to the later one).
        let mut dominant: Option<(f64, usize)> = None;
        for m in &self.active {
            let factor = m.pace(pace);
            let rate = min_jerk_rate(m.tau) / (m.duration * factor);
            position += m.displacement * min_jerk(m.tau);
            velocity += m.displacement * rate;
            let speed = m.displacement.norm() * rate;
            if dominant.is_none_or(|(v, _)| speed >= v) {
                dominant = Some((speed, m.label));
            }
        }
        Superposed {
            position,
            velocity,
            dominant: dominant.map(|(_, l)| l),
        }
    }

    /// Signal-dependent wander: a leaky random walk of the equilibrium point
    /// driven by noise ∝ the planned speed of `v_eq` (m/s), smoothed by a
    /// short first-order stage so it stays differentiable.
    fn wander(&mut self, v_eq: Vec2) {
        let speed = v_eq.norm();
        let intensity = self.subject.drift_noise * (speed + self.subject.drift_floor);
        let decay = (-self.dt / self.subject.drift_time).exp();
        let kick = intensity * self.dt.sqrt();
        let (gx, gy) = (self.gauss(), self.gauss());
        self.drift_source = self.drift_source * decay + Vec2::new(gx, gy) * kick;
        let smooth = 1.0 - (-self.dt / DRIFT_SMOOTHING).exp();
        self.drift = self.drift + (self.drift_source - self.drift) * smooth;
    }

    /// Advances the tremor resonators by one step and returns the tremor's
    /// offset of the equilibrium point, m.
    fn tremor_offset(&mut self) -> Vec2 {
        let omega = 2.0 * std::f64::consts::PI * self.subject.tremor_frequency;
        // White noise of intensity g² through x'' + 2ζωx' + ω²x gives
        // var(x) = g²/(4ζω³): choose g for the requested RMS.
        let gain = self.subject.tremor_amplitude
            * (4.0 * TREMOR_DAMPING_RATIO * omega * omega * omega).sqrt();
        let mut tremor = [0.0; 2];
        for (axis, r) in tremor.iter_mut().zip(0..2) {
            let w = self.gauss();
            let res = &mut self.tremor[r];
            res.v += (-2.0 * TREMOR_DAMPING_RATIO * omega * res.v - omega * omega * res.x)
                * self.dt
                + gain * self.dt.sqrt() * w;
            res.x += res.v * self.dt;
            *axis = res.x;
        }
        Vec2::new(tremor[0], tremor[1])
    }

    /// Effort (module docs): smooths the felt hand-spring `stretch` (m) and
    /// lets go of its part across `heading` (the unit direction of the
    /// planned motion; zero while holding still: all of it), by moving the
    /// equilibrium's base toward the stylus. A non-finite stretch (a
    /// non-finite stylus position) is not felt.
    fn let_go(&mut self, stretch: Vec2, heading: Vec2) {
        if !stretch.is_finite() {
            return;
        }
        let smooth = 1.0 - (-self.dt / FELT_SMOOTHING).exp();
        self.felt += (stretch - self.felt) * smooth;
        let tau = self.subject.slack_time;
        if tau > 0.0 && tau.is_finite() {
            let across = self.felt - heading * self.felt.dot(heading);
            self.base -= across * (1.0 - (-self.dt / tau).exp());
        }
    }

    fn plan(&mut self, t: f64, perceived: Vec2, acquired: usize) {
        match self.mode {
            Mode::Done => {}
            Mode::Waiting { until_step } => {
                if self.step >= until_step {
                    self.begin_segment(perceived);
                    self.time_change_of_mind(t);
                }
            }
            Mode::Transport | Mode::Homing { .. } => {
                if acquired > self.goal_index {
                    self.goal_index = acquired;
                    let reaction = (self.subject.reaction_time / self.dt).round() as u64;
                    self.mode = if self.goal_index >= self.goals.len() {
                        Mode::Done
                    } else {
                        Mode::Waiting {
                            until_step: self.step + reaction,
                        }
                    };
                    return;
                }
                if self.mode == Mode::Transport {
                    self.transport(t, perceived);
                } else {
                    self.homing(t, perceived);
                }
            }
        }
    }

    /// At the first reach's start `t` (s): when the scheduled change of
    /// mind happens.
    fn time_change_of_mind(&mut self, t: f64) {
        let Some(change) = self.change.as_mut().filter(|c| c.at.is_none()) else {
            return;
        };
        let (Some(from), Some(goal)) = (self.path.first(), self.goals.first()) else {
            return;
        };
        let reach = fitts_time(
            self.subject.fitts_a,
            self.subject.fitts_b,
            (goal.center - *from).norm(),
            2.0 * goal.radius,
        );
        change.at = Some(t + change.fraction * reach);
    }

    /// The scheduled change of mind, once its time `t` (s) has come, while
    /// the first goal is pending ([`Operator::change_mind`]).
    fn apply_change_of_mind(&mut self, t: f64, perceived: Vec2) {
        let Some(change) = self.change else {
            return;
        };
        if change.at.is_none_or(|at| t < at) {
            return;
        }
        self.change = None;
        if self.goal_index != 0 || self.mode == Mode::Done {
            return;
        }
        let goal = change.goal;
        if let (Some(g), Some(vertex)) = (self.goals.first_mut(), self.path.get_mut(1)) {
            *g = goal;
            *vertex = goal.center;
        }
        self.legs = plan_segment(&self.scene, &self.subject, self.last_via, &goal);
        self.route.clear();
        self.route.push(perceived);
        self.route.extend(self.legs.iter().map(|l| l.to));
        self.turning = self.leg_id;
        self.next_leg = 0;
        self.leg_id = None;
        self.mode = Mode::Transport;
    }

    /// Whether the movement under way at a change of mind still runs: the
    /// turn is the new sub-movement superposed on it, so the governor and
    /// the corrections, which steer along one planned line, wait for it.
    fn turning(&mut self) -> bool {
        let Some(id) = self.turning else {
            return false;
        };
        if self.active.iter().any(|m| m.id == id) {
            return true;
        }
        self.turning = None;
        false
    }

    fn transport(&mut self, t: f64, perceived: Vec2) {
        // The next leg starts once the previous one has run `overlap` of its
        // (paced) course.
        let ready = self.leg_id.is_none_or(|id| {
            self.active
                .iter()
                .find(|m| m.id == id)
                .is_none_or(|m| m.tau >= self.subject.overlap)
        });
        if ready {
            if let Some(leg) = self.legs.get(self.next_leg).copied() {
                let displacement = leg.to - self.last_via;
                self.start(displacement, leg.width, leg.label, false, leg.chain);
                self.current_line = (self.last_via, leg.to);
                self.current_label = leg.label;
                self.current_tolerance = 0.5 * leg.width;
                self.last_via = leg.to;
                self.next_leg += 1;
                if leg.label == ALIGNING {
                    self.mode = Mode::Homing { content: false };
                    return;
                }
            }
        }
        if self.turning() {
            return;
        }
        // Perceived deviation from the intended line: governor and corrections.
        let (a, b) = self.current_line;
        let (q, s) = closest_point_on_segment(perceived, a, b);
        let error = perceived - q;
        let deviation = error.norm();
        // The governor watches the distance to the planned route as a whole:
        // the current leg's line alone would count the overlap of legs and
        // the feedback delay (the hand still finishing the previous leg) as
        // error.
        let off_route = self
            .route
            .windows(2)
            .map(|w| (perceived - closest_point_on_segment(perceived, w[0], w[1]).0).norm())
            .fold(f64::INFINITY, f64::min);
        let off_route = if off_route.is_finite() {
            off_route
        } else {
            deviation
        };
        let k = self.dt / self.subject.governor_time;
        let slot = usize::from(self.current_label == AVOIDING);
        self.deviation_avg[slot] += (off_route - self.deviation_avg[slot]) * k;
        let interior = s > 0.0 && s < 1.0;
        let busy = self.active.iter().any(|m| m.corrective);
        if interior
            && deviation > self.current_tolerance
            && !busy
            && t >= self.correction_ready_time
        {
            let label = self.current_label;
            let width = 2.0 * self.current_tolerance;
            self.start(-error, width, label, true, 0.0);
        }
    }

    fn homing(&mut self, t: f64, perceived: Vec2) {
        let Some(goal) = self.goals.get(self.goal_index).copied() else {
            return;
        };
        if !self.active.is_empty() || t < self.last_end_time + self.subject.feedback_delay {
            return;
        }
        let error = goal.center - perceived;
        let margin = self.subject.target_margin * goal.radius;
        if error.norm() > margin {
            self.start(error, 2.0 * margin, ALIGNING, true, 0.0);
            self.mode = Mode::Homing { content: false };
        } else {
            self.mode = Mode::Homing { content: true };
        }
    }
}
