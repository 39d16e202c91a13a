"""Scene → :class:`~ancf_petsc.model.Model`: meshes, dof map, and only the declared terms."""

from __future__ import annotations

import numpy as np

from ..assembly.dofmap import DofMap
from ..assembly.internal_forces import InternalForces
from ..assembly.mass import MassMatrix
from ..assembly.viscous_forces import ViscousForces
from ..constraints import JOINTS, Orthonormality, reference_node
from ..kernels import ELASTIC, VISCOUS
from ..loads.gravity import Gravity
from ..loads.point_force import PointForce
from ..loads.follower_pressure import FollowerPressure
from ..materials.laws import damping_law, kernel_law
from .. import probes
from ..model import Body, Model
from ..probes import Probe
from ..threads import limit_blas_threads
from .errors import SceneError
from .meshing import make_mesh
from .nodes import NODE_VECTORS, body_dim, coordinate_offsets, resolve_node, resolve_nodes


def make_bodies(data: dict) -> list[Body]:
    bodies, offset = [], 0
    for name, b in data["bodies"].items():
        mesh = make_mesh(b)
        material = data["materials"][b["material"]] if b["element"] != "rigid" else None
        bodies.append(Body(name, mesh.element, material, mesh.nodes_e0, mesh.conn, offset,
                           mesh=mesh, table=b, rigid=b["element"] == "rigid"))
        offset += mesh.nodes_e0.shape[0]
    return bodies


def build_model(scene, comm) -> Model:
    """Build the distributed model of a validated scene on ``comm`` (a PETSc Comm). Caps the
    BLAS threads of ranks that share a node (:mod:`..threads`)."""
    limit_blas_threads(comm.tompi4py())
    data = scene.data
    bodies = make_bodies(data)
    by_name = {b.name: b for b in bodies}
    flex = [b for b in bodies if not b.rigid]
    rigid = [b for b in bodies if b.rigid]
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
                    node_blocks={b.name: b.conn + b.node_offset for b in rigid},
                    partition=data["parallel"]["partition"])

    terms, mbar, weights = [], {}, {}
    for b in rigid:                      # reference-node mass and gravity weights (owner rank)
        t = b.table
        here = len(dofmap.blocks[b.name])
        com = t["center_of_mass"]
        mbar[b.name] = np.repeat(reference_node.mass_bar(t["mass"], com, t["inertia"], vdim)[None],
                                 here, axis=0)
        if "gravity" in data and here:   # only where the node block lives (no empty blocks)
            weights[b.name] = reference_node.gravity_weights(t["mass"], com, vdim)[None]
    for k, b in enumerate(flex):
        els = dofmap.partition.elements[k]      # this rank's elements (body element ids)
        mesh = b.mesh
        e0_el = b.element.element_vectors(b.nodes_e0, b.conn[els])
        geom = mesh.geometry(els)
        G, wdet = b.element.reference_data(e0_el, rule=mesh.rule, **geom)
        plane = b.table.get("plane")            # planar elements only
        law, params = kernel_law(b.material, plane)
        terms.append(InternalForces(f"internal:{b.name}:{b.material['law']}", dofmap.blocks[b.name],
                                    G, wdet, law, params, vdim, ELASTIC[vdim],
                                    elements=els,
                                    stretch_range=b.material["stretch_range"]))
        damping = damping_law(b.material, plane)
        if damping is not None:
            terms.append(ViscousForces(f"damping:{b.name}:{b.material['damping']}",
                                       dofmap.blocks[b.name], G, wdet, *damping, vdim,
                                       VISCOUS[vdim]))
        rho = b.material["density"]
        mbar[b.name] = b.element.mass_bar(e0_el, rho=rho, **geom)
        if "gravity" in data:
            weights[b.name] = b.element.volume_weights(e0_el, rho=rho, **geom)
    for pm in data.get("point_masses", []):
        if by_name[pm["body"]].rigid:          # on the reference node's M̄[0, 0]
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
            extra = b.mesh.extra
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


class JointSites:
    """The scene as the joints' builders see it (`constraints.joint.Sites`): sides, nodes and
    reference coordinates of the validated scene, in global node numbers."""

    def __init__(self, data, by_name, e_ref, vdim, dpn):
        self.tables, self.by_name, self.e_ref = data["bodies"], by_name, e_ref
        self.dim, self.dofs_per_node = vdim, dpn

    def coordinates(self, g):
        return self.e_ref[g * self.dofs_per_node:(g + 1) * self.dofs_per_node]

    def frame(self, g):
        d = self.dim
        A = self.coordinates(g)[d:].reshape(d, d).T
        return A / np.linalg.norm(A, axis=0)

    def reference_node(self, body):
        return self.by_name[body].node_offset

    def node(self, c):
        b = self.by_name[c["body"]]
        if b.rigid:
            return b.node_offset
        return b.global_node(resolve_node(self.tables[c["body"]], c["node"]))

    def nodes(self, body, node):
        b = self.by_name[body]
        return b.node_offset + resolve_nodes(self.tables[body], node, allow_sets=True)

    def site(self, c, suffix=""):
        name = c["body" + suffix]
        b, t, d = self.by_name[name], self.tables[name], self.dim
        if b.rigid:
            g = b.node_offset
            p = c.get("point" + suffix) or "origin"
            u = None if p == "origin" else np.asarray(t["points"][p], float)
        else:
            g = b.global_node(resolve_node(t, c["node" + suffix]))
            u = None
        q = self.coordinates(g)
        pos = q[:d] + (0.0 if u is None else q[d:].reshape(d, d).T @ u)
        return g, u, pos


def build_constraints(data, bodies, by_name, e_ref, fixed, vdim, dpn) -> list:
    """Library constraints of the scene's joints (each built by its registry row,
    `constraints.registry.JOINTS`), after the rigidity (orthonormality) of every rigid body
    whose gradients are not all clamped. Empty for scenes without rigid bodies and joints
    (clamps are eliminated, not constraint equations)."""
    out = []
    for b in bodies:
        if b.rigid:
            g = b.node_offset
            if not fixed[g * dpn + vdim:(g + 1) * dpn].all():
                out.append(Orthonormality(g, vdim, dofs_per_node=dpn))
    sites = JointSites(data, by_name, e_ref, vdim, dpn)
    for i, c in enumerate(data.get("constraints", [])):
        joint = JOINTS.get(c["type"])
        if joint is None:                         # a clamp: eliminated
            continue
        try:
            out += joint.type.build(c, sites)
        except ValueError as exc:
            if isinstance(exc, SceneError):
                raise
            raise SceneError(f"constraints.{i}", str(exc)) from None
    return out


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
    els = dofmap.partition.elements[k]                  # sorted body element ids
    i = int(np.searchsorted(els, el))
    if i < els.size and els[i] == el:
        a = slot * body.element.VECTORS_PER_NODE
        mbar[body.name][i, a, a] += m
        if weights is not None:
            weights[body.name][i, a] += m
