"""The system browser the viewer's tests open: headless Chromium through selenium."""

from __future__ import annotations

import shutil

import pytest

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
CHROMEDRIVER = shutil.which("chromedriver")


def browser():
    """Headless Chromium from the system (Debian's chromium and chromium-driver) through
    selenium; nothing is downloaded. Skips where either is missing (CI installs both)."""
    pytest.importorskip("selenium")
    if CHROMIUM is None or CHROMEDRIVER is None:
        pytest.skip("no system chromium/chromedriver (apt-get install chromium "
                    "chromium-driver)")
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    options = webdriver.ChromeOptions()
    for arg in ("--headless=new", "--no-sandbox", "--disable-dev-shm-usage",
                "--window-size=1400,1000", "--use-angle=swiftshader",
                "--enable-unsafe-swiftshader", "--ignore-gpu-blocklist"):
        options.add_argument(arg)
    options.binary_location = CHROMIUM
    return webdriver.Chrome(service=Service(CHROMEDRIVER), options=options)
