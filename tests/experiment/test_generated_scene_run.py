"""The loop on a generated scene: scan -> poke -> label -> map, as on a hand-written one."""

from __future__ import annotations

import json

import numpy as np
from small_runs import small_run

from probefield.scenes import load_scene


def test_a_small_run_on_a_generated_scene_labels_what_it_poked(tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    metrics, _ = small_run(tmp_path / "run", scene="gen:rigidity:1", modes=["poke"],
                           interactions=1)
    assert metrics["status"] == "finished" and metrics["interactions"] == 1
    assert metrics["miou"] is not None  # scored against the generated scene's truth
    scene = load_scene("gen:rigidity:1").scene
    entries = [json.loads(line) for line in
               (tmp_path / "run" / "interactions.jsonl").read_text().splitlines()]
    poked = [e for e in entries if e["success"]]
    assert poked, [e["reason"] for e in entries]
    for entry in poked:  # the label is the class of the object under the probe
        point = np.asarray(entry["point"])
        nearest = min(scene.objects, key=lambda o: np.linalg.norm(
            np.asarray(o.pose.position[:2]) - point[:2]))
        k = nearest.physics.stiffness_n_per_m
        assert entry["label"]["name"] == ("soft" if k is not None and k < 1000 else "rigid")
