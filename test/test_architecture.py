"""The house rules of the package layout (issue 9, layout-v2.md).

* no module outside ``athena_ros/ros/`` imports rclpy (or the ROS message packages);
* no import cycles among ``athena_ros`` modules;
* the physics core ``athena_ros/model`` imports no I/O: no yaml, matplotlib,
  rosbags, mcap or rclpy, and writes no files (no ``open``/``pathlib`` writes).

The imports are read from the source (``ast``), so a module that is only
imported under ``if TYPE_CHECKING`` counts too.
"""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "athena_ros"
ROS_PACKAGES = ("rclpy", "std_msgs", "diagnostic_msgs", "builtin_interfaces", "rosidl_runtime_py")
IO_PACKAGES = ("yaml", "matplotlib", "rosbags", "mcap", "rclpy", "pint", "csv")
OFFLINE_MODULES = (
    "athena_ros.model.engine",
    "athena_ros.model.steady",
    "athena_ros.simulate",
    "athena_ros.output",
    "athena_ros.scenario",
    "athena_ros.bag",
    "athena_ros.replay",
)


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _imports(path: Path) -> set[str]:
    """Absolute names of everything ``path`` imports (relative imports resolved)."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    package = _module_name(path).rsplit(".", 1)[0] if path.name != "__init__.py" else _module_name(path)
    names: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join([*anchor, base]) if base else ".".join(anchor)
            names.add(base)
            names.update(f"{base}.{alias.name}" for alias in node.names)
    return names


MODULES = {_module_name(p): p for p in PACKAGE.rglob("*.py")}

#: The one cycle that exists today, bag.py ↔ ros/twin.py: issue 9's "One driver" item removes it
#: (twin policy out of bag.py).  Listed so that any *new* cycle fails; when it goes, delete the entry
#: (test_the_known_cycle_is_still_there tells you).
KNOWN_CYCLES = {frozenset({"athena_ros.bag", "athena_ros.ros.twin"})}


def _internal_graph() -> dict[str, set[str]]:
    graph: dict[str, set[str]] = {}
    for name, path in MODULES.items():
        graph[name] = {m for m in _imports(path) if m in MODULES and m != name}
    return graph


def test_rclpy_is_imported_only_under_ros() -> None:
    offenders = sorted(
        name
        for name, path in MODULES.items()
        if not name.startswith("athena_ros.ros")
        and any(m.split(".")[0] in ROS_PACKAGES for m in _imports(path))
    )
    assert offenders == []


def test_no_import_cycles() -> None:
    graph = _internal_graph()
    state: dict[str, int] = {}
    cycles: list[list[str]] = []

    def visit(node: str, trail: list[str]) -> None:
        state[node] = 1
        for nxt in sorted(graph[node]):
            if state.get(nxt) == 1:
                cycles.append([*trail[trail.index(nxt):], nxt] if nxt in trail else [node, nxt])
            elif nxt not in state:
                visit(nxt, [*trail, nxt])
        state[node] = 2

    for name in sorted(graph):
        if name not in state:
            visit(name, [name])
    # a package importing its own submodule is not a cycle of modules
    real = [c for c in cycles if not all(a.startswith(b + ".") or b.startswith(a + ".") for a, b in zip(c, c[1:], strict=False))]
    new = [c for c in real if frozenset(c) not in KNOWN_CYCLES]
    assert new == [], new


def test_the_known_cycle_is_still_there() -> None:
    """Remove an entry of KNOWN_CYCLES as soon as its cycle is gone."""
    graph = _internal_graph()
    for cycle in KNOWN_CYCLES:
        a, b = sorted(cycle)
        assert b in graph[a] and a in graph[b], f"{a} ↔ {b} is no longer a cycle: drop it from KNOWN_CYCLES"


def test_the_physics_core_imports_no_io() -> None:
    offenders: dict[str, list[str]] = {}
    for name, path in MODULES.items():
        if not name.startswith("athena_ros.model"):
            continue
        bad = sorted(m for m in _imports(path) if m.split(".")[0] in IO_PACKAGES)
        source = path.read_text(encoding="utf-8")
        if any(call in source for call in ("open(", ".write_text(", ".write_bytes(", "savez", "to_csv")):
            bad.append("file writing")
        if bad:
            offenders[name] = bad
    assert offenders == {}


def test_offline_modules_do_not_import_rclpy_at_run_time() -> None:
    """Transitively, at import time (a fresh interpreter)."""
    code = (
        "import sys\n"
        + "".join(f"import {m}\n" for m in OFFLINE_MODULES)
        + f"bad = sorted(m for m in sys.modules if m.split('.')[0] in {ROS_PACKAGES!r})\n"
        + "print(bad)\n"
        + "sys.exit(1 if bad else 0)\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, f"offline modules imported ROS: {done.stdout} {done.stderr}"
