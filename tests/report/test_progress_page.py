"""The progress page of the real CON-TREX visits (the 60 °/s files of both test days, each day
corrected with a calibration of its own) in headless Chromium: it loads without console errors
or network, shows a plot per side and muscle, the changes, the call the correction changes, and
what each visit assumed."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from _browser import need_browser, opened
from _cli import run

#: The 60 °/s concentric files of both days: (name, day's calibration).
DAYS = {"early": (["CTM905.CTM", "CTM914.CTM"], ["--E", "0.02", "--phi-deg", "140"]),
        "late": (["CTM380.CTM", "CTM389.CTM"], ["--E", "0.10", "--phi-deg", "140"])}
SD = ["--arm-length-cm", "40", "--E-sd", "0.005", "--phi-sd-deg", "4"]


@pytest.fixture(scope="module")
def progress_page(tmp_path_factory):
    from conftest import real_data_dir
    from isocorrect.cli.main import main

    real = real_data_dir() / "contrex"
    root = tmp_path_factory.mktemp("progress_page")
    for day, (names, calibration) in DAYS.items():
        src = root / "in" / day
        src.mkdir(parents=True)
        for n in names:
            shutil.copy(real / n, src / n)
        try:
            main(["-q", "apply", str(src), *calibration, *SD, "--out", str(root / "out" / day)])
        except SystemExit as exc:
            assert exc.code == 0
    return root


def test_progress_writes_the_page_and_names_each_visit_set_up(progress_page, capsys):
    code, out, err = run(["progress", progress_page / "out", "--patient", "--report",
                          progress_page / "rep"], capsys)
    assert code == 0, err
    page = (progress_page / "rep" / "progress.html").read_text(encoding="utf-8")
    assert "E = 0.020" in page and "E = 0.100" in page  # each visit's own calibration
    assert page.count("SHA-256 ") == 4 and "Provenance" in page
    assert "http://" not in page and "https://" not in page
    assert page.count("<figure") == 4  # left/right × extensor/flexor at 60 °/s
    assert "jonni" not in page.lower()
    # the set-ups differ: the two visits' calibrations are not shared
    assert "2024-10-29 (baseline)" in page
    # the set-up moved: the page says the correction changes a call, first
    assert page.index("call-changes") < page.index("<figure")


def test_visits_in_folders_of_their_own_are_one_patient_only_when_told(progress_page, capsys):
    code, out, err = run(["progress", progress_page / "out", "--json"], capsys)
    assert code == 0 and "--patient" in err
    assert '"changes": []' in out


@pytest.fixture(scope="module")
def browser(progress_page):
    need_browser()
    import playwright.sync_api as sync_api

    from isocorrect.study.progress import progress, read_visits
    from isocorrect.report.progress_page import write_progress_page

    path = write_progress_page(progress(read_visits(progress_page / "out", one_subject=True)),
                               progress_page / "page")
    with opened(sync_api, Path(path).as_uri()) as opened_page:
        yield opened_page


def test_the_page_renders_without_console_errors_or_network(browser):
    page, problems, requests = browser
    assert problems == []
    assert all(u.startswith(("file:", "data:")) for u in requests), requests
    assert page.title().startswith("Progress across visits")
    images = page.locator("figure img")
    assert images.count() == 4
    for i in range(images.count()):
        done, width, height = images.nth(i).evaluate(
            "e => [e.complete, e.naturalWidth, e.naturalHeight]")
        assert done and width > 300 and height > 150
    rows = page.locator("#changes tbody tr")
    assert rows.count() >= 4
    text = page.locator("#changes").inner_text()
    assert "peak torque" in text and "2024-10-29 → 2025-08-21" in text
    assert page.locator("#visits tbody tr").count() == 4


def test_the_page_prints(browser, tmp_path):
    page, problems, _ = browser
    pdf = tmp_path / "progress.pdf"
    page.pdf(path=str(pdf), format="A4")
    assert pdf.stat().st_size > 20_000 and problems == []
