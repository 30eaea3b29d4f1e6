"""Beyond the paper: noticing that the scene changed under the map.

After each interaction the robot looks at its interaction view again and the map's depth
is rendered there. The share of pixels where the new measurement and the map disagree by
more than a few centimetres (the map's depth loss on the new frame) is low and steady while
the scene is as mapped; an object knocked over or dragged along makes it jump. Then the
loop re-scans instead of needing a person to reset the run.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import cv2
import numpy as np

from probefield.camera.rgbd import RGBDFrame
from probefield.camera.scan_view import ScanView
from probefield.field.network import PropertyField
from probefield.field.views import render_view

log = logging.getLogger(__name__)

#: Depth disagreement (m) that counts, or this share of the depth if larger.
TOLERANCE_M = 0.015
TOLERANCE_RELATIVE = 0.03


def depth_disagreement(field_net: PropertyField, view: ScanView, frame: RGBDFrame,
                       width: int) -> float:
    """Of the pixels of `view` the map explained, the share a new `frame` contradicts.

    The map is rendered at the view (samples around its keyframe depth, where the map's
    surfaces were when it was trained). Pixels where that rendering matched the keyframe
    within a few centimetres are the map's explained part; a surface that has moved since
    makes some of them disagree with the new measurement, both where it went and where it
    was. Pixels the map never explained do not count, and a pixel counts only where the new
    measurement also differs from the keyframe's, so neither an imperfect map nor a map
    still being trained is mistaken for a changed scene.
    """
    step = view.step(width)
    before = view.small(view.frame.depth, width)
    now = frame.depth[::step, ::step]
    h, w = before.shape
    rendered = render_view(field_net, view.frame.pose, w, h, view.small_intrinsics(width),
                           depth=before)
    tolerance = np.maximum(TOLERANCE_M, TOLERANCE_RELATIVE * np.maximum(before, now))
    explained = rendered.valid & (before > 0) & (np.abs(rendered.depth - before) <= tolerance)
    # away from depth edges only: there a millimetre of pose difference flips pixels
    explained = cv2.erode(explained.astype(np.uint8), np.ones((3, 3), np.uint8)).astype(bool)
    if not explained.any():
        return 0.0
    # a real change shows in the measurements themselves, however good the map is
    changed = (now > 0) & (np.abs(now - before) > tolerance)
    contradicted = explained & changed & (np.abs(rendered.depth - now) > tolerance)
    return float(contradicted.sum() / explained.sum())


@dataclass
class DisturbanceDetector:
    """Flags a rise of the unexplained share above its baseline by more than `surge`."""

    surge: float = 0.01
    baseline: float | None = None

    def calibrate(self, unexplained: float) -> None:
        """Set the baseline from a view the map was just trained on."""
        self.baseline = float(unexplained)

    def check(self, unexplained: float) -> bool:
        if self.baseline is None:
            self.calibrate(unexplained)
            return False
        disturbed = unexplained > self.baseline + self.surge
        if disturbed:
            log.warning("scene disturbance: %.0f%% of the interaction view unexplained "
                        "(baseline %.0f%%)", 100 * unexplained, 100 * self.baseline)
        else:  # follow slow drift (training keeps improving the map)
            self.baseline = min(self.baseline, unexplained) if unexplained < self.baseline else (
                0.8 * self.baseline + 0.2 * unexplained)
        return disturbed
