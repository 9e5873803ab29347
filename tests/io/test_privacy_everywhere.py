"""No command prints, records or copies the subject's name that starts a Cybex-style
file name, unless ``--show-personal``: not in messages, errors, tables, JSON,
provenance, reports, nor in the names of the files it writes.

The inputs are simulated sessions saved under export-style names, so the test
runs without the real exports; ``test_privacy_names.py`` covers the real ones.
"""

from __future__ import annotations

import re
import shutil

import pytest

from isocorrect.cli.main import main
from isocorrect.io.privacy import public_file_name, public_path, scrub
from isocorrect.io.write import write_table

from _cli import run
from _helpers_calib import iso_run

WHO = "Zelda Quist"
NAME = f"{WHO} 10_59_09 AM 60 5 Left 1.csv"
LEAK = re.compile(r"zelda|quist", re.IGNORECASE)


def _no_leak(*texts):
    for t in texts:
        assert not LEAK.search(t), f"subject name in: {t[max(0, LEAK.search(t).start() - 80):][:200]!r}"


def _tree(root):
    """Every written file's name and text under ``root``."""
    for f in sorted(p for p in root.rglob("*") if p.is_file()):
        yield f.name
        yield f.read_text(encoding="utf-8", errors="replace")


@pytest.fixture
def session(tmp_path):
    """A simulated session (with reference torque) under an export-style name."""
    src = tmp_path / "in" / NAME
    src.parent.mkdir()
    with pytest.raises(SystemExit) as ex:
        main(["--quiet", "simulate", "-o", str(src), "--effects", "offset,gravity", "--set", "E=0.08",
              "--set", "phi_deg=100", "--reps", "2", "--seed", "1"])
    assert ex.value.code == 0
    return src


def test_public_names():
    assert public_file_name(NAME) == "10_59_09 AM 60 5 Left 1.csv"
    assert public_file_name("knee 60.csv") == "knee 60.csv"
    # copies and repeated downloads keep the pattern
    for copy in (" (1)", " - Copy", " - Copy (2)", " copy 2"):
        assert public_file_name(f"{NAME[:-4]}{copy}.csv") == f"10_59_09 AM 60 5 Left 1{copy}.csv"
    assert public_file_name(f"Copy of {NAME}") == "10_59_09 AM 60 5 Left 1.csv"
    # a shortened name is marked as such: nobody pastes it as the real path
    assert public_path(f"/a b/{NAME}") == "/a b/… 10_59_09 AM 60 5 Left 1.csv"
    assert public_path("/a b/knee 60.csv") == "/a b/knee 60.csv"
    assert public_path(f"/a b/{NAME}", include_personal=True) == f"/a b/{NAME}"
    text = f"error: /x/{NAME}:3:2: bad; see {NAME} ({NAME[:-4]}_corrected.csv)"
    _no_leak(scrub(text, [f"/x/{NAME}"]))


def _apply_leaves_no_name(src, dest, public_stem, capsys):
    code, out, err = run(["apply", src, "--E", "0.08", "--phi-deg", "100", "--json",
                          "--out", f"{dest}/"], capsys)
    assert code == 0, err
    _no_leak(out, err, *_tree(dest))
    assert (dest / f"{public_stem}_corrected.csv").is_file()


def test_inspect_apply_and_outputs(session, tmp_path, capsys):
    code, out, err = run(["inspect", session], capsys)
    assert code == 0, err
    _no_leak(out, err)
    assert "10_59_09 AM 60 5 Left 1.csv" in out
    code, out, err = run(["inspect", session, "--json"], capsys)
    _no_leak(out, err)
    _apply_leaves_no_name(session, tmp_path / "out", "10_59_09 AM 60 5 Left 1", capsys)
    # asked for: the name is kept, in the outputs' names too
    code, out, err = run(["apply", session, "--E", "0.08", "--phi-deg", "100", "--show-personal",
                          "--out", f"{tmp_path / 'named'}/"], capsys)
    assert code == 0, err
    assert (tmp_path / "named" / f"{NAME[:-4]}_corrected.csv").is_file()


def test_a_downloaded_copy_is_covered_too(session, tmp_path, capsys):
    copy = session.with_name(f"{NAME[:-4]} (1).csv")
    shutil.copy(session, copy)
    _apply_leaves_no_name(copy, tmp_path / "out", "10_59_09 AM 60 5 Left 1 (1)", capsys)


def test_batch_two_subjects_same_second(session, tmp_path, capsys):
    other = session.with_name(NAME.replace(WHO, "Zelda Other"))
    shutil.copy(session, other)
    broken = session.with_name(NAME.replace("Left 1", "Left 2"))
    broken.write_text("Time,Torque\n0,1\n0.01,abc\n", encoding="utf-8")
    dest = tmp_path / "out"
    code, out, err = run(["apply", session.parent, "--E", "0.08", "--phi-deg", "100",
                          "--out", dest, "--json"], capsys)
    assert code == 1, err  # the broken file fails, the others are corrected
    _no_leak(out, err, *_tree(dest))
    written = sorted(p.name for p in dest.glob("*_corrected.csv"))
    # one per subject, told apart by their content's hash, not by their names
    assert len(written) == 2 and len(set(written)) == 2
    assert all(w.startswith("10_59_09 AM 60 5 Left 1_") for w in written)
    assert "10_59_09 AM 60 5 Left 2.csv" in out + err
    # the summary's rows carry the same tags: each row matches its output
    import json

    rows = {f["file"]: f for f in json.loads(out)["files"] if f["status"] == "ok"}
    assert len(rows) == 2
    for label, row in rows.items():
        tag = label.rsplit("[", 1)[1].rstrip("]")
        assert any(f"_{tag}_corrected.csv" in o for o in row["outputs"]), (label, row["outputs"])


def test_errors_name_the_file_without_the_subject(tmp_path, capsys):
    bad = tmp_path / NAME
    bad.write_text("Time,Torque\n0,1\n0.01,abc\n", encoding="utf-8")
    for args in (["inspect", bad], ["apply", bad, "--E", "0.05", "--phi-deg", "90"],
                 ["compare", bad], ["diagnose", bad], ["estimate-offset", bad,
                                                        "--arm-length-cm", "40"],
                 ["inspect", tmp_path / NAME.replace("Left 1", "Left 9")]):  # missing file
        code, out, err = run(args, capsys)
        assert code != 0
        _no_leak(out, err)
        assert "10_59_09 AM 60 5 Left" in err, err


@pytest.mark.slow
def test_compare_diagnose_estimate(session, tmp_path, capsys):
    report = tmp_path / "report"
    code, out, err = run(["compare", session, "--model", "offset+gravity", "--json"], capsys)
    assert code == 0, err
    _no_leak(out, err)
    code, out, err = run(["diagnose", session, "--model", "offset", "--report", report],
                         capsys)
    assert code == 0, err
    _no_leak(out, err, *_tree(report))
    cal_run = tmp_path / NAME.replace("Left 1", "Left 3")
    write_table(iso_run(n_angles=7, range_deg=(-100, 20), seed=3), cal_run, {"command": "test"})
    cal = tmp_path / "cal.toml"
    code, out, err = run(["estimate-offset", cal_run, "--arm-length-cm", "40", "-o", cal],
                         capsys)
    assert code == 0, err
    _no_leak(out, err, cal.read_text(encoding="utf-8"))


def test_debug_traceback_leaves_the_name_out_too(tmp_path, capsys):
    bad = tmp_path / NAME
    bad.write_text("a,b\n1,2\n", encoding="utf-8")
    code, out, err = run(["--debug", "apply", bad, "--E", "0.05", "--phi-deg", "90"], capsys)
    assert code == 1
    assert "Traceback" in err and "no torque column" in err
    _no_leak(out, err)
