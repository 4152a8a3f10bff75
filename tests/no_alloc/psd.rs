//! Allocation-free checks of the psd module: building, pushing one sample,
//! pushing slices and batch framing allocate nothing.

use super::count_allocations;
use intent::core::psd::{FrameConfig, Framer, PsdEstimator, WindowKind, MAX_BINS};

/// A deterministic test signal: a slow sine with a small fast ripple (m/s).
fn sample(n: usize) -> f32 {
    let t = n as f32 * 0.01;
    0.05 * (6.0 * t).sin() + 0.002 * (90.0 * t).cos()
}

#[test]
fn framer_push_is_allocation_free() {
    let signal: Vec<f32> = (0..2000).map(sample).collect();
    let (frames, allocations) = count_allocations(|| {
        let mut framer = Framer::new(FrameConfig::default());
        let mut frames = 0usize;
        for &x in &signal {
            if let Ok(Some(psd)) = framer.push(x) {
                frames += usize::from(psd[0].is_finite());
            }
        }
        let rejected = framer.push(f32::NAN).is_err();
        framer.reset();
        frames + usize::from(rejected)
    });
    assert_eq!(frames, FrameConfig::default().n_frames(2000) + 1);
    assert_eq!(allocations, 0);
}

#[test]
fn framer_push_slice_is_allocation_free() {
    let signal: Vec<f32> = (0..4096).map(sample).collect();
    let config = FrameConfig::new(256, 32, WindowKind::Periodic).unwrap();
    let mut out = vec![0.0f32; config.output_len(signal.len()) + MAX_BINS];
    let (frames, allocations) = count_allocations(|| {
        let mut framer = Framer::new(config);
        let mut frames = 0;
        for chunk in signal.chunks(300) {
            frames += framer.push_slice(chunk, &mut out).unwrap_or(0);
        }
        let mut sum = 0.0f32;
        for chunk in signal.chunks(77) {
            frames += framer.push_slice_with(chunk, |p| sum += p[1]).unwrap_or(0);
        }
        (frames, sum.is_finite())
    });
    assert_eq!(frames, (config.n_frames(2 * signal.len()), true));
    assert_eq!(allocations, 0);
}

#[test]
fn batch_is_allocation_free() {
    let signal: Vec<f32> = (0..4096).map(sample).collect();
    let config = FrameConfig::default();
    let mut out = vec![0.0f32; config.output_len(signal.len())];
    let (frames, allocations) = count_allocations(|| {
        let psd = PsdEstimator::new(config);
        let frames = psd.batch(&signal, &mut out).unwrap_or(0);
        let mut one = [0.0f32; MAX_BINS];
        let frame_ok = psd.frame(&signal[..16], &mut one).is_ok();
        let one_call = intent::core::psd::batch(config, &signal, &mut out).unwrap_or(0);
        (frames, frame_ok, one_call)
    });
    assert_eq!(frames, (config.n_frames(4096), true, config.n_frames(4096)));
    assert_eq!(allocations, 0);
}
