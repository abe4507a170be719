"""The report pages of reproduce, compare and sweep, opened in a real headless Chromium (the system's
chromium and chromium-driver packages; .ci/run installs them): every image loads, no console error,
and a screenshot of each page is saved (into NNSMC_SCREENSHOT_DIR when set, else the test's folder)."""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from nnsmc.studies.configuration import ExperimentConfig
from nnsmc.studies.running import run_comparison, run_experiments
from nnsmc.studies.sweeps.report import write_report

pytestmark = pytest.mark.slow  # whole runs rendered in headless Chromium

CHROMIUM_FLAGS = ("--headless", "--no-sandbox", "--disable-gpu", "--no-first-run", "--disable-background-networking",
                  "--disable-component-update", "--disable-sync", "--window-size=1280,1600")


def _chromium_paths() -> tuple[str, str]:
    driver = shutil.which("chromedriver")
    browser = shutil.which("chromium") or shutil.which("chromium-browser")
    if driver is None or browser is None:
        if os.environ.get("CI"):
            pytest.fail("CI must install chromium and chromium-driver (.ci/run)")
        pytest.skip("needs the system packages chromium and chromium-driver")
    return browser, driver


@pytest.fixture(scope="module")
def browser(tmp_path_factory):
    webdriver = pytest.importorskip("selenium.webdriver")
    binary, driver_path = _chromium_paths()
    options = webdriver.ChromeOptions()
    options.binary_location = binary
    for flag in CHROMIUM_FLAGS:
        options.add_argument(flag)
    options.add_argument(f"--user-data-dir={tmp_path_factory.mktemp('chromium-profile')}")   # empty profile
    options.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    driver = webdriver.Chrome(options=options, service=webdriver.ChromeService(executable_path=driver_path))
    yield driver
    driver.quit()


@pytest.fixture(scope="module")
def pages(tmp_path_factory) -> dict[str, Path]:
    root = tmp_path_factory.mktemp("pages")
    run_experiments([ExperimentConfig("pd"), ExperimentConfig("cnnsmc")], root / "reproduce")
    run_comparison(["pd"], root / "compare", plant={"name": "analytic"})
    rng = np.random.default_rng(0)
    draws = np.exp(rng.uniform(np.log(0.1), np.log(10.0), 60))
    frame = pd.DataFrame({"run": range(60), "controller": "cnnsmc", "seed": 0, "sensor.noise_counts": draws,
                          "error": "", "steady_state_error_mm": 0.02 * draws, "ptp_peak_error_mm": 3.0,
                          "rms_error_mm": 0.5})
    (root / "sweep").mkdir()
    write_report(frame, ["sensor.noise_counts"], root / "sweep", "Sweep `test`",
                 log={"sensor.noise_counts"}, configuration={"random_axes": {"sensor.noise_counts": "loguniform"}})
    return {kind: root / kind / "report.html" for kind in ("reproduce", "compare", "sweep")}


def _screenshot_dir(default: Path) -> Path:
    folder = Path(os.environ.get("NNSMC_SCREENSHOT_DIR", default))
    folder.mkdir(parents=True, exist_ok=True)
    return folder


@pytest.mark.parametrize("kind, images, text", [
    ("reproduce", 5, "Measured here / reported by the paper"),
    ("compare", 2, "Controller comparison"),
    ("sweep", 2, "Share reaching the aim"),
])
def test_the_report_page_shows_every_figure_without_a_console_error(browser, pages, kind, images, text, tmp_path):
    page = pages[kind]
    assert page.is_file()
    browser.get(page.as_uri())
    state = browser.execute_script(
        "return Array.from(document.images).map(i => [i.complete, i.naturalWidth, i.alt]);")
    assert len(state) == images
    assert all(complete and width > 0 for complete, width, _ in state), state
    body = browser.find_element("tag name", "body").text
    assert text in body and "Configuration" in body and "numpy" in body
    if kind == "compare":                                 # the winners are a list, not a run-on paragraph
        assert len(browser.find_elements("tag name", "li")) >= 2
    errors = [entry for entry in browser.get_log("browser") if entry["level"] == "SEVERE"]
    assert errors == []
    shot = _screenshot_dir(tmp_path) / f"report-{kind}.png"
    assert browser.save_screenshot(str(shot)) and shot.stat().st_size > 10_000
