//! Regression tests, one per bug found by fuzzing, sweeps or review, each
//! named after what broke, with a header giving the cause and the fix.

use intent::core::hmm::Window;

/// `Window::ring` over an empty buffer with a non-zero `oldest`.
///
/// Cause: the capacity check `oldest < capacity` was skipped for an empty
/// buffer ("non-empty ring" only), and the head was then sliced as
/// `buffer[oldest * S..0]`, which panics for `oldest > 0`. Found by review of
/// the core's slicing sites while writing docs/errors.md (the panic-freedom
/// argument). Fix: an empty buffer gives the empty window whatever `oldest`.
#[test]
fn window_ring_over_an_empty_buffer_with_nonzero_oldest() {
    for n_streams in [1, 2, 3] {
        for oldest in [1, 7, usize::MAX] {
            let w = Window::ring(&[], n_streams, oldest, 0).unwrap();
            assert!(w.is_empty());
            assert_eq!(w.iter().count(), 0);
        }
    }
    // A non-empty buffer still refuses an `oldest` past its capacity.
    assert!(Window::ring(&[0, 0], 1, 2, 0).is_err());
    assert!(Window::ring(&[0, 0], 1, 0, 3).is_err());
}

/// The annotated copy (`replay --out`) of a small log could not be read
/// back: "chunk (de)compressed length exceeds limit".
///
/// Cause: `read_log` bounded each chunk's decompression by
/// max(stated uncompressed size, compressed size). zstd makes a chunk of one
/// short message *larger* than its content, and the sans-io reader's
/// decompression input request for such a chunk exceeded that bound, so a
/// valid file written by our own writer read back as a bad chunk. Found by
/// the `mcap_read` fuzz target (input in
/// tests/data/regressions/annotated_copy_small_zstd_chunk.mcap). Fix: bound
/// it by the whole chunk record instead (still never more than the file).
#[test]
fn annotated_copy_of_a_small_log_reads_back_intact() {
    use intent::log::{read_log, AnnotatedWriter, CountOnly};
    let input = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/regressions/annotated_copy_small_zstd_chunk.mcap");
    let dir = tempfile::tempdir().unwrap();
    let output = dir.path().join("copy.mcap");
    let copied = AnnotatedWriter::create(&input, &output)
        .and_then(AnnotatedWriter::commit)
        .unwrap();
    let back = read_log(&output, &mut CountOnly).unwrap();
    assert!(back.faults.is_empty(), "{:?}", back.faults);
    assert_eq!(back.messages, copied.messages);
}

/// A huge but finite velocity made `Recognizer::push` fail half way.
///
/// Cause: the velocity components are clamped to the f32 range, but the
/// PSD of a frame of such samples overflows f32 to +∞, and the codebook
/// then refused the spectrum as non-finite: `push` returned `NonFinite`
/// for a finite velocity *after* the framers had consumed the sample (the
/// documented contract is an error only for a non-finite velocity, with
/// nothing consumed). Found by the `recognizer` fuzz target. Fix: the
/// feature vector is saturated to the largest f32 before quantisation.
#[test]
fn recognizer_accepts_huge_finite_velocities() {
    use intent::core::Vec2;
    use intent::sim::model::IntentModel;
    let text = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("fuzz/seeds/model/tiny_power.json"),
    )
    .unwrap();
    for features in ["\"power\"", "{\"log_power\": {\"floor\": 1e-6}}"] {
        let text = text.replacen("\"power\"", features, 1);
        let model = IntentModel::from_json(&text).unwrap();
        let mut r = model.recognizer().unwrap();
        model
            .with_views(|rm| {
                for k in 0..100 {
                    let v = if k % 2 == 0 { 1e30 } else { -f64::MAX };
                    let out = r.push(rm, Vec2::new(v, 1e25), Vec2::new(1.0, 0.5)).unwrap();
                    assert!(out.posterior.is_finite());
                }
                assert!(r.frames() > 0 && r.decision().is_some());
            })
            .unwrap();
    }
}

/// A 655-byte file made the reader ask the allocator for 2.9 GB.
///
/// Cause: `mcap::parse_record` (through binrw) reserves a string's declared
/// u32 length before reading it; a corrupt compression-name length in a
/// chunk header declared 2.9 GB. Under a memory limit (libFuzzer's 2 GB
/// here, a small machine or `ulimit -v` elsewhere) the process aborts.
/// Found by the `mcap_read` fuzz target (input in
/// tests/data/regressions/huge_string_length_in_chunk_header.mcap). Fix:
/// every string, map and byte array a record declares is checked against
/// the record's length before it is parsed; the record is then a fault.
///
/// The same through the summary: `read_summary` (used by `inspect`) let the
/// `mcap` crate's summary reader parse a chunk index whose compression-name
/// length declared 3.1 GB (1,164-byte file, found by the same target after
/// the first fix: tests/data/regressions/huge_string_length_in_summary.mcap).
/// Fix: the summary records are length-checked the same way first; a
/// summary that fails is treated as absent (it is only an accelerator).
/// The annotated copy's own header read had the same hole (third run).
#[test]
fn huge_declared_string_length_is_a_fault_not_an_allocation() {
    use intent::log::{read_log, CountOnly};
    let input = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/regressions/huge_string_length_in_chunk_header.mcap");
    let r = read_log(&input, &mut CountOnly).unwrap();
    assert!(
        r.faults
            .iter()
            .any(|f| f.to_string().contains("runs past the record")),
        "{:?}",
        r.faults
    );
    let input = input.with_file_name("huge_string_length_in_summary.mcap");
    assert!(read_log(&input, &mut CountOnly).is_ok());
    assert_eq!(intent::log::read_summary(&input), None);
    // And through the annotated copy, which reads the input's header profile
    // itself (348-byte file, header string length 4 GB; third run). The
    // allocation cannot be observed here (overcommit lets it pass); the
    // fuzz target's malloc limit is the check. Here: a clean outcome.
    let input = input.with_file_name("huge_string_length_in_header.mcap");
    let r = read_log(&input, &mut CountOnly).unwrap();
    assert!(r
        .faults
        .iter()
        .any(|f| f.to_string().contains("runs past the record")));
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("copy.mcap");
    let copied = intent::log::AnnotatedWriter::create(&input, &out)
        .and_then(intent::log::AnnotatedWriter::commit)
        .unwrap();
    assert_eq!(copied.messages, 0);
}

/// A force limit of 1e-307 N was exceeded, and a limit of 1e188 N let an
/// infinite force out.
///
/// Cause: the norm clamp compared squared norms. For a limit below about
/// 1e-154 N both squares underflow to zero, so "0 ≤ 0" let any small force
/// through (|F| = 4e-304 N against the limit); above about 1e154 N the
/// bound's square is +∞, so an infinite force (huge damping × velocity)
/// passed "∞ ≤ ∞". The rate limit had the same blind spots. Found by the
/// `arbiter` fuzz target (two runs). Fix: the squares decide only when the
/// squared bound is a normal number; otherwise norms are compared (the rate
/// limit on half the change, which cannot overflow), and a scaled force
/// that still rounds above a subnormal limit becomes zero.
#[test]
fn arbiter_respects_a_subnormal_force_limit_and_rate() {
    use intent::core::assist::{saturate, Arbiter, ArbiterConfig, EffectorState, Scene};
    use intent::core::geometry::Vector;
    use intent::core::{Intent, Vec2};
    for limit in [1e-307, 5e-324, 1e-160, 1e-150] {
        for f in [
            Vec2::new(4e-304, 0.0),
            Vec2::new(3e-160, -2e-160),
            Vec2::new(1.0, 1.0),
        ] {
            let (s, _) = saturate(f, limit);
            assert!(s.norm() <= limit, "{f:?} at {limit}: {s:?}");
        }
    }
    let path = [Vec2::new(0.0, 0.0), Vec2::new(0.1, 0.0)];
    let scene = Scene::new(&path, &[], &[]);
    let config = ArbiterConfig {
        force_limit: 1e-307,
        rate_limit: Some(1e-200),
        blend_time: 0.0,
        ..ArbiterConfig::default()
    };
    let mut a = Arbiter::new(config).unwrap();
    let mut previous = Vec2::ZERO;
    for k in 0..50 {
        let y = if k % 2 == 0 { 0.004 } else { -0.004 };
        let out = a.update(
            Some(Intent::Following),
            &EffectorState::new(Vec2::new(0.05, y), Vec2::ZERO),
            &scene,
            1e-3,
        );
        assert!(out.force.norm() <= 1e-307);
        assert!((out.force - previous).norm() <= 1e-203 * (1.0 + 1e-9));
        previous = out.force;
    }
    // A rate bound that underflows to zero (rate·dt < 5e-324): no change at all.
    let frozen = ArbiterConfig {
        force_limit: 1e-320,
        rate_limit: Some(3.4e-322),
        blend_time: 0.0,
        ..ArbiterConfig::default()
    };
    let mut a = Arbiter::new(frozen).unwrap();
    for k in 0..10 {
        let y = if k % 2 == 0 { 0.004 } else { -0.004 };
        let state = EffectorState::new(Vec2::new(0.05, y), Vec2::ZERO);
        let out = a.update(Some(Intent::Following), &state, &scene, 1.25e-216);
        assert_eq!(out.force, Vec2::ZERO, "{out:?}");
    }
    // A huge limit: damping × velocity overflows; never a non-finite force.
    for rate_limit in [None, Some(1e300)] {
        let huge = ArbiterConfig {
            force_limit: 1.39e188,
            damping: 5.5e126,
            rate_limit,
            ..ArbiterConfig::default()
        };
        let mut a = Arbiter::new(huge).unwrap();
        for v in [9.6e191, 1.0, -1e300] {
            let out = a.update(
                Some(Intent::Following),
                &EffectorState::new(Vec2::new(0.05, 0.004), Vec2::new(v, 0.0)),
                &scene,
                1e-3,
            );
            assert!(
                out.force.is_finite() && out.force.norm() <= 1.39e188,
                "{out:?}"
            );
        }
    }
}

/// `intent replay LOG --json LOG` replaced the log with its own summary
/// (exit 0), and `--out F --json F` replaced the annotated copy.
///
/// Cause: only `--out` was compared with the input (inside
/// `AnnotatedWriter::create`); the JSON summary was written atomically over
/// whatever path it was given. Found while writing the cli-6 row of
/// docs/errors.md. Fix: `replay` checks every output against every input
/// (log, `--model`, `--scene`) and against the other output before it reads
/// anything (`common::refuse_overwriting`).
#[test]
fn replay_json_equal_to_the_input_log_is_refused() {
    use super::cli::{code, intent, stderr};
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("t.mcap");
    let o = intent(&["sim", "--assist", "off", "--out", log.to_str().unwrap()]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let before = std::fs::read(&log).unwrap();
    let o = intent(&[
        "replay",
        log.to_str().unwrap(),
        "--json",
        log.to_str().unwrap(),
    ]);
    assert_eq!(code(&o), 1);
    assert!(
        stderr(&o).contains("the output is the input file (--json names the log)"),
        "{}",
        stderr(&o)
    );
    assert_eq!(std::fs::read(&log).unwrap(), before);
    let both = dir.path().join("a.mcap");
    let o = intent(&[
        "replay",
        log.to_str().unwrap(),
        "--out",
        both.to_str().unwrap(),
        "--json",
        both.to_str().unwrap(),
    ]);
    assert_eq!(code(&o), 1);
    assert!(stderr(&o).contains("--out and --json name the same file"));
    assert!(!both.exists());
}

/// `intent sim --scene S --out S` replaced the scene file with the trial's
/// MCAP log (exit 0); `--model M --out M` the model file.
///
/// Cause: `sim` never compared its output with its inputs. Found while
/// writing the cli-4 row of docs/errors.md. Fix: refused before any work,
/// naming the input (`common::refuse_overwriting`).
#[test]
fn sim_out_equal_to_the_scene_file_is_refused() {
    use super::cli::{code, intent, stderr};
    let dir = tempfile::tempdir().unwrap();
    let scene = dir.path().join("scene.json");
    let text = intent::sim::scene::Scene::paper_default()
        .to_json_string(intent::sim::scene::Units::Millimetres);
    std::fs::write(&scene, &text).unwrap();
    let o = intent(&[
        "sim",
        "--scene",
        scene.to_str().unwrap(),
        "--out",
        scene.to_str().unwrap(),
    ]);
    assert_eq!(code(&o), 1);
    assert!(
        stderr(&o).contains("the output is the input file (--out names the --scene file)"),
        "{}",
        stderr(&o)
    );
    assert_eq!(std::fs::read_to_string(&scene).unwrap(), text);
}

/// `intent train LOG --out LOG` replaced the training log with the model
/// (exit 0).
///
/// Cause: `train` never compared its output with its inputs. Found while
/// writing the cli-5 row of docs/errors.md. Fix: refused before any log is
/// read (`common::refuse_overwriting`).
#[test]
fn train_out_equal_to_a_training_log_is_refused() {
    use super::cli::{code, intent, stderr};
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("t.mcap");
    let o = intent(&["sim", "--assist", "off", "--out", log.to_str().unwrap()]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let before = std::fs::read(&log).unwrap();
    let o = intent(&[
        "train",
        log.to_str().unwrap(),
        "--out",
        log.to_str().unwrap(),
    ]);
    assert_eq!(code(&o), 1);
    assert!(
        stderr(&o).contains("the output is the input file (--out names a training log)"),
        "{}",
        stderr(&o)
    );
    assert_eq!(std::fs::read(&log).unwrap(), before);
}

/// A scene file that was not JSON or held a bad value gave
/// `intent: error: scene: .: expected ident …` /
/// `obstacles[0].radius must be > 0 …`, without the file's name.
///
/// Cause: the CLI printed `SceneError` as is; only its read error names the
/// file (the parse and validation errors name the field). Found while
/// writing the cli-4 row of docs/errors.md. Fix: `common::load_scene` puts
/// the path in front of those (sim, train and replay all load scenes there).
#[test]
fn scene_file_errors_name_the_file() {
    use super::cli::{code, intent, stderr};
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("t.mcap");
    let bad = dir.path().join("bad-scene.json");
    for text in ["not json", "{\"units\": \"mm\", \"targets\": []}"] {
        std::fs::write(&bad, text).unwrap();
        for cmd in [
            &[
                "sim",
                "--scene",
                bad.to_str().unwrap(),
                "--out",
                out.to_str().unwrap(),
            ][..],
            &[
                "train",
                "--sim",
                "--scene",
                bad.to_str().unwrap(),
                "--out",
                out.to_str().unwrap(),
            ],
        ] {
            let o = intent(cmd);
            assert_eq!(code(&o), 1);
            assert!(
                stderr(&o).starts_with(&format!("intent: error: {}: ", bad.display())),
                "{}",
                stderr(&o)
            );
        }
    }
    assert!(!out.exists());
}

/// `intent sim --out /missing/t.mcap` said
/// `writing /missing/t.mcap: /missing/t.mcap: No such file or directory (os
/// error 2): No such file or directory (os error 2)`; `train` and `replay`
/// repeated their causes the same way.
///
/// Cause: the file errors print their source in their own message and also
/// return it as `source()`, and `main` printed the whole chain (`{:#}`).
/// Found while writing docs/errors.md. Fix: `main` leaves out a cause whose
/// text the message already holds; `sim` no longer adds the path again.
#[test]
fn cli_error_messages_do_not_repeat_their_cause() {
    use super::cli::{code, intent, stderr};
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("file");
    std::fs::write(&file, "x").unwrap();
    let out = file.join("t.mcap");
    let o = intent(&["sim", "--assist", "off", "--out", out.to_str().unwrap()]);
    assert_eq!(code(&o), 1);
    let err = stderr(&o);
    assert_eq!(err.matches("Not a directory").count(), 1, "{err}");
    assert_eq!(err.matches(out.to_str().unwrap()).count(), 1, "{err}");
}
