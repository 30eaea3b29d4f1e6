"""How far the contact force leans from the press axis: a press that left the top.

The poke presses along gravity. On a top tilted by theta the surface pushes back along
its normal, tilted theta from the axis, and friction, which opposes the tip sliding down
the slope, only tilts it back towards the axis: a press on a top leans the reaction at
most as far as the top is tilted. A reaction that leans much further than the steepest
top the feasibility rule admits (`max_tilt_deg`) says the tip is on a side: a small or
curved top whose normal the map read too flat, the tip sliding off it as it pressed.

What such a press measures is the arm, not the object. The compliant controller
(translational stiffness k) lets the tool slide along a rigid side leaning alpha: the
setpoint's lead loads the surface only through its normal share, and the tool's travel
along the axis is the slide's. The slope along the axis is then k / tan^2(alpha), whatever
the object is: at the SDK's default k = 800 N/m, 1630 N/m at 35 degrees, 1000 N/m (the
rigid threshold) at 42, 650 N/m at 48. On a generated rigidity scene a fixed rigid sphere
pressed where the map saw a 20-degree top leaned the reaction 42 degrees, read 700 N/m,
"soft", and held the sphere's class at a coin toss for the rest of the run.
"""

from __future__ import annotations

import numpy as np

from probefield_sdk import UP, Trace, angle_to
from probefield_sdk.geometry import unit


def reaction_lean_deg(trace: Trace, contact_index: int) -> float | None:
    """Median angle (degrees) between the contact force and the press axis over the
    contact samples that carry at least half the peak force (the first touch, a few
    tenths of a newton, leans by noise alone); None where the trace has no wrench.

    The force before contact (the sensor's offset, the tool's weight on an uncompensated
    sensor) is taken off first, as a vector, so a biased sensor does not lean every press.
    """
    wrench = trace.channels.get("wrench")
    if wrench is None or wrench.ndim != 2 or wrench.shape[1] < 3 or len(wrench) <= contact_index:
        return None
    # a trace that does not record its press direction pressed down, as the poke does
    direction = unit(np.asarray(trace.meta.get("press_direction", -UP), dtype=float))
    force = wrench[:, :3]
    if contact_index > 0:
        force = force - np.median(force[:contact_index], axis=0)
    contact = force[contact_index:]
    axial = -(contact @ direction)  # positive when the surface resists the press
    peak = float(axial.max())
    if not np.isfinite(peak) or peak <= 0.0:
        return None
    loaded = axial >= 0.5 * peak
    # the surface pushes the tool back against the press: its force's angle to -direction
    return float(np.degrees(np.median(angle_to(contact[loaded], -direction))))
