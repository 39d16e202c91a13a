"""The joint registry: every scene joint type once (DESIGN §5).

A row names the scene ``type``, the joint type of its module (scene keys, sides, checks and
the builder of its constraint objects, `joint.JointType`) and whether its equations have the
closed-form Hessian that ts_alpha's Newton tangent needs (`Constraint.hessians`); the scene
schema, the validator (a ts_alpha scene with a joint without one is rejected) and the builder
take everything from here. Adding a joint: its module (equations and joint type) and one row.
"""

from __future__ import annotations

from dataclasses import dataclass

from . import attachment, crank, distance, pin, prescribed, revolute, slider, spherical
from .joint import JointType

__all__ = ["Joint", "JOINTS"]


@dataclass(frozen=True)
class Joint:
    """One registry row: scene type name, joint type, closed-form Hessian available."""

    name: str
    type: JointType
    has_hessian: bool


JOINTS: dict[str, Joint] = {j.name: j for j in (
    Joint("pin", pin.PIN, has_hessian=True),
    Joint("revolute", revolute.REVOLUTE, has_hessian=True),
    Joint("spherical", spherical.SPHERICAL, has_hessian=True),
    Joint("crank", crank.CRANK, has_hessian=True),
    Joint("slider", slider.SLIDER, has_hessian=True),
    Joint("prismatic", slider.PRISMATIC, has_hessian=True),
    Joint("prescribed", prescribed.PRESCRIBED, has_hessian=True),
    Joint("attachment", attachment.ATTACHMENT, has_hessian=True),
    Joint("distance", distance.DISTANCE, has_hessian=True),
)}
"""Scene joint types by ``type``, in documentation order."""
