"""Small, fast runs of the experiment loop on the tiny scene, for the tests here."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from probefield.experiment.run_state import CURVE_CLOCKS

#: A run small enough for the default suite: a few interactions, seconds of training,
#: counted in steps so that a busy CI machine trains these runs as much as an idle one.
#: The training after each label is half the default's (2 s of 4): with a quarter of it a
#: first label showed on its object one interaction later on one seed of the honest world
#: and not on the next, which is luck, not the behaviour the tests hold.
SMALL = {
    "scene": "tiny-test", "interactions": 4, "scan.geometry_s": 8.0, "scan.views": 6,
    "training.per_interaction_s": 2.0, "training.steps_per_second": 30.0,
    "selection.confident_below": None,
}


def small_run(out: Path, on_event: Any = None, **overrides: Any) -> tuple[dict, Any]:
    """(metrics, session) of an in-process run writing to `out`."""
    from probefield.experiment.session import RunSession

    session = RunSession.prepare(overrides={**SMALL, **overrides}, out=out)
    return session.run(on_event=on_event), session


#: The ideal models (`robot.ideal`), for tests of the loop's bookkeeping that need a given
#: interaction to succeed or fail: the honest world fails a poke of its own now and then
#: (with the entropy rule, seed 0 of tiny-test's first press slipped off an edge the young
#: map misplaced; with `reach` before 24e670c its third did).
IDEAL = {"robot.ideal": True}


#: The record of the default small run (`small_run` with SMALL, seed 0) as the test that
#: pins it compares it: `python tests/experiment/small_runs.py --pin` rewrites it, which a
#: change should do only when it means to change what the loop does.
PINNED = Path(__file__).parent / "data" / "pinned_small_run.json"


#: What two runs of one seed never share (wall seconds), left out of the comparisons.
CLOCKS = CURVE_CLOCKS


def pinned_view(root: Path) -> dict[str, Any]:
    """What a refactoring of the loop must not move: where each interaction acted, what it
    read and labelled, and the map's scores after it and at the end."""
    import json

    entries = [json.loads(line) for line in (root / "interactions.jsonl").read_text()
               .splitlines()]
    metrics = json.loads((root / "metrics.json").read_text())
    keep = ("index", "mode", "pixel", "pixel_native", "point", "surface_point", "success",
            "reason", "label", "labelled_keyframes")
    return {
        "interactions": [{**{k: e[k] for k in keep},
                          "metrics": {k: v for k, v in e["metrics"].items() if k not in CLOCKS}}
                         for e in entries],
        "final": {k: metrics[k] for k in ("status", "miou", "false_confidence", "heldout",
                                          "noi_0.9")},
    }


#: The libraries whose numerics the pinned record depends on: a new release of one (a
#: renderer, a solver, a BLAS) can move a pixel of the choice, which is not a change of
#: the loop. The pin keeps their versions, so a failure says which moved.
LIBRARIES = ("numpy", "scipy", "torch", "mujoco", "opencv-python-headless", "scikit-learn",
             "pytorch-kinematics", "trimesh", "python-fcl")


def library_versions() -> dict[str, str]:
    from importlib import metadata

    return {name: metadata.version(name) for name in LIBRARIES}


#: The environment the pinned run computes under: each numerical library's baseline x86-64
#: kernels and one thread, not the widest the CPU has. With each library's own choice the
#: first poke of the small run landed a pixel apart on an AVX-512 machine and on the one
#: the pin was made on; under these, the first three pokes of both machines agreed.
PORTABLE_NUMERICS = {
    "ATEN_CPU_CAPABILITY": "default", "MKL_CBWR": "COMPATIBLE", "ONEDNN_MAX_CPU_ISA": "SSE41",
    "OPENBLAS_CORETYPE": "Prescott", "NPY_DISABLE_CPU_FEATURES": "X86_V3 X86_V4 AVX512_ICL "
    "AVX512_SPR", "LP_NATIVE_VECTOR_WIDTH": "128", "OMP_NUM_THREADS": "1",
    "MKL_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1",
}


def portable_small_run(out: Path, **overrides: Any) -> dict:
    """The metrics of `small_run` in a process of its own under PORTABLE_NUMERICS (the
    libraries read these when they load, so it cannot be the test's own process)."""
    import json
    import os
    import subprocess
    import sys

    subprocess.run([sys.executable, __file__, "--run", str(out), json.dumps(overrides)],
                   env={**os.environ, **PORTABLE_NUMERICS}, check=True)
    return json.loads((out / "metrics.json").read_text())


def machine() -> dict[str, str]:
    """The CPU the pin was made on: the baseline kernels should give the same numbers on
    another, and when they do not, the failure says it was another CPU."""
    import platform

    model = platform.processor()
    cpuinfo = Path("/proc/cpuinfo")
    if cpuinfo.exists():
        model = next((line.split(":", 1)[1].strip() for line in cpuinfo.read_text()
                      .splitlines() if line.startswith("model name")), model)
    return {"arch": platform.machine(), "cpu": model}


if __name__ == "__main__":
    import json
    import shutil
    import sys
    import tempfile

    if sys.argv[1:2] == ["--run"] and len(sys.argv) == 4:
        small_run(Path(sys.argv[2]), **json.loads(sys.argv[3]))
        sys.exit(0)
    if sys.argv[1:] != ["--pin"]:
        sys.exit("usage: python tests/experiment/small_runs.py --pin")
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "record"
        portable_small_run(out)
        pinned = {"libraries": library_versions(), "machine": machine(), **pinned_view(out)}
        PINNED.write_text(json.dumps(pinned, indent=1, sort_keys=True) + "\n")
        shutil.rmtree(out)
    print(f"wrote {PINNED}")
