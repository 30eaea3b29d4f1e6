"""The screenshots of docs/viewer.md, taken the way the viewer's tests look at it: the
record served by `probefield view`'s Replay, opened in the system's headless Chromium.

    python benchmarks/viewer_screenshots.py RUN_DIR docs/viewer
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "tests" / "viewer"))

from system_browser import browser  # noqa: E402

from probefield.viewer.replay import Replay  # noqa: E402

#: Seconds software WebGL gets to draw after each change.
SETTLE_S = 6.0


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("record", type=Path)
    parser.add_argument("out", type=Path)
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    replay = Replay(args.record, port=0)
    driver = browser()
    try:
        driver.get(f"http://127.0.0.1:{replay.port}")
        end = time.monotonic() + 60
        while not replay.scene.on_clients() and time.monotonic() < end:
            time.sleep(0.5)
        time.sleep(SETTLE_S)
        head = next(name for name in replay.scene.layers.colourings
                    if name != "rgb" and not name.endswith("uncertainty"))
        shots = [("rgb", None), (head, None), (f"{head} uncertainty", None),
                 (head, replay.scene.markers[len(replay.scene.markers) // 2])]
        for k, (colouring, marker) in enumerate(shots):
            replay.scene.colouring.value = colouring
            replay.scene.show_layers(replay.scene.layers, replay.scene.map_note.content)
            if marker is not None:
                replay.scene.select(marker)
            time.sleep(SETTLE_S)
            name = f"{k + 1}-{colouring.replace(' ', '-')}{'-reading' if marker else ''}.png"
            driver.save_screenshot(str(args.out / name))
            print(args.out / name)
    finally:
        driver.quit()
        replay.close()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
