"""A joint type of the scene files: how a ``[[constraints]]`` entry becomes constraint
equations (DESIGN §5). Each joint module defines its type(s) next to the equations; the
registry (`constraints.registry.JOINTS`) lists them, and the scene schema, the validator and
the builder take everything from there.

A :class:`JointType` holds the scene keys (a schema ``Variant``), the joint's sides — suffixes
``""``, ``"2"`` of its ``body``/``node``/``point`` keys, each a node of an ANCF body or a point
of a rigid body (checked for every joint alike; a side whose body is omitted is the ground) —,
an optional further check of the entry, and ``build(entry, sites)`` returning the constraint
objects. ``sites`` (:class:`Sites`, provided by the builder) resolves sides and nodes to global
nodes and reference coordinates.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Protocol

import numpy as np

__all__ = ["JointType", "Sites"]


class Sites(Protocol):
    """What a joint's ``build`` may ask of the scene (implemented by the builder)."""

    dim: int                 # spatial dimension d
    dofs_per_node: int       # coordinates per node, d (d + 1)

    def site(self, entry: dict, suffix: str = "") -> tuple[int, np.ndarray | None, np.ndarray]:
        """(global node, body-frame offset ū or None, reference position) of a joint side."""

    def node(self, entry: dict) -> int:
        """Global node of ``entry["node"]`` on ``entry["body"]`` (a rigid body: its node)."""

    def reference_node(self, body: str) -> int:
        """Global node of a rigid body (its reference node)."""

    def nodes(self, body: str, node) -> np.ndarray:
        """Global nodes of a node reference (index, "first"/"last", node set) of ``body``."""

    def coordinates(self, node: int) -> np.ndarray:
        """Reference coordinates (dofs_per_node,) of a global node."""

    def frame(self, node: int) -> np.ndarray:
        """Reference frame [a1 … ad] (columns, normalized) of a global node."""


@dataclass(frozen=True)
class JointType:
    """A scene joint type: its keys, sides, extra check and constraint builder."""

    schema: object                                         # scene.spec.Variant
    build: Callable[[dict, Sites], list]
    sites: tuple[str, ...] = ("",)
    check: Callable[[dict, str, int, dict], None] | None = None
    """check(entry, path, dim, bodies): raise SceneError naming the offending key."""
