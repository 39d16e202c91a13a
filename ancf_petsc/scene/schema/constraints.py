"""``[[constraints]]``: clamps (eliminated from the unknowns) and the joints of the joint
registry (`ancf_petsc.constraints.registry.JOINTS`: constraint equations; each joint's keys
live in its own module)."""

from __future__ import annotations

from ...constraints.registry import JOINTS
from ..checks import Each
from ..fields import body_field, node_field
from ..kinds import STRING, STRINGS
from ..nodes import node_coordinate
from ..spec import Field, Table, Variant

JOINT_TYPES = tuple(JOINTS)
"""Constraint types solved through the constraint equations (not eliminated like clamps);
they need a constraint-aware integrator (CONSTRAINED_METHODS)."""

CLAMP = Variant(
    "Coordinates of one node fixed at their reference values (eliminated from the "
    "unknowns): by default all of them.",
    fields=(body_field("holding the node"), node_field("to clamp", sets=True),
            Field("coordinates", STRINGS, "What to fix: 'all', or node vectors, each "
                  "whole ('r', 'r_x', 'r_y', 'r_z') or one component ('r_y.z'); e.g. "
                  "['r', 'r_x.y', 'r_x.z', 'r_y.z'] holds the end and its rotations "
                  "but lets the end section strain.",
                  default=["all"], check=Each(node_coordinate))))

CONSTRAINT = Table(
    fields=(Field("type", STRING, "Constraint type (selects the keys below)."),),
    discriminator="type",
    variants={"clamp": CLAMP, **{name: j.type.schema for name, j in JOINTS.items()}},
)
