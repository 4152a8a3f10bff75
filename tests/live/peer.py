"""Independent ROS 2 peer for tests/live.rs, on Cyclone DDS (PyPI `cyclonedds`).

Publishes geometry_msgs/PoseStamped at 1 kHz (positions in metres from a
CSV of x,y rows), stamped t0 + k ms, and collects the geometry_msgs/
WrenchStamped answers. Writes a JSON result: the stamps sent, every force
received (stamp, force, receive time) and the round trip of each first answer
(write to the read that found it; the peer reads while it waits for the next
pose's time, so the read is late by at most one read of the topics).

With UNKNOWN_TOPIC it also collects the std_msgs/Float64MultiArray
[statistic, threshold] messages published there.

With PEER_PAUSE=K:MS[,K:MS...] in the environment it stops publishing for
MS milliseconds before pose K, and the stamps from pose K on are MS later
(a driver that stalls, or a loaded machine): the live node's watchdog ramps
the force down, and after a gap past 0.1 s its loop restarts.

Usage: peer.py POSES.csv RESULT.json POSE_TOPIC FORCE_TOPIC [UNKNOWN_TOPIC]
The caller sets CYCLONEDDS_URI (loopback only, no multicast).
"""

import os

import json
import sys
import time
from dataclasses import dataclass

import cyclonedds.idl.types as t
from cyclonedds.core import Policy, Qos
from cyclonedds.domain import DomainParticipant
from cyclonedds.idl import IdlStruct
from cyclonedds.pub import DataWriter
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic
from cyclonedds.util import duration


@dataclass
class Time(IdlStruct, typename="builtin_interfaces::msg::dds_::Time_"):
    sec: t.int32
    nanosec: t.uint32


@dataclass
class Header(IdlStruct, typename="std_msgs::msg::dds_::Header_"):
    stamp: Time
    frame_id: str


@dataclass
class Vector3(IdlStruct, typename="geometry_msgs::msg::dds_::Vector3_"):
    x: t.float64
    y: t.float64
    z: t.float64


@dataclass
class Point(IdlStruct, typename="geometry_msgs::msg::dds_::Point_"):
    x: t.float64
    y: t.float64
    z: t.float64


@dataclass
class Quaternion(IdlStruct, typename="geometry_msgs::msg::dds_::Quaternion_"):
    x: t.float64
    y: t.float64
    z: t.float64
    w: t.float64


@dataclass
class Pose(IdlStruct, typename="geometry_msgs::msg::dds_::Pose_"):
    position: Point
    orientation: Quaternion


@dataclass
class PoseStamped(IdlStruct, typename="geometry_msgs::msg::dds_::PoseStamped_"):
    header: Header
    pose: Pose


@dataclass
class Wrench(IdlStruct, typename="geometry_msgs::msg::dds_::Wrench_"):
    force: Vector3
    torque: Vector3


@dataclass
class WrenchStamped(IdlStruct, typename="geometry_msgs::msg::dds_::WrenchStamped_"):
    header: Header
    wrench: Wrench


@dataclass
class MultiArrayDimension(IdlStruct, typename="std_msgs::msg::dds_::MultiArrayDimension_"):
    label: str
    size: t.uint32
    stride: t.uint32


@dataclass
class MultiArrayLayout(IdlStruct, typename="std_msgs::msg::dds_::MultiArrayLayout_"):
    dim: t.sequence[MultiArrayDimension]
    data_offset: t.uint32


@dataclass
class Float64MultiArray(IdlStruct, typename="std_msgs::msg::dds_::Float64MultiArray_"):
    layout: MultiArrayLayout
    data: t.sequence[t.float64]


PERIOD_NS = 1_000_000  # 1 kHz
TAIL_S = 0.5  # listening after the last pose: the watchdog's ramp to zero


def dds_name(topic):
    return "rt" + topic


def main():
    poses_csv, result_path, pose_topic, force_topic = sys.argv[1:5]
    unknown_topic = sys.argv[5] if len(sys.argv) > 5 else None
    rows = [tuple(map(float, line.split(","))) for line in open(poses_csv) if line.strip()]
    xcdr1 = Policy.DataRepresentation(use_cdrv0_representation=True)
    dp = DomainParticipant(0)
    pose_t = Topic(dp, dds_name(pose_topic), PoseStamped, qos=Qos(xcdr1))
    force_t = Topic(dp, dds_name(force_topic), WrenchStamped, qos=Qos(xcdr1))
    writer = DataWriter(dp, pose_t, qos=Qos(Policy.Reliability.BestEffort, Policy.History.KeepLast(1), xcdr1))
    reader = DataReader(
        dp,
        force_t,
        qos=Qos(Policy.Reliability.Reliable(duration(seconds=1)), Policy.History.KeepLast(100000), xcdr1),
    )
    unknown_reader = None
    if unknown_topic:
        unknown_t = Topic(dp, dds_name(unknown_topic), Float64MultiArray, qos=Qos(xcdr1))
        unknown_reader = DataReader(
            dp,
            unknown_t,
            qos=Qos(Policy.Reliability.Reliable(duration(seconds=1)), Policy.History.KeepLast(100000), xcdr1),
        )
    readers = [reader] + ([unknown_reader] if unknown_reader else [])
    deadline = time.monotonic() + 60
    while (
        not writer.get_matched_subscriptions() or not all(r.get_matched_publications() for r in readers)
    ) and time.monotonic() < deadline:
        time.sleep(0.01)
    if not writer.get_matched_subscriptions():
        print("peer: intent live never matched", file=sys.stderr)
        sys.exit(2)
    time.sleep(0.5)  # the node's force writer sees this reader too
    forces = []
    unknown = []
    sent = {}

    def drain():
        now = time.time_ns()
        if unknown_reader is not None:
            for s in unknown_reader.take(N=1000):
                if isinstance(s, Float64MultiArray):
                    unknown.append({"label": s.layout.dim[0].label if s.layout.dim else None, "data": [None if x != x else x for x in s.data]})
        for s in reader.take(N=1000):
            if not isinstance(s, WrenchStamped):
                continue
            st = s.header.stamp.sec * 1_000_000_000 + s.header.stamp.nanosec
            f = s.wrench.force
            forces.append([st, f.x, f.y, f.z, now])

    pauses = {}
    for item in filter(None, os.environ.get("PEER_PAUSE", "").split(",")):
        at, ms = item.split(":")
        pauses[int(at)] = int(ms) * 1_000_000
    stamps = []
    delay = 0
    t0 = (time.time_ns() // PERIOD_NS + 1) * PERIOD_NS
    for k, (x, y) in enumerate(rows):
        if k in pauses:
            # The wall-clock pause is the full length even when the peer
            # runs behind its schedule.
            delay += pauses[k]
            resume = time.time_ns() + pauses[k]
            while time.time_ns() < resume:
                pass
        stamp = t0 + k * PERIOD_NS + delay
        stamps.append(stamp)
        # Reading while waiting times each answer to within one drain
        # (tens of µs) instead of the 1 ms between poses.
        while time.time_ns() < stamp:
            drain()
        msg = PoseStamped(
            Header(Time(stamp // 1_000_000_000, stamp % 1_000_000_000), "world"),
            Pose(Point(x, y, 0.0), Quaternion(0.0, 0.0, 0.0, 1.0)),
        )
        sent[stamp] = time.time_ns()
        writer.write(msg)
        drain()
    last_pose = time.time_ns()
    end = time.monotonic() + TAIL_S
    while time.monotonic() < end:
        drain()
        time.sleep(0.001)
    rtt = []
    seen = set()
    for st, _, _, _, recv in forces:
        if st in sent and st not in seen:
            seen.add(st)
            rtt.append((recv - sent[st]) / 1e3)
    json.dump(
        {
            "t0": t0,
            "period_ns": PERIOD_NS,
            "sent": len(rows),
            "stamps": stamps,
            "forces": forces,
            "rtt_us": rtt,
            "last_pose_ns": last_pose,
            "unknown": unknown,
        },
        open(result_path, "w"),
    )


if __name__ == "__main__":
    main()
