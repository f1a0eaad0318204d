"""The README's Python example runs as printed (it is the first thing a user copies)."""

import pathlib
import re

import pytest

README = pathlib.Path(__file__).resolve().parents[3] / "README.md"


@pytest.mark.skipif(not README.exists(), reason="README.md is not beside this checkout")
def test_readme_python_example_runs(capsys):
    blocks = re.findall(r"```python\n(.*?)```", README.read_text(encoding="utf-8"), flags=re.S)
    example = next(b for b in blocks if "import planecal as pc" in b or "planecal as pc" in b)
    scope: dict = {}
    exec(compile(example, str(README), "exec"), scope)
    assert scope["cal"].is_calibration
    assert scope["rows"].shape == (10, scope["nominal"].n_params)
    assert "identifiable" in capsys.readouterr().out
