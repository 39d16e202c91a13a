"""Peak memory of a run, estimated from the validated scene before anything is allocated.

Per rank of R ranks (elements and the mesh description split evenly over the ranks, DESIGN
§2):

    M = M_base + κ_R (M_mesh + M_elements) / R + φ_R M_factor / R

- ``M_base`` (:data:`M_BASE`): the interpreter with numpy, numba, PETSc, MPI and the
  compiled kernels.
- ``M_mesh``: reference coordinates, initial rates, numbering and ownership arrays of the
  rank's nodes (the mesh description is distributed: docs/notes.md, *Distributed setup*),
  :data:`BYTES_PER_COORDINATE` per coordinate.
- ``M_elements``: per element, the quadrature data (``G`` and det J weights: n_q
  (n_shape·d + 1) doubles), the scalar mass matrix (n_shape² doubles) and the int32 offsets
  of its node pairs in the matrix rows; scenes with constraint equations (joints, rigid
  bodies), whose integrators assemble an augmented matrix from element-matrix (COO) values,
  also :data:`COO_ARRAYS` × 8 bytes per entry of the n_dof × n_dof element matrix (the
  values, their indices, PETSc's COO map of the augmented matrix) and 8 more per entry for
  every other term with a tangent (damping: two, a follower pressure: one). Per nonzero of
  the assembled matrices (the couplings of the nodes), :data:`BYTES_PER_NONZERO` (CSR storage
  of the tangent, the solver's copies) and, for dynamic methods, the mass matrix's values
  (:data:`MASS_BYTES_PER_NONZERO`). The element matrices of a
  Jacobian are made a chunk at a time (:data:`M_BASE` holds the chunk).
- ``M_factor``: the sparse LU factors (MUMPS, the default solver of every method) of the
  tangent or mass matrix (dynamic methods: :data:`DYNAMIC_FACTORIZATIONS` of them, what their
  peaks measured), :data:`BYTES_PER_FACTOR_ENTRY` per entry plus
  :data:`FACTOR_BYTES_PER_NONZERO`. Entries per node, in units of (coordinates per node)²:
  :data:`CHAIN_FILL` for beams (a chain: a band), and ``S w^0.4`` for plate meshes, w the
  nodes across the narrowest cut of the mesh (a rectangle: its shorter side; a closed
  cylinder or tire: its circumference or twice its length), ``S`` = :data:`SURFACE_FILL`.
- κ_R, φ_R (:data:`ELEMENTS_IMBALANCE`, :data:`FACTOR_IMBALANCE`; 1 on one rank): what the
  ranks hold beyond 1/R (ghosts, off-process couplings, the factors' uneven split).

The constants are fitted to the peak resident memory of real runs (``/usr/bin/time -v``,
MUMPS's INFOG(16) and INFOG(20)); ``python scripts/calibrate_estimate.py`` reruns them and
docs/notes.md states the accuracy. Under MPI the ranks on one node share its memory:
:func:`check_memory` compares the sum of their estimates with the node's memory.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

M_BASE = 226e6                  # a 10-element beam3d run: 215 MiB
BYTES_PER_COORDINATE = 48.0
BYTES_PER_NONZERO = 30.0        # stop 20 (node-graph assembly): 20-30 B measured; 73.5 with COO
COO_ARRAYS = 5                  # constrained path: doubles per element-matrix entry (fitted)
MASS_BYTES_PER_NONZERO = 8.0    # the mass matrix's values (it shares the tangent's indices)
DYNAMIC_FACTORIZATIONS = 2      # dynamic runs peak one more factorization's worth (measured)
BYTES_PER_FACTOR_ENTRY = 9.3
FACTOR_BYTES_PER_NONZERO = 14.9
MODAL_DENSE_MATRICES = 6      # modes: K, J1 and M dense on rank 0, and eigh's two copies
CHAIN_FILL = 5.0
SURFACE_FILL = {"rectangle": 9.6, "cylinder": 10.5, "tire": 10.5}
ELEMENTS_IMBALANCE = 1.2        # R = 2: 0.55-0.62 of one rank's element memory per rank
FACTOR_IMBALANCE = 1.25         # R = 2: MUMPS's INFOG(16) 0.54-0.63 of one rank's


@dataclass(frozen=True)
class Family:
    """What the estimate needs of an element family (checked against the element modules
    by tests/scene/test_estimate.py)."""

    dim: int
    nodes_per_element: int
    vectors_per_node: int
    couplings: int              # nodes coupled to an interior node (itself included)
    topology: str               # "chain" (beams) or "surface" (plate meshes)

    @property
    def coordinates_per_node(self) -> int:
        return self.dim * self.vectors_per_node

    @property
    def element_dofs(self) -> int:
        return self.nodes_per_element * self.coordinates_per_node

    @property
    def shape_functions(self) -> int:
        return self.nodes_per_element * self.vectors_per_node


FAMILIES = {"beam3d": Family(3, 2, 4, 3, "chain"), "beam2d": Family(2, 2, 3, 3, "chain"),
            "plate": Family(3, 4, 4, 9, "surface")}


@dataclass
class Estimate:
    """Bytes per rank (the most loaded one) by part, and the size of the scene."""

    parts: dict
    elements: int
    coordinates: int
    ranks: int
    largest: tuple = ("", 0)     # (name, elements) of the body with the largest share

    @property
    def per_rank(self) -> float:
        return sum(self.parts.values())

    @property
    def total(self) -> float:
        return self.per_rank * self.ranks


def body_size(b: dict) -> tuple[int, int]:
    """(elements, nodes) of a validated body table, by arithmetic only."""
    if b["element"] in ("beam3d", "beam2d"):
        return b["elements"], b["elements"] + 1
    if b["element"] == "plate":
        n1, n2 = b["divisions"]
        closed = b["mesh"] in ("cylinder", "tire")      # closed around: n1 node columns
        return n1 * n2, (n1 if closed else n1 + 1) * (n2 + 1)
    return 0, 1                                          # rigid: one reference node


def _damped(material: dict) -> bool:
    if material["damping"] == "navier_stokes":
        return bool(material["viscosity"] or material["bulk_viscosity"])
    if material["damping"] == "kelvin_voigt":
        return bool(material["gamma_v1"] or material["gamma_v2"])
    return False


def has_constraint_equations(data: dict) -> bool:
    """Whether the scene's integrator solves an augmented (constrained) system: a joint, or
    a rigid body (its orthonormality); clamps are eliminated."""
    return (any(c["type"] != "clamp" for c in data.get("constraints", []))
            or any(b["element"] == "rigid" for b in data["bodies"].values()))


def narrowest_cut(b: dict) -> int:
    """Nodes across the narrowest cut of a plate mesh (the separator that bounds the fill)."""
    n1, n2 = b["divisions"]
    if b["mesh"] == "rectangle":
        return min(n1, n2) + 1
    return min(n1, 2 * (n2 + 1))                # closed around: n1 node columns, n2 + 1 rows


def estimate(data: dict, ranks: int, modal: bool = False) -> Estimate:
    """The peak memory per rank of the run of validated scene ``data`` on ``ranks`` ranks;
    ``modal``: of ``ancf-petsc modes`` (dense matrices of all coordinates on rank 0, counted
    in ``parts["modal"]``, not in the other ranks' share)."""
    mesh = elements = factor = 0.0
    n_el_total = n_coord = 0
    shares = {}
    kappa, phi = (ELEMENTS_IMBALANCE, FACTOR_IMBALANCE) if ranks > 1 else (1.0, 1.0)
    pressure = {ld["body"] for ld in data.get("loads", []) if ld["type"] == "pressure"}
    augmented = has_constraint_equations(data)
    dynamic = data["integrator"]["method"] != "static"       # static runs build no mass matrix
    for name, b in data["bodies"].items():
        n_el, n_nodes = body_size(b)
        fam = FAMILIES.get(b["element"])
        cpn = fam.coordinates_per_node if fam else (len(b["position"]) + 1) * len(b["position"])
        n_coord += n_nodes * cpn
        body_mesh = n_nodes * cpn * BYTES_PER_COORDINATE
        body_el = body_factor = 0.0
        if fam is not None:
            n_el_total += n_el
            coo = fam.element_dofs ** 2
            tangents = 2 * _damped(data["materials"][b["material"]]) + (name in pressure)
            nq = math.prod(b["quadrature"])
            per_element = (8.0 * coo * (COO_ARRAYS + tangents) * augmented
                           + 8.0 * nq * (fam.shape_functions * fam.dim + 1)
                           + 8.0 * fam.shape_functions ** 2
                           + 4.0 * fam.nodes_per_element ** 2
                           + (name in pressure) * 8.0 * 3 * 25 * fam.shape_functions)
            nonzeros = n_nodes * fam.couplings * cpn * cpn
            body_el = n_el * per_element + nonzeros * (BYTES_PER_NONZERO
                                                       + MASS_BYTES_PER_NONZERO * dynamic)
            fill = (CHAIN_FILL if fam.topology == "chain"
                    else SURFACE_FILL[b["mesh"]] * narrowest_cut(b) ** 0.4)
            body_factor = (n_nodes * cpn * cpn * fill * BYTES_PER_FACTOR_ENTRY
                           + nonzeros * FACTOR_BYTES_PER_NONZERO)
        mesh += body_mesh
        elements += body_el
        body_factor *= DYNAMIC_FACTORIZATIONS if dynamic else 1
        factor += body_factor
        shares[name] = ((kappa * (body_mesh + body_el) + phi * body_factor) / ranks, n_el)
    parts = {"base": M_BASE, "mesh": kappa * mesh / ranks, "elements": kappa * elements / ranks,
             "factorization": phi * factor / ranks}
    if modal:
        parts["modal"] = MODAL_DENSE_MATRICES * 8.0 * float(n_coord) ** 2
    name = max(shares, key=lambda k: shares[k][0])
    return Estimate(parts, n_el_total, n_coord, ranks, (name, shares[name][1]))


def machine_memory() -> tuple[float | None, float | None]:
    """(total, available) bytes of this node's memory, the cgroup limit included; None when
    unknown (not Linux)."""
    total = avail = None
    try:
        with open("/proc/meminfo") as f:
            info = {line.split(":")[0]: float(line.split()[1]) * 1024 for line in f}
        total, avail = info.get("MemTotal"), info.get("MemAvailable")
    except (OSError, ValueError, IndexError):
        return None, None
    for path in ("/sys/fs/cgroup/memory.max", "/sys/fs/cgroup/memory/memory.limit_in_bytes"):
        try:
            with open(path) as f:
                text = f.read().strip()
        except OSError:
            continue
        if text.isdigit() and total is not None and float(text) < total:
            total = float(text)
            avail = min(avail or total, total)
    return total, avail


def format_bytes(n: float) -> str:
    """1.5e9 -> '1.4 GiB'."""
    for unit in ("B", "KiB", "MiB", "GiB", "TiB", "PiB", "EiB"):
        if abs(n) < 1024 or unit == "EiB":
            return f"{n:.1f} {unit}" if unit != "B" else f"{n:.0f} B"
        n /= 1024
    return f"{n:.1f} EiB"


def check_memory(scene, comm, index_bits: int = 32, stream=None, modal: bool = False
                 ) -> str | None:
    """Why the scene cannot run here (its size), or None. Collective over the mpi4py
    communicator ``comm``: the ranks on one node add up their estimates; the message is the
    same on every rank. Refused: an estimate above the node's memory, or more coordinates than
    PETSc's ``index_bits``-bit indices number. A run that fits the node but not the memory
    available now is only warned about (on ``stream``, rank 0). ``modal``: for
    ``ancf-petsc modes`` (:func:`estimate`)."""
    import sys

    from mpi4py import MPI

    est = estimate(scene.data, comm.size, modal)
    mine = est.per_rank - (est.parts.get("modal", 0.0) if comm.rank else 0.0)
    body, n_el = est.largest
    size = (f"'bodies.{body}' has {n_el:.3g} elements; {est.coordinates:.3g} coordinates in "
            "all")
    total, avail = machine_memory()
    here = on_node = None
    if total is not None:
        node = comm.Split_type(MPI.COMM_TYPE_SHARED)
        here, on_node = node.allreduce(mine), node.size
        node.Free()
        too_big = comm.allreduce(here > total, op=MPI.LOR)
    per_rank = (f" ({format_bytes(est.per_rank)} per rank on {comm.size} ranks, {on_node} on "
                f"this node)" if comm.size > 1 and on_node else "")
    problems = []
    if total is not None and too_big:
        dense = (f", {format_bytes(est.parts['modal'])} of it for the dense modal analysis on "
                 f"rank 0 ({MODAL_DENSE_MATRICES} matrices of {est.coordinates}² doubles)"
                 if modal else "")
        problems.append(f"it needs an estimated {format_bytes(here)} of memory{per_rank}{dense}, "
                        f"but the node has {format_bytes(total)}")
    max_index = 2 ** (index_bits - 1) - 1
    if est.coordinates > max_index:
        problems.append(f"its coordinates exceed the {index_bits}-bit indices of this PETSc "
                        f"build (at most {max_index})")
    if problems:
        return (f"the scene is too large for this machine ({size}): " + "; and ".join(problems)
                + " (estimate: ancf_petsc/scene/estimate.py; reduce the mesh or use more nodes)")
    if total is not None and avail is not None and here > avail and comm.rank == 0:
        print(f"ancf-petsc: warning: {size} need an estimated {format_bytes(here)} of "
              f"memory{per_rank}; {format_bytes(avail)} is available now", file=stream or
              sys.stderr)
    return None


__all__ = ["Estimate", "FAMILIES", "estimate", "check_memory", "machine_memory",
           "format_bytes"]
