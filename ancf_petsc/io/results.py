"""HDF5 results that say how they were made (DESIGN §6).

Layout of a run's result: ``/time`` (nt), ``/probes/<name>`` (nt × k, attributes ``columns``,
``quantity``, ``node``, ``unit``), ``/integrator/<key>`` (the integrator's step log, if any),
``/energy/<quantity>`` and ``/momentum/{linear, angular}`` (``[output] energy``, ``momentum``),
and file attributes: every key of the run summary (among them the element partition's:
``partition``, ``partitioner``, ``edge_cut``, ``dual_graph_edges``, ``ghost_fraction_max``,
``ghost_fraction_total``, :func:`..assembly.mesh_partition.partition_report`),
``summary_json``, ``complete`` (true;
false with a ``reason`` in a partial file, :mod:`.stream`), the provenance
(:func:`provenance_attributes`: ``scene_text`` with its overrides, ``scene_source``,
``scene_overrides``, ``command``, versions, BLAS threads per rank, creation time) and ``integrator_parameters``.
A run streams its rows to a partial file moved into place when complete (:mod:`.stream`);
:func:`write_hdf5` writes a small result at once (``modes``) through a temporary file in the
target directory, so an earlier result is never left half-overwritten.
"""

from __future__ import annotations

import datetime
import json
import os
import shlex
import sys
import tempfile

import numpy as np


def provenance_attributes(scene, command: str | None = None) -> dict:
    """How a result was made: scene text (with the overrides), source, command (default: this
    process's), versions."""
    from petsc4py import PETSc

    from .. import __version__
    from ..threads import blas_threads

    return {"scene_text": scene.text, "scene_source": str(scene.source),
            "scene_overrides": json.dumps(list(scene.overrides)),
            "command": command or shlex.join(sys.argv),
            "ancf_petsc_version": __version__,
            "petsc_version": ".".join(map(str, PETSc.Sys.getVersion())),
            "blas_threads_per_rank": blas_threads(),
            "created": datetime.datetime.now(datetime.timezone.utc).isoformat()}


def summary_attributes(summary: dict) -> dict:
    """The run summary as attributes: one per key (lists and dicts as JSON), and
    ``summary_json``."""
    out = {k: json.dumps(v) if isinstance(v, (list, dict)) else v for k, v in summary.items()
           if v is not None}
    out["summary_json"] = json.dumps(summary)
    return out


def probe_attributes(probe) -> dict:
    """Attributes of ``/probes/<name>``."""
    return {"columns": list(probe.columns), "quantity": probe.quantity, "node": probe.node,
            "unit": probe.unit}


def write_attributes(obj, attrs: dict):
    """Set HDF5 attributes of a file, group or dataset."""
    for k, v in attrs.items():
        obj.attrs[k] = v


HDF5_SIGNATURE = b"\x89HDF\r\n\x1a\n"


def _is_hdf5(path: str) -> bool:
    """Whether ``path`` starts with the HDF5 signature (at 0 or a user-block offset 512·2^k)."""
    try:
        size = os.path.getsize(path)
        with open(path, "rb") as f:
            offset = 0
            while offset + 8 <= size:
                f.seek(offset)
                if f.read(8) == HDF5_SIGNATURE:
                    return True
                offset = 512 if offset == 0 else 2 * offset
    except OSError:
        return False
    return False


def check_output_path(path: str, *others: str) -> str | None:
    """Why the result file ``path`` (and the run's files ``others`` beside it) cannot be
    written, or None. Checked before any work: the directory is created if missing and
    written to (a temporary file, removed at once: permissions, read-only file systems and
    root alike); an existing file must be an HDF5 file with a write permission bit (no run
    overwrites a scene file given as ``--out`` by mistake, or a file made read-only)."""
    d = os.path.dirname(os.path.abspath(path))
    for p in (path,) + others:
        if os.path.isdir(p):
            return f"{p!r} is a directory"
        if os.path.exists(p):
            if not os.path.isfile(p):
                return f"{p!r} is not a regular file"
            if not _is_hdf5(p):
                return f"{p!r} exists and is not an HDF5 file (not overwritten)"
            if not os.stat(p).st_mode & 0o222:
                return f"{p!r} is read-only"
    try:
        os.makedirs(d, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=".ancf-write-test-", dir=d)
        os.close(fd)
        os.remove(tmp)
    except OSError as exc:
        return f"directory {d!r} is not writable ({exc.strerror or exc})"
    return None


def write_hdf5(path: str, datasets: dict, summary: dict, scene, extra_attrs: dict | None = None,
               command: str | None = None):
    """Datasets {name: (array, attrs)} plus the provenance attributes and ``complete = true``,
    written atomically (call on rank 0 only)."""
    import h5py

    d = os.path.dirname(os.path.abspath(path))
    os.makedirs(d, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=".tmp-", suffix=".h5", dir=d)
    os.close(fd)
    try:
        with h5py.File(tmp, "w") as f:
            for name, (arr, attrs) in datasets.items():
                ds = f.create_dataset(name, data=np.asarray(arr))
                write_attributes(ds, attrs)
            write_attributes(f, summary_attributes(summary))
            write_attributes(f, provenance_attributes(scene, command))
            write_attributes(f, extra_attrs or {})
            f.attrs["complete"] = True
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.remove(tmp)
        raise
