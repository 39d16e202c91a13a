"""``[[constraints]]``: clamps (eliminated) and joints (constraint equations)."""

from __future__ import annotations

from ..checks import Each
from ..kinds import BOOL, FLOAT, IDENT, NODE, SPACE, STRING, STRINGS, VEC3
from ..nodes import node_coordinate
from ..spec import OPTIONAL, Field, Table, Variant
from .fields import body_field, node_field, site_fields


JOINT_TYPES = ("pin", "revolute", "spherical", "crank", "slider", "prismatic", "prescribed",
               "attachment")
"""Constraint types solved through the constraint equations (not eliminated like clamps);
they need a constraint-aware integrator (CONSTRAINED_METHODS)."""

CONSTRAINT = Table(
    fields=(Field("type", STRING, "Constraint type (selects the keys below)."),),
    discriminator="type",
    variants={
        "clamp": Variant(
            "Coordinates of one node fixed at their reference values (eliminated from the "
            "unknowns): by default all of them.",
            fields=(body_field("holding the node"), node_field("to clamp", sets=True),
                    Field("coordinates", STRINGS, "What to fix: 'all', or node vectors, each "
                          "whole ('r', 'r_x', 'r_y', 'r_z') or one component ('r_y.z'); e.g. "
                          "['r', 'r_x.y', 'r_x.z', 'r_y.z'] holds the end and its rotations "
                          "but lets the end section strain.",
                          default=["all"], check=Each(node_coordinate)))),
        "pin": Variant(
            "A body point held at a ground point (d equations): the planar revolute joint to "
            "ground in 2D, the spherical joint to ground in 3D.",
            fields=site_fields("", "pinned") + (
                Field("ground", SPACE, "Ground point (default: the point's initial "
                      "position).", unit="m", default=OPTIONAL),)),
        "revolute": Variant(
            "Revolute joint between two bodies: coincident points (d equations); in 3D also a "
            "common axis (2 more: axis of body 1 parallel to axis2 of body 2).",
            fields=site_fields("", "of the first side") + site_fields("2", "of the second side") + (
                Field("axis", VEC3, "3D only: the joint axis in body 1's frame (default "
                      "[0, 0, 1]).", default=OPTIONAL),
                Field("axis2", VEC3, "3D only: the joint axis in body 2's frame (default "
                      "`axis`).", default=OPTIONAL))),
        "spherical": Variant(
            "Spherical joint (2D: planar revolute joint) between two bodies: coincident "
            "points (d equations).",
            fields=site_fields("", "of the first side") + site_fields("2", "of the second side")),
        "crank": Variant(
            "Crank driver (rheonomic, 1 equation): the first body axis a1 (r_x) of the body's "
            "node turns at constant rate, along cos(theta) e1 + sin(theta) e2 with "
            "theta = theta0 + omega t (2D: e1, e2 the global x, y axes).",
            fields=(Field("body", IDENT, "Name of the driven body.", ref="bodies"),
                    Field("node", NODE, "ANCF bodies: the driven node (rigid: omitted).",
                          default=OPTIONAL, node_of="body"),
                    Field("omega", FLOAT, "Angular velocity.", unit="rad/s"),
                    Field("theta0", FLOAT, "Angle at t = 0.", unit="rad", default=0.0),
                    Field("axis", VEC3, "3D only (required there): rotation axis.",
                          default=OPTIONAL),
                    Field("reference", VEC3, "3D only: direction of theta = 0 (default: a "
                          "normal of the axis).", default=OPTIONAL))),
        "slider": Variant(
            "Body point on a fixed ground line (d - 1 equations).",
            fields=site_fields("", "sliding") + (
                Field("direction", SPACE, "Direction of the line."),
                Field("line_point", SPACE, "A point of the line (default: the body point's "
                      "initial position).", unit="m", default=OPTIONAL))),
        "prismatic": Variant(
            "Slider whose body frame keeps its initial orientation (2D: 2 equations, 3D: 5).",
            fields=site_fields("", "sliding") + (
                Field("direction", SPACE, "Direction of the line."),
                Field("line_point", SPACE, "A point of the line (default: the body point's "
                      "initial position).", unit="m", default=OPTIONAL))),
        "prescribed": Variant(
            "Prescribed motion of node coordinates (rheonomic): q = offset + velocity t + "
            "amplitude sin(omega t + phase) for each listed coordinate.",
            fields=(body_field("holding the node"),
                    Field("node", NODE, "The driven node (rigid body: 0).", node_of="body"),
                    Field("coordinates", STRINGS, "Driven coordinates: node vectors or single "
                          "components, e.g. ['r.x'] (as for clamps).",
                          check=Each(node_coordinate)),
                    Field("offset", FLOAT, "Offset x0 (default: each coordinate's initial "
                          "value minus amplitude sin(phase), so the motion starts from the "
                          "initial configuration).", default=OPTIONAL),
                    Field("velocity", FLOAT, "Constant rate.", default=0.0),
                    Field("amplitude", FLOAT, "Amplitude of the harmonic part.", default=0.0),
                    Field("omega", FLOAT, "Circular frequency.", unit="rad/s", default=0.0),
                    Field("phase", FLOAT, "Phase.", unit="rad", default=0.0))),
        "attachment": Variant(
            "Rigid attachment of nodes to a rigid body, holding their initial relative "
            "configuration: position (d equations) and, by default, gradients (d^2 more).",
            fields=(Field("body", IDENT, "Name of the rigid body.", ref="bodies"),
                    Field("target", IDENT, "Name of the body whose nodes are attached.",
                          ref="bodies"),
                    Field("node", NODE, "Attached node of `target`, or a node set (e.g. "
                          "\"bead0\").", node_of="target", node_set=True),
                    Field("gradients", BOOL, "Attach the gradients too (false: position "
                          "only, a spherical joint to the body).", default=True))),
    },
)
