"""``simulate`` refuses, before any work, a session too large to make: ``--reps 1e8`` or
``--fs 1e7`` (in either spelling, several protocols) exit 2 with one line giving the sample
count and the size it would take as CSV and in memory, and leave no output file; a count
that is not whole is refused as such."""

from __future__ import annotations

import re
import time

import pytest

from _cli import run

TOO_BIG = [["--reps", "1e8"], ["--reps", "100000000"], ["--fs", "1e7"], ["--fs", "10000000"],
           ["--fs", "1e7", "--protocol", "isometric"], ["--reps", "5e7", "--protocol", "passive"],
           ["--reps", "30000", "--speed-dps", "30", "--speed-dps", "60"]]


@pytest.mark.parametrize("args", TOO_BIG)
def test_a_session_too_large_is_refused_up_front_with_its_size(tmp_path, capsys, args):
    out = tmp_path / "big.csv"
    t0 = time.perf_counter()
    code, _, err = run(["simulate", *args, "-o", str(out)], capsys)
    assert code == 2, err
    assert time.perf_counter() - t0 < 30  # refused before the session is built
    line = next(ln for ln in err.splitlines() if "would have about" in ln)
    n = float(re.search(r"about ([0-9.e+]+) samples", line).group(1))
    assert n > 10_000_000
    assert re.search(r"[0-9.e+]+ (MB|GB|TB) as CSV", line) and "of memory" in line, line
    assert "Traceback" not in err and not out.exists()
    assert not list(tmp_path.iterdir())


@pytest.mark.parametrize("value", ["2.5", "0", "-3", "nan", "inf"])
def test_a_repetition_count_that_is_not_whole_is_refused(tmp_path, capsys, value):
    code, _, err = run(["simulate", "--reps", value, "-o", str(tmp_path / "x.csv")], capsys)
    assert code == 2 and "--reps" in err and "whole number" in err, err
    assert not list(tmp_path.iterdir())


def test_a_count_in_exponent_form_is_read_as_the_whole_number(tmp_path, capsys):
    a, b = tmp_path / "a.csv", tmp_path / "b.csv"
    assert run(["simulate", "--reps", "2e0", "-o", str(a)], capsys)[0] == 0
    assert run(["simulate", "--reps", "2", "-o", str(b)], capsys)[0] == 0
    assert a.read_bytes() == b.read_bytes()
