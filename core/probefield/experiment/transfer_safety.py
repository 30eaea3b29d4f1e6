"""What a run's transfers touched and whether every motion was a checked one.

Two figures a person deciding to put the loop on a real arm asks for first: did the arm
knock anything on its way (the backend's contact log, `contacts` in `metrics.json`), and did
anything move the arm without the planner having checked the path (`motions`: every joint
motion the backend executed against those the planner sent it; `unplanned` is the
difference and should be 0). Only a backend with a contact log (the simulator) has them.
"""

from __future__ import annotations

from typing import Any

from probefield.motion.planned_robot import PlannedRobot
from probefield.robot.backend import ContactMonitor

#: A transfer contact at least this hard counts as a knock in the run's summary (N): above
#: what brushing a soft object or a wrench-noise spike reads.
KNOCK_N = 5.0


class TransferSafetyLog:
    """The run's transfer contacts, tagged with the interaction they happened in."""

    def __init__(self, monitor: ContactMonitor | None, robot: PlannedRobot) -> None:
        self.monitor, self.robot = monitor, robot
        self.events: list[dict[str, Any]] = []
        self.executed = self.checked = 0  # from earlier sessions of the run (--resume)
        self._seen_executed = monitor.joint_motions if monitor is not None else 0
        self._seen_checked = robot.checked_motions

    def resume(self, previous: dict[str, Any]) -> None:
        """Carry the log of the record's earlier sessions on."""
        self.events = list(previous.get("contacts", {}).get("events", []))
        motions = previous.get("motions", {})
        self.executed = int(motions.get("executed", 0))
        self.checked = int(motions.get("checked", 0))

    def note(self, interaction: int) -> None:
        """Take the backend's new contacts and motions; `interaction`: the one they belong
        to (0: the scan, or a re-scan's before the first interaction)."""
        if self.monitor is None:
            return
        for contact in self.monitor.transfer_contacts():
            self.events.append({"interaction": interaction, **contact.as_dict()})
        self.executed += self.monitor.joint_motions - self._seen_executed
        self.checked += self.robot.checked_motions - self._seen_checked
        self._seen_executed = self.monitor.joint_motions
        self._seen_checked = self.robot.checked_motions

    def metrics(self) -> dict[str, Any]:
        """`contacts` and `motions` for `metrics.json` (empty without a contact log)."""
        if self.monitor is None:
            return {}
        knocks = [e for e in self.events if e["peak_n"] >= KNOCK_N]
        return {
            "contacts": {"count": len(self.events), "over_5n": len(knocks),
                         "peak_n": max((e["peak_n"] for e in self.events), default=0.0),
                         "events": self.events},
            "motions": {"executed": self.executed, "checked": self.checked,
                        "unplanned": self.executed - self.checked},
        }
