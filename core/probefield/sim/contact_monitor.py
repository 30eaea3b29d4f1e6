"""Every contact the arm makes while it travels, as a safety log.

A transfer (any joint motion outside the guarded act phase) is meant to touch nothing: the
planner keeps the arm clear of the table and the field's mesh by a margin. A real cell would
learn of a knock only from a reflex stop; the simulator can say exactly what touched what,
how hard and when, so a run (and the bench) counts what its planning let through.

The one contact a transfer may make is leaving the target it just acted on: the tool starts
a retreat touching the object it pressed or pushed. Bodies the last guarded move touched are
therefore the *intended* target, and a tool link touching one of them is not logged until
the first moment the arm touches nothing; after that the target is an obstacle like any
other.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import mujoco
import numpy as np
from numpy.typing import NDArray

from probefield.robot_model import TOOL_FRAMES
from probefield.sim.scene_builder import OWNER_ROBOT, OWNER_TABLE, ROBOT_PREFIX, SimWorld


@dataclass
class TransferContact:
    """One robot body touching one other body during one transfer."""

    robot: str  #: the arm's link (tool frames included), e.g. 'poke_tip', 'link5'
    other: str  #: the object's name, 'table', or the world geom's name
    peak_n: float  #: largest total normal force of the pair in the transfer (N)
    sim_time: float  #: simulated time of the first touch (s)
    duration_s: float  #: from the first to the last step the pair touched (s)

    def as_dict(self) -> dict[str, float | str]:
        return asdict(self)


class TransferContactMonitor:
    """Watches the arm's contacts step by step while `SimRobot` follows a joint path."""

    def __init__(self, world: SimWorld) -> None:
        self.world, self.model = world, world.model
        self.owner = world.geom_owner
        self._robot_geom = self.owner == OWNER_ROBOT
        tool_bodies = {world.model.body(f"{ROBOT_PREFIX}{t}").id for t in TOOL_FRAMES
                       if f"{ROBOT_PREFIX}{t}" in _body_names(world.model)}
        self._tool_geom = self._robot_geom & np.isin(world.model.geom_bodyid,
                                                     list(tool_bodies))
        self.events: list[TransferContact] = []
        self._open: dict[tuple[str, str], TransferContact] = {}
        self._intended: set[int] = set()  # body ids the last act touched
        self._force = np.zeros(6)

    # -- the act phase: what it touches is the target -------------------------------------

    def acting(self, data: mujoco.MjData) -> None:
        """Called during a guarded move: bodies the tool touches now are its target."""
        for i in self._robot_contacts(data):
            other = self._other_geom(data.contact[i])
            self._intended.add(int(self.model.geom_bodyid[other]))

    # -- transfers ------------------------------------------------------------------------

    def step(self, data: mujoco.MjData) -> float:
        """Log this step's contacts of a transfer; the largest pair force now (N)."""
        pairs: dict[tuple[str, str], float] = {}
        leaving = False
        for i in self._robot_contacts(data):
            contact = data.contact[i]
            other = self._other_geom(contact)
            robot_geom = contact.geom1 if other == contact.geom2 else contact.geom2
            if self._tool_geom[robot_geom] and int(self.model.geom_bodyid[other]) in \
                    self._intended:
                leaving = True
                continue
            mujoco.mj_contactForce(self.model, data, i, self._force)
            key = (self._robot_name(robot_geom), self._other_name(other))
            pairs[key] = pairs.get(key, 0.0) + abs(float(self._force[0]))
        if not leaving:
            self._intended.clear()  # clear of the target: from now on it is an obstacle
        now = float(data.time)
        for key, force in pairs.items():
            event = self._open.get(key)
            if event is None:
                event = TransferContact(key[0], key[1], force, now, 0.0)
                self._open[key] = event
                self.events.append(event)
            event.peak_n = max(event.peak_n, force)
            event.duration_s = now - event.sim_time
        for key in [k for k in self._open if k not in pairs]:
            del self._open[key]  # a later touch of the same pair is a new event
        return max(pairs.values(), default=0.0)

    def end_transfer(self) -> None:
        self._open.clear()

    def drain(self) -> list[TransferContact]:
        """The events logged since the last drain."""
        events, self.events = self.events, []
        return events

    # -- helpers --------------------------------------------------------------------------

    def _robot_contacts(self, data: mujoco.MjData) -> NDArray[np.int64]:
        n = data.ncon
        if n == 0:
            return np.zeros(0, dtype=np.int64)
        g1, g2 = data.contact.geom1[:n], data.contact.geom2[:n]
        return np.flatnonzero(self._robot_geom[g1] != self._robot_geom[g2])

    def _other_geom(self, contact: mujoco.MjContact) -> int:
        return int(contact.geom2 if self._robot_geom[contact.geom1] else contact.geom1)

    def _robot_name(self, geom: int) -> str:
        name = self.model.body(int(self.model.geom_bodyid[geom])).name
        return name.removeprefix(ROBOT_PREFIX)

    def _other_name(self, geom: int) -> str:
        owner = int(self.owner[geom])
        if owner == OWNER_TABLE:
            return "table"
        if owner >= 0:
            return self.world.scene.objects[owner].name
        return self.model.geom(geom).name or "world"


def _body_names(model: mujoco.MjModel) -> set[str]:
    return {model.body(i).name for i in range(model.nbody)}
