"""Typed integrator settings: the scene's ``[integrator]`` table as a frozen dataclass.

The keys, their kinds, checks and defaults are declared once, in the schema
(:data:`ancf_petsc.scene.schema.INTEGRATOR`: the common fields plus the fields of the
method's variant). :func:`method_settings` validates a table against it (filling the
schema's defaults, so an integrator never restates one) and returns an instance of the
method's settings class, e.g. ``TsAlphaSettings(method='ts_alpha', t_end=..., dt=..., ...)``
with attribute access (``s.tol``). Unknown keys and out-of-range values raise
:class:`~ancf_petsc.scene.errors.SceneError` naming the key, as in a scene file.
"""

from __future__ import annotations

import dataclasses
import functools

from ..scene.schema import INTEGRATOR
from ..scene.validate import validate_table

__all__ = ["method_settings", "settings_class", "Settings"]


class Settings:
    """Base of the generated per-method settings classes."""

    def as_dict(self) -> dict:
        return dataclasses.asdict(self)

    def replace(self, **changes) -> "Settings":
        """A copy with some keys changed (validated again)."""
        return method_settings({**self.as_dict(), **changes})


@functools.cache
def settings_class(method: str) -> type:
    """The frozen dataclass of ``method``'s keys (common + variant fields, schema order)."""
    variant = INTEGRATOR.variants[method]
    names = [f.key for f in INTEGRATOR.fields + variant.fields]
    camel = "".join(part.title() for part in method.split("_"))
    return dataclasses.make_dataclass(f"{camel}Settings", names, bases=(Settings,), frozen=True)


def method_settings(table) -> Settings:
    """Validated, typed settings of an ``[integrator]`` table (a dict or Settings)."""
    if isinstance(table, Settings):
        return table
    # a validated table holds None for an optional key that was not given: leave it out
    data = validate_table(INTEGRATOR, {k: v for k, v in dict(table).items() if v is not None},
                          "integrator")
    return settings_class(data["method"])(**data)
