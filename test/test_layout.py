"""The suite's layout (issue 23): no import circles among its modules, and the maths package
free of ROS.

Every ``import`` and ``from … import`` of every module under ``src/<package>/<package>/`` is
read with :mod:`ast` (also those under ``if TYPE_CHECKING:`` and inside functions: a circle
there is a circle of the design too) and resolved to the suite's own modules; the graph must
have no cycle.
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = sorted(p.parent.name for p in ROOT.glob("src/*/*/__init__.py") if p.parent.name
                  == p.parent.parent.name)  # fmt: skip


def _modules() -> dict[str, Path]:
    out = {}
    for package in PACKAGES:
        base = ROOT / "src" / package
        for path in (base / package).rglob("*.py"):
            parts = path.relative_to(base).with_suffix("").parts
            name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
            out[name] = path
    return out


def _imports(name: str, path: Path, known: set[str]) -> set[str]:
    """The suite's modules that module ``name`` imports."""
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            targets = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - node.level + 1]
                module = ".".join([*base, node.module] if node.module else base)
            else:
                module = node.module or ""
            targets = [module] + [f"{module}.{alias.name}" for alias in node.names]
        else:
            continue
        for target in targets:
            while target and target not in known:
                target = target.rpartition(".")[0]
            if target and target != name:
                found.add(target)
    return found


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Every cycle found by a depth-first search (each reported once, from its first node)."""
    state: dict[str, int] = {}
    stack: list[str] = []
    cycles = []

    def visit(node: str) -> None:
        state[node] = 1
        stack.append(node)
        for nxt in sorted(graph[node]):
            if state.get(nxt) == 1:
                cycles.append([*stack[stack.index(nxt) :], nxt])
            elif nxt not in state:
                visit(nxt)
        stack.pop()
        state[node] = 2

    for node in sorted(graph):
        if node not in state:
            visit(node)
    return cycles


def test_the_cycle_finder_finds_a_circle() -> None:
    graph = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}
    assert _cycles(graph) == [["a", "b", "c", "a"]]
    assert _cycles({"a": {"b"}, "b": set()}) == []


def test_no_import_circles() -> None:
    modules = _modules()
    assert len(modules) > 50 and "impact_dynamics.linear.sampled_impact" in modules
    # a package imports its own modules from __init__; its modules importing the package
    # itself is not a circle of the design, so package nodes are left out
    packages = set(PACKAGES)
    graph = {
        name: _imports(name, path, set(modules)) - packages
        for name, path in modules.items()
        if name not in packages
    }
    stepping = graph["impact_dynamics.linear.sampled_impact"]
    assert "impact_dynamics.linear.sampled_simulation" in stepping
    assert _cycles(graph) == []


def test_the_maths_package_imports_no_ros() -> None:
    for path in (ROOT / "src" / "impact_dynamics" / "impact_dynamics").rglob("*.py"):
        tree = ast.parse(path.read_text())
        names = {
            alias.name.split(".")[0]
            for node in ast.walk(tree)
            if isinstance(node, ast.Import)
            for alias in node.names
        } | {
            (node.module or "").split(".")[0]
            for node in ast.walk(tree)
            if isinstance(node, ast.ImportFrom) and not node.level
        }
        assert not names & {"rclpy", "rosidl_runtime_py", "sensor_msgs", "impact_interfaces"}, (
            path.name
        )


def test_the_layout_page_names_every_module() -> None:
    """docs/layout.md (the README's map) names every module of every package."""
    text = (ROOT / "docs" / "layout.md").read_text()
    words = set(re.findall(r"[A-Za-z_][A-Za-z0-9_]*", text))
    missing = [
        name
        for name, path in _modules().items()
        if path.name != "__init__.py" and name.rpartition(".")[2] not in words
    ]
    assert missing == []


#: impact_dynamics's floors, lowest first: a module imports only from its own floor or below.
DYNAMICS_FLOORS = ("model", "conditions", "law", "measures", "linear", "planning")


def _floor(name: str) -> int | None:
    parts = name.split(".")
    if parts[0] != "impact_dynamics" or len(parts) < 2 or parts[1] not in DYNAMICS_FLOORS:
        return None
    return DYNAMICS_FLOORS.index(parts[1])


def test_impact_dynamics_imports_only_downwards() -> None:
    modules = _modules()
    upward = []
    for name, path in modules.items():
        floor = _floor(name)
        if floor is None:
            continue
        for imported in _imports(name, path, set(modules)):
            other = _floor(imported)
            if other is not None and other > floor:
                upward.append(f"{name} -> {imported}")
    assert _floor("impact_dynamics.planning.ascent") == 5  # the floors are found
    assert upward == []


#: The longest a module may grow (issue 34): a longer one holds more than one concept.
MAX_MODULE_LINES = 400


def test_no_module_is_longer_than_the_limit() -> None:
    modules = _modules()
    assert len(modules) > 100  # the modules are found
    long = {
        name: n for name, path in modules.items()
        if (n := len(path.read_text().splitlines())) > MAX_MODULE_LINES
    }  # fmt: skip
    assert long == {}
