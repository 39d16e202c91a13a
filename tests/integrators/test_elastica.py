"""A slender cantilever (L/h = 50) to the elastica at k = PL²/EI = 10, statically, as a new user
runs it: the scene's defaults (full Newton steps, ``basic`` line search) and no options. With
SNES's backtracking line search this crawled through hundreds of rejected load steps (issue
11); the default must take every load step at once and land on the inextensible elastica."""

import json

import h5py
import numpy as np
import pytest
from scipy.integrate import solve_bvp

from ancf_petsc.cli import main
from conftest import example, world

EI = 2.0e11 * 0.02 ** 4 / 12
SETS = ["bodies.beam.height=0.02", "bodies.beam.width=0.02", "bodies.beam.elements=20",
        f"loads.0.force=[0.0, 0.0, {-10.0 * EI!r}]"]


def elastica(k):
    """(horizontal, vertical) tip displacement / L: θ'' = −k cos θ, θ(0) = 0, θ'(1) = 0."""
    s = np.linspace(0.0, 1.0, 201)
    guess = np.vstack([0.5 * np.pi * s * (2 - s), np.pi * (1 - s)])
    sol = solve_bvp(lambda s, y: np.vstack([y[1], -k * np.cos(y[0])]),
                    lambda a, b: np.array([a[0], b[1]]), s, guess, tol=1e-10)
    th = sol.sol(np.linspace(0, 1, 4001))[0]
    return 1.0 - np.trapezoid(np.cos(th), dx=1 / 4000), np.trapezoid(np.sin(th), dx=1 / 4000)


@pytest.mark.parametrize("dt", [0.25, 5.0])
def test_static_elastica_with_the_defaults(capsys, shared_tmp, dt):
    out = shared_tmp / "elastica.h5"
    args = ["run", str(example("cantilever_static.toml")), "--out", str(out), "--quiet",
            "--set", f"integrator.dt={dt}"]
    for s in SETS:
        args += ["--set", s]
    assert main(args) == 0
    summary = json.loads(capsys.readouterr().out.strip().splitlines()[-1]) \
        if world().rank == 0 else None
    summary = world().bcast(summary)
    world().Barrier()
    assert summary["steps_rejected"] == 0
    assert summary["newton_iterations"] <= 6 * summary["steps_accepted"] + 12   # measured 110/20, 17/1
    with h5py.File(out) as f:
        tip = f["probes/tip"][-1]
    ux, uz = elastica(10.0)                    # (0.5550, 0.8106) L
    assert ux == pytest.approx(0.5550, abs=1e-4) and uz == pytest.approx(0.8106, abs=1e-4)
    # the ANCF beam is extensible and shear-deformable: measured 0.33 %, 0.17 % off
    assert 1.0 - tip[0] == pytest.approx(ux, rel=0.005)
    assert -tip[2] == pytest.approx(uz, rel=0.005)
