"""Checkpoint files: the latest state of a run, to continue it (``ancf-petsc run --restart``).

A checkpoint is written by rank 0 (the state is gathered first, every rank taking part) to
``<out stem>.checkpoint.h5`` beside the result (``[output] checkpoint_file`` overrides), at
the first accepted step at or after every multiple of ``[output] checkpoint_every``
simulated seconds and when a run is stopped by SIGINT or SIGTERM. It holds the latest state
only and is written **atomically**: to a temporary file in the same directory, then
``os.replace`` onto the checkpoint path, so a kill at any moment leaves either the previous
checkpoint or the new one, never a half-written file.

Layout: file attributes ``format`` (:data:`FORMAT`), ``version``, ``method``, ``t``,
``ranks``, ``scene_hash`` (:func:`scene_hash`), ``scene_text``, ``created`` and the package
and PETSc versions; ``/state``: the integrator's and the recorder's state
(``checkpoint_state()`` dicts) as a JSON attribute ``tree`` in which every array is a
reference ``{"__array__": k}`` to the dataset ``/state/k``; ``/series/<name>``: every row
recorded so far (``/time``, ``/probes/<name>``, ...), so that a restarted run's result holds
the whole history.

A restart must use the same scene: :func:`scene_hash` is the SHA-256 of the validated scene
without ``integrator.t_end``, the ``[output]`` table (a run may be continued beyond its
first t_end, into another result file) and the ``[parallel]`` table (the state does not
depend on the partition, as it does not on the number of ranks); anything else (a
material, a step size, a PETSc option) makes :func:`read_checkpoint` refuse the checkpoint with a :class:`CheckpointError`
naming what differs (the CLI exits 2).
"""

from __future__ import annotations

import copy
import datetime
import hashlib
import json
import math
import os
import tempfile

import numpy as np

FORMAT = "ancf_petsc checkpoint"
VERSION = 1

__all__ = ["CheckpointError", "checkpoint_path", "scene_hash", "write_checkpoint",
           "read_checkpoint", "Checkpoints"]


class CheckpointError(Exception):
    """A checkpoint that cannot be used (missing, unreadable, another scene, ...)."""


def checkpoint_path(out: str, output: dict) -> str:
    """``[output] checkpoint_file``, else ``results/x.h5`` -> ``results/x.checkpoint.h5``."""
    if output.get("checkpoint_file"):
        return output["checkpoint_file"]
    stem, ext = os.path.splitext(out)
    return f"{stem}.checkpoint{ext or '.h5'}"


def _hashed_part(data: dict) -> dict:
    d = copy.deepcopy({k: v for k, v in data.items() if k not in ("output", "parallel")})
    d.get("integrator", {}).pop("t_end", None)
    return d


def scene_hash(scene) -> str:
    """SHA-256 of the validated scene without integrator.t_end, [output] and [parallel]."""
    text = json.dumps(_hashed_part(scene.data), sort_keys=True, default=repr)
    return hashlib.sha256(text.encode()).hexdigest()


def _differences(a, b, path="") -> list[str]:
    """Dotted keys where two validated scene trees differ (for the refusal message)."""
    if isinstance(a, dict) and isinstance(b, dict):
        out = []
        for k in sorted(set(a) | set(b), key=str):
            out += _differences(a.get(k), b.get(k), f"{path}.{k}" if path else str(k))
        return out
    if isinstance(a, list) and isinstance(b, list) and len(a) == len(b):
        return [d for i, (x, y) in enumerate(zip(a, b)) for d in _differences(x, y, f"{path}.{i}")]
    return [] if a == b else [path or "<scene>"]


# ------------------------------------------------------------------ the tree of a state
def _split(tree, arrays):
    """The tree with every numpy array replaced by a reference into ``arrays``."""
    if isinstance(tree, np.ndarray):
        arrays.append(tree)
        return {"__array__": len(arrays) - 1}
    if isinstance(tree, dict):
        return {str(k): _split(v, arrays) for k, v in tree.items()}
    if isinstance(tree, (list, tuple)):
        return [_split(v, arrays) for v in tree]
    if isinstance(tree, (np.integer, np.bool_)):
        return tree.item()
    if isinstance(tree, np.floating):
        return float(tree)
    return tree


def _join(tree, group):
    if isinstance(tree, dict):
        if set(tree) == {"__array__"}:
            return group[str(tree["__array__"])][()]
        return {k: _join(v, group) for k, v in tree.items()}
    if isinstance(tree, list):
        return [_join(v, group) for v in tree]
    return tree


def write_checkpoint(path: str, state: dict, series: dict, scene, t: float, ranks: int):
    """Write the checkpoint atomically (rank 0 only). Raises OSError."""
    import h5py
    from petsc4py import PETSc

    from .. import __version__

    d = os.path.dirname(os.path.abspath(path))
    os.makedirs(d, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=".ckpt-", suffix=".h5", dir=d)
    os.close(fd)
    try:
        arrays: list = []
        tree = _split(state, arrays)
        with h5py.File(tmp, "w") as f:
            f.attrs.update({"format": FORMAT, "version": VERSION,
                            "method": state["integrator"]["method"],
                            "t": float(t), "ranks": int(ranks), "scene_hash": scene_hash(scene),
                            "scene_text": scene.text,
                            "scene_data": json.dumps(_hashed_part(scene.data), default=repr),
                            "created": datetime.datetime.now(datetime.timezone.utc).isoformat(),
                            "ancf_petsc_version": __version__,
                            "petsc_version": ".".join(map(str, PETSc.Sys.getVersion()))})
            g = f.create_group("state")
            g.attrs["tree"] = json.dumps(tree)
            for k, a in enumerate(arrays):
                g.create_dataset(str(k), data=np.asarray(a))
            s = f.create_group("series")
            for name, rows in series.items():
                s.create_dataset(name, data=np.asarray(rows, dtype=np.float64))
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.remove(tmp)
        raise


def read_checkpoint(path: str, scene) -> tuple[dict, dict, dict]:
    """(state, series, attributes) of the checkpoint at ``path`` for ``scene``; raises
    :class:`CheckpointError` saying why it cannot be used."""
    import h5py

    where = f"checkpoint {path!r}"
    if not os.path.exists(path):
        raise CheckpointError(f"{where} not found")
    if not os.path.isfile(path):
        raise CheckpointError(f"{where} is not a regular file")
    try:
        with h5py.File(path, "r", locking=False) as f:
            attrs = dict(f.attrs)
            if attrs.get("format") != FORMAT:
                raise CheckpointError(f"{where} is not an ancf_petsc checkpoint (an HDF5 file "
                                      "without the checkpoint format attribute)")
            if int(attrs.get("version", -1)) != VERSION:
                raise CheckpointError(f"{where} has format version {attrs.get('version')}, "
                                      f"this ancf_petsc reads version {VERSION}")
            if attrs["scene_hash"] != scene_hash(scene):
                try:
                    diff = _differences(json.loads(attrs["scene_data"]),
                                        json.loads(json.dumps(_hashed_part(scene.data),
                                                              default=repr)))
                except (KeyError, ValueError):
                    diff = []
                said = (": " + ", ".join(diff[:8]) + (" ..." if len(diff) > 8 else "")
                        if diff else "")
                raise CheckpointError(f"{where} was written for another scene (only "
                                      f"integrator.t_end and [output] may change on a restart;"
                                      f" different{said or ' keys'})")
            state = _join(json.loads(f["state"].attrs["tree"]), f["state"])
            series = {name: f["series"][name][()] for name in _names(f["series"])}
    except CheckpointError:
        raise
    except (OSError, KeyError, ValueError) as exc:
        raise CheckpointError(f"{where} cannot be read ({exc}): it is damaged or not a "
                              "checkpoint") from None
    t, t_end = float(attrs["t"]), scene.data["integrator"]["t_end"]
    if not t < t_end * (1.0 - 1e-12):
        raise CheckpointError(f"{where} is at t = {t:.9g} s, not before integrator.t_end = "
                              f"{t_end:g} s: nothing left to integrate (raise t_end to "
                              "continue the run)")
    return state, series, attrs


def _names(group, prefix=""):
    import h5py

    out = []
    for k, v in group.items():
        if isinstance(v, h5py.Group):
            out += _names(v, f"{prefix}{k}/")
        else:
            out.append(prefix + k)
    return out


# ------------------------------------------------------------------ during a run
class Checkpoints:
    """The checkpoints of one run: after every accepted step (:meth:`after_step`, called by
    the recorder on every rank) and at a clean stop (:meth:`write`). Collective.

    ``every`` simulated seconds (None: on a stop only); ``integ`` and ``recorder`` give the
    state (``checkpoint_state()``); ``stream`` (rank 0) the recorded rows; ``t0`` the time
    the run starts at (a restart's)."""

    def __init__(self, path, every, integ, recorder, stream, scene, comm, t0=0.0):
        self.path, self.every = path, every
        self.integ, self.recorder, self.stream, self.scene = integ, recorder, stream, scene
        self.comm = comm
        self.next = (math.floor(t0 / every * (1 + 1e-12)) + 1) * every if every else math.inf
        self.written = 0
        self.t_last = None

    def after_step(self, t: float) -> str | None:
        """Write when t has reached the next multiple of ``every``; returns why a write
        failed (rank 0), else None."""
        if not t >= self.next * (1.0 - 1e-12):
            return None
        while self.next <= t * (1.0 + 1e-12):
            self.next += self.every
        return self.write(t)

    def write(self, t: float) -> str | None:
        """Gather the state and write it; returns None or (rank 0) why it failed. Nothing is
        written before the first step (a restart from t = 0 is a new run)."""
        if self.recorder.calls <= 1:
            return None
        refused = self.integ.checkpoint_refusal()
        if refused:
            return f"no checkpoint written: {refused}"
        state = {"integrator": self.integ.checkpoint_state(),
                 "recorder": self.recorder.checkpoint_state()}
        problem = None
        if self.comm.rank == 0:
            try:
                self.stream.flush()
                write_checkpoint(self.path, state, self.stream.snapshot(), self.scene, t,
                                 self.comm.size)
            except OSError as exc:
                problem = f"writing the checkpoint {self.path} failed: {exc}"
        problem = self.comm.bcast(problem)
        if problem is None:
            self.written += 1
            self.t_last = t
        return problem
