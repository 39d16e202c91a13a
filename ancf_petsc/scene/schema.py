"""The scene schema, as data: one table per section, one variant per type.

To extend the schema (a new material law, element, constraint, load or
integrator), add a :class:`~.spec.Variant` to the ``variants`` of the
section's table; the validator, the documentation (``docs/scene.md``,
regenerated with ``python -m ancf_petsc.scene.docs``) and the tests pick it
up from here. Node references (counts, node sets, coordinate names) live in
:mod:`.nodes`.
"""

from __future__ import annotations

import numpy as np

from .errors import SceneError
from .checks import (POSITIVE, Rule, greater, Each, at_least, between, in_range, not_greater_than, one_of,
                     required_iff)
from .kinds import (BOOL, FLOAT, IDENT, INT, INT2, INT3, NODE, OPTIONS, SPACE, STRING, STRINGS,
                    VEC3, Kind, Vector, type_name)
from .nodes import NODE_VECTORS, node_coordinate
from .spec import OPTIONAL, Computed, Field, Section, Table, Variant

# ------------------------------------------------------------------- [scene]
SCENE = Table(fields=(
    Field("name", IDENT, "Name of the scene; names the default output file."),
    Field("description", STRING, "Free text describing the scene.", default=""),
))

# ------------------------------------------------------- [materials.<name>]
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

# ---------------------------------------------------------- [bodies.<name>]
class _Inertia(Kind):
    """Inertia about the mass centre: a number (planar polar moment I_zz), 3 principal values
    [Ixx, Iyy, Izz] or a 3×3 tensor (body frame); checked per dimension after parsing."""

    name = "float | array of 3 floats | 3×3 array"

    def coerce(self, value, key):
        if isinstance(value, list) and value and all(isinstance(v, list) for v in value):
            if len(value) != 3 or any(len(r) != 3 for r in value):
                raise SceneError(key, f"expected a 3×3 array, got {value!r}")
            return [[FLOAT.coerce(x, f"{key}.{i}.{j}") for j, x in enumerate(r)]
                    for i, r in enumerate(value)]
        if isinstance(value, list):
            return VEC3.coerce(value, key)
        return FLOAT.coerce(value, key)


class _Points(Kind):
    """Named body-frame points: a table name -> [x, y(, z)]."""

    name = "table of name -> array of 2 or 3 floats"

    def coerce(self, value, key):
        if not isinstance(value, dict):
            raise SceneError(key, f"expected a table of named points, got {type_name(value)}")
        out = {}
        for name, v in value.items():
            IDENT.coerce(name, f"{key}.{name}")
            if name == "origin":
                raise SceneError(f"{key}.{name}", "'origin' is predefined (the reference "
                                                  "point, body coordinates 0)")
            out[name] = SPACE.coerce(v, f"{key}.{name}")
        return out


INERTIA, POINTS = _Inertia(), _Points()


def _rigid_keys(table: dict, path: str) -> None:
    I = table["inertia"]
    if isinstance(I, float):
        if I <= 0:
            raise SceneError(f"{path}.inertia", f"must be > 0 (got {I!r})")
    else:
        M = np.diag(I) if not isinstance(I[0], list) else np.asarray(I)
        if not np.allclose(M, M.T, rtol=1e-12, atol=0):
            raise SceneError(f"{path}.inertia", "the inertia tensor must be symmetric")
        ev = np.linalg.eigvalsh(M)
        if ev.min() <= 0:
            raise SceneError(f"{path}.inertia", "the inertia tensor must be positive definite")
        if 2 * ev.max() > ev.sum() * (1 + 1e-12):
            raise SceneError(f"{path}.inertia", "principal moments violate the triangle "
                                                "inequality (not a physical body)")


rigid_keys = Rule("inertia: positive (a number), or a symmetric positive definite tensor "
                  "whose principal moments satisfy the triangle inequality", _rigid_keys)

MESH_KEYS = {"rectangle": ("size",), "cylinder": ("radius", "length"),
             "tire": ("section_width", "outer_diameter", "rim_diameter")}
MESH_OPTIONAL = {"tire": ("bead_width",)}


def _mesh_keys(table: dict, path: str) -> None:
    mesh = table["mesh"]
    for key in MESH_KEYS[mesh]:
        if table[key] is None:
            raise SceneError(f"{path}.{key}", f"missing required key for mesh = {mesh!r}")
    allowed = MESH_KEYS[mesh] + MESH_OPTIONAL.get(mesh, ())
    for other in {k for keys in MESH_KEYS.values() for k in keys} | {"bead_width"}:
        if other not in allowed and table[other] is not None:
            raise SceneError(f"{path}.{other}", f"not allowed for mesh = {mesh!r} (only "
                             f"for {', '.join(m for m in MESH_KEYS if other in MESH_KEYS[m] + MESH_OPTIONAL.get(m, ()))})")
    if mesh == "tire" and table["rim_diameter"] >= table["outer_diameter"]:
        raise SceneError(f"{path}.rim_diameter", "must be smaller than outer_diameter")


mesh_keys = Rule("the keys of the chosen `mesh` are required and those of other meshes rejected; "
                 "tire: rim_diameter < outer_diameter", _mesh_keys)
def _material_field() -> Field:
    return Field("material", IDENT, "Name of the material of the body.", ref="materials")


BODY = Table(
    fields=(
        Field("element", STRING, "ANCF element type of the mesh, or 'rigid' (selects the keys "
              "below)."),
    ),
    discriminator="element",
    variants={
        "beam3d": Variant(
            "Straight 3D fully parameterized ANCF beam along x, meshed with equal "
            "elements; node i sits at origin + (i L / n, 0, 0).",
            fields=(
                _material_field(),
                Field("length", FLOAT, "Length along x.", unit="m", check=POSITIVE),
                Field("width", FLOAT, "Cross-section width along y.", unit="m",
                      check=POSITIVE),
                Field("height", FLOAT, "Cross-section height along z.", unit="m",
                      check=POSITIVE),
                Field("elements", INT, "Number of elements n (the body has n + 1 nodes).",
                      check=at_least(1)),
                Field("origin", SPACE, "Position of node 0 (the end x = 0).", unit="m",
                      default=[0.0, 0.0, 0.0]),
                Field("quadrature", INT3, "Gauss points per element along x, y, z.",
                      default=[5, 3, 3], check=Each(in_range(1, 10))),
            )),
        "plate": Variant(
            "Fully parameterized ANCF plate (4 nodes with r, r_x, r_y, r_z: 48 dof per "
            "element) on a generated, possibly curved, mesh: a flat rectangle in the x-y "
            "plane, a cylinder about z, or a tire (torus-like surface about the y axis, "
            "bead to bead). Node index i + n_x j with n_x nodes around / along x.",
            fields=(
                _material_field(),
                Field("mesh", STRING, "Mesh generator.", check=one_of("rectangle", "cylinder",
                                                                       "tire")),
                Field("thickness", FLOAT, "Plate thickness.", unit="m", check=POSITIVE),
                Field("divisions", INT2, "Elements along the two mesh directions: rectangle "
                      "[nx, ny]; cylinder [around, along]; tire [around, across].",
                      check=Each(at_least(1))),
                Field("size", Vector(FLOAT, 2), "rectangle: side lengths [Lx, Ly].",
                      unit="m", default=OPTIONAL, check=Each(greater(0))),
                Field("radius", FLOAT, "cylinder: mid-surface radius.", unit="m",
                      default=OPTIONAL, check=POSITIVE),
                Field("length", FLOAT, "cylinder: length along z.", unit="m",
                      default=OPTIONAL, check=POSITIVE),
                Field("section_width", FLOAT, "tire: section width.", unit="m",
                      default=OPTIONAL, check=POSITIVE),
                Field("outer_diameter", FLOAT, "tire: overall diameter.", unit="m",
                      default=OPTIONAL, check=POSITIVE),
                Field("rim_diameter", FLOAT, "tire: rim (bead) diameter.", unit="m",
                      default=OPTIONAL, check=POSITIVE),
                Field("bead_width", FLOAT, "tire: axial distance of the beads (default "
                      "0.75 section_width).", unit="m", default=OPTIONAL, check=POSITIVE),
                Field("quadrature", INT3, "Gauss points per element along x, y, z.",
                      default=[3, 3, 2], check=Each(in_range(1, 10))),
            ),
            rules=(mesh_keys,)),
        "beam2d": Variant(
            "Straight planar shear-deformable ANCF beam along x (12 dof per element: r, r_x, "
            "r_y in the plane), a 2D continuum of thickness `width`; node i sits at "
            "origin + (i L / n, 0).",
            fields=(
                _material_field(),
                Field("length", FLOAT, "Length along x.", unit="m", check=POSITIVE),
                Field("height", FLOAT, "In-plane cross-section height along y.", unit="m",
                      check=POSITIVE),
                Field("width", FLOAT, "Out-of-plane thickness (z).", unit="m", check=POSITIVE),
                Field("elements", INT, "Number of elements n (the body has n + 1 nodes).",
                      check=at_least(1)),
                Field("origin", SPACE, "Position of node 0 (the end x = 0).", unit="m",
                      default=[0.0, 0.0]),
                Field("quadrature", INT2, "Gauss points per element along x, y.",
                      default=[5, 3], check=Each(in_range(1, 10))),
                Field("plane", STRING, "Planar assumption of the 2D continuum: plane stress "
                      "(free side faces, the default; Hooke only) or plane strain (required "
                      "by the hyperelastic laws).", default="stress",
                      check=one_of("stress", "strain")),
            )),
        "rigid": Variant(
            "Rigid body as one ANCF reference node (paper §8.3, §8.5): coordinates [r, a1, a2, "
            "(a3)], the position r of the body-frame origin and the body axes A = [a1 a2 (a3)] "
            "as gradient vectors (the node layout of the scene's elements: 6 coordinates in "
            "2D, 12 in 3D). The body point with body coordinates u is r + A u. Rigidity "
            "(A^T A = I, 3 resp. 6 equations) is added to the constraints automatically, so a "
            "rigid body needs a constraint-aware integrator (method 'kinematic' or "
            "'tlismni_hht'). Its constant "
            "mass matrix M = Mbar (x) I_d, Mbar = [[m, m uc^T], [m uc, Jc + m uc uc^T]] with "
            "Jc = tr(I)/2 1 - I (2D: I_zz/2 1). Node 0 (the only node, also 'first'/'last') "
            "is the body origin; gravity acts on it when declared.",
            fields=(
                Field("mass", FLOAT, "Mass m.", unit="kg", check=POSITIVE),
                Field("inertia", INERTIA, "Inertia about the mass centre, body frame: 2D the "
                      "polar moment I_zz (a number); 3D the principal moments [Ixx, Iyy, Izz] "
                      "or a 3x3 tensor.", unit="kg m^2"),
                Field("position", SPACE, "Initial position of the body-frame origin (the "
                      "node).", unit="m"),
                Field("angle", FLOAT, "Initial orientation: rotation angle of the body frame "
                      "from the global axes (2D: about z; 3D: about `axis`).", unit="rad",
                      default=0.0),
                Field("axis", VEC3, "3D only: rotation axis of `angle` (default z).",
                      default=OPTIONAL),
                Field("center_of_mass", SPACE, "Mass centre uc in body coordinates (default: "
                      "the origin).", unit="m", default=OPTIONAL),
                Field("points", POINTS, "Named body points for joints, in body coordinates, "
                      "e.g. {pin = [0.0, 0.0], tip = [0.15, 0.0]}; 'origin' (= 0) is "
                      "predefined.", unit="m", default={}),
            ),
            rules=(rigid_keys,)),
    },
)


def _body_field(what: str) -> Field:
    return Field("body", IDENT, f"Name of the body {what}.", ref="bodies")


def _node_field(what: str, sets: bool = False) -> Field:
    extra = ", or a node set of the mesh (\"all\"; plates: \"boundary\", \"x0\", ...)" if sets else ""
    return Field("node", NODE, f"Node {what}: index (0-based, negative counts from the "
                               f"end) or \"first\" / \"last\"{extra}.", node_of="body",
                 node_set=sets)


# ----------------------------------------------------------- [[constraints]]
def _site_fields(suffix: str = "", what: str = "") -> tuple[Field, ...]:
    """body{suffix} with either a node (ANCF bodies) or a named point (rigid bodies)."""
    b = "body" + suffix
    return (
        Field(b, IDENT, f"Name of the body {what}.", ref="bodies"),
        Field("node" + suffix, NODE, "ANCF bodies: the node (index, 'first' / 'last'); on a "
              "rigid body only its node 0 (use `point" + suffix + "` instead).",
              default=OPTIONAL, node_of=b),
        Field("point" + suffix, IDENT, "Rigid bodies: name of a point of the body's `points` "
              "('origin' by default).", default=OPTIONAL),
    )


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
            fields=(_body_field("holding the node"), _node_field("to clamp", sets=True),
                    Field("coordinates", STRINGS, "What to fix: 'all', or node vectors, each "
                          "whole ('r', 'r_x', 'r_y', 'r_z') or one component ('r_y.z'); e.g. "
                          "['r', 'r_x.y', 'r_x.z', 'r_y.z'] holds the end and its rotations "
                          "but lets the end section strain.",
                          default=["all"], check=Each(node_coordinate)))),
        "pin": Variant(
            "A body point held at a ground point (d equations): the planar revolute joint to "
            "ground in 2D, the spherical joint to ground in 3D.",
            fields=_site_fields("", "pinned") + (
                Field("ground", SPACE, "Ground point (default: the point's initial "
                      "position).", unit="m", default=OPTIONAL),)),
        "revolute": Variant(
            "Revolute joint between two bodies: coincident points (d equations); in 3D also a "
            "common axis (2 more: axis of body 1 parallel to axis2 of body 2).",
            fields=_site_fields("", "of the first side") + _site_fields("2", "of the second side") + (
                Field("axis", VEC3, "3D only: the joint axis in body 1's frame (default "
                      "[0, 0, 1]).", default=OPTIONAL),
                Field("axis2", VEC3, "3D only: the joint axis in body 2's frame (default "
                      "`axis`).", default=OPTIONAL))),
        "spherical": Variant(
            "Spherical joint (2D: planar revolute joint) between two bodies: coincident "
            "points (d equations).",
            fields=_site_fields("", "of the first side") + _site_fields("2", "of the second side")),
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
            fields=_site_fields("", "sliding") + (
                Field("direction", SPACE, "Direction of the line."),
                Field("line_point", SPACE, "A point of the line (default: the body point's "
                      "initial position).", unit="m", default=OPTIONAL))),
        "prismatic": Variant(
            "Slider whose body frame keeps its initial orientation (2D: 2 equations, 3D: 5).",
            fields=_site_fields("", "sliding") + (
                Field("direction", SPACE, "Direction of the line."),
                Field("line_point", SPACE, "A point of the line (default: the body point's "
                      "initial position).", unit="m", default=OPTIONAL))),
        "prescribed": Variant(
            "Prescribed motion of node coordinates (rheonomic): q = offset + velocity t + "
            "amplitude sin(omega t + phase) for each listed coordinate.",
            fields=(_body_field("holding the node"),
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

# ----------------------------------------------------------------- [[loads]]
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
                _body_field("loaded"),
                _node_field("where the force acts (on each node of a set)", sets=True),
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
                _body_field("loaded (a plate)"),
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

# ----------------------------------------------------------- [[point_masses]]
POINT_MASS = Table(fields=(
    _body_field("holding the mass"),
    _node_field("carrying the mass (added to its position coordinates)"),
    Field("mass", FLOAT, "Mass of the particle.", unit="kg", check=POSITIVE),
))

# ----------------------------------------------------- [[initial_velocities]]
INITIAL_VELOCITY = Table(fields=(
    _body_field("moving at t = 0"),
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

# ------------------------------------------------------------- [integrator]
ADAPTIVE_STEP_FIELDS = (
    Field("dt_max", FLOAT, "Largest step (default t_end).", unit="s", default=OPTIONAL,
          check=POSITIVE),
    Field("dt_min", FLOAT, "Smallest step before the run fails.", unit="s", default=1e-14,
          check=POSITIVE),
    Field("max_steps", INT, "Step budget (accepted and rejected).", default=10_000_000,
          check=at_least(1)),
    Field("cond_max", FLOAT, "Re-select the independent coordinates when the 1-norm "
          "condition estimate of the dependent constraint Jacobian block exceeds it.",
          default=5.0, check=at_least(1.0)),
)
"""Step control and partitioning keys of the variable-step TLISMNI-based methods."""

INTEGRATOR = Table(
    fields=(
        Field("method", STRING, "Solution method (selects the keys below)."),
        Field("t_end", FLOAT, "Final time (for static: end of the load-stepping ramp time).",
              unit="s", check=POSITIVE),
        Field("dt", FLOAT, "Time step (initial step for adaptive methods; load step for "
                           "static).", unit="s", check=POSITIVE),
        Field("newton_rtol", FLOAT, "Relative residual tolerance of Newton iterations.",
              default=1e-10, check=POSITIVE),
        Field("newton_atol", FLOAT, "Absolute residual tolerance of Newton iterations.",
              unit="N", default=1e-8, check=POSITIVE),
        Field("newton_stol", FLOAT, "Newton step tolerance: converged when the update is "
                                    "below newton_stol times the norm of the coordinates "
                                    "(reaches the round-off floor of stiff models).",
              default=1e-12, check=POSITIVE),
        Field("newton_max_it", INT, "Maximum Newton iterations per solve.", default=25,
              check=at_least(1)),
        Field("petsc_options", OPTIONS, "PETSc options (name without '-' -> value), set "
                                        "under the integrator's options prefix.",
              default={}),
    ),
    discriminator="method",
    variants={
        "static": Variant("Static equilibrium with PETSc SNES, stepping the loads along "
                          "their ramps at t = dt, 2 dt, ..., t_end."),
        "kinematic": Variant(
            "Kinematic analysis of a fully constrained, driven mechanism (0 degrees of "
            "freedom: as many independent constraint equations as free coordinates): at "
            "t = k dt positions (Newton on the constraints, paper eq. 18, tolerance "
            "newton_rtol max(1, |q|)), velocities (eq. 19) and accelerations (eq. 17) with "
            "the TLISMNI core. Fails before stepping if the mechanism has degrees of freedom."),
        "tlismni_hht": Variant(
            "TLISMNI/HHT (paper section 6, DESIGN section 5) for constrained systems (joints, "
            "rigid bodies), nominal step dt on the grid t_k = k dt (a rejected step is retried "
            "with halved steps that end on the grid): HHT-alpha with beta = (1 - alpha)^2/4, "
            "gamma = (1 - 2 alpha)/2 advances the independent coordinates (Newmark formulas); "
            "the equilibrium is alpha-weighted on the whole generalized force, "
            "M a_{n+1} = (1 + alpha) F_{n+1} - alpha F_n (F = Q - C_q^T lambda), iterated on "
            "the accelerations (outer loop, at most n_it times) with the constant mass matrix "
            "of eq. 17 as iteration matrix, no force differentiation; the inner loop gives "
            "the dependent coordinates (Newton on eq. 18, tolerance newton_rtol max(1, |q|)), "
            "velocities (eq. 19) and accelerations (eq. 17).",
            fields=(Field("alpha", FLOAT, "HHT alpha (0: trapezoidal rule, no numerical "
                          "damping; more negative: more damping of high frequencies).",
                          default=-0.3, check=between(-1.0 / 3.0, 0.0)),
                    Field("n_it", INT, "Maximum outer-loop iterations per step (paper: 5).",
                          default=5, check=at_least(1)),
                    Field("outer_tol", FLOAT, "Outer-loop tolerance on the change of the "
                          "independent accelerations, relative to max(1, |a_i|).",
                          default=1e-8, check=POSITIVE),
                    Field("cond_max", FLOAT, "Re-select the independent coordinates when the "
                          "1-norm condition estimate of the dependent constraint Jacobian "
                          "block exceeds it (keeps the outer loop contractive).",
                          default=5.0, check=at_least(1.0)),
                    Field("max_halvings", INT, "Halvings of dt allowed when a step is rejected "
                          "(outer loop not converged in n_it, inner-loop failure, NaN); the "
                          "smallest step is dt/2^max_halvings. 0: no retries.", default=10,
                          check=at_least(0)),
                    Field("max_steps", INT, "Step budget (accepted and rejected).",
                          default=10_000_000, check=at_least(1)))),
        "tlismni_adams": Variant(
            "TLISMNI/Adams (paper sections 6.3 and 7): constant third order, variable step. "
            "Adams-Bashforth predictor and Adams-Moulton corrector (variable-step "
            "coefficients) on the state y = (q, q'), the corrector iterated at most n_it "
            "times (outer loop, functional iteration: no force differentiation), the inner "
            "loop (eqs. 18, 19, 17) at every evaluation. Error |e| = sqrt(sum((y_cr - "
            "y_pr)_i / max(1, |y_cr,i|))^2) over the independent components; with stiffness "
            "detection (eqs. 20, 21) the stiff components are left out of it (eq. 22). `dt` "
            "is the first step.",
            fields=(Field("tol", FLOAT, "Error tolerance on |e| (paper section 7).",
                          default=1e-6, check=POSITIVE),
                    Field("n_it", INT, "Maximum outer-loop (corrector) iterations per step "
                          "(paper: 5).", default=5, check=at_least(1)),
                    Field("outer_tol", FLOAT, "The corrector iteration has converged when "
                          "the weighted norm of its last change is below outer_tol "
                          "(default tol / 10).", default=OPTIONAL, check=POSITIVE),
                    Field("fixed_step", BOOL, "Constant step dt, no error control (for "
                          "convergence studies; |e| is still computed and logged).",
                          default=False),
                    Field("error_components", STRING, "Components of y in the error |e| "
                          "and the outer-loop test: 'state' (positions and velocities of the "
                          "independent coordinates, 2N) or 'coordinates' (their positions "
                          "only: the sum i = 1..N of section 7 read literally).",
                          default="state", check=one_of("state", "coordinates")),
                    Field("convergence_test", STRING, "Components in the outer-loop "
                          "convergence test once the stiffness flag is set: 'non_stiff' (the "
                          "components of eq. 22) or 'all' (every independent component).",
                          default="all", check=one_of("non_stiff", "all")),
                    Field("stiffness_detection", BOOL, "Detect stiff components (eqs. 20, "
                          "21) and leave them out of the error (eq. 22).", default=True),
                    Field("eta", FLOAT, "Stiffness threshold on w (eq. 21).", default=10.0,
                          check=POSITIVE),
                    Field("stiff_steps", INT, "Consecutive steps with max(w) > eta that set "
                          "the stiffness flag (and without, that clear it).", default=50,
                          check=at_least(1)),
                    Field("stiff_repeats", INT, "A component is stiff when it jumped "
                          "(w > eta) at least this often within the last stiff_steps to "
                          "2 stiff_steps steps.", default=3, check=at_least(1)),
                    Field("s_guard", FLOAT, "Guard of eq. 20: a component whose earlier "
                          "derivative is below s_guard times the largest of its kind "
                          "(coordinate rates or accelerations) is not tested.",
                          default=1e-6, check=between(0.0, 1.0)),
                    ) + ADAPTIVE_STEP_FIELDS),
        "explicit_adams": Variant(
            "Explicit variable-order (1 to max_order), variable-step Adams PECE in divided-"
            "difference form, in the style of Shampine and Gordon's DE: Adams-Bashforth "
            "predictor of order k, evaluation (inner loop), Adams-Moulton corrector of order "
            "k + 1, evaluation (inner loop); error estimate and order selection from the "
            "modified divided differences, error norm as in paper section 7 over the "
            "independent components. `dt` is the first step.",
            fields=(Field("tol", FLOAT, "Local error tolerance (weights max(1, |y|)).",
                          default=1e-6, check=POSITIVE),
                    Field("max_order", INT, "Highest Adams order.", default=12,
                          check=in_range(1, 12)),
                    ) + ADAPTIVE_STEP_FIELDS),
        "ts_alpha": Variant(
            "PETSc TS ALPHA2 (generalized-alpha for second-order systems) with Newton "
            "and the analytic tangent.",
            fields=(Field("rho_infinity", FLOAT, "Spectral radius at infinite frequency "
                          "(1: no numerical damping).", default=1.0, check=between(0, 1)),)),
    },
    rules=(not_greater_than("dt", "t_end"),),
)

CONSTRAINED_METHODS = ("kinematic", "tlismni_hht", "tlismni_adams", "explicit_adams", "ts_alpha")
"""Integrator methods that solve joint constraints (and thus accept rigid bodies)."""

# ---------------------------------------------------------------- [[probes]]
NODE_QUANTITIES = ("position", "displacement", "det_J", "gradient_norm", "radial_displacement")
"""Probe quantities of one node (the probe's `node`)."""
POINT_QUANTITIES = ("det_J", "gradient_norm")
"""Probe quantities that may observe an element point (`element`, `xi`) instead of a node."""
BODY_QUANTITIES = ("midpoint_deformation",)
"""Probe quantities of a whole body (no `node`)."""
QUANTITIES = NODE_QUANTITIES + BODY_QUANTITIES


def _probe_site(table: dict, path: str) -> None:
    q, node, element = table["quantity"], table["node"], table["element"]
    if q in BODY_QUANTITIES and node is not None:
        raise SceneError(f"{path}.node", f"not allowed for quantity = {q!r} "
                                         "(it uses the body's first, middle and last nodes)")
    if element is not None and q not in POINT_QUANTITIES:
        raise SceneError(f"{path}.element", f"not allowed for quantity = {q!r} (element "
                         f"points: {', '.join(POINT_QUANTITIES)})")
    if element is not None and node is not None:
        raise SceneError(f"{path}.element", "give either `node` or `element` (with `xi`), "
                                            "not both")
    if q in NODE_QUANTITIES and node is None and element is None:
        extra = " (or `element` and `xi`)" if q in POINT_QUANTITIES else ""
        raise SceneError(f"{path}.node", f"missing required key{extra} (quantity = {q!r} "
                                         "observes one node)")
    if (element is None) != (table["xi"] is None):
        missing = "xi" if table["xi"] is None else "element"
        raise SceneError(f"{path}.{missing}", "missing required key (an element point is "
                                              "`element` with `xi`)")
    for key in ("axis", "center"):
        if table[key] is not None and q != "radial_displacement":
            raise SceneError(f"{path}.{key}", f"not allowed for quantity = {q!r} (only for "
                                              "'radial_displacement')")


probe_site = Rule("`node` is required for the node quantities (det_J and gradient_norm: or "
                  "an element point, `element` with `xi`) and rejected for "
                  "midpoint_deformation; `axis` and `center` only for radial_displacement",
                  _probe_site)

PROBE = Table(fields=(
    Field("name", IDENT, "Name of the probe; the results hold /probes/<name>.", unique=True),
    _body_field("observed"),
    Field("node", NODE, "Node observed by the node quantities: index (0-based, negative "
                        "counts from the end) or \"first\" / \"last\".",
          default=OPTIONAL, node_of="body"),
    Field("quantity", STRING, "Recorded quantity: 'position' (columns x, y(, z); m), "
          "'displacement' (x, y(, z) from the reference configuration; m), "
          "'det_J' (column det_J: J = det of the matrix of position-vector gradients "
          "dr/dX = Je J0^-1, paper §4, Fig. 14; at a node from the nodal gradients), "
          "'gradient_norm' (column r_x, r_y or r_z: the norm of that position-vector "
          "gradient, paper Fig. 15), 'radial_displacement' (column radial; m: growth of the "
          "distance from the line through `center` along `axis`, paper §8.3; planar scenes: "
          "from the point `center`) or "
          "'midpoint_deformation' (paper Fig. 19, §8.4, §8.5; columns transverse, axial; m) "
          "of a beam2d / beam3d body with an even number of elements: with A, P, B the "
          "positions of its first, middle and last node, u = (B - A)/|B - A| and L the "
          "reference distance of the first and last node, axial = (P - A).u - L/2 (the "
          "middle node's distance along the chord from the mid-point of the undeformed beam "
          "laid along the chord from A) and transverse = (P - A).n, n = u turned by +90 deg "
          "(planar; 3D: |(P - A) - ((P - A).u) u|, not signed).",
          default="position", check=one_of(*QUANTITIES)),
    Field("element", INT, "det_J, gradient_norm at an element point: the body-local element "
          "index (0-based), with `xi`.", default=OPTIONAL, check=at_least(0)),
    Field("xi", SPACE, "The element point in isoparametric coordinates, each in [-1, 1], of "
          "the element's straight box: beams x = (1 + xi1) l/2, y = xi2 h_y/2 (, z = xi3 "
          "h_z/2), so [1, 0, 0] is the end node on the centre line; plates x = (1 + xi1) a/2, "
          "y = (1 + xi2) b/2, z = xi3 t/2.", default=OPTIONAL, check=Each(between(-1, 1))),
    Field("gradient", STRING, "gradient_norm: the gradient r_x, r_y or r_z (derivative "
          "along the element's straight x, y or z).", default=OPTIONAL,
          check=one_of("r_x", "r_y", "r_z")),
    Field("axis", VEC3, "radial_displacement in 3D (required there): direction of the axis.",
          default=OPTIONAL),
    Field("center", SPACE, "radial_displacement: a point of the axis (planar: the centre); "
          "default the origin.", unit="m", default=OPTIONAL),
), rules=(probe_site, required_iff("gradient", "quantity", ("gradient_norm",))))

# ----------------------------------------------------------------- [output]
OUTPUT = Table(fields=(
    Field("file", STRING, "HDF5 result file.",
          default=Computed(lambda root: f"results/{root['scene']['name']}.h5",
                           "results/<scene.name>.h5")),
    Field("every", INT, "Record probes every N accepted steps.", default=1,
          check=at_least(1)),
))

# ---------------------------------------------------------------- sections
SECTIONS: tuple[Section, ...] = (
    Section("scene", "table", SCENE, "Identification of the scene."),
    Section("materials", "map", MATERIAL, "Materials, keyed by name (needed by every ANCF "
            "body; a scene of rigid bodies only may omit them).", if_absent="empty"),
    Section("bodies", "map", BODY, "Flexible (ANCF) and rigid bodies, keyed by name (at "
            "least one)."),
    Section("constraints", "array", CONSTRAINT, "Constraints: clamps are eliminated from "
            "the unknowns; joints (" + ", ".join(JOINT_TYPES) + ") and the rigidity of rigid "
            "bodies are constraint equations, solved by a constraint-aware integrator ("
            + ", ".join(CONSTRAINED_METHODS) + ").", if_absent="empty"),
    Section("loads", "array", LOAD, "External loads.", if_absent="empty"),
    Section("point_masses", "array", POINT_MASS, "Particles attached to nodes (mass on the "
            "node's position coordinates; gravity acts on them when declared).",
            if_absent="empty"),
    Section("initial_velocities", "array", INITIAL_VELOCITY, "Initial velocities (default: "
            "the system starts at rest).", if_absent="empty"),
    Section("gravity", "table", GRAVITY, "Gravity; the table's presence declares gravity "
            "(absent: no gravity, and no `gravity` key in the data).", if_absent="omit"),
    Section("integrator", "table", INTEGRATOR, "Time integration or static solution."),
    Section("probes", "array", PROBE, "Recorded quantities.", if_absent="empty"),
    Section("output", "table", OUTPUT, "Result file.", if_absent="defaults"),
)
"""Top-level sections, in validation order (``scene`` first: defaults use it)."""

__all__ = ["SECTIONS", "JOINT_TYPES", "CONSTRAINED_METHODS"]
