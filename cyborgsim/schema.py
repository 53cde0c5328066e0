"""A small declarative schema for scenario files: types, ranges, choices, defaults.

Every error names the file, the dotted key and what is allowed, in one line.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping
from typing import Any


def one_line(text: str) -> str:
    """``text`` with every non-printable character (line breaks included) escaped."""
    return "".join(c if c.isprintable() else repr(c)[1:-1] for c in text)


class ScenarioError(ValueError):
    """A scenario file that cannot be used; the message is one line for the user (characters
    from the file that would break the line are escaped)."""

    def __init__(self, message: str):
        super().__init__(one_line(message))


@dataclasses.dataclass(frozen=True)
class Field:
    """One key. ``kind`` is float, int, bool, str, 'floats' (list of numbers) or 'table'
    (a table passed on as it is, for a component that validates its own keys)."""

    kind: type | str
    default: Any = None
    minimum: float | None = None
    maximum: float | None = None
    choices: tuple[str, ...] | None = None
    length: int | None = None  # for 'floats'
    required: bool = False
    exclusive_minimum: bool = False

    def allowed(self) -> str:
        if self.choices:
            return "one of " + ", ".join(repr(c) for c in self.choices)
        kind = {float: "a number", int: "an integer", bool: "true or false", str: "a string",
                "floats": f"a list of {self.length or 'any number of'} numbers",
                "table": "a table",
                "points": "a list of [x, y] pairs of numbers"}[self.kind]
        lo = "" if self.minimum is None else (
            f"> {self.minimum}" if self.exclusive_minimum else f">= {self.minimum}")
        hi = "" if self.maximum is None else f"<= {self.maximum}"
        bounds = " and ".join(b for b in (lo, hi) if b)
        return f"{kind}{' ' + bounds if bounds else ''}"


@dataclasses.dataclass(frozen=True)
class Section:
    """A table of fields and sub-tables; ``many`` makes it an array of tables."""

    fields: Mapping[str, Field | Section]
    many: bool = False
    required: bool = False


def _check_number(where: str, key: str, value: Any, spec: Field) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ScenarioError(f"{where}: key '{key}' = {value!r} has the wrong type; "
                            f"allowed: {spec.allowed()}")
    if spec.kind is int and not isinstance(value, int):
        raise ScenarioError(f"{where}: key '{key}' = {value!r} must be an integer")
    if not math.isfinite(value):
        raise ScenarioError(f"{where}: key '{key}' = {value!r} is not finite; "
                            f"allowed: {spec.allowed()}")
    too_low = spec.minimum is not None and (
        value <= spec.minimum if spec.exclusive_minimum else value < spec.minimum)
    too_high = spec.maximum is not None and value > spec.maximum
    if too_low or too_high:
        raise ScenarioError(f"{where}: key '{key}' = {value!r} is out of range; "
                            f"allowed: {spec.allowed()}")
    return value


def _check_field(where: str, key: str, value: Any, spec: Field) -> Any:
    if spec.kind in (float, int):
        number = _check_number(where, key, value, spec)
        return float(number) if spec.kind is float else int(number)
    if spec.kind is bool:
        if not isinstance(value, bool):
            raise ScenarioError(f"{where}: key '{key}' = {value!r} must be true or false")
        return value
    if spec.kind is str:
        if not isinstance(value, str):
            raise ScenarioError(f"{where}: key '{key}' = {value!r} must be a string; "
                                f"allowed: {spec.allowed()}")
        if spec.choices and value not in spec.choices:
            raise ScenarioError(f"{where}: key '{key}' = {value!r} is not allowed; "
                                f"allowed: {spec.allowed()}")
        return value
    if spec.kind == "floats":
        if not isinstance(value, list) or (spec.length and len(value) != spec.length):
            raise ScenarioError(f"{where}: key '{key}' = {value!r} must be "
                                f"{spec.allowed()}")
        return [float(_check_number(where, f"{key}[{i}]", v, dataclasses.replace(
            spec, kind=float))) for i, v in enumerate(value)]
    if spec.kind == "points":
        if not isinstance(value, list) or not value or not all(
                isinstance(v, list) and len(v) == 2 for v in value):
            raise ScenarioError(f"{where}: key '{key}' = {value!r} must be {spec.allowed()}")
        number = dataclasses.replace(spec, kind=float)
        return [[float(_check_number(where, f"{key}[{i}][{j}]", c, number))
                 for j, c in enumerate(v)] for i, v in enumerate(value)]
    if spec.kind == "table":
        if not isinstance(value, dict):
            raise ScenarioError(f"{where}: key '{key}' must be a table")
        return dict(value)
    raise TypeError(f"unknown field kind {spec.kind}")


def validate(where: str, data: Mapping[str, Any], section: Section, prefix: str = ""
             ) -> dict[str, Any]:
    """Check ``data`` against ``section``; return a new dict with defaults filled in."""
    unknown = sorted(set(data) - set(section.fields))
    if unknown:
        key = prefix + unknown[0]
        raise ScenarioError(f"{where}: unknown key '{key}'; allowed keys here: "
                            + ", ".join(sorted(section.fields)))
    out: dict[str, Any] = {}
    for name, spec in section.fields.items():
        key = prefix + name
        if isinstance(spec, Section):
            if name not in data:
                if spec.required:
                    raise ScenarioError(f"{where}: missing table '{key}'")
                out[name] = [] if spec.many else validate(where, {}, spec, key + ".")
                continue
            value = data[name]
            if spec.many:
                if not isinstance(value, list) or not all(isinstance(v, dict) for v in value):
                    raise ScenarioError(f"{where}: key '{key}' must be an array of tables "
                                        f"([[{key}]])")
                out[name] = [validate(where, v, spec, f"{key}[{i}].")
                             for i, v in enumerate(value)]
            else:
                if not isinstance(value, dict):
                    raise ScenarioError(f"{where}: key '{key}' must be a table ([{key}])")
                out[name] = validate(where, value, spec, key + ".")
            continue
        if name not in data:
            if spec.required:
                raise ScenarioError(f"{where}: missing key '{key}'; allowed: "
                                    f"{spec.allowed()}")
            out[name] = spec.default
            continue
        out[name] = _check_field(where, key, data[name], spec)
    return out


def checked(where: str, key: str, build: Callable[[], Any]) -> Any:
    """Run a constructor of values from the file that may raise ValueError or TypeError (a
    value of the wrong type) and turn it into a ScenarioError."""
    try:
        return build()
    except ScenarioError:
        raise
    except (ValueError, TypeError) as err:
        raise ScenarioError(f"{where}: key '{key}': {err}") from None
