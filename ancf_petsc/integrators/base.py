"""The one small interface every integrator implements, and its run statistics.

An integrator is constructed from a :class:`~ancf_petsc.model.Model` and the scene's
``[integrator]`` table (validated into typed settings, :mod:`.settings`) and offers
:meth:`Integrator.run`, which calls ``observer(t, x, v)`` (v is None for the static solver)
at t = 0 and after every accepted step on every rank, and returns :class:`RunStats`.
An exception raised by the observer (e.g. a request to stop) ends the run and propagates
unchanged. The scene's ``petsc_options`` are in PETSc's options database, under the
integrator's prefix, for the whole run. The methods are registered in :data:`ancf_petsc.integrators.METHODS`.

**Checkpoints.** During an observer call (after an accepted step) every integrator gives
its whole state with :meth:`Integrator.checkpoint_state` (collective; layout-independent
arrays, :mod:`.checkpointing`); :meth:`Integrator.restore_state` before :meth:`run` makes the
run continue from such a state, so that the steps, the observer calls and the counters are
those the uninterrupted run would have made. This class saves and restores the parts every
method shares (run counters, step sizes, wall time, the model's evaluation counters); each
method adds its own (``checkpoint_state`` calling ``super()``).
"""

from __future__ import annotations

import sys
import time
from abc import ABC, abstractmethod
from dataclasses import asdict, dataclass, field

from .checkpointing import model_counters, restore_model_counters
from .collectives import Collectives
from .settings import method_settings
from .solvers import (release_substructured, run_options, scoped_options, solver_switch,
                      substructured_interface)


class IntegrationError(RuntimeError):
    """A failed integration, naming the time, the step size and the reason."""

    def __init__(self, method: str, t: float, dt: float, reason: str):
        self.method, self.t, self.dt, self.reason = method, t, dt, reason
        super().__init__(f"{method}: integration failed at t = {t:.6g} s with step {dt:.3g} s: {reason}")


def unexpected(exc: BaseException) -> bool:
    """True for an exception that is neither an integration failure nor a requested stop
    (:class:`~ancf_petsc.io.interrupt.RunInterrupted`): a bug, or an error of one rank."""
    from ..io.interrupt import find_interruption

    return not isinstance(exc, IntegrationError) and find_interruption(exc) is None


@dataclass
class RunStats:
    """Counters reported in the JSON summary and the HDF5 attributes (DESIGN §6)."""

    method: str
    ranks: int
    wall_time_s: float = 0.0
    cpu_time_s: float = 0.0            # process CPU time of the integration (max over ranks)
    steps_accepted: int = 0
    steps_rejected: int = 0
    force_evaluations: int = 0
    jacobian_evaluations: int = 0
    outer_iterations: int = 0
    newton_iterations: int = 0
    t_final: float = 0.0
    inner_loop_calls: int = 0          # TLISMNI inner-loop solves (eqs. 18, 19, 17)
    repartitions: int = 0              # coordinate re-partitionings after the first
    stiff_steps: int = 0               # accepted steps with the stiffness flag set (Adams)
    stiffness_history: list = field(default_factory=list)
    """[t, flag, stiff components] at t = 0 and at every change of the stiffness flag or of
    the number of stiff components (TLISMNI/Adams)."""
    step_size_min: float = 0.0         # smallest / largest accepted step (from the observer)
    step_size_max: float = 0.0
    factorizations: int = 0            # sparse/dense matrix factorizations (all solvers)
    initial_residuals: list = field(default_factory=list)
    """[‖C‖∞, ‖C_q q̇ + C_t‖∞, ‖C_q q̈ − Q_c‖∞] of the consistent state at t = 0 (constrained
    scenes)."""

    def summary(self) -> dict:
        return asdict(self)


class _StepSizes:
    """Observer wrapper: smallest and largest positive step between observed times."""

    def __init__(self, user):
        self.user = user
        self.t_last = None
        self.h_min, self.h_max = float("inf"), 0.0

    def __call__(self, t, x, v=None):
        if self.t_last is not None and t > self.t_last:
            h = t - self.t_last
            self.h_min, self.h_max = min(self.h_min, h), max(self.h_max, h)
        self.t_last = t
        self.user(t, x, v)


class Integrator(ABC):
    """Base class: the model, the typed settings, the PETSc options prefix, the collectives."""

    method = "base"

    def __init__(self, model, settings, prefix: str = "ancf_"):
        self.model = model
        self.settings = method_settings(settings)
        if self.settings.method != self.method:
            raise ValueError(f"{type(self).__name__} got settings for {self.settings.method!r}")
        self.prefix = prefix
        self.comm = model.comm
        self.coll = Collectives(model.comm)
        self.parameters = self.settings.as_dict()
        self._restored = None          # a checkpoint_state() to continue from
        self._live = None              # (stats, step sizes, start, earlier wall/CPU time) while running
        self.newton_ksp = None         # the Newton solves' KSP during a run (solver_switch)

    def run(self, observer=None) -> RunStats:
        """Integrate; the wall and CPU times exclude the one-time JIT compilation (model.warm_up)."""
        self.model.warm_up()
        t0, c0 = time.perf_counter(), time.process_time()
        stats = RunStats(method=self.method, ranks=self.comm.getSize())
        observe = _StepSizes(observer or (lambda t, x, v=None: None))
        wall0 = cpu0 = 0.0
        if self._restored is not None:
            r = self._restored
            restore_model_counters(self.model, r["model"])
            for k, v in r["stats"].items():
                if k not in ("method", "ranks"):
                    setattr(stats, k, v)
            observe.t_last, observe.h_min, observe.h_max = r["step_sizes"]
            wall0, cpu0 = float(r["wall_time_s"]), float(r["cpu_time_s"])
        self._live = (stats, observe, (t0, c0), (wall0, cpu0))
        try:
            # the scene's petsc_options stay in the database for the whole run: solvers read
            # them at set-up and at every (re)factorization
            # (and the iterative solver's defaults, under the scene's and the command line's)
            with scoped_options(self.prefix, self.settings.petsc_options), \
                    scoped_options(self.prefix, run_options(self.model)):
                self._run(observe, stats)
        except Exception as exc:
            self._name_unexpected(exc)
            raise
        finally:
            switch = solver_switch(self.newton_ksp)
            dd = substructured_interface(self.newton_ksp)
            release_substructured(self.newton_ksp)  # the ranks' factors, the Neumann captures
            self.newton_ksp = None                 # not kept alive (with its factor) after the run
            if switch is not None:                 # the result says which solves were LU
                self.parameters["factorization_switch"] = switch
            if dd is not None:                     # ... and how the LDLᵀ was distributed
                self.parameters["substructuring"] = dd
            if observe.h_max > 0.0:
                stats.step_size_min, stats.step_size_max = observe.h_min, observe.h_max
            stats.force_evaluations = self.model.residual_calls
            stats.jacobian_evaluations = self.model.jacobian_calls
            stats.wall_time_s = wall0 + self.coll.max(time.perf_counter() - t0)
            stats.cpu_time_s = cpu0 + self.coll.max(time.process_time() - c0)
        return stats

    def _name_unexpected(self, exc: Exception):
        """An exception that is not an integration failure (a bug, or an error of one rank
        only) is named on stderr by every rank that raises it, before the collectives that
        end the run: if the other ranks did not raise it, those wait for this rank forever
        (the test harness's watchdog then shows where), and this line says why."""
        if unexpected(exc):
            print(f"ancf-petsc: rank {self.comm.getRank()}: {type(exc).__name__} in "
                  f"{self.method}: {exc}", file=sys.stderr, flush=True)

    def inverted(self, t: float, x) -> str | None:
        """Why the coordinates ``x`` (a Vec) at time t are not a physical state, or None: an
        element with det J ≤ 0 at a quadrature point (turned inside out), non-finite
        coordinates, or a principal stretch outside the law's ``stretch_range``
        (:meth:`ancf_petsc.model.Model.inadmissible_element`). Collective; every method checks
        each step it accepts and rejects the step (retried with a smaller one) or, where no
        smaller step is allowed, stops the run with this message."""
        if not any(hasattr(term, "extremes") for term in self.model.terms):
            return None
        hit = self.model.inadmissible_element(x)
        if hit is None:
            return None
        body, el, kind, value, bound = hit
        if kind == "inverted":
            what = ("has non-finite coordinates (NaN/Inf)" if value != value else
                    f"inverted (det J = {value:.3g} <= 0 at a quadrature point)")
        else:
            b = next(b for b in self.model.bodies if b.name == body)
            side = "<" if kind == "compressed" else ">"
            digits = next(d for d in (6, 9, 12, 17) if f"{value:.{d}g}" != f"{bound:.{d}g}"
                          or d == 17)             # enough digits to tell them apart
            what = (f"{kind} beyond the range of law '{b.material['law']}' (principal "
                    f"stretch {value:.{digits}g} {side} {bound:.{digits}g} = materials."
                    f"{b.table['material']}.stretch_range[{int(side == '>')}])")
        return f"element {el} of body '{body}' {what} at t = {t:.6g} s"

    # ------------------------------------------------------------------ checkpoints
    def checkpoint_state(self) -> dict:
        """The state to continue from (collective; call it from the observer). Subclasses add
        their own parts to this dict."""
        stats, observe, (t0, c0), (wall0, cpu0) = self._live
        return {"method": self.method, "ranks": self.comm.getSize(), "stats": asdict(stats),
                "model": model_counters(self.model),
                "step_sizes": [observe.t_last, observe.h_min, observe.h_max],
                "wall_time_s": wall0 + self.coll.max(time.perf_counter() - t0),
                "cpu_time_s": cpu0 + self.coll.max(time.process_time() - c0)}

    def restart_caveat(self) -> str | None:
        """Why a restart of these settings is not bit for bit (None: it is)."""
        return None

    def checkpoint_refusal(self) -> str | None:
        """Why these settings cannot be checkpointed at all (None: they can)."""
        return None

    def restore_state(self, state: dict) -> None:
        """Make the next :meth:`run` continue from ``state`` (a :meth:`checkpoint_state`,
        possibly written on another number of ranks) instead of starting at t = 0: the
        observer is next called after the first step that follows."""
        if state.get("method") != self.method:
            raise ValueError(f"a checkpoint of {state.get('method')!r} cannot restart "
                             f"{self.method!r}")
        self._restored = state

    def consistent_start(self, core, q0, v0, stats):
        """The consistent state at t = 0 from the TLISMNI core, with the initial velocities
        made consistent as the settings ask (``initial_velocity``); records its residuals."""
        st = core.start_state(0.0, q0, v0, self.settings.initial_velocity)
        if core.m:
            stats.initial_residuals = [float(r) for r in core.residuals(0.0, st.q, st.qdot,
                                                                         st.qddot)]
        return st

    @staticmethod
    def _record_start(ss, stats):
        """The t = 0 residuals of a state-space evaluator's first (consistent) state."""
        core, st = ss.core, ss.state
        if core.m:
            stats.initial_residuals = [float(r) for r in core.residuals(0.0, st.q, st.qdot,
                                                                         st.qddot)]

    @abstractmethod
    def _run(self, observer, stats: RunStats):
        """Integrate from t = 0 to t_end, filling ``stats``."""
