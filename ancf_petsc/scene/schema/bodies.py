"""``[bodies.<name>]`` (one variant per element family, and rigid bodies) and
``[[point_masses]]``."""

from __future__ import annotations

import numpy as np

from ..errors import SceneError
from ..checks import POSITIVE, Rule, greater, Each, at_least, in_range, one_of
from ..kinds import FLOAT, IDENT, INT, INT2, INT3, SPACE, STRING, VEC3, Kind, Vector, type_name
from ..spec import OPTIONAL, Field, Table, Variant
from .fields import body_field, material_field, node_field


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
                material_field(),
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
                material_field(),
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
                material_field(),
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


# ----------------------------------------------------------- [[point_masses]]
POINT_MASS = Table(fields=(
    body_field("holding the mass"),
    node_field("carrying the mass (added to its position coordinates)"),
    Field("mass", FLOAT, "Mass of the particle.", unit="kg", check=POSITIVE),
))
