//! The recogniser's push (the real-time path) allocates nothing.

use super::count_allocations;
use intent::core::hmm::{HmmView, Shape};
use intent::core::recognizer::{Recognizer, RecognizerConfig, RecognizerModel};
use intent::core::stillness::StillRule;
use intent::core::vq::Codebook;
use intent::core::Vec2;

#[test]
fn recogniser_push_is_allocation_free() {
    let book: Vec<f32> = (0..4 * 9).map(|i| i as f32 * 1e-4).collect();
    let symbols = [4usize, 4];
    let shape = Shape::new(2, &symbols).unwrap();
    let e = [0.25f64; 16];
    let views = [
        HmmView::new(shape, &[1.0, 0.0], &[0.5, 0.5, 0.0, 1.0], &e).unwrap(),
        HmmView::new(shape, &[0.5, 0.5], &[0.9, 0.1, 0.1, 0.9], &e).unwrap(),
    ];
    let cb = Codebook::new(&book, 9).unwrap();
    let priors = [0.5f64.ln(); 2];
    let model = RecognizerModel::new(cb, cb, &views, &priors).unwrap();
    // With a still rule, so that its tracker is on the measured path too.
    let config = RecognizerConfig {
        window: 6,
        min_frames: 2,
        still: Some(StillRule {
            speed_mps: 0.05,
            duration_s: 0.16,
            class: 0,
        }),
        ..RecognizerConfig::default()
    };
    let mut r = Recognizer::new(config, &model).unwrap();
    let v: Vec<Vec2> = (0..2000)
        .map(|i| Vec2::new((i as f64 * 0.1).sin() * 0.1, 0.02))
        .collect();
    let d = vec![Vec2::new(1.0, 0.0); v.len()];
    let mut out = vec![None; v.len()];
    let (frames, allocations) = count_allocations(|| {
        let mut frames = 0;
        for (i, (&a, &b)) in v.iter().zip(&d).enumerate() {
            let _ = r.set_context(&[-(i as f64 % 3.0), 0.0]);
            frames += usize::from(
                r.push(&model, a, b)
                    .map(|o| o.frame_completed)
                    .unwrap_or(false),
            );
        }
        let _ = r.push(&model, Vec2::new(f64::NAN, 0.0), d[0]);
        r.reset();
        frames + r.push_slice(&model, &v, &d, &mut out).unwrap_or(0)
    });
    assert!(frames > 400);
    assert_eq!(allocations, 0);
}
