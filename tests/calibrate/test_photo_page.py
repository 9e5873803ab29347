"""The calibrate-photo page in headless Chromium: clicks in, the CLI's calibration out.

Needs Debian's ``chromium`` and Playwright's Python package (driving the system
browser; no browser download). Skipped with the reason when either is missing,
except under ``ISOCORRECT_REQUIRE_BROWSER=1`` (CI), where that is a failure.
"""

from __future__ import annotations

import importlib.util
import json
import math
from pathlib import Path

import numpy as np
import pytest

from _browser import ARGS, CHROMIUM, need_browser
from _cli import run
from isocorrect.calibrate import points as PT
from isocorrect.calibrate.schema import load_calibration

ROOT = Path(__file__).resolve().parents[2]
_spec = importlib.util.spec_from_file_location("make_photo_sample",
                                               ROOT / "tools" / "make_photo_sample.py")
MPS = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(MPS)


@pytest.fixture(scope="module")
def browser():
    need_browser()
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, args=ARGS)
        yield b
        b.close()


@pytest.fixture
def page(browser):
    ctx = browser.new_context(accept_downloads=True, has_touch=True,
                              viewport={"width": 1400, "height": 1000})
    pg = ctx.new_page()
    errors = []
    pg.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
    pg.on("pageerror", lambda e: errors.append(str(e)))
    requests = []
    pg.on("request", lambda r: requests.append(r.url))
    pg.errors, pg.requests = errors, requests
    yield pg
    ctx.close()


def _open(page, html: Path):
    page.goto(html.as_uri())
    page.wait_for_function("window.IsoPage && window.IsoPage.ready()")


def _make_page(tmp_path, capsys, photos, extra=()):
    out = tmp_path / "page"
    code, stdout, err = run(["calibrate-photo", *photos, "--arm-length-cm", "40", "--out", out,
                             *extra], capsys)
    assert code == 0, err
    return Path(stdout.strip())


def _click(page, xy):
    box = page.locator("#canvas").bounding_box()
    s = page.evaluate("IsoPage.scale()") * box["width"] / page.evaluate(
        "document.getElementById('canvas').width")
    page.mouse.click(box["x"] + xy[0] * s, box["y"] + xy[1] * s)


def _save(page, button):
    with page.expect_download() as dl:
        page.click(button)
    return Path(dl.value.path()).read_text()


@pytest.mark.slow
def test_formula_in_the_page_agrees_with_python(page, tmp_path, capsys):
    html = _make_page(tmp_path, capsys, [ROOT / "sample_data" / "photo" / "knee_rest.png"])
    _open(page, html)
    rng = np.random.default_rng(42)
    for trial in range(60):
        n = int(rng.integers(1, 5))
        specs = []
        for k in range(n):
            mode = ("alpha", "level", "image")[int(rng.integers(0, 3))]
            side = ("right", "left")[int(rng.integers(0, 2))]
            E = float(rng.uniform(0.0, 0.2)) if trial % 7 else float(rng.uniform(0, 0.004))
            pts = MPS.image_points(E=E, phi_deg=float(rng.uniform(-180, 180)),
                                   alpha_deg=float(rng.uniform(-120, 60)),
                                   arm_px=float(rng.uniform(150, 500)), side=side,
                                   roll_deg=float(rng.uniform(-8, 8)))
            noisy = {key: [float(c) for c in np.asarray(v) + rng.normal(0, 1.5, 2)]
                     for key, v in pts.items()}
            specs.append({"name": f"p{k}", "axis": noisy["axis"], "pad": noisy["pad"],
                          "joint": noisy["joint"], "side": side, "unit": "px",
                          "condition": ("rest", "effort")[int(rng.integers(0, 2))],
                          "precision": float(rng.uniform(0.3, 3.0)),
                          "level": [noisy["level1"], noisy["level2"]] if mode == "level" else None,
                          "alpha_deg": float(rng.uniform(-120, 60)) if mode == "alpha" else None,
                          "alpha_sd_deg": float(rng.uniform(0, 1)) if mode == "alpha" else 0.0})
        arm = float(rng.uniform(0.2, 0.6))
        js = page.evaluate("([s, a]) => IsoPoints.calibrationDoc(IsoPoints.calibratePoints(s, a,"
                           " null), 'points', null)", [specs, arm])
        photos = [PT.PhotoPoints(name=s["name"], axis=tuple(s["axis"]), pad=tuple(s["pad"]),
                                 joint=tuple(s["joint"]), precision=s["precision"],
                                 level=None if s["level"] is None else tuple(map(tuple, s["level"])),
                                 alpha_deg=s["alpha_deg"], alpha_sd_deg=s["alpha_sd_deg"],
                                 side=s["side"], condition=s["condition"]) for s in specs]
        py = PT.calibrate_points(photos, arm).to_calibration().to_dict()
        _same(js, py)


def _same(js: dict, py: dict, rel=1e-9):
    for key in ("E", "phi_deg", "d_cm", "arm_length_m"):
        assert js[key] == pytest.approx(py[key], rel=rel, abs=1e-12), key
    np.testing.assert_allclose(np.array(js["cov"]), np.array(py["cov"]), rtol=1e-7, atol=1e-14)
    for key in ("E", "phi_deg", "d_cm"):
        np.testing.assert_allclose(js["interval"][key], py["interval"][key], rtol=1e-9,
                                   atol=1e-12)
    for key in ("photos", "dof", "widened", "E_near_zero", "condition"):
        assert js["fit"][key] == py["fit"][key], key
    assert js["fit"]["chi2"] == pytest.approx(py["fit"]["chi2"], rel=1e-7, abs=1e-9)
    assert js["identifiable"] == py["identifiable"]
    assert js["warnings"] == py["warnings"]
    assert js["anatomy"]["anterior_cm"] == pytest.approx(py["anatomy"]["anterior_cm"], abs=1e-9)


@pytest.mark.slow
@pytest.mark.parametrize("side, E, phi, alpha", [("right", 0.08, 115.0, -40.0),
                                                 ("left", 0.05, -140.0, -75.0),
                                                 ("right", 0.015, 60.0, -90.0)])
def test_clicks_in_calibration_out_equal_to_cli(page, tmp_path, capsys, side, E, phi, alpha):
    pts = MPS.image_points(E=E, phi_deg=phi, alpha_deg=alpha, arm_px=320.0, side=side,
                           axis_px=(420.0, 260.0))
    photo = MPS.draw_photo(tmp_path / "setup.png", pts)
    html = _make_page(tmp_path, capsys, [photo], ["--side", side, "--condition", "effort"])
    text = html.read_text()
    assert "http://" not in text and "https://" not in text  # nothing to fetch
    _open(page, html)
    page.select_option("#alpha-mode", "given")
    page.fill("#alpha", str(alpha))
    page.click("#pt-axis")
    for key in ("axis", "pad", "joint"):
        _click(page, pts[key])
    cal_text = _save(page, "#save-cal")
    points_text = _save(page, "#save-points")
    page_cal = tmp_path / "calibration.json"
    page_cal.write_text(cal_text)
    pfile = tmp_path / "points.toml"
    pfile.write_text(points_text)
    cli_cal = tmp_path / "cli.json"
    code, _, err = run(["estimate-offset", "--method", "points", pfile, "--arm-length-cm", "40",
                        "-o", cli_cal], capsys)
    assert code == 0, err
    a, b = load_calibration(page_cal), load_calibration(cli_cal)
    _same(a.to_dict(), b.to_dict())
    assert a.interval["E"][0] <= E <= a.interval["E"][1]
    lo, hi = a.interval["phi_deg"]
    assert any(lo <= phi + k <= hi for k in (-360, 0, 360))
    assert a.provenance["inputs"]["setup.png"] == b.provenance["inputs"].get(
        "setup.png", a.provenance["inputs"]["setup.png"])
    assert not page.errors, page.errors
    assert all(u.startswith(("file:", "data:", "blob:")) for u in page.requests), page.requests


@pytest.mark.slow
def test_keyboard_and_touch(page, tmp_path, capsys):
    html = _make_page(tmp_path, capsys, [ROOT / "sample_data" / "photo" / "knee_effort.png",
                                         ROOT / "sample_data" / "photo" / "knee_rest.png"],
                      ["--level"])
    _open(page, html)
    page.focus("#canvas")
    page.keyboard.press("1")
    page.keyboard.press("ArrowRight")  # an unset point appears at the centre, then moves
    page.keyboard.press("Shift+ArrowDown")
    axis = page.evaluate("IsoPage.photos[0].pts.axis")
    assert axis == [401, 310]
    page.keyboard.press("Delete")
    assert page.evaluate("IsoPage.photos[0].pts.axis") is None
    box = page.locator("#canvas").bounding_box()
    page.touchscreen.tap(box["x"] + 50, box["y"] + 60)
    got = page.evaluate("IsoPage.photos[0].pts.axis")
    s = page.evaluate("IsoPage.scale()")
    assert got is not None and got[0] == pytest.approx(50 / s, abs=1.5 / s)
    # the level reference is asked for: five points
    assert page.locator("#point-buttons button").count() == 5
    page.keyboard.press("n")
    assert page.evaluate("IsoPage.state.photo") == 1
    page.select_option("#joint", "ankle")
    assert "malleolus" in page.inner_text("#point-help")
    assert not page.errors, page.errors


def test_drag_refines_a_point(page, tmp_path, capsys):
    html = _make_page(tmp_path, capsys, [ROOT / "sample_data" / "photo" / "knee_effort.png"])
    _open(page, html)
    box = page.locator("#canvas").bounding_box()
    s = page.evaluate("IsoPage.scale()")
    for x, y in ((100, 100), (300, 200), (108, 96)):  # the joint centre close to the axis
        page.mouse.click(box["x"] + x, box["y"] + y)
    pts = page.evaluate("IsoPage.photos[0].pts")
    assert pts["joint"][0] == pytest.approx(108 / s, abs=1 / s)  # placed, not grabbing the axis
    assert pts["axis"][0] == pytest.approx(100 / s, abs=1 / s)
    page.mouse.move(box["x"] + 99, box["y"] + 101)  # all set: a press near the axis grabs it
    page.mouse.down()
    page.mouse.move(box["x"] + 130, box["y"] + 90, steps=5)
    page.mouse.up()
    p = page.evaluate("IsoPage.photos[0].pts")
    assert p["axis"][0] == pytest.approx(130 / s, abs=1.5 / s)
    assert p["axis"][1] == pytest.approx(90 / s, abs=1.5 / s)
    assert p["joint"] == pts["joint"] and p["pad"] == pts["pad"]
    assert not page.errors, page.errors


@pytest.mark.slow
def test_page_refuses_points_that_cannot_pin_the_offset(page, tmp_path, capsys):
    html = _make_page(tmp_path, capsys, [ROOT / "sample_data" / "photo" / "knee_effort.png"],
                      ["--precision-px", "8"])
    _open(page, html)
    for xy in ((330, 260), (400, 300), (320, 235)):  # a short arm, coarse clicks
        _click(page, xy)
    page.click("#save-cal")
    assert "Not saved" in page.inner_text("#status")
    page.check("#force")
    doc = json.loads(_save(page, "#save-cal"))
    assert doc["identifiable"] is False and doc["warnings"]
    assert not page.errors, page.errors


def test_sample_page_numbers_match_the_bundled_points(page, tmp_path, capsys):
    """The bundled sample, clicked at its drawn points, reproduces the documented numbers."""
    import tomllib

    spec = tomllib.loads((ROOT / "sample_data" / "photo" / "knee_points.toml").read_text())
    ph = next(p for p in spec["photo"] if p["condition"] == "effort")
    html = _make_page(tmp_path, capsys, [ROOT / "sample_data" / "photo" / ph["name"]],
                      ["--condition", "effort", "--alpha-deg", str(ph["alpha_deg"]),
                       "--precision-px", "1"])
    _open(page, html)
    for key in ("axis", "pad", "joint_centre"):
        _click(page, ph[key])
    res = page.evaluate("IsoPoints.numbers(IsoPage.compute().chosen)")
    assert res["E"] == pytest.approx(0.09, abs=0.01)
    assert math.isclose(res["phi_deg"], 110.0, abs_tol=7.0)
    assert not page.errors, page.errors
