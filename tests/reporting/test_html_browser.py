"""The HTML report in headless Chromium at 1400 px and 700 px: every figure decodes, the retention
section comes first, the page never scrolls sideways (wide tables scroll in their own box) and
no table caption is cut.

Skips cleanly where Chromium or the playwright package is absent (only the Python package is
used, with the system's ``chromium``; never ``playwright install``).
"""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from conbots_cli.reporting.report import build_report
from test_retention_report import retention_run

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
        "--disable-component-update", "--disable-sync"]

pytestmark = pytest.mark.skipif(CHROMIUM is None, reason="chromium is not installed")


def test_report_in_chromium_at_two_widths(tmp_path: Path):
    sync_api = pytest.importorskip("playwright.sync_api")
    result = build_report(retention_run(tmp_path / "run"))
    with sync_api.sync_playwright() as playwright:
        browser = playwright.chromium.launch(executable_path=CHROMIUM, args=ARGS)
        try:
            for width in (1400, 700):
                page = browser.new_page(viewport={"width": width, "height": 900})
                page.goto(result.html.resolve().as_uri())
                info = page.evaluate("""() => ({
                    scroll: document.documentElement.scrollWidth,
                    client: document.documentElement.clientWidth,
                    images: [...document.images].map(i => i.complete && i.naturalWidth > 0),
                    widest: Math.max(...[...document.images].map(i => i.getBoundingClientRect().width)),
                    headings: [...document.querySelectorAll('h2')].map(h => h.textContent),
                    captions: [...document.querySelectorAll('.table-caption')].map(
                        c => c.getBoundingClientRect().right <= document.documentElement.clientWidth + 1),
                    pres: [...document.querySelectorAll('pre')].map(p => p.scrollWidth <= p.clientWidth + 1),
                    titles: document.querySelectorAll('h1').length,
                    filled: [...document.images].map(i => i.getBoundingClientRect().width + 2 >= Math.min(
                        document.body.clientWidth - 32, i.naturalWidth * 1.4)),
                })""")
                assert info["scroll"] <= info["client"], f"page scrolls sideways at {width} px"
                assert info["images"] and all(info["images"])
                assert info["widest"] <= width
                assert info["captions"] and all(info["captions"]), f"a table caption runs past the page at {width} px"
                assert all(info["pres"]), f"a raw-text block scrolls sideways at {width} px"  # wrapped instead
                assert info["titles"] == 1
                assert all(info["filled"]), f"a figure fills less than its frame at {width} px"
                headings = info["headings"]
                assert headings.index("Retention test (learner alone)") < headings.index(
                    "Performance under guidance (as trained)")
                page.screenshot(path=str(tmp_path / f"report-{width}.png"), full_page=True)
                assert (tmp_path / f"report-{width}.png").stat().st_size > 10_000
                page.close()
        finally:
            browser.close()
