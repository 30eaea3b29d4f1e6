"""What one run of the experimenter does, as a validated YAML-able model.

A run config is read from YAML (`--config FILE`), then command-line flags override single
fields, and the resolved result is written to the record as `config.yaml`, so a record
always says exactly what produced it and `--resume` can continue it unchanged.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Literal

import yaml
from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from probefield.config.errors import ConfigError
from probefield.config.kinds import detect_kind
from probefield.config.loading import read_yaml, validate_model
from probefield.experiment.robot_config import (
    RobotConfig,
    SimRobotConfig,
    cell_file_as_robot,
    normalise_robot,
)


class RunConfigError(ConfigError):
    """A run config file or flag is invalid; the message names the file and field."""


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid")


class ScanConfig(_Model):
    """The initial scan: wrist-camera views on a ring aimed at the table centre."""

    views: int = Field(8, ge=1, le=32, description="Views tried on the ring (unreachable "
                       "ones are dropped).")
    radius_m: float | None = Field(None, gt=0.0, le=1.0, description="Ring radius around "
                                   "the centre; None: the scene's `scan.radius_m` (0.45 m "
                                   "unless the scene says).")
    height_m: float | None = Field(None, gt=0.1, le=1.0, description="Ring height above the "
                                   "table; None: the scene's `scan.height_m` (0.5 m unless "
                                   "the scene says).")
    phase_deg: float | None = Field(None, ge=-180, le=180, description="Where on the ring "
                                    "the first view is, from the robot's side; None: the "
                                    "scene's `scan.phase_deg` (0 unless the scene says).")
    overhead_view: bool = Field(True, description="After the ring, a look straight down "
                                "over the table centre (not a keyframe): the arm waits there "
                                "between interactions and looks there for a disturbance, since "
                                "a tool acting from above stands in nearly its posture "
                                "(transfers to targets about half as long as from a ring "
                                "view). Targets are still chosen, and the map scored, in the "
                                "ring's interaction view. Off: the arm returns to the "
                                "interaction view, as before.")
    overhead_height_m: float = Field(0.65, gt=0.1, le=1.0, description="The overhead view's "
                                     "height above the table: at the wrist camera's field of "
                                     "view it sees about 0.5 x 0.7 m of the table.")
    geometry_s: float = Field(30.0, ge=0.0, description="Training (s) on the scan before the "
                              "first interaction: geometry and colour only; it starts in "
                              "the moves between the views, on the keyframes so far, and "
                              "what those do not use trains after the last view.")
    mesh_resolution: int = Field(64, ge=16, le=256, description="Voxels along the workspace's "
                                 "longest side for the collision mesh.")


class TrainingSchedule(_Model):
    """Training between interactions."""

    per_interaction_s: float = Field(4.0, ge=0.0, description="Training (s) on each label, "
                                     "first while the robot returns to the view (it waits "
                                     "only on what the return leaves), besides the training "
                                     "that runs while it acts. 4 s is about what a return "
                                     "lasts: on the public bench 2 s ended lower at 30 "
                                     "interactions on the spectro scenes and was no "
                                     "sooner to 0.9 (docs/results.md).")
    background: bool = Field(True, description="Keep training in a thread while the robot "
                             "moves (the paper's online mapping).")
    steps_per_second: float | None = Field(None, gt=0.0, description="Turn every training "
                                           "budget given in seconds (scan.geometry_s, "
                                           "per_interaction_s, re-fits) into this many "
                                           "optimiser steps per second, so a run trains the "
                                           "same whatever else loads the machine (the bench "
                                           "sets it); None: wall-clock seconds. In the "
                                           "simulator the training while the robot moves "
                                           "is then counted too, at motion_steps_per_second; "
                                           "on a real arm it stays time-bound.")
    motion_steps_per_second: float = Field(1.0, ge=0.0, description="With steps_per_second "
                                           "in the simulator: optimiser steps per simulated "
                                           "second of the robot's motion that the training "
                                           "thread runs (it waits when ahead; a shortfall "
                                           "is trained after the motion). The simulator runs "
                                           "about 15x faster than real time on a 2-core CPU, "
                                           "so 1.0 is about what the thread trains in the "
                                           "wall time of the motion.")
    table_confidence: float = Field(0.3, gt=0.0, le=1.0, description="Weight of the automatic "
                                    "table label, below one so it cannot outvote measurements.")
    keep_labels_after_change: bool = Field(True, description="After a scene-changing "
                                           "interaction, put earlier measurements back on the "
                                           "new keyframe where their 3D points still show "
                                           "(beyond the paper, which drops them and relies "
                                           "on the weights' memory).")
    label_all_views: bool = Field(True, description="Also put each measurement on the other "
                                  "keyframes where its 3D point is visible (beyond the paper, "
                                  "which labels one keyframe).")


class SelectionConfig(_Model):
    """Where to act next."""

    width: int = Field(160, ge=32, le=640, description="Width (px) at which the interaction "
                       "view is rendered for selection and evaluation.")
    views: Literal["first", "all"] = Field("first", description="'first': query the first "
                                           "keyframe only (the paper); 'all': every scan view.")
    candidates: int = Field(64, ge=1, le=1024, description="Ranked pixels checked with IK and "
                            "the path check per view.")
    reach_m: float = Field(0.8, gt=0.0, description="Horizontal reach pre-filter (m).")
    coverage_m: float = Field(0.05, gt=0.0, description="Continuous heads: the selection score "
                              "is at least 1 - exp(-(d / coverage_m)^2), d the distance to the "
                              "nearest measurement (beyond the paper).")
    coverage_normal_deg: float | None = Field(45.0, gt=0.0, le=180.0, description=
                                              "Continuous heads: a measurement covers only "
                                              "surface turned less than this from its own "
                                              "(a push on a box's end face does not cover "
                                              "its long side round the corner); None: by "
                                              "distance alone. On the heavy box, seeds 0-4: "
                                              "seed 4 58.5 -> 41.4 % (its second push went "
                                              "to the long side by that corner), seeds 0-3 "
                                              "the same pushes.")
    categorical_coverage: float = Field(0.5, ge=0.0, le=1.0, description="Categorical heads: "
                                        "also rank by this weight times that coverage term, "
                                        "so objects far from every measurement get asked "
                                        "even when the map is (falsely) confident (beyond "
                                        "the paper); 0: the paper's pure entropy.")
    categorical_coverage_end: float | None = Field(
        None, ge=0.0, le=1.0, description="If set, the categorical coverage weight falls "
        "linearly from categorical_coverage at the first interaction to this at the last: "
        "explore every object first, then refine the boundaries; None: constant.")
    coverage_surfaces: bool = Field(True, description="Categorical heads: count the coverage "
                                    "term only on surfaces (bounded by the capture's depth "
                                    "steps) that hold no measurement yet, so one reading "
                                    "settles a surface and the rest go where the map is "
                                    "unsure (beyond the paper); false: by distance alone.")
    unreadable_after: int | None = Field(2, ge=1, description="After this many failed "
                                         "readings (invalid_reading, no_contact, saturated) "
                                         "on one surface of a view (bounded by the capture's "
                                         "depth steps), the mode does not ask that surface "
                                         "again: an object that rolls or tips under the tool "
                                         "keeps its map uncertain and would draw the rule "
                                         "back to it (beyond the paper); None: only a disc "
                                         "around each failed pixel is masked.")
    refine_iterations: int = Field(600, ge=0, le=2000, description="Categorical maps: "
                                   "average the class probabilities with their neighbours "
                                   "this many times (at 160 px), never across a depth step "
                                   "of the view's capture, so a region's class reaches up "
                                   "to its visible outline (beyond the paper); 0: the "
                                   "field's map as rendered. 600 rather than 150: on the "
                                   "final fields of six laundry-pile runs, 0.914 against "
                                   "0.900 mIoU (0.14 s a render).")
    confident_below: float | None = Field(None, ge=0.0, le=1.0, description="Stop early when "
                                          "no pixel the mode could act on has a normalised "
                                          "uncertainty above this; None: always run all "
                                          "interactions.")


class DisturbanceConfig(_Model):
    """Beyond the paper: notice a knocked-over object and re-scan instead of a manual reset."""

    enabled: bool = True
    surge: float = Field(0.01, gt=0.0, le=1.0, description="Rise, over its value after the "
                         "scan, of the share of the interaction view's explained pixels that a "
                         "new capture contradicts (depth off by > 1.5 cm or 3%), that counts as "
                         "a disturbance.")
    max_rescans: int = Field(3, ge=0, description="Re-scans allowed in one run.")


class RunConfig(_Model):
    """One run: a scene, the modes to run on it, how many interactions, how to choose."""

    scene: str = Field("rigidity-mix", description="Built-in scene name or a scene YAML file.")
    modes: list[str] = Field(default_factory=lambda: ["poke"], min_length=1,
                             description="Mode ids; several map several properties in one run "
                             "(one head each), taking turns.")
    mode_settings: dict[str, dict[str, Any]] = Field(
        default_factory=dict, description="Per mode id: settings overriding its defaults.")
    interactions: int = Field(20, ge=0, le=1000)
    count_failed: bool = Field(True, description="Failed interactions (no IK, collision, "
                               "sensor fault) count towards `interactions`, as the paper's "
                               "interaction counts do; False: go on until that many "
                               "succeed (the stop after 8 failures in a row still holds).")
    max_mode_errors: int = Field(3, ge=1, description="Interactions in a row whose mode part "
                                 "(primitive, sensor or converter) raised, after which the "
                                 "run stops as `mode_failing`, naming the mode: a bug will "
                                 "not fix itself, and the record stays resumable once the "
                                 "mode is fixed.")
    strategy: str = Field("reach", description="reach (the default: entropy times the "
                          "uncertain surface a reading would settle), entropy (the paper's "
                          "rule with each mode's boundary suppression), paper-clip, "
                          "paper-gaussian, random, segment or a plugin's.")
    strategy_options: dict[str, Any] = Field(
        default_factory=dict,
        description="Keyword options of the strategy (entropy: suppression "
        "clip|gaussian|erode|none, clip relative|absolute; unset, each mode's: 'none' for a "
        "mode whose readings are clean on a boundary (boundary_readings; none of the "
        "built-ins), else 'erode'; reach: those and length_m, colour_lab, travel_tie, "
        "stride, sample_stride).")
    preset: Literal["default", "paper"] = "default"
    seed: int = 0
    robot: RobotConfig = Field(
        default_factory=SimRobotConfig, description="Which robot: `{kind: sim}` (in `scene`), "
        "`{kind: franka, cell: real.yaml}` (the real arm in its cell, docs/real-robot.md) or "
        "a registered backend's `{kind: ..., options: {...}}`. The older `robot: sim|franka` "
        "with a top-level `franka:` cell still loads.")
    device: str = Field("cpu", description="Torch device of the field: cpu, cuda, cuda:N.")
    threads: int | None = Field(None, ge=1, description="Torch CPU threads; None: torch's.")
    images: bool = Field(True, description="Write the per-interaction PNGs.")
    snapshots: bool = Field(True, description="Keep the field's weights after the scan and "
                            "after each interaction (`snapshots/`, about 0.1 MB each), so "
                            "`probefield view` can replay the map as it grew.")
    rerun: bool = Field(False, description="Also log the live run to a rerun recording "
                        "(`rerun.rrd` in the record; needs the rerun-sdk extra).")
    heldout: bool = Field(True, description="In simulation, also score the map from the "
                          "scene's fixed cameras at the end.")
    scan: ScanConfig = Field(default_factory=ScanConfig)
    training: TrainingSchedule = Field(default_factory=TrainingSchedule)
    selection: SelectionConfig = Field(default_factory=SelectionConfig)
    disturbance: DisturbanceConfig = Field(default_factory=DisturbanceConfig)

    @model_validator(mode="before")
    @classmethod
    def _older_robot_fields(cls, data: Any) -> Any:
        return normalise_robot(data) if isinstance(data, dict) else data

    @field_validator("modes")
    @classmethod
    def _distinct(cls, modes: list[str]) -> list[str]:
        if len(set(modes)) != len(modes):
            raise ValueError(f"modes repeat: {modes}")
        return modes


class _ExplicitNull:
    """A value the command line sets to null (`--set KEY=null`): unlike None, which means
    "not given", it replaces the file's value."""

    def __repr__(self) -> str:
        return "null"


#: `--set KEY=null`: set the field to None (an override of None leaves the field alone).
EXPLICIT_NULL = _ExplicitNull()


def parse_setting(text: str) -> tuple[str, Any]:
    """`KEY=VALUE` of `--set` (a dotted run-config field, a YAML value) as (key, value);
    `null` becomes `EXPLICIT_NULL`. Raises RunConfigError naming what is wrong."""
    key, sep, raw = text.partition("=")
    key = key.strip()
    if not sep or not key:
        raise RunConfigError(f"--set {text!r}: give KEY=VALUE, a dotted run-config field and "
                             "its value, e.g. --set selection.views=all")
    try:
        value = yaml.safe_load(raw) if raw.strip() else ""
    except yaml.YAMLError as exc:
        raise RunConfigError(f"--set {text!r}: the value is not YAML ({exc})") from None
    return key, EXPLICIT_NULL if value is None else value


def load_run_config(path: str | Path | None = None, **overrides: Any) -> RunConfig:
    """The config in `path` (or the defaults), with dotted-key overrides applied.

    `overrides` maps field paths such as `interactions` or `scan.geometry_s` to values;
    None values are skipped, so argparse defaults of None leave the file's values alone
    (`EXPLICIT_NULL` sets a field to None).
    `robot` (a kind) and `franka` (a cell) are the older spellings of `robot.kind` and
    `robot.cell`. A robot cell's own real.yaml given as `path` with the robot franka is
    that run's cell, the rest defaults (`probefield run --robot franka --config real.yaml`).
    """
    overrides = _newer_spelling({k: None if v is EXPLICIT_NULL else v
                                 for k, v in overrides.items() if v is not None})
    data: dict[str, Any] = {}
    source: str | Path = "the command line"
    base: Path | None = None
    if path is not None:
        path = Path(path)
        source, base = path, path.resolve().parent
        data = read_yaml(path, allow_empty=True, error=RunConfigError)
        kind = detect_kind(data)
        if kind == "scene":
            raise RunConfigError(f"{path}: a scene file (it has `objects`), not a run config: "
                                 "pass it as --scene (or `scene:` in a run config)")
        if kind == "cell":
            data = {"robot": cell_file_as_robot(path, data, overrides.get("robot.kind"),
                                                error=RunConfigError)}
    for key, value in sorted(overrides.items(), key=lambda item: item[0] != "robot.kind"):
        if key == "robot.kind":
            data = _with_robot_kind(data, value)
            continue
        node = data
        *parents, leaf = key.split(".")
        for part in parents:
            if not isinstance(node.get(part), dict):
                node[part] = {"kind": node[part]} if part == "robot" and part in node else {}
            node = node[part]
        node[leaf] = value
        if key == "robot.cell":
            data.pop("franka", None)  # the command line's cell wins over the file's
    # in today's spelling before validating, so every error names a path that exists in it
    data = normalise_robot(data)
    return validate_model(RunConfig, data, source=source, base_dir=base, error=RunConfigError)


def _newer_spelling(overrides: dict[str, Any]) -> dict[str, Any]:
    out = dict(overrides)
    if isinstance(out.get("robot"), str):
        out["robot.kind"] = out.pop("robot")
    if "franka" in out:
        out["robot.cell"] = out.pop("franka")
    return out


def _with_robot_kind(data: dict[str, Any], kind: str) -> dict[str, Any]:
    """Another robot kind than the file's replaces its robot section (a franka's cell
    means nothing to the simulator); the same kind keeps it."""
    robot = data.get("robot")
    current = robot.get("kind", "sim") if isinstance(robot, dict) else robot or "sim"
    if current == kind:
        return data
    return {**data, "robot": {"kind": kind}}


def dump_run_config(config: RunConfig) -> str:
    return yaml.safe_dump(config.model_dump(mode="json"), sort_keys=False)
