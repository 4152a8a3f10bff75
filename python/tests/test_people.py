"""The real people's importers (intent_assist.people) and the benchmark:
sample counts against the sources, labels recomputed independently (on the
Rust reader's grid, by brute force) at every grid sample, scenes the
extension loads, the resampler bit for bit against the Rust reader, and
one end-to-end benchmark on tuning people 1-3 with the `intent` binary."""

from __future__ import annotations

import csv
import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import intent_assist as ia
from intent_assist import io
from intent_assist.people import gofitts, import_gofitts, import_mousetrap, mousetrap
from intent_assist.people.bench import find_intent, parse_subjects, run_bench
from intent_assist.people.resample import intervals_text, resample, time_ns
from intent_assist.scoring import read_samples



def _human_data() -> Path:
    """The shared real-people folder, looked for where the Rust tests look
    for the shared data (tests/log.rs `data_dir`): $INTENT_HUMAN_DATA,
    $INTENT_SHARED_DATA/.., beside the repository, one level up, and
    /work/shared."""
    root = Path(__file__).resolve().parents[2]
    candidates = [Path(p) for p in (os.environ.get("INTENT_HUMAN_DATA"),) if p]
    if os.environ.get("INTENT_SHARED_DATA"):
        candidates.append(Path(os.environ["INTENT_SHARED_DATA"]).parent / "human")
    candidates += [root / ".." / "shared" / "data" / "human", root / ".." / ".." / "shared" / "data" / "human",
                   Path("/work/shared/data/human")]
    return next((c for c in candidates if (c / "mousetrap" / "KH2017_trials.csv").is_file()), candidates[0])


HUMAN = _human_data()
MOUSETRAP, GOFITTS = HUMAN / "mousetrap", HUMAN / "gofitts"
TUNING = [1, 2, 3]  # tuning people only (subjects 1-30 are for tuning)
PX = 0.27e-3

pytestmark = pytest.mark.skipif(not (MOUSETRAP / "KH2017_trials.csv").exists(),
                                reason=f"the real people's data are not at {HUMAN}")


@pytest.fixture(scope="module")
def mt(tmp_path_factory):
    out = tmp_path_factory.mktemp("mousetrap")
    return out, import_mousetrap(MOUSETRAP, out, subjects=TUNING)


@pytest.fixture(scope="module")
def gf(tmp_path_factory):
    out = tmp_path_factory.mktemp("gofitts")
    return out, import_gofitts(GOFITTS, out)


def source_trials():
    with (MOUSETRAP / "KH2017_trials.csv").open(newline="") as f:
        return {(int(r["subject"]), int(r["trial"])): r for r in csv.DictReader(f) if int(r["subject"]) in TUNING}


def read_index(folder):
    with (folder / "trials.csv").open(newline="") as f:
        return list(csv.DictReader(f))


def csv_rows(path):
    return [line.split(",") for line in path.read_text().splitlines()[1:]]


def test_every_source_row_is_written_or_counted_as_a_repeat(mt):
    out, summary = mt
    src = source_trials()
    index = read_index(out)
    assert len(index) == len(src) == 57 and summary["trials"] == 57
    raw = {}
    with (MOUSETRAP / "KH2017_trajectories.csv").open() as f:
        for line in f.readlines()[1:]:
            s, t = line.split(",")[:2]
            if int(s) in TUNING:
                raw[(int(s), int(t))] = raw.get((int(s), int(t)), 0) + 1
    for r in index:
        key = (int(r["subject"]), int(r["trial"]))
        rows = csv_rows(out / "recordings" / f"{r['stem']}.csv")
        assert int(r["samples"]) == int(src[key]["samples"]) == raw[key]
        assert len(rows) == int(r["rows"]) == int(r["samples"]) - int(r["repeated_dropped"])
        t = [time_ns(row[0]) for row in rows]
        assert t[0] == 0 and all(b > a for a, b in zip(t, t[1:]))
        assert r["side"] == src[key]["side"] and r["condition"] == src[key]["condition"]
        assert int(r["goal_index"]) == ("left", "right").index(r["side"])
    assert summary["rows_written"] + summary["repeated_stamps_dropped"] == summary["rows_source"]
    assert summary["repeated_stamps_dropped"] == 7 and summary["trials_split_by_gaps"] == 0


def test_rows_are_metres_with_y_up_and_seconds(mt):
    out, _ = mt
    with (MOUSETRAP / "KH2017_trajectories.csv").open() as f:
        next(f)
        first = [next(f).strip().split(",") for _ in range(3)]
    rows = csv_rows(out / "recordings" / "s01-t01.csv")[:3]
    t0 = int(first[0][2])
    for src, row in zip(first, rows):
        assert float(row[0]) == pytest.approx((int(src[2]) - t0) / 1000, abs=1e-12)
        assert float(row[1]) == int(src[3]) * PX and float(row[2]) == -int(src[4]) * PX


def test_repeated_stamps_keep_the_later_row():
    rows = np.array([[0, 1, 1], [10, 2, 2], [10, 3, 3], [20, 4, 4], [20, 4, 4]])
    kept, dropped, moved = mousetrap.drop_repeats(rows)
    assert kept.tolist() == [[0, 1, 1], [10, 3, 3], [20, 4, 4]] and (dropped, moved) == (2, 1)
    with pytest.raises(ValueError, match="back"):
        mousetrap.drop_repeats(np.array([[10, 0, 0], [5, 0, 0]]))


def label_at(intervals, t_s):
    """The label of an interval file at t (s), looked up as the Rust reader
    does: start <= t < end on ns rounded half away from zero."""
    ns = lambda x: int(math.floor(abs(x) * 1e9 + 0.5)) * (1 if x >= 0 else -1)  # noqa: E731
    t = ns(t_s)
    hits = [lab for a, b, lab in intervals if ns(a) <= t < ns(b)]
    assert len(hits) <= 1
    return hits[0] if hits else None


def brute_force_labels(t, seg, pos, vel, goal, radius):
    """The documented rule, one sample at a time on the Rust reader's grid."""
    ms = np.round(t * 1000).astype(int)
    speed = [math.hypot(*v) for v in vel]
    out = []
    for i in range(len(t)):
        stop = False
        if speed[i] < 0.01:
            a = b = i
            while a > 0 and speed[a - 1] < 0.01 and seg[a - 1] == seg[i]:
                a -= 1
            while b + 1 < len(t) and speed[b + 1] < 0.01 and seg[b + 1] == seg[i]:
                b += 1
            stop = ms[b] - ms[a] >= 200
        near = math.hypot(pos[i][0] - goal[0], pos[i][1] - goal[1]) <= radius
        out.append("stopping" if stop else "aligning" if near else "following")
    return out


def test_labels_follow_the_rule_at_every_grid_sample(mt):
    out, summary = mt
    counts = {"following": 0, "aligning": 0, "stopping": 0}
    for r in read_index(out):
        grid = io.read_csv(out / "recordings" / f"{r['stem']}.csv", max_gap=0.5)  # the Rust reader
        goal = (float(r["goal_x_m"]), float(r["goal_y_m"]))
        assert goal == (665 * PX * (1 if r["side"] == "right" else -1), 440 * PX)
        want = brute_force_labels(grid["t"], grid["segment"], grid["position"], grid["velocity"], goal,
                                  120 * PX + 0.030)
        rows = csv_rows(out / "labels" / f"{r['stem']}.csv")
        assert {row[3] for row in rows} == {f"{r['side']} button"}  # the goal column: the clicked button
        intervals = [(float(a), float(b), lab) for a, b, lab, _ in rows]
        got = [label_at(intervals, t) for t in grid["t"]]
        assert got == want, r["stem"]
        for lab in want:
            counts[lab] += 1
    assert counts == summary["labels"] and min(counts.values()) > 1000


def test_resampling_equals_the_rust_reader_bit_for_bit(mt, gf):
    files = sorted((mt[0] / "recordings").glob("*.csv"))[:10] + sorted((gf[0] / "recordings").glob("*.csv"))
    for path in files:
        rows = csv_rows(path)
        t = [time_ns(a) for a, _, _ in rows]
        xy = np.array([[float(x), float(y)] for _, x, y in rows])
        for gap in (0.5, 0.02):
            want, got = io.read_csv(path, max_gap=gap), resample(t, xy, max_gap_s=gap)
            assert np.array_equal(got.t_s, want["t"]) and np.array_equal(got.segment, want["segment"]), path
            assert np.array_equal(got.position, want["position"]) and np.array_equal(got.velocity, want["velocity"])


def test_interval_boundaries_lie_half_way_between_samples():
    t = [0, 10_000_000, 20_000_000, 30_000_000, 700_000_000, 710_000_000]
    text = intervals_text(t, ["following", "following", None, "stopping", "stopping", "aligning"])
    assert text.splitlines() == ["start_s,end_s,label", "0.0,0.015,following", "0.025,0.705,stopping",
                                 "0.705,0.715,aligning"]


def test_scenes_load_and_hold_the_clicked_button(mt):
    out, _ = mt
    for r in read_index(out)[:19]:
        path = out / "scenes" / f"{r['stem']}.json"
        scene = ia.Scene.from_file(str(path))
        first = csv_rows(out / "recordings" / f"{r['stem']}.csv")[0]
        assert scene.origin.tolist() == [float(first[1]), float(first[2])]
        assert scene.targets.tolist() == [[float(r["goal_x_m"]), float(r["goal_y_m"]), 120 * PX]]
        assert scene.obstacles.shape[0] == 0
        # the button stays pending until the click
        assert json.loads(path.read_text())["targets"][0]["dwell"] == mousetrap.BUTTON_DWELL_S
    assert (out / "LICENSE").read_text() == (MOUSETRAP / "LICENSE").read_text()
    assert "What the importer did" in (out / "SOURCES.md").read_text()


def test_gofitts_has_81_trials_of_9_conditions(gf):
    out, summary = gf
    index = read_index(out)
    assert len(index) == summary["trials"] == 81 and len(summary["conditions"]) == 9
    assert sorted({r["condition"] for r in index}) == summary["conditions"]
    assert all(sum(r["condition"] == c for r in index) == 9 for c in summary["conditions"])
    lines = [ln for ln in (GOFITTS / gofitts.TRACE_FILE).read_text().splitlines()[2:] if ln.strip()]
    raw = sum(len([v for v in ln.split(",")[17:] if v.strip()]) for ln in lines[0::3])
    assert summary["rows_source"] == raw and summary["rows_written"] + summary["repeated_stamps_dropped"] == raw
    assert summary["repeated_stamps_dropped"] == 1 and summary["trials_split_by_gaps"] == 2
    for r in index:
        assert len(csv_rows(out / "recordings" / f"{r['stem']}.csv")) == int(r["rows"])
        scene = ia.Scene.from_file(str(out / "scenes" / f"{r['stem']}.json"))
        assert scene.targets[0, 2] == pytest.approx(0.5 * float(r["w_px"]) * gofitts.PX_SIZE_M)
    assert min(summary["labels"].values()) > 1000


def test_subject_specs():
    assert parse_subjects("1-3") == [1, 2, 3] and parse_subjects("31-60")[0] == 31
    assert parse_subjects("all") == list(range(1, 61)) and parse_subjects("5,1-2") == [1, 2, 5]
    with pytest.raises(ValueError, match="range"):
        parse_subjects("a-b")


def intent_binary():
    binary = os.environ.get("INTENT_BIN")
    if not binary:
        pytest.skip("INTENT_BIN is not set to the built `intent` binary (scripts/test-all.sh sets it)")
    try:
        return find_intent(binary)
    except (RuntimeError, FileNotFoundError) as e:
        pytest.skip(f"no `intent eval --samples`: {e}")


def test_gofitts_labels_equal_the_rust_scene_labeller(gf):
    """The port of the scene labeller against `--label-from-scene` (one
    run per amplitude: the margin is A/4), on the built-in model."""
    binary = intent_binary()
    out, _ = gf
    index = read_index(out)
    for a in sorted({r["a_px"] for r in index}):
        stems = [r["stem"] for r in index if r["a_px"] == a]
        samples = out / f"scene-labels-{a}.csv"
        subprocess.run([binary, "eval", *[str(out / "recordings" / f"{s}.csv") for s in stems],
                        "--scene", str(out / "scenes" / "{stem}.json"), "--label-from-scene", "--t-rest", "0.1",
                        "--label-target-margin", repr(0.25 * float(a) * gofitts.PX_SIZE_M), "--max-gap", "0.5",
                        "--samples", str(samples)], check=False, capture_output=True)
        s = read_samples(samples)
        for stem in stems:
            rec = str(out / "recordings" / f"{stem}.csv")
            intervals = [(float(x), float(y), lab) for x, y, lab in csv_rows(out / "labels" / f"{stem}.csv")]
            ours = [label_at(intervals, t) for t in s.t_s[s.recording == rec]]
            assert ours == s.label[s.recording == rec].tolist(), stem


def test_bench_end_to_end_on_three_tuning_people(tmp_path):
    binary = intent_binary()
    bench = run_bench(HUMAN, tmp_path, subjects=TUNING, intent=binary, resamples=200, gofitts_too=False,
                      log=lambda _: None)
    assert json.loads((tmp_path / "bench.json").read_text()) == json.loads(json.dumps(bench))
    settings = bench["data_sets"]["mousetrap"]["settings"]
    assert set(settings) == {"goal-free", "goal-known", "goal-free/scene-labels", "goal-known/scene-labels"}
    for name, e in settings.items():
        assert set(e["recipes"]) == {"deployed", "people"}
        for recipe, run in e["recipes"].items():
            hmm, rust = run["hmm"], run["hmm_eval_json"]
            # the Python scoring of the HMM's decisions is the Rust eval's own
            assert hmm["accuracy"]["value"] == rust["accuracy"]["value"] and hmm["confusion"] == rust["confusion"]
            assert {k: hmm["latency_ms"][k] for k in ("median", "detected", "missed")} == \
                {k: rust["latency_ms"][k] for k in ("median", "detected", "missed")}
            assert len(rust["folds"]) == 3 and hmm["groups"] == ["s01", "s02", "s03"]
    for name in ("goal-free", "goal-known"):
        e = settings[name]
        acc = {m: e[m]["accuracy"]["value"] for m in ("reference", "majority")}
        acc.update({r: v["hmm"]["accuracy"]["value"] for r, v in e["recipes"].items()})
        # measured on subjects 1-3 (goal-free / goal known): deployed recipe
        # 0.54 / 0.60, people recipe 0.73 / 0.91, reference 0.80 / 0.86,
        # majority 0.44
        assert 0.65 <= acc["reference"] <= 0.95, (name, acc)
        assert acc["reference"] > acc["majority"] + 0.15, (name, acc)
        assert acc["majority"] - 0.2 < acc["deployed"] < 0.75, (name, acc)
        # the recipe chosen on the tuning people beats the deployed one there
        assert acc["people"] > acc["deployed"] + 0.1, (name, acc)
        assert [f["group"] for f in e["folds"]] == ["s01", "s02", "s03"]
    assert settings["goal-known"]["features"][-1] == "goal_distance_m"
    assert "goal_distance_m" not in settings["goal-free"]["features"]


def test_eval_reference_classifier_is_the_modules_on_the_same_samples(tmp_path, mt):
    """`intent eval --reference-classifier` reports what
    `intent_assist.reference.cross_validate` gives on its `--samples` rows:
    the same samples, labels and groups, in the text and in `--json`."""
    binary = intent_binary()
    out, _ = mt
    stems = [r["stem"] for r in read_index(out)]
    js, rows = tmp_path / "e.json", tmp_path / "s.csv"
    r = subprocess.run([binary, "eval", *[str(out / "recordings" / f"{s}.csv") for s in stems], "--cv",
                        "--group-by", r"(s\d+)-", "--labels", str(out / "labels" / "{stem}.csv"),
                        "--scene", str(out / "scenes" / "{stem}.json"), "--max-gap", "0.5",
                        "--reference-classifier", "--json", str(js), "--samples", str(rows)],
                       capture_output=True, text=True, env={**os.environ, "INTENT_PYTHON": sys.executable})
    assert r.returncode in (0, 3), r.stderr
    assert "reference classifier" in r.stdout
    got = json.loads(js.read_text())["reference_classifier"]
    from intent_assist import reference
    want = reference.cross_validate(read_samples(rows), goal=True, seed=0)
    assert got["goal"] is True and got["features"][-1] == "goal_distance_m"
    for key in ("reference", "majority", "recogniser"):
        assert got[key]["accuracy"]["value"] == pytest.approx(want[key]["accuracy"]["value"]), key
        assert got[key]["accuracy"]["ci95"] == pytest.approx(want[key]["accuracy"]["ci95"]), key
        assert got[key]["confusion"] == want[key]["confusion"], key
    # the recogniser's row is the eval's own figure
    assert got["recogniser"]["accuracy"]["value"] == pytest.approx(json.loads(js.read_text())["accuracy"]["value"])


def test_the_people_recipe_from_python_is_the_benchs_cli_recipe(tmp_path, mt):
    """`eval.PEOPLE_RECIPE` (deploy overrides) and the bench's
    `RECIPES["people"]` (CLI flags) are one recipe: the same figures."""
    from intent_assist import eval as ev
    from intent_assist.people.bench import RECIPES
    binary = intent_binary()
    out, _ = mt
    recs = [str(out / "recordings" / f"{r['stem']}.csv") for r in read_index(out)]
    common = dict(group_by=r"(s\d+)-", labels=str(out / "labels" / "{stem}.csv"), max_gap=0.5)
    py = ev.cross_validate(recs, deploy={**ev.PEOPLE_RECIPE, "context": "none"}, reference="heading", **common)
    js = tmp_path / "cli.json"
    r = subprocess.run([binary, "eval", *recs, "--cv", "--group-by", r"(s\d+)-", "--labels",
                        str(out / "labels" / "{stem}.csv"), "--max-gap", "0.5", "--reference", "heading",
                        "--context", "none", *RECIPES["people"], "--json", str(js)], capture_output=True, text=True)
    assert r.returncode in (0, 3), r.stderr
    cli = json.loads(js.read_text())
    assert py["confusion"] == cli["confusion"] and py["accuracy"] == cli["accuracy"]
    # and it is not the deployed recipe
    deployed = ev.cross_validate(recs, reference="heading", deploy={"context": "none"}, **common)
    assert deployed["confusion"] != py["confusion"]
