"""Shared test fixtures.

Real exports live beside the project in ``../shared/data/real`` (never copied
in). Tests that need them use the ``real_data`` fixture: it skips with a clear
reason when the folder is absent, except under ``ISOCORRECT_REQUIRE_REAL_DATA=1``
(set by CI), where a missing folder is a failure.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest

try:  # HYPOTHESIS_PROFILE=ci (set by .ci/run): the same examples on every run, reproducible
    from hypothesis import settings as _hypothesis_settings

    # CI: the same examples every run, and no per-example deadline (a loaded machine's timing
    # is not a failure: speed is measured in bench/)
    _hypothesis_settings.register_profile("ci", derandomize=True, database=None, deadline=None)
    if os.environ.get("HYPOTHESIS_PROFILE"):
        _hypothesis_settings.load_profile(os.environ["HYPOTHESIS_PROFILE"])
except ImportError:  # hypothesis is a test extra
    pass

ROOT = Path(__file__).resolve().parents[1]
# Tests live in folders that mirror the packages; the shared helpers (_cli, _helpers_calib)
# sit here at the top of tests/ and are imported by name from every folder.
sys.path.insert(0, str(Path(__file__).resolve().parent))
REAL_DATA = ROOT.parent / "shared" / "data" / "real"


def real_data_dir() -> Path:
    """The real-data folder, or skip/fail as described above."""
    if REAL_DATA.is_dir():
        return REAL_DATA
    if os.environ.get("ISOCORRECT_REQUIRE_REAL_DATA") == "1":
        pytest.fail(f"real data required (ISOCORRECT_REQUIRE_REAL_DATA=1) but {REAL_DATA} is absent")
    pytest.skip(f"real exports not available: {REAL_DATA} is absent (they sit beside the project "
                "in ../shared/data/real)")


@pytest.fixture
def real_data() -> Path:
    return real_data_dir()


@pytest.fixture
def root() -> Path:
    return ROOT


@pytest.fixture(autouse=True)
def _output_to_a_pipe(monkeypatch):
    """Every test sees the command line's output as a pipe does: no COLUMNS (pytest-xdist's
    workers set COLUMNS=80); a test that wants a terminal width sets it itself."""
    monkeypatch.delenv("COLUMNS", raising=False)


@pytest.fixture(autouse=True)
def _fresh_privacy_registry():
    """Each test is a run of its own: the names an earlier test met are forgotten."""
    from isocorrect.io.privacy import forget

    forget()
    yield
    forget()


@pytest.fixture
def small_tmpfs(tmp_path):
    """A 96 KiB tmpfs (a disk that fills up), or skip where mounting is not allowed."""
    import subprocess

    mnt = tmp_path / "mnt"
    mnt.mkdir()
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=96k", "tmpfs", str(mnt)],
                       capture_output=True)
    if r.returncode != 0:
        pytest.skip("cannot mount a small tmpfs here")
    yield mnt
    subprocess.run(["umount", str(mnt)], capture_output=True)
