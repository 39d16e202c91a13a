"""Time integrators and the static solver behind one interface (:class:`base.Integrator`).

:data:`METHODS` registers every scene ``integrator.method`` with the module and class that
implement it (imported on first use).
"""

from importlib import import_module

from .base import IntegrationError, Integrator, RunStats

METHODS = {
    "static": ("static", "StaticSolver"),
    "kinematic": ("kinematic", "Kinematic"),
    "tlismni_hht": ("tlismni_hht", "TLISMNIHHT"),
    "tlismni_adams": ("tlismni_adams", "TLISMNIAdams"),
    "explicit_adams": ("explicit_adams", "ExplicitAdams"),
    "ts_alpha": ("ts_alpha", "TSAlpha"),
}
"""Scene method name -> (module in this package, class)."""


def integrator_class(method: str):
    """The integrator class registered for a scene's ``integrator.method``."""
    try:
        module, name = METHODS[method]
    except KeyError:
        raise ValueError(f"unknown integrator method {method!r} (one of "
                         f"{', '.join(METHODS)})") from None
    return getattr(import_module(f".{module}", __name__), name)


def make_integrator(model, settings, prefix: str = "ancf_") -> Integrator:
    """The integrator of ``settings['method']`` (a table or typed settings) for ``model``."""
    method = settings.method if hasattr(settings, "method") else settings["method"]
    return integrator_class(method)(model, settings, prefix)


__all__ = ["IntegrationError", "Integrator", "RunStats", "METHODS", "integrator_class",
           "make_integrator"]
