"""The law table: every material law and damping law once, for the scene schema and its
documentation, the builder, and the kernels of both dimensions (DESIGN §2, §3).

An elastic law (:class:`Law`) is registered by one row: its scene name and description, its
parameters (scene keys, units, bounds), the kernel parameter array built from a validated
material, and its forms (``paper`` / ``isochoric`` where eq. 16 allows both), each with the
pointwise function

    point(params, C, detJ) -> (W, S, a)

of the right Cauchy–Green tensor C = JᵀJ (Voigt 6-tuple, `invariants`) and J = det J: the strain
energy W per unit reference volume, the second Piola–Kirchhoff stress S = 2 ∂W/∂C (Voigt
6-tuple) and the coefficients a = (a₁, …, a₆) of the material tangent ℂ = ∂S/∂E in the basis of
`invariants.fill_tangent`, with the indices of the coefficients that can be nonzero (the
tangent kernel skips the others). The kernel code of a (law, form) pair is its position in
:data:`FORMS`, the same in 2D and 3D: the planar kernels evaluate the 3D law on the
plane-strain embedding diag(J, 1), and plane stress is a parameter condensation
(`plane.plane_params`) for the laws that allow it (Hooke).

A damping law (:class:`Damping`) is a row with its keys and kernel code (`kernels.viscous3d`,
`kernels.viscous2d`).

Adding an elastic law: write its module (pointwise functions, parameter checks) and add one
row to :data:`LAWS`; the schema, the documentation (``python -m ancf_petsc.scene.docs``), the
builder and the kernels take it from here.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from . import hooke, kelvin_voigt, mooney_rivlin, navier_stokes, neo_hookean, yeoh
from .plane import plane_params

__all__ = ["Param", "Form", "Law", "Damping", "LAWS", "FORMS", "DAMPING", "HOOKE", "code",
           "kernel_law", "damping_law", "tangent_level", "STRETCH_RANGE_DOC"]

STRETCH_RANGE_DOC = (
    "Principal stretches [lo, hi] within which the law is meaningful; a state outside them "
    "(at a quadrature point) rejects the step and, if it persists, stops the run naming the "
    "element (det J > 0 is always required). Default: hooke [1/sqrt(3), sqrt(3)] = "
    "[0.5774, 1.732] (St. Venant-Kirchhoff loses stability in compression at its uniaxial "
    "limit point lambda = 1/sqrt(3) and is a small-strain law: Green strain <= 1), the "
    "hyperelastic laws [0, inf] (no bound besides det J > 0).")


@dataclass(frozen=True)
class Param:
    """A scene key of a law: a float in [lo, hi] (bounds optional, open or closed), or a
    string among ``choices``; ``default`` None means required."""

    key: str
    doc: str
    unit: str | None = None
    lo: float | None = None
    lo_open: bool = False
    hi: float | None = None
    hi_open: bool = False
    default: object = None
    choices: tuple[str, ...] = ()


@dataclass(frozen=True)
class Form:
    """One form of a law: its name (``""`` for a law with one form), the pointwise function
    ``point(params, C, detJ) -> (W, S, a)`` and the 1-based indices k of the tangent
    coefficients a_k that can be nonzero."""

    name: str
    point: object
    tangent: tuple[int, ...]


@dataclass(frozen=True)
class Law:
    """An elastic law: scene name, description, parameters, kernel parameters from a validated
    material table, and its forms (the first is the default when there are several)."""

    name: str
    doc: str
    params: tuple[Param, ...]
    kernel_params: Callable[[dict], np.ndarray]
    forms: tuple[Form, ...]
    form_doc: str = ""
    default_form: str = ""
    plane_stress: bool = False
    stretch_range: tuple[float, float] = (0.0, float("inf"))
    """Default range of the principal stretches in which the law is meaningful: a state
    outside it stops the run (`kernels.inversion`; det J > 0 is always required)."""

    @property
    def form_names(self) -> tuple[str, ...]:
        """The scene's ``form`` choices, the default first (empty for a law of one form)."""
        names = tuple(f.name for f in self.forms if f.name)
        return tuple(sorted(names, key=lambda n: n != self.default_form))


@dataclass(frozen=True)
class Damping:
    """A damping law: scene name and summary, required and optional keys, kernel code (None:
    no term) and parameters (None when the coefficients vanish: nothing is computed)."""

    name: str
    doc: str
    code: int | None = None
    params: tuple[Param, ...] = ()
    optional: tuple[Param, ...] = ()
    kernel_params: Callable[[dict], np.ndarray | None] = lambda mat: None
    needs_law: str | None = None


_FORM_DOC = ("'isochoric' (decoupled, stress-free at the reference; the default) or 'paper' "
             "(eq. 16 as printed: S = {s} at C = I{extra}).")
_PENALTY = Param("k", "Incompressibility (penalty) constant.", unit="Pa", lo=0.0, lo_open=True)

LAWS: dict[str, Law] = {law.name: law for law in (
    Law("hooke", "Continuum St. Venant-Kirchhoff (Hooke) law, S = lambda tr(E) I + 2 G E.",
        (Param("young", "Young's modulus.", unit="Pa", lo=0.0, lo_open=True),
         Param("poisson", "Poisson's ratio.", lo=-1.0, lo_open=True, hi=0.5, hi_open=True,
               default=0.0)),
        lambda m: np.array(hooke.lame(m["young"], m["poisson"])),
        (Form("", hooke.point, (1, 2)),), plane_stress=True,
        stretch_range=(1.0 / np.sqrt(3.0), np.sqrt(3.0))),
    Law("neo_hookean", "Incompressible neo-Hookean law with the volumetric penalty "
        "k (J - 1)^2 / 2 (paper eq. 16); on beam2d in plane strain.",
        (Param("phi", "Material constant phi (small-strain shear modulus).", unit="Pa",
               lo=0.0, lo_open=True), _PENALTY),
        lambda m: neo_hookean.params(m["phi"], m["k"]),
        (Form("paper", neo_hookean.point_paper, (3, 4)),
         Form("isochoric", neo_hookean.point_isochoric, (3, 4, 5))),
        form_doc=_FORM_DOC.format(s="phi I", extra=", the body first contracts by about "
                                                      "phi / k"),
        default_form="isochoric"),
    Law("mooney_rivlin", "Incompressible Mooney-Rivlin law with the volumetric penalty "
        "(paper eq. 16); on beam2d in plane strain.",
        (Param("mu10", "Material constant mu10.", unit="Pa", lo=0.0),
         Param("mu01", "Material constant mu01.", unit="Pa", lo=0.0), _PENALTY),
        lambda m: mooney_rivlin.params(m["mu10"], m["mu01"], m["k"]),
        (Form("paper", mooney_rivlin.point_paper, (1, 2, 3, 4)),
         Form("isochoric", mooney_rivlin.point_isochoric, (1, 2, 3, 4, 5, 6))),
        form_doc="'isochoric' (default) or 'paper' (eq. 16 as printed: S = 2 (mu10 + 2 mu01) I "
                 "at C = I).",
        default_form="isochoric"),
    Law("yeoh", "Yeoh law, sum_{i=1..3} c_i0 (I1 - 3)^i, with the volumetric penalty "
        "k (J - 1)^2 / 2 (small-strain shear modulus 2 c10; c20 = c30 = 0: neo-Hookean with "
        "phi = 2 c10); on beam2d in plane strain.",
        (Param("c10", "Material constant c10.", unit="Pa", lo=0.0, lo_open=True),
         Param("c20", "Material constant c20.", unit="Pa", default=0.0),
         Param("c30", "Material constant c30.", unit="Pa", default=0.0), _PENALTY),
        lambda m: yeoh.params(m["c10"], m["c20"], m["c30"], m["k"]),
        (Form("paper", yeoh.point_paper, (1, 3, 4)),
         Form("isochoric", yeoh.point_isochoric, (1, 3, 4, 5))),
        form_doc=_FORM_DOC.format(s="2 c10 I", extra=""), default_form="isochoric"),
)}
"""Elastic laws by scene name, in kernel-code order."""

FORMS: tuple[tuple[Law, Form], ...] = tuple((law, f) for law in LAWS.values() for f in law.forms)
"""(law, form) by kernel code."""

_CODES = {(law.name, f.name): i for i, (law, f) in enumerate(FORMS)}


def code(name: str, form: str = "") -> int:
    """Kernel code of law ``name`` in ``form`` (``""`` for a law of one form)."""
    try:
        return _CODES[(name, form)]
    except KeyError:
        raise ValueError(f"no material law {name!r} with form {form!r}") from None


HOOKE = code("hooke")
"""Kernel code of St. Venant–Kirchhoff (closed-form tangent kernels)."""


def tangent_level(c: int) -> int:
    """Which terms of the closed-form tangent law code ``c`` needs (nested levels): 0 the
    C⁻¹ terms only (a₃, a₄); 1 also I⊗I and I⊗C⁻¹ (a₁, a₅); 2 also 𝕀 (a₂); 3 also C⊗C⁻¹ (a₆)."""
    k = set(FORMS[c][1].tangent)
    if 6 in k:
        return 3
    if 2 in k:
        return 2
    return 1 if k & {1, 5} else 0


def kernel_law(mat: dict, plane: str | None = None) -> tuple[int, np.ndarray]:
    """(kernel code, params) of a validated material; ``plane`` ("stress" / "strain") on
    planar elements. Plane stress only for the laws that allow it (validation says so first)."""
    law = LAWS[mat["law"]]
    params = np.asarray(law.kernel_params(mat), dtype=np.float64)
    c = code(law.name, (mat.get("form") or law.default_form) if law.form_names else "")
    if plane is not None:
        if plane == "stress" and not law.plane_stress:
            raise ValueError(f"law {law.name!r} on planar elements is plane strain")
        params = plane_params(params, plane) if law.plane_stress else params
    return c, params


def _navier_stokes(m: dict):
    mu, lam = m["viscosity"], m["bulk_viscosity"] or 0.0
    return None if mu == 0.0 and lam == 0.0 else navier_stokes.navier_stokes_params(mu, lam)


def _kelvin_voigt(m: dict):
    if m["gamma_v1"] == 0.0 and m["gamma_v2"] == 0.0:
        return None
    return kelvin_voigt.kelvin_voigt_params(m["young"], m["poisson"], m["gamma_v1"],
                                            m["gamma_v2"], m["kelvin_voigt_form"] or "paper")


DAMPING: dict[str, Damping] = {d.name: d for d in (
    Damping("none", "'none'"),
    Damping("navier_stokes", "'navier_stokes' (objective viscous stress of paper eqs. 8, 9, 13: "
            "sigma_v = lambda tr(D) I + 2 mu D, D = J^-T eps_dot J^-1)", code=0,
            params=(Param("viscosity", "dynamic viscosity mu (mu = G gamma_v2 in small "
                          "deformations, paper §3.2); 0 builds no damping term.", unit="Pa s",
                          lo=0.0),),
            optional=(Param("bulk_viscosity", "second viscosity lambda of eq. 8 (default 0: "
                            "eq. 13).", unit="Pa s"),),
            kernel_params=_navier_stokes),
    Damping("kelvin_voigt", "'kelvin_voigt' (small-strain model of eq. 7)", code=1,
            params=(Param("gamma_v1", "volumetric dissipation factor.", unit="s", lo=0.0),
                    Param("gamma_v2", "deviatoric dissipation factor.", unit="s", lo=0.0)),
            optional=(Param("kelvin_voigt_form", "'paper' (eq. 7 as printed: xi = gamma_v1 "
                            "lambda_Lame) or 'decoupled' (bulk viscosity gamma_v1 K).",
                            choices=("paper", "decoupled")),),
            kernel_params=_kelvin_voigt, needs_law="hooke"),
)}
"""Damping laws by scene name; ``code`` is the viscous kernels' law code."""


def damping_law(mat: dict, plane: str | None = None) -> tuple[int, np.ndarray] | None:
    """(kernel code, params) of a validated material's damping, or None when nothing is to be
    computed (no damping, or zero coefficients); ``plane`` on planar elements."""
    d = DAMPING[mat["damping"]]
    params = d.kernel_params(mat)
    if d.code is None or params is None:
        return None
    params = np.asarray(params, dtype=np.float64)
    return d.code, (params if plane is None else plane_params(params, plane))
