"""Kill runs with SIGKILL at random moments of each phase, resume each time, check the record.

    python benchmarks/chaos.py [--runs 3] [--kills 10] [--interactions 6] [--scene tiny-test]
        [--seed 0] [--out /tmp/probefield-chaos] [--json docs/results/chaos.json]

Bar (issue 23): >= 30 kills over >= 3 runs, 0 lost or duplicated interactions, every resume
succeeds; the checkpoint loads and the final mIoU is within noise of an unkilled run.

How a kill is aimed, and how its phase is decided. Each run is `python -m probefield -v run`
(then `run --resume`) with stdout and stderr on one pipe, read line by line as it comes. The
loop writes a line as each phase starts: `scanning ...` and `fitting geometry` (the scan and
the geometry training after it, also on every resume), `interaction N: selecting`, `acting`,
`returning` (back to the view, label, look again), `training`, `recording` (trace, curve
point, JSONL line, images, checkpoint, metrics) and `finishing` (held-out scores, meshes,
final metrics). For each kill a target phase is drawn; when its start line arrives the
process gets SIGKILL after a delay drawn uniformly from 0 to the phase's usual length
(measured in this benchmark so far, a prior until then). The phase a kill is reported in is
not the target: it is the last phase-start line the process wrote before it died (its whole
output is read after the kill), so a delay that outlasted its phase counts in the next one.

"Within noise": a resumed run re-scans, refits and restarts its target choice, so after the
first kill it is another random run of the same config. The noise it is compared with is
the range of the final mIoU of unkilled runs of the same config over the seeds used here
(one unkilled run per seed; an unkilled run of one seed repeats exactly). Each resume also
trains the field again on its new keyframes (`--resume` refits 5 s), so a run killed ten
times has trained more than an unkilled one and may end higher: the bar is one-sided, a
killed run must not end more than the noise below its unkilled twin (the table shows the
difference either way).
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import os
import random
import re
import signal
import statistics
import subprocess
import sys
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

#: The run's own lines that start a phase, and the phase each starts.
PHASE_LINES = [
    (re.compile(r"^\s+scanning \.\.\."), "scan"),
    (re.compile(r"disturbance after interaction \d+: re-scanning"), "scan"),
    (re.compile(r"^\s+fitting geometry"), "fit"),
    (re.compile(r"DEBUG: interaction \d+: selecting"), "select"),
    (re.compile(r"DEBUG: interaction \d+: acting"), "act"),
    (re.compile(r"DEBUG: interaction \d+: returning"), "return"),
    (re.compile(r"DEBUG: interaction \d+: training"), "train"),
    (re.compile(r"DEBUG: interaction \d+: recording"), "record"),
    (re.compile(r"DEBUG: finishing"), "finish"),
]
#: Seconds a phase usually lasts at the default sizes, until this benchmark has measured it.
PRIOR_S = {"startup": 8.0, "scan": 6.0, "fit": 15.0, "select": 0.5, "act": 1.0,
           "return": 0.5, "train": 0.4, "record": 0.3, "finish": 3.0}
#: The phases the issue asks kills in (scan, training, act, record write), then the rest.
REQUIRED = ("scan", "fit", "act", "train", "record")
OTHERS = ("select", "return")
FAST = ["--geometry-s", "8", "--train-s", "0.5", "--steps-per-second", "30"]


#: The run processes started and not yet ended, killed if this benchmark is stopped.
RUNNING: set[subprocess.Popen] = set()
#: One record check at a time (they redirect this process's stdout).
CHECKING = threading.Lock()
#: Set when the benchmark stops: no run process starts any more.
STOPPING = threading.Event()


def probefield(*words: str) -> list[str]:
    return [sys.executable, "-u", "-m", "probefield", "-v", *words]


@dataclass
class Session:
    """One process of a run: its output lines with arrival times and the phases they start."""

    process: subprocess.Popen
    started: float = field(default_factory=time.monotonic)
    lines: list[str] = field(default_factory=list)
    marks: list[tuple[float, str]] = field(default_factory=list)
    reader: threading.Thread | None = None
    ended: float | None = None
    killed: bool = False

    @classmethod
    def start(cls, command: list[str], log_path: Path) -> Session:
        if STOPPING.is_set():
            raise RuntimeError("the benchmark is stopping")
        process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                   text=True, bufsize=1, env={**os.environ,
                                                              "PYTHONUNBUFFERED": "1"})
        session = cls(process)
        RUNNING.add(process)
        session.marks.append((session.started, "startup"))
        session.reader = threading.Thread(target=session._read, args=(log_path,), daemon=True)
        session.reader.start()
        return session

    def _read(self, log_path: Path) -> None:
        assert self.process.stdout is not None
        with open(log_path, "a") as log:
            for line in self.process.stdout:
                now = time.monotonic()
                log.write(f"{now - self.started:9.3f} {line}")
                self.lines.append(line)
                for pattern, phase in PHASE_LINES:
                    if pattern.search(line):
                        self.marks.append((now, phase))
                        break
        self.ended = time.monotonic()

    def wait_for(self, phase: str, occurrence: int, timeout: float) -> float | None:
        """When the `occurrence`-th start of `phase` arrived; None if the process ended or
        the time ran out first."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            seen = [t for t, p in list(self.marks) if p == phase]
            if len(seen) >= occurrence:
                return seen[occurrence - 1]
            if self.process.poll() is not None:
                return None
            time.sleep(0.002)
        return None

    def kill(self) -> int:
        self.process.send_signal(signal.SIGKILL)
        code = self.close()
        self.killed = code == -signal.SIGKILL
        return code

    def close(self, timeout: float = 900) -> int:
        code = self.process.wait(timeout=timeout)
        RUNNING.discard(self.process)
        if self.reader is not None:
            self.reader.join(timeout=30)
        return code

    def landed(self, at: float) -> tuple[str, float]:
        """The phase the process was in when it died at `at`: that of the last phase-start
        line it wrote (read to the end after the kill, so a line written just before the
        kill but read after it counts), and how long before the kill that line arrived."""
        t, phase = self.marks[-1]
        return phase, at - t

    def durations(self) -> dict[str, list[float]]:
        """How long each phase lasted, from its start line to the next (or to the end of
        the output); a phase cut short by a kill is left out."""
        ends = [t for t, _ in self.marks[1:]] + ([] if self.killed or self.ended is None
                                                 else [self.ended])
        out: dict[str, list[float]] = {}
        for (t0, phase), t1 in zip(self.marks, ends, strict=False):
            out.setdefault(phase, []).append(t1 - t0)
        return out

    def error(self) -> str | None:
        text = "".join(self.lines)
        match = re.search(r"^(probefield: error: .*|Traceback .*)$", text, re.M)
        return match.group(1) if match else None


# -- what the record must hold ---------------------------------------------------------------


def jsonl_lines(root: Path) -> tuple[list[bytes], int]:
    """The record's complete lines, and the bytes of a torn last line (0 if none)."""
    path = root / "interactions.jsonl"
    if not path.exists():
        return [], 0
    raw = path.read_bytes()
    lines = raw.splitlines(keepends=True)
    torn = len(lines[-1]) if lines and not lines[-1].endswith(b"\n") else 0
    return [line for line in lines if line.endswith(b"\n")], torn


def checkpoint_in_a_field(root: Path) -> int | None:
    """Load `checkpoint.pt` into a field built from the record's config, as `--resume`
    does; the number of interactions it was saved after (None: no checkpoint yet)."""
    import torch

    from probefield.experiment.active_mode import head_spec
    from probefield.experiment.run_config import load_run_config
    from probefield.field.config import preset
    from probefield.field.trainer import FieldTrainer
    from probefield.plugin_host import shared_registry
    from probefield_sdk.mode_parts import build_mode

    path = root / "checkpoint.pt"
    if not path.exists():
        return None
    state = torch.load(path, map_location="cpu", weights_only=False)
    config = load_run_config(root / "config.yaml")
    registry = shared_registry()
    heads = [head_spec(build_mode(registry, m, config.mode_settings.get(m)))
             for m in config.modes]
    trainer = FieldTrainer(preset(config.preset, device="cpu"), heads, seed=config.seed)
    trainer.field.load_state_dict(state["field"])
    trainer.optimiser.load_state_dict(state["optimiser"])
    return int(state["interactions"])


def record_check(root: Path) -> tuple[int, str]:
    """`probefield record check ROOT`, the command's own code run in this process (a
    process per check would cost seconds of imports each time): exit code, what it said."""
    from probefield.cli.main import main as cli

    said = io.StringIO()
    with CHECKING, contextlib.redirect_stdout(said), contextlib.redirect_stderr(said):
        code = cli(["record", "check", str(root)])
    return code, said.getvalue()


def audit(root: Path, before: list[bytes], final_total: int | None = None) -> dict[str, Any]:
    """What a kill (or the end) left in the record, and every problem with it. `before`: the
    lines the record held at the last audit, which must all still be there, unchanged."""
    problems: list[str] = []
    code, said = record_check(root)
    if code != 0:
        problems.append(f"record check failed: {said[-300:]}")
    lines, torn = jsonl_lines(root)
    indices = [json.loads(line)["index"] for line in lines]
    k = len(lines)
    if indices != list(range(1, k + 1)):
        problems.append(f"interaction indices are {indices}, not 1..{k}")
    if lines[: len(before)] != before:
        problems.append(f"lines recorded before were lost or changed ({len(before)} before, "
                        f"{k} now)")
    metrics = None
    if (root / "metrics.json").exists():
        metrics = json.loads((root / "metrics.json").read_text())  # atomic: never half
        if k and metrics["interactions"] not in (k - 1, k):
            problems.append(f"metrics.json counts {metrics['interactions']} interactions, the "
                            f"record holds {k}")
    saved = checkpoint_in_a_field(root)
    if saved is not None and k and saved not in (k - 1, k):
        problems.append(f"the checkpoint was saved after {saved} interactions, the record "
                        f"holds {k}")
    leftovers = sorted(str(p.relative_to(root)) for p in root.rglob(".*.tmp"))
    missing = [f"{folder}/{i:04d}.{ext}" for i in range(1, k + 1)
               for folder, ext in (("traces", "npz"), ("images", "png"))
               if not (root / folder / f"{i:04d}.{ext}").exists()]
    if missing:
        problems.append(f"files of recorded interactions missing: {missing}")
    if final_total is not None:
        curve = [p["interactions"] for p in (metrics or {}).get("curve", [])]
        if metrics is None or metrics["status"] != "finished":
            problems.append(f"final status {metrics and metrics['status']!r}, not finished")
        if k != final_total or (metrics or {}).get("interactions") != final_total:
            problems.append(f"{k} lines, {(metrics or {}).get('interactions')} in metrics; "
                            f"{final_total} asked")
        if curve != list(range(final_total + 1)):
            problems.append(f"the curve's interaction counts are {curve}")
        if saved != final_total:
            problems.append(f"final checkpoint saved after {saved} interactions")
        if leftovers:
            problems.append(f"temporary files left in the finished record: {leftovers}")
    return {"lines": k, "torn_bytes": torn, "metrics_interactions":
            metrics and metrics["interactions"], "checkpoint_interactions": saved,
            "leftover_tmp": leftovers, "problems": problems, "lines_bytes": lines}


# -- one run under fire ----------------------------------------------------------------------


@dataclass
class Timing:
    """The phases' lengths measured so far (over every session of this benchmark)."""

    seen: dict[str, list[float]] = field(default_factory=dict)
    lock: threading.Lock = field(default_factory=threading.Lock)

    def add(self, session: Session) -> None:
        with self.lock:
            for phase, values in session.durations().items():
                self.seen.setdefault(phase, []).extend(values)

    def usual(self, phase: str) -> float:
        with self.lock:
            values = list(self.seen.get(phase, []))
        return statistics.median(values) if values else PRIOR_S[phase]


def targets(kills: int, rng: random.Random, finish: bool) -> list[str]:
    """Each required phase at least once, the rest drawn; the last kill in `finish`."""
    body = kills - (1 if finish else 0)
    chosen = list(REQUIRED[:body]) + [rng.choice(REQUIRED + OTHERS)
                                      for _ in range(body - len(REQUIRED))]
    rng.shuffle(chosen)
    return chosen + (["finish"] if finish else [])


def chaos_run(seed: int, args: argparse.Namespace, rng: random.Random, timing: Timing,
              out: Path) -> dict[str, Any]:
    root = out / f"killed-s{seed}"
    log_path = out / f"killed-s{seed}.log"
    first = probefield("run", "--scene", args.scene, "--interactions", str(args.interactions),
                       "--seed", str(seed), *FAST, *args.extra, "--out", str(root))
    again = probefield("run", "--resume", str(root))
    kills: list[dict[str, Any]] = []
    problems: list[str] = []
    notes: list[str] = []
    resumes_failed = 0
    before: list[bytes] = []
    command = first
    plan = targets(args.kills, rng, finish=not args.no_finish_kill)
    for number, target in enumerate(plan, start=1):
        lines_now = len(before)
        interaction_phase = target in ("select", "act", "return", "train", "record")
        if interaction_phase and lines_now >= args.interactions - 1 and number < len(plan) - 1:
            # one interaction short of the end, a kill in an interaction might come after
            # the last line and end the run before its kills are done: the scan or fit,
            # which every resume goes through, until the last kills
            target = rng.choice(("scan", "fit"))
            interaction_phase = False
        occurrence = rng.choice((1, 2)) if interaction_phase and \
            lines_now < args.interactions - 2 else 1
        session = Session.start(command, log_path)
        started_at = session.wait_for(target, occurrence, timeout=args.phase_timeout)
        if started_at is None:
            code = session.close()
            timing.add(session)
            if code != 0:
                resumes_failed += command is again
                problems.append(f"kill {number}: the run failed (exit {code}) before phase "
                                f"{target} came: {session.error()}")
            else:
                notes.append(f"seed {seed}: the run finished before kill {number} (aimed at "
                             f"{target}); {number - 1} kill(s)")
            command = None
            break
        delay = rng.uniform(0.0, timing.usual(target))
        time.sleep(max(0.0, started_at + delay - time.monotonic()))
        at = time.monotonic()
        code = session.kill()
        timing.add(session)
        phase, into = session.landed(at)
        if not session.killed:
            if code != 0:
                resumes_failed += command is again
                problems.append(f"kill {number}: the process had ended (exit {code}) before "
                                f"the kill: {session.error()}")
            else:
                notes.append(f"seed {seed}: the run finished before kill {number} (aimed at "
                             f"{target}, {delay:.2f} s in); {number - 1} kill(s)")
            command = None
            break
        if session.error():
            resumes_failed += command is again
            problems.append(f"kill {number}: the session had failed: {session.error()}")
        found = audit(root, before)
        before = found.pop("lines_bytes")
        problems += [f"kill {number} ({phase}): {p}" for p in found["problems"]]
        kills.append({"kill": number, "target": target, "phase": phase,
                      "s_into_phase": round(into, 3), "delay_s": round(delay, 3), **found})
        tmp = len(found["leftover_tmp"])
        print(f"  s{seed} kill {number:2d}: aimed at {target:6s} landed in {phase:6s} "
              f"{into:6.2f} s in | {found['lines']} line(s), metrics "
              f"{found['metrics_interactions']}, checkpoint {found['checkpoint_interactions']}"
              f"{', torn line' if found['torn_bytes'] else ''}"
              f"{f', {tmp} tmp file(s)' if tmp else ''}"
              f"{' | PROBLEMS: ' + '; '.join(found['problems']) if found['problems'] else ''}",
              flush=True)
        command = again
    if command is not None:
        session = Session.start(command, log_path)
        code = session.close()
        timing.add(session)
        if code != 0:
            resumes_failed += command is again
            problems.append(f"the last session exited {code}: {session.error()}")
    found = audit(root, before, final_total=args.interactions)
    found.pop("lines_bytes")
    problems += [f"final: {p}" for p in found["problems"]]
    metrics = json.loads((root / "metrics.json").read_text())
    return {"seed": seed, "record": str(root), "kills": kills, "resumes": len(kills),
            "resumes_failed": resumes_failed, "problems": problems, "notes": notes,
            "final": found,
            "miou": metrics.get("miou"), "heldout_miou": (metrics.get("heldout") or {}).get(
                "rigidity.miou"), "wall_s": metrics.get("wall_s")}


def unkilled_run(seed: int, args: argparse.Namespace, out: Path) -> dict[str, Any]:
    root = out / f"unkilled-s{seed}"
    done = subprocess.run(probefield("run", "--scene", args.scene, "--interactions",
                                     str(args.interactions), "--seed", str(seed), *FAST,
                                     *args.extra, "--quiet", "--out", str(root)),
                          capture_output=True, text=True, timeout=1800)
    if done.returncode != 0:
        raise SystemExit(f"the unkilled run of seed {seed} failed: {done.stderr[-2000:]}")
    metrics = json.loads((root / "metrics.json").read_text())
    return {"seed": seed, "record": str(root), "miou": metrics.get("miou"),
            "heldout_miou": (metrics.get("heldout") or {}).get("rigidity.miou"),
            "wall_s": metrics.get("wall_s")}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=3, help="runs, seeds SEED.. SEED+RUNS-1")
    parser.add_argument("--kills", type=int, default=10, help="kills per run")
    parser.add_argument("--interactions", type=int, default=6)
    parser.add_argument("--scene", default="tiny-test")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=Path("/tmp/probefield-chaos"))
    parser.add_argument("--json", type=Path, default=None, help="write the result here")
    parser.add_argument("--no-finish-kill", action="store_true",
                        help="do not aim each run's last kill at its final files")
    parser.add_argument("--phase-timeout", type=float, default=900.0)
    parser.add_argument("--jobs", type=int, default=1,
                        help="runs at a time (each its own process; the kills stay aimed by "
                        "each run's own lines, only the phases get longer)")
    parser.add_argument("--extra", nargs=argparse.REMAINDER, default=[],
                        help="more `probefield run` options for every run (last)")
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    if any(args.out.iterdir()):
        raise SystemExit(f"{args.out} is not empty; give an empty --out")
    timing = Timing()
    seeds = list(range(args.seed, args.seed + args.runs))
    started = time.monotonic()
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(143))

    def killed(seed: int) -> dict[str, Any]:
        print(f"run seed {seed}: {args.kills} kills", flush=True)
        return chaos_run(seed, args, random.Random(seed), timing, args.out)

    with ThreadPoolExecutor(max(1, args.jobs)) as pool:
        try:
            runs = list(pool.map(killed, seeds))
            print("unkilled runs of the same seeds", flush=True)
            unkilled = dict(zip(seeds, pool.map(lambda s: unkilled_run(s, args, args.out),
                                                seeds), strict=True))
        finally:  # stopped: no new run process, and the running ones killed
            STOPPING.set()
            for process in list(RUNNING):
                process.kill()
    spread = max(u["miou"] for u in unkilled.values()) - min(u["miou"]
                                                              for u in unkilled.values())
    for run in runs:
        run["unkilled_miou"] = unkilled[run["seed"]]["miou"]
        run["miou_delta"] = run["miou"] - run["unkilled_miou"]
        run["within_noise"] = run["miou_delta"] >= -spread - 1e-9
    kills = [k for r in runs for k in r["kills"]]
    by_phase = {p: sum(1 for k in kills if k["phase"] == p)
                for p in ("startup", "scan", "fit", "select", "act", "return", "train",
                          "record", "finish")}
    lost_or_duplicated = sum(1 for r in runs for p in r["problems"]
                             if "indices" in p or "lost" in p)
    result = {
        "command": "python benchmarks/chaos.py " + " ".join(sys.argv[1:]),
        "scene": args.scene, "interactions": args.interactions, "seeds": seeds,
        "kills": len(kills), "kills_by_phase": by_phase,
        "resumes": sum(r["resumes"] for r in runs),
        "resumes_failed": sum(r["resumes_failed"] for r in runs),
        "problems": [p for r in runs for p in r["problems"]],
        "notes": [n for r in runs for n in r["notes"]],
        "lost_or_duplicated": lost_or_duplicated,
        "noise": {"definition": "range of the final mIoU of the unkilled runs over the seeds; "
                  "within noise: killed mIoU >= unkilled mIoU - range", "miou_range": spread},
        "runs": [{k: v for k, v in r.items() if k != "kills"} for r in runs],
        "kill_log": [{"seed": r["seed"], **k} for r in runs for k in r["kills"]],
        "unkilled": list(unkilled.values()),
        "phase_s_median": {p: round(timing.usual(p), 3) for p in PRIOR_S},
        "wall_s": round(time.monotonic() - started, 1),
    }
    print()
    print(f"{'seed':>4} {'kills':>5} {'resumes ok':>10} {'problems':>8} {'mIoU':>6} "
          f"{'unkilled':>8} {'delta':>6} {'in noise':>8}")
    for r in runs:
        print(f"{r['seed']:>4} {len(r['kills']):>5} "
              f"{r['resumes'] - r['resumes_failed']:>4}/{r['resumes']:<5} "
              f"{len(r['problems']):>8} {r['miou']:6.3f} {r['unkilled_miou']:8.3f} "
              f"{r['miou_delta']:+6.3f} {'yes' if r['within_noise'] else 'NO':>8}")
    print(f"kills by phase: {', '.join(f'{p} {n}' for p, n in by_phase.items() if n)}")
    print(f"{len(kills)} kills over {len(runs)} runs; {result['resumes_failed']} failed "
          f"resume(s); {lost_or_duplicated} lost or duplicated interaction problem(s); "
          f"{len(result['problems'])} problem(s) in all; noise (mIoU range of unkilled "
          f"runs over seeds) {spread:.3f}")
    for p in result["problems"]:
        print(f"  problem: {p}")
    for n in result["notes"]:
        print(f"  note: {n}")
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(result, indent=1) + "\n")
        print(f"wrote {args.json}")
    ok = not result["problems"] and all(r["within_noise"] for r in runs)
    sys.exit(0 if ok else 1)


if __name__ == "__main__":
    main()
