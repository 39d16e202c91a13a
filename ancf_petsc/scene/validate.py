"""The validator: checks a parsed TOML tree against ``schema.SECTIONS``.

Validation runs in two passes.  The *structural* pass walks every section,
rejects unknown keys, converts and checks values, fills defaults and applies
the table rules.  The *reference* pass then checks what needs the whole
tree: names of materials and bodies, node indices against a body's node
count, and unique names.  The first problem found is raised as a
:class:`SceneError`.
"""

from __future__ import annotations

import copy
import difflib

from .errors import SceneError
from .nodes import body_dim, check_node
from ..constraints.registry import JOINTS
from .schema import CONSTRAINED_METHODS, SECTIONS
from .kinds import IDENT, STRING, type_name
from .spec import OPTIONAL, REQUIRED, Computed, Field, Section, Table


def validate(tree: dict, sections: tuple[Section, ...] = SECTIONS) -> dict:
    """Return the validated tree (plain dicts and lists, defaults filled in)."""
    _reject_unknown(tree, [s.key for s in sections], "")
    root: dict = {}
    for sec in sections:
        if sec.key in tree or sec.if_absent != "omit":
            root[sec.key] = _section(sec, tree.get(sec.key), sec.key in tree, root)
    if not root.get("materials") and any(b["element"] != "rigid"
                                         for b in root.get("bodies", {}).values()):
        raise SceneError("materials", "at least one [materials.<name>] entry is required "
                                      "(ANCF bodies need a material)" if "materials" in tree
                         else "missing required section [materials] (ANCF bodies need a "
                              "material)")
    for sec in sections:
        if sec.key in root:
            _references(sec, root)
    _dimensions(sections, root)
    _joints(root)
    _probes(root)
    return root


def validate_table(table: Table, raw: dict, path: str) -> dict:
    """Validate one table on its own (defaults filled in, values converted and checked), e.g.
    an ``[integrator]`` table handed to an integrator directly. Tables whose defaults are
    computed from the rest of the scene are not supported here."""
    return _table(table, raw, path, {})


# ----------------------------------------------------------- dimension pass
def _dimensions(sections, root: dict) -> None:
    """All bodies share one spatial dimension, and every space vector has it."""
    bodies = root.get("bodies", {})
    dims = {name: body_dim(b) for name, b in bodies.items()}
    if not dims:
        return
    flexible = [n for n, b in bodies.items() if b["element"] != "rigid"]
    first = flexible[0] if flexible else next(iter(dims))
    for name, d in dims.items():
        if d != dims[first] and bodies[name]["element"] == "rigid":
            raise SceneError(f"bodies.{name}.position", f"needs {dims[first]} components in "
                             f"this {dims[first]}D scene (got {d})")
        if d != dims[first]:
            raise SceneError(f"bodies.{name}.element",
                             f"{bodies[name]['element']!r} is {d}D but body {first!r} is "
                             f"{dims[first]}D; a scene has one spatial dimension")
    dim = dims[first]
    for name, b in bodies.items():
        if b["element"] == "rigid":
            _rigid_dimension(b, f"bodies.{name}", dim)
            continue
        law = root["materials"][b["material"]]["law"]
        if dim == 2 and law != "hooke" and b["plane"] != "strain":
            raise SceneError(f"bodies.{name}.plane", f"law {law!r} on planar elements is "
                             f"plane strain (C33 = 1): set plane = 'strain'")
    for i, iv in enumerate(root.get("initial_velocities", [])):
        w = iv.get("angular_velocity")
        if dim == 2 and w is not None and (w[0] != 0.0 or w[1] != 0.0):
            raise SceneError(f"initial_velocities.{i}.angular_velocity", "a planar scene "
                             "rotates about z only: the x and y components must be 0")
    for i, ld in enumerate(root.get("loads", [])):
        if ld["type"] == "point_force" and dim == 2 and ld["vector"] == "r_z":
            raise SceneError(f"loads.{i}.vector", "planar nodes have no r_z")
        if ld["type"] == "pressure" and bodies[ld["body"]]["element"] != "plate":
            raise SceneError(f"loads.{i}.body", f"pressure acts on plate bodies; "
                             f"{ld['body']!r} is a {bodies[ld['body']]['element']}")
    for sec in sections:
        if sec.key not in root:
            continue
        data = root[sec.key]
        entries = ([(sec.key, data)] if sec.shape == "table" else
                   [(_join(sec.key, k), v) for k, v in data.items()] if sec.shape == "map" else
                   [(_join(sec.key, i), v) for i, v in enumerate(data)])
        for path, entry in entries:
            for f in sec.table.fields_for(entry):
                value = entry.get(f.key)
                if getattr(f.kind, "space", False) and value is not None and len(value) != dim:
                    raise SceneError(_join(path, f.key), f"needs {dim} components in this "
                                     f"{dim}D scene (got {len(value)})")


def _rigid_dimension(b: dict, path: str, dim: int) -> None:
    if dim == 2 and b["axis"] is not None:
        raise SceneError(f"{path}.axis", "a planar rigid body rotates about z: no axis")
    if dim == 2 and not isinstance(b["inertia"], float):
        raise SceneError(f"{path}.inertia", "a planar rigid body takes the polar moment I_zz "
                                            "(a number)")
    if dim == 3 and isinstance(b["inertia"], float):
        raise SceneError(f"{path}.inertia", "a 3D rigid body takes [Ixx, Iyy, Izz] or a 3x3 "
                                            "tensor")
    if b["axis"] is not None and not any(b["axis"]):
        raise SceneError(f"{path}.axis", "must be a non-zero vector")
    for name, u in b["points"].items():
        if len(u) != dim:
            raise SceneError(f"{path}.points.{name}", f"needs {dim} components in this "
                             f"{dim}D scene (got {len(u)})")


# -------------------------------------------------------------- joint pass
def _site(c: dict, suffix: str, path: str, bodies: dict) -> None:
    """A joint side names a node of an ANCF body or a point of a rigid body."""
    body = bodies[c["body" + suffix]]
    node, point = c.get("node" + suffix), c.get("point" + suffix)
    if body["element"] == "rigid":
        if point is not None and node is not None:
            raise SceneError(_join(path, "node" + suffix), "give either a point or a node of "
                             "the rigid body, not both")
        if point is not None and point != "origin" and point not in body["points"]:
            defined = ", ".join(repr(n) for n in ["origin", *body["points"]])
            raise SceneError(_join(path, "point" + suffix), f"{point!r} is not a point of "
                             f"body {c['body' + suffix]!r} (defined: {defined})")
    else:
        if point is not None:
            raise SceneError(_join(path, "point" + suffix), f"body {c['body' + suffix]!r} is "
                             f"an ANCF body: name a node, points belong to rigid bodies")
        if node is None:
            raise SceneError(_join(path, "node" + suffix), "missing required key (the node "
                             f"of ANCF body {c['body' + suffix]!r})")


def _joints(root: dict) -> None:
    """Joint sides name existing points/nodes; joints and rigid bodies need a method that
    solves constraint equations; keys that depend on the dimension."""
    bodies = root.get("bodies", {})
    if not bodies:
        return
    dim = body_dim(next(iter(bodies.values())))
    method = root.get("integrator", {}).get("method")
    for name, b in bodies.items():
        if b["element"] == "rigid" and method not in CONSTRAINED_METHODS:
            raise SceneError(f"bodies.{name}.element", f"rigid bodies need a constraint-aware "
                             f"integrator (method = {' or '.join(map(repr, CONSTRAINED_METHODS))}"
                             f"; got {method!r})")
    for i, c in enumerate(root.get("constraints", [])):
        path, kind = _join("constraints", i), c["type"]
        joint = JOINTS.get(kind)
        if joint is None:                              # a clamp: eliminated, no equations
            continue
        if method not in CONSTRAINED_METHODS:
            raise SceneError(_join(path, "type"), f"joint {kind!r} needs a constraint-aware "
                             f"integrator (method = {' or '.join(map(repr, CONSTRAINED_METHODS))}"
                             f"; got {method!r})")
        if method == "ts_alpha" and not joint.has_hessian:
            raise SceneError(_join(path, "type"), f"joint {kind!r} has no closed-form Hessian, "
                             "which the Newton tangent of method 'ts_alpha' needs; use "
                             "'tlismni_hht', 'tlismni_adams' or 'explicit_adams'")
        for suffix in joint.type.sites:
            if c.get("body" + suffix) is not None:     # an omitted side is the ground
                _site(c, suffix, path, bodies)
        if len(joint.type.sites) == 2 and c.get("body2") is not None:
            if c["body"] == c["body2"] and bodies[c["body"]]["element"] == "rigid":
                raise SceneError(_join(path, "body2"), "a joint connects two different bodies")
        if joint.type.check is not None:
            joint.type.check(c, path, dim, bodies)


# -------------------------------------------------------------- probe pass
MIDPOINT_ELEMENTS = ("beam2d", "beam3d")
"""Element families whose nodes lie in order along a straight reference axis (node i at
origin + i L / n): the bodies midpoint_deformation probes (paper Fig. 19) observe."""


def _probes(root: dict) -> None:
    """midpoint_deformation observes a straight beam with a node at its midpoint; an element
    point lies in an existing element of an ANCF body; a 3D radial_displacement has an axis,
    a planar one none (the dimension pass has checked the vectors' lengths)."""
    bodies = root.get("bodies", {})
    dim = max((body_dim(b) for b in bodies.values()), default=3)
    for i, p in enumerate(root.get("probes", [])):
        path, body = _join("probes", i), bodies[p["body"]]
        if p["element"] is not None:
            if body["element"] == "rigid":
                raise SceneError(_join(path, "element"), f"{p['body']!r} is a rigid body "
                                 "(element points need an ANCF body; use `node` = 0)")
            n_el = _element_count(body)
            if p["element"] >= n_el:
                raise SceneError(_join(path, "element"), f"element index out of range: the "
                                 f"body has {n_el} elements (valid: 0..{n_el - 1})")
        if p["quantity"] == "radial_displacement":
            if dim == 3 and p["axis"] is None:
                raise SceneError(_join(path, "axis"), "missing required key (a 3D "
                                                      "radial_displacement needs its axis)")
            if dim == 2 and p["axis"] is not None:
                raise SceneError(_join(path, "axis"), "planar scenes measure the distance "
                                                      "from `center`: no axis")
            if p["axis"] is not None and not any(p["axis"]):
                raise SceneError(_join(path, "axis"), "must be a non-zero vector")
        if p["quantity"] != "midpoint_deformation":
            continue
        if body["element"] not in MIDPOINT_ELEMENTS:
            raise SceneError(_join(path, "body"), f"midpoint_deformation needs "
                             f"a beam body ({', '.join(MIDPOINT_ELEMENTS)}); {p['body']!r} is "
                             f"{body['element']!r}")
        if body["elements"] % 2:
            raise SceneError(f"bodies.{p['body']}.elements", f"midpoint_deformation (probe "
                             f"{p['name']!r}) needs a node at the beam's midpoint: an even "
                             f"number of elements (got {body['elements']})")


def _element_count(body: dict) -> int:
    """Number of elements of an ANCF body table."""
    if body["element"] == "plate":
        return int(body["divisions"][0] * body["divisions"][1])
    return int(body["elements"])


# ---------------------------------------------------------- structural pass
def _reject_unknown(raw: dict, valid: list[str], path: str, note: str = "") -> None:
    for k in raw:
        if k not in valid:
            close = difflib.get_close_matches(k, valid, n=1, cutoff=0.6)
            hint = f"; did you mean '{close[0]}'?" if close else ""
            shown = ", ".join(valid) if valid else "none"
            raise SceneError(_join(path, k), f"unknown key{note}{hint} (valid keys: {shown})")


def _join(path: str, key) -> str:
    return f"{path}.{key}" if path else str(key)


def _section(sec: Section, raw, present: bool, root: dict):
    key = sec.key
    if not present:
        if sec.if_absent == "error":
            raise SceneError(key, f"missing required section [{key}]")
        if sec.if_absent == "empty":
            return {} if sec.shape == "map" else []
        raw = {}
    if sec.shape == "table":
        return _table(sec.table, raw, key, root)
    if sec.shape == "map":
        if not isinstance(raw, dict):
            raise SceneError(key, f"expected a table of named [{key}.<name>] tables, "
                                  f"got {type_name(raw)}")
        if not raw and sec.if_absent == "error":
            raise SceneError(key, f"at least one [{key}.<name>] entry is required")
        out = {}
        for name, entry in raw.items():
            IDENT.coerce(name, _join(key, name))
            out[name] = _table(sec.table, entry, _join(key, name), root)
        return out
    if sec.shape == "array":
        if not isinstance(raw, list):
            raise SceneError(key, f"expected an array of tables [[{key}]], got {type_name(raw)}")
        return [_table(sec.table, entry, _join(key, i), root) for i, entry in enumerate(raw)]
    raise ValueError(f"bad section shape {sec.shape!r}")  # schema bug


def _table(table: Table, raw, path: str, root: dict) -> dict:
    if not isinstance(raw, dict):
        raise SceneError(path, f"expected a table, got {type_name(raw)} ({raw!r})")
    fields = table.fields
    note = ""
    variant = None
    if table.discriminator is not None:
        disc = table.discriminator
        if disc not in raw:
            raise SceneError(_join(path, disc), "missing required key (one of "
                             + ", ".join(repr(v) for v in table.variants) + ")")
        value = STRING.coerce(raw[disc], _join(path, disc))
        if value not in table.variants:
            raise SceneError(_join(path, disc), "must be one of "
                             + ", ".join(repr(v) for v in table.variants) + f" (got {value!r})")
        variant = table.variants[value]
        fields = fields + variant.fields
        note = f" for {disc} = {value!r}"
        _reject_other_variants(table, raw, [f.key for f in fields], path, value)
    _reject_unknown(raw, [f.key for f in fields], path, note)
    out = {f.key: _value(f, raw, path, root) for f in fields}
    for rule in table.rules + (variant.rules if variant else ()):
        rule.fn(out, path)
    return out


def _reject_other_variants(table: Table, raw: dict, valid: list[str], path: str,
                           chosen: str) -> None:
    """A key of another variant (``rho_infinity`` with method static) is not a typo."""
    disc = table.discriminator
    for k in raw:
        if k in valid:
            continue
        owners = [v for v, var in table.variants.items() if any(f.key == k for f in var.fields)]
        if owners:
            shown = " or ".join(repr(v) for v in owners)
            raise SceneError(_join(path, k), f"not allowed for {disc} = {chosen!r} "
                                             f"(only for {disc} = {shown})")


def _value(f: Field, raw: dict, path: str, root: dict):
    key = _join(path, f.key)
    if f.key not in raw:
        if f.default is REQUIRED:
            raise SceneError(key, "missing required key")
        if f.default is OPTIONAL:
            return None
        if isinstance(f.default, Computed):
            return f.default.fn(root)
        return copy.deepcopy(f.default)
    value = f.kind.coerce(raw[f.key], key)
    if f.check is not None:
        f.check.apply(value, key)
    return value


# ----------------------------------------------------------- reference pass
def _references(sec: Section, root: dict) -> None:
    data = root[sec.key]
    if sec.shape == "table":
        entries = [(sec.key, data)]
    elif sec.shape == "map":
        entries = [(_join(sec.key, k), v) for k, v in data.items()]
    else:
        entries = [(_join(sec.key, i), v) for i, v in enumerate(data)]
    seen: dict[str, dict] = {}
    for path, entry in entries:
        fields = sec.table.fields_for(entry)
        refs = {f.key: f.ref for f in fields}
        for f in fields:
            value, key = entry[f.key], _join(path, f.key)
            if value is None:
                continue
            if f.ref is not None and value not in root[f.ref]:
                defined = ", ".join(repr(n) for n in root[f.ref]) or "none"
                raise SceneError(key, f"{value!r} is not defined in [{f.ref}] "
                                      f"(defined: {defined})")
            if f.node_of is not None:
                owner = root[refs[f.node_of]][entry[f.node_of]]
                check_node(owner, value, key, allow_sets=f.node_set)
            if f.unique:
                first = seen.setdefault(f.key, {}).setdefault(value, path)
                if first != path:
                    raise SceneError(key, f"duplicate {f.key} {value!r} "
                                          f"(already used by {first})")
