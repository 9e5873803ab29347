"""The system Chromium for page tests, driven by Playwright (no browser download).

``need_browser()`` skips a test when Playwright or Chromium is missing, except under
``ISOCORRECT_REQUIRE_BROWSER=1`` (CI), where that is a failure.
"""

import contextlib
import os
import shutil
from pathlib import Path

import pytest

CHROMIUM = os.environ.get("ISOCORRECT_CHROMIUM") or shutil.which("chromium") or \
    ("/usr/bin/chromium" if Path("/usr/bin/chromium").exists() else None)
ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
        "--disable-background-networking", "--disable-component-update", "--disable-sync"]


def need_browser():
    """Skip (or, under ISOCORRECT_REQUIRE_BROWSER=1, fail) without Playwright or Chromium."""
    why = None
    try:
        import playwright.sync_api  # noqa: F401
    except ImportError:
        why = "Playwright's Python package is not installed (pip install playwright)"
    if why is None and CHROMIUM is None:
        why = "no chromium on PATH (apt-get install -y chromium)"
    if why is not None:
        if os.environ.get("ISOCORRECT_REQUIRE_BROWSER") == "1":
            pytest.fail(f"browser required (ISOCORRECT_REQUIRE_BROWSER=1): {why}")
        pytest.skip(why)


@contextlib.contextmanager
def opened(sync_api, url: str, viewport=(1200, 900)):
    """A page of the system Chromium at ``url`` (``sync_api``: ``playwright.sync_api``).

    Yields
    ------
    (page, problems, requests)
        ``problems`` gathers the console's errors and warnings and the page's uncaught errors,
        ``requests`` every URL the page asked for.
    """
    with sync_api.sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=ARGS)
        page = browser.new_page(viewport={"width": viewport[0], "height": viewport[1]})
        problems, requests = [], []
        page.on("console", lambda m: problems.append(m.text) if m.type in ("error", "warning")
                else None)
        page.on("pageerror", lambda e: problems.append(str(e)))
        page.on("request", lambda r: requests.append(r.url))
        page.goto(url, wait_until="load")
        try:
            yield page, problems, requests
        finally:
            browser.close()
