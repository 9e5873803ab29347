"""An input whose name the file system cannot hold (too long, a link loop) is that input's
error alone: one line naming it, exit 1, on every command that reads a file."""

from __future__ import annotations

import os

import pytest

from _cli import run

COMMANDS = {
    "inspect": [],
    "apply": ["--E", "0.05", "--phi-deg", "90"],
    "estimate-offset": ["--arm-length-cm", "40"],
    "compare": [],
    "diagnose": [],
    "report": ["--E", "0.05", "--phi-deg", "90", "--out", "{tmp}/reports"],
}


def _too_long(tmp_path):
    return tmp_path / ("x" * 300 + ".csv")


def _loop(tmp_path):
    a, b = tmp_path / "a.csv", tmp_path / "b.csv"
    os.symlink(b, a)
    os.symlink(a, b)
    return a


@pytest.mark.parametrize("make", [_too_long, _loop], ids=["name too long", "link loop"])
@pytest.mark.parametrize("command", sorted(COMMANDS))
def test_an_unreadable_input_name_is_one_line(command, make, tmp_path, capsys):
    path = make(tmp_path)
    args = [a.replace("{tmp}", str(tmp_path)) for a in COMMANDS[command]]
    code, out, err = run([command, path, *args], capsys)
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert code == 1, err
    assert len(lines) == 1 and lines[0].startswith("error: "), err
    assert "Errno" not in err and "OSError" not in err and "Traceback" not in err
    assert path.name[:40] in err
    assert not (tmp_path / "reports").exists() or not any((tmp_path / "reports").iterdir())
