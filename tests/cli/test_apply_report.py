"""``apply --report FOLDER``: each corrected input gets the page ``isocorrect report`` makes (the
same ratios between one subject's files), written atomically; a failed file gets none, and a
--report that names a file is one usage line before anything is corrected."""

from __future__ import annotations

import pytest

import re
import shutil
from pathlib import Path

from _cli import run

ROOT = Path(__file__).resolve().parents[2]
CLINIC = ROOT / "sample_data" / "clinic"
OPTS = ["--offset-cm", "3", "--arm-length-cm", "40", "--phi-deg", "100", "--limb-mass-kg", "4.5",
        "--limb-com-cm", "20", "--noise-nm", "0.5"]
_WHEN = re.compile(r"\d{4}-\d\d-\d\dT\d\d:\d\d:\d\d(\+00:00)?")


def _pages(folder: Path) -> dict[str, str]:
    return {p.name: _WHEN.sub("DATE", p.read_text(encoding="utf-8"))
            for p in sorted(folder.iterdir())}


def _clinic(tmp_path) -> Path:
    """One subject's two sessions (a report compares them), in a folder of their own."""
    root = tmp_path / "clinic"
    shutil.copytree(CLINIC / "Patient 01", root / "Patient 01",
                    ignore=shutil.ignore_patterns("*.json"))
    return root


@pytest.mark.slow
def test_a_batch_writes_the_report_command_s_pages_and_none_for_a_failed_file(tmp_path,
                                                                             capsys):
    clinic = _clinic(tmp_path)
    (clinic / "Patient 01" / "broken.csv").write_text("a,b\nx,y\n")
    code, _, err = run(["apply", clinic, "--out", tmp_path / "out", "--report",
                        tmp_path / "rep", *OPTS], capsys)
    assert code == 1 and "wrote 2 report(s)" in err
    (clinic / "Patient 01" / "broken.csv").unlink()
    code, _, err = run(["report", clinic, "--out", tmp_path / "ref", *OPTS], capsys)
    assert code == 0, err
    # the pages mirror the tree, as the outputs do
    assert [p.name for p in (tmp_path / "rep").iterdir()] == ["Patient 01"]
    got, want = _pages(tmp_path / "rep" / "Patient 01"), _pages(tmp_path / "ref")
    assert len(got) == 2 and got == want  # no page for the failed file, no temporary left


def test_files_whose_outputs_are_current_get_their_page_too(tmp_path, capsys):
    folder = tmp_path / "one"
    folder.mkdir()
    shutil.copy(CLINIC / "Patient 02" / "knee 60dps right.csv", folder)
    assert run(["apply", folder, "--out", tmp_path / "out", *OPTS], capsys)[0] == 0
    code, _, err = run(["apply", folder, "--out", tmp_path / "out", "--report",
                        tmp_path / "rep", *OPTS], capsys)
    assert code == 0 and "0 ok, 1 skipped" in err
    assert [p.name for p in (tmp_path / "rep").iterdir()] == ["knee 60dps right_report.html"]


def test_one_file_with_a_report_and_no_out(tmp_path, capsys):
    src = CLINIC / "Patient 02" / "knee isometric right.csv"
    code, _, err = run(["apply", src, "--report", tmp_path / "rep", *OPTS], capsys)
    assert code == 0, err
    page = (tmp_path / "rep" / "knee isometric right_report.html").read_text(encoding="utf-8")
    assert page.lstrip().lower().startswith("<!doctype html>")
    assert "knee isometric right.csv" in page


def test_a_report_folder_that_is_a_file_is_refused_first(tmp_path, capsys):
    (tmp_path / "rep").write_text("mine")
    code, _, err = run(["apply", CLINIC, "--out", tmp_path / "out", "--report", tmp_path / "rep",
                        *OPTS], capsys)
    assert code == 2 and len(err.strip().splitlines()) == 1 and "is a file" in err
    assert (tmp_path / "rep").read_text() == "mine" and not (tmp_path / "out").exists()


@pytest.mark.slow
def test_same_named_sessions_in_two_folders_each_get_their_page(tmp_path, capsys):
    """A clinic tree often repeats a file name in each patient's folder: the pages mirror the
    tree, so neither overwrites the other (and the run does not stop at the clash)."""
    clinic = tmp_path / "clinic"
    for who in ("a", "b"):
        (clinic / who).mkdir(parents=True)
        shutil.copy(CLINIC / "Patient 02" / "knee 60dps right.csv", clinic / who / "s.csv")
    code, _, err = run(["apply", clinic, "--out", tmp_path / "out", "--report",
                        tmp_path / "rep", *OPTS], capsys)
    assert code == 0 and "wrote 2 report(s)" in err, err
    pages = sorted(p.relative_to(tmp_path / "rep").as_posix()
                   for p in (tmp_path / "rep").rglob("*.html"))
    assert pages == ["a/s_report.html", "b/s_report.html"]
