"""Node references of a scene: node counts and named node sets per body, resolution of
``node`` keys (index, "first"/"last", set name), and node-coordinate names ('r', 'r_y.z')."""

from __future__ import annotations

import numpy as np

from .checks import Check
from .errors import SceneError

NODE_COUNT = {
    # element type -> number of nodes of a body, from its validated table
    "beam3d": lambda body: body["elements"] + 1,
    "beam2d": lambda body: body["elements"] + 1,
    "plate": lambda body: int(np.prod(node_grid(body))),
    "rigid": lambda body: 1,
}


def node_grid(body: dict) -> tuple[int, int]:
    """(nodes along x, nodes along y) of a plate mesh; node index i + n_x j."""
    n1, n2 = body["divisions"]
    return (n1 + 1, n2 + 1) if body["mesh"] == "rectangle" else (n1, n2 + 1)


def node_set(body: dict, name: str) -> np.ndarray:
    """The node indices of the named node set of a body's mesh (for clamps, loads and initial
    velocities), computed from the node grid alone: only that set's indices are made."""
    n = NODE_COUNT[body["element"]](body)
    if name == "all":
        return np.arange(n)
    nx, ny = node_grid(body)
    row0, row1 = np.arange(nx), (ny - 1) * nx + np.arange(nx)
    col0, col1 = np.arange(ny) * nx, np.arange(ny) * nx + nx - 1
    sets = {"y0": lambda: row0, "y1": lambda: row1, "end0": lambda: row0, "end1": lambda: row1,
            "bead0": lambda: row0, "bead1": lambda: row1,
            "edges_y": lambda: np.concatenate([row0, row1]),
            "ends": lambda: np.concatenate([row0, row1]),
            "beads": lambda: np.concatenate([row0, row1]),
            "x0": lambda: col0, "x1": lambda: col1,
            "boundary": lambda: np.unique(np.concatenate([row0, row1, col0, col1]))}
    return sets[name]()


def node_sets(body: dict) -> dict[str, np.ndarray]:
    """Every named node set of a body's mesh (:func:`node_set`)."""
    return {name: node_set(body, name) for name in set_names(body)}


ELEMENT_DIM = {"beam3d": 3, "beam2d": 2, "plate": 3}
"""Spatial dimension of each element family; all bodies of a scene share it."""


def body_dim(body: dict) -> int:
    """Spatial dimension of a validated body: its element family's, or a rigid body's
    (the length of its position)."""
    if body["element"] == "rigid":
        return len(body["position"])
    return ELEMENT_DIM[body["element"]]


def resolve_node(body: dict, node, key: str = "node") -> int:
    """0-based index of a node reference within a validated body table.

    ``"first"`` is 0, ``"last"`` is the last node, negative integers count
    from the end as in Python.  Raises :class:`SceneError` (at ``key``) when
    the index is out of range.
    """
    n = NODE_COUNT[body["element"]](body)
    if node == "first":
        return 0
    if node == "last":
        return n - 1
    if not -n <= node < n:
        raise SceneError(key, f"node index out of range: the body has {n} nodes "
                              f"(valid: 0..{n - 1}, -{n}..-1, 'first', 'last'; got {node!r})")
    return node % n


SET_NAMES = {"rectangle": ("y0", "y1", "edges_y", "x0", "x1", "boundary"),
             "cylinder": ("end0", "end1", "ends"), "tire": ("bead0", "bead1", "beads")}
"""Named node sets of the plate meshes besides 'all' (the order of :func:`node_sets`)."""


def set_names(body: dict) -> tuple[str, ...]:
    """Names of a body's node sets."""
    return ("all",) + (SET_NAMES[body["mesh"]] if body["element"] == "plate" else ())


def check_node(body: dict, node, key: str = "node", allow_sets: bool = False) -> None:
    """Check a node reference without building any node array (validation must not allocate
    in proportion to the mesh: the size check comes after it)."""
    if isinstance(node, str) and node not in ("first", "last"):
        if not allow_sets:
            raise SceneError(key, f"a single node is required here, not a node set ({node!r})")
        if node not in set_names(body):
            raise SceneError(key, f"unknown node set {node!r} (this body has: "
                                  + ", ".join(set_names(body)) + ")")
        return
    resolve_node(body, node, key)


def resolve_nodes(body: dict, node, key: str = "node", allow_sets: bool = False) -> np.ndarray:
    """Node indices of a single-node reference or, where allowed, of a named node set."""
    check_node(body, node, key, allow_sets)
    if isinstance(node, str) and node not in ("first", "last"):
        return node_set(body, node)
    return np.array([resolve_node(body, node, key)])


NODE_VECTORS = ("r", "r_x", "r_y", "r_z")
AXES = ("x", "y", "z")


def _is_node_coordinate(value: str) -> bool:
    if value == "all":
        return True
    vec, _, comp = value.partition(".")
    return vec in NODE_VECTORS and (not comp or comp in AXES)


node_coordinate = Check("'all' or a node vector r, r_x, r_y or r_z, optionally with a "
                        "component .x/.y/.z", _is_node_coordinate)


def coordinate_offsets(names, dim: int, vectors_per_node: int) -> list[int]:
    """Offsets within a node's coordinates of validated names like 'r' or 'r_y.z'."""
    out = []
    for name in names:
        if name == "all":
            out += range(dim * vectors_per_node)
            continue
        vec, _, comp = name.partition(".")
        v = NODE_VECTORS.index(vec)
        if v >= vectors_per_node or (comp and AXES.index(comp) >= dim):
            raise SceneError("coordinates", f"{name!r} does not exist on a {dim}D node")
        comps = [AXES.index(comp)] if comp else range(dim)
        out += [v * dim + c for c in comps]
    return sorted(set(out))
