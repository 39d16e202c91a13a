"""Field output for ParaView: nodal positions and element measures as a time series.

``[output] fields = {every = N}`` records, at t = 0, every N-th accepted step and the last,
a **snapshot** of the whole model into the result file (DESIGN §6, :mod:`.stream`):

    /fields/time                   (nt)              the snapshot times (appended as the run goes)
    /fields/topology               (n_cells, npe)    global node ids of every ANCF element
                                                     (XDMF "Mixed" flat array for mixed cells)
    /fields/positions/<k>          (n_nodes, d)      nodal positions r (d = 2 or 3)
    /fields/det_J/<k>              (n_cells,)        mean det J of each element (= V/V₀)
    /fields/strain_norm/<k>        (n_cells,)        mean Frobenius norm of the Green–Lagrange
                                                     strain (:mod:`..kernels.measures`)

``<k>`` = ``000000``, ``000001``, ... Each snapshot is written whole, once, when it is taken,
followed by a flush (:meth:`.stream.ResultStream.write_snapshot`): a killed run keeps every
snapshot up to the last one written, and no snapshot waits in memory. One dataset per
snapshot (rather than one (nt, n_nodes, d) dataset read through XDMF hyperslabs) is what
generic XDMF readers read (meshio, the FEniCS convention) and what ParaView reads fastest.
Nodes of rigid bodies (their reference node) are points without cells. ``/fields`` carries
the attributes ``every``, ``cell_type`` and ``bodies`` (JSON: body -> [first, last + 1] cell).

Beside the result file, :func:`write_xdmf` writes ``<out stem>.xdmf``: an XDMF 3 temporal
collection with one grid per snapshot (geometry = that snapshot's positions, the same
topology, cell attributes ``det_J`` and ``strain_norm``, and the positions again as the node
vector ``position``), its HDF5 paths relative to the XDMF file and naming the *final* result
file. A complete run writes it after the result is moved into place; an incomplete run writes
``<stem>.partial.xdmf`` naming the partial file instead; ``python -m ancf_petsc.io.fields
FILE.h5`` (re)writes the XDMF of any result file (e.g. one left by a killed run).
"""

from __future__ import annotations

import json
import os
import sys
from xml.sax.saxutils import quoteattr

import numpy as np

CELL_TYPES = {"plate": ("Quadrilateral", 5), "beam3d": ("Polyline", 2), "beam2d": ("Polyline", 2)}
"""XDMF topology type and its "Mixed" code for each element family."""


def snapshot_name(k: int) -> str:
    return f"{k:06d}"


def xdmf_path(h5_path: str) -> str:
    """``results/x.h5`` -> ``results/x.xdmf`` (``x.partial.h5`` -> ``x.partial.xdmf``)."""
    return os.path.splitext(h5_path)[0] + ".xdmf"


def check_xdmf_path(path: str) -> str | None:
    """Why the XDMF file ``path`` cannot be (re)written, or None: a directory, or an existing
    file that is not an XDMF file (never overwritten)."""
    if os.path.isdir(path):
        return f"{path!r} is a directory"
    if os.path.exists(path):
        try:
            with open(path, "rb") as f:
                head = f.read(512)
        except OSError as exc:
            return f"{path!r} cannot be read ({exc.strerror or exc})"
        if b"<Xdmf" not in head:
            return f"{path!r} exists and is not an XDMF file (not overwritten)"
        if not os.stat(path).st_mode & 0o222:
            return f"{path!r} is read-only"
    return None


def topology(cells) -> tuple[str, np.ndarray]:
    """(XDMF topology type, array) of :meth:`Model.field_cells`: one cell type gives the
    (n_cells, npe) connectivity, several the XDMF "Mixed" flat array (code[, npe], nodes...)."""
    kinds = {CELL_TYPES[family][0] for _, family, _ in cells}
    if len(kinds) == 1:
        return kinds.pop(), np.concatenate([c for *_, c in cells]).astype(np.int64)
    flat = []
    for _, family, conn in cells:
        name, code = CELL_TYPES[family]
        head = [code, conn.shape[1]] if name == "Polyline" else [code]
        flat.append(np.hstack([np.tile(head, (len(conn), 1)), conn]).ravel())
    return "Mixed", np.concatenate(flat).astype(np.int64)


class FieldRecorder:
    """Snapshots every ``every`` observer calls (t = 0 included) and at :meth:`finish` the
    last observed state if it was not taken. Collective: every rank calls it with the same
    states; rank 0 writes through ``stream`` (None elsewhere, or to keep nothing). A write
    that fails (a full disk) stops the run through ``stop`` (:class:`~.interrupt.
    StopRequests`), as for the probe rows."""

    def __init__(self, model, every: int, stream=None, stop=None):
        self.model, self.every, self.stream = model, max(1, int(every)), stream
        self.stop = stop
        self.calls = 0
        self.snapshots = 0
        self._last = None                   # (t, copy of x) of a state not taken
        self.n_cells = sum(b.n_elements for b in model.bodies if not b.rigid)
        if stream is not None:
            cells = model.field_cells()             # the whole topology, on the writer only
            kind, topo = topology(cells)
            bounds, first = {}, 0
            for name, _, conn in cells:
                bounds[name] = [first, first + len(conn)]
                first += len(conn)
            stream.add_series("fields/time")
            stream.write_snapshot({"fields/topology": (topo, {"cell_type": kind})})
            g = stream.file["fields"]
            g.attrs["every"] = self.every
            g.attrs["cell_type"] = kind
            g.attrs["bodies"] = json.dumps(bounds)

    def __call__(self, t, x, v=None):
        keep = self.calls % self.every == 0
        self.calls += 1
        if keep:
            self._take(t, x)
            self._last = None
        else:
            if self._last is None:
                self._last = (t, x.duplicate())
            x.copy(self._last[1])
            self._last = (t, self._last[1])

    def checkpoint_state(self) -> dict:
        """What a restarted run needs to continue the snapshots (collective): the counters,
        the last state not taken (global coordinates) and, on rank 0, every snapshot written
        so far (the restarted run's result file holds them again: the whole history)."""
        from ..integrators.checkpointing import StateLayout

        state = {"calls": self.calls, "snapshots": self.snapshots,
                 "last_t": None if self._last is None else self._last[0]}
        if self._last is not None:
            state["last_x"] = StateLayout(self.model).gather(self._last[1].getArray(
                readonly=True))
        if self.stream is not None:
            g = self.stream.file["fields"]
            names = [f"{kind}/{key}" for kind in ("positions", "det_J", "strain_norm")
                     if kind in g for key in g[kind]]
            state["datasets"] = {f"fields/{n}": g[n][()] for n in names}
            state["times"] = {f"fields/{n}": float(g[n].attrs["time"]) for n in names}
        return state

    def restore_state(self, state: dict):
        """Continue from :meth:`checkpoint_state`; rank 0 writes the earlier snapshots."""
        self.calls, self.snapshots = int(state["calls"]), int(state["snapshots"])
        if state["last_t"] is not None:
            from ..integrators.checkpointing import StateLayout

            x = self.model.create_vec()
            x.setArray(StateLayout(self.model).scatter(state["last_x"]))
            self._last = (float(state["last_t"]), x)
        if self.stream is not None:
            datasets = state.get("datasets", {})
            taken = {k for k in datasets if k.startswith("fields/positions/")}
            if len(taken) != self.snapshots:
                raise ValueError(f"the checkpoint holds {len(taken)} field snapshots of "
                                 f"{self.snapshots}")
            times = state["times"]
            self.stream.write_snapshot({k: (np.asarray(a), {"time": times[k]})
                                        for k, a in datasets.items()})

    def finish(self):
        """Take the last observed state if it was not taken."""
        if self._last is not None:
            t, x = self._last
            self._take(t, x)
            x.destroy()
            self._last = None

    def _take(self, t, x):
        values = self.model.field_values(x)            # collective
        k = self.snapshots
        self.snapshots += 1
        if self.stream is None or values is None or (self.stop is not None
                                                      and self.stop.failure):
            return
        positions, measures = values
        key, at = snapshot_name(k), {"time": float(t)}
        try:
            self.stream.write_snapshot(
                {f"fields/positions/{key}": (positions, at),
                 f"fields/det_J/{key}": (measures[:, 0].copy(), at),
                 f"fields/strain_norm/{key}": (measures[:, 1].copy(), at)},
                {"fields/time": float(t)})
        except OSError as exc:                  # e.g. the disk is full: stop every rank
            if self.stop is None:
                raise
            self.stop.fail(f"writing the fields to {self.stream.path} failed: {exc}")


def _grid(k: int, t: float, ref: str, kind: str, topo_shape, n_nodes: int, dim: int,
          n_cells: int) -> str:
    key = snapshot_name(k)
    geo = "XYZ" if dim == 3 else "XY"
    if kind == "Mixed":
        topo = (f'<Topology TopologyType="Mixed" NumberOfElements="{n_cells}">'
                f'<DataItem Dimensions="{topo_shape[0]}" NumberType="Int" Precision="8" '
                f'Format="HDF">{ref}:/fields/topology</DataItem></Topology>')
    else:
        extra = f' NodesPerElement="{topo_shape[1]}"' if kind == "Polyline" else ""
        topo = (f'<Topology TopologyType="{kind}" NumberOfElements="{n_cells}"{extra}>'
                f'<DataItem Dimensions="{topo_shape[0]} {topo_shape[1]}" NumberType="Int" '
                f'Precision="8" Format="HDF">{ref}:/fields/topology</DataItem></Topology>')
    pos = (f'<DataItem Dimensions="{n_nodes} {dim}" NumberType="Float" Precision="8" '
           f'Format="HDF">{ref}:/fields/positions/{key}</DataItem>')
    cell = (lambda name: f'<Attribute Name="{name}" AttributeType="Scalar" Center="Cell">'
            f'<DataItem Dimensions="{n_cells}" NumberType="Float" Precision="8" Format="HDF">'
            f'{ref}:/fields/{name}/{key}</DataItem></Attribute>')
    return (f'      <Grid Name="step_{key}" GridType="Uniform">\n'
            f'        <Time Value="{t!r}"/>\n        {topo}\n'
            f'        <Geometry GeometryType="{geo}">{pos}</Geometry>\n'
            f'        {cell("det_J")}\n        {cell("strain_norm")}\n'
            f'        <Attribute Name="position" AttributeType="Vector" Center="Node">{pos}'
            f'</Attribute>\n      </Grid>\n')


def write_xdmf(h5_path: str, out: str | None = None) -> str | None:
    """Write the XDMF file (default :func:`xdmf_path`) of the field snapshots in the HDF5
    file ``h5_path`` (the snapshots whose time and three datasets are all present); its
    HDF5 references are ``h5_path`` relative to the XDMF file's directory. Returns the path
    written, or None if the file holds no fields. Written through a temporary file and
    renamed (an earlier XDMF file is replaced whole). The collection is named after the
    file's ``scene`` attribute."""
    import h5py

    out = out or xdmf_path(h5_path)
    with h5py.File(h5_path, "r", locking=False) as f:
        if "fields" not in f:
            return None
        g = f["fields"]
        name = str(f.attrs.get("scene", "ancf"))
        times = np.asarray(g["time"][:], dtype=float)
        kind = str(g.attrs["cell_type"])
        topo_shape = g["topology"].shape
        names = ("positions", "det_J", "strain_norm")
        n = 0
        while (n < len(times) and np.isfinite(times[n])
               and all(s in g and snapshot_name(n) in g[s] for s in names)):
            n += 1
        n_nodes, dim = (g["positions"][snapshot_name(0)].shape if n else (0, 3))
        n_cells = g["det_J"][snapshot_name(0)].shape[0] if n else 0
    ref = os.path.relpath(os.path.abspath(h5_path), os.path.dirname(os.path.abspath(out)))
    grids = "".join(_grid(k, float(times[k]), ref, kind, topo_shape, n_nodes, dim, n_cells)
                    for k in range(n))
    text = ('<?xml version="1.0"?>\n<Xdmf Version="3.0">\n  <Domain>\n'
            f'    <Grid Name={quoteattr(name)} GridType="Collection" CollectionType="Temporal">\n'
            f'{grids}    </Grid>\n  </Domain>\n</Xdmf>\n')
    tmp = f"{out}.tmp{os.getpid()}"
    with open(tmp, "w") as fh:
        fh.write(text)
    os.replace(tmp, out)
    return out


def main(argv=None) -> int:
    """``python -m ancf_petsc.io.fields FILE.h5 [OUT.xdmf]``: (re)write a result's XDMF."""
    argv = sys.argv[1:] if argv is None else argv
    if not 1 <= len(argv) <= 2:
        print(main.__doc__, file=sys.stderr)
        return 2
    out = argv[1] if len(argv) > 1 else xdmf_path(argv[0])
    problem = check_xdmf_path(out)
    if problem:
        print(f"error: {problem}", file=sys.stderr)
        return 2
    path = write_xdmf(argv[0], out)
    if path is None:
        print(f"error: {argv[0]!r} holds no /fields (run with [output] fields = {{every = N}})",
              file=sys.stderr)
        return 1
    print(path)
    return 0


if __name__ == "__main__":
    sys.exit(main())
