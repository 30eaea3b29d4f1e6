"""A freshly scaffolded mode installs with its test extra, passes its own tests and maps a
scene: the path docs/sdk.md walks a mode author along, end to end."""

from __future__ import annotations

import json
import os
import site
import subprocess
import sys
import venv
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[2]
MODE = "hardness-tap"  # hyphenated, as mode ids are
DISTRIBUTION = "probefield-hardness-tap"
PACKAGE, PROPERTY = "probefield_hardness_tap", "hardness_tap"

#: A scene the test writes: the scaffold's press-to-depth force (N) as each object's truth.
SCENE = f"""
name: press-force-test
description: A soft and a rigid box; truth is the force a 4 mm press reads on each.
camera: {{width: 160, height: 120, fx: 153.75, fy: 153.75}}
table: {{properties: {{{PROPERTY}: 0.0}}}}
properties:
  {PROPERTY}: {{kind: continuous, source: extra, extra_name: {PROPERTY}, unit: N}}
objects:
  - name: soft-box
    shape: {{kind: box, size: [0.08, 0.08, 0.05]}}
    pose: {{position: [0.50, -0.10, 0.025]}}
    appearance: {{color: "#c9a06a"}}
    physics: {{mass_kg: 0.1, stiffness_n_per_m: 300, fixed: true}}
    properties: {{{PROPERTY}: 1.5}}
  - name: rigid-box
    shape: {{kind: box, size: [0.07, 0.07, 0.06]}}
    pose: {{position: [0.50, 0.10, 0.03]}}
    appearance: {{color: "#a7abb0"}}
    physics: {{mass_kg: 0.4}}
    properties: {{{PROPERTY}: 24.0}}
"""

#: Three interactions, trained by step count so a busy machine trains as much as an idle one.
RUN = f"""
scene: scene.yaml
modes: [{MODE}]
interactions: 3
heldout: false
scan: {{geometry_s: 4.0, views: 4, mesh_resolution: 32}}
training: {{per_interaction_s: 0.3, steps_per_second: 30.0, motion_steps_per_second: 0.0}}
selection: {{confident_below: null, refine_iterations: 0, candidates: 16}}
"""


def pip_install_target(package: Path, target: Path) -> None:
    subprocess.run(
        [sys.executable, "-m", "pip", "install", "--quiet", "--no-deps", "--no-build-isolation",
         "--target", str(target), str(package)],
        check=True, capture_output=True, text=True,
    )


class Author:
    """A throw-away environment seeing everything this one has, to pip-install into."""

    def __init__(self, root: Path, config_dir: Path) -> None:
        self.root = root
        env_dir = root / "venv"
        venv.create(env_dir, with_pip=False)
        purelib = subprocess.run(
            [str(env_dir / "bin" / "python"), "-c", "import sysconfig;"
             "print(sysconfig.get_paths()['purelib'])"],
            check=True, capture_output=True, text=True).stdout.strip()
        # this environment's packages (pip, pytest, the core and SDK) and their .pth files
        outer = [*site.getsitepackages(), site.getusersitepackages()]
        Path(purelib, "outer_environment.pth").write_text(
            "".join(f"import site; site.addsitedir({d!r})\n" for d in outer))
        self.python = str(env_dir / "bin" / "python")
        self.env = {**os.environ, "PROBEFIELD_CONFIG_DIR": str(config_dir)}
        for name in ("PROBEFIELD_PLUGINS", "PROBEFIELD_STRICT_PLUGINS"):
            self.env.pop(name, None)

    def run(self, *args: str, timeout: float = 240) -> subprocess.CompletedProcess[str]:
        return subprocess.run([self.python, *args], capture_output=True, text=True,
                              env=self.env, cwd=self.root, timeout=timeout)


@pytest.fixture(scope="module")
def author(tmp_path_factory) -> Author:
    """`probefield new-mode hardness-tap`, then `pip install -e 'DIR[test]'`."""
    root = tmp_path_factory.mktemp("author")
    person = Author(root, root / "config")
    created = person.run("-m", "probefield", "new-mode", MODE, "--dir", str(root))
    assert created.returncode == 0, created.stderr
    assert f"pip install -e '{root / DISTRIBUTION}[test]'" in created.stdout
    installed = person.run("-m", "pip", "install", "--no-build-isolation", "-e",
                           f"{root / DISTRIBUTION}[test]")
    assert installed.returncode == 0, installed.stdout + installed.stderr
    assert "does not provide the extra" not in installed.stdout + installed.stderr
    return person


@pytest.fixture(scope="module")
def mapped(author: Author) -> Path:
    """A 3-interaction run of the new mode on a scene the author wrote; its record."""
    (author.root / "scene.yaml").write_text(SCENE)
    (author.root / "run.yaml").write_text(RUN)
    run = author.run("-m", "probefield", "run", "--config", "run.yaml", "--out", "record")
    assert run.returncode == 0, run.stdout + run.stderr
    return author.root / "record"


def test_a_hyphenated_mode_is_scaffolded_under_one_set_of_names(author):
    package = author.root / DISTRIBUTION
    assert (package / PACKAGE / "__init__.py").exists()
    assert (package / "tests" / f"test_{PACKAGE}.py").exists()
    listed = author.run("-m", "probefield", "modes", "--json")
    modes = {m["id"]: m for m in json.loads(listed.stdout)}
    assert modes[MODE]["distribution"] == DISTRIBUTION and modes[MODE]["status"] == "ok"
    assert f'property="{PROPERTY}"' in (package / PACKAGE / "__init__.py").read_text()


def test_the_installed_mode_passes_its_generated_tests(author):
    tests = author.run("-m", "pytest", "-q", "-p", "no:cacheprovider",
                       str(author.root / DISTRIBUTION / "tests"))
    assert tests.returncode == 0, tests.stdout + tests.stderr
    assert "9 passed" in tests.stdout


def test_the_new_mode_maps_a_scene_in_a_three_interaction_run(mapped):
    metrics = json.loads((mapped / "metrics.json").read_text())
    assert metrics["status"] == "finished" and metrics["interactions"] == 3
    entries = [json.loads(line) for line in (mapped / "interactions.jsonl").read_text()
               .splitlines()]
    assert [e["mode"] for e in entries] == [MODE] * 3
    measured = [e for e in entries if e["success"]]
    assert measured, [e["reason"] for e in entries]
    for e in measured:
        assert 0.0 <= e["label"]["value"] <= 30.0 and "force_n" in e["label"]["detail"]
    assert f"{PROPERTY}.l1" in metrics["curve"][-1]


def test_a_recorded_trace_of_the_run_relabels_as_recorded(author, mapped):
    entries = [json.loads(line) for line in (mapped / "interactions.jsonl").read_text()
               .splitlines()]
    index = next(e["index"] for e in entries if e["success"])
    script = (
        "import sys; from probefield_sdk.testing import load_trace;"
        f"from {PACKAGE}.parts import ForceAtDepth, Settings;"
        "t = load_trace(sys.argv[1], int(sys.argv[2]));"
        "print(t.mode, ForceAtDepth(Settings()).convert(t).value)"
    )
    out = author.run("-c", script, str(mapped), str(index))
    assert out.returncode == 0, out.stderr
    mode, value = out.stdout.split()
    recorded = next(e for e in entries if e["index"] == index)["label"]["value"]
    assert mode == MODE and float(value) == pytest.approx(recorded)


def test_the_report_shows_each_labels_detail_and_confidence(author, mapped):
    report = author.run("-m", "probefield", "report", str(mapped))
    assert report.returncode == 0, report.stderr
    page = (mapped / "report.html").read_text()
    assert "<th>detail</th>" in page and page.count("force_n ") >= 3
    assert "(confidence " in page


def test_each_label_image_has_a_legend_under_its_panels(mapped):
    import cv2

    from probefield.record.images import UPSCALE, ramp_legend

    strip = cv2.imread(str(mapped / "images" / "0001.png"))[..., ::-1]
    panel_h, panel_w = 120 * UPSCALE, strip.shape[1] // 5
    assert strip.shape[0] > panel_h, "no legend band under the panels"
    legend = strip[panel_h:, 2 * panel_w : 3 * panel_w]  # under the prediction
    ramp = ramp_legend(panel_w, "0", "30")[4:14]
    np.testing.assert_array_equal(legend[4:14], ramp)


@pytest.mark.parametrize(
    ("bad", "hint"),
    [("Hardness", "try 'hardness'"), ("1st", ""), ("hardness_tap", "try 'hardness-tap'"),
     ("tap--twice", "try 'tap-twice'"), ("trailing-", "try 'trailing'"), ("x" * 41, "")],
)
def test_bad_mode_names_are_refused_with_the_rule_and_a_suggestion(tmp_path, run_cli, bad, hint):
    result = run_cli("new-mode", bad, "--dir", str(tmp_path))
    assert result.code == 2 and "mode name" in result.stderr
    assert "joined by single hyphens" in result.stderr and hint in result.stderr
    assert not any(tmp_path.iterdir())


def test_existing_directory_is_not_overwritten(tmp_path, run_cli):
    (tmp_path / DISTRIBUTION).mkdir()
    result = run_cli("new-mode", MODE, "--dir", str(tmp_path))
    assert result.code == 2 and "already exists" in result.stderr


def test_temperature_example_is_discovered_once_installed(tmp_path, run_cli):
    target = tmp_path / "installed"
    pip_install_target(REPO / "examples" / "temperature", target)
    env = {"PYTHONPATH": os.pathsep.join([str(target), os.environ.get("PYTHONPATH", "")])}
    modes = {m["id"]: m for m in run_cli("modes", "--json", env=env).json()}
    assert modes["temperature"]["distribution"] == "probefield-temperature"
    assert modes["temperature"]["needs"] == ["thermometer"]
