"""The Python rows of docs/errors.md: one test per row (py-1 ... py-14), each
checking the row's bad inputs, the exception class and the message. Parts a
row shares with another test are checked there (named in the row's Test
column) and not repeated here; the property tests in test_properties.py
cover "any float or integer array either works or raises InputError"."""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pytest

import intent_assist as ia
from intent_assist import mcap

ROOT = Path(__file__).resolve().parents[2]
BUILTIN_MODEL = ROOT / "crates/intent-system/data/builtin_model.json"
SCENE_MM = ROOT / "fuzz/seeds/scene/paper_mm.json"


def _shared_mcap() -> Path:
    """The shared MCAP samples, looked up as tests/log.rs does."""
    candidates = []
    if os.environ.get("INTENT_SHARED_DATA"):
        candidates.append(Path(os.environ["INTENT_SHARED_DATA"]))
    candidates += [
        ROOT.parent / "shared/data/mcap",
        ROOT.parent.parent / "shared/data/mcap",
        Path("/work/shared/data/mcap"),
    ]
    return next((d for d in candidates if (d / "SOURCES.md").is_file()), candidates[0])


SHARED_MCAP = _shared_mcap()
WINDOW = np.zeros((72, 2))  # 8 PSD frames of 16 samples, hop 8


def raises_input(match):
    """An InputError, which is also a ValueError and an IntentError, never an OSError."""
    return pytest.raises(ia.InputError, match=match)


def raises_file(match):
    """An IntentFileError, which is also an OSError and an IntentError, never a ValueError."""
    return pytest.raises(ia.IntentFileError, match=match)


def assert_only(directory: Path, names):
    """Nothing partial or temporary was left in `directory`."""
    assert sorted(os.listdir(directory)) == sorted(names)


@pytest.fixture(scope="module")
def model():
    return ia.IntentModel(BUILTIN_MODEL.read_text())


@pytest.fixture(scope="module")
def trial_log(tmp_path_factory):
    path = tmp_path_factory.mktemp("log") / "t.mcap"
    ia.run_trial(record=str(path), record_steps=False)
    return path


def test_exception_classes_are_disjoint_where_the_table_says():
    assert issubclass(ia.InputError, ValueError) and not issubclass(ia.InputError, OSError)
    assert issubclass(ia.IntentFileError, OSError) and not issubclass(ia.IntentFileError, ValueError)


def test_py_1_psd_nan_inf_dtype_shape_framing_and_short_signals():
    with raises_input(r"NaN or infinite value at index \(1,\)"):
        ia.psd_frames([0.0, np.inf] * 10)
    with raises_input("must hold real numbers, got dtype object"):
        ia.psd_frames(np.array([object()] * 20))
    with raises_input(r"`x` must have shape \(n_samples,\), got \(4, 16\)"):
        ia.psd_frames(np.zeros((4, 16)))
    with raises_input("frame length 12 is not supported"):
        ia.PsdFramer(k=12)
    # Empty or shorter than a frame: no frame, not an error.
    assert ia.psd_frames([]).shape == ia.psd_frames(np.zeros(15)).shape == (0, 9)
    framer = ia.PsdFramer()
    framer.push_many(np.ones(5))
    with raises_input("`sample` must be finite"):
        framer.push(float("inf"))
    # A scalar argument of the wrong Python type: pyo3's TypeError.
    with pytest.raises(TypeError):
        framer.push("x")  # type: ignore[arg-type]
    assert framer.buffered == 5


def test_py_2_codebook_nan_empty_shape_and_too_few_vectors():
    x = np.random.default_rng(0).normal(size=(100, 9)).astype(np.float32)
    with raises_input(r"`codewords` holds a NaN or infinite value at index \(0, 0\)"):
        ia.Codebook(np.array([[np.nan] * 9]))
    with raises_input(r"`codewords` must have shape \(size, dim\), got \(9,\)"):
        ia.Codebook(np.zeros(9))
    with raises_input("0 training vectors cannot train 4 codewords"):
        ia.Codebook.train(x[:0], 4)
    book = ia.Codebook.train(x, 4)
    with raises_input(r"`vectors` holds a NaN or infinite value at index \(0, 0\)"):
        book.encode(np.full((2, 9), np.nan))
    # No vectors to encode is not an error; integer vectors are real numbers.
    assert book.encode(x[:0]).shape == (0,)
    assert book.encode(np.zeros((2, 9), dtype=int)).shape == (2,)


def test_py_3_hmm_parameters_non_stochastic_nan_shape_and_sizes():
    with raises_input(r"`emissionprob\[0\]` has a negative probability at row 0, column 1"):
        ia.MultiStreamHmm.from_params([1.0, 0.0], np.eye(2), [[[1.5, -0.5], [0.5, 0.5]]])
    with raises_input(r"`startprob` row 0 sums to 1.1, not 1 \(tolerance 0.000001\)"):
        ia.MultiStreamHmm.from_params([0.5, 0.6], np.eye(2), [np.full((2, 2), 0.5)])
    with raises_input(r"`n_symbols\[s\]` must be at least 1"):
        ia.MultiStreamHmm(3, [4, 0])
    with raises_input("`n_states` must be at least 1"):
        ia.MultiStreamHmm(0, 4)
    with pytest.raises(TypeError):
        ia.MultiStreamHmm("3", 4)  # type: ignore[arg-type]


def test_py_4_hmm_sequences_out_of_range_dtype_empty_and_impossible():
    model = ia.MultiStreamHmm(3, [4, 5])
    with raises_input(r"`seq` holds symbol 4 at step 1, stream 0, outside 0..4"):
        model.score(np.array([[0, 0], [4, 0]]))
    with raises_input(r"`seq` must have shape \(T, 2\), got \(3, 3\)"):
        model.viterbi(np.zeros((3, 3), dtype=int))
    for call in (model.viterbi, model.posteriors):
        with raises_input(r"`seq` is empty \(a sequence needs at least one step\)"):
            call(np.zeros((0, 2), dtype=int))
    with raises_input(r"`sequences\[0\]` is empty"):
        model.fit([np.zeros((0, 2), dtype=int)])
    # Impossible under the model: scores are -inf (not an error); posteriors
    # have no meaning and raise.
    impossible = ia.MultiStreamHmm.from_params([1.0, 0.0], [[0.5, 0.5], [0.0, 1.0]], [[[1.0, 0.0], [0.0, 1.0]]])
    assert impossible.score([1]) == -np.inf
    assert impossible.viterbi([1])[0] == -np.inf
    with raises_input("has probability zero under the model"):
        impossible.posteriors([1, 1])


def test_py_5_model_text_and_files_wrong_version_and_unwritable_output(model, tmp_path):
    with raises_input(r'not an intent model file \(no "format": "intent-model"\)'):
        ia.IntentModel("{}")
    v3 = json.loads(BUILTIN_MODEL.read_text())
    v3["version"] = 3
    with raises_input(r"model file version 3 is not supported \(this build reads versions 1 to 2\)"):
        ia.IntentModel(json.dumps(v3))
    path = tmp_path / "v3.json"
    path.write_text(json.dumps(v3))
    with raises_file(r"v3\.json: version: model file version 3 is not supported"):
        ia.IntentModel.load(str(path))
    bad = json.loads(BUILTIN_MODEL.read_text())
    bad["hmms"][0]["transition"][0] = 5.0
    with raises_input(r"hmms\[0\]\.transition row 0: the probabilities sum to 5\.5\d*, not 1"):
        ia.IntentModel(json.dumps(bad))
    # Unwritable output: its folder is a file, or it is a folder; nothing is left.
    (tmp_path / "file").write_text("x")
    with raises_file(r"file/m\.json: Not a directory"):
        model.save(str(tmp_path / "file" / "m.json"))
    (tmp_path / "folder").mkdir()
    with raises_file("folder: Is a directory"):
        model.save(str(tmp_path / "folder"))
    assert_only(tmp_path, ["file", "folder", "v3.json"])
    assert_only(tmp_path / "folder", [])


def test_py_6_classifier_not_fitted_unknown_parameter_and_short_windows(model):
    with raises_input("not fitted yet"):
        ia.IntentClassifier().predict([WINDOW])
    with raises_input("unknown parameter 'bogus' for IntentClassifier"):
        ia.IntentClassifier().set_params(bogus=1)
    with pytest.raises(TypeError):
        ia.IntentClassifier(bogus=1)  # type: ignore[call-arg]
    with raises_input("window 0 has 5 samples, shorter than one frame of 16"):
        ia.IntentClassifier().fit([np.zeros((5, 2))] * 4, list(ia.INTENTS))
    with raises_input("window 0 is shorter than one frame"):
        model.classify([np.zeros((5, 2))])
    with raises_input("`classes` is empty"):
        ia.IntentClassifier().fit([], [])


def test_py_7_recognizer_and_velocity_components_nan_and_shape(model):
    rec = ia.Recognizer(model)
    rec.push([0.01, 0.0], [1.0, 0.0])
    with raises_input(r"`velocity` must have shape \(2,\), got \(3,\)"):
        rec.push([0.0, 0.0, 0.0], [1.0, 0.0])
    with raises_input(r"`references` must have shape \(3, 2\) like velocities, got \(2, 2\)"):
        rec.push_many(np.zeros((3, 2)), np.zeros((2, 2)))
    assert rec.samples == 1
    with raises_input(r"`velocities` holds a NaN or infinite value at index \(0, 0\)"):
        ia.velocity_components(np.array([[np.nan, 0.0]]), np.array([[1.0, 0.0]]))
    with raises_input(r"`references` must have shape \(2, 2\) like velocities"):
        ia.velocity_components(np.zeros((2, 2)), np.zeros((3, 2)))


def test_py_8_law_functions_infinite_radius_short_path_and_nan():
    p = np.zeros((3, 2))
    with raises_input("`field radius` holds a NaN or infinite value"):
        ia.repulsive_field(p, [0.0, 0.0], np.inf)
    with raises_input("`path` has 1 elements, needs at least 2"):
        ia.path_fixture_force(p, [[0.0, 0.0]])
    with raises_input(r"`velocities` holds a NaN or infinite value at index \(0, 0\)"):
        ia.damping_force(np.full((1, 2), np.nan), 1.0)


def test_py_9_arbiter_bad_settings_raise_but_bad_state_gives_zero_force_and_a_fault():
    with raises_input("`force limit` holds a NaN or infinite value"):
        ia.Arbiter(force_limit=np.nan)
    arbiter = ia.Arbiter()
    path = [[0.0, 0.0], [0.1, 0.0]]
    with raises_input(r"`intent` holds 7, not an intent index \(0..3, or -1 for none\)"):
        arbiter.update(7, [0.0, 0.0], [0.0, 0.0], 0.001, path=path)
    for position, dt, fault in (([np.nan, 0.0], 0.001, "`position` holds a NaN"), ([0.0, 0.0], 0.0, "`dt` is out of")):
        out = arbiter.update("following", position, [0.0, 0.0], dt, path=path)
        assert np.all(out["force"] == 0.0) and out["fault"].startswith(fault), out


def test_py_10_scene_files_name_the_file_and_field(tmp_path):
    good = SCENE_MM.read_text()
    cases = {
        "negative.json": (good.replace('"radius": 15', '"radius": -15'), r"obstacles\[0\]\.radius must be > 0 \(got -15\)"),
        "unknown.json": (good.replace('"home_dwell"', '"colour": 1, "home_dwell"'), "colour: unknown field `colour`"),
        "units.json": (good.replace('"mm"', '"inch"'), "units: unknown variant `inch`"),
    }
    for name, (text, match) in cases.items():
        (tmp_path / name).write_text(text)
        with raises_file(f"{name}: .*{match}"):
            ia.Scene.from_file(str(tmp_path / name))
    with raises_file("cannot read scene file .*: Is a directory"):
        ia.Scene.from_file(str(tmp_path))
    with raises_input(r"obstacles\[0\]\.radius must be > 0"):
        ia.Scene.from_json(cases["negative.json"][0])
    with raises_input('`units` must be "m" or "mm", got "inch"'):
        ia.default_scene().to_json("inch")  # type: ignore[arg-type]


def test_py_11_run_trial_bad_settings_and_unwritable_record(tmp_path):
    with raises_input('unknown subject "bob"; see subjects()'):
        ia.run_trial(subject="bob")
    with raises_input(r"time_cap must be > 0 \(got NaN\)"):
        ia.run_trial(time_cap=float("nan"), record_steps=False)
    slow = json.loads(BUILTIN_MODEL.read_text())
    slow["recognizer"]["sample_rate_hz"] = 50.0
    with raises_input("the model's `sample_rate` is 50 Hz; the simulator samples at 100 Hz"):
        ia.run_trial(model=ia.IntentModel(json.dumps(slow)))
    two = ia.IntentModel.train([WINDOW, WINDOW + 0.01], [0, 1], ["following", "aligning"], codebook_size=2, n_iter=1)
    with raises_input("`record`: the model has 2 classes; a trial log records 4"):
        ia.run_trial(model=two, record=str(tmp_path / "two.mcap"))
    assert ia.run_trial(model=two, assist="on", record_steps=False)["posteriors"].shape[1] == 2
    with pytest.raises(TypeError):
        ia.run_trial(scene="paper")  # type: ignore[arg-type]
    # A negative seed: pyo3's conversion to an unsigned integer.
    with pytest.raises(OverflowError):
        ia.run_trial(seed=-1)
    (tmp_path / "file").write_text("x")
    (tmp_path / "folder").mkdir()
    for record, reason in ((tmp_path / "file" / "t.mcap", "Not a directory"), (tmp_path / "folder", "Is a directory")):
        with raises_file(reason) as error:
            ia.run_trial(record=str(record), record_steps=False)
        assert str(error.value).count(str(record)) == 1, error.value  # named once
    assert_only(tmp_path, ["file", "folder"])
    assert_only(tmp_path / "folder", [])


def test_py_12_run_experiment_bad_subjects_and_scene_options():
    for subjects, match in (
        ([], "`subjects` must name at least one subject"),
        ([9], r"`subject` 9 is not an index 0..3"),
        (["bob"], 'unknown subject "bob"'),
        ([0, "subject 1"], '`subjects` names "subject 1" twice'),
        ("subject 1", "`subjects` must be a list .* not a string"),
        (3, "`subjects` must be a list of subject indices"),
    ):
        with raises_input(match):
            ia.sim.run_experiment(quick=True, subjects=subjects)  # type: ignore[arg-type]
    with pytest.raises(TypeError):
        ia.sim.run_experiment(0)  # type: ignore[misc]
    with pytest.raises(OverflowError):
        ia.sim.run_experiment(seed=-1, quick=True)
    with raises_input("experiment: experiment config: give a scene or a random scene seed, not both"):
        ia.sim.run_experiment(quick=True, scene=ia.default_scene(), random_scene=3)
    # Deploy overrides: refused before anything runs, naming the field (and, when there is none, the fields there are).
    for deploy, match in (
        ({"assistance.fixture_stifness": 300}, r"no setting `assistance.fixture_stifness`; assistance has: .*fixture_stiffness"),
        ({"assistance": {"force_limit": 0}}, r"assistance.force_limit = 0 must be finite and > 0"),
        ({"train.codebook_size": 1.5}, r"train.codebook_size: invalid type: floating point"),
        ({"assistance.damping": float("nan")}, "`deploy` must be JSON-able"),
        ('{"assistance": ', "`deploy` is not JSON"),
        (3, "`deploy` must be a dict of deploy settings"),
    ):
        with raises_input(match):
            ia.sim.run_experiment(quick=True, deploy=deploy)  # type: ignore[arg-type]
        with raises_input(match):
            ia.sim.deploy_settings(deploy)  # type: ignore[arg-type]
    # On recordings, the settings that shape simulated samples only are
    # refused (they would be reported without taking effect), before any file is read.
    from intent_assist import eval as ev
    for deploy, match in (
        ({"reference": "heading"}, r"`deploy` sets `reference`.*pass reference="),
        ({"sample_velocity": "positions"}, r"`deploy` sets `sample_velocity`.*differentiated"),
    ):
        with raises_input(match):
            ev.cross_validate(["no-such.csv"], group_by=r"(s\d+)-", deploy=deploy)
        with raises_input(match):
            ev.adaptation_gain(["no-such.csv"], group_by=r"(s\d+)-", deploy=deploy)
    # No obstacle: avoiding cannot occur, so it is left out and never decided.
    scene = json.loads(ia.default_scene().to_json())
    scene["obstacles"] = []
    s = ia.sim.run_experiment(quick=True, subjects=[0], scene=ia.Scene.from_json(json.dumps(scene)))
    assert s["data"]["classes_occur"] == [True, True, False, True]
    assert all(row[2] == 0 for row in s["online"]["confusion"])


def test_py_13_inspect_empty_missing_and_truncated_files(trial_log, tmp_path):
    (tmp_path / "empty.mcap").write_bytes(b"")
    with raises_file(r"empty\.mcap: not an MCAP file \(the file is empty\)"):
        mcap.inspect(str(tmp_path / "empty.mcap"))
    with raises_file(r"absent\.mcap: No such file"):
        mcap.inspect(str(tmp_path / "absent.mcap"))
    data = trial_log.read_bytes()
    (tmp_path / "cut.mcap").write_bytes(data[: len(data) // 2])
    info = mcap.inspect(str(tmp_path / "cut.mcap"))  # described up to the fault
    assert info["truncated"] and info["damaged"] and info["faults"][0].startswith("truncated after")


def test_py_14_replay_damaged_foreign_ambiguous_and_bad_options(trial_log, tmp_path):
    (tmp_path / "notes.mcap").write_text("hello")
    with raises_file(r"notes\.mcap: not an MCAP file"):
        mcap.replay(str(tmp_path / "notes.mcap"))
    data = trial_log.read_bytes()
    (tmp_path / "cut.mcap").write_bytes(data[: len(data) // 2])
    out = mcap.replay(str(tmp_path / "cut.mcap"))  # replayed up to the fault
    assert out["truncated"] and out["samples"] > 0 and out["warnings"][0].startswith("truncated after")
    with raises_input("no topic `/nope`; the log has: /intent/scene"):
        mcap.replay(str(trial_log), topic="/nope")
    for option, match in (
        (dict(max_gap=-1.0), "maximum gap -1 s must be positive"),
        (dict(heading_window=float("nan")), "heading window NaN s must be positive"),
        (dict(units="inch"), '`units` must be "m" or "mm", got "inch"'),
    ):
        with raises_input(match):
            mcap.replay(str(trial_log), **option)  # type: ignore[arg-type]
    # Wrong units are not detectable: the log replays.
    assert mcap.replay(str(trial_log), units="mm")["samples"] > 0
    if not SHARED_MCAP.is_dir():
        pytest.skip("the shared MCAP samples are not on this machine")
    with raises_input(r"several topics could be replayed: .*choose one by name"):
        mcap.replay(str(SHARED_MCAP / "synthetic/synthetic_device_ros2_lz4.mcap"))
    with raises_file("no channel with a supported message type"):
        mcap.replay(str(SHARED_MCAP / "rosbag2/talker/talker.mcap"))
    with raises_input("the scene reference needs a scene"):
        mcap.replay(str(SHARED_MCAP / "replay_testing/cmd_vel_only.mcap"), reference="scene")
