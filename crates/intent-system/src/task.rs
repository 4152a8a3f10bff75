//! The task as the environment observes it: goal acquisition by the dwell
//! rule ([`TaskProgress`]) and the recogniser's reference direction along
//! the nominal path ([`ProgressTracker`]).
//!
//! # Reference direction (the task-progress tracker)
//! [`ProgressTracker`] gives the recogniser its reference direction without
//! reading the operator's plan: the nominal path is the polyline origin →
//! targets → origin; the current segment is the one ending at the first goal
//! not yet acquired (acquisition is a task event the environment observes,
//! like a grasp in the paper's scene), so progress only moves forward; the
//! reference is the unit vector from the end-effector toward the end of that
//! segment (paper eq. 8), zero when the end-effector is on it. It also
//! reports progress along the path as `segment + s` with `s` the projection
//! parameter on the current segment, kept monotone.

use intent_core::geometry::{closest_point_on_segment, normalize, Vector};
use intent_core::Vec2;

use crate::scene::{Goal, Scene};

/// Follows task progress along the nominal path (module docs).
#[derive(Clone, Debug)]
pub struct ProgressTracker {
    path: Vec<Vec2>,
    segment: usize,
    s: f64,
}

impl ProgressTracker {
    /// A tracker at the start of the scene's nominal path.
    pub fn new(scene: &Scene) -> Self {
        ProgressTracker {
            path: scene.nominal_path(),
            segment: 0,
            s: 0.0,
        }
    }

    /// Updates with the end-effector `position` (m) and the number of goals
    /// acquired so far; returns the unit reference direction (zero when the
    /// end-effector is on the segment's end point).
    pub fn update(&mut self, position: Vec2, goals_acquired: usize) -> Vec2 {
        let last = self.path.len().saturating_sub(2);
        let segment = goals_acquired.min(last);
        if segment > self.segment {
            self.segment = segment;
            self.s = 0.0;
        }
        let (a, b) = (self.path[self.segment], self.path[self.segment + 1]);
        let (_, s) = closest_point_on_segment(position, a, b);
        self.s = self.s.max(s);
        normalize(b - position).unwrap_or(Vec2::ZERO)
    }

    /// Back to the start of the path (no allocation).
    pub fn reset(&mut self) {
        self.segment = 0;
        self.s = 0.0;
    }

    /// Current segment index (segment i ends at goal i).
    pub fn segment(&self) -> usize {
        self.segment
    }

    /// Progress along the path, segment + s.
    pub fn progress(&self) -> f64 {
        self.segment as f64 + self.s
    }
}

/// The task's goal bookkeeping at the trial's rule: the end-effector centre
/// must stay within the pending goal's radius for the goal's dwell time
/// without a break (leaving resets the clock); then the goal is acquired and
/// the next one is pending. In a scene of candidate goals (`"order":
/// "any"`) any one target is the first goal: the one the hand dwells in is
/// acquired ([`TaskProgress::reached`]), and home (goal index = the number
/// of targets) is pending next. [`crate::servo`] checks it at every servo step, as the simulator's trial
/// does, so every front end sees the same pending goal.
#[derive(Clone, Debug)]
pub struct TaskProgress {
    goals: Vec<Goal>,
    /// Targets that are candidates for the first goal (0: the fixed order).
    candidates: usize,
    /// The candidate acquired, in a scene of candidate goals.
    reached: Option<usize>,
    acquired: usize,
    inside_since: Option<f64>,
    /// The goal whose dwell `inside_since` times.
    dwelling: usize,
    entries: usize,
}

/// What one [`TaskProgress::update`] saw.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct TaskStep {
    /// The end-effector centre entered this goal (index into
    /// [`Scene::goals`]) at the update.
    pub entered: Option<usize>,
    /// This goal was acquired (its dwell completed) at the update.
    pub acquired: Option<usize>,
}

impl TaskProgress {
    /// The task of `scene` before anything happened: goal 0 pending.
    pub fn new(scene: &Scene) -> Self {
        Self {
            goals: scene.goals(),
            candidates: if scene.order.is_fixed() {
                0
            } else {
                scene.targets.len()
            },
            reached: None,
            acquired: 0,
            inside_since: None,
            dwelling: 0,
            entries: 0,
        }
    }

    /// Back to the start: goal 0 pending, no entries (no allocation).
    pub fn reset(&mut self) {
        self.acquired = 0;
        self.reached = None;
        self.inside_since = None;
        self.entries = 0;
    }

    /// Updates with the end-effector centre `p` (m) at time `t` (s, in
    /// order); once every goal is acquired nothing changes. Inline: it runs
    /// on every servo step, and its small result should stay in registers.
    #[inline]
    pub fn update(&mut self, t: f64, p: Vec2) -> TaskStep {
        let mut step = TaskStep::default();
        let Some(index) = self.dwelling_goal(p) else {
            return step;
        };
        let Some(goal) = self.goals.get(index) else {
            return step;
        };
        let inside = (p - goal.center).norm() <= goal.radius;
        match (inside, self.inside_since) {
            (true, None) => {
                self.inside_since = Some(t);
                self.dwelling = index;
                self.entries += 1;
                step.entered = Some(index);
            }
            (false, Some(_)) => self.inside_since = None,
            _ => {}
        }
        if let Some(t0) = self.inside_since {
            if t - t0 >= goal.dwell {
                step.acquired = Some(index);
                self.acquire(index);
                self.inside_since = None;
            }
        }
        step
    }

    /// The goal whose dwell `p` (m) is timed against: the pending one, or
    /// while a candidate is to be chosen the one being dwelt in, else the
    /// first whose disc holds `p` (the first candidate when none does).
    #[inline]
    fn dwelling_goal(&self, p: Vec2) -> Option<usize> {
        if self.acquired >= self.goals.len() {
            return None;
        }
        if self.acquired > 0 || self.candidates == 0 {
            return Some(self.acquired);
        }
        if self.inside_since.is_some() {
            return Some(self.dwelling);
        }
        let holds = |g: &Goal| (p - g.center).norm() <= g.radius;
        Some(
            self.goals
                .get(..self.candidates)
                .and_then(|c| c.iter().position(holds))
                .unwrap_or(0),
        )
    }

    /// Goal `index` is acquired: the next in order, or after a candidate,
    /// home.
    fn acquire(&mut self, index: usize) {
        if self.acquired == 0 && self.candidates > 0 {
            self.reached = Some(index);
            self.acquired = self.candidates;
        } else {
            self.acquired += 1;
        }
    }

    /// The candidate the hand dwelt in first, in a scene of candidate goals
    /// (`None` before it, and in a fixed-order scene).
    pub fn reached(&self) -> Option<usize> {
        self.reached
    }

    /// Goals acquired so far (goal `acquired()` of [`Scene::goals`] is pending).
    pub fn acquired(&self) -> usize {
        self.acquired
    }

    /// Entries into goals so far (one per goal at best; more mean re-entries).
    pub fn entries(&self) -> usize {
        self.entries
    }

    /// The goals in visiting order (targets, then home).
    pub fn goals(&self) -> &[Goal] {
        &self.goals
    }
}
