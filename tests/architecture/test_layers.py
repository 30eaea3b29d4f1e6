"""The layers of the core stay layers: no package imports one that imports it back, the SDK
knows nothing of the core, and the loop has no special cases for its own built-ins."""

from __future__ import annotations

import ast
from collections import defaultdict
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
CORE = ROOT / "core" / "probefield"


def _imports(path: Path) -> set[str]:
    """Modules a file imports, top-level and inside functions alike (a lazy import is still
    a dependency), but not those only under `if TYPE_CHECKING:`."""
    tree = ast.parse(path.read_text())
    typing_only = {id(node) for block in ast.walk(tree) if isinstance(block, ast.If)
                   and ast.unparse(block.test).endswith("TYPE_CHECKING")
                   for node in ast.walk(block)}
    out = set()
    for node in ast.walk(tree):
        if id(node) in typing_only:
            continue
        if isinstance(node, ast.Import):
            out |= {alias.name for alias in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            out.add(node.module)
    return out


def _package_graph() -> dict[str, set[str]]:
    """core package -> the core packages it imports (e.g. 'experiment' -> {'field', ...})."""
    graph: dict[str, set[str]] = defaultdict(set)
    for path in CORE.rglob("*.py"):
        parts = path.relative_to(CORE).parts
        if len(parts) < 2:
            continue  # probefield/__init__.py, __main__.py
        package = parts[0]
        for name in _imports(path):
            bits = name.split(".")
            if bits[0] == "probefield" and len(bits) > 1 and bits[1] != package:
                graph[package].add(bits[1])
    return graph


def _cycle(graph: dict[str, set[str]]) -> list[str] | None:
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(node: str) -> list[str] | None:
        state[node] = 1
        stack.append(node)
        for other in sorted(graph.get(node, ())):
            if state.get(other) == 1:
                return [*stack[stack.index(other):], other]
            if other not in state and (found := visit(other)):
                return found
        stack.pop()
        state[node] = 2
        return None

    for node in sorted(graph):
        if node not in state and (found := visit(node)):
            return found
    return None


def test_no_core_package_imports_one_that_imports_it_back():
    cycle = _cycle(_package_graph())
    assert cycle is None, f"import cycle between core packages: {' -> '.join(cycle)}"


def test_the_cycle_check_finds_a_cycle():
    assert _cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert _cycle({"a": {"b"}, "b": {"c"}}) is None


def test_capture_types_sit_below_the_field_the_robot_and_the_simulator():
    graph = _package_graph()
    assert graph.get("camera", set()) == set()
    for package in ("field", "robot", "sim"):
        assert "camera" in graph[package]
    assert not graph["field"] & {"robot", "sim", "motion", "experiment"}


def test_the_sdk_imports_nothing_of_the_core_nor_the_heavy_libraries():
    heavy = {"probefield", "torch", "mujoco", "fcl", "pytorch_kinematics"}
    for path in (ROOT / "sdk" / "probefield_sdk").rglob("*.py"):
        used = {name.split(".")[0] for name in _imports(path)}
        assert not used & heavy, f"{path.relative_to(ROOT)} imports {used & heavy}"


def test_the_loop_treats_built_in_strategies_and_robots_like_anyone_elses():
    for path in (CORE / "experiment").glob("*.py"):
        text = path.read_text()
        assert "SegmentStrategy" not in text, path.name
        assert "isinstance(m.strategy" not in text and "== \"entropy\"" not in text, path.name
