"""Commands whose output is a folder of files (``compare --report``, ``report --out``,
``calibrate-photo --out``): a write that fails part-way (a file-size limit) leaves nothing
behind, not a file and not the folders the command made; a folder that was already there
stays, with what it held."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
SAMPLE = ROOT / "sample_data" / "knee_60dps.csv"
PHOTO = ROOT / "sample_data" / "photo"
OPTS = ["--offset-cm", "3", "--arm-length-cm", "40", "--phi-deg", "100"]


def _commands(folder: Path) -> dict[str, list[str]]:
    return {
        "compare": ["compare", str(SAMPLE), "--report", str(folder)],
        "report": ["report", str(SAMPLE), *OPTS, "--out", str(folder)],
        "calibrate-photo": ["calibrate-photo", str(PHOTO / "knee_effort.png"),
                            "--arm-length-cm", "40", "--out", str(folder)],
    }


def _run(args: list[str], limit_bytes: int) -> subprocess.CompletedProcess:
    def limit():
        import resource

        resource.setrlimit(resource.RLIMIT_FSIZE, (limit_bytes, limit_bytes))

    env = dict(os.environ, PYTHONPATH=str(ROOT))
    return subprocess.run([sys.executable, "-m", "isocorrect", "-q", *args], env=env,
                          stdout=subprocess.PIPE, stderr=subprocess.PIPE, timeout=180,
                          preexec_fn=limit)


@pytest.mark.slow
@pytest.mark.parametrize("command", ["compare", "report", "calibrate-photo"])
@pytest.mark.parametrize("depth", [1, 2])
def test_a_failed_folder_output_leaves_no_folder(tmp_path, command, depth):
    folder = tmp_path.joinpath(*["new"] * depth)
    res = _run(_commands(folder)[command], limit_bytes=2048)
    err = res.stderr.decode()
    assert res.returncode == 1, err
    # compare --report makes only the last folder: a missing parent is refused up front
    reason = "parent does not exist" if command == "compare" and depth > 1 else "limit"
    assert "Traceback" not in err and reason in err, err
    assert list(tmp_path.iterdir()) == []


@pytest.mark.slow
@pytest.mark.parametrize("command", ["compare", "report", "calibrate-photo"])
def test_a_failed_write_into_an_existing_folder_keeps_the_folder_and_its_files(tmp_path,
                                                                               command):
    folder = tmp_path / "out"
    folder.mkdir()
    (folder / "keep.txt").write_text("mine\n")
    res = _run(_commands(folder)[command], limit_bytes=2048)
    assert res.returncode == 1, res.stderr.decode()
    assert sorted(p.name for p in folder.iterdir()) == ["keep.txt"]
    assert (folder / "keep.txt").read_text() == "mine\n"
