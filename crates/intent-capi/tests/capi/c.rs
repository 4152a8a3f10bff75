//! The C and C++ programs, compiled with the system's `cc` and `c++`
//! against `libintent_capi.a` (the link line from `--print
//! native-static-libs`) and run:
//! - `tests/c/bad_input.c`: the rows capi-1 to capi-11 and capi-13 of docs/errors.md;
//! - `tests/c/replay_si.c`: a recorded trial in SI units stepped from C
//!   gives the simulator's own recorded forces bit for bit;
//! - `examples/c/servo_loop.c` under `hd_shim.h` and
//!   `examples/cpp/haptic_thread.cpp` under `chai_shim.hpp`, replaying a
//!   recorded assisted trial: their force traces equal, bit for bit, the
//!   forces the ABI gives from Rust for the same inputs (the device's mm
//!   converted to m as the programs do).
//!
//! A missing compiler fails the test (scripts/test-all.sh installs gcc and
//! g++ when they are missing).

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

use super::common::{assisted_trial, paper_scene_json, Handle, STEP_NS};
use intent_capi::status::INTENT_OK;
use intent_capi::IntentSample;
use intent_sim::builtin::BUILTIN_MODEL_JSON;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// The static library and the native libraries it needs.
struct StaticLib {
    archive: PathBuf,
    native: Vec<String>,
}

/// Builds the static library as `cargo rustc` does for a C user (once per
/// test binary) and reads its link line from rustc.
fn static_lib() -> &'static StaticLib {
    static LIB: OnceLock<StaticLib> = OnceLock::new();
    LIB.get_or_init(|| {
        let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
        let mut cmd = Command::new(cargo);
        cmd.current_dir(root()).args([
            "rustc",
            "-p",
            "intent-capi",
            "--lib",
            "--crate-type",
            "staticlib",
            "--message-format",
            "json",
        ]);
        if !cfg!(debug_assertions) {
            cmd.arg("--release");
        }
        let out = cmd
            .args(["--", "--print", "native-static-libs"])
            .output()
            .expect("cargo runs");
        assert!(
            out.status.success(),
            "cargo rustc failed:\n{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let mut archive = None;
        let mut native = None;
        for line in String::from_utf8_lossy(&out.stdout).lines() {
            let Ok(msg) = serde_json::from_str::<serde_json::Value>(line) else {
                continue;
            };
            let text = msg["message"]["message"].as_str().unwrap_or("");
            if let Some(libs) = text.strip_prefix("native-static-libs: ") {
                native = Some(libs.split_whitespace().map(String::from).collect());
            }
            if msg["reason"] == "compiler-artifact" && msg["target"]["name"] == "intent_capi" {
                archive = msg["filenames"]
                    .as_array()
                    .into_iter()
                    .flatten()
                    .filter_map(|f| f.as_str())
                    .find(|f| f.ends_with(".a"))
                    .map(PathBuf::from);
            }
        }
        StaticLib {
            archive: archive.expect("cargo reports libintent_capi.a"),
            native: native.expect("rustc prints native-static-libs"),
        }
    })
}

/// Compiles `sources` with `compiler` and `flags` against the static
/// library into `out`.
fn compile(compiler: &str, flags: &[&str], sources: &[PathBuf], out: &Path) {
    let lib = static_lib();
    let root = root();
    let status = Command::new(compiler)
        .args(flags)
        .arg("-O2")
        .arg("-Wall")
        .arg("-Wextra")
        .arg("-Werror")
        .arg(format!("-I{}", root.join("include").display()))
        .arg(format!("-I{}", root.join("examples/c").display()))
        .arg(format!("-I{}", root.join("examples/cpp").display()))
        .args(sources)
        .arg(&lib.archive)
        .args(&lib.native)
        .arg("-o")
        .arg(out)
        .status()
        .unwrap_or_else(|e| {
            panic!("{compiler} is missing ({e}): install it (apt-get install -y gcc g++)")
        });
    assert!(status.success(), "{compiler} failed on {sources:?}");
}

#[test]
fn bad_input_gets_its_status_zero_force_and_no_crash_in_c() {
    let dir = tempfile::tempdir().unwrap();
    let exe = dir.path().join("bad_input");
    compile(
        "cc",
        &["-std=c11"],
        &[Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/c/bad_input.c")],
        &exe,
    );
    let out = Command::new(&exe).output().unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "bad_input.c failed:\n{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let passed: usize = stdout
        .trim()
        .strip_suffix(" passed, 0 failed")
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("unexpected output {stdout:?}"));
    assert!(passed > 150, "{passed} checks");
}

/// A double as the 16 hex digits of its bits (the shims' format).
fn hex(x: f64) -> String {
    format!("{:016x}", x.to_bits())
}

/// The device's readings of a recorded trial: position in mm and velocity
/// in mm/s, as an OpenHaptics device reports them.
struct Recording {
    time_ns: Vec<i64>,
    position_mm: Vec<[f64; 3]>,
    velocity_mm: Vec<[f64; 3]>,
}

impl Recording {
    fn of_trial(scene: &str, subject: usize, seed: u64) -> Self {
        let trial = assisted_trial(scene, subject, seed);
        let steps = &trial.trace.steps;
        Self {
            time_ns: (0..steps.len() as i64).map(|k| k * STEP_NS).collect(),
            position_mm: steps
                .iter()
                .map(|s| [s.position.x * 1000.0, s.position.y * 1000.0, 0.0])
                .collect(),
            velocity_mm: steps
                .iter()
                .map(|s| [s.velocity.x * 1000.0, s.velocity.y * 1000.0, 0.0])
                .collect(),
        }
    }

    fn write(&self, path: &Path) {
        let mut text = String::new();
        for k in 0..self.time_ns.len() {
            let p = self.position_mm[k];
            let v = self.velocity_mm[k];
            text += &format!(
                "{} {} {} {} {} {} {}\n",
                self.time_ns[k],
                hex(p[0]),
                hex(p[1]),
                hex(p[2]),
                hex(v[0]),
                hex(v[1]),
                hex(v[2])
            );
        }
        std::fs::write(path, text).unwrap();
    }

    /// The forces the ABI gives for these readings, converted to SI as the
    /// programs convert them.
    fn forces(&self, scene: Option<&str>, with_velocity: bool) -> Vec<[u64; 3]> {
        let mut handle = Handle::new(BUILTIN_MODEL_JSON, scene).unwrap();
        (0..self.time_ns.len())
            .map(|k| {
                let sample = IntentSample {
                    time_ns: self.time_ns[k],
                    position: self.position_mm[k].map(|x| x / 1000.0),
                    velocity: self.velocity_mm[k].map(|x| x / 1000.0),
                    has_velocity: i32::from(with_velocity),
                    enable: intent_capi::INTENT_ENABLE_NONE,
                };
                let (status, out) = handle.step(&sample);
                assert_eq!(status, INTENT_OK, "step {k}");
                out.force.map(f64::to_bits)
            })
            .collect()
    }
}

/// Runs a compiled example over `trial` and reads the force trace it
/// commanded (time, bits of fx, fy, fz).
fn run_example(exe: &Path, args: &[&str], trial: &Path, dir: &Path) -> Vec<(i64, [u64; 3])> {
    let forces = dir.join("forces.txt");
    let out = Command::new(exe)
        .args(args)
        .env("HD_SHIM_TRIAL", trial)
        .env("HD_SHIM_FORCES", &forces)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{} {args:?} failed:\n{}\n{}",
        exe.display(),
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    std::fs::read_to_string(&forces)
        .unwrap()
        .lines()
        .map(|line| {
            let f: Vec<&str> = line.split(' ').collect();
            assert_eq!(f.len(), 4, "{line:?}");
            let bits = |s: &str| u64::from_str_radix(s, 16).unwrap();
            (f[0].parse().unwrap(), [bits(f[1]), bits(f[2]), bits(f[3])])
        })
        .collect()
}

fn assert_same_trace(name: &str, got: &[(i64, [u64; 3])], rec: &Recording, want: &[[u64; 3]]) {
    assert_eq!(got.len(), want.len(), "{name}: steps");
    for (k, ((t, f), w)) in got.iter().zip(want).enumerate() {
        assert_eq!(*t, rec.time_ns[k], "{name}: time of step {k}");
        assert_eq!(f, w, "{name}: force of step {k}");
    }
    let nonzero = want.iter().filter(|f| **f != [0; 3]).count();
    assert!(
        nonzero > want.len() / 2,
        "{name}: {nonzero} steps with a force"
    );
}

#[test]
fn the_c_servo_loop_replays_a_trial_with_the_rust_forces_bit_for_bit() {
    let dir = tempfile::tempdir().unwrap();
    let scene = paper_scene_json();
    let scene_path = dir.path().join("scene.json");
    std::fs::write(&scene_path, &scene).unwrap();
    let rec = Recording::of_trial(&scene, 1, 11);
    let trial_path = dir.path().join("trial.txt");
    rec.write(&trial_path);
    let exe = dir.path().join("servo_loop");
    compile(
        "cc",
        &["-std=c11", "-DUSE_HD_SHIM"],
        &[root().join("examples/c/servo_loop.c")],
        &exe,
    );
    let scene_arg = scene_path.to_str().unwrap();
    let with_velocity = run_example(&exe, &["--scene", scene_arg], &trial_path, dir.path());
    assert_same_trace(
        "servo_loop.c",
        &with_velocity,
        &rec,
        &rec.forces(Some(&scene), true),
    );
    let estimated = run_example(
        &exe,
        &["--scene", scene_arg, "--no-velocity"],
        &trial_path,
        dir.path(),
    );
    assert_same_trace(
        "servo_loop.c --no-velocity",
        &estimated,
        &rec,
        &rec.forces(Some(&scene), false),
    );
    assert_ne!(
        with_velocity, estimated,
        "the estimate is not the device's velocity"
    );
}

#[test]
fn the_cpp_haptic_thread_replays_a_trial_with_the_rust_forces_bit_for_bit() {
    let dir = tempfile::tempdir().unwrap();
    let scene = paper_scene_json();
    let scene_path = dir.path().join("scene.json");
    std::fs::write(&scene_path, &scene).unwrap();
    let rec = Recording::of_trial(&scene, 2, 3);
    let trial_path = dir.path().join("trial.txt");
    rec.write(&trial_path);
    let exe = dir.path().join("haptic_thread");
    compile(
        "c++",
        &["-std=c++17", "-DUSE_CHAI_SHIM", "-pthread"],
        &[root().join("examples/cpp/haptic_thread.cpp")],
        &exe,
    );
    let got = run_example(
        &exe,
        &["--scene", scene_path.to_str().unwrap()],
        &trial_path,
        dir.path(),
    );
    assert_same_trace(
        "haptic_thread.cpp",
        &got,
        &rec,
        &rec.forces(Some(&scene), true),
    );
}

#[test]
fn c_steps_give_the_simulators_recorded_forces_bit_for_bit() {
    let dir = tempfile::tempdir().unwrap();
    let scene = paper_scene_json();
    let scene_path = dir.path().join("scene.json");
    std::fs::write(&scene_path, &scene).unwrap();
    let trial = assisted_trial(&scene, 0, 7);
    let steps = &trial.trace.steps;
    let mut text = String::new();
    for (k, s) in steps.iter().enumerate() {
        text += &format!(
            "{} {} {} {} {} {} {}\n",
            k as i64 * STEP_NS,
            hex(s.position.x),
            hex(s.position.y),
            hex(0.0),
            hex(s.velocity.x),
            hex(s.velocity.y),
            hex(0.0)
        );
    }
    let trial_path = dir.path().join("trial.txt");
    std::fs::write(&trial_path, text).unwrap();
    let exe = dir.path().join("replay_si");
    compile(
        "cc",
        &["-std=c11"],
        &[Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/c/replay_si.c")],
        &exe,
    );
    let out = Command::new(&exe)
        .arg(&scene_path)
        .arg(&trial_path)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stdout = String::from_utf8(out.stdout).unwrap();
    let lines: Vec<&str> = stdout.lines().collect();
    assert_eq!(lines.len(), steps.len());
    for (k, (line, step)) in lines.iter().zip(steps).enumerate() {
        let f = step.assistance_force;
        let want = format!("0 {} {} {}", hex(f.x), hex(f.y), hex(0.0));
        assert_eq!(*line, want, "step {k}");
    }
}
