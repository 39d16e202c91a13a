"""The integrator backbone (issue 10): typed settings whose defaults live in the schema, the
method registry, the shared step controller and the reproducible collectives. Pure pieces,
collective-safe (every rank runs the same calls)."""

import math

import numpy as np
import pytest
from mpi4py import MPI

from ancf_petsc.integrators import METHODS, IntegrationError, integrator_class
from ancf_petsc.integrators.collectives import Collectives, fold_sums, reproducible_sum
from ancf_petsc.integrators.settings import method_settings
from ancf_petsc.integrators.step_control import StepController, first_step
from ancf_petsc.scene import SceneError
from ancf_petsc.scene.schema import INTEGRATOR


# ------------------------------------------------------------------ settings and registry
def test_every_schema_method_is_registered_and_importable():
    assert set(METHODS) == set(INTEGRATOR.variants)
    for name in METHODS:
        assert integrator_class(name).method == name
    with pytest.raises(ValueError, match="unknown integrator method 'rk4'"):
        integrator_class("rk4")


def test_settings_take_the_schema_defaults():
    s = method_settings({"method": "ts_alpha", "t_end": 1.0, "dt": 0.1})
    for f in INTEGRATOR.fields + INTEGRATOR.variants["ts_alpha"].fields:
        default = None if f.default.__class__.__name__ == "_Marker" else f.default
        if f.key not in ("method", "t_end", "dt"):
            assert getattr(s, f.key) == default, f.key
    assert s.tol is None and s.max_steps == 10_000_000
    # typed: attribute access, frozen, validated again on replace
    with pytest.raises(Exception):
        s.tol = 1.0
    assert s.replace(tol=1e-6).tol == 1e-6
    assert method_settings(s) is s


def test_settings_name_the_bad_key():
    with pytest.raises(SceneError) as e:
        method_settings({"method": "tlismni_hht", "t_end": 1.0, "dt": 0.1, "tol": 1e-6})
    assert e.value.key == "integrator.tol"
    with pytest.raises(SceneError) as e:
        method_settings({"method": "tlismni_hht", "t_end": 1.0})
    assert e.value.key == "integrator.dt"
    with pytest.raises(SceneError) as e:           # fixed-step ts_alpha needs dt
        method_settings({"method": "ts_alpha", "t_end": 1.0})
    assert e.value.key == "integrator.dt" and "tol" in str(e.value)
    assert method_settings({"method": "ts_alpha", "t_end": 1.0, "tol": 1e-6}).dt is None


# ------------------------------------------------------------------ step controller
def test_grid_landing_halving_and_growth():
    c = StepController("m", t_end=0.25, dt=0.1, grid=True, max_steps=100, max_halvings=3)
    assert c.n_grid == 3
    times = []
    t_new, h = c.trial()
    assert (t_new, h) == (0.1, 0.1)
    c.reject("x")                                   # retry with h/2 on the same interval
    assert c.trial() == (pytest.approx(0.05), pytest.approx(0.05))
    c.accept()
    times.append(c.t)
    assert c.trial() == (0.1, pytest.approx(0.05))  # lands exactly on the grid point
    c.accept()
    times.append(c.t)
    while not c.done:
        c.trial()
        c.accept()
        times.append(c.t)
    assert times[1] == 0.1 and times[-1] == 0.25 and np.all(np.diff(times) <= 0.1 + 1e-15)
    assert c.accepted == len(times) and c.rejected == 1


def test_grid_refuses_after_max_halvings_and_budget():
    c = StepController("m", t_end=1.0, dt=0.1, grid=True, max_steps=100, max_halvings=2)
    c.trial()
    c.reject("r1")
    c.trial()
    c.reject("r2")
    c.trial()
    with pytest.raises(IntegrationError, match=r"r3; step rejected, no halving below dt/2\^2"):
        c.reject("r3")
    with pytest.raises(IntegrationError, match="max_steps = 5 exhausted.*needs 10 steps"):
        StepController("m", t_end=1.0, dt=0.1, grid=True, max_steps=5)


def test_free_mode_caps_stretches_and_refuses():
    c = StepController("m", t_end=1.0, dt=0.3, grid=False, max_steps=4, dt_max=0.5, dt_min=1e-3)
    assert c.trial(2.0) == (0.5, 0.5)                      # capped by dt_max
    c.accept(0.4996)
    t_new, h = c.trial()                                     # 0.9996 is within 0.1 %: t_end
    assert t_new == 1.0 and h == pytest.approx(0.5)
    c.reject("too large", 0.5)                               # retried with h/2
    assert c.trial() == (pytest.approx(0.75), pytest.approx(0.25))
    c.reject("again", 0.5)
    c.trial()
    c.accept(1.0)
    assert c.attempts == 4 and not c.done
    with pytest.raises(IntegrationError, match="max_steps = 4 exhausted.*last rejection: again"):
        c.trial()
    c2 = StepController("m", t_end=1.0, dt=0.3, grid=False, max_steps=10, dt_min=0.1)
    c2.trial()
    with pytest.raises(IntegrationError, match="below dt_min = 0.1 after: r"):
        c2.reject("r", 0.1)


def test_first_step_from_the_initial_accelerations():
    coll = Collectives(MPI.COMM_SELF)
    h = first_step(coll, t_end=1.0, dt_max=None, tol=1e-6, x=np.array([0.4, 0.0]),
                   a=np.array([0.0, 9.81]))
    assert h == pytest.approx(0.5 * math.sqrt(2e-6 / 9.81))
    assert first_step(coll, 1.0, 0.01, 1e-6, np.zeros(2), np.zeros(2)) == 0.01


# ------------------------------------------------------------------ reproducible sums
def test_fold_sums_are_exact_and_order_independent():
    rng = np.random.default_rng(1)
    x = rng.standard_normal(1000) * 10.0 ** rng.integers(-8, 8, 1000)
    M, n = np.abs(x).max(), x.size
    whole = reproducible_sum(x)
    for parts in (2, 3, 7):
        perm = rng.permutation(n)
        pieces = np.array_split(x[perm], parts)
        total = np.sum([fold_sums(p, M, n) for p in pieces], axis=0)
        s = 0.0
        for f in total:
            s += f
        assert s == whole                               # bitwise, any split and order
    assert whole == pytest.approx(math.fsum(x), rel=1e-15, abs=1e-15 * np.abs(x).sum())


def test_collective_sums_do_not_depend_on_the_rank_count():
    comm = MPI.COMM_WORLD
    x = np.linspace(-1.0, 1.0, 1001) ** 3 * 1e3 + np.pi
    mine = np.array_split(x, comm.size)[comm.rank]
    coll = Collectives(comm)
    assert coll.sum(mine) == reproducible_sum(x)
    assert coll.norm2(mine) == math.sqrt(reproducible_sum(x * x))
    assert coll.max(float(np.abs(mine).max())) == np.abs(x).max()
