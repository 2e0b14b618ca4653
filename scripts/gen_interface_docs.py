"""Regenerate the tables of docs/interface.md from the code, so the ROS interface doc stays true.

The tables between ``<!-- BEGIN GENERATED: NAME -->`` and ``<!-- END GENERATED: NAME -->``
come from :mod:`athena_ros.twin.topics` (topics, message types, units, QoS kinds),
:func:`athena_ros.ros.node.qos_profile` (what each QoS kind is on the wire) and
:mod:`athena_ros.twin.params` (parameters, types, defaults, ranges); the prose around
them is written by hand in docs/interface.md.  test/test_docs.py fails when the
committed file differs from what this script writes.

    .venv/bin/python scripts/gen_interface_docs.py          # rewrite docs/interface.md
    .venv/bin/python scripts/gen_interface_docs.py --check  # exit 1 if it is out of date
"""

from __future__ import annotations

import argparse
import re
import sys
from collections.abc import Callable, Iterable
from pathlib import Path

from athena_ros.twin import params, topics
from athena_ros.twin.topics import QosKind, Role, TopicSpec

DOC = Path(__file__).resolve().parents[1] / "docs" / "interface.md"

_BLOCK = re.compile(r"(<!-- BEGIN GENERATED: (?P<name>[a-z_]+) -->\n)(?P<body>.*?)(<!-- END GENERATED: (?P=name) -->)", re.S)

#: Section headings of the topic tables, by role (a role missing here is titled by its value).
ROLE_TITLES = {
    Role.INPUT: "Inputs: surface motion (drive the model)",
    Role.MEASUREMENT: "Inputs: measurements (recorded and compared, never fed to the model)",
    Role.OUTPUT: "Outputs",
    Role.SYSTEM: "System",
}


def _row(cells: Iterable[object]) -> str:
    return "| " + " | ".join(str(c).replace("|", "\\|") for c in cells) + " |"


def _table(header: list[str], rows: Iterable[Iterable[object]]) -> str:
    lines = [_row(header), _row("---" for _ in header)]
    lines += [_row(r) for r in rows]
    return "\n".join(lines) + "\n"


def _unit(unit: str) -> str:
    return unit.replace("*", "·").replace("^2", "²").replace("^3", "³") if unit else "—"


def _msgtype(msgtype: str) -> str:
    return f"`{msgtype}`"


def topics_table() -> str:
    """One table per role: topic, message type, SI unit, QoS kind, meaning."""
    specs: list[TopicSpec] = [*topics.ALL_TOPICS]
    if topics.CLOCK_TOPIC not in specs:
        specs.append(topics.CLOCK_TOPIC)
    parts = []
    for role in Role:
        chosen = [s for s in specs if s.role is role]
        if not chosen:
            continue
        parts.append(f"**{ROLE_TITLES.get(role, role.value.capitalize())}**\n\n")
        parts.append(
            _table(
                ["topic", "message type", "unit", "QoS", "meaning"],
                ([f"`{s.name}`", _msgtype(s.msgtype), _unit(s.unit), f"`{s.qos.value}`", s.meaning] for s in chosen),
            )
        )
        parts.append("\n")
    return "".join(parts).rstrip("\n") + "\n"


def qos_table() -> str:
    """What each QoS kind of the topic tables is: reliability, durability, history depth."""
    from athena_ros.ros.node import qos_profile

    def words(policy: object) -> str:
        return str(getattr(policy, "name", policy)).lower().replace("_", " ")

    rows = []
    for kind in QosKind:
        profile = qos_profile(kind)
        used = ", ".join(f"`{s.name}`" for s in topics.ALL_TOPICS if s.qos is kind) or "—"
        rows.append([f"`{kind.value}`", words(profile.reliability), words(profile.durability),
                     f"{words(profile.history)} {profile.depth}", used])
    return _table(["kind", "reliability", "durability", "history", "topics"], rows)


def _number(value: float) -> str:
    """1e8 rather than 1e+08."""
    mantissa, _, exponent = f"{value:g}".partition("e")
    return f"{mantissa}e{int(exponent)}" if exponent else mantissa


def params_table() -> str:
    """Every parameter: type, default, unit, range, whether it may change at run time, meaning."""
    rows = []
    for spec in params.PARAMS:
        low, high = spec.low, spec.high
        if low is not None and high is not None:
            bounds = f"[{_number(low)}, {_number(high)}]"
        elif low is not None:
            bounds = f"≥ {_number(low)}"
        elif high is not None:
            bounds = f"≤ {_number(high)}"
        else:
            bounds = "—"
        default = spec.default
        if isinstance(default, str):
            shown = f'`"{default}"`'
        elif isinstance(default, bool):
            shown = f"`{str(default).lower()}`"
        elif isinstance(default, float):
            shown = f"`{default:.6g}`" if default != int(default) else f"`{default:.1f}`"
        else:
            shown = f"`{default}`"
        rows.append([f"`{spec.name}`", spec.kind.__name__, shown, _unit(spec.unit), bounds,
                     "start only" if spec.read_only else "yes", spec.description])
    if "use_sim_time" not in params.BY_NAME:
        rows.append(["`use_sim_time`", "bool", "`false`", "—", "—", "start only",
                     "rclpy's own: follow `/clock` instead of the wall clock"])
    return _table(["parameter", "type", "default", "unit", "range", "run-time change", "meaning"], rows)


GENERATORS: dict[str, Callable[[], str]] = {
    "topics": topics_table,
    "qos": qos_table,
    "params": params_table,
}


def update(text: str) -> str:
    """``text`` (docs/interface.md) with every generated block rewritten from the code."""
    seen: set[str] = set()

    def replace(match: re.Match[str]) -> str:
        name = match.group("name")
        if name not in GENERATORS:
            raise SystemExit(f"{DOC}: unknown generated block {name!r} (known: {', '.join(GENERATORS)})")
        seen.add(name)
        return match.group(1) + GENERATORS[name]() + match.group(4)

    result = _BLOCK.sub(replace, text)
    missing = set(GENERATORS) - seen
    if missing:
        raise SystemExit(f"{DOC}: no generated block for {', '.join(sorted(missing))}")
    return result


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="exit 1 if docs/interface.md is out of date")
    args = parser.parse_args(argv)
    current = DOC.read_text(encoding="utf-8")
    wanted = update(current)
    if args.check:
        if wanted != current:
            print(f"{DOC} is out of date: run .venv/bin/python scripts/gen_interface_docs.py", file=sys.stderr)
            return 1
        return 0
    if wanted != current:
        DOC.write_text(wanted, encoding="utf-8")
        print(f"rewrote {DOC}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
