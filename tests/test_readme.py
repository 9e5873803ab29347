"""The Python examples of the README and of docs/api.md run, and print what they say they print."""

import os
import re

import numpy as np
import pytest


def _run(root, block: str, name: str) -> dict:
    here = os.getcwd()
    os.chdir(root)
    try:
        env: dict = {}
        exec(compile(block, name, "exec"), env)
    finally:
        os.chdir(here)
    return env


def test_readme_python_example_runs(root):
    text = (root / "README.md").read_text(encoding="utf-8")
    block = re.search(r"## Python API\s+```python\n(.*?)```", text, re.S).group(1)
    env = _run(root, block, "README.md")
    # the values the README shows in its comment, checked against V = 1/(1 ∓ E) and 1/(1 + E²)
    reading = env["model"].forward(env["kin"], 100.0)
    assert np.allclose(reading, [90.91, 99.01, 111.11], atol=0.01)
    assert "90.9, 99.0, 111.1" in block
    assert env["session"].sampling_rate_hz == pytest.approx(100.0)


def test_api_page_python_example_runs(root):
    text = (root / "docs" / "api.md").read_text(encoding="utf-8")
    block = re.search(r"## A first example\s+```python\n(.*?)```", text, re.S).group(1)
    env = _run(root, block, "docs/api.md")
    # the values the page shows in its comments (the first part, before `model` is reused)
    first = _run(root, block.split("# A virtual")[0], "docs/api.md")
    assert np.allclose(first["reading"], [90.91, 93.82, 99.14], atol=0.01)
    assert np.allclose(first["model"].inverse(first["kin"], first["reading"]), 100.0)
    reps = env["result"].reps
    assert len(reps) == 6 and np.all(np.abs(reps["peak_torque_nm"] - 150) < 2.5)
