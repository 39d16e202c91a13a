"""Follower pressure on a plate face (paper §8.3; DESIGN §3) as a model term.

The force on the current face is p (r_,u × r_,v) du dv, from the pressurized side: inflating
the inner face (z = −t/2) pushes along +r_z (sign +1), pressure on the outer face along −r_z.
It depends on the configuration, so Newton needs its (non-symmetric) tangent ∂Q_p/∂e.
"""

from __future__ import annotations

from ..assembly.term import ElementTerm
from . import pressure
from .ramps import load_factor

SIGN = {"inner": 1.0, "outer": -1.0}


class FollowerPressure(ElementTerm):
    """External follower pressure f(t) p on a face of every element of a plate block."""

    kind = "external"
    needs_time = True

    def __init__(self, name, block, sizes, thickness, face, p, ramp="constant", t0=None,
                 rule=(5, 5)):
        super().__init__(name, block, 3)
        self.p, self.face_sign = float(p), SIGN[face]
        self.ramp, self.t0 = ramp, t0
        self.S, self.dSu, self.dSv, self.w = pressure.face_data(sizes, thickness, face, rule)

    def element_forces(self, t, e_nv, edot_nv, out):
        """Q_p(e) at the pressure f(t) p."""
        pressure.pressure_forces(e_nv, self.block.conn_nv, self.S, self.dSu, self.dSv, self.w,
                                 self.p * load_factor(self.ramp, t, self.t0), self.face_sign, out)

    def add_element_tangents(self, t, e_nv, edot_nv, shift_v, K, el):
        """K −= f(t) ∂Q_p/∂e of the elements ``el`` (an external force: R −= Q_p): ∂Q_p/∂e is
        linear in p, so the kernel adds the tangent of −f(t) p into K (no scratch matrices)."""
        pressure.pressure_tangents(e_nv, self.block.conn_nv[el], self.S, self.dSu, self.dSv, self.w,
                                   -self.p * load_factor(self.ramp, t, self.t0), self.face_sign,
                                   K, True)

    def set_element_tangents(self, t, e_nv, edot_nv, shift_v, K, el):
        """K = −f(t) ∂Q_p/∂e of the elements ``el``, written by the kernel straight into K."""
        pressure.pressure_tangents(e_nv, self.block.conn_nv[el], self.S, self.dSu, self.dSv, self.w,
                                   -self.p * load_factor(self.ramp, t, self.t0), self.face_sign, K)
        return True
