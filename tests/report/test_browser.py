"""A generated report opened in a real browser: headless Chromium driven by Playwright.

Playwright drives the system's Chromium (``/usr/bin/chromium``, Debian's ``chromium``
package, which ``.ci/run`` installs when it is missing) through ``executable_path``: no
browser of its own is downloaded. The page is opened at 1280 x 800 and must

* load every image (``naturalWidth > 0``),
* log no console error and raise no page error,
* make no request outside the report folder (every request is checked, and any other is
  aborted before it leaves),
* not overflow sideways,
* show in its summary exactly the numbers of each run's ``metrics.json`` (as printed, 3
  significant digits) and of the report's own analysis for the rest.

Outside CI (``CI`` unset) the test is skipped when Playwright or Chromium is missing; in CI
it fails instead, so the check cannot silently go away.
"""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path
from urllib.parse import unquote, urlparse

import pytest

from sphval.report.analysis import convergence_families, diagnostics_summary, fitted_order, self_convergence
from sphval.report.data import scan_runs

from test_report import EXPERIMENT

CHROMIUM = os.environ.get("SPHVAL_CHROMIUM", "/usr/bin/chromium")
# flags known to work as root in a container, without network or GPU; Playwright adds
# --headless itself and starts every launch with a fresh temporary profile (--user-data-dir)
CHROMIUM_ARGS = ["--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                 "--disable-background-networking", "--disable-component-update",
                 "--disable-sync"]
VIEWPORT = {"width": 1280, "height": 800}


def _require(condition: bool, why: str) -> None:
    if condition:
        return
    if os.environ.get("CI"):
        pytest.fail(f"{why} (required in CI: .ci/run installs it)")
    pytest.skip(why)


@pytest.fixture(scope="module")
def sync_playwright():
    try:
        from playwright.sync_api import sync_playwright as sp
    except ImportError:
        sp = None
    _require(sp is not None, "playwright is not installed (pip install -e '.[browser]')")
    _require(Path(CHROMIUM).is_file() or shutil.which(CHROMIUM) is not None,
             f"no Chromium at {CHROMIUM} (apt-get install -y chromium)")
    return sp


@pytest.fixture(scope="module")
def built(report) -> Path:
    """The tiny sweep's report (conftest.py), the one test_report.py reads as text."""
    return report[0]


@pytest.fixture(scope="module")
def page_state(sync_playwright, built, tmp_path_factory):
    """Open the report once; everything the tests look at, gathered while it loads."""
    folder = built.parent.resolve()
    requests, outside, console, errors = [], [], [], []

    def route(r):
        url = r.request.url
        requests.append(url)
        if _inside(url, folder):
            r.continue_()
        else:
            outside.append(url)
            r.abort()

    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
        try:
            page = browser.new_page(viewport=VIEWPORT)
            page.route("**/*", route)
            page.on("console", lambda m: console.append(m) if m.type == "error" else None)
            page.on("pageerror", lambda e: errors.append(str(e)))
            page.goto(built.resolve().as_uri(), wait_until="load")
            images = page.eval_on_selector_all(
                "img", "els => els.map(e => [e.getAttribute('src'), e.complete, e.naturalWidth])")
            numbers = page.eval_on_selector_all(
                "#summary [data-metric]",
                "els => els.map(e => [e.dataset.key, e.dataset.metric, e.textContent.trim()])")
            widths = page.evaluate("[document.documentElement.scrollWidth, window.innerWidth]")
            shot = tmp_path_factory.mktemp("screenshot") / "top.png"
            page.screenshot(path=str(shot))  # the viewport: what is above the fold
        finally:
            browser.close()
    return {"requests": requests, "outside": outside, "console": console, "errors": errors,
            "images": images, "numbers": numbers, "widths": widths, "screenshot": shot}


def _inside(url: str, folder: Path) -> bool:
    u = urlparse(url)
    if u.scheme in ("data", "about"):
        return True
    if u.scheme != "file":
        return False
    return Path(unquote(u.path)).resolve().is_relative_to(folder)


def test_every_image_loads(page_state):
    images = page_state["images"]
    assert len(images) >= 6
    bad = [src for src, complete, width in images if not complete or width <= 0]
    assert not bad, f"images that did not load: {bad}"


def test_no_console_errors(page_state):
    assert not page_state["errors"], page_state["errors"]
    assert not page_state["console"], [m.text for m in page_state["console"]]


def test_no_request_leaves_the_report_folder(page_state):
    assert page_state["requests"], "no request was seen at all"
    assert not page_state["outside"], page_state["outside"]


def test_no_horizontal_overflow_at_1280(page_state):
    scroll, inner = page_state["widths"]
    assert inner == VIEWPORT["width"]
    assert scroll <= inner, f"the page is {scroll} px wide in a {inner} px window"


def test_screenshot_of_the_top(page_state):
    shot = page_state["screenshot"]
    assert shot.stat().st_size > 10_000  # a real rendering, not a blank page
    if os.environ.get("SPHVAL_SCREENSHOT_DIR"):  # keep it to look at
        shutil.copy(shot, Path(os.environ["SPHVAL_SCREENSHOT_DIR"]) / "report-top.png")


def _expected(run, metric: str):
    """The value behind one summary number: metrics.json where it is stored, else the
    report's analysis of the run's time series."""
    m = json.loads((run.path / "metrics.json").read_text())
    summary = m.get("summary") or {}
    if metric in ("front_rms_Z", "front_rms_Z_shifted", "best_shift_T"):
        return summary[metric]
    if metric == "analytical_Z_rms":
        return m["analytical"]["by_estimator"][run.default_estimator]["Z_rms"]
    if metric == "peak_ratio":
        return m["impact"]["force"]["peak_ratio"]
    if metric == "probe_rms_m_per_s":
        return m["impact"]["velocity"]["rms_m_per_s"]
    if metric == "at_rest_speed_ratio":
        return diagnostics_summary(run)["at_rest_speed_ratio"]
    raise AssertionError(f"unexpected metric {metric!r} in the summary")


def test_summary_numbers_equal_metrics_json(page_state, tiny_cache):
    completed, _, _ = scan_runs(tiny_cache, EXPERIMENT)
    runs = {r.key: r for r in completed}
    numbers = page_state["numbers"]
    seen = {metric for _, metric, _ in numbers}
    # the tiny sweep has Martin & Moyce runs, a shallow-water case, tanks at rest and three
    # resolutions of one configuration: each kind of headline number is shown
    assert {"front_rms_Z", "front_rms_Z_shifted", "best_shift_T", "analytical_Z_rms",
            "at_rest_speed_ratio", "observed_order"} <= seen, seen
    for key, metric, shown in numbers:
        if metric == "observed_order":
            fam = next(f for f in convergence_families(completed)
                       if any(r.key == key for r in f.runs))
            sc = self_convergence(fam)
            want = format(fitted_order([e["dx"] for e in sc], [e["diff"] for e in sc]), ".2f")
        else:
            want = format(_expected(runs[key], metric), ".3g")
        assert shown == want, (key, metric, shown, want)
