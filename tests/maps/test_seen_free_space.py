"""The collision mesh leaves out what a fresh capture sees through, and nothing else."""

from __future__ import annotations

import numpy as np

from probefield.camera.rgbd import Intrinsics, RGBDFrame
from probefield.maps.seen_free_space import seen_through


def looking_down(depth: np.ndarray) -> RGBDFrame:
    """A camera 0.5 m above the origin looking straight down (OpenCV axes: z down)."""
    h, w = depth.shape
    pose = np.eye(4)
    pose[:3, :3] = np.diag([1.0, -1.0, -1.0])
    pose[2, 3] = 0.5
    k = Intrinsics(w, h, 300.0, 300.0, w / 2, h / 2)
    return RGBDFrame(np.zeros((h, w, 3), np.uint8), depth.astype(np.float32), pose, k, 0.0)


#: Points 3 cm over the table at x = -0.1 (the left of the image) and x = +0.1 (the right).
LEFT, RIGHT = np.array([[-0.1, 0.0, 0.03]]), np.array([[0.1, 0.0, 0.03]])


def test_space_over_the_seen_table_is_free_and_a_seen_top_is_not():
    depth = np.full((240, 320), 0.5)  # the table, 0.5 m away
    depth[:, 160:] = 0.46  # the right half: a box top 4 cm up
    free = seen_through(looking_down(depth))
    assert free(LEFT)[0]  # the camera saw the table past this point
    assert not free(RIGHT)[0]  # inside the box under the top it saw
    assert not free(np.array([[0.1, 0.0, 0.045]]))[0]  # within the margin of the top
    assert free(np.array([[0.1, 0.0, 0.06]]))[0]  # 2 cm above the top


def test_without_depth_or_outside_the_image_there_is_no_evidence():
    depth = np.full((240, 320), 0.5)
    depth[:, :160] = 0.0  # a hole over the left half (a dark or shiny surface)
    free = seen_through(looking_down(depth))
    assert not free(LEFT)[0]
    assert not free(np.array([[3.0, 0.0, 0.03]]))[0]  # far outside the image
    assert not free(np.array([[0.0, 0.0, 0.8]]))[0]  # behind the camera


def test_an_edge_does_not_empty_the_rim_of_what_is_seen():
    depth = np.full((240, 320), 0.5)
    depth[:, 160:] = 0.46  # the box's top ends at the image's middle column
    free = seen_through(looking_down(depth))
    rim = np.array([[-0.0005, 0.0, 0.03]])  # just left of the edge, inside the box's side
    assert not free(rim)[0]
