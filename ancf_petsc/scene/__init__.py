"""Scene files: the TOML schema, its validation and ``--set`` overrides.

Example::

    from ancf_petsc.scene import load_scene
    scene = load_scene("examples/cantilever_static.toml", ["bodies.beam.elements=20"])
    scene.data["bodies"]["beam"]["elements"]     # -> 20

The schema lives in the ``schema`` package (as data, one module per section), the checker in ``validate.py``;
``docs/scene.md`` is generated from the schema by ``python -m ancf_petsc.scene.docs``.
"""

from .errors import SceneError
from .load import Scene, apply_override, load_scene, parse_scene
from .nodes import resolve_node

__all__ = ["Scene", "SceneError", "load_scene", "parse_scene", "apply_override",
           "resolve_node"]
