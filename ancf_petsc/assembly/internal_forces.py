"""Internal (elastic) forces Q_int of one element block and their tangent ∂Q_int/∂e.

The element work is done by the numba kernels of :mod:`ancf_petsc.kernels.elastic3d`
(or ``elastic2d`` for planar elements) on the rank-local coordinates; the term
(:class:`~.term.ElementTerm`) moves element vectors and matrices into the PETSc local form
and the COO value array (paper eqs. 12, 15; DESIGN §3).
"""

from __future__ import annotations

import numpy as np
from petsc4py import PETSc

from ..kernels import elastic3d, inversion
from .term import ElementTerm


class InternalForces(ElementTerm):
    """Elastic internal forces of the elements of body ``block`` with a material ``law``
    (kernel code and parameters of `materials.laws.kernel_law`)."""

    kind = "internal"
    symmetric_tangent = True                 # the Hessian of the strain energy (every law)
    force_event = PETSc.Log.Event("ANCF_QintForce")
    tangent_event = PETSc.Log.Event("ANCF_QintTangent")

    def __init__(self, name, block, G, wdet, law: int, params, vdim: int, kernels=elastic3d,
                 elements=None, stretch_range=(0.0, np.inf)):
        super().__init__(name, block, vdim)
        self.stretch_range = (float(stretch_range[0]), float(stretch_range[1]))
        # body element id of each local element (the rank's elements of the partition)
        self.elements = np.arange(len(block)) if elements is None else np.asarray(elements)
        self.kernels = kernels            # kernels.elastic3d or kernels.elastic2d (planar)
        self.G, self.wdet = G, wdet
        self.law, self.params = law, np.asarray(params, dtype=float)

    def element_forces(self, t, e_nv, edot_nv, out):
        """Q_int per element."""
        self.kernels.internal_forces(e_nv, self.block.conn_nv, self.G, self.wdet, self.law,
                                     self.params, out)

    def extremes(self, e_loc):
        """Over this rank's quadrature points: ((smallest det J, element), (smallest principal
        stretch, element), (largest, element)), element indices in the body; the stretches
        over the points that can lie outside the law's ``stretch_range``
        (:mod:`ancf_petsc.kernels.inversion`)."""
        found = inversion.extremes(e_loc.reshape(-1, self.vdim), self.block.conn_nv, self.G,
                                   self.stretch_range)
        return tuple((v, int(self.elements[el]) if el >= 0 else -1) for v, el in found)

    def add_element_tangents(self, t, e_nv, edot_nv, shift_v, K, el):
        """K += ∂Q_int/∂e of the elements ``el`` (no rate dependence)."""
        (Ke,) = self.matrices(1, K.shape[0])
        self.kernels.internal_tangents(e_nv, self.block.conn_nv[el], self.G[el], self.wdet[el],
                                       self.law, self.params, Ke)
        K += Ke

    def set_element_tangents(self, t, e_nv, edot_nv, shift_v, K, el):
        """K = ∂Q_int/∂e of the elements ``el``, written by the kernel straight into K."""
        self.kernels.internal_tangents(e_nv, self.block.conn_nv[el], self.G[el], self.wdet[el],
                                       self.law, self.params, K)
        return True

    def strain_energy(self, e_loc) -> float:
        """U = Σ_el Σ_q wdet W(J) of this rank's elements (the law table's energy density,
        kernel ``elastic_energy``); Q_int = ∂U/∂e."""
        if len(self.block) == 0:
            return 0.0
        return self.kernels.elastic_energy(e_loc.reshape(-1, self.vdim), self.block.conn_nv,
                                           self.G, self.wdet, self.law, self.params)
