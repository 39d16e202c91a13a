"""``[[probes]]``: recorded quantities."""

from __future__ import annotations

from ..errors import SceneError
from ..checks import Rule, one_of
from ..kinds import NODE, STRING, IDENT
from ..spec import OPTIONAL, Field, Table
from .fields import body_field

NODE_QUANTITIES = ("position", "displacement")
"""Probe quantities of one node (the probe's `node`)."""
BODY_QUANTITIES = ("midpoint_deformation",)
"""Probe quantities of a whole body (no `node`)."""
QUANTITIES = NODE_QUANTITIES + BODY_QUANTITIES


def _probe_node(table: dict, path: str) -> None:
    if table["quantity"] in NODE_QUANTITIES and table["node"] is None:
        raise SceneError(f"{path}.node", f"missing required key (quantity = "
                                         f"{table['quantity']!r} observes one node)")
    if table["quantity"] in BODY_QUANTITIES and table["node"] is not None:
        raise SceneError(f"{path}.node", f"not allowed for quantity = {table['quantity']!r} "
                                         "(it uses the body's first, middle and last nodes)")


probe_node = Rule("`node` is required for position and displacement and rejected for "
                  "midpoint_deformation", _probe_node)

PROBE = Table(fields=(
    Field("name", IDENT, "Name of the probe; the results hold /probes/<name>.", unique=True),
    body_field("observed"),
    Field("node", NODE, "Node observed by position and displacement: index (0-based, "
                        "negative counts from the end) or \"first\" / \"last\".",
          default=OPTIONAL, node_of="body"),
    Field("quantity", STRING, "Recorded quantity: 'position' (columns x, y(, z); m), "
          "'displacement' (x, y(, z) from the reference configuration; m) or "
          "'midpoint_deformation' (paper Fig. 19, §8.4, §8.5; columns transverse, axial; m) "
          "of a beam2d / beam3d body with an even number of elements: with A, P, B the "
          "positions of its first, middle and last node, u = (B - A)/|B - A| and L the "
          "reference distance of the first and last node, axial = (P - A).u - L/2 (the "
          "middle node's distance along the chord from the mid-point of the undeformed beam "
          "laid along the chord from A) and transverse = (P - A).n, n = u turned by +90 deg "
          "(planar; 3D: |(P - A) - ((P - A).u) u|, not signed).",
          default="position", check=one_of(*QUANTITIES)),
), rules=(probe_node,))
