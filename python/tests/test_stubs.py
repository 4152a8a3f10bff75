"""The hand-written stubs match the extension module (mypy.stubtest) and
every public item has a docstring, at run time and in the stubs."""

from __future__ import annotations

import ast
import inspect
import os
import subprocess
import sys
from pathlib import Path

import pytest

import intent_assist as ia
from intent_assist import _intent

STUB = Path(_intent.__file__).with_name("_intent.pyi")


def test_stubtest_passes(tmp_path):
    pytest.importorskip("mypy")
    env = dict(os.environ, MYPY_CACHE_DIR=str(tmp_path / "mypy-cache"))
    result = subprocess.run(
        [sys.executable, "-m", "mypy.stubtest", "intent_assist"],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
    )
    assert result.returncode == 0, result.stdout + result.stderr


def test_package_exports_and_typing_marker():
    # as intent_assist.mcap.*, intent_assist.live.LiveSession, intent_assist.io / .eval,
    # intent_assist.operator_fit.TRAINING_SUBJECTS
    native = set(_intent.__all__) - {
        "mcap_inspect", "mcap_replay", "LiveSession", "recordings_read_csv", "recordings_evaluate",
        "recordings_adapt", "recordings_adaptation_gain", "DEFAULT_PRIOR_WEIGHT", "HAS_LIVE",
        "POPULATION_TRAINING_SUBJECTS",
    }
    assert set(ia.__all__) == native | {"IntentClassifier", "mcap", "sim"}
    assert ia.mcap.replay is _intent.mcap_replay and ia.sim.run_trial is _intent.run_trial
    assert ia.__version__ == _intent.__version__ and ia.__version__.count(".") == 2
    assert STUB.is_file() and STUB.with_name("py.typed").is_file()


def public_members(obj):
    for name, member in inspect.getmembers(obj):
        if not name.startswith("_"):
            yield name, member


def test_runtime_docstrings_present():
    assert ia.__doc__ and _intent.__doc__
    for name in ia.__all__:
        item = getattr(ia, name)
        if callable(item):
            assert (item.__doc__ or "").strip(), name
        if inspect.isclass(item) and not issubclass(item, BaseException):
            for member_name, member in public_members(item):
                assert (getattr(member, "__doc__", "") or "").strip(), f"{name}.{member_name}"


def test_stub_docstrings_present():
    tree = ast.parse(STUB.read_text(encoding="utf-8"))
    assert ast.get_docstring(tree)
    missing = []

    def visit(node, prefix=""):
        for child in node.body:
            if isinstance(child, (ast.FunctionDef, ast.ClassDef)):
                name = prefix + child.name
                if not child.name.startswith("_") or child.name in ("__new__", "__len__"):
                    if not ast.get_docstring(child):
                        missing.append(name)
                if isinstance(child, ast.ClassDef):
                    visit(child, name + ".")

    visit(tree)
    assert not missing, missing


def test_exception_tree():
    assert issubclass(ia.InputError, ia.IntentError) and issubclass(ia.InputError, ValueError)
    assert issubclass(ia.IntentFileError, ia.IntentError) and issubclass(ia.IntentFileError, OSError)
    assert not issubclass(ia.IntentError, (ValueError, OSError))
    assert ia.InputError.__module__ == "intent_assist"
    with pytest.raises(ia.IntentError):
        ia.psd_frames([float("nan")] * 16)
