"""Batched forward and inverse kinematics of the arm, built once from the packaged URDF.

The URDF is the one robot description (MuJoCo simulates it, this module plans with it), so a
pose computed here is the pose the simulator reaches. pytorch-kinematics gives us batched FK
for every frame in one tensor call (the collision capsules need all link frames, not only the
tool) and a batched damped-least-squares IK with retries; everything runs on one configurable
torch device so the feasibility mask can push hundreds of candidate poses through at once.

All poses are in the robot base frame (link0), metres, as 4x4 homogeneous matrices.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import numpy as np
import pytorch_kinematics as pk
import torch
from jaxtyping import Bool, Float
from torch import Tensor

from probefield.robot_model import joint_limits, kinematics_urdf_text, tool_frames

log = logging.getLogger(__name__)

#: Success thresholds of `solve_ik`: the issue's 2 mm / 2 deg.
POSITION_TOLERANCE_M = 0.002
ROTATION_TOLERANCE_RAD = math.radians(2.0)

ArrayOrTensor = np.ndarray | Tensor


@dataclass(frozen=True)
class IKSettings:
    """Knobs of the batched IK; the defaults are the figures measured in BRIEF section 3.

    `lr` stays 1: smaller steps made the solver ~10x slower for no gain in success.
    """

    num_retries: int = 10
    max_iterations: int = 50
    lr: float = 1.0
    position_tolerance: float = POSITION_TOLERANCE_M
    rotation_tolerance: float = ROTATION_TOLERANCE_RAD
    seed_noise_rad: float = 0.3


@dataclass(frozen=True)
class _NumpyTree:
    """pytorch-kinematics' own precomputed tree (offsets, axes, BFS levels) as numpy arrays."""

    offsets: np.ndarray  # (F, 4, 4) static link @ joint offsets
    joint: np.ndarray  # (F,) index of the joint driving each frame
    revolute: np.ndarray  # (F,) bool
    parent: np.ndarray  # (F,)
    levels: tuple[np.ndarray, ...]
    axes: np.ndarray  # (J, 3)

    @classmethod
    def from_chain(cls, chain: pk.Chain) -> _NumpyTree:
        if bool((chain.joint_type_indices == 2).any()):
            raise ValueError("prismatic joints are not supported by the numpy FK")
        return cls(
            offsets=chain._static_offsets.double().cpu().numpy(),
            joint=chain._joint_indices_clamped.cpu().numpy(),
            revolute=(chain.joint_type_indices == 1).cpu().numpy(),
            parent=chain._direct_parent_idx.cpu().numpy(),
            levels=tuple(level.cpu().numpy() for level in chain._bfs_levels),
            axes=chain.axes.double().cpu().numpy(),
        )

    def forward(self, q: np.ndarray) -> np.ndarray:
        """(F, N, 4, 4) world transforms, the same recursion as pytorch-kinematics' _fk_impl."""
        angle = q[:, self.joint].T[..., None, None]  # (F, N, 1, 1)
        skew = self.skew[:, None]  # (F, 1, 3, 3), Rodrigues: R = I + sin K + (1 - cos) K^2
        rotation = np.eye(3) + np.sin(angle) * skew + (1 - np.cos(angle)) * self.skew2[:, None]
        motion = np.zeros((len(self.joint), q.shape[0], 4, 4))
        motion[..., 3, 3] = 1.0
        motion[..., :3, :3] = np.where(self.revolute[:, None, None, None], rotation, np.eye(3))
        local = self.offsets[:, None] @ motion
        world = np.empty_like(local)
        world[self.levels[0]] = local[self.levels[0]]
        for level in self.levels[1:]:
            world[level] = world[self.parent[level]] @ local[level]
        return world

    @property
    def skew(self) -> np.ndarray:
        """Cross-product matrices K of each frame's joint axis (F, 3, 3)."""
        return self._skew[0]

    @property
    def skew2(self) -> np.ndarray:
        """K @ K per frame (F, 3, 3)."""
        return self._skew[1]

    @cached_property
    def _skew(self) -> tuple[np.ndarray, np.ndarray]:
        axis = self.axes[self.joint]
        k = np.zeros((len(axis), 3, 3))
        k[:, 0, 1], k[:, 0, 2], k[:, 1, 2] = -axis[:, 2], axis[:, 1], -axis[:, 0]
        k[:, 1, 0], k[:, 2, 0], k[:, 2, 1] = axis[:, 2], -axis[:, 1], axis[:, 0]
        return k, k @ k


class ArmKinematics:
    """FK of all link frames and batched IK for any tool frame of one URDF.

    One tree chain answers FK for every frame (tools branch off the flange, so a serial chain
    per tool would repeat the arm); IK needs a serial chain per tool, built on first use and
    kept, because building one costs milliseconds and the selector asks many times a second.
    """

    def __init__(
        self,
        urdf: Path | None = None,
        device: str | torch.device = "cpu",
        dtype: torch.dtype = torch.float32,
        ik_settings: IKSettings | None = None,
    ) -> None:
        self.device = torch.device(device)
        self.dtype = dtype
        self.ik_settings = ik_settings or IKSettings()
        self._urdf_text = kinematics_urdf_text(urdf)
        self.tools = tool_frames(urdf)
        limits = joint_limits(urdf)
        self.joint_names = limits.names
        self.lower = torch.tensor(limits.lower, dtype=dtype, device=self.device)
        self.upper = torch.tensor(limits.upper, dtype=dtype, device=self.device)
        self.chain = pk.build_chain_from_urdf(self._urdf_text).to(dtype=dtype, device=self.device)
        chain_joints = tuple(self.chain.get_joint_parameter_names(exclude_fixed=True))
        if chain_joints != self.joint_names:
            raise ValueError(f"chain joint order {chain_joints} differs from the URDF limits "
                             f"{self.joint_names}")
        self.frame_index: dict[str, int] = dict(self.chain.frame_to_idx)
        self._numpy_tree = _NumpyTree.from_chain(self.chain)
        self._serial: dict[str, pk.SerialChain] = {}
        self._solvers: dict[str, pk.PseudoInverseIK] = {}

    @property
    def dof(self) -> int:
        """Number of actuated joints (7 for the Panda)."""
        return len(self.joint_names)

    def as_tensor(self, q: ArrayOrTensor) -> Float[Tensor, "n dof"]:
        """Joint values as a 2-D tensor on this model's device and dtype."""
        tensor = torch.as_tensor(q, dtype=self.dtype, device=self.device)
        return torch.atleast_2d(tensor)

    def link_transforms(self, q: ArrayOrTensor) -> Float[Tensor, "frames n 4 4"]:
        """Every frame's pose for each configuration; index rows with `frame_index[name]`."""
        with torch.no_grad():
            return self.chain.forward_kinematics_tensor(self.as_tensor(q))

    def link_transforms_numpy(self, q: ArrayOrTensor) -> Float[np.ndarray, "frames n 4 4"]:
        """`link_transforms` in float64 numpy: ~10x less overhead for one configuration.

        The collision checker calls FK once per configuration on the planner's inner loop,
        where a torch call's fixed cost (~0.3 ms) would be most of the check.
        """
        if isinstance(q, Tensor):
            q = q.detach().cpu().numpy()
        return self._numpy_tree.forward(np.atleast_2d(np.asarray(q, dtype=np.float64)))

    def forward(self, q: ArrayOrTensor, tool: str = "poke_tip") -> Float[Tensor, "n 4 4"]:
        """Pose of `tool` for each configuration."""
        return self.link_transforms(q)[self.frame_index[tool]]

    def within_limits(self, q: ArrayOrTensor, tol: float = 1e-6) -> Bool[Tensor, " n"]:
        """Whether each configuration respects the position limits."""
        q = self.as_tensor(q)
        return ((q >= self.lower - tol) & (q <= self.upper + tol)).all(dim=-1)

    def random_configurations(self, n: int, generator: torch.Generator | None = None
                              ) -> Float[Tensor, "n dof"]:
        """Uniform samples inside the joint limits (seeds, tests, benchmarks)."""
        u = torch.rand(n, self.dof, generator=generator, dtype=self.dtype).to(self.device)
        return self.lower + u * (self.upper - self.lower)

    def _solver(self, tool: str) -> pk.PseudoInverseIK:
        if tool not in self._solvers:
            if tool not in self.frame_index:
                raise KeyError(f"unknown frame {tool!r}; tools are {self.tools}")
            # built in the chain's own dtype: a default (float32) SerialChain over a float64
            # chain fails inside pytorch-kinematics
            serial = pk.SerialChain(self.chain, tool, dtype=self.dtype, device=self.device)
            s = self.ik_settings
            self._serial[tool] = serial
            self._solvers[tool] = pk.PseudoInverseIK(
                serial,
                num_retries=s.num_retries,
                max_iterations=s.max_iterations,
                lr=s.lr,
                joint_limits=torch.stack([self.lower, self.upper], dim=1),
                pos_tolerance=s.position_tolerance,
                rot_tolerance=s.rotation_tolerance,
                early_stopping_any_converged=True,
            )
            log.debug("built IK solver for tool %s", tool)
        return self._solvers[tool]

    def _initial_configs(self, n: int, seeds: Tensor | None) -> Float[Tensor, "n retries dof"]:
        """Random restarts inside the limits; with seeds, the seed and jittered copies first.

        A seed (the current configuration, or a neighbour's solution) makes the solution land
        near it, which keeps transfers short; the random restarts keep success high when the
        seed lies in the wrong IK branch.
        """
        retries = self.ik_settings.num_retries
        span = self.upper - self.lower
        configs = self.lower + torch.rand(n, retries, self.dof, dtype=self.dtype,
                                          device=self.device) * span
        if seeds is not None:
            seeds = self.as_tensor(seeds).expand(n, -1)
            n_seeded = max(1, retries // 2)
            noise = torch.randn(n, n_seeded, self.dof, dtype=self.dtype, device=self.device)
            noise[:, 0] = 0.0
            jittered = seeds.unsqueeze(1) + self.ik_settings.seed_noise_rad * noise
            configs[:, :n_seeded] = torch.clamp(jittered, self.lower, self.upper)
        return configs

    def pose_error(self, q: ArrayOrTensor, target: Float[Tensor, "n 4 4"], tool: str
                   ) -> tuple[Float[Tensor, " n"], Float[Tensor, " n"]]:
        """Position error [m] and rotation angle error [rad] of each configuration's tool."""
        pose = self.forward(q, tool)
        target = torch.as_tensor(target, dtype=self.dtype, device=self.device)
        position = (pose[:, :3, 3] - target[:, :3, 3]).norm(dim=-1)
        relative = pose[:, :3, :3].transpose(1, 2) @ target[:, :3, :3]
        cos = ((relative.diagonal(dim1=1, dim2=2).sum(-1) - 1.0) / 2.0).clamp(-1.0, 1.0)
        return position, torch.arccos(cos)

    def solve_ik(
        self,
        target_poses: ArrayOrTensor,
        seeds: ArrayOrTensor | None = None,
        tool: str = "poke_tip",
    ) -> tuple[Float[Tensor, "n dof"], Bool[Tensor, " n"]]:
        """Joint configurations reaching each target pose, and whether each one did.

        Success means within `position_tolerance` / `rotation_tolerance` (2 mm / 2 deg by
        default) and inside the joint limits, re-checked here by FK rather than trusted from
        the solver's own bookkeeping. Of several converged retries the one closest to the seed
        (or the first) wins. Where a target failed, the returned row is the best attempt.

        The roll about the tool axis is fixed: PseudoInverseIK weights errors per base-frame
        axis only, so leaving the tool-z rotation free would need several roll samples per
        target (a multiple of the cost), which callers can do by passing rotated targets.
        """
        target = torch.as_tensor(target_poses, dtype=self.dtype, device=self.device)
        if target.ndim == 2:
            target = target.unsqueeze(0)
        n = target.shape[0]
        seed_tensor = None if seeds is None else self.as_tensor(seeds)
        solver = self._solver(tool)
        solver.initial_config = self._initial_configs(n, seed_tensor)
        with torch.no_grad():
            result = solver.solve(pk.Transform3d(matrix=target, dtype=self.dtype,
                                                 device=self.device))
        solutions = result.solutions  # (n, retries, dof)
        error = result.err_pos + result.err_rot  # (n, retries); both tiny once converged
        score = torch.where(result.converged, torch.zeros_like(error), 1e3 + error)
        if seed_tensor is not None:
            distance = (solutions - seed_tensor.expand(n, -1).unsqueeze(1)).abs().sum(-1)
            score = score + 1e-3 * distance
        best = score.argmin(dim=1)
        q = solutions[torch.arange(n, device=self.device), best]
        position, rotation = self.pose_error(q, target, tool)
        s = self.ik_settings
        success = ((position <= s.position_tolerance) & (rotation <= s.rotation_tolerance)
                   & self.within_limits(q))
        log.debug("IK %s: %d/%d targets reached", tool, int(success.sum()), n)
        return q, success
