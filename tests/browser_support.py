"""What the browser tests share: Debian's Chromium through Playwright (its launch arguments;
skip locally, fail under ``CI`` when either is missing), how a served page's sliders, plots
and metrics are found, and which page errors are forgiven (only the logged upstream race).
"""

from __future__ import annotations

import os
import shutil
import time
from pathlib import Path

import pytest

CHROMIUM = os.environ.get("WORKBENCH_CHROMIUM", "/usr/bin/chromium")
ARGS = ["--no-sandbox", "--disable-gpu", "--enable-unsafe-swiftshader",
        "--disable-background-networking", "--disable-component-update", "--disable-sync",
        "--no-first-run"]
TIMEOUT_MS = 60_000
OUT = Path(__file__).resolve().parents[1] / "test-output"
"""Screenshots of the browser tests."""


def require_browser():
    missing = []
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        missing.append("the playwright package (pip install playwright)")
        sync_playwright = None
    if not (Path(CHROMIUM).exists() or shutil.which(CHROMIUM)):
        missing.append(f"chromium at {CHROMIUM} (apt-get install chromium)")
    if missing:
        why = "browser test needs " + " and ".join(missing)
        if os.environ.get("CI"):
            pytest.fail(why)
        pytest.skip(why)
    return sync_playwright


def number_box(page, label: str):
    """The number text box beside a slider, found from the slider's label."""
    return page.locator(f"xpath=//label[normalize-space(text())='{label}']"
                        "/ancestor::div[contains(@class,'mantine-Flex-root')][1]"
                        "//input[contains(@class,'NumberInput-input')]").first


def labelled_input(page, label: str, kind: str = "checkbox"):
    """The input of type ``kind`` of a control, found from its label (a checkbox's)."""
    return page.locator(f"xpath=//label[normalize-space(text())='{label}']"
                        "/ancestor::div[contains(@class,'mantine-Flex-root')][1]"
                        f"//input[@type='{kind}']").first


def slider_thumb(page, label: str):
    """A slider's thumb (role ``slider``; ``aria-disabled`` when the slider is), found from
    the slider's label. (viser's number box beside a slider is never disabled in the page:
    the server refuses what it sends instead.)"""
    return page.locator(f"xpath=//label[normalize-space(text())='{label}']"
                        "/ancestor::div[contains(@class,'mantine-Flex-root')][1]"
                        "//*[@role='slider']").first


SHOWN_TAB = """title => !!document.querySelector(
    `[data-dock-strip] [role="tab"][title="${title}"][aria-selected="true"]`)"""
"""Whether the page shows the results panel's tab ``title``."""


PLOT_DATA = """() => Array.from(document.querySelectorAll('.js-plotly-plot'))
    .map(gd => JSON.stringify((gd.data || []).map(d => d.y))).join('|')"""


METRICS = """() => Array.from(document.querySelectorAll('table'))
    .filter(t => t.textContent.includes('overshoot')).map(t => t.textContent).join('|')"""


PLOTLY_LOG = """(() => { let P; window.__plotlyLog = [];
  Object.defineProperty(window, 'Plotly', { configurable: true, get() { return P; },
    set(v) { P = v; for (const name of ['purge', 'react', 'newPlot']) { const f = v[name];
      v[name] = function (gd, ...a) {
        window.__plotlyLog.push([performance.now() | 0, name, !!(gd && gd.isConnected),
                                 (a[1] && a[1].height) | 0, (a[0] || []).length]);
        return f.call(this, gd, ...a); }; } } }); })()"""
"""Installed before the page loads: a log of plotly.js calls (time ms, call, node attached,
height, traces), printed when a test finds a script error."""


def plotly_log(page) -> list:
    try:
        return page.evaluate("() => window.__plotlyLog")
    except Exception as exc:  # the page is gone; the error list still speaks
        return [repr(exc)]


UPSTREAM_PURGE_RACE = "reading '_redrawFromAutoMarginCount'"
"""viser's client draws a plot (Plotly.react) while the page is still laying out its docked
panels, then remounts the panel and purges the old node; plotly.js's draw of that node is
still pending and throws this on the detached node. The remounted plot draws normally."""


def script_errors(errors: list[str], log: list) -> list[str]:
    """The page errors, less the upstream purge race — and that only when the plotly log
    shows it: a detached node purged, and a later draw of the full figure (height > 0)."""
    purged = [i for i, e in enumerate(log) if e[1] == "purge" and e[2] is False]
    redrawn = bool(purged) and any(e[1] == "react" and e[2] and e[3] > 0
                                   for e in log[purged[0]:])
    return [e for e in errors if not (redrawn and UPSTREAM_PURGE_RACE in e)]


def wait_until(predicate, timeout_s: float, what: str) -> None:
    deadline = time.monotonic() + timeout_s
    while not predicate():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out waiting for {what}")
        time.sleep(0.1)
