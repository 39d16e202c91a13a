"""Scene files: the TOML schema, its validation and ``--set`` overrides.

Example::

    from ancf_petsc.scene import load_scene
    scene = load_scene("examples/cantilever_static.toml", ["bodies.beam.elements=20"])
    scene.data["bodies"]["beam"]["elements"]     # -> 20

The schema lives in the ``schema`` package (as data, one module per section), the checker in
``validate.py``; ``docs/scene.md`` is generated from the schema by
``python -m ancf_petsc.scene.docs``. The vocabulary of the schema (``spec``, ``kinds``,
``checks``, ``fields``, ``nodes``, ``errors``) imports nothing else of the package, so that the
joint modules (`ancf_petsc.constraints`) can declare their scene keys with it; the loader is
imported on first use of :func:`load_scene` and its companions.
"""

from .errors import SceneError

__all__ = ["Scene", "SceneError", "load_scene", "parse_scene", "apply_override",
           "resolve_node"]

_LAZY = {"Scene": ".load", "load_scene": ".load", "parse_scene": ".load",
         "apply_override": ".load", "resolve_node": ".nodes"}


def __getattr__(name):
    if name in _LAZY:
        import importlib

        value = getattr(importlib.import_module(_LAZY[name], __name__), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
