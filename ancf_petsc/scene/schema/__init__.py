"""The scene schema, as data: one table per section, one variant per type.

One module per section: :mod:`.materials`, :mod:`.bodies` (and point masses),
:mod:`.constraints`, :mod:`.loads` (and gravity, initial velocities),
:mod:`.integrator`, :mod:`.probes`; ``[scene]``, ``[parallel]`` and ``[output]`` are here.
To extend the schema (a new material law, element, constraint, load or
integrator), add a :class:`~..spec.Variant` to the ``variants`` of the
section's table; the validator, the documentation (``docs/scene.md``,
regenerated with ``python -m ancf_petsc.scene.docs``) and the tests pick it
up from here. Node references (counts, node sets, coordinate names) live in
:mod:`..nodes`.
"""

from __future__ import annotations

from ..checks import POSITIVE, at_least, one_of
from ..kinds import BOOL, FIELDS, FLOAT, IDENT, INT, STRING
from ..spec import OPTIONAL, Computed, Field, Section, Table
from .bodies import BODY, POINT_MASS
from .constraints import CONSTRAINT, JOINT_TYPES
from .integrator import CONSTRAINED_METHODS, INTEGRATOR
from .loads import GRAVITY, INITIAL_VELOCITY, LOAD
from .materials import MATERIAL
from .probes import PROBE

# ------------------------------------------------------------------- [scene]
SCENE = Table(fields=(
    Field("name", IDENT, "Name of the scene; names the default output file."),
    Field("description", STRING, "Free text describing the scene.", default=""),
))

# ----------------------------------------------------------------- [output]
OUTPUT = Table(fields=(
    Field("file", STRING, "HDF5 result file.",
          default=Computed(lambda root: f"results/{root['scene']['name']}.h5",
                           "results/<scene.name>.h5")),
    Field("every", INT, "Record probes every N accepted steps.", default=1,
          check=at_least(1)),
    Field("energy", BOOL, "Record the energy balance /energy/{kinetic, strain, dissipated, "
          "external_work, constraint_work, total} (J) at the recorded times; evaluated at "
          "every accepted step (README 'Energy accounting').", default=False),
    Field("momentum", BOOL, "Record the linear and angular momentum /momentum/{linear, "
          "angular} (kg m/s, kg m^2/s; about the origin; planar scenes: L_z) at the "
          "recorded times, exact for the interpolated bodies (ancf_petsc.momentum).",
          default=False),
    Field("checkpoint_every", FLOAT, "Write a checkpoint (the whole integrator state, to "
          "restart with `ancf-petsc run --restart`) at the first accepted step at or after "
          "every multiple of this simulated time; a run stopped by SIGINT/SIGTERM writes one "
          "anyway.", unit="s", default=OPTIONAL, check=POSITIVE),
    Field("checkpoint_file", STRING, "Checkpoint file (latest state only, replaced "
          "atomically).", default=Computed(lambda root: None, "<output file stem>"
                                                                  ".checkpoint.h5")),
    Field("fields", FIELDS, "Field output for ParaView: the nodal positions and, per element, "
          "the mean det J and Green-Lagrange strain norm, at t = 0, every N accepted steps "
          "and the last, into /fields of the result file, with `<file stem>.xdmf` beside it "
          "(a time series ParaView opens). Omitted: no fields.", default=OPTIONAL),
))

# --------------------------------------------------------------- [parallel]
PARALLEL = Table(fields=(
    Field("partition", STRING, "How the elements are distributed over the MPI ranks: "
          "'blocks' (the elements of every body split into contiguous ranges of element ids: "
          "what the generated structured meshes want, their ids run along the mesh) or "
          "'graph' (the element dual graph, elements adjacent when they share an edge "
          "(plates) or a node (beams), partitioned by PETSc's MatPartitioning: PT-Scotch "
          "unless -ancf_partition_mat_partitioning_type names another partitioner of the "
          "PETSc build). The results do not depend on it (to round-off); the run summary "
          "and the result file report it (partition, partitioner, edge_cut, "
          "dual_graph_edges, ghost_fraction_max, ghost_fraction_total). On one rank "
          "nothing is partitioned.", default="blocks", check=one_of("blocks", "graph")),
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
    Section("parallel", "table", PARALLEL, "Distribution over MPI ranks.",
            if_absent="defaults"),
    Section("output", "table", OUTPUT, "Result file.", if_absent="defaults"),
)
"""Top-level sections, in validation order (``scene`` first: defaults use it)."""

__all__ = ["SECTIONS", "JOINT_TYPES", "CONSTRAINED_METHODS"]
