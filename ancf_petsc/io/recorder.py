"""The observer of a run: probe values into the result stream, progress, and clean stops.

Every integrator calls ``observer(t, x, v)`` on every rank at t = 0 and after every accepted
step. :class:`ProbeRecorder` evaluates the probes there (collective: every rank), keeps every
``every``-th row and the last one, hands the rows to the :class:`~.stream.ResultStream` on
rank 0, draws the progress bar and asks :class:`~.interrupt.StopRequests` whether all ranks
must stop (raising :class:`~.interrupt.RunInterrupted` on every rank at the same step).
With an ``energy`` account (:class:`ancf_petsc.energy.EnergyAccount`, ``[output] energy``) it
is evaluated at every call (its work integrals need every accepted step) and recorded with
the probes as ``/energy/<quantity>`` (unit J). With a ``momentum`` account
(:class:`ancf_petsc.momentum.MomentumAccount`, ``[output] momentum``) the momenta of every
observed state go to ``/momentum/{linear, angular}``: a function of the state, kept for the
last unrecorded state (and in a checkpoint) like the probe values.
"""

from __future__ import annotations

import sys

import numpy as np

from .interrupt import RunInterrupted
from .results import probe_attributes


class ProbeRecorder:
    """Observer recording probe values every ``every`` accepted steps (and the last).

    ``stream`` is the run's :class:`~.stream.ResultStream` on rank 0; without one the rows
    are kept in memory (:meth:`arrays`) unless ``memory`` is False (the other ranks of a
    run); ``stop`` is the run's :class:`~.interrupt.StopRequests` (None: no stop checks);
    ``fields`` an optional :class:`~.fields.FieldRecorder` called with every observed state;
    ``energy`` an energy account called as ``energy(t, x, v)`` (None: no energies);
    ``momentum`` a momentum account, called the same way (None: no momenta).
    """

    def __init__(self, model, every: int = 1, progress=None, stream=None, stop=None,
                 memory: bool = True, fields=None, energy=None, momentum=None):
        self.model, self.every, self.progress = model, max(1, int(every)), progress
        self.fields = fields
        self.stream, self.stop = stream, stop
        self.probes = list(model.probes)
        self.calls = 0                 # observer calls: t = 0 and every accepted step
        self.t_first = self.t_last = None
        self.recorded = 0              # rows recorded
        self._last = None              # t of an observed state not yet recorded
        self._x_last = None            # its coordinates (probes are evaluated on kept rows only)
        self._last_values = None       # or its probe values, restored from a checkpoint
        self._memory = ([], [], [], []) if stream is None and memory else None
        self.energy = energy
        self._e_last = {}              # the energies of the state not yet recorded
        self.momentum = momentum
        self._m_last = {}              # the momenta of the state not yet recorded
        self.checkpoints = None        # the run's io.checkpoint.Checkpoints, if any
        if stream is not None:
            stream.add_series("time")
            for p in self.probes:
                stream.add_series(f"probes/{p.name}", len(p.columns), probe_attributes(p))
            if energy is not None:
                from ..energy import QUANTITIES
                for name, doc in QUANTITIES.items():
                    stream.add_series(f"energy/{name}", None, {"unit": "J", "description": doc})
            if momentum is not None:
                from ..momentum import SERIES
                for name, (unit, doc) in SERIES.items():
                    cols = momentum.columns[name]
                    stream.add_series(f"momentum/{name}", len(cols), {
                        "unit": unit, "description": doc, "columns": cols,
                        "about": [0.0, 0.0, 0.0][: len(momentum.columns["linear"])],
                        "total_mass": momentum.total_mass})

    def __call__(self, t, x, v=None):
        keep = self.calls % self.every == 0
        self.calls += 1
        if self.t_first is None:
            self.t_first = t
        self.t_last = t
        # energies at every call (collective: the work integrals need every accepted step)
        energies = self.energy(t, x, v) if self.energy is not None else {}
        momenta = self.momentum(t, x, v) if self.momentum is not None else {}   # collective
        if keep:                                # probes only on the rows kept
            self._record(t, self.model.probe_values(x), energies, momenta)  # collective
            self._last = None
        else:                                   # the last state, for finish()
            if self._x_last is None:
                self._x_last = x.duplicate()
            x.copy(self._x_last)
            self._last, self._last_values, self._e_last = t, None, energies
            self._m_last = momenta
        if self.fields is not None:
            self.fields(t, x, v)                # collective
        if self.progress is not None:
            self.progress(t)
        if self.checkpoints is not None:
            self._checkpoint(self.checkpoints.after_step, t)    # collective
        if self.stop is not None:
            try:
                self.stop.check()               # collective; may raise RunInterrupted
            except RunInterrupted as exc:       # a signal: the state to continue from
                if self.checkpoints is not None and exc.signum is not None:
                    problem = self.checkpoints.write(t)
                    if problem:
                        print(f"ancf-petsc: {problem}", file=sys.stderr)
                raise

    def _checkpoint(self, write, t):
        problem = write(t)
        if problem and self.stop is not None:
            self.stop.fail(problem)

    def checkpoint_state(self) -> dict:
        """What a restarted run needs to record the same rows (the rows are the stream's)."""
        state = {"calls": self.calls, "t_first": self.t_first, "t_last": self.t_last,
                 "recorded": self.recorded, "last_t": self._last,
                 "last_values": None if self._last is None else self._last_probes(),
                 "last_momentum": (None if self._last is None or self.momentum is None
                                   else {k: np.asarray(m) for k, m in self._m_last.items()})}
        if self.energy is not None:                       # collective
            state["energy"] = self.energy.checkpoint_state()
            state["last_energies"] = dict(self._e_last) if self._last is not None else None
        if self.fields is not None:
            state["fields"] = self.fields.checkpoint_state()
        return state

    def restore_state(self, state: dict):
        self.calls, self.recorded = int(state["calls"]), int(state["recorded"])
        self.t_first, self.t_last = state["t_first"], state["t_last"]
        self._last = state["last_t"]
        self._last_values = (None if state["last_t"] is None
                             else np.asarray(state["last_values"]))
        self._m_last = {k: np.asarray(m) for k, m in
                        (state.get("last_momentum") or {}).items()}
        if self.energy is not None:
            if "energy" not in state:
                raise ValueError("the checkpoint holds no energy account (written with "
                                 "output.energy = false): restart with output.energy = false")
            self.energy.restore_state(state["energy"])
            self._e_last = {k: float(v) for k, v in (state["last_energies"] or {}).items()}
        if self.fields is not None:
            if "fields" not in state:
                raise ValueError("the checkpoint holds no field snapshots (written without "
                                 "output.fields): restart without output.fields")
            self.fields.restore_state(state["fields"])

    def _last_probes(self):
        """Probe values of the last unrecorded state (collective)."""
        if self._last_values is not None:                 # restored from a checkpoint
            return self._last_values
        return self.model.probe_values(self._x_last)

    def _record(self, t, vals, energies=None, momenta=None):
        self.recorded += 1
        energies, momenta = energies or {}, momenta or {}
        if self._memory is not None:
            self._memory[0].append(t)
            self._memory[1].append(vals)
            self._memory[2].append(energies)
            self._memory[3].append(momenta)
            return
        if self.stream is None or (self.stop is not None and self.stop.failure):
            return
        row = {"time": t}
        row.update({f"energy/{k}": e for k, e in energies.items()})
        row.update({f"momentum/{k}": m for k, m in momenta.items()})
        for k, p in enumerate(self.probes):
            row[f"probes/{p.name}"] = vals[k, : len(p.columns)]
        try:
            self.stream.append(row)
        except OSError as exc:                  # e.g. the disk is full: stop every rank
            if self.stop is None:
                raise
            self.stop.fail(f"writing {self.stream.path} failed: {exc}")

    def finish(self):
        """Record the last observed state if it was not (``every`` > 1). Collective."""
        if self._last is not None:
            self._record(self._last, self._last_probes(), self._e_last, self._m_last)
            self._last = self._last_values = None
        if self._x_last is not None:
            self._x_last.destroy()
            self._x_last = None
        if self.fields is not None:
            self.fields.finish()                # collective

    @property
    def steps_accepted(self) -> int:
        """Accepted steps observed (the observer is also called at t = 0)."""
        return max(0, self.calls - 1)

    def arrays(self) -> tuple[np.ndarray, dict]:
        """In-memory recording (no stream): times (nt) and {probe: (nt, len(columns))}."""
        t = np.asarray(self._memory[0])
        width = max((len(p.columns) for p in self.probes), default=0)
        v = np.asarray(self._memory[1], dtype=float).reshape(len(t), len(self.probes), width)
        return t, {p.name: v[:, k, : len(p.columns)] for k, p in enumerate(self.probes)}

    def energies(self) -> dict:
        """In-memory recording with an energy account: {quantity: (nt,)} (J)."""
        rows = self._memory[2]
        return {k: np.array([r[k] for r in rows]) for k in (rows[0] if rows else {})}

    def momenta(self) -> dict:
        """In-memory recording with a momentum account: {"linear": (nt, d), "angular":
        (nt, 3 or 1)}."""
        rows = self._memory[3]
        return {k: np.array([r[k] for r in rows]) for k in (rows[0] if rows else {})}
