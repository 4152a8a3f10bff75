//! The rule-based labeller (`--label-from-scene`): a label per sample from
//! the hand's speed and where it is in the scene, in this order:
//!
//! 1. **stopping** while the speed stays below `v_rest` for at least
//!    `t_rest` (every sample of such a run, from its first);
//! 2. **aligning** inside the pending goal's field radius (its radius plus
//!    `target_margin`); the pending goal advances by the trial's rule
//!    ([`intent_sim::trial::TaskProgress`]: stay in the goal for its dwell);
//!    in a scene of candidate goals (`"order": "any"`) inside any target's
//!    field radius;
//! 3. **avoiding** inside an obstacle's field radius (its radius plus
//!    `obstacle_margin`);
//! 4. **following** otherwise.
//!
//! The margins default to the deployed system's field margins
//! ([`intent_sim::deploy::DeploySettings`]), so "inside the field" means
//! where the assistance for that intent acts. The labeller is causal
//! except for rule 1, which looks `t_rest` ahead: samples come out at most
//! `t_rest` late, in order, and memory is bounded by that delay.

use std::collections::VecDeque;

use intent_core::{Vec2, Vector};
use intent_sim::operator::{ALIGNING, AVOIDING, FOLLOWING, STOPPING};
use intent_sim::scene::Scene;
use intent_sim::trial::TaskProgress;
use serde::Serialize;

/// The labeller's thresholds (SI).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct LabelRules {
    /// Speed below which the hand rests, m/s.
    pub v_rest: f64,
    /// Shortest rest that counts as stopping, s.
    pub t_rest: f64,
    /// Field radius of a goal beyond its own radius, m.
    pub target_margin: f64,
    /// Field radius of an obstacle beyond its own radius, m.
    pub obstacle_margin: f64,
}

/// Default rest speed, m/s: 1 cm/s, below the synthetic operator's
/// tremor-free drift and well below any reaching speed.
pub const DEFAULT_V_REST: f64 = 0.01;
/// Default shortest rest, s: a fifth of a second, shorter than the
/// paper's dwell (0.5 s) and longer than the pause of a reversal.
pub const DEFAULT_T_REST: f64 = 0.2;

impl Default for LabelRules {
    fn default() -> Self {
        let a = intent_sim::deploy::DeploySettings::default().assistance;
        Self {
            v_rest: DEFAULT_V_REST,
            t_rest: DEFAULT_T_REST,
            target_margin: a.target_field.margin,
            obstacle_margin: a.obstacle_field.margin,
        }
    }
}

impl LabelRules {
    /// Checks the thresholds.
    ///
    /// # Errors
    /// A message naming the threshold that is negative or not finite.
    pub fn validate(&self) -> Result<(), String> {
        for (name, v) in [
            ("v_rest", self.v_rest),
            ("t_rest", self.t_rest),
            ("target_margin", self.target_margin),
            ("obstacle_margin", self.obstacle_margin),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(format!("label rule {name} = {v} must be finite and >= 0"));
            }
        }
        Ok(())
    }
}

/// The labeller over one recording; items of type `T` travel with their
/// sample and come out with its label.
pub struct SceneLabeller<'s, T> {
    scene: &'s Scene,
    rules: LabelRules,
    progress: TaskProgress,
    /// Samples of the current slow run not yet known to be a stop, with
    /// their label by rules 2–4.
    queue: VecDeque<(T, u8)>,
    /// Start of the current slow run, s; `None` while moving.
    slow_since: Option<f64>,
    /// The current slow run has lasted `t_rest`.
    stopped: bool,
}

impl<'s, T> SceneLabeller<'s, T> {
    /// A labeller in `scene` with `rules`.
    pub fn new(scene: &'s Scene, rules: LabelRules) -> Self {
        Self {
            scene,
            rules,
            progress: TaskProgress::new(scene),
            queue: VecDeque::new(),
            slow_since: None,
            stopped: false,
        }
    }

    /// Rules 2–4 at `p` with the pending goal.
    fn place_label(&self, p: Vec2) -> u8 {
        let within =
            |center: Vec2, radius: f64| (p - center).norm() <= radius + self.rules.target_margin;
        let aligning = if self.scene.order.is_fixed() {
            let goals = self.progress.goals();
            goals
                .get(self.progress.acquired())
                .is_some_and(|g| within(g.center, g.radius))
        } else {
            self.scene
                .targets
                .iter()
                .any(|t| within(t.center, t.radius))
        };
        if aligning {
            return ALIGNING as u8;
        }
        let near = self
            .scene
            .obstacles
            .iter()
            .any(|o| (p - o.center).norm() <= o.radius + self.rules.obstacle_margin);
        if near {
            AVOIDING as u8
        } else {
            FOLLOWING as u8
        }
    }

    /// The sample at `t_s` (s, increasing) with `position` (m) and
    /// `velocity` (m/s); `out` gets every item whose label is now known.
    pub fn push(
        &mut self,
        t_s: f64,
        position: Vec2,
        velocity: Vec2,
        item: T,
        out: &mut impl FnMut(T, u8),
    ) {
        self.progress.update(t_s, position);
        let label = self.place_label(position);
        if velocity.norm() >= self.rules.v_rest || !velocity.is_finite() {
            self.flush(out);
            self.slow_since = None;
            self.stopped = false;
            out(item, label);
            return;
        }
        let since = *self.slow_since.get_or_insert(t_s);
        if self.stopped {
            out(item, STOPPING as u8);
            return;
        }
        self.queue.push_back((item, label));
        if t_s - since >= self.rules.t_rest {
            self.stopped = true;
            for (it, _) in self.queue.drain(..) {
                out(it, STOPPING as u8);
            }
        }
    }

    /// A gap: a rest does not continue across it (task progress does).
    pub fn segment_start(&mut self, out: &mut impl FnMut(T, u8)) {
        self.flush(out);
        self.slow_since = None;
        self.stopped = false;
    }

    /// Hands out what is still held (the end of the recording).
    pub fn finish(&mut self, out: &mut impl FnMut(T, u8)) {
        self.flush(out);
    }

    fn flush(&mut self, out: &mut impl FnMut(T, u8)) {
        for (it, l) in self.queue.drain(..) {
            out(it, l);
        }
    }
}
