"""Where an output may go: regular files only (a device named on purpose is written in
place), and a failed write is one line naming the file, exit 1, nothing left behind.

Every node kind a file system holds is generated (FIFO, socket, folder, private character
device, symbolic links to each, a link loop, a dangling link, an over-long name) and fed as
``--out`` to every command that writes a file."""

from __future__ import annotations

import os
import socket
import stat
import subprocess
import sys
from pathlib import Path

import pytest

from _cli import run

ROOT = Path(__file__).resolve().parents[2]
SAMPLE = ROOT / "sample_data" / "knee_60dps.csv"
APPLY = ["apply", str(SAMPLE), "--E", "0.05", "--phi-deg", "90", "--noise-nm", "0.5"]
SIMULATE = ["simulate", "--reps", "1"]


def _commands(out: Path) -> dict[str, list[str]]:
    return {"apply": [*APPLY, "--out", str(out)], "simulate": [*SIMULATE, "--out", str(out)]}


def _fifo(p: Path) -> Path:
    os.mkfifo(p)
    return p


def _socket(p: Path) -> Path:
    s = socket.socket(socket.AF_UNIX)
    s.bind(str(p))
    s.close()
    return p


def _folder(p: Path) -> Path:
    p.mkdir()
    return p


def _chardev(p: Path) -> Path:
    """A private character device with /dev/null's numbers (root only)."""
    try:
        os.mknod(p, 0o666 | stat.S_IFCHR, os.stat("/dev/null").st_rdev)
    except (PermissionError, OSError):
        pytest.skip("creating a device node is not permitted here")
    return p


def _link_to(make):
    def f(p: Path) -> Path:
        target = make(p.with_name(p.name + ".target"))
        p.symlink_to(target)
        return p
    return f


NODES = {"fifo": _fifo, "socket": _socket, "folder": _folder, "chardev": _chardev,
         "link-to-fifo": _link_to(_fifo), "link-to-folder": _link_to(_folder),
         "link-to-socket": _link_to(_socket)}


def _kind(p: Path) -> int:
    return stat.S_IFMT(os.lstat(p).st_mode)


@pytest.mark.parametrize("command", ["apply", "simulate"])
@pytest.mark.parametrize("node", sorted(NODES))
def test_a_non_regular_output_is_refused_and_left_alone(tmp_path, capsys, command, node):
    if command == "apply" and "folder" in node:
        pytest.skip("apply writes into an existing folder (--out DIR)")
    target = NODES[node](tmp_path / "out.csv")
    kind = _kind(target)
    code, out, err = run(_commands(target)[command], capsys)
    lines = [ln for ln in err.splitlines() if ln.startswith("error")]
    assert code == 2, err
    assert len(lines) == 1 and "out.csv" in lines[0] and "regular" in lines[0], err
    assert _kind(target) == kind  # not renamed over
    assert not [p for p in tmp_path.iterdir() if p.name.endswith(".tmp")]


@pytest.mark.parametrize("command", ["apply", "simulate"])
def test_dev_null_is_written_in_place(capsys, command):
    before = os.stat("/dev/null")
    code, _, err = run(_commands(Path("/dev/null"))[command], capsys)
    assert code == 0, err
    after = os.stat("/dev/null")
    assert stat.S_ISCHR(after.st_mode) and after.st_rdev == before.st_rdev
    assert after.st_ino == before.st_ino
    assert not Path("/dev/null.provenance.json").exists()


def test_a_link_to_a_regular_file_writes_the_file_and_keeps_the_link(tmp_path, capsys):
    real = tmp_path / "real.csv"
    real.write_text("old\n")
    link = tmp_path / "link.csv"
    link.symlink_to(real)
    code, _, err = run(_commands(link)["simulate"], capsys)
    assert code == 0, err
    assert link.is_symlink() and "time_s" in real.read_text()


def _loop(tmp_path):
    a, b = tmp_path / "a.csv", tmp_path / "b.csv"
    a.symlink_to(b)
    b.symlink_to(a)
    return a


def _too_long(tmp_path):
    return tmp_path / ("x" * 300 + ".csv")


def _under_a_file(tmp_path):
    f = tmp_path / "file.txt"
    f.write_text("x")
    return f / "out.csv"


def _under_proc(tmp_path):
    return Path("/proc/isocorrect-test-out.csv")


def _dangling(tmp_path):
    p = tmp_path / "dangling.csv"
    p.symlink_to(tmp_path / "nowhere" / "x.csv")
    return p


BAD_PATHS = {"link loop": _loop, "name too long": _too_long, "under a file": _under_a_file,
             "unwritable folder": _under_proc, "dangling link": _dangling}


@pytest.mark.parametrize("command", ["apply", "simulate"])
@pytest.mark.parametrize("case", sorted(BAD_PATHS))
def test_an_unusable_output_path_is_one_line(tmp_path, capsys, command, case):
    target = BAD_PATHS[case](tmp_path)
    code, out, err = run(_commands(target)[command], capsys)
    lines = [ln for ln in err.splitlines() if ln.startswith("error")]
    assert code in (1, 2), err
    assert len(lines) == 1 and "Traceback" not in err and "Errno" not in err, err
    assert "OSError" not in err
    leftovers = [p for p in tmp_path.rglob("*") if p.name.endswith((".tmp", ".provenance.json"))]
    assert not leftovers


def _subprocess(args, *, limit_bytes=None, stdout=None):
    def limit():
        import resource

        resource.setrlimit(resource.RLIMIT_FSIZE, (limit_bytes, limit_bytes))

    env = dict(os.environ, PYTHONPATH=str(ROOT))
    return subprocess.run([sys.executable, "-m", "isocorrect", "-q", *args], env=env,
                          stdout=stdout if stdout is not None else subprocess.PIPE,
                          stderr=subprocess.PIPE, timeout=120,
                          preexec_fn=limit if limit_bytes else None)


@pytest.mark.parametrize("command", ["apply", "simulate"])
@pytest.mark.parametrize("limit", [1, 4096, 12_000])
def test_a_file_size_limit_names_the_file_and_leaves_nothing(tmp_path, command, limit):
    out = tmp_path / "big.csv"
    res = _subprocess(_commands(out)[command], limit_bytes=limit)
    err = res.stderr.decode()
    lines = err.splitlines()
    assert res.returncode == 1, err
    assert len(lines) == 1 and "big.csv" in lines[0] and "limit" in lines[0], err
    assert not out.exists()
    assert list(tmp_path.iterdir()) == []  # no temporary, no sidecar


@pytest.mark.parametrize("command", ["apply", "simulate"])
def test_stdout_to_dev_full_is_one_line(command):
    args = [*APPLY, "--out", "-"] if command == "apply" else [*SIMULATE, "--out", "-"]
    with open("/dev/full", "wb") as full:
        res = _subprocess(args, stdout=full)
    err = res.stderr.decode()
    assert res.returncode == 1, err
    assert err.splitlines() == ["error: <stdout>: cannot write: no space left on the device"]


@pytest.mark.parametrize("command", ["apply", "simulate"])
def test_disk_full_names_the_file_and_leaves_nothing(small_tmpfs, command):
    (small_tmpfs / "keep.csv").write_text("old\n")
    out = small_tmpfs / "keep.csv"
    res = _subprocess(_commands(out)[command] + (["--reps", "20"] if command == "simulate"
                                                 else []))
    err = res.stderr.decode()
    assert res.returncode == 1, err
    assert len(err.splitlines()) == 1 and "keep.csv" in err and "space" in err, err
    assert out.read_text() == "old\n"  # the earlier file untouched
    assert sorted(p.name for p in small_tmpfs.iterdir()) == ["keep.csv"]
