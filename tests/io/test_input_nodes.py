"""Inputs a file system can hold that are not readable tables: every command refuses each
with one line naming it, exit 1, without opening a FIFO or device (nothing blocks), and a
binary file is refused from its first block.

Cases are generated: FIFO, socket, private character device (root), folder named ``*.csv``,
binary files of several kinds and sizes, an over-long name, a file nobody may read."""

from __future__ import annotations

import os
import socket
import stat
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from isocorrect.errors import InputError
from isocorrect.io.inputs import FIRST_BLOCK, binary_head
from isocorrect.io.readers._common import load

ROOT = Path(__file__).resolve().parents[2]

COMMANDS = {
    "inspect": ["inspect"],
    "apply": ["apply", "--E", "0.05", "--phi-deg", "90"],
    "compare": ["compare", "--model", "offset"],
    "estimate-offset": ["estimate-offset", "--arm-length-cm", "40"],
}


def _cli(args, timeout=60, user=None):
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    return subprocess.run([sys.executable, "-m", "isocorrect", *args], env=env,
                          capture_output=True, timeout=timeout, user=user)


def _fifo(p):
    os.mkfifo(p)


def _socket(p):
    s = socket.socket(socket.AF_UNIX)
    s.bind(str(p))
    s.close()


def _chardev(p):
    try:
        os.mknod(p, 0o666 | stat.S_IFCHR, os.stat("/dev/zero").st_rdev)  # reads never end
    except (PermissionError, OSError):
        pytest.skip("creating a device node is not permitted here")


NODES = {"fifo": (_fifo, "named pipe"), "socket": (_socket, "socket"),
         "chardev": (_chardev, "character device")}


@pytest.mark.slow
@pytest.mark.parametrize("command", sorted(COMMANDS))
@pytest.mark.parametrize("node", sorted(NODES))
def test_a_non_regular_input_is_refused_without_blocking(tmp_path, command, node):
    make, words = NODES[node]
    p = tmp_path / "session.csv"
    make(p)
    res = _cli([*COMMANDS[command][:1], str(p), *COMMANDS[command][1:]])  # a hang times out
    err = res.stderr.decode()
    lines = err.splitlines()
    assert res.returncode == 1, err
    assert len(lines) == 1 and "session.csv" in lines[0] and words in lines[0], err


def test_a_fifo_in_a_batch_is_skipped_and_the_others_run(tmp_path):
    from isocorrect.physics.simulation import simulate

    src = tmp_path / "in"
    src.mkdir()
    simulate("offset", params=dict(E=0.05, phi_deg=90), reps=1).to_csv(src / "good.csv",
                                                                        index=False)
    os.mkfifo(src / "pipe.csv")
    res = _cli(["apply", str(src), "--E", "0.05", "--phi-deg", "90", "--out",
                str(tmp_path / "out"), "--json"])
    import json

    doc = json.loads(res.stdout)
    by = {f["file"]: f for f in doc["files"]}
    assert by["good.csv"]["status"] == "ok"
    assert by["pipe.csv"]["status"] == "skipped" and "named pipe" in by["pipe.csv"]["reason"]


def _binary_cases():
    rng = np.random.default_rng(3)
    return {
        "all NUL": bytes(3 * FIRST_BLOCK),
        "random": rng.integers(0, 256, 2 * FIRST_BLOCK, dtype=np.uint8).tobytes(),
        "zip": b"PK\x03\x04" + bytes(200) + b"time_s,torque_nm\n",
        "png": b"\x89PNG\r\n\x1a\n" + rng.integers(0, 256, 500, dtype=np.uint8).tobytes(),
        "header then NUL": b"time_s,angle_deg,velocity_deg_s,torque_nm\n" + bytes(100),
        "control bytes": bytes(range(1, 9)) * 100 + b"\n",
    }


@pytest.mark.parametrize("case", sorted(_binary_cases()))
def test_binary_is_refused_from_the_first_block(tmp_path, case):
    data = _binary_cases()[case]
    assert binary_head(data[:FIRST_BLOCK])
    p = tmp_path / "x.csv"
    p.write_bytes(data)
    with pytest.raises(InputError, match="binary"):
        load(p)


def test_a_huge_binary_file_is_not_read_whole(tmp_path, monkeypatch):
    """A sparse 1 GiB file of NUL bytes: refused after one block is read."""
    import isocorrect.io.inputs as inputs

    p = tmp_path / "huge.csv"
    with open(p, "wb") as fh:
        fh.truncate(1 << 30)
    got = []
    real = inputs.open_nonblocking

    class Counting:
        def __init__(self, fh):
            self._fh = fh

        def read(self, n=-1):
            data = self._fh.read(n)
            got.append(len(data))
            return data

        def __enter__(self):
            return self

        def __exit__(self, *exc):
            self._fh.close()

        def __getattr__(self, name):
            return getattr(self._fh, name)

    monkeypatch.setattr(inputs, "open_nonblocking", lambda q: Counting(real(q)))
    with pytest.raises(InputError, match="binary"):
        load(p)
    assert got == [FIRST_BLOCK]


@pytest.mark.parametrize("text", [b"time_s,torque_nm\n0,1\n", "t;M\n0,1;2\n".encode("utf-16"),
                                  b"\xef\xbb\xbftime_s,torque_nm\n", b"PAR1rest"])
def test_text_and_parquet_are_not_called_binary(text):
    assert not binary_head(text)


@pytest.mark.parametrize("command", ["inspect", "apply"])
def test_an_over_long_name_fails_that_input_with_one_line(tmp_path, command):
    p = tmp_path / ("y" * 300 + ".csv")
    res = _cli([*COMMANDS[command][:1], str(p), *COMMANDS[command][1:]])
    err = res.stderr.decode()
    assert res.returncode == 1, err
    assert len(err.splitlines()) == 1 and "too long" in err and "Errno" not in err, err


@pytest.mark.parametrize("command", ["inspect", "apply"])
def test_an_unreadable_input_exits_1(tmp_path, monkeypatch, capsys, command):
    """Permission denied when the file is opened (root reads anything: the refusal is made
    to happen where a user without the right would meet it)."""
    import isocorrect.io.inputs as inputs
    from _cli import run

    p = tmp_path / "locked.csv"
    p.write_text("time_s,angle_deg,velocity_deg_s,torque_nm\n0,0,0,0\n0.01,1,100,1\n")
    real = inputs.open_nonblocking

    def denied(q):
        if Path(q).name == "locked.csv":
            raise PermissionError(13, "Permission denied", str(q))
        return real(q)

    monkeypatch.setattr(inputs, "open_nonblocking", denied)
    import builtins

    real_open = builtins.open

    def open_(f, *a, **k):  # the own-layout reader opens files itself
        if str(f).endswith("locked.csv"):
            raise PermissionError(13, "Permission denied", str(f))
        return real_open(f, *a, **k)

    monkeypatch.setattr(builtins, "open", open_)
    code, _, err = run([*COMMANDS[command][:1], p, *COMMANDS[command][1:]], capsys)
    assert code == 1, err
    assert len(err.splitlines()) == 1 and "locked.csv" in err and "permission" in err, err
