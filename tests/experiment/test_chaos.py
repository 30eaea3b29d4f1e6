"""The chaos benchmark at small size: one run SIGKILLed in three phases, resumed each time.

The kills are aimed as `benchmarks/chaos.py` aims them (at the run's own phase-start lines)
but with fixed short delays, so that each lands in the phase aimed at; the record is checked
after every kill and at the end by the benchmark's own audit.
"""

from __future__ import annotations

import importlib.util
import json
import sys
from pathlib import Path

BENCHMARK = Path(__file__).parents[2] / "benchmarks" / "chaos.py"
SPEC = importlib.util.spec_from_file_location("chaos_benchmark", BENCHMARK)
chaos = importlib.util.module_from_spec(SPEC)
sys.modules["chaos_benchmark"] = chaos  # its dataclasses look their module up
SPEC.loader.exec_module(chaos)

CHEAP = ["--scene", "tiny-test", "--interactions", "2", "--geometry-s", "2",
         "--train-s", "0.5", "--steps-per-second", "15"]
#: (phase, seconds after its start line): inside the scan (seconds long), at the start of
#: interaction 1's record write, and inside an act (a second or more).
KILLS = [("scan", 0.3), ("record", 0.0), ("act", 0.2)]


def test_a_run_killed_in_three_phases_resumes_to_a_complete_record(tmp_path):
    root = tmp_path / "run"
    log = tmp_path / "run.log"
    command = chaos.probefield("run", *CHEAP, "--out", str(root))
    before: list[bytes] = []
    landed = []
    for phase, delay in KILLS:
        session = chaos.Session.start(command, log)
        started = session.wait_for(phase, 1, timeout=600)
        assert started is not None, "".join(session.lines)[-3000:]
        chaos.time.sleep(max(0.0, started + delay - chaos.time.monotonic()))
        session.kill()
        assert session.killed and session.error() is None, "".join(session.lines)[-3000:]
        landed.append(session.landed(chaos.time.monotonic())[0])
        found = chaos.audit(root, before)
        assert found["problems"] == [], found["problems"]
        before = found["lines_bytes"]
        command = chaos.probefield("run", "--resume", str(root))
    assert landed == [phase for phase, _ in KILLS]

    session = chaos.Session.start(command, log)
    assert session.close() == 0, "".join(session.lines)[-3000:]
    final = chaos.audit(root, before, final_total=2)
    assert final["problems"] == [], final["problems"]
    assert final["checkpoint_interactions"] == 2
    metrics = json.loads((root / "metrics.json").read_text())
    assert metrics["status"] == "finished" and metrics["miou"] is not None
