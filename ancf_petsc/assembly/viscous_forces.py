"""Internal damping forces Q_v(e, ė) of one element block (paper eqs. 12–14) and their
tangents ∂Q_v/∂e (non-symmetric) and ∂Q_v/∂ė (symmetric), for implicit integrators.

Kernels: :mod:`ancf_petsc.kernels.viscous3d` (3D) or ``viscous2d`` (planar). The term exists
only when the scene declares a damping law with a nonzero coefficient.
"""

from __future__ import annotations

import numpy as np
from petsc4py import PETSc

from .term import ElementTerm


class ViscousForces(ElementTerm):
    """Damping forces of the elements of body ``block`` with a ``damping_law`` (kernel code and
    parameters of `materials.laws.damping_law`)."""

    kind = "internal"
    needs_velocity = True
    force_event = PETSc.Log.Event("ANCF_QvForce")
    tangent_event = PETSc.Log.Event("ANCF_QvTangent")

    def __init__(self, name, block, G, wdet, damping_law: int, params, vdim: int, kernels):
        super().__init__(name, block, vdim)
        self.G, self.wdet = G, wdet
        self.damping_law, self.params = damping_law, np.asarray(params, dtype=float)
        self.kernels = kernels            # kernels.viscous3d or kernels.viscous2d (planar)

    def element_forces(self, t, e_nv, edot_nv, out):
        """Q_v(e, ė) per element."""
        self.kernels.viscous_forces(e_nv, edot_nv, self.block.conn_nv, self.G, self.wdet,
                                    self.damping_law, self.params, out)

    def add_element_tangents(self, t, e_nv, edot_nv, shift_v, K, el):
        """K += ∂Q_v/∂e + shift_v ∂Q_v/∂ė of the elements ``el``."""
        Ke, Kd = self.matrices(2, K.shape[0])
        self.kernels.viscous_tangents(e_nv, edot_nv, self.block.conn_nv[el], self.G[el],
                                      self.wdet[el], self.damping_law, self.params, Ke, Kd)
        K += Ke
        if shift_v != 0.0:
            K += shift_v * Kd
