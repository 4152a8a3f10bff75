//! The decomposition and polyline geometry allocate nothing.

use super::count_allocations;
use intent::core::decompose::{decompose_planar, polyline_tangent, target_direction};
use intent::core::geometry::Vec2;

#[test]
fn decomposition_is_allocation_free() {
    let path = [
        Vec2::new(0.0, 0.0),
        Vec2::new(0.08, 0.05),
        Vec2::new(-0.08, 0.05),
    ];
    let (sum, allocations) = count_allocations(|| {
        let mut sum = 0.0;
        for i in 0..1000 {
            let p = Vec2::new(i as f64 * 1e-4, 0.01);
            let d = target_direction(p, path[1]).unwrap_or_default();
            let t = polyline_tangent(p, &path)
                .ok()
                .flatten()
                .unwrap_or_default();
            sum += decompose_planar(Vec2::new(0.1, 0.02), d).parallel
                + decompose_planar(Vec2::new(0.1, 0.02), t).orthogonal;
        }
        sum
    });
    assert!(sum.is_finite());
    assert_eq!(allocations, 0);
}
