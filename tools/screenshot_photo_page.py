"""Take the docs' screenshot of the calibrate-photo page on the bundled sample photo.

``PYTHONPATH=. python tools/screenshot_photo_page.py [chromium]`` writes
``docs/images/photo-page.png``: the page made by ``isocorrect calibrate-photo``
on ``sample_data/photo/knee_effort.png``, with the points of
``sample_data/photo/knee_points.toml`` clicked, in headless Chromium driven by
Playwright (the system browser; nothing is downloaded).
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
        "--disable-background-networking", "--disable-component-update", "--disable-sync"]


def main(chromium: str = "/usr/bin/chromium") -> None:
    from playwright.sync_api import sync_playwright

    spec = tomllib.loads((ROOT / "sample_data/photo/knee_points.toml").read_text())
    ph = next(p for p in spec["photo"] if p["condition"] == "effort")
    with tempfile.TemporaryDirectory() as tmp:
        subprocess.run([sys.executable, "-m", "isocorrect", "calibrate-photo",
                        str(ROOT / "sample_data/photo" / ph["name"]), "--arm-length-cm",
                        str(spec["arm_length_cm"]), "--out", tmp, "--condition", "effort",
                        "--alpha-deg", str(ph["alpha_deg"]), "--precision-px",
                        str(spec["precision"])], check=True, cwd=ROOT)
        with sync_playwright() as p:
            browser = p.chromium.launch(executable_path=chromium, args=ARGS)
            page = browser.new_page(viewport={"width": 1280, "height": 820})
            page.goto((Path(tmp) / "photo-calibration.html").as_uri())
            page.wait_for_function("window.IsoPage && window.IsoPage.ready()")
            page.select_option("#alpha-mode", "given")
            page.fill("#alpha", str(ph["alpha_deg"]))
            box = page.locator("#canvas").bounding_box()
            scale = page.evaluate("IsoPage.scale()")
            for key in ("axis", "pad", "joint_centre"):
                x, y = ph[key]
                page.mouse.click(box["x"] + x * scale, box["y"] + y * scale)
            out = ROOT / "docs/images/photo-page.png"
            out.parent.mkdir(parents=True, exist_ok=True)
            page.screenshot(path=str(out), full_page=True)
            browser.close()
    print(out)


if __name__ == "__main__":
    main(*sys.argv[1:])
