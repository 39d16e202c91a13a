"""Peak memory of a run, estimated from the validated scene before anything is allocated.

Per rank of R ranks (elements split evenly over the ranks, the mesh description on every
rank, DESIGN §2):

    M = M_base + M_mesh + M_elements / R + M_factor / R

- ``M_base``: the interpreter with numpy, numba, PETSc, MPI and the compiled kernels.
- ``M_mesh`` (on every rank): reference coordinates, numbering and ownership arrays,
  :data:`BYTES_PER_COORDINATE` per coordinate and :data:`BYTES_PER_CONNECTIVITY` per
  element node.
- ``M_elements``: per element, the element-matrix (COO) arrays -- the tangent and mass values,
  the tangent buffer of every term, PETSc's COO maps of the mass and tangent matrices --
  :data:`BYTES_PER_COO_ENTRY` for each of the n_dof² entries and
  :data:`BYTES_PER_TANGENT_BUFFER` more per term buffer, the CSR storage of the assembled
  matrices :data:`BYTES_PER_NONZERO` per nonzero (the nodes' couplings), and the quadrature
  data (``G`` and det J weights: n_q (n_shape·d + 1) doubles, :data:`QUADRATURE_FACTOR` of
  them at the peak).
- ``M_factor``: the sparse LU factors (MUMPS, the default solver of every method) of the
  tangent or mass matrix, :data:`BYTES_PER_FACTOR_ENTRY` per entry; entries per coordinate of
  a beam (a chain of nodes: a band) :data:`CHAIN_FILL` × the coordinates per node, of a plate
  mesh (a surface: nested dissection, n log n) :data:`SURFACE_FILL` × log2(elements) × the
  coordinates per node.

The constants are fitted to the peak resident memory of real runs (``/usr/bin/time -v``;
docs/notes.md lists the runs and the accuracy). Under MPI the ranks on one node share its
memory: :func:`check_memory` compares the sum of their estimates with the node's memory.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass

M_BASE = 230e6
BYTES_PER_COORDINATE = 80.0
BYTES_PER_CONNECTIVITY = 32.0
BYTES_PER_COO_ENTRY = 40.0
BYTES_PER_TANGENT_BUFFER = 8.0
BYTES_PER_NONZERO = 40.0
QUADRATURE_FACTOR = 1.0
BYTES_PER_FACTOR_ENTRY = 16.0
CHAIN_FILL = 5.0
SURFACE_FILL = 5.0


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


def estimate(data: dict, ranks: int) -> Estimate:
    """The peak memory per rank of the run of validated scene ``data`` on ``ranks`` ranks."""
    mesh = elements = factor = 0.0
    n_el_total = n_coord = 0
    pressure = {ld["body"] for ld in data.get("loads", []) if ld["type"] == "pressure"}
    for name, b in data["bodies"].items():
        n_el, n_nodes = body_size(b)
        fam = FAMILIES.get(b["element"])
        cpn = fam.coordinates_per_node if fam else (len(b["position"]) + 1) * len(b["position"])
        n_coord += n_nodes * cpn
        mesh += n_nodes * cpn * BYTES_PER_COORDINATE
        if fam is None:
            continue
        n_el_total += n_el
        mesh += n_el * fam.nodes_per_element * BYTES_PER_CONNECTIVITY
        coo = fam.element_dofs ** 2
        buffers = 1 + 2 * _damped(data["materials"][b["material"]]) + (name in pressure)
        nq = math.prod(b["quadrature"])
        per_element = (coo * (BYTES_PER_COO_ENTRY + buffers * BYTES_PER_TANGENT_BUFFER)
                       + QUADRATURE_FACTOR * 8.0 * nq * (fam.shape_functions * fam.dim + 1)
                       + (name in pressure) * 8.0 * 3 * 25 * fam.shape_functions)
        nonzeros = n_nodes * fam.couplings * cpn * cpn
        elements += math.ceil(n_el / ranks) * per_element + nonzeros / ranks * BYTES_PER_NONZERO
        fill = (CHAIN_FILL if fam.topology == "chain"
                else SURFACE_FILL * max(1.0, math.log2(max(n_el, 2))))
        factor += n_nodes * cpn * cpn * fill * BYTES_PER_FACTOR_ENTRY
    parts = {"base": M_BASE, "mesh": mesh, "elements": elements, "factorization": factor / ranks}
    return Estimate(parts, n_el_total, n_coord, ranks)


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


def check_memory(scene, comm, index_bits: int = 32, stream=None) -> str | None:
    """Why the scene cannot run here (its size), or None. Collective over the mpi4py
    communicator ``comm``: the ranks on one node add up their estimates; the message is the
    same on every rank. Refused: an estimate above the node's memory, or more coordinates than
    PETSc's ``index_bits``-bit indices number. A run that fits the node but not the memory
    available now is only warned about (on ``stream``, rank 0)."""
    import sys

    from mpi4py import MPI

    est = estimate(scene.data, comm.size)
    size = f"{est.elements:.3g} elements, {est.coordinates:.3g} coordinates"
    total, avail = machine_memory()
    here = on_node = None
    if total is not None:
        node = comm.Split_type(MPI.COMM_TYPE_SHARED)
        here, on_node = node.allreduce(est.per_rank), node.size
        node.Free()
        too_big = comm.allreduce(here > total, op=MPI.LOR)
    per_rank = (f" ({format_bytes(est.per_rank)} per rank on {comm.size} ranks, {on_node} on "
                f"this node)" if comm.size > 1 and on_node else "")
    problems = []
    if total is not None and too_big:
        problems.append(f"it needs an estimated {format_bytes(here)} of memory{per_rank}, but "
                        f"the node has {format_bytes(total)}")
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
