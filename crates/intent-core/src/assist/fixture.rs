//! The path-following virtual fixture (paper §4.1, eq. 11).
//!
//! A spring of stiffness k_o pulls the hand toward its closest point on the
//! path; the tangential stiffness is zero, so the hand moves freely along the
//! path. Eq. 11 switches the fixture off (k_o = 0) while the hand is within
//! the field radius r of an obstacle centre.

use super::{
    check_non_negative, ActiveLaw, EffectorState, Law, LawOutput, Scene, Sphere,
    DEFAULT_FIXTURE_STIFFNESS, DEFAULT_OBSTACLE_FIELD_MARGIN,
};
use crate::geometry::{Vec2, Vector, ZERO_LENGTH};
use crate::Error;

/// The closest point of the path to the hand.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PathProjection<V = Vec2> {
    /// Index of the segment holding the closest point (segment i joins
    /// vertices i and i + 1).
    pub segment: usize,
    /// Parameter along that segment: 0 at its start, 1 at its end; below 0
    /// before the path's start and above 1 after its end (the end segments
    /// are extended, see [`project_on_path`]).
    pub s: f64,
    /// The closest point, m.
    pub point: V,
    /// Distance from the hand to `point`, m.
    pub distance: f64,
    /// Unit tangent of the segment, pointing from its start to its end.
    pub tangent: V,
}

/// Projects `p` (m) onto the path polyline `path` (m), with the first
/// segment extended backwards and the last one forwards as rays.
///
/// Extending the ends is what "zero tangential stiffness" (paper §4.1) asks
/// for: a hand past the last waypoint is held on the line of the last
/// segment, not pulled back along it toward the end vertex. At an interior
/// convex corner the closest point is the vertex itself, which keeps the
/// force continuous around the corner. Zero-length segments (repeated
/// waypoints) are skipped; ties go to the earlier segment.
///
/// Returns `Ok(None)` when every segment has zero length (no direction).
///
/// # Errors
/// [`Error::BufferTooSmall`] with fewer than two vertices,
/// [`Error::NonFinite`] for a non-finite `p` (`position`) or vertex (`path`).
pub fn project_on_path<V: Vector>(p: V, path: &[V]) -> Result<Option<PathProjection<V>>, Error> {
    if path.len() < 2 {
        return Err(Error::BufferTooSmall {
            what: "path",
            required: 2,
            actual: path.len(),
        });
    }
    if !p.is_finite() {
        return Err(Error::NonFinite {
            what: "position",
            index: 0,
        });
    }
    if let Some(index) = path.iter().position(|v| !v.is_finite()) {
        return Err(Error::NonFinite {
            what: "path",
            index,
        });
    }
    let min_len2 = ZERO_LENGTH * ZERO_LENGTH;
    // The last segment with a direction gets the forward ray.
    let Some(last) = path
        .windows(2)
        .rposition(|w| (w[1] - w[0]).norm_squared() > min_len2)
    else {
        return Ok(None);
    };
    // (segment, s, point, squared distance, segment vector, squared length)
    let mut best: Option<(usize, f64, V, f64, V, f64)> = None;
    let mut seen_first = false;
    for (segment, w) in path.windows(2).enumerate().take(last + 1) {
        let (a, b) = (w[0], w[1]);
        let ab = b - a;
        let len2 = ab.norm_squared();
        if len2 <= min_len2 {
            continue;
        }
        let mut s = (p - a).dot(ab) / len2;
        if seen_first {
            s = s.max(0.0);
        }
        if segment != last {
            s = s.min(1.0);
        }
        seen_first = true;
        let point = a + ab * s;
        let d2 = (p - point).norm_squared();
        if best.is_none_or(|b| d2 < b.3) {
            best = Some((segment, s, point, d2, ab, len2));
        }
    }
    Ok(
        best.map(|(segment, s, point, d2, ab, len2)| PathProjection {
            segment,
            s,
            point,
            distance: crate::math::sqrt(d2),
            tangent: ab * (1.0 / crate::math::sqrt(len2)),
        }),
    )
}

/// The fixture force at `p` (m) for the path `path` (m) with orthogonal
/// stiffness `stiffness` (N/m): k_o·(c − p), with c the closest path point
/// of [`project_on_path`], so the force is orthogonal to the path segment
/// and has no tangential part (paper §4.1). A path without direction (all
/// vertices coincide) gives zero.
///
/// This is the fixture alone; the obstacle switch-off of eq. 11 is
/// [`fixture_gate`], and [`PathFixture`] combines both.
///
/// # Errors
/// As [`project_on_path`]; a non-finite or negative `stiffness`
/// ([`Error::NonFinite`] / [`Error::OutOfRange`], `fixture stiffness`).
pub fn path_fixture_force<V: Vector>(p: V, path: &[V], stiffness: f64) -> Result<V, Error> {
    check_non_negative("fixture stiffness", stiffness)?;
    Ok(match project_on_path(p, path)? {
        Some(proj) => (proj.point - p) * stiffness,
        None => V::ZERO,
    })
}

/// The switch of paper eq. 11: the index of the first obstacle whose field
/// (radius = obstacle radius + `margin`, m) holds `p` (m), distance to the
/// centre d ≤ r, or `None` when the fixture stays on (d > r for all).
///
/// Non-finite input never switches the fixture off here (comparisons with
/// NaN are false); the arbiter rejects such input before it gets this far.
pub fn fixture_gate<V: Vector>(p: V, obstacles: &[Sphere<V>], margin: f64) -> Option<usize> {
    obstacles.iter().position(|o| {
        let r = o.radius + margin;
        (p - o.centre).norm_squared() <= r * r
    })
}

/// The path fixture as a [`Law`]: [`path_fixture_force`] on the scene's
/// path, switched off by [`fixture_gate`] near the scene's obstacles
/// (reported as [`ActiveLaw::FixtureSuspended`], so the arbiter blends
/// across the switch radius).
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct PathFixture {
    /// Orthogonal stiffness k_o, N/m (default 500, paper §4.1).
    pub stiffness: f64,
    /// Field margin of the obstacles, m: the fixture is off within
    /// obstacle radius + margin of an obstacle centre (default
    /// [`DEFAULT_OBSTACLE_FIELD_MARGIN`], the obstacle field's radius).
    pub obstacle_margin: f64,
}

impl Default for PathFixture {
    fn default() -> Self {
        Self {
            stiffness: DEFAULT_FIXTURE_STIFFNESS,
            obstacle_margin: DEFAULT_OBSTACLE_FIELD_MARGIN,
        }
    }
}

impl<V: Vector> Law<V> for PathFixture {
    /// With fewer than two path vertices, or a path without direction, the
    /// fixture is off ([`ActiveLaw::None`]).
    fn evaluate(
        &self,
        state: &EffectorState<V>,
        scene: &Scene<'_, V>,
    ) -> Result<LawOutput<V>, Error> {
        check_non_negative("obstacle margin", self.obstacle_margin)?;
        if scene.path.len() < 2 {
            return Ok(LawOutput::NONE);
        }
        if let Some(obstacle) = fixture_gate(state.position, scene.obstacles, self.obstacle_margin)
        {
            return Ok(LawOutput {
                force: V::ZERO,
                active: ActiveLaw::FixtureSuspended { obstacle },
            });
        }
        check_non_negative("fixture stiffness", self.stiffness)?;
        Ok(match project_on_path(state.position, scene.path)? {
            Some(proj) => LawOutput {
                force: (proj.point - state.position) * self.stiffness,
                active: ActiveLaw::PathFixture,
            },
            None => LawOutput::NONE,
        })
    }
}
