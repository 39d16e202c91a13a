"""Checks on single values and rules across the keys of one table."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable

from .errors import SceneError


@dataclass(frozen=True)
class Check:
    """A condition on a converted value; ``doc`` completes "must be ..."."""

    doc: str
    ok: Callable[[Any], bool]

    def apply(self, value: Any, key: str) -> None:
        if not self.ok(value):
            raise SceneError(key, f"must be {self.doc} (got {value!r})")


class Each(Check):
    """Apply ``check`` to every entry of an array, keying entries ``key.i``."""

    def __init__(self, check: Check):
        object.__setattr__(self, "doc", f"{check.doc} (each entry)")
        object.__setattr__(self, "ok", lambda v: all(check.ok(x) for x in v))
        object.__setattr__(self, "_check", check)

    def apply(self, value, key):
        for i, v in enumerate(value):
            self._check.apply(v, f"{key}.{i}")


def greater(lo: float) -> Check:
    return Check(f"> {lo:g}", lambda v: v > lo)


def at_least(lo: float) -> Check:
    return Check(f">= {lo:g}", lambda v: v >= lo)


def between(lo: float, hi: float, *, lo_open=False, hi_open=False) -> Check:
    """Interval check, written in interval notation: ``in (-1, 0.5)``."""
    doc = f"in {'(' if lo_open else '['}{lo:g}, {hi:g}{')' if hi_open else ']'}"
    return Check(doc, lambda v: (lo < v if lo_open else lo <= v)
                 and (v < hi if hi_open else v <= hi))


def in_range(lo: int, hi: int) -> Check:
    return Check(f"in {lo}..{hi}", lambda v: lo <= v <= hi)


def one_of(*values: str) -> Check:
    return Check("one of " + ", ".join(repr(v) for v in values), lambda v: v in values)


POSITIVE = greater(0)


# --------------------------------------------------------------------- rules
@dataclass(frozen=True)
class Rule:
    """A condition across the keys of one table.

    ``fn(table, key)`` receives the table with defaults filled in and its
    dotted path; it raises :class:`SceneError` naming the offending key.
    """

    doc: str
    fn: Callable[[dict, str], None]


def not_greater_than(key: str, bound: str) -> Rule:
    """``table[key] <= table[bound]``."""

    def fn(table, path):
        if table[key] is not None and table[bound] is not None and table[key] > table[bound]:
            raise SceneError(f"{path}.{key}", f"must be <= {bound} "
                             f"(got {key} = {table[key]!r}, {bound} = {table[bound]!r})")
    return Rule(f"`{key}` <= `{bound}`", fn)


def required_iff(key: str, on: str, values: tuple[str, ...]) -> Rule:
    """``key`` is required when ``table[on]`` is in ``values`` and forbidden otherwise."""
    shown = " or ".join(repr(v) for v in values)

    def fn(table, path):
        if table[on] in values and table[key] is None:
            raise SceneError(f"{path}.{key}", f"missing required key "
                             f"(required when {on} = {table[on]!r})")
        if table[on] not in values and table[key] is not None:
            raise SceneError(f"{path}.{key}", f"not allowed when {on} = {table[on]!r} "
                             f"(only when {on} is {shown})")
    return Rule(f"`{key}` is required when `{on}` is {shown}, and rejected otherwise", fn)
