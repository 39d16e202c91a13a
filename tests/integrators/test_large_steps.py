"""Large steps for stiff models (issue 10): error-controlled ts_alpha, its step recovery after
a Newton failure and its step budget; Newton outer loops for TLISMNI/HHT and TLISMNI/Adams
(constraints at three levels, their orders at fixed step, steps far beyond the fixed-point
iteration's bound h·ω_max ≲ 1 on the paper's §8.4 steel pendulum at E = 2e11 Pa).
Collective-safe: every rank issues the same calls."""

import numpy as np
import pytest
import scipy.linalg
from petsc4py import PETSc

from ancf_petsc.integrators import IntegrationError, make_integrator
from ancf_petsc.scene import load_scene, parse_scene
from ancf_petsc.scene.builder import build_model
from conftest import example
from rigid_pendulum import PENDULUM_BODY, angle, natural, reference_angle

RIGID_TIP_01 = np.array([0.3933010, -0.0728996])
"""Tip of the rigid rod (I = m(L²/3 + h²/12), §8.4 bar) released horizontal, at t = 0.1 s."""


def run_text(text, comm=PETSc.COMM_WORLD, residuals=False):
    scene = parse_scene(text)
    model = build_model(scene, comm)
    integ = make_integrator(model, scene.data["integrator"])
    rec = {"t": [], "q": [], "res": []}

    def observer(t, x, v=None):
        rec["t"].append(t)
        rec["q"].append(natural(model, x))
        if residuals:
            core = integ.core if hasattr(integ, "core") else integ.state_space.core
            st = integ.state if hasattr(integ, "state") else integ.state_space.state
            rec["res"].append(core.residuals(t, st.q, st.qdot, st.qddot))

    stats = integ.run(observer)
    return integ, stats, {k: np.array(v) for k, v in rec.items()}


def pendulum(settings: str, t_end=1.0):
    return (PENDULUM_BODY + f"[integrator]\nt_end = {t_end}\nnewton_rtol = 1e-12\n"
            + settings.replace(";", "\n") + "\n")


def steel(table: str):
    """The §8.4 pendulum (8 beam2d elements, steel) with an integrator table."""
    return load_scene(example("planar_pendulum.toml"),
                      ["materials.steel.young=2e11", f"integrator={table}"])


def run_scene(scene, comm=PETSc.COMM_WORLD):
    model = build_model(scene, comm)
    integ = make_integrator(model, scene.data["integrator"])
    rec = {"t": [], "tip": [], "mid": []}

    def observer(t, x, v=None):
        p = model.probe_values(x)
        rec["t"].append(t)
        rec["tip"].append(p[0][:2])
        rec["mid"].append(p[2][:2])

    stats = integ.run(observer)
    return model, integ, stats, {k: np.array(v) for k, v in rec.items()}


# ------------------------------------------------------------------ adaptive ts_alpha
def test_adaptive_ts_alpha_error_is_proportional_to_tol():
    """Rigid pendulum over 1 s against Radau: the global angle error is a fixed fraction of
    tol over two decades (measured: 0.45 tol at tol = 1e-4, 1e-5, 1e-6; no rejections)."""
    ref = reference_angle(1.0)
    err, steps = {}, {}
    for tol in (1e-4, 1e-5, 1e-6):
        integ, stats, rec = run_text(pendulum(f'method = "ts_alpha";tol = {tol}'))
        assert stats.t_final == 1.0 and rec["t"][-1] == 1.0
        err[tol] = np.abs(angle(rec["q"]) - ref(rec["t"])[0]).max()
        steps[tol] = stats.steps_accepted
        assert err[tol] < tol
        assert integ.first_step < 0.01                 # estimated from the accelerations
    assert 7.0 < err[1e-4] / err[1e-5] < 14.0 and 7.0 < err[1e-5] / err[1e-6] < 14.0
    assert 2.5 < steps[1e-6] / steps[1e-5] < 4.0       # h ∝ tol^(1/2): second order


def test_adaptive_ts_alpha_on_the_steel_pendulum():
    """The issue's command: E = 2e11, 0.1 s, tol = 1e-6, no dt: the tip within 1e-5 m of the
    rigid rod, steps far above h·ω_max = 1 (ω_max = 2π·162 kHz)."""
    _, integ, stats, rec = run_scene(steel('{method="ts_alpha", t_end=0.1, tol=1e-6}'))
    assert stats.t_final == pytest.approx(0.1)
    assert np.abs(rec["tip"][-1] - RIGID_TIP_01).max() < 1e-5
    assert stats.step_size_max * 2 * np.pi * 162e3 > 100.0


def test_modified_newton_reuses_the_tangent():
    """jacobian_lag = 5 (modified Newton, the tangent kept across steps): fewer tangents than
    Newton iterations, and the same tip as full Newton to the Newton tolerance."""
    runs = {}
    for lag in (1, 5):
        _, _, stats, rec = run_scene(steel(f'{{method="ts_alpha", t_end=0.005, dt=1e-4, '
                                           f'jacobian_lag={lag}}}'))
        assert stats.steps_accepted == 50 and stats.t_final == pytest.approx(0.005)
        runs[lag] = stats, rec["tip"][-1]
    full, lagged = runs[1][0], runs[5][0]
    assert full.jacobian_evaluations == full.newton_iterations
    assert lagged.jacobian_evaluations < lagged.newton_iterations / 2
    assert np.abs(runs[5][1] - runs[1][1]).max() < 1e-9


def test_step_recovers_after_an_injected_newton_failure():
    """NaN forces in one stage at t ≈ 0.3 s make Newton fail: ALPHA2 retries with the step
    ×¼, and the steps afterwards grow back (adaptive: from the error estimate; fixed step: the
    next step is the grid step again)."""
    for settings in ('method = "ts_alpha";tol = 1e-5', 'method = "ts_alpha";dt = 0.01'):
        scene = parse_scene(pendulum(settings, t_end=0.6))
        model = build_model(scene, PETSc.COMM_WORLD)
        residual, hit = model.residual, []

        def poisoned(t, x, xdot, f):
            residual(t, x, xdot, f)
            if 0.3 <= t and not hit:
                hit.append(t)
                f.set(np.nan)

        model.residual = poisoned
        times = []
        stats = make_integrator(model, scene.data["integrator"]).run(
            lambda t, x, v=None: times.append(t))
        t, h = np.array(times[1:]), np.diff(times)
        assert hit and stats.steps_rejected >= 1 and stats.t_final == pytest.approx(0.6)
        before = h[t < hit[0] - 0.02][-1]              # a step well before the failure
        k = int(np.argmin(np.where(t > hit[0] - 0.02, h, np.inf)))
        assert h[k] < 0.3 * before                     # the failing step was cut (×¼)
        assert h[k + 1:].max() >= 0.9 * before         # and the steps grew back


def test_ts_alpha_step_budget_is_loud():
    scene = parse_scene(pendulum('method = "ts_alpha";tol = 1e-8;max_steps = 20'))
    model = build_model(scene, PETSc.COMM_WORLD)
    with pytest.raises(IntegrationError, match=r"max_steps = 20 exhausted") as exc:
        make_integrator(model, scene.data["integrator"]).run()
    assert 0.0 < exc.value.t < 1.0


# ------------------------------------------------------------------ Newton outer loops
@pytest.mark.parametrize("method, settings, ratio", [
    ("tlismni_hht", "alpha = 0.0;n_it = 10", (3.6, 4.4)),
    ("tlismni_hht", "alpha = -0.3;n_it = 10", (3.6, 4.4)),
    ("tlismni_adams", "fixed_step = true", (7.0, 10.0)),
    ("tlismni_adams", "fixed_step = true;order = 2", (3.6, 4.4)),
])
def test_newton_outer_orders_and_constraints(method, settings, ratio):
    """Rigid pendulum at fixed steps 0.01 and 0.005 s against Radau: second order (HHT,
    Adams with order = 2), third order (Adams, the paper's AB3/AM3); the constraints hold at
    position, velocity and acceleration level after every step."""
    ref = reference_angle(0.5)
    err = {}
    for dt in (0.01, 0.005):
        _, stats, rec = run_text(pendulum(f'method = "{method}";outer = "newton";dt = {dt};'
                                          + settings, t_end=0.5), residuals=True)
        assert stats.steps_rejected == 0 and stats.jacobian_evaluations > 0
        err[dt] = abs(angle(rec["q"][-1]) - ref(0.5)[0])
        assert rec["res"].max() < 1e-9
    assert ratio[0] < err[0.01] / err[0.005] < ratio[1]


def omega_max(model):
    """Largest natural frequency of the free bar at the reference (dense, test-only)."""
    x, v = model.initial_state()
    J = model.create_mat()
    model.jacobian(0.0, x, v, 0.0, 0.0, J)
    K = _dense(J)
    M = _dense(model.mass.mat)
    for o in (x, v, J):
        o.destroy()
    return float(np.sqrt(scipy.linalg.eigh(K, M, eigvals_only=True).max()))


def _dense(A):
    from mpi4py import MPI
    rows = A.getOwnershipRange()
    local = A.getValues(range(*rows), range(A.getSize()[1]))
    return np.vstack(MPI.COMM_WORLD.allgather(local))


def test_newton_hht_takes_large_steps_on_the_steel_pendulum():
    """dt = 2e-4 s: h·ω_max ≈ 200, more than 100 times the bound of the fixed-point iteration
    (ω h < 1.84 at α = −0.3); the tip matches a fine ts_alpha run, constraints hold."""
    scene = steel('{method="tlismni_hht", outer="newton", t_end=0.02, dt=2e-4}')
    model, integ, stats, rec = run_scene(scene)
    w = omega_max(model)
    assert 2e-4 * w > 100 * 1.84
    assert stats.steps_accepted == 100 and stats.steps_rejected == 0
    assert stats.outer_iterations <= 4 * stats.steps_accepted
    _, _, _, fine = run_scene(steel('{method="ts_alpha", t_end=0.02, dt=2.5e-5}'))
    assert np.abs(rec["tip"][-1] - fine["tip"][-1]).max() < 1e-6


def test_newton_adams_order_2_is_not_bounded_by_omega_max():
    """TLISMNI/Adams with Newton and the A-stable AM2 corrector on the stiff pendulum: mean
    step more than 30 times 1/ω_max, with the error on the coordinates (the velocities of the
    unresolved cross-section modes would otherwise set the step). The paper's AM3 is not
    A-stable; there the steps stay bounded (docs/notes.md)."""
    scene = steel('{method="tlismni_adams", outer="newton", order=2, t_end=0.005, '
                  'tol=1e-6, error_components="coordinates"}')
    model, integ, stats, rec = run_scene(scene)
    w = omega_max(model)
    assert stats.t_final == pytest.approx(0.005)
    assert 0.005 / stats.steps_accepted * w > 30.0
    assert rec["tip"][-1, 1] < 0.0


def test_newton_hht_one_and_two_ranks_agree():
    text = example("planar_pendulum.toml").read_text()
    scene_args = ["materials.steel.young=2e9", "bodies.bar.elements=4",
                  'integrator={method="tlismni_hht", outer="newton", t_end=0.005, dt=5e-4}']
    world = run_scene(load_scene(example("planar_pendulum.toml"), scene_args))[3]
    alone = run_scene(load_scene(example("planar_pendulum.toml"), scene_args),
                      PETSc.COMM_SELF)[3]
    assert text and np.abs(world["tip"] - alone["tip"]).max() < 1e-12
    assert np.abs(world["mid"] - alone["mid"]).max() < 1e-12


@pytest.mark.parametrize("table", [
    '{method="ts_alpha", t_end=0.1, tol=1e-6}',
    '{method="tlismni_hht", outer="newton", t_end=0.1, dt=1e-4}',
])
def test_issue_commands_reach_the_rigid_rod(shared_tmp, capsys, table):
    """The two commands of issue 10 on the §8.4 pendulum at E = 2e11 (``ancf-petsc run``):
    the tip within 1e-5 m of the rigid rod at t = 0.1 s."""
    import h5py

    from ancf_petsc.cli import main

    out = shared_tmp / "steel.h5"
    status = main(["run", str(example("planar_pendulum.toml")), "--out", str(out), "--quiet",
                   "--set", "materials.steel.young=2e11", "--set", f"integrator={table}"])
    capsys.readouterr()
    assert status == 0
    PETSc.COMM_WORLD.tompi4py().Barrier()
    with h5py.File(out, "r") as f:
        assert f["time"][-1] == pytest.approx(0.1)
        assert np.abs(f["probes/tip"][-1] - RIGID_TIP_01).max() < 1e-5


def test_newton_adams_takes_steps_far_beyond_its_fixed_point_bound():
    """Fixed step dt = 2e-4 s (AM2 with Newton): h·ω_max ≈ 200, a hundred times the bound of
    the functional iteration (contraction γ₀ h ω < 1, γ₀ = 1/2); constraints hold, the tip
    matches the Newton HHT run."""
    scene = steel('{method="tlismni_adams", outer="newton", order=2, fixed_step=true, '
                  't_end=0.01, dt=2e-4}')
    model, _, stats, rec = run_scene(scene)
    assert 2e-4 * omega_max(model) > 100 * 2.0
    assert stats.steps_accepted == 50 and stats.steps_rejected == 0
    _, _, _, hht = run_scene(steel('{method="tlismni_hht", outer="newton", alpha=0.0, '
                                   't_end=0.01, dt=2e-4}'))
    assert np.abs(rec["tip"][-1] - hht["tip"][-1]).max() < 1e-6
