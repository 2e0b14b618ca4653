"""launch/twin.launch.py: compiled and checked for its structure, and the parameters it hands the node.

``launch`` and ``launch_ros`` are not on PyPI, so the file cannot be executed
here: it is compiled, and its syntax tree is checked for the launch arguments
it declares, the node it starts (the console script setup.py installs), the
params file it defaults to (installed under share/athena_ros) and the
athena_ros names it imports.  What it computes, the node's parameters, lives
in :mod:`athena_ros.ros.launching` and is tested for real below.
"""

from __future__ import annotations

import ast
import importlib
from pathlib import Path

import pytest
import yaml

from athena_ros.errors import InputError
from athena_ros.ros.launching import OVERRIDES, node_parameters
from athena_ros.twin import params

REPO = Path(__file__).resolve().parents[1]
LAUNCH_FILE = REPO / "launch" / "twin.launch.py"
TWIN_YAML = REPO / "config" / "twin.yaml"


def _tree() -> ast.Module:
    return ast.parse(LAUNCH_FILE.read_text(encoding="utf-8"), filename=str(LAUNCH_FILE))


def _calls(name: str) -> list[ast.Call]:
    return [
        node
        for node in ast.walk(_tree())
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id == name
    ]


def _keywords(call: ast.Call) -> dict[str, ast.expr]:
    return {k.arg: k.value for k in call.keywords if k.arg is not None}


def _console_scripts() -> set[str]:
    tree = ast.parse((REPO / "setup.py").read_text(encoding="utf-8"))
    scripts = next(
        node for node in ast.walk(tree) if isinstance(node, ast.Dict) and any(
            isinstance(k, ast.Constant) and k.value == "console_scripts" for k in node.keys
        )
    )
    lines = ast.literal_eval(scripts.values[0])
    return {line.split("=")[0].strip() for line in lines}


def test_launch_file_compiles() -> None:
    compile(LAUNCH_FILE.read_text(encoding="utf-8"), str(LAUNCH_FILE), "exec")
    functions = {node.name for node in _tree().body if isinstance(node, ast.FunctionDef)}
    assert "generate_launch_description" in functions


def test_launch_arguments_are_the_documented_ones() -> None:
    declared = {}
    for call in _calls("DeclareLaunchArgument"):
        first = call.args[0]
        assert isinstance(first, ast.Constant)
        keywords = _keywords(call)
        assert "default_value" in keywords and "description" in keywords, f"{first.value}: default and description"
        declared[first.value] = keywords
    assert set(declared) == {"params_file", "namespace", "log_level", *OVERRIDES}
    # Every override argument defaults to "" (keep the params file's value) and is read in the node's function.
    for name in OVERRIDES:
        default = declared[name]["default_value"]
        assert isinstance(default, ast.Constant) and default.value == "", name
    assert {str(c.args[0].value) for c in _calls("LaunchConfiguration") if isinstance(c.args[0], ast.Constant)} >= {
        "params_file", "namespace", "log_level"
    }


def test_launch_starts_the_installed_console_script() -> None:
    (node,) = _calls("Node")
    keywords = _keywords(node)
    values = {k: v.value for k, v in keywords.items() if isinstance(v, ast.Constant)}
    assert values["package"] == "athena_ros"
    assert values["executable"] in _console_scripts()
    assert values["executable"] == values["name"] == "athena_twin"
    assert isinstance(keywords["namespace"], ast.Call)  # LaunchConfiguration("namespace")


def test_default_params_file_is_installed_in_the_package_share() -> None:
    (declaration,) = [c for c in _calls("DeclareLaunchArgument") if ast.literal_eval(c.args[0]) == "params_file"]
    default = _keywords(declaration)["default_value"]
    assert isinstance(default, ast.Call) and isinstance(default.func, ast.Name)
    assert default.func.id == "PathJoinSubstitution"
    share, *parts = default.args[0].elts  # type: ignore[attr-defined]
    assert isinstance(share, ast.Call) and ast.literal_eval(share.args[0]) == "athena_ros"  # FindPackageShare
    relative = Path(*(ast.literal_eval(part) for part in parts))
    assert relative == Path("config/twin.yaml")
    assert (REPO / relative).is_file()
    setup_py = (REPO / "setup.py").read_text(encoding="utf-8")
    assert '_tree("config")' in setup_py, "config/ must be installed to share/athena_ros (data_files)"


def test_launch_file_imports_existing_athena_ros_names() -> None:
    for node in ast.walk(_tree()):
        if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("athena_ros"):
            module = importlib.import_module(node.module)
            for alias in node.names:
                assert hasattr(module, alias.name), f"{node.module}.{alias.name}"


def test_node_parameters_without_overrides_are_the_params_file() -> None:
    expected = yaml.safe_load(TWIN_YAML.read_text(encoding="utf-8"))["athena_twin"]["ros__parameters"]
    got = node_parameters(str(TWIN_YAML), {name: "" for name in OVERRIDES})
    assert got == params.load_params_file(TWIN_YAML)
    assert got["scenario"] == expected["scenario"]
    assert got["record"] is True and got["use_sim_time"] is False


def test_node_parameters_overrides_are_typed_like_the_parameter(tmp_path: Path) -> None:
    got = node_parameters(
        str(TWIN_YAML),
        {"scenario": "/wells/rig1.yaml", "record": "False", "record_dir": str(tmp_path), "use_sim_time": "true"},
    )
    assert got["scenario"] == "/wells/rig1.yaml"
    assert got["record"] is False
    assert got["record_dir"] == str(tmp_path)
    assert got["use_sim_time"] is True
    assert got["publish_rate"] == params.load_params_file(TWIN_YAML)["publish_rate"]


def test_node_parameters_from_a_namespace_wildcard_file(tmp_path: Path) -> None:
    """A file keyed ``/**`` (matching every node) works too: the launch file reads it, not rcl."""
    path = tmp_path / "rig.yaml"
    path.write_text("/**:\n  ros__parameters:\n    scenario: rig.yaml\n    publish_rate: 20\n")
    got = node_parameters(str(path), {"record": "false"})
    assert got == {"scenario": "rig.yaml", "publish_rate": 20.0, "record": False}


@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        ({"record": "maybe"}, "record:='maybe' must be true or false"),
        ({"use_sim_time": "2"}, "use_sim_time:='2' must be true or false"),
        ({"publish_rate": "10"}, "launch argument publish_rate does not override a parameter"),
    ],
)
def test_node_parameters_refuse_bad_launch_arguments(overrides: dict[str, str], message: str) -> None:
    with pytest.raises(InputError) as error:
        node_parameters(str(TWIN_YAML), overrides)
    assert message in str(error.value)


def test_node_parameters_name_the_params_file_when_it_is_missing(tmp_path: Path) -> None:
    missing = tmp_path / "nope.yaml"
    with pytest.raises(InputError, match="nope.yaml: cannot read the parameters file"):
        node_parameters(str(missing), {})
