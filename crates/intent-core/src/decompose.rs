//! Reference direction and the split of the hand velocity into a part along
//! it and a part across it (paper eq. 8–10).

use crate::geometry::{self, closest_point_on_polyline, Vec2, Vec3, Vector};
use crate::Error;

/// The two velocity components the recogniser listens to, m/s.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Components {
    /// v_p = v·d: speed along the reference direction (paper eq. 9), m/s.
    pub parallel: f64,
    /// v_o: the part across it (paper eq. 10), m/s. Planar: signed along the
    /// left normal of d. 3D: the magnitude of the orthogonal part (≥ 0).
    pub orthogonal: f64,
}

/// Direction from `current` toward `target` (paper eq. 8), or `None` when the
/// two coincide (closer than [`geometry::ZERO_LENGTH`]) or are not finite.
pub fn target_direction<V: Vector>(current: V, target: V) -> Option<V> {
    geometry::normalize(target - current)
}

/// Unit tangent of the segment from `start` to `end`, or `None` when it has
/// zero length.
pub fn segment_tangent<V: Vector>(start: V, end: V) -> Option<V> {
    geometry::normalize(end - start)
}

/// Unit tangent of the polyline segment closest to `point`, or `Ok(None)`
/// when that segment has zero length.
///
/// # Errors
/// Fewer than two vertices or non-finite input, as
/// [`closest_point_on_polyline`].
pub fn polyline_tangent<V: Vector>(point: V, vertices: &[V]) -> Result<Option<V>, Error> {
    let projection = closest_point_on_polyline(point, vertices)?;
    let start = vertices.get(projection.segment).copied().unwrap_or(V::ZERO);
    let end = vertices
        .get(projection.segment + 1)
        .copied()
        .unwrap_or(V::ZERO);
    Ok(segment_tangent(start, end))
}

/// Splits a planar velocity `v` (m/s) against the reference direction `d`
/// (any length; it is normalised here).
///
/// With a zero-length or non-finite `d` no direction is defined (the hand is
/// on the target): then nothing of the motion counts as along the reference,
/// `parallel = 0` and `orthogonal = ‖v‖`. A non-finite `v` gives zeros. The
/// result is always finite for finite `v`.
pub fn decompose_planar(v: Vec2, d: Vec2) -> Components {
    if !v.is_finite() {
        return Components::default();
    }
    let c = match geometry::normalize(d) {
        Some(d) => Components {
            parallel: v.dot(d),
            orthogonal: v.dot(d.perp()),
        },
        None => Components {
            parallel: 0.0,
            orthogonal: v.norm(),
        },
    };
    saturated(c)
}

/// Clamps both components to ±`f64::MAX`: a finite `v` near the largest
/// float can have a projection or norm that overflows to ±∞.
fn saturated(c: Components) -> Components {
    Components {
        parallel: c.parallel.clamp(-f64::MAX, f64::MAX),
        orthogonal: c.orthogonal.clamp(-f64::MAX, f64::MAX),
    }
}

/// Splits a 3D velocity `v` (m/s) against the reference direction `d`; the
/// orthogonal component is the magnitude of the part of `v` across `d`.
/// Zero-length `d` and non-finite input behave as in [`decompose_planar`].
pub fn decompose_spatial(v: Vec3, d: Vec3) -> Components {
    if !v.is_finite() {
        return Components::default();
    }
    match geometry::normalize(d) {
        Some(d) => {
            // Near the largest float the projection overflows and
            // `v − d·∞` would be NaN: split a quarter of v, scale back up.
            let scale = if v.dot(d).is_finite() { 1.0 } else { 4.0 };
            let u = v * (1.0 / scale);
            let parallel = u.dot(d);
            let across = u - d * parallel;
            saturated(Components {
                parallel: parallel * scale,
                orthogonal: across.norm() * scale,
            })
        }
        None => saturated(Components {
            parallel: 0.0,
            orthogonal: v.norm(),
        }),
    }
}
