"""A franky-sim server whose robot reports the external wrench, for the Franka backend tests.

franky-sim streams a zero `O_F_ext_hat_K` (its robots have no force estimator), so a guarded
move against it would never see contact. This server swaps its MuJoCo robot for a subclass
that fills the wrench fields from MuJoCo's contact forces, and puts a fixed block under the
start pose to press on. Run as a script: it prints `READY <hostname>` once clients may
connect, then serves until killed.

`--cell` builds the cell the real-run test drives instead: the ground plane is the table
(z = 0), a fixed block stands on it at the scan centre, the Franka hand's geometry is
replaced by probefield's probe tool (the URDF's hand disc, probe rod and tip ball, so the
contact is where the planner thinks the tip is; the ball on a 5 kN/m sprung cap), and a
wrist camera at the URDF's `wrist_camera` frame is rendered on request over a local socket
(`franky_sim_camera.py`); the script then prints `CAMERA <port> <authkey>` before `READY`.

Sign: libfranka reports the wrench the robot exerts on its environment (pulling the flange
down reads a negative force along the pull, frankarobotics/libfranka#26), so the fill is the
negated contact wrench on the robot. The backend's `wrench_sign` undoes it.
"""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")  # before franky_sim imports mujoco: headless

import argparse
import dataclasses
import logging
import secrets
import sys
import threading
import time
import xml.etree.ElementTree as ET
from multiprocessing.connection import Listener

import mujoco
import numpy as np
from franky_sim import SimulationServer
from franky_sim.mujoco_simulator import FrankaMujocoRobot, MujocoSimulator

from probefield.scenes.schema import CameraSpec
from probefield.sim.camera import depth_noise
from probefield.sim.contact_wrench import robot_contact_wrench
from probefield.sim.scene_builder import TIP_FRICTION, TOOL_PRIORITY

log = logging.getLogger(__name__)

#: The block's top face; below the hand at franky-sim's start pose (TCP at (0.554, 0, 0.521) m).
BLOCK_TOP_Z = 0.45
BLOCK_XY = (0.554, 0.0)
BLOCK_HALF = (0.08, 0.08, 0.05)

#: The cell of the real-run test: a block on the ground plane (the table, z = 0).
CELL_BLOCK_XY = (0.5, 0.0)
CELL_BLOCK_HALF = (0.05, 0.05, 0.03)
#: The rendered wrist camera: a quarter-VGA RealSense (fx = fy, principal point centred).
CAMERA_SPEC = CameraSpec(width=320, height=240, fx=307.5, fy=307.5)
CAMERA_NAME = "wrist_camera"
#: The probe tip: a rubber cap on the rod, modelled as the tip ball on a sprung slide joint
#: along the tool (N/m; critically damped for its mass). A rigid tool on a rigid block moves
#: the measured tool position by tens of micrometres between first touch and 25 N, less than
#: the arm's own drift, so the fitted force-vs-travel slope had a random sign (the second
#: poke's "force falls with displacement", at the block's centre too). A rubber-capped probe
#: gives way a few millimetres, which the press measures; the arm's joints cannot see it.
#: (MuJoCo's direct solref (-k, -b) is an acceleration per metre, scaled by the effective mass
#: at the contact, so it cannot give a stiffness in N/m; the old (-5000, -200) gave ~500 kN/m
#: behind the arm's ~8 kg.)
CAP_STIFFNESS = 5000.0
CAP_MASS = 0.1
CAP_DAMPING = 2.0 * float(np.sqrt(CAP_STIFFNESS * CAP_MASS))
#: How far the cap can be pressed in (m): 60 N at the spring, above any test's force limit.
CAP_TRAVEL = 0.012
#: The ball's contact with the block: stiff against the cap's spring (MuJoCo's time constant
#: solref; 5 ms is the shortest its 1 ms step integrates), so the press measures the spring.
CAP_SOLREF = (0.005, 1.0)


class ContactWrenchRobot(FrankaMujocoRobot):
    """A franky-sim robot whose state carries the contact wrench at the TCP."""

    _robot_geoms: np.ndarray | None = None

    def _geoms(self) -> np.ndarray:
        if self._robot_geoms is None:
            model = self.model
            names = [model.body(int(b)).name for b in model.geom_bodyid]
            self._robot_geoms = np.array([n.startswith("robot0_") for n in names])
        return self._robot_geoms

    @property
    def state(self):  # type: ignore[override]
        base = super().state
        if self.model is None or self.data is None:
            return base
        pose = np.array(base.O_T_EE).reshape(4, 4, order="F")
        on_robot = robot_contact_wrench(self.model, self.data, self._geoms(), pose[:3, 3])
        exerted = -on_robot
        in_k = np.concatenate([pose[:3, :3].T @ exerted[:3], pose[:3, :3].T @ exerted[3:]])
        return dataclasses.replace(
            base, O_F_ext_hat_K=tuple(float(v) for v in exerted),
            K_F_ext_hat_K=tuple(float(v) for v in in_k),
        )


def build(block_top: float | None) -> tuple[MujocoSimulator, FrankaMujocoRobot]:
    sim = MujocoSimulator()
    robot = sim.add_robot()
    robot.__class__ = ContactWrenchRobot  # same state layout; only `state` is overridden
    if block_top is not None:
        _add_block(sim, BLOCK_XY, BLOCK_HALF, block_top, "0.7 0.5 0.3 1")
    return sim, robot


def _add_block(sim: MujocoSimulator, xy: tuple[float, float],
               half: tuple[float, float, float], top: float, rgba: str) -> None:
    """A fixed box named `block` whose top face is at height `top`."""
    hx, hy, hz = half
    body = ET.SubElement(sim.worldbody, "body", name="block", pos=f"{xy[0]} {xy[1]} {top - hz}")
    ET.SubElement(body, "geom", name="block", type="box", size=f"{hx} {hy} {hz}", rgba=rgba)


def build_cell() -> tuple[MujocoSimulator, FrankaMujocoRobot]:
    """The real-run test's cell: probe tool and wrist camera on the arm, a block to poke.

    The tool geometry is written in the MuJoCo `hand` body, which is the URDF's `hand`
    frame (flange + the same -45 deg yaw): the probe rod and tip ball end at z = 0.15, the
    URDF's `poke_tip`, and the camera sits at the URDF's `wrist_camera` (hand x = 5 cm,
    z = 3 cm, axes as the hand's, OpenCV: z along the tool). The fingers keep their bodies
    and joints (franky-sim drives them) but lose their geoms. The tip ball sits on a sprung
    slide joint, a rubber cap (CAP_STIFFNESS), at the URDF's `poke_tip` when unloaded.
    """
    sim, robot = build(None)
    # franky-sim's 4096 px shadows and 8x multisampling cost ~1 s a frame on 2 cores
    quality = sim.scene.find("visual/quality")
    if quality is not None:
        quality.set("shadowsize", "1024")
        quality.set("offsamples", "0")
    hand = next(b for b in sim.worldbody.iter("body") if b.get("name") == "robot0_hand")
    for body in hand.iter("body"):
        for geom in list(body.findall("geom")):
            body.remove(geom)
    tool = {"contype": "1", "conaffinity": "1", "rgba": "0.8 0.8 0.8 1",
            "priority": str(TOOL_PRIORITY), "friction": f"{TIP_FRICTION} 0.005 0.0001"}
    ET.SubElement(hand, "geom", name="tool_disc", type="cylinder", size="0.0315 0.015",
                  pos="0 0 0.015", mass="0", **tool)
    # the rod ends inside the ball even with the cap pressed fully in
    ET.SubElement(hand, "geom", name="probe_rod", type="capsule", size="0.004",
                  fromto=f"0 0 0.03 0 0 {0.15 - CAP_TRAVEL - 0.008:.4f}", mass="0", **tool)
    # a child of the hand: MuJoCo skips parent-child contacts, so the ball never meets the rod
    cap = ET.SubElement(hand, "body", name="robot0_probe_cap", pos="0 0 0")
    ET.SubElement(cap, "joint", name="probe_cap", type="slide", axis="0 0 1",
                  range=f"{-CAP_TRAVEL} 0", limited="true", stiffness=str(CAP_STIFFNESS),
                  springref="0", damping=f"{CAP_DAMPING:.3f}")
    ET.SubElement(cap, "geom", name="probe_tip", type="sphere", size="0.008",
                  pos="0 0 0.15", mass=str(CAP_MASS), solref=" ".join(map(str, CAP_SOLREF)),
                  **tool)
    ET.SubElement(hand, "geom", name="camera_box", type="box", size="0.045 0.0125 0.0125",
                  pos="0.0825 0 0.0175", mass="0", contype="0", conaffinity="0",
                  rgba="0.2 0.2 0.2 1")
    fovy = np.degrees(2 * np.arctan(CAMERA_SPEC.height / (2 * CAMERA_SPEC.fy)))
    # MuJoCo cameras look along -z with y up: x as the hand's, y opposite (OpenCV's y down)
    ET.SubElement(hand, "camera", name=CAMERA_NAME, pos="0.05 0 0.03", xyaxes="1 0 0 0 -1 0",
                  fovy=f"{fovy:.6f}")
    _add_block(sim, CELL_BLOCK_XY, CELL_BLOCK_HALF, 2 * CELL_BLOCK_HALF[2], "0.85 0.35 0.2 1")
    return sim, robot


class CameraService:
    """Renders the wrist camera for clients of a local socket, one capture per request.

    Rendering uses its own MjData with the simulation's current joint state, so it never
    touches the data the 1 kHz loop is stepping; requests are served in the thread that
    made the renderer, since its GL context is current there only.
    """

    def __init__(self, sim: MujocoSimulator) -> None:
        self.sim = sim
        self.authkey = secrets.token_hex(8)
        self.listener = Listener(("127.0.0.1", 0), authkey=self.authkey.encode())
        self.port = int(self.listener.address[1])
        self.rng = np.random.default_rng(0)
        self._ready = threading.Event()
        self._failed: BaseException | None = None
        threading.Thread(target=self._serve, daemon=True).start()
        self._ready.wait()
        if self._failed is not None:  # no renderer: fail now, not in a client's recv()
            raise RuntimeError(f"wrist camera renderer: {self._failed}") from self._failed

    def _serve(self) -> None:
        model = self.sim.model
        try:
            renderer = mujoco.Renderer(model, CAMERA_SPEC.height, CAMERA_SPEC.width)
        except BaseException as error:
            self._failed = error
            raise
        finally:
            self._ready.set()
        data = mujoco.MjData(model)
        while True:  # one client at a time (the backend), served in the renderer's thread
            with self.listener.accept() as conn:
                while True:
                    try:
                        conn.recv()
                    except (EOFError, OSError):
                        break
                    conn.send(self._render(renderer, data))

    def _render(self, renderer: mujoco.Renderer, data: mujoco.MjData) -> dict:
        model = self.sim.model
        data.qpos[:] = self.sim.data.qpos
        mujoco.mj_forward(model, data)
        renderer.update_scene(data, camera=CAMERA_NAME)
        rgb = renderer.render().copy()
        renderer.enable_depth_rendering()
        renderer.update_scene(data, camera=CAMERA_NAME)
        depth = depth_noise(renderer.render(), CAMERA_SPEC, self.rng)
        renderer.disable_depth_rendering()
        k = CAMERA_SPEC
        return {"rgb": rgb, "depth": depth, "width": k.width, "height": k.height, "fx": k.fx,
                "fy": k.fy, "cx": k.width / 2, "cy": k.height / 2, "time": time.time()}


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--hostname", default=None)
    parser.add_argument("--block-top", type=float, default=BLOCK_TOP_Z)
    parser.add_argument("--no-block", action="store_true")
    parser.add_argument("--cell", action="store_true",
                        help="the real-run test's cell: probe tool, wrist camera, a block")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.WARNING)
    if args.cell:
        sim, robot = build_cell()
    else:
        sim, robot = build(None if args.no_block else args.block_top)
    kwargs = {} if args.hostname is None else {"hostname_candidates": [args.hostname]}
    with sim, SimulationServer(sim, **kwargs) as server:
        if args.cell:
            camera = CameraService(sim)
            sys.stdout.write(f"CAMERA {camera.port} {camera.authkey}\n")
        sys.stdout.write(f"READY {robot.hostname}\n")
        sys.stdout.flush()
        server.run_forever()


if __name__ == "__main__":
    main()
