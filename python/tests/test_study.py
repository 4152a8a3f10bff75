"""intent_assist.study: grids on a two-worker LocalCluster on 127.0.0.1 give
the serial runs' summaries bit for bit, record failures, resume, and lose no
row when the cluster is restarted or a worker is killed mid-study."""

import json
import math
import os
import re
import subprocess
import sys
import signal
import threading
import time
import warnings

import pytest

pytest.importorskip("dask.distributed")
pytest.importorskip("pandas")
pytest.importorskip("pyarrow")

import pandas as pd  # noqa: E402
from dask.distributed import Client, LocalCluster  # noqa: E402

import intent_assist as ia  # noqa: E402
from intent_assist import mcap, sim, study  # noqa: E402
from intent_assist import eval as ev  # noqa: E402


@pytest.fixture(scope="module")
def client():
    cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                           dashboard_address="127.0.0.1:0", env={"RAYON_NUM_THREADS": "1"})
    c = Client(cluster)
    assert c.scheduler.address.startswith("tcp://127.0.0.1:")
    yield c
    c.close()
    cluster.close()


def same(a, b):
    return a == b or (isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b))


_SERIAL = {}


def serial(seed, **deploy):
    """The serial run of a quick grid row, computed once per test session."""
    key = (seed, json.dumps(deploy, sort_keys=True))
    if key not in _SERIAL:
        _SERIAL[key] = sim.run_experiment(seed=seed, quick=True, **({"deploy": deploy} if deploy else {}))
    return _SERIAL[key]


def test_expand_keys_and_schema(tmp_path):
    runs = study.expand({"seeds": ["1-2", 5], "scenes": ["paper", "random:7-8"], "subjects": ["paper", "new:3"],
                         "quick": True, "settings": {"paper": [False, True]}})
    assert len(runs) == 3 * 3 * 2 * 2
    assert len({r["key"] for r in runs}) == len(runs)
    assert runs[0] == {"seed": 1, "scene": "paper", "subjects": "paper", "quick": True, "paper": False,
                       "key": runs[0]["key"]}
    assert study.expand({"seeds": [1, 2], "quick": True})[0]["key"] == study.expand({"quick": True, "seeds": 1})[0]["key"]
    assert study.experiment_kwargs(runs[-1]) == {"seed": 5, "quick": True, "random_scene": 8, "new_subjects": 3,
                                                 "paper": True}
    grid = tmp_path / "grid.json"
    grid.write_text(json.dumps({"seeds": 1, "scenes": ["scene.json"]}))
    (run,) = study.expand(str(grid))
    assert run["scene"] == str(tmp_path / "scene.json")
    key_missing = run["key"]
    (tmp_path / "scene.json").write_text(ia.default_scene().to_json())
    assert study.expand(str(grid))[0]["key"] != key_missing  # keyed on the file's content too
    for bad in ({"seed": [1]}, {"subjects": "new:0"}, {"settings": {"stiffness": [1.0]}}, {"quick": "yes"}):
        with pytest.raises(ValueError):
            study.expand(bad)
    # Deploy settings by field path: in the key, passed as `deploy`, checked up front naming the field.
    stiff = study.expand({"seeds": 1, "quick": True, "settings": {"assistance.fixture_stiffness": [200, 400],
                                                                  "paper": False}})
    assert [r["assistance.fixture_stiffness"] for r in stiff] == [200, 400]
    assert len({r["key"] for r in stiff}) == 2
    assert stiff[0]["key"] != study.expand({"seeds": 1, "quick": True, "settings": {"paper": False}})[0]["key"]
    assert study.experiment_kwargs(stiff[1]) == {"seed": 1, "quick": True, "paper": False,
                                                 "deploy": {"assistance.fixture_stiffness": 400}}
    assert sim.deploy_settings(study.deploy_overrides(stiff[1]), quick=True)["assistance"]["fixture_stiffness"] == 400
    for bad, says in (({"assistance.fixture_stifness": [1]}, "no setting `assistance.fixture_stifness`"),
                      ({"assistance.force_limit": [-1.0]}, "assistance.force_limit = -1 must be finite and > 0"),
                      ({"train.codebook_size": ["many"]}, "train.codebook_size"),
                      ({"assistance": [{"fixture_stiffness": 1}]}, "by their own paths")):
        with pytest.raises(ValueError, match=re.escape(says)):
            study.expand({"settings": bad})


def test_grid_equals_serial_runs_and_records_failure(client, tmp_path):
    out = tmp_path / "r.parquet"
    grid = {"seeds": [3, 4], "quick": True, "scenes": ["paper", str(tmp_path / "missing.json")]}
    df = study.run(grid, client=client, out=out, progress=False)
    assert list(df["seed"]) == [3, 3, 4, 4] and len(df) == 4
    ok = df[df["status"] == "ok"]
    bad = df[df["status"] != "ok"]
    assert len(ok) == 2 and len(bad) == 2
    assert all("missing.json" in e for e in bad["error"]) and bad["summary_json"].isna().all()
    for _, row in ok.iterrows():
        alone = serial(int(row["seed"]))
        assert json.loads(row["summary_json"]) == alone  # every number, exactly
        for k, v in study.headline(alone).items():
            assert same(row[k], v), k
        assert row["rayon_threads"] == "1"
    on_disk = pd.read_parquet(out)
    assert set(on_disk["key"]) == set(df["key"])
    assert not (tmp_path / "r.parquet.parts").exists()
    # Re-run: the finished rows are skipped (same wall_s, worker), the failed ones retried.
    again = study.run(grid, client=client, out=out, progress=False, figures=False)
    retried = again.set_index("key").loc[bad["key"], "wall_s"]
    assert (retried.to_numpy() != bad["wall_s"].to_numpy()).all()
    pd.testing.assert_frame_equal(again[again["status"] == "ok"].reset_index(drop=True),
                                  ok.reset_index(drop=True), check_like=True, check_dtype=False)
    t0 = time.monotonic()
    kept = study.run(grid, client=client, out=out, progress=False, retry_failed=False, figures=False)
    assert time.monotonic() - t0 < 2 and list(kept["key"]) == list(df["key"])
    assert (tmp_path / "r.seed.png").exists() and (tmp_path / "r.scene.png").exists()


def test_settings_axis_rows_equal_serial_runs_with_the_same_overrides(client, tmp_path):
    out = tmp_path / "s.parquet"
    grid = {"seeds": 3, "quick": True, "settings": {"assistance.fixture_stiffness": [200, 800]}}
    df = study.run(grid, client=client, out=out, progress=False)
    assert (df["status"] == "ok").all() and list(df["assistance.fixture_stiffness"]) == [200, 800]
    rows = [json.loads(t) for t in df["summary_json"]]
    for row, k in zip(rows, (200, 800)):
        assert row == serial(3, **{"assistance.fixture_stiffness": k})
    assert rows[0]["assistance"] != rows[1]["assistance"]  # the stiffness changed the assisted trials
    assert rows[0]["recognition"] == rows[1]["recognition"]  # and not the unassisted table
    assert (tmp_path / "s.assistance.fixture_stiffness.png").exists()
    table = study.summarize(df, "assistance.fixture_stiffness")
    assert list(table["runs"]) == [1, 1] and set(table["time_reduction_pct_ci"]) == {"run"}
    assert (table["time_reduction_pct_ci_lo"] <= table["time_reduction_pct"]).all()


def test_summarize_gives_a_t_interval_over_runs():
    # Closed forms: t(0.975, 1) = tan(0.475 pi); t(0.975, 2) = sqrt(1.805 / 0.0975); the normal limit.
    assert study.t_quantile_975(1) == pytest.approx(math.tan(0.475 * math.pi), abs=1e-9)
    assert study.t_quantile_975(2) == pytest.approx(math.sqrt(1.805 / 0.0975), abs=1e-9)
    assert study.t_quantile_975(10) == pytest.approx(2.228139, abs=1e-6)
    assert study.t_quantile_975(100000) == pytest.approx(1.959964, abs=1e-4)
    df = pd.DataFrame({"status": ["ok"] * 4 + ["error"], "k": [1, 1, 1, 2, 2],
                       "time_reduction_pct": [10.0, 14.0, 12.0, 30.0, float("nan")],
                       "time_reduction_pct_ci_lo": [8.0, 12.0, 10.0, 25.0, float("nan")],
                       "time_reduction_pct_ci_hi": [12.0, 16.0, 14.0, 33.0, float("nan")]})
    t = study.summarize(df, "k", metrics=["time_reduction_pct"]).set_index("k")
    half = study.t_quantile_975(2) * 2.0 / math.sqrt(3)  # s = 2 over the three runs
    assert t.loc[1, "runs"] == 3 and t.loc[1, "time_reduction_pct"] == pytest.approx(12.0)
    assert t.loc[1, "time_reduction_pct_ci_lo"] == pytest.approx(12.0 - half)
    assert t.loc[1, "time_reduction_pct_ci_hi"] == pytest.approx(12.0 + half)
    assert t.loc[1, "time_reduction_pct_ci"] == "t over runs"
    # One ok run: its own interval; the failed run is left out.
    assert t.loc[2, "runs"] == 1 and t.loc[2, "time_reduction_pct_ci"] == "run"
    assert (t.loc[2, "time_reduction_pct_ci_lo"], t.loc[2, "time_reduction_pct_ci_hi"]) == (25.0, 33.0)


def test_headline_mean_over_subjects_carries_the_subjects_combined_interval():
    subjects = [{"id": i + 1, "time_reduction_pct": v, "time_reduction_ci95": [v - h, v + h]}
                for i, (v, h) in enumerate(((10.0, 2.0), (20.0, 4.0)))]
    row = study.headline({"assistance": {"subjects": subjects}})
    se = math.sqrt((2.0 / 1.959963984540054) ** 2 + (4.0 / 1.959963984540054) ** 2) / 2
    assert row["time_reduction_pct"] == 15.0
    assert row["time_reduction_pct_ci_hi"] - 15.0 == pytest.approx(1.959963984540054 * se)
    assert math.isnan(row["oracle_path_error_reduction_pct_ci_lo"])  # the summary has no interval for it


def _wait_for_parts(out, n, timeout=120):
    parts = out.with_name(out.name + ".parts")
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        if parts.is_dir() and len(list(parts.glob("*.parquet"))) >= n:
            return
        time.sleep(0.05)
    raise AssertionError("no run finished")


def _in_thread(fn):
    box = {}

    def target():
        with warnings.catch_warnings(record=True) as w:
            warnings.simplefilter("always")
            box["df"] = fn()
            box["warnings"] = [str(x.message) for x in w]

    t = threading.Thread(target=target)
    t.start()
    return t, box


def test_restart_mid_study_then_rerun_loses_no_row(client, tmp_path):
    out = tmp_path / "r.parquet"
    grid = {"seeds": [10, 11, 12, 13], "quick": True}
    t, box = _in_thread(lambda: study.run(grid, client=client, out=out, progress=False, figures=False))
    _wait_for_parts(out, 1)
    client.restart()
    t.join(120)
    first = box["df"]
    assert 1 <= len(first) < 4 and (first["status"] == "ok").all()
    assert any("did not finish" in w for w in box["warnings"])
    assert len(pd.read_parquet(out)) == len(first)
    df = study.run(grid, client=client, out=out, progress=False, figures=False)
    assert list(df["seed"]) == [10, 11, 12, 13] and (df["status"] == "ok").all()
    kept = df.set_index("key").loc[first["key"], "wall_s"]
    assert list(kept) == list(first["wall_s"])  # the finished rows were not re-run


def test_killed_worker_loses_no_row(client, tmp_path):
    out = tmp_path / "r.parquet"
    grid = {"seeds": [20, 21, 22], "quick": True}
    pids = client.run(os.getpid)
    t, box = _in_thread(lambda: study.run(grid, client=client, out=out, progress=False, figures=False))
    time.sleep(1.0)  # both workers are mid-run
    os.kill(next(iter(pids.values())), signal.SIGKILL)
    t.join(180)
    df = box["df"]
    if len(df) < 3:  # a task that died with its worker twice can be cancelled; the re-run finishes it
        df = study.run(grid, client=client, out=out, progress=False, figures=False)
    assert list(df["seed"]) == [20, 21, 22] and (df["status"] == "ok").all()
    assert set(client.run(os.getpid).values()) != set(pids.values())  # the nanny replaced the killed worker


def test_replay_many_and_eval_many_equal_serial(client, tmp_path):
    paths = []
    for i in range(2):
        p = tmp_path / f"trial{i}.mcap"
        ia.run_trial(ia.default_scene(), i, "off", seed=2 + i, record=str(p))
        paths.append(str(p))
    df = study.replay_many(paths + [str(tmp_path / "none.mcap")], client=client, progress=False,
                           out=tmp_path / "replay.parquet")
    assert list(df["status"]) == ["ok", "ok", "error"]
    for p, s in zip(paths, df["summary_json"][:2]):
        assert json.loads(s) == json.loads(study.dumps(mcap.replay(p)))
    assert len(pd.read_parquet(tmp_path / "replay.parquet")) == 3

    from test_eval import simulated_recordings

    recs, labels, scene = simulated_recordings(tmp_path, 2)
    sets = [[str(r)] for r in recs] + [[str(r) for r in recs]]
    scored = study.eval_many(sets, client=client, progress=False, labels=labels, scene=scene)
    assert (scored["status"] == "ok").all()
    for s, row in zip(sets, scored["summary_json"]):
        assert json.loads(row) == ev.evaluate(s, labels=labels, scene=scene)


def test_module_cli_exit_codes(tmp_path):

    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"seeds": [1], "stiffness": [1.0]}))
    r = subprocess.run([sys.executable, "-m", "intent_assist.study", str(bad), "--out", str(tmp_path / "o.parquet")],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and "unknown grid axis" in r.stderr
    grid = tmp_path / "grid.json"
    grid.write_text(json.dumps({"seeds": [1], "scenes": ["missing.json"], "quick": True}))
    out = tmp_path / "o.parquet"
    r = subprocess.run([sys.executable, "-m", "intent_assist.study", str(grid), "--out", str(out), "--workers", "1"],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 1, r.stderr
    assert "0 of 1 runs ok" in r.stdout and "missing.json" in r.stdout and "dask dashboard: http://127.0.0.1:" in r.stderr
    table = pd.read_parquet(out)
    assert table["status"].tolist() == ["error"]
    assert table["rayon_threads"].tolist() == [str(os.cpu_count())]  # one worker: all the cores for its rayon pool


def test_intent_study_launches_the_module_and_passes_its_exit_code(tmp_path):
    binary = os.environ.get("INTENT_BIN")
    if not binary:
        pytest.skip("INTENT_BIN is not set to the built `intent` binary (scripts/test-all.sh sets it)")
    env = dict(os.environ, INTENT_PYTHON=sys.executable)
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"seeds": [1], "stiffness": [1.0]}))
    r = subprocess.run([binary, "study", str(bad), "--out", str(tmp_path / "o.parquet")], env=env,
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and "unknown grid axis" in r.stderr
    grid = tmp_path / "grid.json"
    grid.write_text(json.dumps({"seeds": [3], "quick": True}))
    out = tmp_path / "r.parquet"
    r = subprocess.run([binary, "study", str(grid), "--out", str(out), "--workers", "1", "--no-figures"], env=env,
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert "1 of 1 runs ok" in r.stdout and "dask dashboard: http://127.0.0.1:" in r.stderr
    (row,) = pd.read_parquet(out).to_dict("records")
    assert row["status"] == "ok" and json.loads(row["summary_json"]) == serial(3)
