//! `intent live` against an independent DDS: a Python peer on Cyclone DDS
//! (PyPI `cyclonedds`, tests/live/peer.py) publishes a recorded trial's
//! positions as PoseStamped at 1 kHz and collects the WrenchStamped answers,
//! both inside a private network namespace holding only `lo` (`unshare
//! -rn`, then `ip link set lo up`), so no packet can leave the machine.
//!
//! Checked: at least 99 % of the poses answered; the session's recording
//! replays (`intent replay`) to the same decisions and posteriors bit for
//! bit, and to the forces the peer received within [`FORCE_TOL_N`]; the
//! recording holds exactly the poses sent; the last force after the peer
//! stops publishing is zero. Also, without the network: the live loop's
//! grid and heading are those of `intent replay`.
//!
//! The peer's Python is `INTENT_LIVE_PYTHON` (default: `python3`); it must
//! have `cyclonedds` (python/requirements-test.txt). Without `unshare`
//! permission the network test is skipped and says why.

use std::path::{Path, PathBuf};
use std::process::Command;

use intent::log::resample;
use intent::replay::{ReferenceMode, References};
use intent::sim::record;
use intent::system::heading::{heading_samples, Heading};
use intent_ros2::grid::Grid;
use rand::{Rng, SeedableRng};
use serde_json::Value;

/// The forces are the same arithmetic on the same inputs; the JSON round
/// trip of the recording is exact, so this only absorbs nothing but
/// printing: 1e-9 N is the issue's bound.
const FORCE_TOL_N: f64 = 1e-9;

/// Poses published: 6 s of the trial at 1 kHz.
const POSES: usize = 6000;

/// Share of poses that must be answered.
const ANSWERED: f64 = 0.99;

/// The peer's pauses (before pose, ms): a stalled driver or a loaded
/// machine, its stamps going on that much later. The first is past the
/// watchdog's 20 ms but inside a segment: the force ramps down and back in
/// while the arbiter keeps pushing, so published and arbiter forces differ
/// for a while. The second is past the loop's 0.1 s gap: it restarts.
const PAUSES: [(usize, i64); 2] = [(2000, 40), (4000, 150)];

/// The rule the session's model carries: the best log-likelihood below
/// −7.4 nats per frame (about a tenth of this trial's windows, so that the
/// session decides some unknown and still assists; the built-in model's
/// posteriors are too sure for a margin rule to fire on the task).
const UNKNOWN_RULE: intent::core::recognizer::UnknownRule = intent::core::recognizer::UnknownRule {
    statistic: intent::core::recognizer::UnknownStatistic::BestLogLikelihoodPerFrame,
    threshold: -7.4,
};

fn bin() -> PathBuf {
    PathBuf::from(env!("CARGO_BIN_EXE_intent"))
}

fn run_ok(cmd: &mut Command) -> std::process::Output {
    let out = cmd.output().expect("spawn");
    assert!(
        out.status.success(),
        "{cmd:?} failed: {}\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// Whether a private network namespace can be made here.
fn unshare_works() -> Result<(), String> {
    let out = Command::new("unshare")
        .args(["-rn", "sh", "-c", "ip link set lo up && ip -o link"])
        .output()
        .map_err(|e| format!("unshare cannot be run: {e}"))?;
    if !out.status.success() {
        return Err(format!(
            "unshare -rn is not permitted here: {}",
            String::from_utf8_lossy(&out.stderr).trim()
        ));
    }
    let links = String::from_utf8_lossy(&out.stdout);
    assert_eq!(
        links.lines().count(),
        1,
        "the namespace holds more than lo: {links}"
    );
    Ok(())
}

fn python() -> String {
    std::env::var("INTENT_LIVE_PYTHON").unwrap_or_else(|_| "python3".into())
}

/// Messages of `topic` in `path` as JSON, with log times.
fn json_messages(path: &Path, topic: &str) -> Vec<(u64, Value)> {
    let bytes = std::fs::read(path).expect("read mcap");
    let mut out = Vec::new();
    for m in mcap::MessageStream::new(&bytes).expect("mcap") {
        let m = m.expect("message");
        if m.channel.topic == topic {
            out.push((m.log_time, serde_json::from_slice(&m.data).expect("json")));
        }
    }
    out
}

fn xy(v: &Value) -> [f64; 2] {
    [v["x"].as_f64().expect("x"), v["y"].as_f64().expect("y")]
}

#[test]
fn the_grid_is_replays_grid() {
    let mut rng = rand::rngs::StdRng::seed_from_u64(18);
    for _ in 0..200 {
        let start: i64 = rng.random_range(0..2_000_000_000_000_000_000);
        let rate = [100.0, 125.0, 1000.0 / 7.0][rng.random_range(0..3)];
        let mut grid = Grid::new(start, rate);
        let mut t = start;
        let mut k = 0u64;
        for _ in 0..300 {
            let next = t + rng.random_range(1..30_000_000);
            while let Some(p) = grid.next_in(t, next) {
                assert_eq!(p.t_ns, resample::grid_point(start, k, rate), "point {k}");
                k += 1;
            }
            t = next;
        }
    }
}

#[test]
fn the_heading_is_replays_heading() {
    let mut rng = rand::rngs::StdRng::seed_from_u64(7);
    let rate = 100.0;
    let mut ours = Heading::new(heading_samples(
        intent::replay::DEFAULT_HEADING_WINDOW_S,
        rate,
    ));
    let mut theirs = References::new(
        ReferenceMode::Heading,
        None,
        false,
        rate,
        intent::replay::DEFAULT_HEADING_WINDOW_S,
    )
    .expect("references");
    for k in 0..2000i64 {
        let v = intent::core::Vec2::new(rng.random_range(-0.2..0.2), rng.random_range(-0.2..0.2));
        let a = ours.push(v);
        let b = theirs.next(k * 10_000_000, k as f64 * 0.01, None, v);
        assert_eq!(
            (a.x.to_bits(), a.y.to_bits()),
            (b.x.to_bits(), b.y.to_bits()),
            "sample {k}"
        );
    }
}

/// Writes the trial's first [`POSES`] servo positions (1 kHz) as CSV.
fn trial_poses(dir: &Path, scene: &Path) -> Vec<[f64; 2]> {
    let trial = dir.join("trial.mcap");
    run_ok(
        Command::new(bin())
            .args(["sim", "--seed", "3", "--scene"])
            .arg(scene)
            .arg("--out")
            .arg(&trial),
    );
    let poses: Vec<[f64; 2]> = json_messages(&trial, record::SERVO.topic)
        .iter()
        .take(POSES)
        .map(|(_, m)| xy(&m["position"]))
        .collect();
    assert_eq!(poses.len(), POSES, "the trial is shorter than the test");
    let csv: String = poses
        .iter()
        .map(|p| format!("{:?},{:?}\n", p[0], p[1]))
        .collect();
    std::fs::write(dir.join("poses.csv"), csv).expect("write csv");
    poses
}

const CYCLONE_LO: &str = r#"<CycloneDDS><Domain id="any"><General><Interfaces><NetworkInterface name="lo"/></Interfaces><AllowMulticast>false</AllowMulticast></General><Discovery><ParticipantIndex>auto</ParticipantIndex><MaxAutoParticipantIndex>32</MaxAutoParticipantIndex><Peers><Peer address="127.0.0.1"/></Peers></Discovery></Domain></CycloneDDS>"#;

/// Runs `intent live` with `model` and the peer in one private namespace;
/// the live process is stopped with SIGINT after the peer exits.
/// What the tests that run or record a session share, written to a folder.
struct Fixture {
    /// The paper scene's file.
    scene_path: PathBuf,
    scene: intent::sim::scene::Scene,
    /// A simulated trial's poses in that scene, m.
    poses: Vec<[f64; 2]>,
    /// The built-in model with an unknown rule, so that the statistic's
    /// topic and record are exercised (the rule changes no trained
    /// parameter), and its file.
    model: intent::sim::model::IntentModel,
    model_path: PathBuf,
}

fn fixture(dir: &Path) -> Fixture {
    let scene_path = dir.join("scene.json");
    let scene = intent::sim::scene::Scene::paper_default();
    std::fs::write(
        &scene_path,
        scene.to_json_string(intent::sim::scene::Units::Metres),
    )
    .expect("scene");
    let poses = trial_poses(dir, &scene_path);
    let mut model = intent::sim::builtin::builtin_model().expect("built-in model");
    model.recognizer.unknown = Some(UNKNOWN_RULE);
    let model_path = dir.join("model.json");
    model.save(&model_path).expect("model");
    Fixture {
        scene_path,
        scene,
        poses,
        model,
        model_path,
    }
}

/// One session against the peer. On an ideal device (`--device none`, as
/// the simulator's): the Touch's rating would lower sustained forces on
/// the receive clock's timing, and what is compared here is the loop and
/// the watchdog (the rating has its own tests).
fn run_session(dir: &Path, scene: &Path, model: &Path) {
    run_session_collecting(dir, scene, model, "/intent/unknown");
}

/// [`run_session`], the peer collecting the `Float64MultiArray` messages of
/// `array_topic`.
fn run_session_collecting(dir: &Path, scene: &Path, model: &Path, array_topic: &str) {
    let script = r#"set -e
ip link set lo up
"$BIN" live --model "$MODEL" --scene "$SCENE" --pose-topic /phantom/pose --pose-msg pose \
  --force-topic /phantom/force_command --force-msg wrench --max-pose-age 1 --device none \
  --match-timeout 60 --record "$DIR/rec.mcap" >"$DIR/live.out" 2>"$DIR/live.err" &
LIVE=$!
# While the session runs: its open files and the namespace's socket tables.
( sleep 1.5; ls -l /proc/$LIVE/fd >"$DIR/live.fds" 2>&1
  cat /proc/net/udp /proc/net/udp6 /proc/net/tcp /proc/net/tcp6 >"$DIR/sockets.txt" 2>/dev/null ) &
status=0
"$PY" "$PEER" "$DIR/poses.csv" "$DIR/peer.json" /phantom/pose /phantom/force_command "$ARRAY_TOPIC" || status=$?
kill -INT $LIVE
wait $LIVE || echo "live exit $?" >>"$DIR/live.err"
exit $status
"#;
    let out = Command::new("unshare")
        .args(["-rn", "sh", "-c", script])
        .env("BIN", bin())
        .env("SCENE", scene)
        .env("MODEL", model)
        .env("DIR", dir)
        .env("PY", python())
        .env(
            "PEER",
            Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/live/peer.py"),
        )
        .env("CYCLONEDDS_URI", CYCLONE_LO)
        .env("ARRAY_TOPIC", array_topic)
        .env(
            "PEER_PAUSE",
            PAUSES.map(|(k, ms)| format!("{k}:{ms}")).join(","),
        )
        .output()
        .expect("spawn unshare");
    let log = |name: &str| std::fs::read_to_string(dir.join(name)).unwrap_or_default();
    assert!(
        out.status.success(),
        "session failed: {}\n{}\nlive: {}\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr),
        log("live.out"),
        log("live.err")
    );
    assert!(
        !log("live.err").contains("live exit"),
        "intent live: {}",
        log("live.err")
    );
    println!("intent live: {}", log("live.out"));
}

/// The local addresses of `intent live`'s sockets, from the snapshot the
/// session script takes (its fds and the namespace's /proc/net tables):
/// each `address:port` as the kernel lists it, decoded.
fn live_socket_addresses(dir: &Path) -> Vec<String> {
    let fds = std::fs::read_to_string(dir.join("live.fds")).expect("live.fds");
    let inodes: Vec<&str> = fds
        .lines()
        .filter_map(|l| l.split("socket:[").nth(1))
        .filter_map(|rest| rest.strip_suffix(']'))
        .collect();
    assert!(!inodes.is_empty(), "intent live had no socket open:\n{fds}");
    let tables = std::fs::read_to_string(dir.join("sockets.txt")).expect("sockets.txt");
    let mut addresses = Vec::new();
    for row in tables.lines() {
        let f: Vec<&str> = row.split_whitespace().collect();
        // sl, local_address, rem_address, st, tx:rx, tr:tm, retrnsmt, uid, timeout, inode
        if f.len() < 10 || !inodes.contains(&f[9]) {
            continue;
        }
        let (ip, port) = f[1].split_once(':').expect("address:port");
        let port = u16::from_str_radix(port, 16).expect("port");
        let ip = match ip.len() {
            // IPv4 in the kernel's byte order (little-endian on x86 and arm).
            8 => {
                let n = u32::from_str_radix(ip, 16).expect("ipv4");
                std::net::Ipv4Addr::from(n.swap_bytes()).to_string()
            }
            _ => format!("[{ip}]"),
        };
        addresses.push(format!("{ip}:{port}"));
    }
    addresses
}

/// `intent live` on loopback only (its default) binds every socket to
/// 127.0.0.1, or to the DDS multicast group it listens to (joined on
/// loopback only): nothing listens on the other interfaces.
fn assert_sockets_on_loopback(dir: &Path) {
    let addresses = live_socket_addresses(dir);
    assert!(addresses.len() >= 3, "too few sockets found: {addresses:?}");
    let beyond: Vec<&String> = addresses
        .iter()
        .filter(|a| !(a.starts_with("127.0.0.1:") || a.starts_with("239.255.0.1:")))
        .collect();
    assert!(
        beyond.is_empty(),
        "intent live --localhost bound sockets beyond loopback: {beyond:?} (all: {addresses:?})"
    );
    println!("intent live's sockets: {addresses:?}");
}

fn percentile(sorted: &[f64], q: f64) -> f64 {
    sorted[((sorted.len() - 1) as f64 * q).round() as usize]
}

#[test]
fn live_answers_a_cyclone_peer_as_replay_does() {
    if let Err(why) = unshare_works() {
        eprintln!("SKIPPED live_answers_a_cyclone_peer_as_replay_does: {why}");
        return;
    }
    let probe = Command::new(python())
        .args(["-c", "import cyclonedds"])
        .output();
    assert!(
        probe.is_ok_and(|o| o.status.success()),
        "{} has no cyclonedds: pip install -r python/requirements-test.txt (or set INTENT_LIVE_PYTHON)",
        python()
    );
    let dir = tempfile::tempdir().expect("tempdir");
    let Fixture {
        scene_path: scene,
        scene: paper,
        poses,
        model,
        model_path,
    } = fixture(dir.path());
    run_session(dir.path(), &scene, &model_path);
    assert_sockets_on_loopback(dir.path());

    let peer: Value = serde_json::from_str(
        &std::fs::read_to_string(dir.path().join("peer.json")).expect("peer.json"),
    )
    .expect("peer json");
    let t0 = peer["t0"].as_i64().expect("t0");
    let forces: Vec<(i64, [f64; 3])> = peer["forces"]
        .as_array()
        .expect("forces")
        .iter()
        .map(|f| {
            let v: Vec<f64> = f.as_array().expect("row")[1..4]
                .iter()
                .map(|x| x.as_f64().expect("f"))
                .collect();
            (f[0].as_i64().expect("stamp"), [v[0], v[1], v[2]])
        })
        .collect();
    let stamps: Vec<i64> = peer["stamps"]
        .as_array()
        .expect("stamps")
        .iter()
        .map(|v| v.as_i64().expect("stamp"))
        .collect();
    assert_eq!(stamps.len(), POSES);
    for (k, ms) in PAUSES {
        assert_eq!(
            stamps[k] - stamps[k - 1],
            (ms + 1) * 1_000_000,
            "the peer did not pause before pose {k}"
        );
    }
    // The first answer per stamp (later ones are the watchdog's ramp).
    let mut answer = std::collections::BTreeMap::new();
    for (stamp, f) in &forces {
        answer.entry(*stamp).or_insert(*f);
    }
    let answered = stamps.iter().filter(|s| answer.contains_key(s)).count();
    assert!(
        answered as f64 >= ANSWERED * POSES as f64,
        "{answered} of {POSES} poses answered"
    );
    let last = forces.last().expect("no force").1;
    assert_eq!(
        last, [0.0; 3],
        "the last force after the peer stopped is not zero"
    );

    let mut rtt: Vec<f64> = peer["rtt_us"]
        .as_array()
        .expect("rtt")
        .iter()
        .map(|v| v.as_f64().expect("us"))
        .collect();
    rtt.sort_by(f64::total_cmp);
    println!(
        "round trip with the Cyclone peer (debug={}): p50 {:.0} us, p99 {:.0} us over {} poses; {answered} of {POSES} answered",
        cfg!(debug_assertions),
        percentile(&rtt, 0.5),
        percentile(&rtt, 0.99),
        rtt.len()
    );

    // The recording holds the poses sent, in order.
    let rec = dir.path().join("rec.mcap");
    let servo = json_messages(&rec, record::SERVO.topic);
    let recorded: Vec<(i64, [f64; 2])> = servo
        .iter()
        .map(|(t, m)| (*t as i64, xy(&m["position"])))
        .collect();
    let index: std::collections::HashMap<i64, usize> =
        stamps.iter().enumerate().map(|(k, s)| (*s, k)).collect();
    for (t, p) in &recorded {
        let k = index[t];
        assert_eq!(*p, poses[k], "recorded pose at {t} is not the pose sent");
    }
    let _ = t0;

    // Replay the recording: same decisions, same forces.
    let ann = dir.path().join("ann.mcap");
    let summary = dir.path().join("summary.json");
    let out = Command::new(bin())
        .arg("replay")
        .arg(&rec)
        .arg("--model")
        .arg(&model_path)
        .arg("--out")
        .arg(&ann)
        .arg("--json")
        .arg(&summary)
        .output()
        .expect("replay");
    assert!(
        out.status.code().is_some_and(|c| c == 0 || c == 3),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let s: Value =
        serde_json::from_str(&std::fs::read_to_string(&summary).expect("summary")).expect("json");
    assert_eq!(
        s["force_rate_hz"].as_f64(),
        Some(1000.0),
        "replay did not run at the servo rate: {s}"
    );
    let live_rec = json_messages(&rec, record::RECOGNISER_OUTPUT.topic);
    let replay_rec = json_messages(&ann, intent::replay::REPLAY_RECOGNISER.topic);
    assert_eq!(live_rec.len(), replay_rec.len(), "sample counts differ");
    assert!(
        live_rec.len() > POSES / 20,
        "too few samples: {}",
        live_rec.len()
    );
    for ((ta, a), (tb, b)) in live_rec.iter().zip(&replay_rec) {
        assert_eq!(ta, tb);
        assert_eq!(a["decision"], b["decision"], "decision at {ta}");
        assert_eq!(a["posterior"], b["posterior"], "posterior at {ta}");
        assert_eq!(
            a["unknown_statistic"], b["unknown_statistic"],
            "unknown statistic at {ta}"
        );
        assert_eq!(a["unknown_threshold"], UNKNOWN_RULE.threshold);
    }
    let unknown_decisions = live_rec.iter().filter(|(_, m)| m["decision"] == 4).count();
    assert!(unknown_decisions > 0, "no unknown decision recorded");
    // The statistic's topic: [statistic, threshold] at the samples.
    let published = peer["unknown"].as_array().expect("unknown messages");
    assert!(
        published.len() > live_rec.len() / 2,
        "{} unknown messages for {} samples",
        published.len(),
        live_rec.len()
    );
    for m in published {
        assert_eq!(m["label"], "statistic_threshold");
        assert_eq!(m["data"][1], UNKNOWN_RULE.threshold);
    }
    assert!(published.iter().any(|m| m["data"][0].is_f64()));
    let decided = live_rec
        .iter()
        .filter(|(_, m)| !m["decision"].is_null())
        .count();
    assert!(
        decided > live_rec.len() / 2,
        "the recogniser rarely decided: {decided}"
    );
    // The session restarted once, at the long pause, and so did replay.
    let live_out = std::fs::read_to_string(dir.path().join("live.out")).expect("live.out");
    assert!(
        live_out.contains("restarts 1)"),
        "the pause did not restart the loop once: {live_out}"
    );
    let replay_text = String::from_utf8_lossy(&out.stdout);
    assert!(
        replay_text.contains(" in 2 segments "),
        "replay did not restart at the pause: {replay_text}"
    );
    // What went out is the safety layer's force (watchdog ramp, rate
    // limit); replay and the reference loop give the arbiter's. The
    // recording holds both per pose (/intent/live/force). Checked: the peer
    // received every published force; the live arbiter's force at every
    // pose is the reference loop's over the recording, and at every sample
    // replay ran at the servo rate it is replay's; so wherever the safety
    // layer left the arbiter's force alone, the peer's force is replay's.
    let live_force: Vec<(u64, [f64; 2], [f64; 2], bool)> =
        json_messages(&rec, intent::live_record::LIVE_FORCE.topic)
            .into_iter()
            .map(|(t, m)| {
                let start = m["segment_start"].as_bool().expect("segment_start");
                (t, xy(&m["arbiter_force"]), xy(&m["force"]), start)
            })
            .collect();
    assert_eq!(
        live_force.len(),
        servo.len(),
        "a pose without its live force"
    );
    assert_eq!(
        live_force.iter().filter(|f| f.3).count(),
        2,
        "segment starts recorded"
    );
    let close =
        |a: [f64; 2], b: [f64; 2]| a.iter().zip(b).all(|(x, y)| (x - y).abs() <= FORCE_TOL_N);
    let reference = reference_forces(&model, &paper, &rec);
    assert_eq!(reference.len(), live_force.len());
    let (mut answered_poses, mut safety_acted) = (0, 0);
    for (&(t, arbiter, published, _), &(tr, f)) in live_force.iter().zip(&reference) {
        assert_eq!(t, tr);
        assert!(
            close(arbiter, f),
            "force at {t}: live arbiter {arbiter:?}, reference {f:?}"
        );
        if let Some(got) = answer.get(&(t as i64)) {
            assert!(
                close([got[0], got[1]], published),
                "force at {t}: peer {got:?}, published {published:?}"
            );
            assert_eq!(got[2], 0.0);
            answered_poses += 1;
            if published != arbiter {
                safety_acted += 1;
            }
        }
    }
    // The ramp down and back in at the short pause changed forces, and
    // only briefly.
    assert!(
        safety_acted > 0,
        "the safety layer never acted: the pauses tested nothing"
    );
    assert!(
        (safety_acted as f64) < 0.01 * answered_poses as f64,
        "the safety layer changed {safety_acted} of {answered_poses} forces"
    );
    let by_time: std::collections::BTreeMap<u64, ([f64; 2], [f64; 2])> =
        live_force.iter().map(|f| (f.0, (f.1, f.2))).collect();
    let replay_force = json_messages(&ann, intent::replay::REPLAY_FORCE.topic);
    let warnings = s["warnings"].to_string();
    assert!(
        !warnings.contains("servo"),
        "replay left the servo rate: {warnings}"
    );
    let (mut compared, mut held) = (0, 0);
    let period_ns = (1e9 / model.recognizer.sample_rate_hz).round() as u64;
    for (t, m) in &replay_force {
        let f = xy(&m["force"]);
        // A sample's step is the pose that completed it: the first at or
        // after its time, before the next sample's. A sample without one
        // (inside the short pause) holds the force of the last pose before
        // it.
        let step = by_time
            .range(*t..)
            .next()
            .filter(|(&tp, _)| tp < t + period_ns);
        let Some((_, &(arbiter, published))) = step else {
            let (_, &(before, _)) = by_time.range(..*t).next_back().expect("a pose before");
            assert!(
                close(before, f),
                "force at {t}: replay {f:?}, live arbiter at the pose before {before:?}"
            );
            held += 1;
            continue;
        };
        assert!(
            close(arbiter, f),
            "force at {t}: live arbiter {arbiter:?}, replay {f:?}"
        );
        let pose_t = *step.map_or(t, |(tp, _)| tp);
        match answer.get(&(pose_t as i64)) {
            Some(got) if published == arbiter => {
                assert!(
                    close([got[0], got[1]], f),
                    "force at {t}: peer {got:?}, replay {f:?}"
                );
            }
            _ => {}
        }
        compared += 1;
    }
    assert_eq!(compared + held, replay_force.len());
    assert!(held > 0, "the short pause left every sample a pose");
    assert!(
        held < replay_force.len() / 50,
        "{held} samples without a pose at their time"
    );
    println!(
        "forces: {answered_poses} answered poses held against the reference loop ({safety_acted} changed by the safety layer); {compared} of {} samples held against replay at the servo rate, {held} (no pose until the next sample) holding the last pose's force",
        replay_force.len()
    );
    let nonzero = replay_force
        .iter()
        .filter(|(_, m)| xy(&m["force"]) != [0.0, 0.0])
        .count();
    assert!(
        nonzero > replay_force.len() / 4,
        "the assistance hardly pushed: {nonzero}"
    );
}

/// `intent live ARGS` with a short match timeout: inside a private network
/// namespace when one can be made (nothing can leave it even if a refusal
/// came too late), else directly, since every case here is refused before
/// a DDS entity exists.
/// In a scene of candidate goals, `intent live` publishes the goal
/// posterior on `/intent/goal` over DDS, and every posterior the peer
/// receives is one the replay of the session's recording infers.
#[test]
fn live_publishes_the_goal_posterior_over_dds_as_replay_infers_it() {
    if let Err(why) = unshare_works() {
        eprintln!("SKIPPED live_publishes_the_goal_posterior_over_dds_as_replay_infers_it: {why}");
        return;
    }
    let dir = tempfile::tempdir().expect("tempdir");
    let fixture = fixture(dir.path());
    let mut candidates = fixture.scene.clone();
    candidates.order = intent::sim::scene::GoalOrder::Any;
    let scene = dir.path().join("candidates.json");
    std::fs::write(
        &scene,
        candidates.to_json_string(intent::sim::scene::Units::Metres),
    )
    .expect("scene");
    run_session_collecting(dir.path(), &scene, &fixture.model_path, "/intent/goal");
    let peer: Value = serde_json::from_str(
        &std::fs::read_to_string(dir.path().join("peer.json")).expect("peer.json"),
    )
    .expect("peer json");
    let published = peer["unknown"].as_array().expect("array messages");
    let rec = dir.path().join("rec.mcap");
    let (_, ann) = replay_recording_in(dir.path(), &rec, &fixture.model_path, Some(&scene));
    let replayed: Vec<Vec<f64>> = json_messages(&ann, "/intent/replay/goal")
        .iter()
        .map(|(_, m)| serde_json::from_value(m["posterior"].clone()).expect("posterior"))
        .collect();
    let samples = json_messages(&rec, record::RECOGNISER_OUTPUT.topic).len();
    assert!(
        published.len() > samples / 2,
        "{} goal messages for {samples} samples",
        published.len()
    );
    let targets = candidates.targets.len();
    for m in published {
        assert_eq!(m["label"], "goal");
        let p: Vec<f64> = serde_json::from_value(m["data"].clone()).expect("data");
        assert_eq!(p.len(), targets);
        assert!((p.iter().sum::<f64>() - 1.0).abs() < 1e-12, "{p:?}");
        assert!(
            replayed.contains(&p),
            "a published posterior the replay does not infer: {p:?}"
        );
    }
    // The hand moves toward the first target: the posterior leaves the prior.
    let first: Vec<f64> = serde_json::from_value(published[0]["data"].clone()).expect("data");
    let last: Vec<f64> =
        serde_json::from_value(published.last().expect("one")["data"].clone()).expect("data");
    assert_ne!(first, last);
}

fn live_refusal(args: &[&str]) -> (Option<i32>, String) {
    live_refusal_in(args, "")
}

/// [`live_refusal`] with `ROS_DOMAIN_ID` set to `domain` (empty: unset).
fn live_refusal_in(args: &[&str], domain: &str) -> (Option<i32>, String) {
    let command = |program: &std::ffi::OsStr| {
        let mut c = Command::new(program);
        if domain.is_empty() {
            c.env_remove("ROS_DOMAIN_ID");
        } else {
            c.env("ROS_DOMAIN_ID", domain);
        }
        c
    };
    let out = if unshare_works().is_ok() {
        command("unshare".as_ref())
            .args([
                "-rn",
                "sh",
                "-c",
                r#"ip link set lo up && "$BIN" live "$@""#,
                "sh",
            ])
            .args(args)
            .env("BIN", bin())
            .output()
    } else {
        command(bin().as_os_str()).arg("live").args(args).output()
    }
    .expect("spawn intent live");
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// docs/errors.md live-10, live-11 and live-13: refused with the reason,
/// exit 1, before the network, and nothing is written.
#[test]
fn bad_options_are_refused_before_the_network() {
    let dir = tempfile::tempdir().expect("tempdir");
    let scene = dir.path().join("scene.json");
    std::fs::write(
        &scene,
        intent::sim::scene::Scene::paper_default()
            .to_json_string(intent::sim::scene::Units::Metres),
    )
    .expect("scene");
    let scene = scene.to_str().expect("utf-8 path");
    let unwritable = dir.path().join("no/such/dir/rec.mcap");
    let unwritable = unwritable.to_str().expect("utf-8 path");
    let cases: [(&[&str], &str); 11] = [
        (
            &["--scene", scene, "--pose-msg", "twist"],
            "a scene needs positions: TwistStamped carries velocities only",
        ),
        (
            &[],
            "no --scene: assistance would have no path, targets or obstacles",
        ),
        (
            &["--no-scene", "--max-pose-age", "0"],
            "--max-pose-age must be positive",
        ),
        (
            &["--no-scene", "--max-pose-age", "NaN"],
            "--max-pose-age must be positive",
        ),
        (
            &["--no-scene", "--match-timeout=-1"],
            "--match-timeout must be a finite",
        ),
        (
            &["--no-scene", "--match-timeout=inf"],
            "--match-timeout must be a finite",
        ),
        (
            &["--no-scene", "--max-force=-1"],
            "--max-force must be a finite",
        ),
        (
            &["--no-scene", "--max-force", "NaN"],
            "--max-force must be a finite",
        ),
        (
            &["--no-scene", "--pose-topic", "x y"],
            "`x y` is not a valid ROS 2 topic name (e.g. /phantom/pose)",
        ),
        (&["--no-scene", "--record", unwritable], "rec.mcap"),
        (
            &["--scene", scene],
            "ROS_DOMAIN_ID=\"x\" is not a domain id",
        ),
    ];
    for (args, reason) in cases {
        let mut with_timeout = args.to_vec();
        if !args.iter().any(|a| a.starts_with("--match-timeout")) {
            with_timeout.extend(["--match-timeout", "0"]);
        }
        let domain = if reason.starts_with("ROS_DOMAIN_ID") {
            "x"
        } else {
            ""
        };
        let (code, stderr) = live_refusal_in(&with_timeout, domain);
        assert_eq!(code, Some(1), "{args:?}: {stderr}");
        assert!(stderr.contains(reason), "{args:?}: {stderr}");
        assert!(
            !stderr.contains("waiting for"),
            "{args:?} reached the network: {stderr}"
        );
    }
    assert!(!Path::new(unwritable).exists());
}

/// docs/errors.md live-9: no driver within `--match-timeout`: exit 1 with
/// the topics and the domain named.
#[test]
fn no_match_within_the_timeout_exits_1_naming_the_topics() {
    if let Err(why) = unshare_works() {
        eprintln!("SKIPPED no_match_within_the_timeout_exits_1_naming_the_topics: {why}");
        return;
    }
    let (code, stderr) = live_refusal(&["--no-scene", "--match-timeout", "0.5", "--domain", "7"]);
    assert_eq!(code, Some(1), "{stderr}");
    assert!(
        stderr.contains(
            "no match within 0.5 s: the pose topic /phantom/pose needs a publisher and the force topic /phantom/force_feedback a subscriber (is the driver running, on domain 7, on this host?)"
        ),
        "{stderr}"
    );
}

/// The arbiter's force at every recorded pose, recomputed from the
/// recording alone in the live loop's order: the servo steps' inputs, the
/// recorded decisions (the latest at or before each pose's stamp) and the
/// recorded segment starts (arbiter reset, decision forgotten); the pending
/// goal from each step's goals acquired. Replay's servo loop is the same
/// sequence, but runs it only while every sample has a pose at its time.
fn reference_forces(
    model: &intent::sim::model::IntentModel,
    scene: &intent::sim::scene::Scene,
    rec: &Path,
) -> Vec<(u64, [f64; 2])> {
    use intent::core::assist::{Arbiter, EffectorState};
    let system = intent::sim::system::System::from_model(model, Some(scene)).expect("system");
    let mut arbiter = Arbiter::new(system.arbiter).expect("arbiter");
    let decisions = json_messages(rec, record::RECOGNISER_OUTPUT.topic);
    let starts = json_messages(rec, intent::live_record::LIVE_FORCE.topic);
    let mut next = 0;
    let mut decided: Option<usize> = None;
    let mut pending = None;
    let mut out = Vec::new();
    for ((t, m), (ts, l)) in json_messages(rec, record::SERVO.topic).iter().zip(&starts) {
        assert_eq!(t, ts);
        if l["segment_start"] == true {
            arbiter.reset();
            decided = None;
        }
        while let Some((_, d)) = decisions.get(next).filter(|(td, _)| td <= t) {
            if let Some(c) = d["decision"].as_u64() {
                decided = Some(c as usize);
            }
            next += 1;
        }
        let goals = m["goals_acquired"].as_u64().expect("goals") as usize;
        intent::sim::assisted::advance_pending(&mut pending, Some(goals), &mut arbiter);
        let p = xy(&m["position"]);
        let v = xy(&m["velocity"]);
        let label = decided.unwrap_or(intent::sim::operator::STOPPING);
        let f = arbiter.update(
            intent::core::Intent::from_index(label),
            &EffectorState {
                position: intent::core::Vec2::new(p[0], p[1]),
                velocity: intent::core::Vec2::new(v[0], v[1]),
            },
            &system.geometry.pending_view(pending),
            m["dt"].as_f64().expect("dt"),
        );
        out.push((*t, [f.force.x, f.force.y]));
    }
    out
}

/// Pose stamps around 1 kHz: `t0 + k ms`, each moved by up to
/// ±`jitter_ns` (seeded), so none but the first need fall on the 100 Hz
/// recognition grid.
fn jittered_stamps(t0: i64, n: usize, jitter_ns: i64, seed: u64) -> Vec<i64> {
    let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
    (0..n as i64)
        .map(|k| {
            let j = if k == 0 {
                0
            } else {
                rng.random_range(-jitter_ns..=jitter_ns)
            };
            t0 + k * 1_000_000 + j
        })
        .collect()
}

/// Runs the live loop (no network) over `poses` at `stamps`, recording to
/// `path`; the wall clock is the stamps, so the watchdog never fires.
fn record_in_process(
    path: &Path,
    model: &intent::sim::model::IntentModel,
    scene: Option<&intent::sim::scene::Scene>,
    stamps: &[i64],
    poses: &[[f64; 2]],
) {
    use intent_ros2::engine::LiveLoop;
    use intent_ros2::input::PoseSample;
    let system = intent::sim::system::System::from_model(model, scene).expect("system");
    let config = intent_ros2::LiveConfig {
        max_age_s: f64::INFINITY,
        ..intent_ros2::LiveConfig::default()
    };
    model
        .with_views(|views| {
            let mut live = LiveLoop::new(views, system, scene, config).expect("loop");
            let mut rec = intent::live_record::Recorder::create(
                path,
                scene.map(intent::sim::to_log::trial_scene),
            )
            .expect("recorder");
            for (&stamp_ns, p) in stamps.iter().zip(poses) {
                let pose = PoseSample {
                    stamp_ns,
                    position: Some(*p),
                    velocity: None,
                    raw_position: [p[0], p[1], 0.0],
                };
                live.on_pose(&pose, stamp_ns, &mut rec);
            }
            rec.finish().expect("recording");
        })
        .expect("views");
}

/// `intent replay` of `rec` with `model`: (summary JSON, annotated copy).
fn replay_recording(dir: &Path, rec: &Path, model: &Path) -> (Value, PathBuf) {
    replay_recording_in(dir, rec, model, None)
}

/// [`replay_recording`], in `scene` when given instead of the recorded one.
fn replay_recording_in(
    dir: &Path,
    rec: &Path,
    model: &Path,
    scene: Option<&Path>,
) -> (Value, PathBuf) {
    let ann = dir.join(format!(
        "{}-ann.mcap",
        rec.file_stem().unwrap().to_string_lossy()
    ));
    let summary = dir.join("summary.json");
    let mut cmd = Command::new(bin());
    cmd.arg("replay").arg(rec).arg("--model").arg(model);
    if let Some(scene) = scene {
        cmd.arg("--scene").arg(scene);
    }
    let out = cmd
        .arg("--out")
        .arg(&ann)
        .arg("--json")
        .arg(&summary)
        .output()
        .expect("replay");
    assert!(
        out.status.code().is_some_and(|c| c == 0 || c == 3),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let s =
        serde_json::from_str(&std::fs::read_to_string(&summary).expect("summary")).expect("json");
    (s, ann)
}

/// Recordings with pose stamps on and off the recognition grid, with and
/// without a scene, replay to the live decisions and posteriors bit for
/// bit. With a scene, forces replay at the servo rate, equal to the
/// recorded ones, on the grid and off it (a sample's step is the pose that
/// completed it). Without a scene `intent replay` runs the heading
/// reference, which has no servo steps to run, and says it computed the
/// forces once per sample, which is checked here too.
#[test]
fn recordings_with_irregular_stamps_replay_to_the_same_decisions() {
    let dir = tempfile::tempdir().expect("tempdir");
    let Fixture {
        scene: paper,
        poses,
        model,
        model_path,
        ..
    } = fixture(dir.path());
    let t0 = 1_700_000_000_000_000_000;
    for (name, jitter_ns) in [("grid", 0), ("jitter", 300_000)] {
        let stamps = jittered_stamps(t0, POSES, jitter_ns, 18);
        for scene in [Some(&paper), None] {
            let label = format!(
                "{name}, {}",
                if scene.is_some() { "scene" } else { "no scene" }
            );
            let rec = dir.path().join(format!("{name}-{}.mcap", scene.is_some()));
            record_in_process(&rec, &model, scene, &stamps, &poses);
            let (summary, ann) = replay_recording(dir.path(), &rec, &model_path);
            let live = json_messages(&rec, record::RECOGNISER_OUTPUT.topic);
            let replayed = json_messages(&ann, intent::replay::REPLAY_RECOGNISER.topic);
            assert_eq!(live.len(), replayed.len(), "{label}: sample counts differ");
            assert!(
                live.len() >= POSES / 10 - 1,
                "{label}: {} samples",
                live.len()
            );
            for ((ta, a), (tb, b)) in live.iter().zip(&replayed) {
                assert_eq!(ta, tb, "{label}");
                assert_eq!(a["decision"], b["decision"], "{label}: decision at {ta}");
                assert_eq!(a["posterior"], b["posterior"], "{label}: posterior at {ta}");
                assert_eq!(
                    a["unknown_statistic"], b["unknown_statistic"],
                    "{label}: unknown statistic at {ta}"
                );
            }
            let decided = live
                .iter()
                .filter(|(_, m)| !m["decision"].is_null())
                .count();
            assert!(
                decided > live.len() / 2,
                "{label}: rarely decided ({decided})"
            );
            // The recorded force of a sample is that of the pose that
            // completed it; replay's is its arbiter's.
            let recorded = json_messages(&rec, record::ASSISTANCE_FORCE.topic);
            let forces = json_messages(&ann, intent::replay::REPLAY_FORCE.topic);
            assert_eq!(recorded.len(), forces.len(), "{label}");
            let worst = recorded
                .iter()
                .zip(&forces)
                .map(|((_, a), (_, b))| {
                    let (a, b) = (xy(&a["force"]), xy(&b["force"]));
                    (a[0] - b[0]).abs().max((a[1] - b[1]).abs())
                })
                .fold(0.0, f64::max);
            let nonzero = recorded
                .iter()
                .filter(|(_, m)| xy(&m["force"]) != [0.0, 0.0])
                .count();
            let warnings = summary["warnings"].to_string();
            println!(
                "{label}: {} samples, decisions bit for bit; {nonzero} nonzero live forces; replay forces at {} Hz, largest difference {worst:.3e} N; warnings {warnings}",
                live.len(),
                summary["force_rate_hz"]
            );
            if scene.is_some() {
                assert!(warnings == "[]", "{label}: {warnings}");
                assert!(worst <= FORCE_TOL_N, "{label}: forces differ by {worst} N");
            } else {
                assert!(
                    warnings.contains("not at the servo rate") || summary["force_rate_hz"] == 100.0,
                    "{label}: replay did not say its forces are not the servo rate's: {summary}"
                );
            }
        }
    }
}
