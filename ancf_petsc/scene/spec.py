"""Vocabulary for describing the scene schema as data.

A scene is a TOML tree of *sections*.  Each section holds one *table*
(``[integrator]``), a *map* of named tables (``[bodies.<name>]``) or an
*array* of tables (``[[loads]]``).  A :class:`Table` lists its
:class:`Field` s; a table may have a *discriminator* key (``law``,
``element``, ``type``, ``method``) whose value selects a :class:`Variant`
that contributes further fields.  Adding a material law, an element or an
integrator is therefore one new ``Variant`` entry in the section's module
of the ``schema`` package.

Values are converted by a *kind* (:class:`Kind`) and then tested by an
optional :class:`Check`; whole-table conditions are :class:`Rule` s.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable, Mapping

from .checks import Check, Rule
from .kinds import Kind


class _Marker:
    def __init__(self, name: str):
        self.name = name

    def __repr__(self) -> str:
        return self.name


REQUIRED = _Marker("REQUIRED")
"""Default marker: the key must be given."""

OPTIONAL = _Marker("OPTIONAL")
"""Default marker: the key may be omitted and is then ``None`` in the data."""


@dataclass(frozen=True)
class Computed:
    """A default computed from the already validated part of the tree."""

    fn: Callable[[dict], Any]
    doc: str


# ------------------------------------------------------------ fields, tables
@dataclass(frozen=True)
class Field:
    """One key of a table.

    ``ref`` names a top-level map section (``"bodies"``) whose entry the
    value must name; ``node_of`` names the sibling key holding the body a
    node index refers to; ``unique`` asks for distinct values across the
    entries of an array section; ``node_set`` lets a node key name a node
    set of the body's mesh (e.g. ``"boundary"``) instead of one node.
    """

    key: str
    kind: Kind
    doc: str
    unit: str = ""
    default: Any = REQUIRED
    check: Check | None = None
    ref: str | None = None
    node_of: str | None = None
    node_set: bool = False
    unique: bool = False

    @property
    def required(self) -> bool:
        return self.default is REQUIRED


@dataclass(frozen=True)
class Variant:
    """The extra fields and rules selected by one discriminator value."""

    doc: str
    fields: tuple[Field, ...] = ()
    rules: tuple[Rule, ...] = ()


@dataclass(frozen=True)
class Table:
    """Common fields, an optional discriminator with its variants, and rules."""

    fields: tuple[Field, ...]
    discriminator: str | None = None
    variants: Mapping[str, Variant] = field(default_factory=dict)
    rules: tuple[Rule, ...] = ()

    def variant(self, data: dict) -> Variant | None:
        """The variant selected by an (already validated) table, if any."""
        if self.discriminator is None:
            return None
        return self.variants[data[self.discriminator]]

    def fields_for(self, data: dict) -> tuple[Field, ...]:
        var = self.variant(data)
        return self.fields + (var.fields if var else ())


@dataclass(frozen=True)
class Section:
    """A top-level key of the scene.

    ``shape`` is ``"table"``, ``"map"`` (named tables) or ``"array"``.
    ``if_absent`` says what an omitted section means: ``"error"`` (required;
    for a map: must hold at least one entry), ``"defaults"`` (a table with all
    defaults), ``"omit"`` (left out of the data: the effect is not declared) or
    ``"empty"`` (an empty array).
    """

    key: str
    shape: str
    table: Table
    doc: str
    if_absent: str = "error"
