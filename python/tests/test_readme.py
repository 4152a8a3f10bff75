"""The README's Python example runs as written."""

import re
from pathlib import Path

README = Path(__file__).resolve().parents[2] / "README.md"


def test_the_readme_python_example_runs():
    blocks = re.findall(r"```python\n(.*?)```", README.read_text(encoding="utf-8"), re.S)
    assert len(blocks) == 1, "one Python example in the README"
    scope: dict = {}
    exec(compile(blocks[0], str(README), "exec"), scope)
    # What the example computes is what it says it is.
    assert scope["P"].shape[1] == 9 and str(scope["P"].dtype) == "float32"
    assert scope["symbols"].dtype.name == "uint16"
    assert 0.0 <= scope["summary"]["recognition"]["32"]["train_50"]["accuracy"] <= 1.0
