"""Energy accounting of a run (``[output] energy = true``): what the integrator adds or removes.

At t = 0 and after every accepted step (the observer's calls, :mod:`.io.recorder`):

    kinetic          T = ½ q̇ᵀ M q̇                                 (constant M, DESIGN §3)
    strain           U = Σ_el ∫ W(C) dV0   (the law table's energy density per point, every law
                     and form, `materials.laws`; numba kernels ``elastic_energy``)
    dissipated       D = ∫ Q_dᵀ q̇ dt  of the damping terms (Navier–Stokes eqs. 8–13,
                     Kelvin–Voigt eq. 7), ≥ 0
    external_work    W_ext = ∫ Q_extᵀ q̇ dt  of point loads, gravity and follower pressure
    constraint_work  W_c = ∫ λᵀ C_t dt  of the driving (rheonomic) constraints' reactions
    total            T + U + D − W_ext − W_c − (T + U)(0)

The work integrals are trapezoids over the accepted steps: ½(Q_n + Q_{n+1})ᵀ Δq for the force
terms, loads and damping (:mod:`.assembly.work`: exact for constant loads, the integrator's
own energy identity for the trapezoidal rule) and ½ h (P_n + P_{n+1}) for the power
P = λᵀ C_t of the driving constraints (:mod:`.integrators.constraint_power`). ``total`` is zero for the
exact motion; what is left measures the integrator's algorithmic energy (negative: numerical
dissipation, e.g. generalized-α with ρ∞ < 1) plus the O(h²) quadrature error of the work
integrals. All values in J, identical on every rank (each evaluation is collective).
"""

from __future__ import annotations

from .assembly.work import TermWork
from .integrators.constraint_power import ConstraintPower, rheonomic

__all__ = ["QUANTITIES", "EnergyAccount"]

QUANTITIES: dict[str, str] = {
    "kinetic": "kinetic energy T = 1/2 v^T M v",
    "strain": "strain energy U = sum of the elastic laws' energy densities W over the volume",
    "dissipated": "energy removed by the damping forces, integral of Q_d^T v dt (trapezoid)",
    "external_work": "work of point loads, gravity and pressure, integral of Q_ext^T v dt",
    "constraint_work": "work of the driving constraints' reactions, integral of "
                       "lambda^T C_t dt",
    "total": "kinetic + strain + dissipated - external_work - constraint_work - "
             "(kinetic + strain)(0): the integrator's algorithmic energy",
}
"""The series of ``/energy`` and their descriptions (unit J)."""


class EnergyAccount:
    """Energies of ``model`` along a run: call ``account(t, x, v)`` at t = 0 and after every
    accepted step (every rank); returns {quantity: value} (:data:`QUANTITIES`).

    Raises ValueError at construction if an internal term has no strain energy (a law without
    an energy density cannot be accounted for)."""

    def __init__(self, model):
        self.model = model
        internal = [t for t in model.terms if t.kind == "internal"]
        self.elastic = [t for t in internal if not t.needs_velocity]
        missing = [t.name for t in self.elastic if not hasattr(t, "strain_energy")]
        if missing:
            raise ValueError(f"energy accounting: no strain energy for term(s) {missing}")
        self.dissipation = TermWork(model, [t for t in internal if t.needs_velocity], +1.0)
        self.external = TermWork(model, [t for t in model.terms if t.kind == "external"], -1.0)
        driven = any(rheonomic(c) for c in model.constraints)
        self.power = ConstraintPower(model) if driven else None
        self.constraint_work = 0.0
        self._last = None                # (t, P) of the previous call
        self.e0 = None

    def __call__(self, t: float, x, v) -> dict:
        m = self.model
        kinetic = 0.0 if v is None else m.kinetic_energy(v)
        strain = m.strain_energy(x, self.elastic)
        dissipated = self.dissipation.advance(t, x, v)
        external = self.external.advance(t, x, v)
        if self.power is not None and v is not None:
            P = self.power(t, x, v)
            if self._last is not None:
                self.constraint_work += 0.5 * (t - self._last[0]) * (P + self._last[1])
            self._last = (t, P)
        if self.e0 is None:
            self.e0 = kinetic + strain
        total = kinetic + strain + dissipated - external - self.constraint_work - self.e0
        return {"kinetic": kinetic, "strain": strain, "dissipated": dissipated,
                "external_work": external, "constraint_work": self.constraint_work,
                "total": total}

    def checkpoint_state(self) -> dict:
        """What a restarted run needs to continue the account (collective): the work integrals
        with their previous states, E(0) and the previous constraint power."""
        from .integrators.checkpointing import StateLayout

        layout = StateLayout(self.model)
        return {"e0": self.e0, "constraint_work": self.constraint_work,
                "last_power": None if self._last is None else list(self._last),
                "dissipation": self.dissipation.checkpoint_state(layout),
                "external": self.external.checkpoint_state(layout)}

    def restore_state(self, state: dict):
        from .integrators.checkpointing import StateLayout

        layout = StateLayout(self.model)
        self.e0 = None if state["e0"] is None else float(state["e0"])
        self.constraint_work = float(state["constraint_work"])
        last = state["last_power"]
        self._last = None if last is None else (float(last[0]), float(last[1]))
        self.dissipation.restore_state(state["dissipation"], layout)
        self.external.restore_state(state["external"], layout)

    def destroy(self):
        self.dissipation.destroy()
        self.external.destroy()
        if self.power is not None:
            self.power.destroy()
