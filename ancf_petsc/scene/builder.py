"""Scene → :class:`~ancf_petsc.model.Model`: meshes, dof map, and only the declared terms."""

from __future__ import annotations

import numpy as np

from ..assembly.dofmap import DofMap
from ..assembly.internal_forces import InternalForces
from ..assembly.mass import MassMatrix
from ..assembly.viscous_forces import ViscousForces
from ..constraints import (CrankDriver, Orthonormality, Pin, PrescribedMotion, Prismatic,
                           Revolute3D,
                           RigidAttachment, Slider, Spherical, reference_node)
from ..elements import continuum, continuum2d, viscous, viscous2d
from ..loads.gravity import Gravity
from ..loads.point_force import PointForce
from ..loads.follower_pressure import FollowerPressure
from ..materials import hooke, mooney_rivlin, neo_hookean
from .. import probes
from ..model import Body, Model
from ..probes import Probe
from .errors import SceneError
from .meshing import make_mesh
from .nodes import NODE_VECTORS, body_dim, coordinate_offsets, resolve_node, resolve_nodes
from .schema import JOINT_TYPES

KERNELS = {2: continuum2d, 3: continuum}
"""Continuum kernels per spatial dimension of the element family."""
VISCOUS_KERNELS = {2: viscous2d, 3: viscous}


def damping_model(mat: dict, body: dict):
    """(kernel code, params) of a material's damping, or None when nothing is to be computed."""
    from ..materials import kelvin_voigt, navier_stokes

    if mat["damping"] == "navier_stokes":
        mu, lam = mat["viscosity"], mat["bulk_viscosity"] or 0.0
        if mu == 0.0 and lam == 0.0:
            return None
        params = navier_stokes.navier_stokes_params(mu, lam)
        code = viscous.VISCOUS_NAVIER_STOKES
    elif mat["damping"] == "kelvin_voigt":
        if mat["gamma_v1"] == 0.0 and mat["gamma_v2"] == 0.0:
            return None
        params = kelvin_voigt.kelvin_voigt_params(mat["young"], mat["poisson"], mat["gamma_v1"],
                                                  mat["gamma_v2"], mat["kelvin_voigt_form"] or "paper")
        code = viscous.VISCOUS_KELVIN_VOIGT
    else:
        return None
    if body["element"] == "beam2d":
        params = viscous2d.planar_params(params, body["plane"])
    return code, np.asarray(params, dtype=float)


def material_law(mat: dict, body: dict) -> tuple[int, np.ndarray]:
    """Kernel law code and parameter array of a validated material on a body's elements."""
    if body["element"] == "beam2d" and mat["law"] != "hooke":
        code = {("neo_hookean", "paper"): continuum2d.LAW_NEO_HOOKEAN_PAPER,
                ("neo_hookean", "isochoric"): continuum2d.LAW_NEO_HOOKEAN_ISOCHORIC,
                ("mooney_rivlin", "paper"): continuum2d.LAW_MOONEY_RIVLIN_PAPER,
                ("mooney_rivlin", "isochoric"): continuum2d.LAW_MOONEY_RIVLIN_ISOCHORIC,
                }[(mat["law"], mat["form"])]
        params = (neo_hookean.params(mat["phi"], mat["k"]) if mat["law"] == "neo_hookean"
                  else mooney_rivlin.params(mat["mu10"], mat["mu01"], mat["k"]))
        return code, params
    if mat["law"] == "hooke":
        if body["element"] == "beam2d":
            law = {"stress": continuum2d.LAW_HOOKE_PLANE_STRESS,
                   "strain": continuum2d.LAW_HOOKE_PLANE_STRAIN}[body["plane"]]
            return law, np.asarray(continuum2d.hooke_params(mat["young"], mat["poisson"]), float)
        lam, mu = hooke.lame(mat["young"], mat["poisson"])
        return continuum.LAW_HOOKE, np.array([lam, mu])
    if mat["law"] == "neo_hookean":
        code = {"paper": continuum.LAW_NEO_HOOKEAN_PAPER,
                "isochoric": continuum.LAW_NEO_HOOKEAN_ISOCHORIC}[mat["form"]]
        return code, neo_hookean.params(mat["phi"], mat["k"])
    if mat["law"] == "mooney_rivlin":
        code = {"paper": continuum.LAW_MOONEY_RIVLIN_PAPER,
                "isochoric": continuum.LAW_MOONEY_RIVLIN_ISOCHORIC}[mat["form"]]
        return code, mooney_rivlin.params(mat["mu10"], mat["mu01"], mat["k"])
    raise ValueError(f"material law {mat['law']!r} is not available on {body['element']}")


def make_bodies(data: dict) -> list[Body]:
    bodies, offset = [], 0
    for name, b in data["bodies"].items():
        mesh = make_mesh(b)
        material = data["materials"][b["material"]] if b["element"] != "rigid" else None
        bodies.append(Body(name, mesh.element, material, mesh.nodes_e0,
                           mesh.conn, offset, {"mesh": mesh, "table": b,
                                               "rigid": b["element"] == "rigid"}))
        offset += mesh.nodes_e0.shape[0]
    return bodies


def build_model(scene, comm) -> Model:
    """Build the distributed model of a validated scene on ``comm`` (a PETSc Comm)."""
    data = scene.data
    bodies = make_bodies(data)
    by_name = {b.name: b for b in bodies}
    flex = [b for b in bodies if not b.geometry["rigid"]]
    rigid = [b for b in bodies if b.geometry["rigid"]]
    vdim = body_dim(data["bodies"][bodies[0].name])
    vpn = vdim + 1                       # every node (ANCF or reference node): r and d gradients
    dpn = vpn * vdim
    n_nodes = sum(b.n_nodes for b in bodies)
    e_ref = np.concatenate([b.nodes_e0.reshape(-1) for b in bodies])

    def gnodes(body_name, node):
        b = by_name[body_name]
        return b.node_offset + resolve_nodes(data["bodies"][body_name], node, allow_sets=True)

    fixed = np.zeros(n_nodes * dpn, dtype=bool)
    for c in data.get("constraints", []):
        if c["type"] == "clamp":
            offs = np.asarray(coordinate_offsets(c["coordinates"], vdim, vpn), int)
            g = gnodes(c["body"], c["node"])
            fixed[(g[:, None] * dpn + offs).ravel()] = True

    dofmap = DofMap(comm, {b.name: b.conn + b.node_offset for b in flex}, n_nodes, dpn, vpn, fixed,
                    node_blocks={b.name: b.conn + b.node_offset for b in rigid})

    terms, mbar, weights = [], {}, {}
    for b in rigid:                      # reference-node mass and gravity weights (owner rank)
        t = b.geometry["table"]
        here = len(dofmap.blocks[b.name])
        com = t["center_of_mass"]
        mbar[b.name] = np.repeat(reference_node.mass_bar(t["mass"], com, t["inertia"], vdim)[None],
                                 here, axis=0)
        if "gravity" in data and here:   # only where the node block lives (no empty blocks)
            weights[b.name] = reference_node.gravity_weights(t["mass"], com, vdim)[None]
    for k, b in enumerate(flex):
        sl = dofmap.partition.el_slices[k]
        mesh = b.geometry["mesh"]
        e0_el = b.element.element_vectors(b.nodes_e0, b.conn[sl])
        args = mesh.args(sl)
        G, wdet = b.element.reference_data(e0_el, *args, rule=mesh.rule)
        law, params = material_law(b.material, b.geometry["table"])
        terms.append(InternalForces(f"internal:{b.name}:{b.material['law']}", dofmap.blocks[b.name],
                                    G, wdet, law, params, vdim, KERNELS[vdim]))
        damping = damping_model(b.material, b.geometry["table"])
        if damping is not None:
            terms.append(ViscousForces(f"damping:{b.name}:{b.material['damping']}",
                                       dofmap.blocks[b.name], G, wdet, *damping, vdim,
                                       VISCOUS_KERNELS[vdim]))
        rho = b.material["density"]
        mbar[b.name] = b.element.mass_bar(e0_el, *args, rho)
        if "gravity" in data:
            weights[b.name] = b.element.volume_weights(e0_el, *args, rho)
    for pm in data.get("point_masses", []):
        if by_name[pm["body"]].geometry["rigid"]:          # on the reference node's M̄[0, 0]
            if len(dofmap.blocks[pm["body"]]):
                mbar[pm["body"]][0, 0, 0] += pm["mass"]
                if "gravity" in data:
                    weights[pm["body"]][0, 0] += pm["mass"]
            continue
        add_point_mass(flex, by_name[pm["body"]], resolve_node(data["bodies"][pm["body"]], pm["node"]),
                       pm["mass"], dofmap, mbar, weights if "gravity" in data else None)
    if "gravity" in data:
        terms.append(Gravity("gravity", dofmap, weights, data["gravity"]["g"]))
    for i, ld in enumerate(data.get("loads", [])):
        if ld["type"] == "point_force":
            for g in gnodes(ld["body"], ld["node"]):
                terms.append(PointForce(f"point_force:{i}" + ("" if isinstance(ld["node"], int)
                                        or ld["node"] in ("first", "last") else f":{g}"),
                                        dofmap, int(g), ld["force"], ld["ramp"], ld["t0"],
                                        NODE_VECTORS.index(ld["vector"])))
        elif ld["type"] == "pressure":
            b = by_name[ld["body"]]
            extra = b.geometry["mesh"].extra
            terms.append(FollowerPressure(f"pressure:{i}", dofmap.blocks[b.name],
                                          extra["sizes"], extra["thickness"], ld["face"],
                                          ld["p"], ld["ramp"], ld["t0"]))
    probes = [make_probe(p, by_name[p["body"]], data["bodies"][p["body"]], e_ref, dpn, vdim)
              for p in data.get("probes", [])]
    mass = MassMatrix(dofmap, mbar)
    v0 = np.zeros_like(e_ref)
    for iv in data.get("initial_velocities", []):
        b = by_name[iv["body"]]
        nodes = (range(b.n_nodes) if iv["node"] is None
                 else resolve_nodes(data["bodies"][iv["body"]], iv["node"], allow_sets=True))
        omega = np.zeros(3) if iv["angular_velocity"] is None else np.asarray(iv["angular_velocity"])
        center = np.zeros(vdim) if iv["center"] is None else np.asarray(iv["center"])
        for n in nodes:
            g = b.global_node(n)
            e = e_ref[g * dpn:(g + 1) * dpn].reshape(vpn, vdim)
            rates = rigid_rates(e, center, omega, vdim)
            rates[0] += iv["velocity"]
            v0[g * dpn:(g + 1) * dpn] = rates.ravel()
    constraints = build_constraints(data, bodies, by_name, e_ref, fixed, vdim, dpn)
    return Model(dofmap, bodies, e_ref, terms, mass, probes, scene, v0, constraints)


def make_probe(p: dict, body: Body, table: dict, e_ref, dpn: int, vdim: int) -> Probe:
    """The model probe (:mod:`ancf_petsc.probes`) of a validated ``[[probes]]`` entry."""
    node = resolve_node(table, p["node"]) if p.get("node") is not None else None
    return probes.make_probe(p, body, e_ref, dpn, vdim, node)


def build_constraints(data, bodies, by_name, e_ref, fixed, vdim, dpn) -> list:
    """Library constraints of the scene's joints, after the rigidity (orthonormality) of every
    rigid body whose gradients are not all clamped. Empty for scenes without rigid bodies and
    joints (clamps are eliminated, not constraint equations)."""
    out = []
    for b in bodies:
        if b.geometry["rigid"]:
            g = b.node_offset
            if not fixed[g * dpn + vdim:(g + 1) * dpn].all():
                out.append(Orthonormality(g, vdim, dofs_per_node=dpn))
    tables = data["bodies"]

    def node_coords(g):
        return e_ref[g * dpn:(g + 1) * dpn]

    def frame(g):
        """Initial frame [a1 .. ad] (columns) of node g, columns normalized."""
        A = node_coords(g)[vdim:].reshape(vdim, vdim).T
        return A / np.linalg.norm(A, axis=0)

    def site(c, suffix=""):
        """(global node, body offset u or None, initial position of the point)."""
        name = c["body" + suffix]
        b, t = by_name[name], tables[name]
        if b.geometry["rigid"]:
            g = b.node_offset
            p = c.get("point" + suffix) or "origin"
            u = None if p == "origin" else np.asarray(t["points"][p], float)
        else:
            g = b.global_node(resolve_node(t, c["node" + suffix]))
            u = None
        q = node_coords(g)
        pos = q[:vdim] + (0.0 if u is None else q[vdim:].reshape(vdim, vdim).T @ u)
        return g, u, pos

    def crank_node(c):
        b = by_name[c["body"]]
        return b.node_offset if b.geometry["rigid"] else b.global_node(
            resolve_node(tables[c["body"]], c["node"]))

    for i, c in enumerate(data.get("constraints", [])):
        kind = c["type"]
        if kind not in JOINT_TYPES:
            continue
        try:
            if kind == "pin":
                g, u, pos = site(c)
                ground = pos if c["ground"] is None else c["ground"]
                out.append(Pin(g, ground, vdim, u=u, dofs_per_node=dpn))
            elif kind in ("revolute", "spherical"):
                (g1, u1, _), (g2, u2, _) = site(c), site(c, "2")
                if kind == "revolute" and vdim == 3:
                    axis = c["axis"] or [0.0, 0.0, 1.0]
                    out.append(Revolute3D(g1, g2, axis=axis, axis_j=c["axis2"], u_i=u1, u_j=u2,
                                          dofs_per_node=dpn))
                else:
                    out.append(Spherical(g1, g2, vdim, u_i=u1, u_j=u2, dofs_per_node=dpn))
            elif kind == "crank":
                out.append(CrankDriver(crank_node(c), c["omega"], vdim, theta0=c["theta0"],
                                       axis=c["axis"], reference=c["reference"],
                                       dofs_per_node=dpn))
            elif kind in ("slider", "prismatic"):
                g, u, pos = site(c)
                p0 = pos if c["line_point"] is None else c["line_point"]
                if kind == "prismatic":
                    out.append(Prismatic(g, p0, c["direction"], vdim, u=u,
                                         orientation=frame(g), dofs_per_node=dpn))
                else:
                    out.append(Slider(g, p0, c["direction"], vdim, u=u, dofs_per_node=dpn))
            elif kind == "prescribed":
                b = by_name[c["body"]]
                g = b.global_node(resolve_node(tables[c["body"]], c["node"]))
                comps = np.asarray(coordinate_offsets(c["coordinates"], vdim, vpn_of(vdim)), int)
                offset = (node_coords(g)[comps] - c["amplitude"] * np.sin(c["phase"])
                          if c["offset"] is None else c["offset"])
                out.append(PrescribedMotion(g, comps, vdim, offset=offset,
                                            amplitude=c["amplitude"], omega=c["omega"],
                                            phase=c["phase"], velocity=c["velocity"],
                                            dofs_per_node=dpn))
            elif kind == "attachment":
                ref = by_name[c["body"]].node_offset
                tgt = by_name[c["target"]]
                for n in resolve_nodes(tables[c["target"]], c["node"], allow_sets=True):
                    g = tgt.global_node(n)
                    out.append(RigidAttachment.from_configuration(
                        ref, g, node_coords(ref), node_coords(g), vdim,
                        gradients=c["gradients"]))
        except ValueError as exc:
            if isinstance(exc, SceneError):
                raise
            raise SceneError(f"constraints.{i}", str(exc)) from None
    return out


def vpn_of(vdim: int) -> int:
    """Node vectors per node (r and d gradients) in a d-dimensional scene."""
    return vdim + 1


def rigid_rates(e_node, center, omega, vdim):
    """Node-vector rates of a rigid rotation ω about ``center``: ω × (r − c), ω × r_i."""
    vecs = np.array(e_node, dtype=float)
    vecs[0] = vecs[0] - center
    if vdim == 2:
        return omega[2] * np.stack([-vecs[:, 1], vecs[:, 0]], axis=1)
    return np.cross(omega, vecs)


def add_point_mass(bodies, body, node, m, dofmap, mbar, weights):
    """Add a particle of mass m to the position coordinates of a body node.

    M = M̄ ⊗ I: adding m to the diagonal entry of the node's position vector in M̄ of the
    first element that holds the node adds m·I_d to the node's position block, and the
    same m to its gravity weight. Only the rank owning that element adds it.
    """
    el, slot = np.argwhere(body.conn == node)[0]
    k = [b.name for b in bodies].index(body.name)       # index among the element blocks
    sl = dofmap.partition.el_slices[k]
    if sl.start <= el < sl.stop:
        a = slot * body.element.VECTORS_PER_NODE
        mbar[body.name][el - sl.start, a, a] += m
        if weights is not None:
            weights[body.name][el - sl.start, a] += m
