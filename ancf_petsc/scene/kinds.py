"""Value kinds: convert a raw TOML value to its validated form, or raise.

Each kind has a ``name`` (used in messages and in the documentation) and a
``coerce(value, key)`` method that returns the converted value or raises
:class:`SceneError` at ``key``.  Integers are accepted where floats are
expected; booleans are never numbers.
"""

from __future__ import annotations

import math
import re
from abc import ABC, abstractmethod
from typing import Any

from .errors import SceneError


def type_name(value: Any) -> str:
    """TOML-flavoured name of a Python value's type, for error messages."""
    if isinstance(value, bool):
        return "bool"
    return {int: "int", float: "float", str: "string", list: "array",
            dict: "table"}.get(type(value), type(value).__name__)


def _type_error(key: str, expected: str, value: Any) -> SceneError:
    return SceneError(key, f"expected {expected}, got {type_name(value)} ({value!r})")


# --------------------------------------------------------------------- kinds
class Kind(ABC):
    """Converts a raw TOML value to its validated form, or raises."""

    name = "value"

    @abstractmethod
    def coerce(self, value: Any, key: str) -> Any:
        """The validated value, or a SceneError naming ``key``."""


class _String(Kind):
    name = "string"

    def coerce(self, value, key):
        if not isinstance(value, str):
            raise _type_error(key, self.name, value)
        return value


class _Identifier(_String):
    name = "identifier"
    pattern = re.compile(r"[A-Za-z0-9_-]+")

    def coerce(self, value, key):
        value = super().coerce(value, key)
        if not self.pattern.fullmatch(value):
            raise SceneError(key, f"must be an identifier of letters, digits, '_' "
                                  f"and '-' (got {value!r})")
        return value


class _Float(Kind):
    """A finite real number; integers are accepted, booleans are not."""

    name = "float"

    def coerce(self, value, key):
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise _type_error(key, self.name, value)
        value = float(value)
        if not math.isfinite(value):
            raise SceneError(key, f"must be finite (got {value!r})")
        return value


class _Bound(_Float):
    """A real number or +inf (an open upper bound, TOML ``inf``)."""

    name = "float or inf"

    def coerce(self, value, key):
        if isinstance(value, float) and value == math.inf:
            return value
        return super().coerce(value, key)


class _Int(Kind):
    name = "int"

    def coerce(self, value, key):
        if isinstance(value, bool) or not isinstance(value, int):
            raise _type_error(key, self.name, value)
        return value


class _Bool(Kind):
    name = "bool"

    def coerce(self, value, key):
        if not isinstance(value, bool):
            raise _type_error(key, self.name, value)
        return value


class Vector(Kind):
    """A fixed-length array of items of one kind; items are keyed ``key.i``."""

    def __init__(self, item: Kind, n: int):
        self.item, self.n = item, n
        self.name = f"array of {n} {item.name}s"

    def coerce(self, value, key):
        if not isinstance(value, list) or len(value) != self.n:
            raise _type_error(key, self.name, value)
        return [self.item.coerce(v, f"{key}.{i}") for i, v in enumerate(value)]


class ListOf(Kind):
    """A non-empty array of items of one kind (any length)."""

    def __init__(self, item: Kind):
        self.item = item
        self.name = f"array of {item.name}s"

    def coerce(self, value, key):
        if not isinstance(value, list) or not value:
            raise _type_error(key, "non-empty " + self.name, value)
        return [self.item.coerce(v, f"{key}.{i}") for i, v in enumerate(value)]


class _Space(Kind):
    """A vector of the scene's space: 2 components in planar scenes, 3 otherwise (the
    dimension is checked against the bodies' elements after the structural pass)."""

    name = "array of 2 or 3 floats"
    space = True

    def coerce(self, value, key):
        if not isinstance(value, list) or len(value) not in (2, 3):
            raise _type_error(key, self.name, value)
        return [FLOAT.coerce(v, f"{key}.{i}") for i, v in enumerate(value)]


class _Node(Kind):
    """A node reference: an int (negative counts from the end), first/last, or the name of
    a node set of the body's mesh (where the key accepts sets)."""

    name = "int | \"first\" | \"last\" | node-set name"

    def coerce(self, value, key):
        if isinstance(value, str):
            return IDENT.coerce(value, key) if value not in ("first", "last") else value
        if isinstance(value, bool) or not isinstance(value, int):
            raise _type_error(key, self.name, value)
        return value


class _Options(Kind):
    """A table of PETSc option names (without the leading '-') to scalars."""

    name = "table of string/number/bool"

    def coerce(self, value, key):
        if not isinstance(value, dict):
            raise _type_error(key, self.name, value)
        out = {}
        for name, v in value.items():
            sub = f"{key}.{name}"
            if not name or name.startswith("-"):
                raise SceneError(sub, "option names are written without the leading '-'")
            if not isinstance(v, (str, int, float, bool)):
                raise _type_error(sub, "string, number or bool", v)
            out[name] = v
        return out


class _FieldsOutput(Kind):
    """The field-output table of ``[output]``: ``{every = N}``, N >= 1 (io.fields)."""

    name = "table {every = int}"

    def coerce(self, value, key):
        if not isinstance(value, dict):
            raise _type_error(key, self.name, value)
        unknown = sorted(set(value) - {"every"})
        if unknown:
            raise SceneError(f"{key}.{unknown[0]}", "unknown key (valid keys: every)")
        every = value.get("every", 1)
        if isinstance(every, bool) or not isinstance(every, int):
            raise _type_error(f"{key}.every", "int", every)
        if every < 1:
            raise SceneError(f"{key}.every", f"must be >= 1 (got {every})")
        return {"every": every}


STRING, IDENT, FLOAT, INT, BOOL = _String(), _Identifier(), _Float(), _Int(), _Bool()
OPTIONS, SPACE, FIELDS = _Options(), _Space(), _FieldsOutput()
NODE = _Node()
VEC3 = Vector(FLOAT, 3)
INTERVAL = Vector(_Bound(), 2)
INTERVAL.name = "array of 2 floats (the second may be inf)"
INT3 = Vector(INT, 3)
INT2 = Vector(INT, 2)
STRINGS = ListOf(STRING)
