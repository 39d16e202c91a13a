"""``[[probes]]``: recorded quantities (:mod:`ancf_petsc.probes`)."""

from __future__ import annotations

from ..errors import SceneError
from ..checks import Each, Rule, at_least, between, one_of, required_iff
from ..kinds import IDENT, INT, NODE, SPACE, STRING, VEC3
from ..spec import OPTIONAL, Field, Table
from .fields import body_field

NODE_QUANTITIES = ("position", "displacement", "det_J", "gradient_norm", "radial_displacement")
"""Probe quantities of one node (the probe's `node`)."""
POINT_QUANTITIES = ("det_J", "gradient_norm")
"""Probe quantities that may observe an element point (`element`, `xi`) instead of a node."""
BODY_QUANTITIES = ("midpoint_deformation",)
"""Probe quantities of a whole body (no `node`)."""
QUANTITIES = NODE_QUANTITIES + BODY_QUANTITIES


def _probe_site(table: dict, path: str) -> None:
    q, node, element = table["quantity"], table["node"], table["element"]
    if q in BODY_QUANTITIES and node is not None:
        raise SceneError(f"{path}.node", f"not allowed for quantity = {q!r} "
                                         "(it uses the body's first, middle and last nodes)")
    if element is not None and q not in POINT_QUANTITIES:
        raise SceneError(f"{path}.element", f"not allowed for quantity = {q!r} (element "
                         f"points: {', '.join(POINT_QUANTITIES)})")
    if element is not None and node is not None:
        raise SceneError(f"{path}.element", "give either `node` or `element` (with `xi`), "
                                            "not both")
    if q in NODE_QUANTITIES and node is None and element is None:
        extra = " (or `element` and `xi`)" if q in POINT_QUANTITIES else ""
        raise SceneError(f"{path}.node", f"missing required key{extra} (quantity = {q!r} "
                                         "observes one node)")
    if (element is None) != (table["xi"] is None):
        missing = "xi" if table["xi"] is None else "element"
        raise SceneError(f"{path}.{missing}", "missing required key (an element point is "
                                              "`element` with `xi`)")
    for key in ("axis", "center"):
        if table[key] is not None and q != "radial_displacement":
            raise SceneError(f"{path}.{key}", f"not allowed for quantity = {q!r} (only for "
                                              "'radial_displacement')")


probe_site = Rule("`node` is required for the node quantities (det_J and gradient_norm: or "
                  "an element point, `element` with `xi`) and rejected for "
                  "midpoint_deformation; `axis` and `center` only for radial_displacement",
                  _probe_site)

PROBE = Table(fields=(
    Field("name", IDENT, "Name of the probe; the results hold /probes/<name>.", unique=True),
    body_field("observed"),
    Field("node", NODE, "Node observed by the node quantities: index (0-based, negative "
                        "counts from the end) or \"first\" / \"last\".",
          default=OPTIONAL, node_of="body"),
    Field("quantity", STRING, "Recorded quantity: 'position' (columns x, y(, z); m), "
          "'displacement' (x, y(, z) from the reference configuration; m), "
          "'det_J' (column det_J: J = det of the matrix of position-vector gradients "
          "dr/dX = Je J0^-1, paper §4, Fig. 14; at a node from the nodal gradients), "
          "'gradient_norm' (column r_x, r_y or r_z: the norm of that position-vector "
          "gradient, paper Fig. 15), 'radial_displacement' (column radial; m: growth of the "
          "distance from the line through `center` along `axis`, paper §8.3; planar scenes: "
          "from the point `center`) or "
          "'midpoint_deformation' (paper Fig. 19, §8.4, §8.5; columns transverse, axial; m) "
          "of a beam2d / beam3d body with an even number of elements: with A, P, B the "
          "positions of its first, middle and last node, u = (B - A)/|B - A| and L the "
          "reference distance of the first and last node, axial = (P - A).u - L/2 (the "
          "middle node's distance along the chord from the mid-point of the undeformed beam "
          "laid along the chord from A) and transverse = (P - A).n, n = u turned by +90 deg "
          "(planar; 3D: |(P - A) - ((P - A).u) u|, not signed).",
          default="position", check=one_of(*QUANTITIES)),
    Field("element", INT, "det_J, gradient_norm at an element point: the body-local element "
          "index (0-based), with `xi`.", default=OPTIONAL, check=at_least(0)),
    Field("xi", SPACE, "The element point in isoparametric coordinates, each in [-1, 1], of "
          "the element's straight box: beams x = (1 + xi1) l/2, y = xi2 h_y/2 (, z = xi3 "
          "h_z/2), so [1, 0, 0] is the end node on the centre line; plates x = (1 + xi1) a/2, "
          "y = (1 + xi2) b/2, z = xi3 t/2.", default=OPTIONAL, check=Each(between(-1, 1))),
    Field("gradient", STRING, "gradient_norm: the gradient r_x, r_y or r_z (derivative "
          "along the element's straight x, y or z).", default=OPTIONAL,
          check=one_of("r_x", "r_y", "r_z")),
    Field("axis", VEC3, "radial_displacement in 3D (required there): direction of the axis.",
          default=OPTIONAL),
    Field("center", SPACE, "radial_displacement: a point of the axis (planar: the centre); "
          "default the origin.", unit="m", default=OPTIONAL),
), rules=(probe_site, required_iff("gradient", "quantity", ("gradient_norm",))))
