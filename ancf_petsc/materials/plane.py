"""Planar assumptions of the 2D continuum (beam2d): parameters of an isotropic law in the plane.

The planar kernels evaluate the 3D laws on the plane-strain embedding diag(J, 1) (E33 = 0,
`kernels.elastic2d`, `kernels.viscous2d`). For a law of the form S = λ tr(E) I + 2μ E (Hooke,
and the Kelvin–Voigt / Navier–Stokes rates with [ξ, β] resp. [λ, μ]) plane *stress*, S33 = 0,
is the same law with the first coefficient condensed,

    λ̄ = 2λμ / (λ + 2μ)        (tr E = tr₂E + E33, E33 = −λ tr₂E / (λ + 2μ)),

exact at finite strain for St. Venant–Kirchhoff and at small strain for the rates. A zero
first coefficient stays zero (Navier–Stokes with λ = 0, the paper's eq. 13).
"""

from __future__ import annotations

import numpy as np

__all__ = ["PLANES", "plane_params"]

PLANES = ("stress", "strain")


def plane_params(params, plane: str) -> np.ndarray:
    """In-plane [λ, μ] from 3D [λ, μ]: "strain" as is, "stress" with λ̄ = 2λμ/(λ + 2μ)."""
    lam, mu = (float(v) for v in params)
    if plane == "strain":
        return np.array([lam, mu], dtype=np.float64)
    if plane == "stress":
        den = lam + 2.0 * mu
        return np.array([2.0 * lam * mu / den if den != 0.0 else 0.0, mu], dtype=np.float64)
    raise ValueError(f"plane must be 'stress' or 'strain', got {plane!r}")
