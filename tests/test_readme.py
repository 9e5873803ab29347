"""The README's Python example runs, and prints what the README says it prints."""

import os
import re

import numpy as np


def test_readme_python_example_runs(root):
    text = (root / "README.md").read_text(encoding="utf-8")
    block = re.search(r"## Python API\s+```python\n(.*?)```", text, re.S).group(1)
    here = os.getcwd()
    os.chdir(root)
    try:
        env: dict = {}
        exec(compile(block, "README.md", "exec"), env)
    finally:
        os.chdir(here)
    # the values the README shows in its comments (the first part, before `model` is reused)
    first: dict = {}
    exec(compile(block.split("# A virtual")[0], "README.md", "exec"), first)
    assert np.allclose(first["reading"], [90.91, 93.82, 99.14], atol=0.01)
    assert np.allclose(first["model"].inverse(first["kin"], first["reading"]), 100.0)
    reps = env["result"].reps
    assert len(reps) == 6 and np.all(np.abs(reps["peak_torque_nm"] - 150) < 2.5)
