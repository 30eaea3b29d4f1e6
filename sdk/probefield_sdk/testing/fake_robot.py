"""A robot without hardware or physics engine, for testing primitives and converters.

The world is one planar surface. Three kinds of it cover what the built-in and most new
contact modes must tell apart, each a constructor:

- `FakeRobot.rigid_block(...)`: a stiff contact (20000 N/m, what the simulator's rigid
  objects read as) with the impact of first contact;
- `FakeRobot.soft_spring(..., stiffness=300)`: a sprung surface (the simulator's soft
  objects are spring-mounted plates) that takes the impact in its spring;
- `FakeRobot.sliding_box(..., stiction=3.0)`: a stiff face that gives way once the contact
  force reaches `stiction` and then resists with `kinetic_fraction` of it, as a pushed
  object does.

The impact: a tool that reaches a stiff surface at speed v feels a transient of about
`impact` x v newtons (`IMPACT_N_S_PER_M`, measured in the simulator; docs/sdk.md gives the
figures), rising over a few milliseconds and decaying within some tens. A mode that reads
the first instants of contact (a tap) relies on it; one that fits a slope must survive it.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

from probefield_sdk.errors import MotionFailed, SensorFault
from probefield_sdk.geometry import FloatArray, Pose, unit
from probefield_sdk.robot import GuardedMove, MotionTrace

SensorSource = FloatArray | Callable[[FloatArray], FloatArray]

#: Peak impact force per approach speed on a stiff surface (N per m/s); the simulated
#: Franka's tip on tiny-test's rigid box: 4.6 N at 0.01 m/s, 13 N at 0.03, 46 N at 0.1.
IMPACT_N_S_PER_M = 450.0
#: Time from first contact to the impact's peak (s); it decays over a few times this.
IMPACT_RISE_S = 0.008
#: Contact stiffness (N/m) of the simulator's rigid objects at the probe tip.
RIGID_STIFFNESS = 20000.0
#: Stiffness (N/m) of the simulator's soft objects in the built-in scenes.
SOFT_STIFFNESS = 300.0


class FakeRobot:
    """Implements `RobotContext` against a single planar surface.

    The plain constructor is a spring surface without impact whose side faces (normal
    within 60 degrees of horizontal) slide past `stiction`; the three named constructors
    above say what they are and behave as the simulator does: the impact where the physics
    has one, and an arm that follows its setpoint through the guarded move's compliance
    (`compliant_arm`). `movable` overrides the side-face rule; `impact` is in N s/m.
    """

    def __init__(
        self,
        *,
        surface_point: FloatArray = (0.0, 0.0, 0.0),
        surface_normal: FloatArray = (0.0, 0.0, 1.0),
        stiffness: float = RIGID_STIFFNESS,
        stiction: float = 3.0,
        kinetic_fraction: float = 0.6,
        movable: bool | None = None,
        impact: float = 0.0,
        compliant_arm: bool = False,
        force_noise: float = 0.0,
        sensors: Mapping[str, SensorSource] | None = None,
        capabilities: frozenset[str] | None = None,
        dt: float = 0.002,
        seed: int = 0,
        surface: str = "spring",
    ) -> None:
        if not stiffness > 0:
            raise ValueError(f"FakeRobot stiffness must be positive (N/m), got {stiffness}")
        if impact < 0:
            raise ValueError(f"FakeRobot impact must be >= 0 (N s/m), got {impact}")
        self.surface_point = np.asarray(surface_point, dtype=float)
        self.surface_normal = unit(np.asarray(surface_normal, dtype=float))
        self.stiffness = stiffness
        self.stiction = stiction
        self.kinetic_fraction = kinetic_fraction
        self._movable = movable
        self.impact = impact
        self.compliant_arm = compliant_arm
        self.force_noise = force_noise
        self.sensors = dict(sensors or {})
        self._capabilities = capabilities or frozenset({"wrench", "rgbd", *self.sensors})
        self.dt = dt
        self.rng = np.random.default_rng(seed)
        #: What kind of surface this is, for messages: `rigid_block`, `soft_spring`, ...
        self.surface = surface
        self.pose = Pose(self.surface_point + 0.3 * self.surface_normal)
        self.moves: list[tuple[str, Pose]] = []
        self._force = np.zeros(3)

    # -- the three surfaces -----------------------------------------------------------------

    @classmethod
    def rigid_block(cls, point: FloatArray = (0.0, 0.0, 0.0),
                    normal: FloatArray = (0.0, 0.0, 1.0), *,
                    stiffness: float = RIGID_STIFFNESS, impact: float = IMPACT_N_S_PER_M,
                    **options: Any) -> FakeRobot:
        """A fixed stiff block: the force rises at `stiffness`, after the contact impact."""
        return cls(surface_point=point, surface_normal=normal, stiffness=stiffness,
                   impact=impact, movable=False, compliant_arm=True, surface="rigid_block",
                   **options)

    @classmethod
    def soft_spring(cls, point: FloatArray = (0.0, 0.0, 0.0),
                    normal: FloatArray = (0.0, 0.0, 1.0), *,
                    stiffness: float = SOFT_STIFFNESS, impact: float = 0.0,
                    **options: Any) -> FakeRobot:
        """A fixed spring-mounted surface of `stiffness` N/m; its spring takes the impact."""
        return cls(surface_point=point, surface_normal=normal, stiffness=stiffness,
                   impact=impact, movable=False, compliant_arm=True, surface="soft_spring",
                   **options)

    @classmethod
    def sliding_box(cls, point: FloatArray = (0.0, 0.0, 0.0),
                    normal: FloatArray = (-1.0, 0.0, 0.0), *, stiction: float = 3.0,
                    kinetic_fraction: float = 0.6, stiffness: float = RIGID_STIFFNESS,
                    impact: float = IMPACT_N_S_PER_M, **options: Any) -> FakeRobot:
        """A stiff box face that slides once pressed with `stiction` N, whatever its normal."""
        return cls(surface_point=point, surface_normal=normal, stiffness=stiffness,
                   stiction=stiction, kinetic_fraction=kinetic_fraction, impact=impact,
                   movable=True, compliant_arm=True, surface="sliding_box", **options)

    # -- RobotContext -----------------------------------------------------------------------

    @property
    def capabilities(self) -> frozenset[str]:
        return self._capabilities

    @property
    def movable(self) -> bool:
        """Whether the surface gives way at `stiction`; by default side faces do (a top is
        held up by the table)."""
        if self._movable is not None:
            return self._movable
        return abs(self.surface_normal[2]) < 0.5

    def _signed_distance(self, position: FloatArray) -> float:
        return float((position - self.surface_point) @ self.surface_normal)

    def tool_pose(self, tool: str) -> Pose:
        return self.pose

    def move_to(self, pose: Pose, *, tool: str) -> None:
        if self._signed_distance(pose.position) < -1e-4:
            raise MotionFailed("target pose is inside the surface", reason="collision")
        self.pose = pose
        self._force = np.zeros(3)
        self.moves.append((tool, pose))

    def _impact_force(self, since_contact: float, approach_speed: float) -> float:
        """The contact transient `since_contact` s after first touch (an alpha pulse)."""
        if self.impact == 0.0 or approach_speed <= 0.0:
            return 0.0
        x = since_contact / IMPACT_RISE_S
        return self.impact * approach_speed * x * float(np.exp(1.0 - x))

    def guarded_move(self, move: GuardedMove) -> MotionTrace:
        """With `compliant_arm` the tool follows the setpoint through the controller's spring
        (`move.stiffness`) in series with the surface's, quasi-statically, as the
        simulator's impedance control does: pressing, the force rises at about the series
        stiffness x speed, and `position` lags `commanded` by force / `move.stiffness`.
        Without it the tool is exactly where it is commanded."""
        steps = max(1, int(np.ceil(move.distance / (move.speed * self.dt))))
        start = self.pose.position.copy()
        t = np.arange(1, steps + 1) * self.dt
        commanded = start + move.direction * np.minimum(t * move.speed, move.distance)[:, None]
        position = commanded.copy()
        wrench = np.zeros((steps, 6))
        n = self.surface_normal
        approach_speed = move.speed * max(0.0, -float(move.direction @ n))
        # a move that starts in contact (push from rest) has had its impact already
        in_contact = self._signed_distance(start) < 1e-9 and bool(self._force.any())
        touched_at: float | None = None
        arm = move.stiffness if self.compliant_arm else np.inf
        sliding = False
        stop, used = "travel_limit", steps
        for i in range(steps):
            pressed = max(0.0, -self._signed_distance(commanded[i]))  # setpoint's depth
            depth = pressed if np.isinf(arm) else pressed * arm / (self.stiffness + arm)
            if pressed > 0.0 and touched_at is None:
                touched_at = t[i] - self.dt
            force = self.stiffness * depth
            if touched_at is not None and pressed > 0.0 and not in_contact:
                force += self._impact_force(t[i] - touched_at, approach_speed)
            if self.movable and sliding:
                kinetic = self.kinetic_fraction * self.stiction
                depth, force = kinetic / self.stiffness, kinetic
                pressed = depth + kinetic / arm
                self.surface_point = commanded[i] + n * (pressed - depth)
            elif self.movable and force >= self.stiction:
                sliding, force = True, self.stiction  # breaks free at the static peak
            position[i] = commanded[i] + n * (pressed - depth)
            noise = self.rng.normal(0.0, self.force_noise, 3) if self.force_noise else 0.0
            self._force = force * n + noise
            wrench[i, :3] = self._force
            if np.linalg.norm(self._force) >= move.max_force:
                stop, used = "force_limit", i + 1
                break
            if move.stop_on is not None and move.stop_on(
                MotionTrace(t[: i + 1], position[: i + 1], commanded[: i + 1], wrench[: i + 1])
            ):
                stop, used = "condition", i + 1
                break
        trace = MotionTrace(
            t[:used].copy(), position[:used].copy(), commanded[:used].copy(),
            wrench[:used].copy(), stop,
        )
        self.pose = Pose(trace.position[-1], self.pose.rotation)
        return trace

    def read_wrench(self) -> FloatArray:
        return np.concatenate([self._force, np.zeros(3)])

    def read_sensor(self, name: str) -> FloatArray:
        if name not in self.sensors:
            raise SensorFault(f"fake robot has no sensor {name!r}; has {sorted(self.sensors)}")
        source = self.sensors[name]
        value = source(self.pose.position) if callable(source) else source
        return np.atleast_1d(np.asarray(value, dtype=float)).copy()
