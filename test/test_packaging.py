"""Packaging: package.xml, setup.py, requirements.txt and the rosdep keys tell the same story as the code.

What the package imports decides what it declares, both ways:

* every third-party package imported by ``athena_ros/`` or ``launch/`` is an
  ``exec_depend`` of package.xml (its rosdep key), a requirement of setup.py
  (``install_requires``, or the ``[ros]`` extra for the ROS wheels) and pinned
  in requirements.txt; every one imported only by ``test/`` is a
  ``test_depend`` and in the ``[test]`` extra;
* nothing is declared that nothing imports;
* a rosdep key that the rosdistro database lacks is defined in
  ``rosdep/athena_ros.yaml``;
* the pins of requirements.txt satisfy setup.py's ranges;
* data_files install config/ and launch/ to share/athena_ros, where
  ``get_package_share_directory`` and ``ros2 launch`` look.

The wheel itself is built, installed in a fresh venv and run by
``scripts/check_wheel.sh`` (a step of ``scripts/test.sh``).
"""

from __future__ import annotations

import ast
import os
import re
import runpy
import sys
import xml.etree.ElementTree as ET
from collections.abc import Iterator
from pathlib import Path
from typing import Any, NamedTuple

import pytest
import setuptools
import yaml
from packaging.requirements import Requirement
from packaging.utils import canonicalize_name

REPO = Path(__file__).resolve().parents[1]


class Dependency(NamedTuple):
    """How one imported top-level package is declared: its rosdep key and its PyPI requirement.

    ``pypi`` is None where the package is not on PyPI (launch, launch_ros: they come with a ROS
    install only); ``extra`` is the setup.py extra that carries it (None: ``install_requires``).
    """

    rosdep: str
    pypi: str | None
    extra: str | None = None


#: Import name → declaration.  A new import fails the tests below until it is added here and
#: declared in package.xml, setup.py and requirements.txt.
DEPENDENCIES: dict[str, Dependency] = {
    "numpy": Dependency("python3-numpy", "numpy"),
    "numba": Dependency("python3-numba", "numba"),
    "yaml": Dependency("python3-yaml", "pyyaml"),
    "matplotlib": Dependency("python3-matplotlib", "matplotlib"),
    "tqdm": Dependency("python3-tqdm", "tqdm"),
    "rosbags": Dependency("python3-rosbags-pip", "rosbags"),
    "mcap": Dependency("python3-mcap-pip", "mcap"),
    "pint": Dependency("python3-pint-pip", "pint"),
    "zstandard": Dependency("python3-zstandard", "zstandard"),
    "scipy": Dependency("python3-scipy", "scipy"),  # athena bench's solve_ivp comparison
    "rclpy": Dependency("rclpy", "ros-jazzy-rclpy", "ros"),
    "std_msgs": Dependency("std_msgs", "ros-jazzy-std-msgs", "ros"),
    "diagnostic_msgs": Dependency("diagnostic_msgs", "ros-jazzy-diagnostic-msgs", "ros"),
    "rosgraph_msgs": Dependency("rosgraph_msgs", "ros-jazzy-rosgraph-msgs", "ros"),
    "rcl_interfaces": Dependency("rcl_interfaces", "ros-jazzy-rcl-interfaces", "ros"),
    "ament_index_python": Dependency("ament_index_python", "ros-jazzy-ament-index-python", "ros"),
    "domain_coordinator": Dependency("domain_coordinator", "ros-jazzy-domain-coordinator", "ros"),
    "sensor_msgs": Dependency("sensor_msgs", "ros-jazzy-sensor-msgs", "ros"),
    "builtin_interfaces": Dependency("builtin_interfaces", "ros-jazzy-builtin-interfaces", "ros"),
    "foxglove": Dependency("python3-foxglove-sdk-pip", "foxglove-sdk", "ros"),
    "distributed": Dependency("python3-distributed-pip", "distributed", "dask"),  # athena sweep (cluster.py)
    "launch": Dependency("launch", None),
    "launch_ros": Dependency("launch_ros", None),
    # imported by the tests only
    "pytest": Dependency("python3-pytest", "pytest", "test"),
    "mcap_ros2": Dependency("python3-mcap-ros2-support-pip", "mcap-ros2-support", "test"),
    "setuptools": Dependency("python3-setuptools", "setuptools", "test"),
    "packaging": Dependency("python3-packaging", "packaging", "test"),
    "websockets": Dependency("python3-websockets", "websockets", "test"),
}

#: Declared although nothing imports them, and why.
NOT_IMPORTED: dict[str, str] = {
    "ros2launch": "provides the `ros2 launch` verb that runs launch/twin.launch.py",
    "python3-pytest-timeout": "the pytest plugin behind setup.cfg's `timeout = 300`",
}
#: Requirements of setup.py that nothing imports, and why.
NOT_IMPORTED_PYPI: dict[str, str] = {
    "ros-jazzy-rmw-fastrtps-cpp": "the DDS middleware rclpy loads (Fast DDS, the Jazzy default)",
    "pytest-timeout": "the pytest plugin behind setup.cfg's `timeout = 300`",
    "dask": "the task engine under distributed (athena imports distributed's Client); pinned with it",
}

#: Keys of package.xml found in the rosdistro database (rosdep/python.yaml, 2025) or naming a
#: ROS 2 package of Jazzy; any other key must be defined in rosdep/athena_ros.yaml.
ROSDISTRO_PYTHON_KEYS = frozenset({
    "python3-numpy", "python3-numba", "python3-yaml", "python3-matplotlib", "python3-tqdm",
    "python3-rosbags-pip", "python3-pytest", "python3-pytest-timeout", "python3-scipy",
    "python3-setuptools", "python3-packaging",
})


def _imports(folder: Path) -> dict[str, list[str]]:
    """Top-level third-party modules imported by the .py files under ``folder``, with where."""
    found: dict[str, list[str]] = {}
    own = {"athena_ros"} | {p.stem for p in (REPO / "test").glob("*.py")}  # the package and the tests' own modules
    for path in sorted(folder.rglob("*.py")):
        tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
        for node in ast.walk(tree):
            names: list[str] = []
            if isinstance(node, ast.Import):
                names = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names = [node.module]
            for name in names:
                top = name.split(".")[0]
                if top in sys.stdlib_module_names or top in own:
                    continue
                found.setdefault(top, []).append(f"{path.relative_to(REPO)}:{node.lineno}")
    return found


def _package_xml() -> ET.Element:
    return ET.parse(REPO / "package.xml").getroot()


def _depends(tag: str) -> set[str]:
    return {str(element.text).strip() for element in _package_xml().iter(tag)}


@pytest.fixture(scope="module")
def setup_kwargs() -> dict[str, Any]:
    """The keyword arguments setup.py passes to setuptools.setup (run with setup() captured)."""
    captured: dict[str, Any] = {}
    original = setuptools.setup
    setuptools.setup = lambda **kwargs: captured.update(kwargs)  # type: ignore[assignment]
    cwd = Path.cwd()
    try:
        os.chdir(REPO)
        runpy.run_path(str(REPO / "setup.py"), run_name="__main__")
    finally:
        os.chdir(cwd)
        setuptools.setup = original
    return captured


def _requirements(kwargs: dict[str, Any], extra: str | None) -> dict[str, Requirement]:
    lines = kwargs["install_requires"] if extra is None else kwargs["extras_require"][extra]
    return {canonicalize_name(r.name): r for r in map(Requirement, lines)}


def _pins() -> dict[str, str]:
    pins: dict[str, str] = {}
    for line in (REPO / "requirements.txt").read_text(encoding="utf-8").splitlines():
        line = line.split("#")[0].strip()
        if line:
            name, _, version = line.partition("==")
            assert version, f"requirements.txt: {line!r} is not an exact pin (NAME==VERSION)"
            pins[canonicalize_name(name)] = version
    return pins


def _shipped_imports() -> dict[str, list[str]]:
    found = _imports(REPO / "athena_ros")
    for name, where in _imports(REPO / "launch").items():
        found.setdefault(name, []).extend(where)
    return found


def test_every_import_is_a_known_dependency() -> None:
    unknown = {
        name: where[0]
        for name, where in {**_imports(REPO / "test"), **_shipped_imports()}.items()
        if name not in DEPENDENCIES
    }
    assert not unknown, (
        f"imported but not declared: {unknown}; add each to DEPENDENCIES in test/test_packaging.py "
        "with its rosdep key and PyPI name, to package.xml, setup.py and requirements.txt"
    )


def test_package_xml_is_format_3_ament_python() -> None:
    root = _package_xml()
    assert root.tag == "package" and root.get("format") == "3"
    assert root.findtext("name") == "athena_ros"
    assert root.findtext("export/build_type") == "ament_python"
    assert not list(root.iter("depend")) and not list(root.iter("run_depend")), "use exec_depend / test_depend"


def test_package_xml_declares_what_the_code_imports_and_nothing_else() -> None:
    shipped = _shipped_imports()
    tests_only = {name for name in _imports(REPO / "test") if name not in shipped}
    want_exec = {DEPENDENCIES[name].rosdep for name in shipped} | {
        key for key in NOT_IMPORTED if key in _depends("exec_depend")
    }
    want_test = {DEPENDENCIES[name].rosdep for name in tests_only} | {
        key for key in NOT_IMPORTED if key in _depends("test_depend")
    }
    assert _depends("exec_depend") == want_exec, (
        f"exec_depend missing {sorted(want_exec - _depends('exec_depend'))}, "
        f"unused {sorted(_depends('exec_depend') - want_exec)}"
    )
    assert _depends("test_depend") == want_test, (
        f"test_depend missing {sorted(want_test - _depends('test_depend'))}, "
        f"unused {sorted(_depends('test_depend') - want_test)}"
    )
    assert set(NOT_IMPORTED) <= _depends("exec_depend") | _depends("test_depend")


def test_rosdep_keys_outside_the_rosdistro_database_are_defined_here() -> None:
    custom = yaml.safe_load((REPO / "rosdep" / "athena_ros.yaml").read_text(encoding="utf-8"))
    python_keys = {
        key
        for key in _depends("exec_depend") | _depends("test_depend")
        if key.startswith("python3-")
    }
    assert python_keys - ROSDISTRO_PYTHON_KEYS == set(custom), "rosdep/athena_ros.yaml must define exactly the others"
    for key, rule in custom.items():
        for platform in ("debian", "ubuntu"):
            assert platform in rule, f"rosdep/athena_ros.yaml: {key} has no {platform} rule"
            entry = rule[platform]
            assert isinstance(entry, list) or entry["pip"]["packages"], f"{key}: {platform} rule is empty"
        if key.endswith("-pip"):
            assert rule["ubuntu"]["pip"]["packages"] == [
                next(d.pypi for d in DEPENDENCIES.values() if d.rosdep == key)
            ]


def test_setup_py_requires_what_the_code_imports(setup_kwargs: dict[str, Any]) -> None:
    shipped = _shipped_imports()
    tests_only = [name for name in _imports(REPO / "test") if name not in shipped]
    for extra in (None, "ros", "test", "dask"):
        names = shipped if extra != "test" else tests_only
        want = {
            canonicalize_name(d.pypi)
            for d in (DEPENDENCIES[name] for name in names)
            if d.pypi is not None and d.extra == extra
        }
        want |= {
            canonicalize_name(name)
            for name in NOT_IMPORTED_PYPI
            if canonicalize_name(name) in _requirements(setup_kwargs, extra)
        }
        got = set(_requirements(setup_kwargs, extra))
        label = "install_requires" if extra is None else f"extras_require[{extra!r}]"
        assert got == want, f"{label}: missing {sorted(want - got)}, unused {sorted(got - want)}"


def test_setup_py_ranges_admit_the_pinned_versions(setup_kwargs: dict[str, Any]) -> None:
    pins = _pins()
    for extra in (None, *setup_kwargs["extras_require"]):
        for name, requirement in _requirements(setup_kwargs, extra).items():
            assert name in pins, f"{requirement} (setup.py) is not pinned in requirements.txt"
            assert requirement.specifier.contains(pins[name], prereleases=True), (
                f"requirements.txt pins {name}=={pins[name]}, outside setup.py's {requirement}"
            )
            assert "==" not in str(requirement.specifier), f"setup.py: {requirement}: exact pins belong in requirements.txt"


def test_setup_py_has_no_deprecated_options(setup_kwargs: dict[str, Any]) -> None:
    assert "tests_require" not in setup_kwargs, "tests_require is gone from setuptools; use extras_require['test']"
    assert setup_kwargs["name"] == _package_xml().findtext("name")
    assert setup_kwargs["version"] == _package_xml().findtext("version")


def _data_files(setup_kwargs: dict[str, Any]) -> dict[str, str]:
    """Installed path (relative to the prefix) → source path, for every data file."""
    installed: dict[str, str] = {}
    for folder, files in setup_kwargs["data_files"]:
        for source in files:
            installed[f"{folder}/{Path(source).name}"] = source
    return installed


def _files_under(folder: str) -> Iterator[str]:
    for path in sorted((REPO / folder).rglob("*")):
        if path.is_file() and "__pycache__" not in path.parts:
            yield path.relative_to(REPO).as_posix()


def test_data_files_install_config_launch_and_the_ament_marker(setup_kwargs: dict[str, Any]) -> None:
    installed = _data_files(setup_kwargs)
    assert installed["share/ament_index/resource_index/packages/athena_ros"] == "resource/athena_ros"
    assert (REPO / "resource" / "athena_ros").is_file()
    assert installed["share/athena_ros/package.xml"] == "package.xml"
    for folder in ("config", "launch"):
        files = list(_files_under(folder))
        assert files, f"{folder}/ is empty"
        for source in files:
            assert installed.get(f"share/athena_ros/{source}") == source, f"{source} is not installed to share/athena_ros"
    for source in installed.values():
        assert (REPO / source).is_file(), f"data_files names {source}, which does not exist"


def test_console_scripts_resolve(setup_kwargs: dict[str, Any]) -> None:
    import importlib

    scripts = dict(re.split(r"\s*=\s*", line, maxsplit=1) for line in setup_kwargs["entry_points"]["console_scripts"])
    assert {"athena", "athena_twin"} <= set(scripts)
    for name, target in scripts.items():
        module, _, function = target.partition(":")
        assert callable(getattr(importlib.import_module(module), function)), f"console script {name} -> {target}"
