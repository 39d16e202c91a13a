"""Field builders shared by several sections of the schema (body, node and site references)."""

from __future__ import annotations

from ..kinds import IDENT, NODE
from ..spec import OPTIONAL, Field


def material_field() -> Field:
    return Field("material", IDENT, "Name of the material of the body.", ref="materials")


def body_field(what: str) -> Field:
    return Field("body", IDENT, f"Name of the body {what}.", ref="bodies")


def node_field(what: str, sets: bool = False) -> Field:
    extra = ", or a node set of the mesh (\"all\"; plates: \"boundary\", \"x0\", ...)" if sets else ""
    return Field("node", NODE, f"Node {what}: index (0-based, negative counts from the "
                               f"end) or \"first\" / \"last\"{extra}.", node_of="body",
                 node_set=sets)


def site_fields(suffix: str = "", what: str = "") -> tuple[Field, ...]:
    """body{suffix} with either a node (ANCF bodies) or a named point (rigid bodies)."""
    b = "body" + suffix
    return (
        Field(b, IDENT, f"Name of the body {what}.", ref="bodies"),
        Field("node" + suffix, NODE, "ANCF bodies: the node (index, 'first' / 'last'); on a "
              "rigid body only its node 0 (use `point" + suffix + "` instead).",
              default=OPTIONAL, node_of=b),
        Field("point" + suffix, IDENT, "Rigid bodies: name of a point of the body's `points` "
              "('origin' by default).", default=OPTIONAL),
    )
