"""intent_assist.live: the session runs on a Rust thread without the GIL.

A Cyclone DDS peer in this very process publishes PoseStamped at 1 kHz
while the session answers with WrenchStamped: both make progress only if
the session's thread does not hold the GIL. Everything runs inside a
private network namespace holding only ``lo`` (the test re-runs itself
under ``unshare -rn``); where unshare is not permitted it is skipped and
says why.
"""

import os
import shutil
import subprocess
import sys
import time

import pytest

INNER = "INTENT_LIVE_INNER"
CYCLONE_LO = (
    '<CycloneDDS><Domain id="any"><General><Interfaces><NetworkInterface name="lo"/>'
    "</Interfaces><AllowMulticast>false</AllowMulticast></General><Discovery>"
    "<ParticipantIndex>auto</ParticipantIndex><MaxAutoParticipantIndex>32</MaxAutoParticipantIndex>"
    '<Peers><Peer address="127.0.0.1"/></Peers></Discovery></Domain></CycloneDDS>'
)
POSES = 1500


def _unshare_reason():
    if shutil.which("unshare") is None:
        return "unshare is not installed"
    r = subprocess.run(["unshare", "-rn", "true"], capture_output=True, text=True)
    return None if r.returncode == 0 else f"unshare -rn is not permitted: {r.stderr.strip()}"


@pytest.mark.skipif(os.environ.get(INNER) == "1", reason="the outer test runs the inner one")
def test_live_session_answers_a_peer_in_this_process():
    why = _unshare_reason()
    if why:
        pytest.skip(why)
    pytest.importorskip("cyclonedds", reason="cyclonedds is in python/requirements-test.txt")
    env = dict(os.environ, **{INNER: "1", "CYCLONEDDS_URI": CYCLONE_LO})
    cmd = f'ip link set lo up && exec "{sys.executable}" -m pytest -q -p no:cacheprovider "{__file__}" -k inner'
    r = subprocess.run(["unshare", "-rn", "sh", "-c", cmd], env=env, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "1 passed" in r.stdout, r.stdout


@pytest.mark.skipif(os.environ.get(INNER) != "1", reason="runs inside the namespace only")
def test_inner():
    sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "..", "tests", "live"))
    import peer  # the same message classes as the Rust test's peer
    from cyclonedds.core import Policy, Qos
    from cyclonedds.domain import DomainParticipant
    from cyclonedds.pub import DataWriter
    from cyclonedds.sub import DataReader
    from cyclonedds.topic import Topic
    from cyclonedds.util import duration

    from intent_assist.live import Live

    live = Live(pose_topic="/phantom/pose", force_topic="/phantom/force_command", force_msg="wrench", match_timeout=30)
    live.start()
    xcdr1 = Policy.DataRepresentation(use_cdrv0_representation=True)
    dp = DomainParticipant(0)
    writer = DataWriter(dp, Topic(dp, "rt/phantom/pose", peer.PoseStamped, qos=Qos(xcdr1)),
                        qos=Qos(Policy.Reliability.BestEffort, Policy.History.KeepLast(1), xcdr1))
    reader = DataReader(dp, Topic(dp, "rt/phantom/force_command", peer.WrenchStamped, qos=Qos(xcdr1)),
                        qos=Qos(Policy.Reliability.Reliable(duration(seconds=1)), Policy.History.KeepLast(100000), xcdr1))
    deadline = time.monotonic() + 30
    while "running" not in live.status and time.monotonic() < deadline:
        time.sleep(0.01)
    assert "running" in live.status, live.status
    time.sleep(0.3)
    stamps = set()
    t0 = (time.time_ns() // 1_000_000 + 1) * 1_000_000
    for k in range(POSES):
        stamp = t0 + k * 1_000_000
        while time.time_ns() < stamp:
            pass
        x = 0.05 + 0.03 * (k / POSES)
        writer.write(peer.PoseStamped(peer.Header(peer.Time(stamp // 10**9, stamp % 10**9), "world"),
                                      peer.Pose(peer.Point(x, 0.0, 0.0), peer.Quaternion(0.0, 0.0, 0.0, 1.0))))
        for s in reader.take(N=100):
            if isinstance(s, peer.WrenchStamped):
                stamps.add(s.header.stamp.sec * 10**9 + s.header.stamp.nanosec)
    time.sleep(0.2)
    for s in reader.take(N=100000):
        if isinstance(s, peer.WrenchStamped):
            stamps.add(s.header.stamp.sec * 10**9 + s.header.stamp.nanosec)
    assert live.running
    report = live.stop()
    answered = sum(1 for k in range(POSES) if t0 + k * 1_000_000 in stamps)
    assert answered >= 0.99 * POSES, (answered, report)
    assert report["poses"] >= 0.99 * POSES and report["exit"] == "stopped", report
    assert report["samples"] >= POSES // 10 - 2, report
    assert not live.running
