"""Prescribed motion of node coordinates (rheonomic constraint, §8.2 moving base).

    C_k = q_node[c_k] − x_k(t) = 0,   x(t) = x₀ + v t + A sin(ω t + φ)

so C_q = rows of I, C_t = −ẋ(t) = −(v + A ω cos(ω t + φ)) and
Q_c = ẍ(t) = −A ω² sin(ω t + φ) (eq. 17). The §8.2 base X = X₀ sin ωt (X₀ = −0.02 m,
ω = 2π rad/s) is offset = initial X, amplitude = −0.02, omega = 2π. Parameters broadcast over
the listed components (local indices, layout [r, r_x, r_y, (r_z)]).
"""

import numpy as np

from ..scene.checks import Each
from ..scene.errors import SceneError
from ..scene.fields import body_field
from ..scene.kinds import FLOAT, NODE, STRINGS
from ..scene.nodes import coordinate_offsets, node_coordinate
from ..scene.spec import OPTIONAL, Field, Variant
from .base import AffineConstraint
from .joint import JointType

__all__ = ["PrescribedMotion", "PRESCRIBED"]


class PrescribedMotion(AffineConstraint):
    """q_node[c] = offset + velocity·t + amplitude·sin(omega·t + phase), per component c."""

    name = "prescribed"

    def __init__(self, node, components, dim, offset=0.0, amplitude=0.0, omega=0.0, phase=0.0,
                 velocity=0.0, dofs_per_node=None):
        super().__init__((node,), dim, dofs_per_node)
        comp = np.atleast_1d(np.asarray(components, dtype=np.int64))
        if comp.size == 0 or np.any(comp < 0) or np.any(comp >= self.dofs_per_node):
            raise ValueError(f"prescribed: components must lie in [0, {self.dofs_per_node})")
        self.components = comp
        self.n_eq = comp.size
        b = lambda v: np.broadcast_to(np.asarray(v, dtype=np.float64), comp.shape).copy()
        self.offset, self.amplitude, self.omega = b(offset), b(amplitude), b(omega)
        self.phase, self.velocity = b(phase), b(velocity)
        self.B = np.eye(self.dofs_per_node)[comp]

    def trajectory(self, t):
        """(x, ẋ, ẍ) at time t."""
        arg = self.omega * t + self.phase
        s, c = np.sin(arg), np.cos(arg)
        a, w = self.amplitude, self.omega
        return (self.offset + self.velocity * t + a * s, self.velocity + a * w * c, -a * w * w * s)

    def g_of(self, t):
        return self.trajectory(t)


# ------------------------------------------------------------------ scene joint "prescribed"

def _check(c, path, dim, bodies):
    try:
        coordinate_offsets(c["coordinates"], dim, dim + 1)
    except SceneError as err:
        raise SceneError(f"{path}.coordinates", err.problem) from None


def _build(c, sites):
    d = sites.dim
    g = sites.node(c)
    comps = np.asarray(coordinate_offsets(c["coordinates"], d, d + 1), int)
    offset = (sites.coordinates(g)[comps] - c["amplitude"] * np.sin(c["phase"])
              if c["offset"] is None else c["offset"])
    return [PrescribedMotion(g, comps, d, offset=offset, amplitude=c["amplitude"],
                             omega=c["omega"], phase=c["phase"], velocity=c["velocity"],
                             dofs_per_node=sites.dofs_per_node)]


PRESCRIBED = JointType(Variant(
    "Prescribed motion of node coordinates (rheonomic): q = offset + velocity t + "
    "amplitude sin(omega t + phase) for each listed coordinate.",
    fields=(body_field("holding the node"),
            Field("node", NODE, "The driven node (rigid body: 0).", node_of="body"),
            Field("coordinates", STRINGS, "Driven coordinates: node vectors or single "
                  "components, e.g. ['r.x'] (as for clamps).",
                  check=Each(node_coordinate)),
            Field("offset", FLOAT, "Offset x0 (default: each coordinate's initial "
                  "value minus amplitude sin(phase), so the motion starts from the "
                  "initial configuration).", default=OPTIONAL),
            Field("velocity", FLOAT, "Constant rate.", default=0.0),
            Field("amplitude", FLOAT, "Amplitude of the harmonic part.", default=0.0),
            Field("omega", FLOAT, "Circular frequency.", unit="rad/s", default=0.0),
            Field("phase", FLOAT, "Phase.", unit="rad", default=0.0))),
    _build, sites=(), check=_check)
