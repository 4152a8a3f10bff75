"""Users' own recordings: :func:`read_csv` reads a CSV recording (time, x,
y and optionally z per row) into arrays at the model rate, as ``intent
replay/train/eval FILE.csv`` read it (format, units and planes in
docs/recordings.md).

    from intent_assist import io
    rec = io.read_csv("session1.csv")            # header t,x,y in s and m
    rec["t"], rec["position"], rec["velocity"]   # s, m, m/s at 100 Hz
    io.read_csv("touch.csv", time="ms", units="mm", plane="fit")["projection"]
"""

from ._intent import recordings_read_csv as read_csv

__all__ = ["read_csv"]
