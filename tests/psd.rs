//! PSD framing (paper §3.1, eq. 3): window, one-sided PSD, streaming and batch.
//!
//! References: a full complex k-point rustfft transform in f64 (paper eq. 3
//! literally, |z_i|² + |z_{k−i}|²), hand-derived spectra of constants and
//! tones, Parseval's theorem, and numpy/scipy values in `data/psd_scipy.rs`.

use crate::util;
use intent::core::psd::{
    batch, hamming, FrameConfig, Framer, PsdEstimator, WindowKind, MAX_BINS, SUPPORTED_FRAME_LENS,
};
use intent::core::Error;
use proptest::prelude::*;
use rustfft::num_complex::Complex;
use rustfft::FftPlanner;
use std::f64::consts::PI;

#[rustfmt::skip]
#[path = "data/psd_scipy.rs"]
mod scipy;

/// f32 FFT error is proportional to the frame's total energy, not to each
/// bin's: the error of bin i, relative to the largest bin, stays below
/// ~eps_f32·log2(k)·(a few) ≈ 1.2e-7 · 8 · 10 for k ≤ 256.
const FFT_TOL: f64 = 1e-5;

/// One rounding of an f64 value to f32 is within half an f32 ulp
/// (2⁻²⁴ relative); the f64 cosines add far less.
const F32_ROUNDING: f64 = 0.5 * f32::EPSILON as f64 * (1.0 + 1e-9);

/// Window values from different f64 cosine implementations (libm, numpy)
/// agree to a few f64 ulps; after rounding to f32 they are within one
/// f32 rounding plus that.
const WINDOW_TOL: f64 = F32_ROUNDING + 1e-15;

const KINDS: [WindowKind; 2] = [WindowKind::Symmetric, WindowKind::Periodic];

fn window(kind: WindowKind, k: usize) -> Vec<f32> {
    let mut h = vec![0.0f32; k];
    hamming(kind, &mut h).unwrap();
    h
}

/// Paper eq. 3 through a full complex k-point transform in f64.
fn reference_psd(frame: &[f32], h: &[f32]) -> Vec<f64> {
    let k = frame.len();
    let mut z: Vec<Complex<f64>> = frame
        .iter()
        .zip(h)
        .map(|(&x, &w)| Complex::new(f64::from(x) * f64::from(w), 0.0))
        .collect();
    FftPlanner::new().plan_fft_forward(k).process(&mut z);
    let big_h = k as f64 * h.iter().map(|&w| f64::from(w).powi(2)).sum::<f64>();
    (0..=k / 2)
        .map(|i| {
            if i == 0 || i == k / 2 {
                z[i].norm_sqr() / big_h
            } else {
                (z[i].norm_sqr() + z[k - i].norm_sqr()) / big_h
            }
        })
        .collect()
}

/// Asserts `got` matches `want` bin by bin within `FFT_TOL` of the largest bin.
fn assert_close_to_peak(got: &[f32], want: &[f64], what: &str) {
    assert_eq!(got.len(), want.len(), "{what}: bin count");
    let peak = want.iter().cloned().fold(0.0, f64::max);
    for (i, (&g, &w)) in got.iter().zip(want).enumerate() {
        let err = (f64::from(g) - w).abs();
        assert!(
            err <= FFT_TOL * peak,
            "{what}: bin {i}: got {g}, want {w} (peak {peak})"
        );
    }
}

fn config(k: usize, hop: usize, kind: WindowKind) -> FrameConfig {
    FrameConfig::new(k, hop, kind).unwrap()
}

fn bits(values: &[f32]) -> Vec<u32> {
    values.iter().map(|v| v.to_bits()).collect()
}

// ---------------------------------------------------------------- window

#[test]
fn symmetric_window_is_the_closed_form_and_symmetric() {
    for k in (1..=40).chain(SUPPORTED_FRAME_LENS) {
        let h = window(WindowKind::Symmetric, k);
        for (n, &v) in h.iter().enumerate() {
            let exact = if k == 1 {
                1.0
            } else {
                0.54 - 0.46 * (2.0 * PI * n as f64 / (k - 1) as f64).cos()
            };
            assert!(
                (f64::from(v) - exact).abs() <= WINDOW_TOL * exact,
                "k {k} n {n}: {v} vs {exact}"
            );
            assert_eq!(
                v.to_bits(),
                h[k - 1 - n].to_bits(),
                "k {k} n {n}: not symmetric"
            );
        }
    }
}

#[test]
fn periodic_window_is_the_closed_form() {
    for k in (2..=40).chain(SUPPORTED_FRAME_LENS) {
        let h = window(WindowKind::Periodic, k);
        for (n, &v) in h.iter().enumerate() {
            let exact = 0.54 - 0.46 * (2.0 * PI * n as f64 / k as f64).cos();
            assert!(
                (f64::from(v) - exact).abs() <= WINDOW_TOL * exact,
                "k {k} n {n}: {v} vs {exact}"
            );
        }
    }
}

#[test]
fn windows_match_numpy_and_scipy() {
    let tables: [(usize, &[f64], &[f64]); 6] = [
        (8, scipy::NP_HAMMING_8, scipy::SCIPY_HAMMING_PERIODIC_8),
        (16, scipy::NP_HAMMING_16, scipy::SCIPY_HAMMING_PERIODIC_16),
        (32, scipy::NP_HAMMING_32, scipy::SCIPY_HAMMING_PERIODIC_32),
        (64, scipy::NP_HAMMING_64, scipy::SCIPY_HAMMING_PERIODIC_64),
        (
            128,
            scipy::NP_HAMMING_128,
            scipy::SCIPY_HAMMING_PERIODIC_128,
        ),
        (
            256,
            scipy::NP_HAMMING_256,
            scipy::SCIPY_HAMMING_PERIODIC_256,
        ),
    ];
    for (k, symmetric, periodic) in tables {
        for (kind, table) in [
            (WindowKind::Symmetric, symmetric),
            (WindowKind::Periodic, periodic),
        ] {
            let h = window(kind, k);
            assert_eq!(h.len(), table.len());
            for (n, (&v, &want)) in h.iter().zip(table).enumerate() {
                assert!(
                    (f64::from(v) - want).abs() <= WINDOW_TOL * want,
                    "{kind:?} k {k} n {n}: {v} vs numpy/scipy {want}"
                );
            }
        }
    }
}

#[test]
fn estimator_uses_the_configured_window_and_normalisation() {
    for k in SUPPORTED_FRAME_LENS {
        for kind in KINDS {
            let psd = PsdEstimator::new(config(k, k / 2, kind));
            let h = window(kind, k);
            assert_eq!(bits(psd.window()), bits(&h));
            let big_h = k as f64 * h.iter().map(|&w| f64::from(w).powi(2)).sum::<f64>();
            assert_eq!(psd.normalisation(), big_h);
        }
    }
}

#[test]
fn the_two_windows_differ() {
    // Guards against the kinds being swapped or ignored.
    let (s, p) = (
        window(WindowKind::Symmetric, 16),
        window(WindowKind::Periodic, 16),
    );
    assert_eq!(s[15], s[0]);
    assert!(p[15] > 0.1 && s[15] < 0.081, "{p:?} {s:?}");
}

// ---------------------------------------------------------------- config

#[test]
fn default_config_is_the_papers() {
    let c = FrameConfig::default();
    assert_eq!(
        (c.frame_len(), c.hop(), c.window()),
        (16, 8, WindowKind::Symmetric)
    );
    assert_eq!(c.n_bins(), 9);
    assert_eq!(c, config(16, 8, WindowKind::Symmetric));
}

#[test]
fn n_frames_counts_the_whole_frames_brute_force() {
    for k in SUPPORTED_FRAME_LENS {
        for hop in [1, 2, 3, k / 2, k - 1, k] {
            let c = config(k, hop, WindowKind::Symmetric);
            assert_eq!(c.n_bins(), k / 2 + 1);
            for len in (0..3 * k + 5).chain([1000, 4099]) {
                let brute = (0..).map(|f| f * hop).take_while(|s| s + k <= len).count();
                assert_eq!(c.n_frames(len), brute, "k {k} hop {hop} len {len}");
                assert_eq!(c.output_len(len), brute * (k / 2 + 1));
            }
        }
    }
}

#[test]
fn bad_configs_give_their_errors() {
    for k in [0, 1, 2, 4, 12, 15, 17, 100, 512, 1024, usize::MAX] {
        assert_eq!(
            FrameConfig::new(k, 1, WindowKind::Symmetric),
            Err(Error::UnsupportedFrameLength { frame_len: k })
        );
    }
    for k in SUPPORTED_FRAME_LENS {
        for hop in [0, k + 1, usize::MAX] {
            assert_eq!(
                FrameConfig::new(k, hop, WindowKind::Periodic),
                Err(Error::InvalidHop { hop, frame_len: k })
            );
        }
        assert!(FrameConfig::new(k, 1, WindowKind::Periodic).is_ok());
        assert!(FrameConfig::new(k, k, WindowKind::Periodic).is_ok());
    }
    assert_eq!(
        hamming(WindowKind::Symmetric, &mut []),
        Err(Error::Empty { what: "out" })
    );
}

// ---------------------------------------------------------------- spectrum

#[test]
fn random_frames_match_rustfft_for_every_length() {
    let mut rng = util::rng(0x5eed_0001);
    for k in SUPPORTED_FRAME_LENS {
        for kind in KINDS {
            let psd = PsdEstimator::new(config(k, k, kind));
            for trial in 0..20 {
                // Velocities of a few cm/s with an offset, like a hand controller.
                let offset = if trial % 2 == 0 { 0.0 } else { 0.05 };
                let frame: Vec<f32> = util::uniform_f32(&mut rng, k, -0.1, 0.1)
                    .into_iter()
                    .map(|v| v + offset)
                    .collect();
                let mut got = [f32::NAN; MAX_BINS];
                psd.frame(&frame, &mut got).unwrap();
                let want = reference_psd(&frame, psd.window());
                assert_close_to_peak(&got[..k / 2 + 1], &want, &format!("k {k} {kind:?}"));
            }
        }
    }
}

#[test]
fn batch_matches_rustfft_frame_by_frame() {
    let mut rng = util::rng(0x5eed_0002);
    for k in SUPPORTED_FRAME_LENS {
        for hop in [1, 3, k / 2, k] {
            let c = config(k, hop, WindowKind::Symmetric);
            let signal = util::uniform_f32(&mut rng, 3 * k + 7, -1.0, 1.0);
            let mut out = vec![f32::NAN; c.output_len(signal.len()) + 5];
            let frames = batch(c, &signal, &mut out).unwrap();
            assert_eq!(frames, c.n_frames(signal.len()));
            let h = window(WindowKind::Symmetric, k);
            let nb = c.n_bins();
            for f in 0..frames {
                let want = reference_psd(&signal[f * hop..f * hop + k], &h);
                assert_close_to_peak(
                    &out[f * nb..(f + 1) * nb],
                    &want,
                    &format!("k {k} hop {hop} frame {f}"),
                );
            }
            assert!(
                out[frames * nb..].iter().all(|v| v.is_nan()),
                "wrote past the rows"
            );
        }
    }
}

#[test]
fn matches_scipy_spectrogram_with_fs_equal_to_k() {
    for case in scipy::SPECTROGRAMS {
        let (k, hop, signal, want) = (case.k, case.hop, case.signal, case.psd);
        // Our window is np.hamming(k) rounded to f32; scipy used the f64
        // array, a relative difference below 1e-7 per value, within FFT_TOL.
        let c = config(k, hop, WindowKind::Symmetric);
        let ours = PsdEstimator::new(c);
        assert_eq!(ours.window().len(), case.window.len());
        for (&v, &w) in ours.window().iter().zip(case.window) {
            assert!(
                (f64::from(v) - w).abs() <= WINDOW_TOL * w,
                "k {k}: {v} vs {w}"
            );
        }
        let nb = c.n_bins();
        let mut out = vec![0.0f32; c.output_len(signal.len())];
        let frames = batch(c, signal, &mut out).unwrap();
        assert_eq!(frames * nb, want.len(), "k {k} hop {hop}: frame count");
        for f in 0..frames {
            let row = &want[f * nb..(f + 1) * nb];
            assert_close_to_peak(
                &out[f * nb..(f + 1) * nb],
                row,
                &format!("scipy k {k} hop {hop} frame {f}"),
            );
        }
    }
}

#[test]
fn constant_signal_puts_its_power_at_dc() {
    // Hand derivation: z_0 = c·Σh, so P_0 = c²(Σh)²/H. The periodic window's
    // DFT is k·(0.54, −0.23, 0, …, 0, −0.23), so for it z_1 = −0.23·k·c and
    // every other bin is zero; the symmetric window leaks a little into all bins.
    let c_value = 0.07f32;
    for k in SUPPORTED_FRAME_LENS {
        for kind in KINDS {
            let psd = PsdEstimator::new(config(k, k, kind));
            let h = psd.window();
            let sum_h: f64 = h.iter().map(|&w| f64::from(w)).sum();
            let big_h = psd.normalisation();
            let c = f64::from(c_value);
            let mut got = [0.0f32; MAX_BINS];
            psd.frame(&vec![c_value; k], &mut got).unwrap();
            let got = &got[..k / 2 + 1];
            let p0 = (c * sum_h).powi(2) / big_h;
            assert!(
                (f64::from(got[0]) - p0).abs() <= FFT_TOL * p0,
                "k {k} {kind:?}: P0 {} vs {p0}",
                got[0]
            );
            assert!(
                got[1..].iter().all(|&p| p < got[0]),
                "k {k} {kind:?}: {got:?}"
            );
            if kind == WindowKind::Periodic {
                let p1 = 2.0 * (0.23 * k as f64 * c).powi(2) / big_h;
                assert!(
                    (f64::from(got[1]) - p1).abs() <= FFT_TOL * p0,
                    "k {k}: P1 {} vs {p1}",
                    got[1]
                );
                assert!(
                    got[2..].iter().all(|&p| f64::from(p) <= FFT_TOL * p0),
                    "k {k}: {got:?}"
                );
            }
        }
    }
}

#[test]
fn pure_tone_peaks_at_its_bin() {
    // x_n = cos(2πjn/k). With the periodic window the DFT of h·x is
    // ½(W[i−j] + W[i+j]) with W = k·(0.54 δ₀ − 0.23 δ_{±1}), so for
    // 2 ≤ j ≤ k/2−2: P_j = 2(0.27k)²/H, P_{j±1} = 2(0.115k)²/H, all else 0.
    for k in SUPPORTED_FRAME_LENS {
        for kind in KINDS {
            let psd = PsdEstimator::new(config(k, k, kind));
            let big_h = psd.normalisation();
            for j in 0..=k / 2 {
                let tone: Vec<f32> = (0..k)
                    .map(|n| (2.0 * PI * (j * n) as f64 / k as f64).cos() as f32)
                    .collect();
                let mut got = [0.0f32; MAX_BINS];
                psd.frame(&tone, &mut got).unwrap();
                let got = &got[..k / 2 + 1];
                let argmax = (0..got.len())
                    .max_by(|&a, &b| got[a].total_cmp(&got[b]))
                    .unwrap();
                assert_eq!(argmax, j, "k {k} {kind:?} tone {j}: {got:?}");
                if kind == WindowKind::Periodic && (2..=k / 2 - 2).contains(&j) {
                    let mut want = vec![0.0; k / 2 + 1];
                    want[j] = 2.0 * (0.27 * k as f64).powi(2) / big_h;
                    want[j - 1] = 2.0 * (0.115 * k as f64).powi(2) / big_h;
                    want[j + 1] = want[j - 1];
                    assert_close_to_peak(got, &want, &format!("k {k} tone {j}"));
                }
            }
        }
    }
}

#[test]
fn parseval_with_the_window_energy() {
    // Σ over all k bins |z|² = k·Σ(h·x)², and the one-sided bins times H
    // add up to exactly that sum (each of z_i, z_{k−i} counted once).
    let mut rng = util::rng(0x5eed_0003);
    for k in SUPPORTED_FRAME_LENS {
        for kind in KINDS {
            let psd = PsdEstimator::new(config(k, k, kind));
            for _ in 0..10 {
                let frame = util::uniform_f32(&mut rng, k, -2.0, 2.0);
                let mut got = [0.0f32; MAX_BINS];
                psd.frame(&frame, &mut got).unwrap();
                let lhs: f64 = got[..k / 2 + 1].iter().map(|&p| f64::from(p)).sum::<f64>()
                    * psd.normalisation();
                let rhs = k as f64
                    * frame
                        .iter()
                        .zip(psd.window())
                        .map(|(&x, &h)| (f64::from(x) * f64::from(h)).powi(2))
                        .sum::<f64>();
                assert!(
                    (lhs - rhs).abs() <= FFT_TOL * rhs,
                    "k {k} {kind:?}: {lhs} vs {rhs}"
                );
            }
        }
    }
}

// ---------------------------------------------------------------- streaming

/// Feeds `signal` to a framer in `chunks` (cycled), alternating the three
/// push forms, and returns the PSD rows it emitted, flattened.
fn stream(c: FrameConfig, signal: &[f32], chunks: &[usize]) -> Vec<f32> {
    let mut framer = Framer::new(c);
    let mut rows = Vec::new();
    let mut rest = signal;
    for (i, &len) in chunks.iter().cycle().enumerate() {
        if rest.is_empty() {
            break;
        }
        let (now, later) = rest.split_at(len.min(rest.len()));
        rest = later;
        match i % 3 {
            0 => {
                for &x in now {
                    if let Some(p) = framer.push(x).unwrap() {
                        rows.extend_from_slice(p);
                    }
                }
            }
            1 => {
                let mut out = vec![0.0; framer.frames_after(now.len()) * c.n_bins()];
                let n = framer.push_slice(now, &mut out).unwrap();
                assert_eq!(n * c.n_bins(), out.len());
                rows.extend_from_slice(&out);
            }
            _ => {
                let expected = framer.frames_after(now.len());
                let n = framer
                    .push_slice_with(now, |p| rows.extend_from_slice(p))
                    .unwrap();
                assert_eq!(n, expected);
            }
        }
        assert!(framer.buffered() < c.frame_len());
    }
    rows
}

fn any_config() -> impl Strategy<Value = FrameConfig> {
    (0..SUPPORTED_FRAME_LENS.len(), any::<bool>(), any::<u16>()).prop_map(|(i, periodic, h)| {
        let k = SUPPORTED_FRAME_LENS[i];
        let kind = if periodic {
            WindowKind::Periodic
        } else {
            WindowKind::Symmetric
        };
        config(k, 1 + usize::from(h) % k, kind)
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(300))]

    #[test]
    fn streaming_equals_batch_bit_for_bit(
        c in any_config(),
        signal in prop::collection::vec(-10.0f32..10.0, 0..700),
        // Short chunks exercise the buffer; long ones the in-place frames.
        chunks in prop::collection::vec(prop_oneof![1usize..20, 1usize..800], 1..8),
    ) {
        let mut out = vec![0.0; c.output_len(signal.len())];
        let frames = PsdEstimator::new(c).batch(&signal, &mut out).unwrap();
        prop_assert_eq!(frames, c.n_frames(signal.len()));
        let streamed = stream(c, &signal, &chunks);
        prop_assert_eq!(bits(&streamed), bits(&out));
    }

    #[test]
    fn reset_starts_a_fresh_stream(
        c in any_config(),
        junk in prop::collection::vec(-1.0f32..1.0, 0..300),
        signal in prop::collection::vec(-1.0f32..1.0, 0..300),
    ) {
        let mut framer = Framer::new(c);
        framer.push_slice_with(&junk, |_| {}).unwrap();
        framer.reset();
        prop_assert_eq!(framer.buffered(), 0);
        let mut rows = Vec::new();
        framer.push_slice_with(&signal, |p| rows.extend_from_slice(p)).unwrap();
        prop_assert_eq!(bits(&rows), bits(&stream(c, &signal, &[usize::MAX])));
    }
}

#[test]
fn first_frame_completes_with_sample_k_then_every_hop() {
    for k in SUPPORTED_FRAME_LENS {
        for hop in [1, 5.min(k), k / 2, k] {
            let mut framer = Framer::new(config(k, hop, WindowKind::Symmetric));
            let completions: Vec<usize> = (1..=4 * k)
                .filter(|_| framer.push(0.5).unwrap().is_some())
                .collect();
            let want: Vec<usize> = (0..)
                .map(|f| k + f * hop)
                .take_while(|&n| n <= 4 * k)
                .collect();
            assert_eq!(completions, want, "k {k} hop {hop}");
        }
    }
}

// ---------------------------------------------------------------- bad input

#[test]
fn nan_sample_is_rejected_and_the_framer_unchanged() {
    let c = FrameConfig::default();
    let signal = util::uniform_f32(&mut util::rng(0x5eed_0004), 60, -1.0, 1.0);
    let mut framer = Framer::new(c);
    let mut rows = Vec::new();
    for (n, &x) in signal.iter().enumerate() {
        if n % 7 == 3 {
            for bad in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
                let before = framer.buffered();
                assert_eq!(
                    framer.push(bad),
                    Err(Error::NonFinite {
                        what: "sample",
                        index: 0
                    })
                );
                assert_eq!(framer.buffered(), before);
            }
        }
        if let Some(p) = framer.push(x).unwrap() {
            rows.extend_from_slice(p);
        }
    }
    let mut want = vec![0.0; c.output_len(signal.len())];
    batch(c, &signal, &mut want).unwrap();
    assert_eq!(bits(&rows), bits(&want));
}

#[test]
fn nan_in_a_slice_consumes_nothing() {
    let c = FrameConfig::default();
    let mut framer = Framer::new(c);
    framer.push_slice_with(&[0.1; 5], |_| {}).unwrap();
    let mut samples = [0.2f32; 40];
    samples[17] = f32::NAN;
    let mut out = [7.0f32; 5 * 9];
    assert_eq!(
        framer.push_slice(&samples, &mut out),
        Err(Error::NonFinite {
            what: "samples",
            index: 17
        })
    );
    assert!(out.iter().all(|&v| v == 7.0), "wrote on error");
    let mut called = false;
    assert_eq!(
        framer.push_slice_with(&samples, |_| called = true),
        Err(Error::NonFinite {
            what: "samples",
            index: 17
        })
    );
    assert!(!called);
    // Unchanged: the stream continues as if the slice had never come.
    let mut rows = Vec::new();
    framer
        .push_slice_with(&[0.3; 27], |p| rows.extend_from_slice(p))
        .unwrap();
    let mut signal = vec![0.1f32; 5];
    signal.extend_from_slice(&[0.3; 27]);
    let mut want = vec![0.0; c.output_len(signal.len())];
    batch(c, &signal, &mut want).unwrap();
    assert_eq!(bits(&rows), bits(&want));
}

#[test]
fn too_small_outputs_give_buffer_too_small() {
    let c = FrameConfig::default();
    let signal = [0.3f32; 100]; // 11 frames of 9 bins
    let mut out = [5.0f32; 98];
    assert_eq!(
        batch(c, &signal, &mut out),
        Err(Error::BufferTooSmall {
            what: "out",
            required: 99,
            actual: 98
        })
    );
    assert!(out.iter().all(|&v| v == 5.0));

    let mut framer = Framer::new(c);
    assert_eq!(
        framer.push_slice(&signal, &mut out),
        Err(Error::BufferTooSmall {
            what: "out",
            required: 99,
            actual: 98
        })
    );
    assert_eq!(framer.buffered(), 0, "consumed samples on error");
    assert!(out.iter().all(|&v| v == 5.0));

    let psd = PsdEstimator::new(c);
    assert_eq!(
        psd.frame(&signal[..16], &mut [0.0; 8]),
        Err(Error::BufferTooSmall {
            what: "out",
            required: 9,
            actual: 8
        })
    );
    assert_eq!(
        psd.frame(&signal[..15], &mut [0.0; 9]),
        Err(Error::LengthMismatch {
            what: "frame",
            expected: 16,
            actual: 15
        })
    );
}

#[test]
fn non_finite_batch_input_names_the_sample() {
    let c = config(32, 4, WindowKind::Periodic);
    let mut signal = vec![0.01f32; 200];
    signal[150] = f32::NEG_INFINITY;
    let mut out = vec![1.0f32; c.output_len(200)];
    assert_eq!(
        batch(c, &signal, &mut out),
        Err(Error::NonFinite {
            what: "signal",
            index: 150
        })
    );
    assert!(out.iter().all(|&v| v == 1.0));
    let mut frame = [0.0f32; 32];
    frame[3] = f32::NAN;
    assert_eq!(
        PsdEstimator::new(c).frame(&frame, &mut [0.0; 17]),
        Err(Error::NonFinite {
            what: "frame",
            index: 3
        })
    );
}

#[test]
fn short_and_empty_signals_give_no_frames() {
    for k in SUPPORTED_FRAME_LENS {
        let c = config(k, 1, WindowKind::Symmetric);
        assert_eq!(batch(c, &[], &mut []), Ok(0));
        assert_eq!(batch(c, &vec![1.0; k - 1], &mut []), Ok(0));
        let mut framer = Framer::new(c);
        assert_eq!(framer.push_slice(&vec![1.0; k - 1], &mut []), Ok(0));
        assert_eq!(framer.buffered(), k - 1);
    }
}
