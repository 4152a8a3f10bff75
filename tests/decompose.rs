//! Velocity decomposition (paper eq. 8–10) and polyline geometry.

use intent::core::decompose::{
    decompose_planar, decompose_spatial, polyline_tangent, segment_tangent, target_direction,
};
use intent::core::geometry::{closest_point_on_polyline, Vec2, Vec3, Vector};
use proptest::prelude::*;

/// Relative rounding allowance for a handful of f64 operations.
const ROUNDING: f64 = 1e-12;

fn close(a: f64, b: f64, scale: f64) -> bool {
    (a - b).abs() <= ROUNDING * scale.max(1.0)
}

#[test]
fn target_direction_points_at_the_target() {
    let d = target_direction(Vec2::new(0.0, 0.0), Vec2::new(0.03, 0.04)).unwrap();
    assert!(close(d.x, 0.6, 1.0) && close(d.y, 0.8, 1.0));
    assert_eq!(
        target_direction(Vec2::new(0.1, 0.1), Vec2::new(0.1, 0.1)),
        None
    );
}

#[test]
fn planar_split_by_hand() {
    // d = x axis, v = (2, 3): along 2, across +3 (left normal is +y).
    let c = decompose_planar(Vec2::new(2.0, 3.0), Vec2::new(5.0, 0.0));
    assert_eq!((c.parallel, c.orthogonal), (2.0, 3.0));
    // Right of the direction is negative.
    let c = decompose_planar(Vec2::new(0.0, -1.0), Vec2::new(1.0, 0.0));
    assert_eq!(c.orthogonal, -1.0);
}

#[test]
fn spatial_split_by_hand() {
    let c = decompose_spatial(Vec3::new(1.0, 2.0, 2.0), Vec3::new(0.0, 0.0, 3.0));
    assert!(close(c.parallel, 2.0, 1.0));
    assert!(close(c.orthogonal, 5f64.sqrt(), 1.0));
}

#[test]
fn zero_reference_gives_all_speed_across_and_no_nan() {
    let c = decompose_planar(Vec2::new(3.0, 4.0), Vec2::new(0.0, 0.0));
    assert_eq!((c.parallel, c.orthogonal), (0.0, 5.0));
    let c = decompose_spatial(Vec3::new(0.0, 3.0, 4.0), Vec3::new(f64::NAN, 0.0, 0.0));
    assert_eq!((c.parallel, c.orthogonal), (0.0, 5.0));
    let c = decompose_planar(Vec2::new(f64::INFINITY, 0.0), Vec2::new(1.0, 0.0));
    assert_eq!((c.parallel, c.orthogonal), (0.0, 0.0));
}

#[test]
fn polyline_projection_picks_the_closest_segment() {
    let path = [
        Vec2::new(0.0, 0.0),
        Vec2::new(1.0, 0.0),
        Vec2::new(1.0, 1.0),
    ];
    let p = closest_point_on_polyline(Vec2::new(1.2, 0.7), &path).unwrap();
    assert_eq!(p.segment, 1);
    assert!(close(p.point.x, 1.0, 1.0) && close(p.point.y, 0.7, 1.0));
    assert!(close(p.distance, 0.2, 1.0));
    let t = polyline_tangent(Vec2::new(0.5, -0.1), &path)
        .unwrap()
        .unwrap();
    assert_eq!(t, Vec2::new(1.0, 0.0));
    assert!(closest_point_on_polyline(Vec2::new(0.0, 0.0), &path[..1]).is_err());
    assert!(closest_point_on_polyline(Vec2::new(f64::NAN, 0.0), &path).is_err());
    assert_eq!(
        segment_tangent(Vec2::new(1.0, 1.0), Vec2::new(1.0, 1.0)),
        None
    );
}

fn finite() -> impl Strategy<Value = f64> {
    prop_oneof![-1e3..1e3f64, -1e-6..1e-6f64, Just(0.0)]
}

proptest! {
    #[test]
    fn planar_parts_rebuild_the_velocity(vx in finite(), vy in finite(), dx in finite(), dy in finite()) {
        let v = Vec2::new(vx, vy);
        let c = decompose_planar(v, Vec2::new(dx, dy));
        prop_assert!(c.parallel.is_finite() && c.orthogonal.is_finite());
        if let Some(d) = intent::core::geometry::normalize(Vec2::new(dx, dy)) {
            let rebuilt = d * c.parallel + d.perp() * c.orthogonal;
            let scale = v.norm();
            prop_assert!(close(rebuilt.x, v.x, scale) && close(rebuilt.y, v.y, scale));
        } else {
            prop_assert!(close(c.orthogonal, v.norm(), v.norm()));
        }
    }

    #[test]
    fn spatial_parts_keep_the_speed(vx in finite(), vy in finite(), vz in finite(),
                                    dx in finite(), dy in finite(), dz in finite()) {
        let v = Vec3::new(vx, vy, vz);
        let c = decompose_spatial(v, Vec3::new(dx, dy, dz));
        prop_assert!(c.parallel.is_finite() && c.orthogonal >= 0.0);
        let speed2 = c.parallel * c.parallel + c.orthogonal * c.orthogonal;
        prop_assert!((speed2 - v.norm_squared()).abs() <= 1e-9 * v.norm_squared().max(1e-300) + 1e-300);
    }

    #[test]
    fn any_finite_input_gives_finite_output(v in prop::array::uniform2(any::<f64>()), d in prop::array::uniform2(any::<f64>())) {
        let c = decompose_planar(Vec2::new(v[0], v[1]), Vec2::new(d[0], d[1]));
        if v.iter().all(|x| x.is_finite() && x.abs() < 1e150) {
            prop_assert!(c.parallel.is_finite() && c.orthogonal.is_finite());
        }
    }
}
