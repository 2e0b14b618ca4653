"""The docs in the repository stay true to the code.

* docs/interface.md: its tables are what scripts/gen_interface_docs.py makes
  from athena_ros/twin/topics.py, params.py and the node's QoS profiles.
* docs/scenario.md: every key the scenario loader accepts is documented (the
  accepted keys are read from the loader's own "unknown key" messages, so a
  new key fails here until it is documented), every key the reference names
  is accepted, and every complete example in it loads.
"""

from __future__ import annotations

import importlib.util
import re
from pathlib import Path
from types import ModuleType

import pytest

from athena_ros.errors import ScenarioError
from athena_ros.scenario import parse_scenario

REPO = Path(__file__).resolve().parents[1]
INTERFACE = REPO / "docs" / "interface.md"
SCENARIO_DOC = REPO / "docs" / "scenario.md"


def _generator() -> ModuleType:
    path = REPO / "scripts" / "gen_interface_docs.py"
    spec = importlib.util.spec_from_file_location("gen_interface_docs", path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_interface_doc_matches_the_code() -> None:
    current = INTERFACE.read_text(encoding="utf-8")
    assert _generator().update(current) == current, (
        "docs/interface.md is out of date with athena_ros/ros (topics, QoS, parameters): "
        "run .venv/bin/python scripts/gen_interface_docs.py and commit the result"
    )


def test_interface_doc_names_every_topic_and_parameter() -> None:
    from athena_ros.twin import params, topics

    text = INTERFACE.read_text(encoding="utf-8")
    for spec in topics.ALL_TOPICS:
        assert f"| `{spec.name}` | `{spec.msgtype}` |" in text
    for param in params.PARAMS:
        assert f"| `{param.name}` | {param.kind.__name__} |" in text


def test_the_generator_refuses_a_doc_without_its_blocks() -> None:
    with pytest.raises(SystemExit, match="no generated block for params, qos, topics"):
        _generator().update("# nothing generated here\n")


# --- docs/scenario.md ---------------------------------------------------------------------------

_BASE: dict[str, object] = {
    "well": {"shape": "vertical", "depth": "1000 m", "hole_diameter": "6 in"},
    "string": [{"cable": {"length": "900 m", "diameter": "0.464 in", "weight": "0.321 lb/ft",
                          "stretch": "0.770 ft/kft/klb"}}],
    "solver": {"element_length": "50 ft", "dt": "1 ms", "duration": "1 s"},
}
_BOGUS = "zz_not_a_key"
_TUBE = {"length": "10 ft", "od": "3.5 in"}


def _with(path: str, mapping: dict[str, object]) -> dict[str, object]:
    """The base scenario with ``mapping`` (holding the bogus key) placed at ``path``."""
    scenario = {**_BASE}
    if path == "":
        scenario.update(mapping)
    elif path.startswith("well"):
        scenario["well"] = mapping if path == "well" else {**_BASE["well"], "tortuosity": mapping}  # type: ignore[dict-item]
    elif path.startswith("string[]."):
        kind, _, rest = path.removeprefix("string[].").partition(".")
        item = mapping if not rest else {**_TUBE, "id": "1 in", "material": mapping}
        scenario["string"] = [*_BASE["string"], {kind: item}]  # type: ignore[list-item]
    elif path.startswith("solver"):
        solver = {**_BASE["solver"]}  # type: ignore[dict-item]
        solver.update(mapping if path == "solver" else {"refine": [mapping]})
        scenario["solver"] = solver
    elif path == "friction.intervals[]":
        scenario["friction"] = {"dynamic": 0.2, "intervals": [mapping]}
    else:
        top, _, sub = path.replace("[]", "").partition(".")
        scenario[top] = {sub: mapping} if sub else mapping
        if top == "probes":
            scenario[top] = [mapping]
    return scenario


#: (doc label, mapping with the bogus key placed there) for every mapping the loader reads.
_MAPPINGS: list[tuple[str, dict[str, object]]] = [
    ("", {_BOGUS: 1}),
    *[("well", {"shape": shape, "depth": "1000 m", "hole_diameter": "6 in", _BOGUS: 1})
      for shape in ("vertical", "slant", "l_shape", "s_shape", "survey")],
    ("well.tortuosity", {_BOGUS: 1}),
    ("string[].cable", {"length": "10 ft", _BOGUS: 1}),
    *[(f"string[].{kind}", {**_TUBE, _BOGUS: 1}) for kind in ("pipe", "tool", "jar", "accelerator", "fish")],
    ("string[].pipe.material", {_BOGUS: 1}),
    ("bottom", {_BOGUS: 1}),
    ("bottom.bit_stick", {_BOGUS: 1}),
    ("surface", {_BOGUS: 1}),
    ("surface.motion", {_BOGUS: 1}),
    ("surface.rotation", {_BOGUS: 1}),
    ("friction", {_BOGUS: 1}),
    ("friction.intervals[]", {_BOGUS: 1}),
    ("damping", {_BOGUS: 1}),
    ("solver", {_BOGUS: 1}),
    ("solver.refine[]", {_BOGUS: 1}),
    ("probes[]", {_BOGUS: 1}),
]


def _accepted_keys() -> dict[str, set[str]]:
    """Doc label → the keys the loader accepts there, from its "unknown key" message."""
    import yaml

    accepted: dict[str, set[str]] = {}
    for label, mapping in _MAPPINGS:
        with pytest.raises(ScenarioError) as error:
            parse_scenario(yaml.safe_dump(_with(label, mapping)))
        message = str(error.value)
        match = re.search(r"unknown key; valid keys: (.+)$", message)
        assert match and _BOGUS in message, f"{label}: expected the unknown-key message, got {message}"
        accepted.setdefault(label, set()).update(match.group(1).split(", "))
    return accepted


def test_scenario_doc_names_every_key_the_loader_accepts() -> None:
    text = SCENARIO_DOC.read_text(encoding="utf-8")
    missing = [
        f"{label}.{key}" if label else key
        for label, keys in _accepted_keys().items()
        for key in sorted(keys)
        if f"`{label}.{key}`" not in text and (label or f"| `{key}` |" not in text)
    ]
    assert not missing, f"docs/scenario.md does not document {missing}"


def test_every_key_the_scenario_doc_names_is_accepted() -> None:
    text = SCENARIO_DOC.read_text(encoding="utf-8")
    accepted = {f"{label}.{key}" if label else key for label, keys in _accepted_keys().items() for key in keys}
    # the material keys are the same under every tube kind
    for kind in ("tool", "fish", "jar", "accelerator"):
        accepted |= {p.replace("string[].pipe.material", f"string[].{kind}.material") for p in set(accepted)}
    named = set(re.findall(r"`((?:well|string\[\]|bottom|surface|friction|damping|solver|probes\[\])\.[\w.\[\]]+)`", text))
    assert named, "no dotted keys found in docs/scenario.md"
    assert not named - accepted, f"docs/scenario.md names keys the loader refuses: {sorted(named - accepted)}"


def test_scenario_doc_unit_kinds_are_the_loaders() -> None:
    from athena_ros.units import SLOTS

    text = SCENARIO_DOC.read_text(encoding="utf-8")
    rows = set(re.findall(r"^\| ([a-z_]+) \| ", text, re.M)) - {"key", "kind"}
    assert rows == {dimension.value for dimension in SLOTS}


def _examples() -> list[str]:
    import yaml

    blocks = re.findall(r"```yaml\n(.*?)```", SCENARIO_DOC.read_text(encoding="utf-8"), re.S)
    return [b for b in blocks if {"well", "string", "solver"} <= set(yaml.safe_load(b) or {})]


def test_scenario_doc_has_complete_examples() -> None:
    assert len(_examples()) >= 3


@pytest.mark.parametrize("index", range(3))
def test_scenario_doc_examples_load(index: int) -> None:
    example = _examples()[index]
    scenario = parse_scenario(example, source=f"docs/scenario.md example {index + 1}")
    assert scenario.string and scenario.solver.dt > 0
