"""The system browser the viewer's tests open: headless Chromium through selenium."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
CHROMEDRIVER = shutil.which("chromedriver")


def browser(nice: int | None = None):
    """Headless Chromium from the system (Debian's chromium and chromium-driver) through
    selenium; nothing is downloaded. Skips where either is missing (CI installs both).
    `nice`: run the browser at that niceness (a wrapper script around the binary)."""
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
    binary = CHROMIUM
    if nice is not None:
        import os
        import tempfile

        wrapper = Path(tempfile.mkdtemp()) / "chromium-niced"
        wrapper.write_text(f'#!/bin/sh\nexec nice -n {nice} {CHROMIUM} "$@"\n')
        os.chmod(wrapper, 0o755)
        binary = str(wrapper)
    options.binary_location = binary
    return webdriver.Chrome(service=Service(CHROMEDRIVER), options=options)
