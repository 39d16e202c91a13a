"""Probes: the recorded quantities of a scene's ``[[probes]]`` (DESIGN §6).

A :class:`Probe` observes a few nodes of the model and turns their nodal coordinates — the node
vectors e = [r, r_x, r_y(, r_z)] of each observed node, current and reference — into a short
row of values. The quantities (docs/scene.md, ``[[probes]]``):

- ``position``, ``displacement`` of a node: r, r − X (m).
- ``midpoint_deformation`` of a beam (paper Fig. 19, §8.4, §8.5): transverse and axial
  deformation of the middle node from the chord of the first and last node (m).
- ``det_J``: J = det 𝐉, 𝐉 = ∂r/∂X = Je J0⁻¹ the matrix of position-vector gradients (paper
  §4, Fig. 14). At a node Je = [r_x r_y r_z] and J0 = [X_x X_y X_z] are the nodal gradients;
  at an element point ξ, 𝐉 = Σ_a e_a ⊗ G_a with G_a = J0⁻ᵀ ∇ₓs_a (DESIGN §3).
- ``gradient_norm``: |r_x|, |r_y| or |r_z|, the norm of a position-vector gradient
  (∂r/∂x, ∂r/∂y, ∂r/∂z in the element's straight coordinates; paper Fig. 15): the nodal vector,
  or Σ_a e_a ∂s_a/∂x_k at an element point.
- ``radial_displacement``: growth of the distance from an axis through ``center`` (the tire of
  §8.3): |P(r − c)| − |P(X − c)|, P = I − a aᵀ the projection normal to the unit axis a (in a
  planar scene the distance from the point c).

Element points use isoparametric coordinates ξ ∈ [−1, 1]^d of the element's straight box:
beams x = (1 + ξ₁) l/2, y = ξ₂ h_y/2 (, z = ξ₃ h_z/2) — ξ = (1, 0, 0) is the end node on
the centre line; plates x = (1 + ξ₁) a/2, y = (1 + ξ₂) b/2, z = ξ₃ t/2.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

QUANTITIES = ("position", "displacement", "midpoint_deformation", "det_J", "gradient_norm",
              "radial_displacement")
POINT_QUANTITIES = ("det_J", "gradient_norm")
"""Quantities that can also be observed at an element point ξ (not only at a node)."""
GRADIENTS = ("r_x", "r_y", "r_z")

_UNITS = {"det_J": "1", "gradient_norm": "1"}


@dataclass(frozen=True)
class ElementPoint:
    """A material point of one element, ξ ∈ [−1, 1]^d: the shape-function gradients there.

    ``grads`` (n_shape, d) = ∇ₓs_a in the straight coordinates, ``G`` (n_shape, d) =
    J0⁻ᵀ ∇ₓs_a (rows), so that with the element node vectors E (n_shape, d) the gradients are
    ∂r/∂x = Eᵀ grads and 𝐉 = Eᵀ G.
    """

    element: int                    # body-local element index
    xi: tuple
    grads: np.ndarray
    G: np.ndarray


@dataclass
class Probe:
    """A recorded quantity (module docstring).

    ``node``: the observed node (global id; midpoint_deformation: the middle node; an element
    point: the element's first node). ``nodes``: every observed node, in order — the beam's
    (first, middle, last) for midpoint_deformation, the element's nodes (element order) for an
    element point, else (node,). ``length``: midpoint_deformation's reference chord L.
    ``gradient``: 1, 2, 3 for r_x, r_y, r_z (gradient_norm). ``axis``, ``center``:
    radial_displacement. ``point``: an :class:`ElementPoint`, or None for a node.
    """

    name: str
    node: int
    quantity: str = "position"
    dim: int = 3
    nodes: tuple = ()
    length: float = 0.0
    gradient: int = 0
    axis: tuple | None = None
    center: tuple | None = None
    point: ElementPoint | None = None

    def __post_init__(self):
        q = self.quantity
        if q not in QUANTITIES:
            raise ValueError(f"probe {self.name!r}: unknown quantity {q!r}")
        if q == "midpoint_deformation" and (len(self.nodes) != 3 or not self.length > 0.0):
            raise ValueError(f"probe {self.name!r}: midpoint_deformation needs the beam's "
                             "(first, middle, last) nodes and its length L > 0")
        if self.point is not None and q not in POINT_QUANTITIES:
            raise ValueError(f"probe {self.name!r}: {q} is observed at nodes only")
        if q == "gradient_norm" and not 1 <= self.gradient <= self.dim:
            raise ValueError(f"probe {self.name!r}: gradient_norm needs gradient 1..{self.dim}")
        if q == "radial_displacement":
            self.center = tuple(np.zeros(self.dim) if self.center is None else self.center)
            if self.dim == 3:
                a = np.asarray(self.axis if self.axis is not None else (), dtype=float)
                if a.shape != (3,) or not np.linalg.norm(a) > 0.0:
                    raise ValueError(f"probe {self.name!r}: radial_displacement needs a "
                                     "nonzero axis in 3D")
                self.axis = tuple(a / np.linalg.norm(a))
        if not self.nodes:
            self.nodes = (self.node,)

    @property
    def columns(self) -> tuple:
        return {"midpoint_deformation": ("transverse", "axial"), "det_J": ("det_J",),
                "gradient_norm": (GRADIENTS[max(self.gradient - 1, 0)],),
                "radial_displacement": ("radial",)}.get(self.quantity,
                                                         ("x", "y", "z")[: self.dim])

    @property
    def unit(self) -> str:
        return _UNITS.get(self.quantity, "m")

    @property
    def observed_nodes(self) -> tuple:
        """Global nodes whose coordinates the value needs."""
        return self.nodes

    def value(self, e: np.ndarray, e_ref: np.ndarray) -> np.ndarray:
        """The probe's columns from the current and reference node vectors of
        :attr:`observed_nodes`, arrays (len(observed_nodes), d + 1, d): [r, r_x, ...]."""
        q, d = self.quantity, self.dim
        if q == "position":
            return e[0, 0].copy()
        if q == "displacement":
            return e[0, 0] - e_ref[0, 0]
        if q == "midpoint_deformation":
            return midpoint_deformation(e[0, 0], e[1, 0], e[2, 0], self.length)
        if q == "radial_displacement":
            return np.array([self._radius(e[0, 0]) - self._radius(e_ref[0, 0])])
        if self.point is None:                          # nodal gradients
            if q == "det_J":
                return np.array([np.linalg.det(e[0, 1:].T) / np.linalg.det(e_ref[0, 1:].T)])
            return np.array([np.linalg.norm(e[0, self.gradient])])
        E = e.reshape(-1, d)                            # element node vectors (n_shape, d)
        if q == "det_J":
            return np.array([np.linalg.det(E.T @ self.point.G)])
        return np.array([np.linalg.norm(E.T @ self.point.grads[:, self.gradient - 1])])

    def _radius(self, r: np.ndarray) -> float:
        v = r - np.asarray(self.center)
        if self.dim == 3:
            v = v - (v @ np.asarray(self.axis)) * np.asarray(self.axis)
        return float(np.linalg.norm(v))


def midpoint_deformation(a, p, b, length: float) -> np.ndarray:
    """[transverse, axial] deformation of a beam's midpoint (paper Fig. 19, §8.4, §8.5).

    Measured from the chord of the deformed beam: ``a``, ``p``, ``b`` are the positions of its
    first (pinned), middle and last node, u = (b − a)/|b − a|. The reference point is the
    mid-point of the undeformed beam (length ``length``) laid along the chord from ``a``,
    a + (L/2) u, so axial = (p − a)·u − L/2 and transverse = (p − a)·n with n = u turned by
    +90° in the plane; in 3D the transverse value is |(p − a) − ((p − a)·u) u| (not signed).
    Both vanish for any rigid motion of the straight reference beam.
    """
    a, p, b = (np.asarray(v, dtype=float) for v in (a, p, b))
    chord = b - a
    c = np.linalg.norm(chord)
    if c == 0.0:
        raise ValueError("midpoint_deformation: the beam's end nodes coincide (no chord)")
    u = chord / c
    d = p - a
    along = d @ u
    if d.size == 2:
        transverse = d[1] * u[0] - d[0] * u[1]          # d · (−u_y, u_x)
    else:
        transverse = np.linalg.norm(d - along * u)
    return np.array([transverse, along - 0.5 * length])


def observed_nodes(probes) -> np.ndarray:
    """Sorted unique global nodes observed by any of ``probes``."""
    return np.unique(np.concatenate([np.asarray(p.observed_nodes, dtype=np.int64)
                                     for p in probes]))


def probe_table(probes, nodes: np.ndarray, e: np.ndarray, e_ref: np.ndarray) -> np.ndarray:
    """Row k = probe k's values, padded with NaN to the widest probe; ``e``, ``e_ref`` are the
    node vectors (len(nodes), d + 1, d) of :func:`observed_nodes`."""
    width = max(len(p.columns) for p in probes)
    out = np.full((len(probes), width), np.nan)
    for k, p in enumerate(probes):
        rows = np.searchsorted(nodes, p.observed_nodes)
        out[k, : len(p.columns)] = p.value(e[rows], e_ref[rows])
    return out


# ------------------------------------------------------------------ element points
def _straight_point(family: str, xi, geom: dict) -> tuple:
    """Arguments of ``shape_gradients`` at isoparametric ξ of one element (module docstring);
    ``geom`` = the element's geometry keywords (scene.meshing.Mesh.geometry)."""
    xi = np.asarray(xi, dtype=float)
    if family == "beam3d":
        l, width, height = float(np.ravel(geom["lengths"])[0]), geom["width"], geom["height"]
        return (0.5 * (1 + xi[0]) * l, 0.5 * xi[1] * width, 0.5 * xi[2] * height, l)
    if family == "beam2d":
        l, height = float(np.ravel(geom["lengths"])[0]), geom["height"]
        return (0.5 * (1 + xi[0]) * l, 0.5 * xi[1] * height, l)
    if family == "plate":
        (a, b) = np.asarray(geom["sizes"]).reshape(-1, 2)[0]
        t = float(np.ravel(geom["thickness"])[0])
        return (0.5 * (1 + xi[0]) * a, 0.5 * (1 + xi[1]) * b, 0.5 * xi[2] * t, a, b)
    raise ValueError(f"element points are not defined on {family!r} bodies")


def element_point(body, element: int, xi) -> ElementPoint:
    """The :class:`ElementPoint` of body-local ``element`` at ξ (a :class:`~ancf_petsc.model.
    Body` with its scene mesh in ``body.mesh``)."""
    family = body.element
    if not 0 <= element < body.n_elements:
        raise ValueError(f"element index {element} out of range (the body has "
                         f"{body.n_elements} elements)")
    if len(xi) != family.DIM or np.any(np.abs(np.asarray(xi, float)) > 1.0):
        raise ValueError(f"xi must have {family.DIM} coordinates in [-1, 1] (got {list(xi)})")
    geom = body.mesh.geometry(slice(element, element + 1))
    grads = family.shape_gradients(*_straight_point(family.NAME, xi, geom))
    E0 = body.element_vectors([element])[0]
    J0 = E0.T @ grads
    return ElementPoint(int(element), tuple(float(v) for v in xi), grads,
                        grads @ np.linalg.inv(J0))


def make_probe(p: dict, body, vdim: int, node: int | None = None) -> Probe:
    """The model probe of a validated ``[[probes]]`` entry ``p`` on ``body`` (``node``: the
    body-local index of its ``node`` key, resolved by the scene layer). midpoint_deformation
    (paper Fig. 19) observes the body's first, middle (index elements / 2) and last node, with
    L the reference distance of the first and last node; an element point (``element``,
    ``xi``) observes the element's nodes."""
    q = p["quantity"]
    extra = {}
    if q == "gradient_norm":
        extra["gradient"] = GRADIENTS.index(p["gradient"]) + 1
    if q == "radial_displacement":
        extra.update(axis=p.get("axis"), center=p.get("center"))
    if q == "midpoint_deformation":
        first, mid, last = (body.global_node(i) for i in (0, body.n_elements // 2,
                                                          body.n_nodes - 1))
        a, b = body.mesh.node_vectors([0, body.n_nodes - 1])[:, 0, :vdim]
        return Probe(p["name"], mid, q, vdim, nodes=(first, mid, last),
                     length=float(np.linalg.norm(b - a)))
    if p.get("element") is not None:
        point = element_point(body, p["element"], p["xi"])
        nodes = tuple(int(n) for n in body.element_nodes([p["element"]])[0])
        return Probe(p["name"], nodes[0], q, vdim, nodes=nodes, point=point, **extra)
    return Probe(p["name"], body.global_node(node), q, vdim, **extra)
