"""``[materials.<name>]``: constitutive law (one variant per law) and internal damping."""

from __future__ import annotations

from ..errors import SceneError
from ..checks import POSITIVE, Rule, at_least, between, one_of
from ..kinds import FLOAT, STRING
from ..spec import OPTIONAL, Field, Table, Variant

DAMPING_KEYS = {"none": (), "navier_stokes": ("viscosity",),
                "kelvin_voigt": ("gamma_v1", "gamma_v2")}
DAMPING_OPTIONAL = {"navier_stokes": ("bulk_viscosity",), "kelvin_voigt": ("kelvin_voigt_form",)}


def _damping_keys(table: dict, path: str) -> None:
    model = table["damping"]
    for key in DAMPING_KEYS[model]:
        if table[key] is None:
            raise SceneError(f"{path}.{key}", f"missing required key for damping = {model!r}")
    allowed = DAMPING_KEYS[model] + DAMPING_OPTIONAL.get(model, ())
    every = {k for m in DAMPING_KEYS for k in DAMPING_KEYS[m] + DAMPING_OPTIONAL.get(m, ())}
    for key in sorted(every - set(allowed)):
        if table[key] is not None:
            raise SceneError(f"{path}.{key}", f"not allowed for damping = {model!r}")
    if model == "kelvin_voigt" and table["law"] != "hooke":
        raise SceneError(f"{path}.damping", "kelvin_voigt needs the small-strain moduli of "
                                            "law = 'hooke'")


damping_keys = Rule("the keys of the chosen `damping` model are required, those of the "
                    "others rejected; kelvin_voigt needs law = 'hooke'", _damping_keys)

MATERIAL = Table(
    fields=(
        Field("law", STRING, "Constitutive law (selects the keys below)."),
        Field("density", FLOAT, "Mass density in the reference configuration.",
              unit="kg/m^3", check=POSITIVE),
        Field("damping", STRING, "Internal damping: 'none', 'navier_stokes' (objective "
              "viscous stress of paper eqs. 8, 9, 13: sigma_v = lambda tr(D) I + 2 mu D, "
              "D = J^-T eps_dot J^-1) or 'kelvin_voigt' (small-strain model of eq. 7).",
              default="none", check=one_of("none", "navier_stokes", "kelvin_voigt")),
        Field("viscosity", FLOAT, "navier_stokes: dynamic viscosity mu (mu = G gamma_v2 in "
              "small deformations, paper §3.2); 0 builds no damping term.", unit="Pa s",
              default=OPTIONAL, check=at_least(0)),
        Field("bulk_viscosity", FLOAT, "navier_stokes: second viscosity lambda of eq. 8 "
              "(default 0: eq. 13).", unit="Pa s", default=OPTIONAL),
        Field("gamma_v1", FLOAT, "kelvin_voigt: volumetric dissipation factor.", unit="s",
              default=OPTIONAL, check=at_least(0)),
        Field("gamma_v2", FLOAT, "kelvin_voigt: deviatoric dissipation factor.", unit="s",
              default=OPTIONAL, check=at_least(0)),
        Field("kelvin_voigt_form", STRING, "kelvin_voigt: 'paper' (eq. 7 as printed: "
              "xi = gamma_v1 lambda_Lame) or 'decoupled' (bulk viscosity gamma_v1 K).",
              default=OPTIONAL, check=one_of("paper", "decoupled")),
    ),
    rules=(damping_keys,),
    discriminator="law",
    variants={
        "hooke": Variant(
            "Continuum St. Venant-Kirchhoff (Hooke) law, S = lambda tr(E) I + 2 G E.",
            fields=(
                Field("young", FLOAT, "Young's modulus.", unit="Pa", check=POSITIVE),
                Field("poisson", FLOAT, "Poisson's ratio.", default=0.0,
                      check=between(-1, 0.5, lo_open=True, hi_open=True)),
            )),
        "neo_hookean": Variant(
            "Incompressible neo-Hookean law with the volumetric penalty k (J - 1)^2 / 2 "
            "(paper eq. 16); on beam2d in plane strain.",
            fields=(
                Field("phi", FLOAT, "Material constant phi (small-strain shear modulus).",
                      unit="Pa", check=POSITIVE),
                Field("k", FLOAT, "Incompressibility (penalty) constant.", unit="Pa",
                      check=POSITIVE),
                Field("form", STRING, "'isochoric' (decoupled, stress-free at the reference; "
                      "the default) or 'paper' (eq. 16 as printed: S = phi I at C = I, the "
                      "body first contracts by about phi / k).", default="isochoric",
                      check=one_of("isochoric", "paper")),
            )),
        "mooney_rivlin": Variant(
            "Incompressible Mooney-Rivlin law with the volumetric penalty (paper eq. 16); "
            "on beam2d in plane strain.",
            fields=(
                Field("mu10", FLOAT, "Material constant mu10.", unit="Pa", check=at_least(0)),
                Field("mu01", FLOAT, "Material constant mu01.", unit="Pa", check=at_least(0)),
                Field("k", FLOAT, "Incompressibility (penalty) constant.", unit="Pa",
                      check=POSITIVE),
                Field("form", STRING, "'isochoric' (default) or 'paper' (eq. 16 as printed: "
                      "S = 2 (mu10 + 2 mu01) I at C = I).", default="isochoric",
                      check=one_of("isochoric", "paper")),
            )),
    },
)
