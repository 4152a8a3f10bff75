//! The scene as the arbiter sees it ([`AssistGeometry`]: the path, the
//! targets and the obstacles, and the view while one goal is pending), and
//! the scene context of the decision ([`SceneContext`], the core's field
//! gate [`FieldGate`]), with the two steps every servo loop takes with them
//! ([`advance_pending`], [`apply_context`]).

use intent_core::assist::{Arbiter, ArbiterConfig, ContextPrior, Scene as AssistScene, Sphere};
use intent_core::recognizer::Recognizer;
use intent_core::{Intent, Vec2};

use crate::scene::Scene;

/// The scene's geometry as the arbiter sees it.
#[derive(Clone, Debug, PartialEq)]
pub struct AssistGeometry {
    /// Nominal path vertices, m.
    pub path: Vec<Vec2>,
    /// Target spheres (the goals, home included), m.
    pub targets: Vec<Sphere>,
    /// Obstacle spheres, m.
    pub obstacles: Vec<Sphere>,
}

impl AssistGeometry {
    /// The geometry of `scene`: its nominal path, every goal as a target and
    /// every obstacle.
    pub fn of(scene: &Scene) -> Self {
        Self {
            path: scene.nominal_path(),
            targets: scene
                .goals()
                .iter()
                .map(|g| Sphere::new(g.center, g.radius))
                .collect(),
            obstacles: scene
                .obstacles
                .iter()
                .map(|o| Sphere::new(o.center, o.radius))
                .collect(),
        }
    }

    /// Per-class log-prior offsets of `prior` for an end-effector at
    /// `position` (m), with the field radii of `arbiter`
    /// ([`ContextPrior::log_offsets`]) and the targets of
    /// [`pending_view`](Self::pending_view); all zero (no context) if the
    /// core rejects the input, e.g. a non-finite position.
    pub fn context_offsets(
        &self,
        prior: &ContextPrior,
        arbiter: &ArbiterConfig,
        position: Vec2,
        pending: Option<usize>,
    ) -> [f64; Intent::COUNT] {
        let mut offsets = [0.0; Intent::COUNT];
        if prior
            .log_offsets(position, &self.pending_view(pending), arbiter, &mut offsets)
            .is_err()
        {
            offsets = [0.0; Intent::COUNT];
        }
        offsets
    }

    /// The view of the task while goal `pending` is the one to reach: that
    /// goal as the only target (a goal already acquired is no longer a
    /// target, and its field would pull the hand back as it leaves), and
    /// path segment `pending` (from vertex `pending` to vertex `pending + 1`:
    /// the nominal path runs origin → goals in order, so segment k ends at
    /// goal k) as the fixture's path. With the whole polyline the fixture
    /// projects onto the nearest segment, and where two segments meet at an
    /// acute angle (the destination: 32°) a hand a few millimetres off the
    /// segment it is on was pulled onto the other one. `None`, or an index
    /// past the last goal or segment, keeps every target or the whole path.
    pub fn pending_view(&self, pending: Option<usize>) -> AssistScene<'_> {
        let targets = pending
            .and_then(|k| self.targets.get(k..=k))
            .unwrap_or(&self.targets);
        let path = pending
            .and_then(|k| self.path.get(k..=k.checked_add(1)?))
            .unwrap_or(&self.path);
        AssistScene {
            path,
            targets,
            obstacles: &self.obstacles,
        }
    }

    /// No geometry at all (no scene): only the stopping law's damping acts.
    pub fn empty() -> Self {
        Self {
            path: Vec::new(),
            targets: Vec::new(),
            obstacles: Vec::new(),
        }
    }

    /// The borrowed view the arbiter takes.
    pub fn view(&self) -> AssistScene<'_> {
        self.pending_view(None)
    }
}

/// Where in the scene each intent is plausible: per-class log-prior
/// offsets for an end-effector position, added to the recogniser's priors
/// ([`Recognizer::set_context`]).
pub trait SceneContext: Send + Sync {
    /// Offsets (natural log, class index order) at `position` (m) while
    /// goal `pending` of the task is the one to reach (`None`: unknown).
    fn log_offsets(&self, position: Vec2, pending: Option<usize>) -> [f64; Intent::COUNT];
}

/// The core's geometric gate ([`ContextPrior`]) over a scene's geometry,
/// with the field radii of an arbiter.
#[derive(Clone, Debug, PartialEq)]
pub struct FieldGate {
    /// The gate's settings.
    pub prior: ContextPrior,
    /// Whose field radii bound the gate.
    pub arbiter: ArbiterConfig,
    /// The scene.
    pub geometry: AssistGeometry,
}

impl FieldGate {
    /// The gate `prior` over `scene`'s geometry with `arbiter`'s field radii.
    pub fn new(prior: ContextPrior, arbiter: ArbiterConfig, scene: &Scene) -> Self {
        Self {
            prior,
            arbiter,
            geometry: AssistGeometry::of(scene),
        }
    }
}

/// Moves the pending goal to `now` (`None`: unknown) for an `arbiter` that
/// acts in [`AssistGeometry::pending_view`]: when a known pending goal
/// changes, its target and fixture segment change under the arbiter, which
/// then blends to the new geometry's force ([`Arbiter::restart_blend`])
/// instead of stepping.
pub fn advance_pending(pending: &mut Option<usize>, now: Option<usize>, arbiter: &mut Arbiter) {
    if *pending != now {
        if pending.is_some() {
            arbiter.restart_blend();
        }
        *pending = now;
    }
}

/// Gives `recognizer` the offsets of `context` for an end-effector at
/// `position` (m) while goal `pending` is to be reached; when they do not
/// apply (a model without the four intent classes) it clears them, so
/// velocity alone decides.
pub fn apply_context(
    recognizer: &mut Recognizer,
    context: &dyn SceneContext,
    position: Vec2,
    pending: Option<usize>,
) {
    if recognizer
        .set_context(&context.log_offsets(position, pending))
        .is_err()
    {
        // An empty slice always succeeds.
        let _ = recognizer.set_context(&[]);
    }
}

impl SceneContext for FieldGate {
    fn log_offsets(&self, position: Vec2, pending: Option<usize>) -> [f64; Intent::COUNT] {
        self.geometry
            .context_offsets(&self.prior, &self.arbiter, position, pending)
    }
}
