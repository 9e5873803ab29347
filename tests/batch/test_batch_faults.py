"""Batches under faults: kill -9 of the parent (workers die with it), kill of the whole process
group (the next run cleans up and redoes what is not verified), Ctrl-C (stops at once, exit
130), two batches into one folder (the second refused), a full disk, and every file a scan
leaves out listed with its reason."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from _cli import run

ROOT = Path(__file__).resolve().parents[2]
OPTS = ["--E", "0.05", "--phi-deg", "90", "--noise-nm", "0.5"]


def _make_folder(root: Path, n: int, reps: int = 1) -> Path:
    from isocorrect.physics.simulation import simulate

    root.mkdir(parents=True, exist_ok=True)
    df = simulate("offset", params=dict(E=0.05, phi_deg=90), reps=reps, noise_nm=0.5, seed=1)
    for i in range(n):
        df.assign(torque_nm=df["torque_nm"] + 0.01 * i).to_csv(root / f"s{i:03d}.csv",
                                                               index=False)
    return root


def _start(args, **kw):
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    return subprocess.Popen([sys.executable, "-m", "isocorrect", *args], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, **kw)


def _wait_for(cond, timeout=60.0):
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        if cond():
            return True
        time.sleep(0.05)
    return False


def _children(pid: int) -> list[int]:
    out = []
    for d in os.listdir("/proc"):
        if d.isdigit():
            try:
                stat = Path(f"/proc/{d}/stat").read_text()
            except OSError:
                continue
            if int(stat.rsplit(")", 1)[1].split()[1]) == pid:
                out.append(int(d))
    return out


def _alive(pid: int) -> bool:
    """Running (not gone, not a zombie waiting to be reaped)."""
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state not in ("Z", "X")


def _outputs(out: Path) -> list[Path]:
    return sorted(out.rglob("*_corrected.csv")) if out.exists() else []


def _tmps(out: Path) -> list[Path]:
    return [p for p in out.rglob(".*.tmp")] if out.exists() else []


@pytest.fixture
def many(tmp_path):
    return _make_folder(tmp_path / "in", 40, reps=2)


def _running_batch(src, out, workers=2, **kw):
    p = _start(["-q", "apply", str(src), *OPTS, "--out", str(out), "--workers", str(workers),
                "--json"], **kw)
    assert _wait_for(lambda: len(_outputs(out)) >= 1 or p.poll() is not None)
    return p


@pytest.mark.slow
def test_kill_9_of_the_parent_takes_its_workers_down(many, tmp_path):
    out = tmp_path / "out"
    p = _running_batch(many, out)
    if p.poll() is not None:
        pytest.skip("the batch finished before it could be killed")
    assert _wait_for(lambda: len(_children(p.pid)) >= 2, 20)
    workers = _children(p.pid)
    os.kill(p.pid, signal.SIGKILL)
    p.wait()
    assert _wait_for(lambda: not any(_alive(w) for w in workers), 5), \
        [w for w in workers if _alive(w)]
    n = len(_outputs(out))
    time.sleep(0.5)
    assert len(_outputs(out)) == n  # nothing written after the parent died
    assert n < 40


@pytest.mark.slow
def test_kill_of_the_group_then_a_resume_cleans_up_and_verifies(many, tmp_path, capsys):
    out = tmp_path / "out"
    p = _running_batch(many, out, start_new_session=True)
    _wait_for(lambda: len(_outputs(out)) >= 4 or p.poll() is not None)
    os.killpg(p.pid, signal.SIGKILL)
    p.wait()
    done = [o for o in _outputs(out)  # files whose outputs were all written before the kill
            if o.with_name(o.stem + "_reps.csv.provenance.json").exists()]
    if len(done) < 2:
        pytest.skip("the kill came before two files were done")
    # what a write cut by the kill leaves: a hidden temporary, a truncated body
    stray = out / f".{done[0].name}.abcd1234.tmp"
    stray.write_text("half a tab")
    body = done[-1].read_bytes()
    done[-1].write_bytes(body[: len(body) // 2])
    code, stdout, err = run(["apply", many, *OPTS, "--out", out, "--json"], capsys)
    assert code == 0, err
    doc = json.loads(stdout)
    assert doc["counts"]["failed"] == 0 and doc["counts"]["ok"] + doc["counts"]["skipped"] == 40
    by = {f["file"]: f for f in doc["files"]}
    redone = by[done[-1].name.replace("_corrected", "")]
    assert redone["status"] == "ok" and "not as written" in redone["reason"], redone
    assert not _tmps(out)
    import pandas as pd

    assert len(pd.read_csv(done[-1])) == len(pd.read_csv(done[0]))


def test_a_batch_removes_the_probes_a_killed_run_left_and_nothing_else(tmp_path, capsys):
    """A kill can land while the output folder's writability is probed: the next batch into
    that folder removes the probe files (ours by name), and leaves other hidden files."""
    src = _make_folder(tmp_path / "in", 2)
    out = tmp_path / "out"
    out.mkdir()
    probes = [out / ".isocorrect-probe.k1ll3d00.tmp", out / ".isocorrect-probe.zz9.tmp"]
    for p in probes:
        p.write_text("")
    other = out / ".notes.tmp"
    other.write_text("mine\n")
    code, _, err = run(["apply", src, *OPTS, "--out", out], capsys)
    assert code == 0, err
    assert not any(p.exists() for p in probes)
    assert other.read_text() == "mine\n"
    assert len(_outputs(out)) == 2


@pytest.mark.slow
def test_ctrl_c_stops_scheduling_at_once(many, tmp_path):
    out = tmp_path / "out"
    p = _running_batch(many, out, start_new_session=True)
    if p.poll() is not None:
        pytest.skip("the batch finished before Ctrl-C")
    os.killpg(p.pid, signal.SIGINT)  # what a terminal sends: the whole group
    t0 = time.monotonic()
    stdout, stderr = p.communicate(timeout=60)
    assert time.monotonic() - t0 < 20
    err = stderr.decode()
    assert p.returncode == 130, err
    doc = json.loads(stdout)
    statuses = [f["status"] for f in doc["files"]]
    assert statuses.count("interrupted") >= 10, statuses
    assert "Traceback" not in err and "KeyboardInterrupt" not in err
    assert not _tmps(out)
    assert len(_outputs(out)) == statuses.count("ok")


_HOLD_LOCK = ("import sys, time\n"
              "from isocorrect.batch.safety import FolderLock\n"
              "lock = FolderLock(sys.argv[1]).__enter__()\n"
              "print('locked', flush=True)\n"
              "time.sleep(120)\n")


@pytest.mark.slow
def test_two_batches_into_one_folder_the_second_is_refused(tmp_path):
    """A live process holds the folder's lock as a running batch does: another batch into
    that folder is refused with its PID; once the holder is gone the folder is free again."""
    src = _make_folder(tmp_path / "in", 2)
    out = tmp_path / "out"
    out.mkdir()
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    holder = subprocess.Popen([sys.executable, "-c", _HOLD_LOCK, str(out)], env=env,
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    try:
        assert holder.stdout.readline().strip() == b"locked"
        second = _start(["apply", str(src), *OPTS, "--out", str(out)])
        _, err = second.communicate(timeout=120)
        lines = err.decode().splitlines()
        assert second.returncode == 1
        assert len(lines) == 1 and f"PID {holder.pid}" in lines[0] and "another" in lines[0], \
            lines
        assert not _outputs(out)
    finally:
        holder.kill()
        holder.wait()
    third = _start(["apply", str(src), *OPTS, "--out", str(out)])
    third.communicate(timeout=120)
    assert third.returncode == 0
    assert len(_outputs(out)) == 2


@pytest.mark.slow
def test_a_running_batch_refuses_a_second_one(many, tmp_path):
    out = tmp_path / "out"
    first = _running_batch(many, out, workers=1, start_new_session=True)
    second = _start(["apply", str(many), *OPTS, "--E", "0.06", "--out", str(out)])
    _, err = second.communicate(timeout=120)
    first_still_running = first.poll() is None
    if first_still_running:
        os.killpg(first.pid, signal.SIGINT)
    first.communicate(timeout=60)
    if not first_still_running:
        pytest.skip("the first batch finished before the second one started")
    lines = err.decode().splitlines()
    assert second.returncode == 1
    assert len(lines) == 1 and f"PID {first.pid}" in lines[0] and "another" in lines[0], lines


def test_a_stale_lock_of_a_dead_process_is_taken_over(tmp_path, capsys):
    src = _make_folder(tmp_path / "in", 2)
    out = tmp_path / "out"
    out.mkdir()
    (out / ".isocorrect.lock").write_text("999999 somewhere\n")
    code, _, err = run(["apply", src, *OPTS, "--out", out], capsys)
    assert code == 0, err
    lock = out / ".isocorrect.lock"
    assert len(_outputs(out)) == 2
    assert not lock.exists() or lock.read_text() == ""  # released: no holder named


def test_every_file_a_scan_leaves_out_is_listed_with_its_reason(tmp_path, capsys):
    src = _make_folder(tmp_path / "in", 1)
    good = (src / "s000.csv").read_bytes()
    (src / ".hidden.csv").write_bytes(good)
    (src / "old_corrected.csv").write_bytes(good)
    (src / "practice.CTA").write_text("[Measurement]\n")
    os.mkfifo(src / "pipe.csv")
    code, stdout, err = run(["apply", src, *OPTS, "--out", tmp_path / "out", "--json"], capsys)
    assert code == 0, err
    by = {f["file"]: f for f in json.loads(stdout)["files"]}
    assert by["s000.csv"]["status"] == "ok"
    expect = {".hidden.csv": "hidden", "old_corrected.csv": "_corrected",
              "practice.CTA": "practice trial", "pipe.csv": "named pipe"}
    for name, words in expect.items():
        assert by[name]["status"] == "skipped" and words in by[name]["reason"], by[name]
        assert name in err  # and in the printed summary


def test_one_over_long_output_name_fails_that_file_alone(tmp_path, capsys):
    src = _make_folder(tmp_path / "in", 2)
    long_name = src / ("z" * 245 + ".csv")  # the output's name (+ _corrected) is too long
    long_name.write_bytes((src / "s000.csv").read_bytes())
    code, stdout, err = run(["apply", src, *OPTS, "--out", tmp_path / "out", "--json"], capsys)
    doc = json.loads(stdout)
    assert code == 1 and doc["counts"] == {"ok": 2, "skipped": 0, "failed": 1}, err
    failed = [f for f in doc["files"] if f["status"] == "failed"][0]
    assert "too long" in failed["reason"]


@pytest.mark.slow
def test_a_full_disk_fails_each_file_with_one_line_and_leaves_nothing(tmp_path, small_tmpfs):
    src = _make_folder(tmp_path / "in", 3, reps=4)
    p = _start(["apply", str(src), *OPTS, "--out", str(small_tmpfs), "--json"])
    stdout, stderr = p.communicate(timeout=120)
    doc = json.loads(stdout)
    assert p.returncode == 1, stderr.decode()
    failed = [f for f in doc["files"] if f["status"] == "failed"]
    assert failed and all("no space left" in f["reason"] for f in failed), failed
    assert not _tmps(small_tmpfs)
    for f in failed:  # no output of a failed file under its final name
        assert not (small_tmpfs / f["file"].replace(".csv", "_corrected.csv")).exists() or \
            (small_tmpfs / (f["file"].replace(".csv", "_corrected.csv") +
                            ".provenance.json")).exists()
