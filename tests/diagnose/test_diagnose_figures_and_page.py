"""The diagnose figures and page a scientist reads.

- The residual figure's binned mean and standard error, checked against a computation by
  hand (numpy) on a synthetic residual with a leftover of one noise SD in one cell; that
  leftover stands clear of zero in the figure (its error bar does not reach zero).
- report.html shows the whiteness test (statistic, effective n, pass/fail), why the ladder
  stopped and any tie (with the runs that would separate the candidates), with the values
  the diagnosis carries; ``diagnose --report`` writes the same values as its ``--json``.
- The page in a real headless Chromium: every figure loads and is visible (skipped without
  Playwright or Chromium, except under ``ISOCORRECT_REQUIRE_BROWSER=1``).
"""

from __future__ import annotations

import html
import json
import re

import numpy as np
import pytest

from _browser import ARGS, CHROMIUM, need_browser
from _cli import run as run_cli
from isocorrect import Model, SimulationSpec, simulate_session
from isocorrect.diagnose.compare import compare_model
from isocorrect.diagnose.diagnose import residual_test
from isocorrect.diagnose.noise import NoiseFloor
from isocorrect.diagnose.plots import binned_residual, png_bytes, residual_vs_angle
from isocorrect.diagnose.report import STOP_WORDS, write_report
from isocorrect.diagnose.run import run_from_session
from isocorrect.io.session import session_from_frame

TRUTH = Model("offset+strap", E=0.08, phi_deg=100, strap_k_n_per_m=700, strap_angle_deg=-90)
SPEC = dict(reps=3, noise_nm=0.2, lowpass_hz=15.0, speeds_dps=[60], torques_nm=[10, 30],
            seed=31)


@pytest.fixture(scope="module")
def small_run():
    df = simulate_session(TRUTH, SimulationSpec(**SPEC))
    s = session_from_frame(df)
    s.provenance = {}
    return run_from_session(s)


# -- binned mean and standard error -----------------------------------------------------

def _by_hand(run, resid, sd, tau, width):
    """{(direction, speed, level, bin lower edge): (n, mean, se)} with plain numpy."""
    out = {}
    a = run.alpha_deg
    lo = np.floor(a.min() / width) * width
    edges = np.arange(lo, np.ceil(a.max() / width) * width + width / 2, width)
    idx = np.clip(np.searchsorted(edges, a, side="right") - 1, 0, edges.size - 2)
    speed = np.where(run.direction == "iso", 0.0, run.speed_dps)  # isometric: no speed
    for d in sorted(set(run.direction) - {"rest"}):
        for sp in np.unique(speed[run.direction == d]):
            for lv in np.unique(run.torque_level_nm[run.direction == d]):
                for b in range(edges.size - 1):
                    k = (run.direction == d) & (speed == sp) & \
                        (run.torque_level_nm == lv) & (idx == b)
                    n = int(k.sum())
                    if n:
                        out[(d, float(sp), float(lv), float(edges[b]))] = (
                            n, resid[k].sum() / n, sd / np.sqrt(max(n / tau, 1.0)))
    return out


@pytest.mark.parametrize("tau, width", [(1.0, 15.0), (3.5, 10.0)])
def test_binned_mean_and_se_match_a_computation_by_hand(small_run, tau, width):
    run = small_run
    rng = np.random.default_rng(int(tau * 10 + width))
    sd = 0.2
    resid = rng.normal(0.0, sd, len(run))
    cell = (run.direction == "con") & (run.torque_level_nm == 10) & \
        (run.alpha_deg >= -45) & (run.alpha_deg < -30)
    resid[cell] += sd  # a leftover of one noise SD
    noise = NoiseFloor(sd_nm=sd, method="repeat", n_pairs=100, tau=tau)
    t = binned_residual(run, resid, noise, width)
    hand = _by_hand(run, resid, sd, tau, width)
    assert len(t) == len(hand) > 10
    for _, r in t.iterrows():
        n, mean, se = hand[(r["direction"], float(r["speed_dps"]), float(r["torque_level_nm"]),
                            float(r["angle_lo_deg"]))]
        assert r["n"] == n
        assert r["mean_nm"] == pytest.approx(mean, abs=1e-12)
        assert r["se_nm"] == pytest.approx(se, rel=1e-12)
        assert r["angle_mid_deg"] == pytest.approx(r["angle_lo_deg"] + width / 2)


def _errorbars(fig):
    """(x, y, yerr) of every error-bar series in the figure."""
    from matplotlib.container import ErrorbarContainer

    out = []
    for ax in fig.axes:
        for c in ax.containers:
            if isinstance(c, ErrorbarContainer):
                line = c.lines[0]
                seg = c.lines[2][0].get_segments()
                err = np.array([abs(s[1][1] - s[0][1]) / 2 for s in seg])
                out.append((ax, line.get_xdata(), line.get_ydata(), err))
    return out


def test_a_leftover_of_one_noise_sd_stands_clear_of_zero_in_the_figure(small_run):
    run = small_run
    rng = np.random.default_rng(5)
    sd = 0.2
    resid = rng.normal(0.0, sd, len(run))
    cell = (run.direction == "ecc") & (run.torque_level_nm == 30) & \
        (run.alpha_deg >= -60) & (run.alpha_deg < -45)
    resid[cell] += sd
    noise = NoiseFloor(sd_nm=sd, method="repeat", n_pairs=100, tau=3.0)
    fig = residual_vs_angle(run, resid, noise, "synthetic")
    bars = _errorbars(fig)
    assert len(bars) == 4  # 2 torque levels × 2 directions
    hits = [(x, y, e) for _, xs, ys, es in bars for x, y, e in zip(xs, ys, es)
            if -60 < x < -45 and abs(y - sd) < 0.3 * sd]
    assert len(hits) == 1
    x, y, e = hits[0]
    assert y - 2 * e > 0  # the mean minus two standard errors is still above zero
    # elsewhere the means sit inside the noise band
    others = [y for _, xs, ys, _ in bars for x, y in zip(xs, ys) if not -60 < x < -45]
    assert max(abs(v) for v in others) < sd
    # the y axis shows the band and the leftover (the scatter does not squash them)
    for ax in fig.axes:
        if ax.get_visible() and ax.axison:
            lo, hi = ax.get_ylim()
            assert hi >= 1.5 * sd and hi < 6 * sd and lo == pytest.approx(-hi)
    assert png_bytes(fig).startswith(b"\x89PNG")


def test_a_bare_noise_sd_is_still_accepted(small_run):
    resid = np.zeros(len(small_run))
    fig = residual_vs_angle(small_run, resid, 0.2, "zero")
    assert all(np.allclose(y, 0.0) for _, _, y, _ in _errorbars(fig))
    png_bytes(fig)


# -- the page ---------------------------------------------------------------------------

@pytest.fixture(scope="module")
def page_with_tie(small_run, tmp_path_factory):
    comp = compare_model(small_run, Model("offset"))
    stop = {"reason": "tie", "steps_limit": 4, "strong_delta_bic": -10.0,
            "tie_delta_bic": 10.0, **residual_test(comp),
            "tie": [{"effect": "torque_gain", "variant": "", "delta_bic": -123.4,
                     "identified_by": "reference-torque holds at two torque levels"},
                    {"effect": "strap", "variant": "", "delta_bic": -118.9,
                     "identified_by": "runs at two speeds"}]}
    folder = tmp_path_factory.mktemp("page")
    out = write_report(folder, small_run, [("offset", comp)], prov={"command": "diagnose"},
                       summary=["offset: something"], stop=stop)
    return out, comp, stop


def _section(text, ident):
    m = re.search(rf'<section id="{ident}">(.*?)</section>', text, re.S)
    assert m, ident
    return html.unescape(m.group(1))


def test_the_page_shows_whiteness_stop_and_tie(page_with_tie):
    out, comp, stop = page_with_tie
    text = out.read_text(encoding="utf-8")
    white = _section(text, "whiteness")
    w = comp.whiteness
    assert f"{w['q']:.4g}" in white and f"{w['n']} (one in {w['step']})" in white
    assert f"<td>{round(comp.noise.n_eff(len(comp.residual_nm)))}</td>" in white
    sw = stop["whiteness"]
    assert f"{sw['q']:.4g}" in white and f"<td>{round(stop['n_eff'])}</td>" in white
    assert "stopping rule" in white and "FAIL" in white  # the strap is missing: not white
    assert not stop["white"]
    why = _section(text, "stop")
    assert STOP_WORDS["tie"] in why and f"{stop['rms_over_noise']:.3g}" in why
    tie = _section(text, "tie")
    for t in stop["tie"]:
        assert t["effect"] in tie and t["identified_by"] in tie and f"{t['delta_bic']:.4g}" in tie
    assert text.count("<figure><img") == 2


def test_a_page_without_a_tie_says_so(small_run, tmp_path):
    comp = compare_model(small_run, TRUTH, fixed=["strap_angle_deg"])
    stop = {"reason": "explained", "steps_limit": 4, "strong_delta_bic": -10.0,
            "tie_delta_bic": 10.0, **residual_test(comp), "tie": None}
    out = write_report(tmp_path / "r", small_run, [("offset+strap", comp)],
                       prov={"command": "diagnose"}, stop=stop)
    text = out.read_text(encoding="utf-8")
    assert "No tie" in _section(text, "tie")
    assert STOP_WORDS["explained"] in _section(text, "stop")
    assert ("pass" in _section(text, "whiteness")) == bool(stop["white"])


def test_compare_report_has_the_whiteness_table_but_no_stop(small_run, tmp_path):
    comp = compare_model(small_run, Model("offset"))
    out = write_report(tmp_path / "c", small_run, [("offset", comp)], prov={"command": "compare"})
    text = out.read_text(encoding="utf-8")
    assert '<section id="whiteness">' in text and '<section id="stop">' not in text


@pytest.mark.slow
def test_diagnose_report_carries_the_json_values(tmp_path, capsys):

    path = tmp_path / "run.csv"
    code, _, err = run_cli(["simulate", "-o", path, "--effects", "offset,strap",
                            "--set", "E=0.08", "--set", "phi_deg=100",
                            "--set", "strap_k_n_per_m=700", "--set", "strap_angle_deg=-90",
                            "--speed-dps", "60", "--torque-nm", "10", "--torque-nm", "30",
                            "--reps", "3", "--noise-nm", "0.2", "--seed", "32"], capsys)
    assert code == 0, err
    code, out, err = run_cli(["diagnose", path, "--steps", "1", "--folds", "3", "--json",
                              "--report", tmp_path / "rep"], capsys)
    assert code == 0, err
    stop = json.loads(out)["stop"]
    text = (tmp_path / "rep" / "report.html").read_text(encoding="utf-8")
    assert STOP_WORDS[stop["reason"]] in _section(text, "stop")
    white = _section(text, "whiteness")
    assert f"{stop['whiteness']['q']:.4g}" in white
    assert f"<td>{round(stop['n_eff'])}</td>" in white
    assert ("No tie" in _section(text, "tie")) == (stop["tie"] is None)


# -- in a browser -----------------------------------------------------------------------


@pytest.mark.slow
def test_the_page_in_chromium_shows_every_figure(page_with_tie, tmp_path):
    need_browser()
    from playwright.sync_api import sync_playwright

    out, _, _ = page_with_tie
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=ARGS)
        try:
            page = browser.new_page(viewport={"width": 1200, "height": 900})
            problems, requests = [], []
            page.on("console", lambda m: problems.append(m.text) if m.type == "error" else None)
            page.on("pageerror", lambda e: problems.append(str(e)))
            page.on("request", lambda r: requests.append(r.url))
            page.goto(out.as_uri(), wait_until="load")
            images = page.locator("figure img")
            assert images.count() == 2
            for i in range(images.count()):
                img = images.nth(i)
                img.scroll_into_view_if_needed()
                done, w, h = img.evaluate("e => [e.complete, e.naturalWidth, e.naturalHeight]")
                assert done and w > 300 and h > 200
                box = img.bounding_box()
                assert box["width"] > 400 and box["height"] > 150
                assert box["x"] >= 0 and box["x"] + box["width"] <= 1201
            for ident in ("stop", "tie", "whiteness"):
                box = page.locator(f"#{ident}").bounding_box()
                assert box is not None and box["height"] > 20, ident
            assert "torque_gain" in page.locator("#tie").inner_text()
            page.screenshot(path=str(tmp_path / "page.png"), full_page=True)
            assert (tmp_path / "page.png").stat().st_size > 10_000
        finally:
            browser.close()
    assert problems == []
    assert all(u.startswith(("file:", "data:")) for u in requests), requests
