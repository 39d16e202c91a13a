"""Body tables → meshes: reference nodal coordinates, connectivity and the geometric
keyword arguments each element family's ``reference_data``/``mass_bar``/``volume_weights``
take (beams: lengths, width, height; plates: sizes, thickness)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from ..elements import beam2d, beam3d, plate, plate_meshes


@dataclass
class Mesh:
    """A body's mesh: element family, e0 (n_nodes, vectors, dim), conn, geometry."""

    element: object
    nodes_e0: np.ndarray
    conn: np.ndarray
    geometry: Callable[[object], dict]      # element-geometry keywords of elements (slice or ids)
    rule: tuple
    extra: dict | None = None               # e.g. plate sizes/thickness for face loads


def _beam(family) -> Callable[[dict], Mesh]:
    """Mesher of a straight beam family (beam3d, beam2d): equal elements along x, the section
    sizes width and height as geometry keywords."""
    def mesh(b: dict) -> Mesh:
        nodes, conn = family.straight_mesh(b["length"], b["elements"], origin=tuple(b["origin"]))
        lengths = family.element_lengths(nodes, conn)
        return Mesh(family, nodes, conn, lambda sl: {"lengths": lengths[sl], "width": b["width"],
                                                     "height": b["height"]},
                    tuple(b["quadrature"]))
    return mesh


def _plate(b: dict) -> Mesh:
    n1, n2 = b["divisions"]
    t = b["thickness"]
    if b["mesh"] == "rectangle":
        nodes, conn, sizes, t = plate_meshes.flat_rectangle(*b["size"], n1, n2, t)
    elif b["mesh"] == "cylinder":
        nodes, conn, sizes, t = plate_meshes.cylinder(b["radius"], b["length"], n1, n2, t)
    else:
        nodes, conn, sizes, t = plate_meshes.tire(b["section_width"], b["outer_diameter"],
                                                  b["rim_diameter"], n1, n2, t, b["bead_width"])
    return Mesh(plate, nodes, conn, lambda sl: {"sizes": sizes[sl], "thickness": t},
                tuple(b["quadrature"]),
                {"sizes": sizes, "thickness": t})


class RigidElement:
    """Stand-in "element family" of a rigid body: one reference node [r, a1, .., a_d]."""

    def __init__(self, dim: int):
        self.DIM = dim
        self.VECTORS_PER_NODE = dim + 1
        self.__name__ = "rigid"

    def __repr__(self):
        return f"RigidElement(dim={self.DIM})"


def rigid_rotation(b: dict) -> np.ndarray:
    """Initial rotation matrix of a validated rigid body table (columns: the body axes)."""
    from ..constraints.reference_node import planar_rotation, rotation_matrix

    if len(b["position"]) == 2:
        return planar_rotation(b["angle"])
    return rotation_matrix(b["axis"] or [0.0, 0.0, 1.0], b["angle"])


def _rigid(b: dict) -> Mesh:
    d = len(b["position"])
    R = rigid_rotation(b)
    e0 = np.vstack([np.asarray(b["position"], float)[None, :], R.T])[None]   # (1, d+1, d)
    return Mesh(RigidElement(d), e0, np.zeros((1, 1), dtype=np.int64), lambda sl: {}, (),
                {"rotation": R})


MESHERS = {"beam3d": _beam(beam3d), "beam2d": _beam(beam2d), "plate": _plate,
           "rigid": _rigid}


def make_mesh(body: dict) -> Mesh:
    """The mesh of a validated body table."""
    return MESHERS[body["element"]](body)
