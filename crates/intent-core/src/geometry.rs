//! Small fixed-size vectors (planar and 3D) and polyline geometry, in SI units.
//!
//! Plain `Copy` structs with the handful of operations the signal path and the
//! assistance laws need; no allocation, no dependency.

use core::ops::{Add, AddAssign, Mul, Neg, Sub, SubAssign};

use crate::math;

/// Operations shared by [`Vec2`] and [`Vec3`], so geometry and assistance laws
/// can be written once for both dimensions.
pub trait Vector:
    Copy
    + Default
    + PartialEq
    + core::fmt::Debug
    + Add<Output = Self>
    + Sub<Output = Self>
    + Neg<Output = Self>
    + Mul<f64, Output = Self>
    + AddAssign
    + SubAssign
{
    /// The zero vector.
    const ZERO: Self;
    /// Number of components (2 or 3).
    const DIM: usize;
    /// Dot product.
    fn dot(self, other: Self) -> f64;
    /// Euclidean norm.
    #[inline]
    fn norm(self) -> f64 {
        math::sqrt(self.dot(self))
    }
    /// Squared Euclidean norm.
    #[inline]
    fn norm_squared(self) -> f64 {
        self.dot(self)
    }
    /// True when every component is finite.
    fn is_finite(self) -> bool;
    /// Components as a slice-like array view, padded with zeros to 3.
    fn to_array3(self) -> [f64; 3];
}

/// A planar vector (x, y); positions in m, velocities in m/s, forces in N.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Vec2 {
    /// x component.
    pub x: f64,
    /// y component.
    pub y: f64,
}

/// A spatial vector (x, y, z); positions in m, velocities in m/s, forces in N.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Vec3 {
    /// x component.
    pub x: f64,
    /// y component.
    pub y: f64,
    /// z component.
    pub z: f64,
}

impl Vec2 {
    /// Builds a vector from its components.
    pub const fn new(x: f64, y: f64) -> Self {
        Self { x, y }
    }
    /// The left normal (rotated +90°): (−y, x).
    pub const fn perp(self) -> Self {
        Self {
            x: -self.y,
            y: self.x,
        }
    }
    /// The 2D cross product self.x·other.y − self.y·other.x.
    #[inline]
    pub fn cross(self, other: Self) -> f64 {
        self.x * other.y - self.y * other.x
    }
}

impl Vec3 {
    /// Builds a vector from its components.
    pub const fn new(x: f64, y: f64, z: f64) -> Self {
        Self { x, y, z }
    }
}

macro_rules! impl_ops {
    ($t:ident, $($f:ident),+) => {
        impl Add for $t {
            type Output = Self;
            #[inline]
            fn add(self, o: Self) -> Self { Self { $($f: self.$f + o.$f),+ } }
        }
        impl Sub for $t {
            type Output = Self;
            #[inline]
            fn sub(self, o: Self) -> Self { Self { $($f: self.$f - o.$f),+ } }
        }
        impl Neg for $t {
            type Output = Self;
            #[inline]
            fn neg(self) -> Self { Self { $($f: -self.$f),+ } }
        }
        impl Mul<f64> for $t {
            type Output = Self;
            #[inline]
            fn mul(self, s: f64) -> Self { Self { $($f: self.$f * s),+ } }
        }
        impl AddAssign for $t {
            #[inline]
            fn add_assign(&mut self, o: Self) { $(self.$f += o.$f;)+ }
        }
        impl SubAssign for $t {
            #[inline]
            fn sub_assign(&mut self, o: Self) { $(self.$f -= o.$f;)+ }
        }
    };
}
impl_ops!(Vec2, x, y);
impl_ops!(Vec3, x, y, z);

impl Vector for Vec2 {
    const ZERO: Self = Self { x: 0.0, y: 0.0 };
    const DIM: usize = 2;
    #[inline]
    fn dot(self, o: Self) -> f64 {
        self.x * o.x + self.y * o.y
    }
    #[inline]
    fn norm(self) -> f64 {
        // sqrt of the squared norm is exact enough and several times faster
        // than hypot; hypot only where the squares overflow or underflow.
        let n2 = self.x * self.x + self.y * self.y;
        if n2.is_finite() && n2 > 1e-300 {
            math::sqrt(n2)
        } else {
            math::hypot(self.x, self.y)
        }
    }
    #[inline]
    fn is_finite(self) -> bool {
        self.x.is_finite() && self.y.is_finite()
    }
    fn to_array3(self) -> [f64; 3] {
        [self.x, self.y, 0.0]
    }
}

impl Vector for Vec3 {
    const ZERO: Self = Self {
        x: 0.0,
        y: 0.0,
        z: 0.0,
    };
    const DIM: usize = 3;
    #[inline]
    fn dot(self, o: Self) -> f64 {
        self.x * o.x + self.y * o.y + self.z * o.z
    }
    #[inline]
    fn is_finite(self) -> bool {
        self.x.is_finite() && self.y.is_finite() && self.z.is_finite()
    }
    fn to_array3(self) -> [f64; 3] {
        [self.x, self.y, self.z]
    }
}

/// Norms below this (m, or m/s) count as zero-length: a direction is not
/// defined there. One nanometre is far below any device's resolution.
pub const ZERO_LENGTH: f64 = 1e-9;

/// The unit vector along `v`, or `None` when `v` is shorter than
/// [`ZERO_LENGTH`] or not finite.
#[inline]
pub fn normalize<V: Vector>(v: V) -> Option<V> {
    let n = v.norm();
    if n.is_finite() && n > ZERO_LENGTH {
        Some(v * (1.0 / n))
    } else {
        None
    }
}

/// The closest point to `p` on the segment from `a` to `b`, with its segment
/// parameter `s ∈ [0, 1]` (0 at `a`). A degenerate segment (a = b) gives `a`, s = 0.
#[inline]
pub fn closest_point_on_segment<V: Vector>(p: V, a: V, b: V) -> (V, f64) {
    let ab = b - a;
    let len2 = ab.norm_squared();
    if len2.is_nan() || len2 <= ZERO_LENGTH * ZERO_LENGTH {
        return (a, 0.0);
    }
    let s = ((p - a).dot(ab) / len2).clamp(0.0, 1.0);
    (a + ab * s, s)
}

/// The closest point of a polyline to a query point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PolylineProjection<V> {
    /// Index of the segment holding the closest point (segment i joins
    /// vertices i and i+1).
    pub segment: usize,
    /// Parameter along that segment, 0 at its start, 1 at its end.
    pub s: f64,
    /// The closest point, m.
    pub point: V,
    /// Distance from the query point to `point`, m.
    pub distance: f64,
}

/// Projects `p` onto the polyline through `vertices` (at least two).
///
/// Ties go to the earlier segment, so the answer is deterministic.
///
/// # Errors
/// [`Error::BufferTooSmall`](crate::Error::BufferTooSmall) with fewer than two
/// vertices; [`Error::NonFinite`](crate::Error::NonFinite) for a non-finite
/// vertex or query point.
pub fn closest_point_on_polyline<V: Vector>(
    p: V,
    vertices: &[V],
) -> Result<PolylineProjection<V>, crate::Error> {
    if vertices.len() < 2 {
        return Err(crate::Error::BufferTooSmall {
            what: "vertices",
            required: 2,
            actual: vertices.len(),
        });
    }
    if !p.is_finite() {
        return Err(crate::Error::NonFinite {
            what: "point",
            index: 0,
        });
    }
    if let Some(index) = vertices.iter().position(|v| !v.is_finite()) {
        return Err(crate::Error::NonFinite {
            what: "vertices",
            index,
        });
    }
    let mut best = PolylineProjection {
        segment: 0,
        s: 0.0,
        point: vertices[0],
        distance: f64::INFINITY,
    };
    for (segment, pair) in vertices.windows(2).enumerate() {
        let (point, s) = closest_point_on_segment(p, pair[0], pair[1]);
        let distance = (p - point).norm();
        if distance < best.distance {
            best = PolylineProjection {
                segment,
                s,
                point,
                distance,
            };
        }
    }
    Ok(best)
}
