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


_NUMBER = re.compile(r"[-−]?\d+(?:\.\d+)?(?:e[-+]?\d+)?")


def _same_line(expected: str, actual: str) -> bool:
    """The same words, and numbers within 5 % (or 0.02) of the pasted ones."""
    if _NUMBER.sub("#", expected) != _NUMBER.sub("#", actual):
        return False
    for e, a in zip(_NUMBER.findall(expected), _NUMBER.findall(actual)):
        e, a = float(e.replace("−", "-")), float(a.replace("−", "-"))
        if abs(e - a) > max(0.05 * abs(e), 0.02):
            return False
    return True


def _shell_blocks(text: str):
    """(argv, pasted output lines) of each ``$ isocorrect …`` block."""
    import shlex

    for block in re.findall(r"```\n(\$ isocorrect .*?)```", text, re.S):
        lines = block.splitlines()
        cmd = lines.pop(0)[2:]
        while cmd.endswith("\\"):
            cmd = cmd[:-1] + lines.pop(0)
        yield shlex.split(cmd)[1:], [ln for ln in lines if ln.strip()]


@pytest.mark.slow
def test_tutorial_two_effect_example_runs_and_prints_what_it_shows(root, tmp_path, capsys,
                                                                  monkeypatch):
    """Tutorial §6: the simulate and diagnose commands run, and print the pasted output
    (every line, in any order, numbers within 5 %)."""
    from _cli import run

    text = (root / "docs" / "tutorial.md").read_text(encoding="utf-8")
    section = text.split("## 6. Two effects at once")[1].split("\n## ")[0]
    blocks = list(_shell_blocks(section))
    assert [b[0][0] for b in blocks] == ["simulate", "diagnose"]
    monkeypatch.chdir(tmp_path)
    for argv, pasted in blocks:
        code, out, err = run(argv, capsys)
        assert code == 0, err
        actual = (out + err).splitlines()
        unused = list(actual)
        for line in pasted:
            hit = next((a for a in unused if _same_line(line, a)), None)
            assert hit is not None, f"{argv[0]}: not printed: {line!r}"
            unused.remove(hit)
    assert "explained: friction + strap" in section


def test_api_page_folder_example_runs(root, capsys):
    """The folder example corrects every bundled sample, then skips them all as current."""
    text = (root / "docs" / "api.md").read_text(encoding="utf-8")
    block = re.search(r"## A folder, as `apply` does it\s+```python\n(.*?)```", text, re.S).group(1)
    env = _run(root, block, "docs/api.md")
    first, again = env["outcomes"], env["again"]
    samples = sorted(p.name for p in (root / "sample_data").glob("*.csv"))
    assert {o.label for o in first if o.status == "ok"} >= set(samples) - {"README.md"}
    assert [o.status for o in first if o.label == "knee_60dps.csv"] == ["ok"]
    assert all(o.status == "skipped" for o in again if o.label in samples)
    printed = capsys.readouterr().out
    assert "knee_60dps.csv ok" in printed
