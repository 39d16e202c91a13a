"""Body tables → meshes: reference nodal coordinates, connectivity and the geometric
keyword arguments each element family's ``reference_data``/``mass_bar``/``volume_weights``
take (beams: lengths, width, height; plates: sizes, thickness)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from ..elements import beam2d, beam3d, plate, plate_meshes
from ..elements.connectivity import StraightLine


@dataclass
class Mesh:
    """A body's mesh: element family, a generator of its nodes and elements, geometry.

    ``grid`` (:class:`~ancf_petsc.elements.plate_meshes.PlateGrid`,
    :class:`~ancf_petsc.elements.connectivity.StraightLine`, :class:`OneNode`) generates the
    connectivity of any element ids and the reference vectors e0 of any node ids, so the
    model's set-up asks only for its rank's elements and their nodes (the mesh description
    is distributed: nothing of the whole mesh is kept). :attr:`nodes_e0` and :attr:`conn`
    generate the whole mesh, for the few whole-mesh consumers (field topology on rank 0,
    modal analysis, tests).
    """

    element: object
    grid: object
    geometry: Callable[[object], dict]      # element-geometry keywords of elements (ids)
    rule: tuple
    extra: dict | None = None               # e.g. plate sizes (2,) / thickness for face loads

    @property
    def n_nodes(self) -> int:
        return self.grid.n_nodes

    @property
    def n_elements(self) -> int:
        return self.grid.n_elements

    def element_nodes(self, els) -> np.ndarray:
        """conn rows (k, nodes_per_element) of body elements ``els`` (body node ids)."""
        return self.grid.element_nodes(els)

    def node_vectors(self, nodes) -> np.ndarray:
        """e0 (k, vectors_per_node, dim) of body nodes ``nodes``."""
        return self.grid.node_vectors(nodes)

    @property
    def nodes_e0(self) -> np.ndarray:
        """e0 of every node (n_nodes, vectors_per_node, dim), generated on each call."""
        return self.grid.node_vectors(np.arange(self.n_nodes))

    @property
    def conn(self) -> np.ndarray:
        """Connectivity of every element, generated on each call."""
        return self.grid.element_nodes(np.arange(self.n_elements))


def _ids(els, n):
    """Element ids of ``els`` (ids or a slice) in a mesh of ``n`` elements."""
    return np.arange(n)[els] if isinstance(els, slice) else np.asarray(els, dtype=np.int64)


def _beam(family) -> Callable[[dict], Mesh]:
    """Mesher of a straight beam family (beam3d, beam2d): equal elements along x, the section
    sizes width and height as geometry keywords."""
    def mesh(b: dict) -> Mesh:
        line = StraightLine(b["length"], b["elements"], tuple(b["origin"]))
        return Mesh(family, line,
                    lambda els: {"lengths": line.element_lengths(_ids(els, line.n_elements)),
                                 "width": b["width"], "height": b["height"]},
                    tuple(b["quadrature"]))
    return mesh


def _plate(b: dict) -> Mesh:
    n1, n2 = b["divisions"]
    t = float(b["thickness"])
    if b["mesh"] == "rectangle":
        grid = plate_meshes.flat_rectangle_grid(*b["size"], n1, n2)
    elif b["mesh"] == "cylinder":
        grid = plate_meshes.cylinder_grid(b["radius"], b["length"], n1, n2)
    else:
        grid = plate_meshes.tire_grid(b["section_width"], b["outer_diameter"],
                                      b["rim_diameter"], n1, n2, b["bead_width"])
    ab = np.array([grid.a, grid.b])

    def geometry(els):
        n = _ids(els, grid.n_elements).size
        return {"sizes": np.tile(ab, (n, 1)), "thickness": t}
    return Mesh(plate, grid, geometry, tuple(b["quadrature"]), {"sizes": ab, "thickness": t})


class OneNode:
    """The "mesh" of a rigid body: its one reference node and one node group."""

    n_nodes = n_elements = 1

    def __init__(self, e0):
        self.e0 = e0                                 # (1, d + 1, d)

    def element_nodes(self, els) -> np.ndarray:
        return np.zeros((np.asarray(els).size, 1), dtype=np.int64)

    def node_vectors(self, nodes) -> np.ndarray:
        return self.e0[np.asarray(nodes, dtype=np.int64).reshape(-1)]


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
    return Mesh(RigidElement(d), OneNode(e0), lambda els: {}, (), {"rotation": R})


MESHERS = {"beam3d": _beam(beam3d), "beam2d": _beam(beam2d), "plate": _plate,
           "rigid": _rigid}


def make_mesh(body: dict) -> Mesh:
    """The mesh of a validated body table."""
    return MESHERS[body["element"]](body)
