"""The line-numbered YAML reader behind the scenario loader.

A parsed YAML node tree walked with its dotted key path and line numbers, so that
every message names ``FILE:LINE: key.path: what is wrong``:

* :class:`_Source` — where the text came from (name in messages, folder for relative paths);
* :class:`_Value` — one node with its path and the line of the key that introduced it, read as
  a number, quantity, text, choice, mapping (:class:`_Mapping`) or list;
* :func:`_kind_of`, :func:`_suggestion` — "a mapping" / "the value 'x'" and "did you mean ...".

Moved out of :mod:`athena_ros.scenario` (issue 9) so the schema there reads as a schema.  The names
keep their leading underscore: this is the loader's private machinery, shared by the modules that
read scenario YAML, not a public API.
"""

from __future__ import annotations

import contextlib
import difflib
import enum
import math
import re
from collections.abc import Collection, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TypeVar

import yaml

from athena_ros.errors import ScenarioError, UnitError
from athena_ros.units import Dimension, parse_quantity

_E = TypeVar("_E", bound=enum.Enum)

#: Values longer than this are shortened in messages (a 5000-digit number stays one readable line).
_SHOWN_CHARS = 48


def _one_line(text: str) -> str:
    """``text`` with its line breaks folded into spaces (every message is one line)."""
    return " ".join(part.strip() for part in text.splitlines() if part.strip())


def _shorten(text: str) -> str:
    return text if len(text) <= _SHOWN_CHARS else f"{text[: _SHOWN_CHARS - 1]}…"


_PATH_SEGMENT = re.compile(r"\[\d+\]|\.?[^.\[]+")


def _shorten_path(path: str) -> str:
    """A key path cut after its last whole segment that fits (``well.depth[0][0]…``)."""
    if len(path) <= _SHOWN_CHARS:
        return path
    kept = ""
    for segment in _PATH_SEGMENT.findall(path):
        if len(kept) + len(segment) > _SHOWN_CHARS - 1:
            break
        kept += segment
    return f"{kept or path[: _SHOWN_CHARS - 1]}…"


# --- the node tree with paths and lines ------------------------------------------------------------


@dataclass
class _Cursor:
    """The value the loader read last: where an unexpected failure is reported."""

    line: int = 1
    path: str = ""


@dataclass(frozen=True)
class _Source:
    """Where the text came from: the name used in messages and the folder relative paths start from."""

    name: str
    base_dir: Path
    cursor: _Cursor = field(default_factory=_Cursor, compare=False)

    def error(self, line: int, path: str, message: str) -> ScenarioError:
        return ScenarioError(self.locate(line, path, message))

    def locate(self, line: int, path: str, message: str) -> str:
        message = _one_line(message)
        return f"{self.name}:{line}: {path}: {message}" if path else f"{self.name}:{line}: {message}"


def _kind_of(node: yaml.Node) -> str:
    if isinstance(node, yaml.MappingNode):
        return "a mapping"
    if isinstance(node, yaml.SequenceNode):
        return "a list"
    return f"the value {_shorten(str(node.value))!r}" if node.value else "an empty value"


_INT_TAG = "tag:yaml.org,2002:int"
_FLOAT_TAG = "tag:yaml.org,2002:float"


@dataclass(frozen=True)
class _Value:
    """One YAML node with its dotted key path; ``key_line`` is the line of the key that introduced it."""

    source: _Source
    node: yaml.Node
    path: str
    key_line: int

    @property
    def line(self) -> int:
        return int(self.node.start_mark.line) + 1

    def _visit(self) -> None:
        self.source.cursor.line, self.source.cursor.path = self.line, self.path

    def error(self, message: str, *, at_key: bool = False) -> ScenarioError:
        return self.source.error(self.key_line if at_key else self.line, self.path, message)

    @property
    def raw(self) -> str:
        """The text as the user wrote it (shortened if very long)."""
        return _shorten(str(self.node.value)) if isinstance(self.node, yaml.ScalarNode) else self.path

    @property
    def shown(self) -> str:
        """The value for messages: a number as written, a text in double quotes."""
        is_number = self.node.tag in (_INT_TAG, _FLOAT_TAG)
        return self.raw if is_number else f'"{self.raw}"'

    def scalar(self) -> object:
        self._visit()
        if not isinstance(self.node, yaml.ScalarNode):
            raise self.error(f"expected a single value, got {_kind_of(self.node)}")
        if self.node.tag == _INT_TAG and len(self.node.value) > 30:
            digits = sum(character.isdigit() for character in self.node.value)
            raise self.error(f"{self.shown} is a number of {digits} digits: too large for any value here")
        try:
            return yaml.constructor.SafeConstructor().construct_object(self.node)
        except yaml.MarkedYAMLError as error:
            raise self.error(f"cannot read {self.shown}: {error.problem or 'unreadable'}") from error
        except (yaml.YAMLError, ArithmeticError, ValueError, TypeError, AttributeError) as error:
            raise self.error(f"cannot read {self.shown}: {error}") from error

    def is_null(self) -> bool:
        return isinstance(self.node, yaml.ScalarNode) and self.scalar() is None

    def quantity(self, dimension: Dimension) -> float:
        value = self.scalar()
        try:
            return parse_quantity(value, dimension, where=self.path)
        except UnitError as error:
            raise UnitError(self.source.locate(self.line, "", str(error))) from error

    def number(self) -> float:
        value = self.scalar()
        if isinstance(value, str):
            with contextlib.suppress(ValueError):  # e.g. "1e-3", which YAML 1.1 reads as text
                value = float(value)
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise self.error(f"expected a plain number, got {self.shown}")
        try:
            x = float(value)
        except OverflowError:
            raise self.error(f"{self.shown} is too large a number") from None
        if not math.isfinite(x):
            raise self.error(f"{self.shown} is not a finite number")
        return x

    def integer(self) -> int:
        value = self.scalar()
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.error(f"expected a whole number, got {self.shown}")
        return value

    def text(self) -> str:
        value = self.scalar()
        if not isinstance(value, str) or not value.strip():
            raise self.error(f"expected a text, got {self.shown}")
        return value

    def choice(self, enum_type: type[_E]) -> _E:
        value = self.scalar()
        choices = [member.value for member in enum_type]
        if isinstance(value, str):
            for member in enum_type:
                if member.value == value:
                    return member
        message = f"{self.shown} is not one of {' | '.join(choices)}{_suggestion(str(value), choices)}"
        raise self.error(message)

    def mapping(self, allowed: Collection[str], *, listed: Collection[str] | None = None) -> _Mapping:
        """This node as a mapping whose keys must all be in ``allowed`` (``listed`` in messages)."""
        self._visit()
        if not isinstance(self.node, yaml.MappingNode):
            raise self.error(f"expected a mapping (key: value), got {_kind_of(self.node)}")
        entries: dict[str, _Value] = {}
        for key_node, value_node in self.node.value:
            key_line = int(key_node.start_mark.line) + 1
            key = key_node.value if isinstance(key_node, yaml.ScalarNode) else None
            if not isinstance(key, str) or key_node.tag != "tag:yaml.org,2002:str":
                where = self.path or "top level"
                raise self.source.error(key_line, where, f"a key must be a name, got {_kind_of(key_node)}")
            path = f"{self.path}.{key}" if self.path else key
            if key not in allowed:
                valid = ", ".join(sorted(allowed if listed is None else listed))
                message = f"unknown key{_suggestion(key, allowed)}; valid keys: {valid}"
                raise self.source.error(key_line, _shorten_path(path), message)
            if key in entries:
                message = f"duplicate key (first given at line {entries[key].key_line})"
                raise self.source.error(key_line, path, message)
            entries[key] = _Value(self.source, value_node, path, key_line)
        return _Mapping(self, entries)

    def sequence(self, *, min_items: int = 0) -> list[_Value]:
        self._visit()
        if not isinstance(self.node, yaml.SequenceNode):
            raise self.error(f"expected a list, got {_kind_of(self.node)}")
        items = [
            _Value(self.source, node, f"{self.path}[{index}]", int(node.start_mark.line) + 1)
            for index, node in enumerate(self.node.value)
        ]
        if len(items) < min_items:
            raise self.error(f"expected at least {min_items} item{'s' if min_items > 1 else ''}, got {len(items)}")
        return items


@dataclass(frozen=True)
class _Mapping:
    value: _Value
    entries: Mapping[str, _Value]

    def get(self, key: str) -> _Value | None:
        return self.entries.get(key)

    def require(self, key: str, *, why: str = "") -> _Value:
        if key not in self.entries:
            message = f'missing required key "{key}"{why}'
            raise self.value.source.error(self.value.key_line, self.value.path, message)
        return self.entries[key]

    def error(self, message: str) -> ScenarioError:
        return self.value.error(message, at_key=True)


def _suggestion(key: str, valid: Collection[str]) -> str:
    close = difflib.get_close_matches(key, list(valid), n=1, cutoff=0.6)
    return f' (did you mean "{close[0]}"?)' if close else ""
