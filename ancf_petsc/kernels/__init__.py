"""Numba kernels of the constitutive laws over quadrature points (DESIGN §2, §3): pure functions
on flat arrays (node vectors, connectivity, reference gradients G and weights wdet of an element
family, a law code and its parameters) that return element vectors and matrices.

    elastic3d, elastic3d_tangents   internal forces Q_int, strain energy and tangents, 3D
    elastic2d                       the same for planar elements (plane-strain embedding)
    viscous3d, viscous2d            damping forces Q_v(e, ė) and their two tangents
    dispatch                        the one law dispatch (from `materials.laws`)
    points                          gathers, J, Green–Lagrange strain at a point

The element families (`ancf_petsc.elements`) provide G and wdet; the laws and their codes
live in `ancf_petsc.materials.laws`. :data:`ELASTIC` and :data:`VISCOUS` pair each spatial
dimension with its kernel module.
"""

from . import elastic2d, elastic3d, viscous2d, viscous3d

ELASTIC = {2: elastic2d, 3: elastic3d}
"""Elastic kernel module per spatial dimension of the element family."""

VISCOUS = {2: viscous2d, 3: viscous3d}
"""Damping kernel module per spatial dimension of the element family."""

__all__ = ["ELASTIC", "VISCOUS", "elastic2d", "elastic3d", "viscous2d", "viscous3d"]
