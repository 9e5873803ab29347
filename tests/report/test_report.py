"""The session report: content, privacy, and the page in a real headless Chromium.

The browser tests need Playwright's Python package and a system Chromium
(``/usr/bin/chromium``, or ``ISOCORRECT_CHROMIUM``); they skip without them, except
under ``ISOCORRECT_REQUIRE_BROWSER=1`` (CI), where that is a failure.
"""

from __future__ import annotations

import os
import re
import shutil
from pathlib import Path

import pytest

from _browser import opened
from _cli import run

ROOT = Path(__file__).resolve().parents[2]
SAMPLE = ROOT / "sample_data" / "knee_60dps.csv"
OPTS = ["--offset-cm", "3", "--arm-length-cm", "40", "--phi-deg", "100", "--offset-sd-cm", "0.4",
        "--phi-sd-deg", "5", "--limb-mass-kg", "4.5", "--limb-com-cm", "20"]
CHROMIUM = os.environ.get("ISOCORRECT_CHROMIUM", "/usr/bin/chromium")
ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
        "--disable-background-networking", "--disable-component-update", "--disable-sync"]


@pytest.fixture(scope="module")
def sample_report(tmp_path_factory):
    out = tmp_path_factory.mktemp("report")
    code, stdout, err = _run_module(["report", SAMPLE, *OPTS, "--out", out])
    assert code == 0, err
    page = out / "knee_60dps_report.html"
    assert stdout.strip() == str(page)
    return page


def _run_module(args):
    import subprocess
    import sys

    env = dict(os.environ, PYTHONPATH=str(ROOT))
    p = subprocess.run([sys.executable, "-m", "isocorrect", *map(str, args)], env=env,
                       capture_output=True, text=True)
    return p.returncode, p.stdout, p.stderr


@pytest.mark.slow
def test_report_is_self_contained(sample_report):
    text = sample_report.read_text(encoding="utf-8")
    assert not re.search(r"""(src|href)\s*=\s*["']?(https?:|//)""", text, re.I)
    assert "<script" not in text.lower()
    assert text.count("data:image/png;base64,") == 3  # the session, extensors, flexors
    for section in ("Ratios", "Torque–angle curves", "Per repetition", "Settings and calibration",
                    "Warnings", "Provenance"):
        assert f"<h2>{section}</h2>" in text
    assert "H:Q conventional" in text and "@media print" in text
    assert text.count("<tr>") - 1 >= 6 + 1  # 6 movements + the ratio row (+ headers)


def test_report_never_shows_the_subject_name(tmp_path, capsys):
    named = tmp_path / "in" / "Doe 10_38_18 AM 60 3 Left 1.csv"
    named.parent.mkdir()
    shutil.copy(SAMPLE, named)
    code, out, err = run(["report", named, *OPTS, "--out", tmp_path / "out"], capsys)
    assert code == 0, err
    pages = list((tmp_path / "out").iterdir())
    assert [p.name for p in pages] == ["10_38_18 AM 60 3 Left 1_report.html"]
    text = re.sub(r"data:image/png;base64,[A-Za-z0-9+/=]+", "", pages[0].read_text("utf-8"))
    assert "Doe" not in text and "Doe" not in out + err
    assert "left" in text  # the side, from the export's name


def test_report_bad_input_and_options(tmp_path, capsys):
    code, _, err = run(["report", tmp_path / "missing.csv", *OPTS, "--out", tmp_path], capsys)
    assert code == 1 and err.count("\n") == 1 and "missing.csv" in err
    code, _, err = run(["report", SAMPLE, *OPTS, "--out", tmp_path, "--involved", "up"], capsys)
    assert code == 2 and "--involved" in err
    bad = tmp_path / "bad.csv"
    bad.write_text("a,b\n1,2\n")
    code, _, err = run(["report", bad, *OPTS, "--out", tmp_path / "o"], capsys)
    assert code == 1 and "bad.csv" in err and not (tmp_path / "o" / "bad_report.html").exists()


def _browser():
    if os.environ.get("ISOCORRECT_REQUIRE_BROWSER") == "1":
        from playwright.sync_api import sync_playwright  # noqa: F401  (must be there)
        assert Path(CHROMIUM).exists(), f"{CHROMIUM} missing"
    pw = pytest.importorskip("playwright.sync_api", reason="Playwright is not installed")
    if not Path(CHROMIUM).exists():
        pytest.skip(f"no Chromium at {CHROMIUM}")
    return pw


@pytest.fixture(scope="module")
def browser_page(sample_report):
    with opened(_browser(), sample_report.as_uri()) as opened_page:
        yield opened_page


@pytest.mark.slow
def test_page_loads_without_console_errors_or_network(browser_page):
    page, problems, requests = browser_page
    assert problems == []
    assert all(u.startswith(("file:", "data:")) for u in requests), requests
    assert page.title().startswith("Isokinetic session report")


def test_every_figure_is_visible(browser_page):
    page, problems, _ = browser_page
    images = page.locator("figure img")
    assert images.count() == 3
    for i in range(images.count()):
        img = images.nth(i)
        img.scroll_into_view_if_needed()
        natural = img.evaluate("e => [e.complete, e.naturalWidth, e.naturalHeight]")
        assert natural[0] and natural[1] > 300 and natural[2] > 100
        box = img.bounding_box()
        assert box["width"] > 600 and box["height"] > 150
        in_view = img.evaluate("""e => { const r = e.getBoundingClientRect();
            return r.top < innerHeight && r.bottom > 0 && r.left >= 0 && r.right <= innerWidth; }""")
        assert in_view
    assert problems == []


def test_layout_of_the_screenshot(browser_page, tmp_path):
    """The page's elements are present, in order, and sized (not compared pixel by pixel)."""
    page, _, _ = browser_page
    shot = tmp_path / "report.png"
    page.screenshot(path=str(shot), full_page=True)
    from PIL import Image

    with Image.open(shot) as im:
        width, height = im.size
    assert width == 1200 and height > 2000
    tops = {}
    for sel in ("header h1", ".facts", "#ratios", "#fig-time", "#fig-ccw", "#fig-cw", "#reps",
                "#provenance-table", "footer"):
        box = page.locator(sel).first.bounding_box()
        assert box is not None, sel
        assert box["width"] > 400 and box["height"] > 10, sel
        assert box["x"] + box["width"] <= width + 1, f"{sel} overflows the page"
        tops[sel] = box["y"]
    assert list(tops) == sorted(tops, key=tops.get)  # in the reading order
    rows = page.locator("#reps tbody tr")
    assert rows.count() == 6
    # provenance: a readable table; the whole JSON record folded beneath it, shown on demand
    prov = page.locator("#provenance-table").inner_text()
    assert "SHA-256" in prov and "isocorrect" in prov
    raw = page.locator("details pre#provenance")
    assert raw.count() == 1 and not raw.is_visible()
    page.locator("details summary").first.click()
    assert raw.is_visible() and '"inputs"' in raw.inner_text()
    ratio = page.locator("#ratios tbody tr").first.inner_text()
    assert "H:Q conventional" in ratio and "normal" in ratio


def test_print_to_pdf(browser_page, tmp_path):
    """Print media: figures stay visible and fit the page width; Chromium makes a PDF."""
    page, problems, _ = browser_page
    page.emulate_media(media="print")
    try:
        for i in range(page.locator("figure img").count()):
            box = page.locator("figure img").nth(i).bounding_box()
            assert box["width"] > 300 and box["height"] > 80
        pdf = tmp_path / "report.pdf"
        page.pdf(path=str(pdf), format="A4", print_background=True)
        data = pdf.read_bytes()
        assert data.startswith(b"%PDF") and len(re.findall(rb"/Type\s*/Page\b", data)) >= 2
    finally:
        page.emulate_media(media="screen")
    assert problems == []
