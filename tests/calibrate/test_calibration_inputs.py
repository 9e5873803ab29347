"""A calibration file or a photo that is a FIFO, a socket or a folder is refused before it is
opened (nothing blocks): one line naming it, exit 1, no output."""

from __future__ import annotations

import os
import socket

import pytest

from _cli import run

SAMPLE = "sample_data/knee_60dps.csv"


def _fifo(tmp_path):
    p = tmp_path / "node.toml"
    os.mkfifo(p)
    return p


def _socket(tmp_path):
    p = tmp_path / "node.toml"
    s = socket.socket(socket.AF_UNIX)
    s.bind(str(p))
    return p


def _folder(tmp_path):
    p = tmp_path / "node.toml"
    p.mkdir()
    return p


NODES = [_fifo, _socket, _folder]


@pytest.mark.parametrize("make", NODES, ids=["fifo", "socket", "folder"])
@pytest.mark.parametrize("command", ["apply", "report"])
def test_a_calibration_that_is_no_regular_file_is_refused(command, make, tmp_path, capsys, root):
    node = make(tmp_path)
    out = tmp_path / "out"
    code, _, err = run([command, root / SAMPLE, "--calibration", node, "--out", f"{out}/"],
                       capsys)
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert code == 1 and len(lines) == 1 and str(node) in lines[0], err
    assert not out.exists() or not any(out.iterdir())


@pytest.mark.parametrize("make", NODES, ids=["fifo", "socket", "folder"])
def test_a_photo_that_is_no_regular_file_is_refused(make, tmp_path, capsys):
    node = make(tmp_path)
    out = tmp_path / "page"
    code, _, err = run(["calibrate-photo", node, "--arm-length-cm", "40", "--out", out], capsys)
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert code == 1 and len(lines) == 1 and str(node) in lines[0], err
    assert not out.exists() or not any(out.iterdir())
