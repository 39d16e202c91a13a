"""``[materials.<name>]``: constitutive law (one variant per law) and internal damping, both
generated from the law table :mod:`ancf_petsc.materials.laws` (a law registered there is a
scene key here, with its documentation)."""

from __future__ import annotations

from ...materials.laws import DAMPING, LAWS, STRETCH_RANGE_DOC, Param
from ..checks import POSITIVE, Check, Rule, at_least, between, greater, one_of
from ..errors import SceneError
from ..kinds import FLOAT, INTERVAL, STRING
from ..spec import OPTIONAL, REQUIRED, Field, Table, Variant

DAMPING_KEYS = {d.name: tuple(p.key for p in d.params) for d in DAMPING.values()}
DAMPING_OPTIONAL = {d.name: tuple(p.key for p in d.optional) for d in DAMPING.values()
                    if d.optional}


def _check(p: Param) -> Check | None:
    """The scene check of a law parameter's bounds or choices."""
    if p.choices:
        return one_of(*p.choices)
    if p.lo is not None and p.hi is not None:
        return between(p.lo, p.hi, lo_open=p.lo_open, hi_open=p.hi_open)
    if p.lo is not None:
        return greater(p.lo) if p.lo_open else at_least(p.lo)
    return None


def _field(p: Param, *, optional: bool = False, prefix: str = "") -> Field:
    default = OPTIONAL if optional else (REQUIRED if p.default is None else p.default)
    return Field(p.key, STRING if p.choices else FLOAT, prefix + p.doc, unit=p.unit,
                 default=default, check=_check(p))


def _damping_keys(table: dict, path: str) -> None:
    name = table["damping"]
    for key in DAMPING_KEYS[name]:
        if table[key] is None:
            raise SceneError(f"{path}.{key}", f"missing required key for damping = {name!r}")
    allowed = DAMPING_KEYS[name] + DAMPING_OPTIONAL.get(name, ())
    every = {k for m in DAMPING_KEYS for k in DAMPING_KEYS[m] + DAMPING_OPTIONAL.get(m, ())}
    for key in sorted(every - set(allowed)):
        if table[key] is not None:
            raise SceneError(f"{path}.{key}", f"not allowed for damping = {name!r}")
    law = DAMPING[name].needs_law
    if law is not None and table["law"] != law:
        raise SceneError(f"{path}.damping", f"{name} needs the small-strain moduli of "
                                            f"law = {law!r}")


damping_keys = Rule("the keys of the chosen `damping` model are required, those of the "
                    "others rejected; " + "; ".join(f"{d.name} needs law = {d.needs_law!r}"
                                                    for d in DAMPING.values() if d.needs_law),
                    _damping_keys)


STRETCH_RANGE = Check("[lo, hi] with 0 <= lo < 1 < hi",
                      lambda v: 0.0 <= v[0] < 1.0 < v[1])


def _law_variant(law) -> Variant:
    fields = tuple(_field(p) for p in law.params)
    fields += (Field("stretch_range", INTERVAL, STRETCH_RANGE_DOC,
                     default=[float(x) for x in law.stretch_range], check=STRETCH_RANGE),)
    if law.form_names:
        fields += (Field("form", STRING, law.form_doc, default=law.default_form,
                         check=one_of(*law.form_names)),)
    return Variant(law.doc, fields=fields)


_DAMPING_DOC = [d.doc for d in DAMPING.values()]

MATERIAL = Table(
    fields=(
        Field("law", STRING, "Constitutive law (selects the keys below)."),
        Field("density", FLOAT, "Mass density in the reference configuration.",
              unit="kg/m^3", check=POSITIVE),
        Field("damping", STRING, "Internal damping: " + ", ".join(_DAMPING_DOC[:-1]) + " or "
              + _DAMPING_DOC[-1] + ".", default="none", check=one_of(*DAMPING)),
    ) + tuple(_field(p, optional=True, prefix=f"{d.name}: ")
              for d in DAMPING.values() for p in d.params + d.optional),
    rules=(damping_keys,),
    discriminator="law",
    variants={name: _law_variant(law) for name, law in LAWS.items()},
)
