"""The system Chromium for page tests, driven by Playwright (no browser download).

``need_browser()`` skips a test when Playwright or Chromium is missing, except under
``ISOCORRECT_REQUIRE_BROWSER=1`` (CI), where that is a failure.
"""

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
