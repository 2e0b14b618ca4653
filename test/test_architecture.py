"""The house rules of the package layout (issue 9, layout-v2.md, style habit 1).

* no module outside ``athena_ros/ros/`` imports rclpy (or the ROS message packages), and
  ``athena_ros/ros/`` holds only the rclpy adapters (the ROS-free twin is ``athena_ros/twin/``);
* no import cycles among ``athena_ros`` modules;
* the physics core ``athena_ros/model`` imports no I/O: no yaml, matplotlib, rosbags, mcap,
  rclpy, pint, csv or json, and writes no files.

The imports are read from the source (``ast``), so a module that is only imported under
``if TYPE_CHECKING`` or inside a function counts too.  ``from athena_ros import bag`` is an edge
to ``athena_ros.bag`` and to the package ``athena_ros`` as well (strict: write
``import athena_ros.bag as bags`` in a module the package's ``__init__`` imports); a cycle made
only of a package and its own submodules is not a cycle of modules.
"""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "athena_ros"
ROS_PACKAGES = ("rclpy", "std_msgs", "diagnostic_msgs", "builtin_interfaces", "rosidl_runtime_py", "sensor_msgs",
                "rosgraph_msgs")
IO_PACKAGES = ("yaml", "matplotlib", "rosbags", "mcap", "rclpy", "pint", "csv", "json")
#: ros/ holds only rclpy code (its docstring): the node, player, demo, CLI, launching, Foxglove, test helpers.
ROS_MODULES = {"__init__", "node", "player", "demo", "cli", "launching", "foxglove_view", "testing"}
OFFLINE_MODULES = (
    "athena_ros.model.engine",
    "athena_ros.model.steady",
    "athena_ros.run",
    "athena_ros.simulate",
    "athena_ros.output",
    "athena_ros.scenario",
    "athena_ros.yaml_source",
    "athena_ros.bag",
    "athena_ros.replay",
    "athena_ros.twin.core",
    "athena_ros.twin.topics",
    "athena_ros.twin.params",
    "athena_ros.twin.messages",
    "athena_ros.twin.diagnostics",
    "athena_ros.twin.joint_states",
)


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


MODULES = {_module_name(p): p for p in PACKAGE.rglob("*.py")}


def _imports(path: Path) -> set[str]:
    """Absolute names of everything ``path`` imports (relative imports resolved)."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    own = _module_name(path)
    package = own if path.name == "__init__.py" else own.rsplit(".", 1)[0]
    names: set[str] = set()
    for node in ast.walk(_without_type_checking_blocks(tree)):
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


def _without_type_checking_blocks(tree: ast.Module) -> ast.Module:
    """The module without its ``if TYPE_CHECKING:`` bodies: names imported for annotations only are
    never imported at run time, so they make no import cycle (the cycle test is about what runs)."""
    class Strip(ast.NodeTransformer):
        def visit_If(self, node: ast.If) -> ast.AST | None:
            test = node.test
            name = test.id if isinstance(test, ast.Name) else test.attr if isinstance(test, ast.Attribute) else ""
            if name == "TYPE_CHECKING":
                return None if not node.orelse else ast.If(test=node.test, body=[ast.Pass()], orelse=node.orelse)
            return self.generic_visit(node)

    return Strip().visit(tree)  # type: ignore[no-any-return]


def _internal_graph() -> dict[str, set[str]]:
    return {name: {m for m in _imports(path) if m in MODULES and m != name} for name, path in MODULES.items()}


def test_rclpy_is_imported_only_under_ros() -> None:
    offenders = sorted(
        name
        for name, path in MODULES.items()
        if not name.startswith("athena_ros.ros")
        and any(m.split(".")[0] in ROS_PACKAGES for m in _imports(path))
    )
    assert offenders == []


def test_ros_holds_only_the_rclpy_adapters() -> None:
    """The twin core, topic specs, parameters, messages and JointState reading live in athena_ros/twin/."""
    extra = sorted(p.stem for p in (PACKAGE / "ros").glob("*.py") if p.stem not in ROS_MODULES)
    assert extra == []
    assert {"core", "topics", "params", "messages", "diagnostics", "joint_states"} <= {
        p.stem for p in (PACKAGE / "twin").glob("*.py")}


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Every back edge of a depth-first walk, as the cycle it closes."""
    state: dict[str, int] = {}
    cycles: list[list[str]] = []

    def visit(node: str, trail: list[str]) -> None:
        state[node] = 1
        for nxt in sorted(graph[node]):
            if state.get(nxt) == 1:
                cycles.append([*trail[trail.index(nxt):], nxt])
            elif nxt not in state:
                visit(nxt, [*trail, nxt])
        state[node] = 2

    for name in sorted(graph):
        if name not in state:
            visit(name, [name])
    return cycles


def _package_only(cycle: list[str]) -> bool:
    return all(a.startswith(b + ".") or b.startswith(a + ".") for a, b in zip(cycle, cycle[1:], strict=False))


def test_no_import_cycles() -> None:
    assert [c for c in _cycles(_internal_graph()) if not _package_only(c)] == []


def test_the_cycle_check_finds_a_cycle() -> None:
    """The checker itself: a → b → c → a is reported, a tree is not."""
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == [["a", "b", "c", "a"]]
    assert _cycles({"a": {"b", "c"}, "b": {"c"}, "c": set()}) == []


def test_bag_imports_no_twin_policy() -> None:
    """bag.py is the rosbag2 MCAP writer/reader: only the topic specs of the twin, nothing that imports bag."""
    twin = sorted(m for m in _internal_graph()["athena_ros.bag"] if m.startswith("athena_ros.twin."))
    assert twin == ["athena_ros.twin.topics"]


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
