"""The viewer in a real browser: headless Chromium opens `probefield view` on a record,
and a live run with `--viewer`; the server says what it sent, a screenshot says it drew."""

from __future__ import annotations

import socket
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from system_browser import browser

pytest.importorskip("viser")


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _wait(condition, timeout_s: float) -> bool:
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        if condition():
            return True
        time.sleep(0.25)
    return False


def _drawn(png: Path) -> bool:
    """The canvas is not blank: many distinct colours outside the side panel."""
    import cv2

    image = cv2.imread(str(png))
    scene = image[:, : int(image.shape[1] * 0.7)]  # the GUI panel sits on the right
    return len(np.unique(scene.reshape(-1, 3), axis=0)) > 200 and scene.std() > 10


@pytest.mark.slow
def test_view_sends_the_map_the_arm_and_every_interaction_to_a_real_browser(
        viewer_record: Path, tmp_path: Path) -> None:
    from probefield.record.run_record import RunRecord
    from probefield.viewer.replay import Replay

    replay = Replay(viewer_record, port=_free_port())
    driver = browser()
    try:
        driver.get(f"http://127.0.0.1:{replay.port}")
        assert _wait(lambda: replay.scene.on_clients() > 0, 60), "no browser connected"
        entries = RunRecord.open(viewer_record).interactions()
        sent = replay.scene.sent
        assert sent["/map"] >= 1 and sent["/arm"] >= 1 and sent["/cameras"] >= 2
        assert sent["/interactions"] == len(entries) == 2
        assert replay.snapshots == [0, 1, 2]
        replay.slider.value = 0  # back to the scan: a new map, no markers
        assert _wait(lambda: replay.scene.sent["/map"] >= 2, 30)
        assert replay.scene.markers == []
        replay.slider.value = 2
        replay.scene.select(replay.scene.markers[0])  # what a click on a marker does
        assert "Interaction 1" in replay.scene.selected.content
        time.sleep(6)  # let software WebGL draw
        shot = tmp_path / "view.png"
        driver.save_screenshot(str(shot))
        assert _drawn(shot)
        assert driver.execute_script("return document.querySelectorAll('canvas').length") > 0
    finally:
        driver.quit()
        replay.close()


@pytest.mark.slow
def test_a_live_run_with_the_viewer_and_a_browser_connected_runs_to_the_end(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture,
        caplog: pytest.LogCaptureFixture) -> None:
    import logging

    from probefield.cli.main import main

    caplog.set_level(logging.INFO, logger="probefield.viewer")
    monkeypatch.setenv("PROBEFIELD_CONFIG_DIR", str(tmp_path / "config"))
    port, out, codes = _free_port(), tmp_path / "record", []
    args = ["run", "--scene", "tiny-test", "--interactions", "2", "--geometry-s", "8",
            "--train-s", "0.5", "--steps-per-second", "30", "--set", "scan.views=6",
            "--out", str(out), "--viewer", "--port", str(port), "--quiet"]
    run = threading.Thread(target=lambda: codes.append(main(args)))
    run.start()
    driver = browser()
    try:
        def serving() -> bool:  # over HTTP: a bare socket probe logs a failed handshake
            import urllib.request

            try:
                with urllib.request.urlopen(f"http://127.0.0.1:{port}", timeout=2):
                    return True
            except OSError:
                return False

        assert _wait(serving, 120), "the viewer never served"
        driver.get(f"http://127.0.0.1:{port}")
        # the scan's map arrives before the first interaction is recorded
        assert _wait(lambda: (out / "snapshots" / "0000.pt").exists(), 300)
        time.sleep(8)
        shot = tmp_path / "live.png"
        driver.save_screenshot(str(shot))
        run.join(600)
    finally:
        driver.quit()
    assert codes == [0]
    assert len((out / "interactions.jsonl").read_text().splitlines()) == 2
    assert _drawn(shot)
    # the mesher process meshed maps for the connected browser, and they were sent
    shown = [r.args[0] for r in caplog.records if r.msg == "viewer: %d maps shown"]
    assert shown and shown[0] >= 1, caplog.text
