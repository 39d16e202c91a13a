"""``[[loads]]``, ``[gravity]`` and ``[[initial_velocities]]``: what drives the motion."""

from __future__ import annotations

from ..checks import POSITIVE, one_of, required_iff
from ..kinds import FLOAT, NODE, SPACE, STRING, Vector
from ..nodes import NODE_VECTORS
from ..spec import OPTIONAL, Field, Table, Variant
from .fields import body_field, node_field

RAMPS = ("constant", "cosine", "linear")

LOAD = Table(
    fields=(Field("type", STRING, "Load type (selects the keys below)."),),
    discriminator="type",
    variants={
        "point_force": Variant(
            "A force of fixed direction applied at the position of a node, scaled in time "
            "by the ramp: constant F; cosine F/2 (1 - cos(pi t / t0)) for t <= t0 and F "
            "after (paper eq. 23); linear F t / t0 for t <= t0 and F after.",
            fields=(
                body_field("loaded"),
                node_field("where the force acts (on each node of a set)", sets=True),
                Field("force", SPACE, "Force vector F (global axes); on a gradient vector it "
                      "is the generalized force conjugate to that gradient (unit N m).",
                      unit="N"),
                Field("vector", STRING, "Node vector receiving the force: 'r' (a point "
                      "force, the default) or a gradient 'r_x', 'r_y', 'r_z' (a generalized "
                      "force on those coordinates, e.g. a moment-like load).", default="r",
                      check=one_of(*NODE_VECTORS)),
                Field("ramp", STRING, "Time profile of the force.", default="constant",
                      check=one_of(*RAMPS)),
                Field("t0", FLOAT, "Ramp duration.", unit="s", default=OPTIONAL,
                      check=POSITIVE),
            ),
            rules=(required_iff("t0", "ramp", ("cosine", "linear")),)),
        "pressure": Variant(
            "Follower pressure on a face of every element of a plate body, acting from the "
            "pressurized side and following the deformation (paper §8.3), scaled in time "
            "by the ramp.",
            fields=(
                body_field("loaded (a plate)"),
                Field("face", STRING, "Pressurized face: 'inner' (z = -t/2, pushes along "
                      "+r_z; the inside of the cylinder and tire meshes) or 'outer'.",
                      default="inner", check=one_of("inner", "outer")),
                Field("p", FLOAT, "Pressure.", unit="Pa", check=POSITIVE),
                Field("ramp", STRING, "Time profile of the pressure.", default="constant",
                      check=one_of(*RAMPS)),
                Field("t0", FLOAT, "Ramp duration.", unit="s", default=OPTIONAL,
                      check=POSITIVE),
            ),
            rules=(required_iff("t0", "ramp", ("cosine", "linear")),)),
    },
)

# ----------------------------------------------------- [[initial_velocities]]
INITIAL_VELOCITY = Table(fields=(
    body_field("moving at t = 0"),
    Field("node", NODE, "Node (or node set) whose position coordinates get the velocity; "
                        "omitted: every node of the body (a rigid translation).",
          default=OPTIONAL, node_of="body", node_set=True),
    Field("velocity", SPACE, "Initial (translational) velocity (global axes).", unit="m/s"),
    Field("angular_velocity", Vector(FLOAT, 3), "Rigid rotation rate omega about `center` "
          "superposed on the velocity: position rates omega x (r - center), gradient rates "
          "omega x r_i (planar scenes: only the z component may be nonzero).", unit="rad/s",
          default=OPTIONAL),
    Field("center", SPACE, "Centre of the rigid rotation (default: the origin).", unit="m",
          default=OPTIONAL),
))

# ---------------------------------------------------------------- [gravity]
GRAVITY = Table(fields=(
    Field("g", SPACE, "Gravitational acceleration.", unit="m/s^2"),
))
