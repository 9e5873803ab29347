"""Screenshot of the bundled sample's session report (docs/images/report.png).

Needs Playwright's Python package and a system Chromium:
``python docs/examples/report_screenshot.py [CHROMIUM]`` from the project root.
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
from pathlib import Path

from playwright.sync_api import sync_playwright

ROOT = Path(__file__).resolve().parents[2]
ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
        "--disable-background-networking", "--disable-component-update", "--disable-sync"]


def main(chromium: str = "/usr/bin/chromium") -> None:
    with tempfile.TemporaryDirectory() as tmp:
        subprocess.run([sys.executable, "-m", "isocorrect", "report",
                        str(ROOT / "sample_data" / "knee_60dps.csv"), "--offset-cm", "3",
                        "--arm-length-cm", "40", "--phi-deg", "100", "--offset-sd-cm", "0.4",
                        "--phi-sd-deg", "5", "--limb-mass-kg", "4.5", "--limb-com-cm", "20",
                        "--out", tmp], check=True, cwd=ROOT)
        page_file = Path(tmp) / "knee_60dps_report.html"
        with sync_playwright() as p:
            browser = p.chromium.launch(executable_path=chromium, args=ARGS)
            page = browser.new_page(viewport={"width": 1200, "height": 1700})
            page.goto(page_file.as_uri())
            page.screenshot(path=str(ROOT / "docs" / "images" / "report.png"))
            browser.close()


if __name__ == "__main__":
    main(*sys.argv[1:])
