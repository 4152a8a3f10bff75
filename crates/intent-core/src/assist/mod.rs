//! Haptic assistance laws and the intent arbiter (paper §4).
//!
//! Yu, Dubey & Pernalete (ICRA 2005) give each recognised intent its own
//! assistance: a virtual fixture that holds the hand on the path while it is
//! *following* (§4.1, eq. 11), an attractive spring field around the target
//! while *aligning* (eq. 12) and a repulsive one around the obstacle while
//! *avoiding* (eq. 13). This module has
//!
//! - the laws as pure functions (state in, force out):
//!   [`path_fixture_force`], [`fixture_gate`], [`attractive_field`],
//!   [`repulsive_field`], [`damping_force`];
//! - the same laws as values implementing the [`Law`] trait
//!   ([`PathFixture`], [`TargetField`], [`ObstacleField`], [`Damping`]), so
//!   a user law can stand in for any of them;
//! - the stateful [`Arbiter`], called once per servo tick (1 ms), that picks
//!   the law for the decided [`Intent`], blends forces across every switch,
//!   adds damping, saturates to the device and optionally limits the force rate.
//!
//! Everything is SI: positions in m, velocities in m/s, forces in N,
//! stiffness in N/m, damping in N·s/m, times in s. The paper's values are
//! converted (0.5 N/mm = 500 N/m, 0.02 N/mm = 20 N/m). All types are generic
//! over [`Vector`] ([`Vec2`] by default, [`Vec3`](crate::Vec3) works too);
//! nothing allocates.
//!
//! # Defaults
//!
//! | law | parameter | default | unit | source |
//! |---|---|---|---|---|
//! | path fixture | stiffness k_o | 500 | N/m | paper §4.1 (0.5 N/mm) |
//! | path fixture | tangential stiffness | 0 | N/m | paper §4.1 |
//! | path fixture | off within the obstacle field radius | r_o | m | paper eq. 11 |
//! | target field | stiffness k | 20 | N/m | paper §4.2 (0.02 N/mm) |
//! | target field | radius r = object radius + 12 mm | 0.020 for the paper's 8 mm target | m | ours |
//! | obstacle field | stiffness k | 20 | N/m | paper §4.2 |
//! | obstacle field | radius r_o = object radius + 15 mm | 0.030 for the paper's 15 mm obstacle | m | ours |
//! | both fields | core radius (d → 0 ramp) | 0.002 | m | ours |
//! | stopping | damping | 0 (none) | N·s/m | paper (no law) |
//! | all | extra viscous damping | 0 (off) | N·s/m | ours |
//! | arbiter | blend time | 0.05 | s | ours |
//! | arbiter | force limit (norm) | 3.3 | N | Geomagic Touch peak |
//! | arbiter | force-rate limit | off | N/s | ours |

mod arbiter;
mod context;
mod damping;
mod field;
mod fixture;
mod goal_directed;
mod intent;

pub use arbiter::{saturate, Arbiter, ArbiterConfig, ArbiterOutput, Flags, LawSet};
pub use context::ContextPrior;
pub use damping::{damping_force, Damping};
pub use field::{
    attractive_field, nearest_sphere, repulsive_field, FieldParams, ObstacleField, TargetField,
};
pub use fixture::{fixture_gate, path_fixture_force, project_on_path, PathFixture, PathProjection};
pub use goal_directed::{
    check_confidence_threshold, GoalArbitration, GoalDirected, DEFAULT_CONFIDENCE_THRESHOLD,
};
pub use intent::Intent;

use crate::geometry::{Vec2, Vector};
use crate::Error;

/// Path-fixture stiffness k_o orthogonal to the path, N/m: the paper's
/// 0.5 N/mm (§4.1). It sits at a Geomagic Touch's stable-stiffness limit at
/// 1 kHz and saturates the 3.3 N device limit at 6.6 mm of deviation.
pub const DEFAULT_FIXTURE_STIFFNESS: f64 = 500.0;

/// Stiffness k of the target and obstacle fields, N/m: the paper's
/// 0.02 N/mm (§4.2).
pub const DEFAULT_FIELD_STIFFNESS: f64 = 20.0;

/// How far the target field reaches beyond the target's surface, m.
///
/// The paper asks only that the field radius exceed the object (§4.2). With
/// the paper's 8 mm target this gives a 20 mm field: the hand is caught from
/// 12 mm outside the sphere, about two hand-widths of the 5 mm end-effector,
/// and pulled in with at most k·r = 0.4 N.
pub const DEFAULT_TARGET_FIELD_MARGIN: f64 = 0.012;

/// How far the obstacle field (and the fixture's switch-off zone, eq. 11)
/// reaches beyond the obstacle's surface, m.
///
/// It must exceed the end-effector radius (5 mm in the paper's scene) so the
/// field pushes before contact: with the paper's 15 mm obstacle the field
/// radius is 30 mm and contact happens at 20 mm from the centre, where the
/// field pushes with k·(30 − 20) mm = 0.2 N.
pub const DEFAULT_OBSTACLE_FIELD_MARGIN: f64 = 0.015;

/// Radius of the central ramp of both fields, m (the d → 0 regularisation).
///
/// Eq. 12 has magnitude k(r − d) → k·r at the centre but no direction there,
/// so taken literally the force flips by 2k·r whenever the hand crosses the
/// centre: chatter. Inside this radius the force is k(r − d)·(c − x)/ε
/// instead of k(r − d)·(c − x)/d: equal at d = ε, zero at the centre,
/// continuous and Lipschitz everywhere, with a centre stiffness of k·r/ε
/// (200 N/m for the default 20 mm target field: below the 500 N/m fixture,
/// so no new stability limit). A dead zone was rejected: its edge is itself
/// a force step of almost k·r.
pub const DEFAULT_CORE_RADIUS: f64 = 0.002;

/// Device force limit on the norm of the output, N: a Geomagic Touch's (and
/// PHANToM Omni's) peak force.
pub const DEFAULT_FORCE_LIMIT: f64 = 3.3;

/// Time over which the arbiter blends linearly from the old force to the new
/// law's force after a switch, s. Shorter than the recogniser's decision
/// period (80 ms at 100 Hz, hop 8), long enough that a switch of a 3.3 N
/// force changes the output by at most 0.066 N per 1 ms tick.
pub const DEFAULT_BLEND_TIME: f64 = 0.05;

/// A sphere (a disc in the plane): an object of the scene, centre in m,
/// radius in m (the object's own size, not its field's).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Sphere<V = Vec2> {
    /// Centre, m.
    pub centre: V,
    /// Radius of the object, m (≥ 0).
    pub radius: f64,
}

impl<V> Sphere<V> {
    /// A sphere at `centre` (m) of radius `radius` (m).
    pub const fn new(centre: V, radius: f64) -> Self {
        Self { centre, radius }
    }
}

/// What the laws see of the scene: borrowed slices, nothing owned.
#[derive(Clone, Copy, Debug)]
pub struct Scene<'a, V = Vec2> {
    /// The path as a polyline of waypoints, m (straight segments between
    /// consecutive vertices). Fewer than two vertices: no path, no fixture.
    pub path: &'a [V],
    /// Targets (objects to reach), m.
    pub targets: &'a [Sphere<V>],
    /// Obstacles, m.
    pub obstacles: &'a [Sphere<V>],
}

impl<'a, V: Vector> Scene<'a, V> {
    /// A scene over the given path, targets and obstacles.
    pub const fn new(path: &'a [V], targets: &'a [Sphere<V>], obstacles: &'a [Sphere<V>]) -> Self {
        Self {
            path,
            targets,
            obstacles,
        }
    }

    /// Checks that every vertex, centre and radius is finite and every radius ≥ 0.
    ///
    /// # Errors
    /// [`Error::NonFinite`] naming `path`, `targets` or `obstacles` and the
    /// index of the first bad element; [`Error::OutOfRange`] for a negative
    /// radius (`target radius`, `obstacle radius`).
    #[inline]
    pub fn validate(&self) -> Result<(), Error> {
        if let Some(index) = self.path.iter().position(|v| !v.is_finite()) {
            return Err(Error::NonFinite {
                what: "path",
                index,
            });
        }
        check_spheres(self.targets, "targets", "target radius")?;
        check_spheres(self.obstacles, "obstacles", "obstacle radius")
    }
}

#[inline]
fn check_spheres<V: Vector>(
    spheres: &[Sphere<V>],
    what: &'static str,
    radius: &'static str,
) -> Result<(), Error> {
    for (index, s) in spheres.iter().enumerate() {
        if !s.centre.is_finite() || !s.radius.is_finite() {
            return Err(Error::NonFinite { what, index });
        }
        if s.radius < 0.0 {
            return Err(Error::OutOfRange { what: radius });
        }
    }
    Ok(())
}

/// The end-effector's state: position in m, velocity in m/s.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct EffectorState<V = Vec2> {
    /// Position, m.
    pub position: V,
    /// Velocity, m/s.
    pub velocity: V,
}

impl<V> EffectorState<V> {
    /// A state at `position` (m) moving with `velocity` (m/s).
    pub const fn new(position: V, velocity: V) -> Self {
        Self { position, velocity }
    }
}

/// Which law (or which part of one) produced a force; the arbiter blends
/// whenever this changes from one tick to the next.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum ActiveLaw {
    /// No law: zero force (no intent, an empty scene, or after a fault).
    None,
    /// The path fixture is holding the hand on the path (paper §4.1).
    PathFixture,
    /// The path fixture is switched off because the hand is inside the field
    /// of obstacle `obstacle` (paper eq. 11: k_o = 0 for d ≤ r).
    FixtureSuspended {
        /// Index of the obstacle in [`Scene::obstacles`].
        obstacle: usize,
    },
    /// The attractive field of target `index` (paper eq. 12).
    TargetField {
        /// Index of the target in [`Scene::targets`].
        index: usize,
    },
    /// The repulsive field of obstacle `index` (paper eq. 13).
    ObstacleField {
        /// Index of the obstacle in [`Scene::obstacles`].
        index: usize,
    },
    /// Viscous damping (the stopping law).
    Damping,
    /// A user law; `id` is the user's own label, so a user law with several
    /// regimes can report each and be blended across their boundaries.
    Custom {
        /// User-chosen label.
        id: u32,
    },
}

/// What a law returns: the force it asks for and which law produced it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LawOutput<V = Vec2> {
    /// Force, N (before blending, damping and saturation).
    pub force: V,
    /// The law (or regime of a law) that produced `force`.
    pub active: ActiveLaw,
}

impl<V: Vector> LawOutput<V> {
    /// Zero force from no law.
    pub const NONE: Self = Self {
        force: V::ZERO,
        active: ActiveLaw::None,
    };
}

/// A force law: the end-effector's state and the scene in, a force out.
///
/// Implementations should be pure (the same input gives the same output) and
/// continuous in the state within one [`ActiveLaw`] label: the arbiter blends
/// across changes of the label, not across jumps inside one. The arbiter
/// calls a law only with a finite state and a validated scene; a law that
/// returns an error or a non-finite force puts the arbiter into its fault
/// state (zero force, flag).
pub trait Law<V: Vector = Vec2> {
    /// Evaluates the law at `state` in `scene`.
    ///
    /// # Errors
    /// Whatever the law finds invalid (for the built-in laws: non-finite or
    /// out-of-range parameters, as their pure functions).
    fn evaluate(
        &self,
        state: &EffectorState<V>,
        scene: &Scene<'_, V>,
    ) -> Result<LawOutput<V>, Error>;
}

/// Any `Fn(&EffectorState, &Scene) -> Result<LawOutput, Error>` closure is a law.
impl<V, F> Law<V> for F
where
    V: Vector,
    F: Fn(&EffectorState<V>, &Scene<'_, V>) -> Result<LawOutput<V>, Error>,
{
    fn evaluate(
        &self,
        state: &EffectorState<V>,
        scene: &Scene<'_, V>,
    ) -> Result<LawOutput<V>, Error> {
        self(state, scene)
    }
}

/// The law that never pushes: zero force, [`ActiveLaw::None`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct NoForce;

impl<V: Vector> Law<V> for NoForce {
    fn evaluate(&self, _: &EffectorState<V>, _: &Scene<'_, V>) -> Result<LawOutput<V>, Error> {
        Ok(LawOutput::NONE)
    }
}

/// Checks that a law parameter is finite and ≥ 0.
#[inline]
fn check_non_negative(what: &'static str, value: f64) -> Result<(), Error> {
    if !value.is_finite() {
        Err(Error::NonFinite { what, index: 0 })
    } else if value < 0.0 {
        Err(Error::OutOfRange { what })
    } else {
        Ok(())
    }
}

/// Checks that a law parameter is finite and > 0.
#[inline]
fn check_positive(what: &'static str, value: f64) -> Result<(), Error> {
    check_non_negative(what, value)?;
    if value > 0.0 {
        Ok(())
    } else {
        Err(Error::OutOfRange { what })
    }
}
