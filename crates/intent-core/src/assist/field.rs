//! Spring force fields around targets and obstacles (paper §4.2, eq. 12–13).
//!
//! Within the field radius r of a centre c the hand at distance d = ‖c − x‖
//! feels a spring force of magnitude k(r − d), toward the centre for a target
//! (eq. 12), away from it for an obstacle (eq. 13); outside it feels nothing.
//! The force is zero at d = r, so entering or leaving a field never steps.

use super::{
    check_non_negative, check_positive, ActiveLaw, EffectorState, Law, LawOutput, Scene, Sphere,
    DEFAULT_CORE_RADIUS, DEFAULT_FIELD_STIFFNESS, DEFAULT_OBSTACLE_FIELD_MARGIN,
    DEFAULT_TARGET_FIELD_MARGIN,
};
use crate::geometry::Vector;
use crate::Error;

/// The attractive field of paper eq. 12 at `p` (m): force (N) toward
/// `centre` (m) of magnitude `stiffness`·(`radius` − d) for d ≤ `radius`, zero
/// outside; stiffness in N/m, radius in m.
///
/// Regularised at the centre (see [`DEFAULT_CORE_RADIUS`]): for d <
/// `core_radius` (m) the force is stiffness·(radius − d)·(c − p)/core_radius,
/// which equals eq. 12 at d = core_radius and falls linearly to zero at the
/// centre, so the force is defined, continuous and free of chatter at d → 0.
///
/// # Errors
/// [`Error::NonFinite`] for a non-finite argument (`position`, `centre`,
/// `field radius`, `field stiffness`, `core radius`); [`Error::OutOfRange`]
/// for a negative radius or stiffness or a core radius that is not > 0.
///
/// # Examples
/// ```
/// use intent_core::assist::attractive_field;
/// use intent_core::Vec2;
///
/// // r = 20 mm, k = 20 N/m, 12 mm from the centre: 20 · 0.008 = 0.16 N inward.
/// let f = attractive_field(Vec2::new(0.012, 0.0), Vec2::new(0.0, 0.0), 0.02, 20.0, 0.002)?;
/// assert!((f.x + 0.16).abs() < 1e-12 && f.y == 0.0);
/// # Ok::<(), intent_core::Error>(())
/// ```
#[inline]
pub fn attractive_field<V: Vector>(
    p: V,
    centre: V,
    radius: f64,
    stiffness: f64,
    core_radius: f64,
) -> Result<V, Error> {
    if !p.is_finite() {
        return Err(Error::NonFinite {
            what: "position",
            index: 0,
        });
    }
    if !centre.is_finite() {
        return Err(Error::NonFinite {
            what: "centre",
            index: 0,
        });
    }
    check_non_negative("field radius", radius)?;
    check_non_negative("field stiffness", stiffness)?;
    check_positive("core radius", core_radius)?;
    Ok(toward_centre(p, centre, radius, stiffness, core_radius))
}

/// The repulsive field of paper eq. 13 at `p` (m): the negative of
/// [`attractive_field`], i.e. magnitude stiffness·(radius − d) away from
/// `centre` for d ≤ radius, zero outside, with the same central ramp (at
/// the exact centre, where "away" has no direction, the force is zero; a
/// solid obstacle keeps the hand from getting there anyway).
///
/// # Errors
/// As [`attractive_field`].
pub fn repulsive_field<V: Vector>(
    p: V,
    centre: V,
    radius: f64,
    stiffness: f64,
    core_radius: f64,
) -> Result<V, Error> {
    attractive_field(p, centre, radius, stiffness, core_radius).map(|f| -f)
}

/// Eq. 12 with the central ramp, for arguments already checked.
fn toward_centre<V: Vector>(p: V, centre: V, radius: f64, stiffness: f64, core: f64) -> V {
    let u = centre - p;
    let d2 = u.norm_squared();
    if d2 > radius * radius {
        return V::ZERO;
    }
    let d = crate::math::sqrt(d2);
    // Outside the core divide by d (unit direction); inside by the core radius.
    let scale = stiffness * (radius - d).max(0.0) / d.max(core);
    u * scale
}

/// The index of the sphere whose centre is closest to `p` (ties: the lower
/// index), or `None` for an empty slice.
pub fn nearest_sphere<V: Vector>(p: V, spheres: &[Sphere<V>]) -> Option<usize> {
    let mut best = None;
    let mut best_d2 = f64::INFINITY;
    for (i, s) in spheres.iter().enumerate() {
        let d2 = (s.centre - p).norm_squared();
        if d2 < best_d2 || best.is_none() {
            best = Some(i);
            best_d2 = d2;
        }
    }
    best
}

/// Parameters of a spring field (paper §4.2).
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct FieldParams {
    /// Spring stiffness k, N/m (default 20, the paper's 0.02 N/mm).
    pub stiffness: f64,
    /// Field radius minus the object's radius, m (> 0, so the field is
    /// larger than the object, as the paper asks).
    pub margin: f64,
    /// Radius of the central ramp, m (> 0; see [`DEFAULT_CORE_RADIUS`]).
    pub core_radius: f64,
}

impl FieldParams {
    /// The default target field: k = 20 N/m, margin 12 mm, core 2 mm.
    pub const TARGET: Self = Self {
        stiffness: DEFAULT_FIELD_STIFFNESS,
        margin: DEFAULT_TARGET_FIELD_MARGIN,
        core_radius: DEFAULT_CORE_RADIUS,
    };

    /// The default obstacle field: k = 20 N/m, margin 15 mm, core 2 mm.
    pub const OBSTACLE: Self = Self {
        stiffness: DEFAULT_FIELD_STIFFNESS,
        margin: DEFAULT_OBSTACLE_FIELD_MARGIN,
        core_radius: DEFAULT_CORE_RADIUS,
    };

    /// The field radius for an object of radius `object_radius`, m.
    #[inline]
    pub fn field_radius(&self, object_radius: f64) -> f64 {
        object_radius + self.margin
    }

    /// Checks every parameter: stiffness finite ≥ 0, margin and core radius
    /// finite > 0.
    ///
    /// # Errors
    /// [`Error::NonFinite`] / [`Error::OutOfRange`] naming `field stiffness`,
    /// `field margin` or `core radius`.
    #[inline]
    pub fn validate(&self) -> Result<(), Error> {
        check_non_negative("field stiffness", self.stiffness)?;
        check_positive("field margin", self.margin)?;
        check_positive("core radius", self.core_radius)
    }
}

/// The attractive field of the target nearest to the hand, as a [`Law`]
/// (paper eq. 12; reported as [`ActiveLaw::TargetField`]). No targets: no force.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct TargetField {
    /// Field parameters (default [`FieldParams::TARGET`]).
    pub params: FieldParams,
}

impl Default for TargetField {
    fn default() -> Self {
        Self {
            params: FieldParams::TARGET,
        }
    }
}

impl<V: Vector> Law<V> for TargetField {
    fn evaluate(
        &self,
        state: &EffectorState<V>,
        scene: &Scene<'_, V>,
    ) -> Result<LawOutput<V>, Error> {
        let Some((index, force)) = nearest_field(
            &self.params,
            state.position,
            scene.targets,
            attractive_field,
        )?
        else {
            return Ok(LawOutput::NONE);
        };
        Ok(LawOutput {
            force,
            active: ActiveLaw::TargetField { index },
        })
    }
}

/// The field `law` (attractive or repulsive) of the sphere nearest to
/// `position`, with its index; `None` without spheres. `law` takes the
/// position, centre, radius m, stiffness N/m and core radius m and returns
/// the force, N; it is a type parameter (not a function pointer) so that it
/// inlines into the servo step.
#[inline]
fn nearest_field<V: Vector>(
    params: &FieldParams,
    position: V,
    spheres: &[Sphere<V>],
    law: impl Fn(V, V, f64, f64, f64) -> Result<V, Error>,
) -> Result<Option<(usize, V)>, Error> {
    params.validate()?;
    let Some(index) = nearest_sphere(position, spheres) else {
        return Ok(None);
    };
    let s = spheres[index];
    let force = law(
        position,
        s.centre,
        params.field_radius(s.radius),
        params.stiffness,
        params.core_radius,
    )?;
    Ok(Some((index, force)))
}

/// The repulsive field of the obstacle nearest to the hand, as a [`Law`]
/// (paper eq. 13; reported as [`ActiveLaw::ObstacleField`]). No obstacles: no force.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct ObstacleField {
    /// Field parameters (default [`FieldParams::OBSTACLE`]).
    pub params: FieldParams,
}

impl Default for ObstacleField {
    fn default() -> Self {
        Self {
            params: FieldParams::OBSTACLE,
        }
    }
}

impl<V: Vector> Law<V> for ObstacleField {
    fn evaluate(
        &self,
        state: &EffectorState<V>,
        scene: &Scene<'_, V>,
    ) -> Result<LawOutput<V>, Error> {
        let Some((index, force)) = nearest_field(
            &self.params,
            state.position,
            scene.obstacles,
            repulsive_field,
        )?
        else {
            return Ok(LawOutput::NONE);
        };
        Ok(LawOutput {
            force,
            active: ActiveLaw::ObstacleField { index },
        })
    }
}
