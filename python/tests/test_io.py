"""intent_assist.io.read_csv: the CSV recordings of docs/recordings.md."""

import numpy as np
import pytest

import intent_assist as ia
from intent_assist import io


def write(path, text):
    path.write_text(text)
    return path


def test_t_x_y_in_seconds_and_metres_needs_no_option(tmp_path):
    t = np.arange(0, 2.0, 0.008)  # 125 Hz, as a mouse
    rows = "\n".join(f"{a},{0.1 * a},{0.02}" for a in t)
    rec = io.read_csv(write(tmp_path / "r.csv", "t,x,y\n" + rows + "\n"))
    assert rec["rows"] == len(t) and rec["columns"] == ["t", "x", "y"]
    assert rec["position"].shape == (len(rec["t"]), 2)
    # 100 Hz grid from the first row; 0.1 m/s along x, at rest along y.
    assert np.allclose(np.diff(rec["t"]), 0.01)
    assert np.allclose(rec["velocity"][:, 0], 0.1) and np.allclose(rec["velocity"][:, 1], 0.0)


def test_units_columns_and_the_fitted_plane(tmp_path):
    # ms, mm, no header, columns out of order; a plane tilted 30 degrees about x.
    rows = []
    for i in range(300):
        u, v = 40 * np.sin(i / 30), 30 * np.cos(i / 45)
        rows.append(f"{u},{v * np.cos(np.pi / 6)},{v * np.sin(np.pi / 6)},{i * 10}")
    path = write(tmp_path / "tilted.csv", "\n".join(rows) + "\n")
    rec = io.read_csv(path, header=False, columns=["3", "0", "1", "2"], time="ms", units="mm", plane="fit")
    n = rec["projection"]["normal"]
    assert abs(abs(n[1]) - np.sin(np.pi / 6)) < 1e-9 and rec["projection"]["rms_residual_m"] < 1e-9
    three = io.read_csv(path, header=False, columns=["3", "0", "1", "2"], time="ms", units="mm", dims=3)
    assert three["position"].shape[1] == 3 and three["projection"] is None


def test_bad_rows_name_the_line_and_column(tmp_path):
    path = write(tmp_path / "bad.csv", "t,x,y\n0,0,0\n0.01,nan,0\n")
    with pytest.raises(ia.IntentFileError, match=r"bad.csv:3, column `x`: `nan` is not finite"):
        io.read_csv(path)
    with pytest.raises(ia.InputError, match="px_size"):
        io.read_csv(path, units="px")
