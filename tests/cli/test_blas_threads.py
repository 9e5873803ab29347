"""The command line runs BLAS on one thread unless the user's environment sets a count."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
PROBE = ("import isocorrect.cli.main, os; "
         "print(os.environ['OPENBLAS_NUM_THREADS'], os.environ['MKL_NUM_THREADS'])")


@pytest.mark.parametrize("given, expected", [(None, "1 1"), ("3", "3 1")])
def test_blas_threads_default_to_one_and_the_users_count_is_kept(given, expected):
    env = {k: v for k, v in os.environ.items()
           if k not in ("OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")}
    env["PYTHONPATH"] = str(ROOT)
    if given is not None:
        env["OPENBLAS_NUM_THREADS"] = given
    out = subprocess.run([sys.executable, "-c", PROBE], env=env, capture_output=True,
                         text=True, check=True).stdout.split("\n")[0]
    assert out == expected


def test_the_default_is_set_before_numpy_loads():
    """numpy reads the variable once, when it loads: the command line must not load it first."""
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    code = "import sys, isocorrect.cli.main; print('numpy' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                         text=True, check=True).stdout.strip()
    assert out == "False"
