"""Writes the CDR fixtures used by tests/log.rs (cdr_* tests).

Independent writer: the `mcap` (1.6) and `mcap-ros2-support` (0.6) Python
packages. Run from the repository root with a venv outside the repository:

    python3 -m venv /work/venv-mcap
    /work/venv-mcap/bin/pip install mcap==1.6.0 mcap-ros2-support==0.6.0
    /work/venv-mcap/bin/python tests/data/make_cdr_fixtures.py

Outputs (all in tests/data/):
  cdr_le.mcap   geometry_msgs/msg/{PoseStamped,TwistStamped,Vector3Stamped}
                written by mcap_ros2.writer.Writer (little-endian CDR), one
                message per type for every frame_id length 0..=16.
  cdr_be.mcap   the same values, encoded field by field with
                mcap_ros2._cdr.CdrWriter(kind=CDR_BE) (big-endian CDR; the
                ROS 2 writer only emits little-endian), written by
                mcap.writer.Writer.
  cdr_expected.json  for every message of both files, in file order: topic,
                type, sequence, frame_id, stamp and the float fields as the
                mcap_ros2 decoder reads them back from the written bytes.
"""

import io
import json
import random
from pathlib import Path

from mcap.reader import make_reader
from mcap.writer import CompressionType, Writer as McapWriter
from mcap_ros2._cdr import CdrWriter, EncapsulationKind
from mcap_ros2.decoder import DecoderFactory
from mcap_ros2.writer import Writer as Ros2Writer

OUT = Path(__file__).resolve().parent
SEED = 20240606
MAX_FRAME_LEN = 16
HEADER_DEF = """std_msgs/Header header
================================================================================
MSG: std_msgs/Header
builtin_interfaces/Time stamp
string frame_id
================================================================================
MSG: builtin_interfaces/Time
int32 sec
uint32 nanosec
"""
VECTOR3_DEF = """================================================================================
MSG: geometry_msgs/Vector3
float64 x
float64 y
float64 z
"""
DEFS = {
    "geometry_msgs/msg/PoseStamped": HEADER_DEF.replace(
        "std_msgs/Header header\n", "std_msgs/Header header\ngeometry_msgs/Pose pose\n"
    )
    + """================================================================================
MSG: geometry_msgs/Pose
geometry_msgs/Point position
geometry_msgs/Quaternion orientation
================================================================================
MSG: geometry_msgs/Point
float64 x
float64 y
float64 z
================================================================================
MSG: geometry_msgs/Quaternion
float64 x
float64 y
float64 z
float64 w
""",
    "geometry_msgs/msg/TwistStamped": HEADER_DEF.replace(
        "std_msgs/Header header\n", "std_msgs/Header header\ngeometry_msgs/Twist twist\n"
    )
    + """================================================================================
MSG: geometry_msgs/Twist
geometry_msgs/Vector3 linear
geometry_msgs/Vector3 angular
"""
    + VECTOR3_DEF,
    "geometry_msgs/msg/Vector3Stamped": HEADER_DEF.replace(
        "std_msgs/Header header\n", "std_msgs/Header header\ngeometry_msgs/Vector3 vector\n"
    )
    + VECTOR3_DEF,
}
TOPICS = {
    "geometry_msgs/msg/PoseStamped": "/fixture/pose",
    "geometry_msgs/msg/TwistStamped": "/fixture/twist",
    "geometry_msgs/msg/Vector3Stamped": "/fixture/vector",
}
# Number of float64 fields after the header, per type.
FLOATS = {
    "geometry_msgs/msg/PoseStamped": 7,
    "geometry_msgs/msg/TwistStamped": 6,
    "geometry_msgs/msg/Vector3Stamped": 3,
}
FRAME_CHARS = "world_base_link/"


def awkward_float(rng):
    """Floats whose every byte matters: mixed signs, magnitudes, -0.0."""
    kind = rng.randrange(6)
    if kind == 0:
        return -0.0
    if kind == 1:
        return rng.uniform(-1e-300, 1e-300)
    if kind == 2:
        return rng.uniform(-1e6, 1e6)
    return rng.uniform(-2.0, 2.0)


def make_values(rng):
    """(type, frame_id, sec, nanosec, floats) for every type and frame length."""
    out = []
    for n in range(MAX_FRAME_LEN + 1):
        for ty in DEFS:
            frame = FRAME_CHARS[:n]
            sec = rng.randrange(-(2**31), 2**31)
            nanosec = rng.randrange(0, 10**9)
            floats = [awkward_float(rng) for _ in range(FLOATS[ty])]
            out.append((ty, frame, sec, nanosec, floats))
    return out


def as_dict(ty, frame, sec, nanosec, f):
    header = {"stamp": {"sec": sec, "nanosec": nanosec}, "frame_id": frame}
    if ty.endswith("PoseStamped"):
        return {
            "header": header,
            "pose": {
                "position": {"x": f[0], "y": f[1], "z": f[2]},
                "orientation": {"x": f[3], "y": f[4], "z": f[5], "w": f[6]},
            },
        }
    if ty.endswith("TwistStamped"):
        return {
            "header": header,
            "twist": {
                "linear": {"x": f[0], "y": f[1], "z": f[2]},
                "angular": {"x": f[3], "y": f[4], "z": f[5]},
            },
        }
    return {"header": header, "vector": {"x": f[0], "y": f[1], "z": f[2]}}


def encode_be(sec, nanosec, frame, floats):
    buf = io.BytesIO()
    w = CdrWriter(buf, kind=EncapsulationKind.CDR_BE)
    w.write_int32(sec)
    w.write_uint32(nanosec)
    w.write_string(frame)
    for v in floats:
        w.write_float64(v)
    return buf.getvalue()


def write_le(path, values):
    with open(path, "wb") as fh:
        w = Ros2Writer(fh, compression=CompressionType.NONE)
        schemas = {ty: w.register_msgdef(ty, d) for ty, d in DEFS.items()}
        for seq, (ty, frame, sec, nanosec, f) in enumerate(values):
            w.write_message(
                TOPICS[ty], schemas[ty], as_dict(ty, frame, sec, nanosec, f),
                log_time=1_000_000 * (seq + 1), sequence=seq,
            )
        w.finish()


def write_be(path, values):
    with open(path, "wb") as fh:
        w = McapWriter(fh, compression=CompressionType.NONE)
        w.start(profile="ros2", library="make_cdr_fixtures.py (big-endian CdrWriter)")
        channels = {}
        for ty, d in DEFS.items():
            sid = w.register_schema(name=ty, encoding="ros2msg", data=d.encode())
            channels[ty] = w.register_channel(
                topic=TOPICS[ty], message_encoding="cdr", schema_id=sid
            )
        for seq, (ty, frame, sec, nanosec, f) in enumerate(values):
            w.add_message(
                channel_id=channels[ty], log_time=1_000_000 * (seq + 1),
                publish_time=1_000_000 * (seq + 1), sequence=seq,
                data=encode_be(sec, nanosec, frame, f),
            )
        w.finish()


def floats_of(ty, m):
    if ty.endswith("PoseStamped"):
        p, o = m.pose.position, m.pose.orientation
        return [p.x, p.y, p.z, o.x, o.y, o.z, o.w]
    if ty.endswith("TwistStamped"):
        a, b = m.twist.linear, m.twist.angular
        return [a.x, a.y, a.z, b.x, b.y, b.z]
    v = m.vector
    return [v.x, v.y, v.z]


def read_back(path):
    """What the independent decoder reads from a written file."""
    rows = []
    with open(path, "rb") as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        for schema, channel, message, decoded in reader.iter_decoded_messages():
            rows.append({
                "topic": channel.topic,
                "type": schema.name,
                "sequence": message.sequence,
                "encapsulation": message.data[1],
                "frame_id": decoded.header.frame_id,
                "sec": decoded.header.stamp.sec,
                "nanosec": decoded.header.stamp.nanosec,
                # repr() round-trips every float64 exactly.
                "floats": [repr(v) for v in floats_of(schema.name, decoded)],
            })
    return rows


def main():
    values = make_values(random.Random(SEED))
    write_le(OUT / "cdr_le.mcap", values)
    write_be(OUT / "cdr_be.mcap", values)
    expected = {}
    for name in ("cdr_le.mcap", "cdr_be.mcap"):
        rows = read_back(OUT / name)
        # The decoder must give back exactly what was written.
        for row, (ty, frame, sec, nanosec, f) in zip(rows, values, strict=True):
            assert row["type"] == ty and row["frame_id"] == frame
            assert (row["sec"], row["nanosec"]) == (sec, nanosec)
            assert row["floats"] == [repr(v) for v in f]
        expected[name] = rows
    (OUT / "cdr_expected.json").write_text(json.dumps(expected, indent=1) + "\n")


if __name__ == "__main__":
    main()
