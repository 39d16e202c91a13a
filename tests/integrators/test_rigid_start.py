"""Initial velocities completed by the rigid motion of the bodies (integrators/rigid_start.py):
the default start of a constrained run (``initial_velocity = "rigid"``)."""

import numpy as np
import pytest
from petsc4py import PETSc

from ancf_petsc.integrators.rigid_start import rigid_basis
from ancf_petsc.integrators.tlismni_core import TLISMNICore
from ancf_petsc.scene import load_scene
from ancf_petsc.scene.builder import build_model
from conftest import example

CRANK = example("slider_crank_flexible.toml")
PENDULUM = example("planar_pendulum.toml")


def start(path, sets, mode):
    """(natural q̇ at t = 0, residuals, C_q q̇ + C_t) of the scene's start in ``mode``."""
    model = build_model(load_scene(path, sets), PETSc.COMM_WORLD)
    core = TLISMNICore(model, model.constraints)
    q0, v0 = model.initial_state()
    st = core.start_state(0.0, q0, v0, mode)
    v = core.cs.natural(st.qdot, rates=True)
    res = core.residuals(0.0, st.q, st.qdot, st.qddot)
    core.release(st)
    core.destroy()
    return v, res


def test_rigid_basis_moves_points_and_turns_vectors():
    x = np.array([[1.0, 2.0], [1.0, 2.0], [0.0, 1.0], [0.0, 1.0]])     # r = (1, 2), r_y = (0, 1)
    F = rigid_basis(x, np.array([1.0, 1.0, 0.0, 0.0]), np.array([0, 1, 0, 1]), 2)
    np.testing.assert_array_equal(F[:, 0], [1, 0, 0, 0])               # u_x moves r only
    np.testing.assert_array_equal(F[:, 2], [-2, 1, -1, 0])             # e_z × r, e_z × r_y
    x3 = np.tile([[1.0, 2.0, 3.0]], (3, 1))
    F3 = rigid_basis(x3, np.zeros(3), np.arange(3), 3)                 # a gradient vector
    assert not F3[:, :3].any()
    np.testing.assert_allclose(F3[:, 3:] @ [0.0, 0.0, 1.0], np.cross([0, 0, 1.0], x3[0]))


def test_driven_slider_crank_starts_as_the_rigid_mechanism():
    """Without hand-written initial velocities the crank's driver sets the whole mechanism
    moving rigidly: the same q̇ as the scene's exact rigid-mechanism velocities; the KE
    projection instead gives the rod a deformation rate (the 11.7 mm vibration)."""
    given, _ = start(CRANK, [], "rigid")                 # consistent: kept as given
    rigid, res = start(CRANK, ["initial_velocities=[]"], "rigid")
    proj, _ = start(CRANK, ["initial_velocities=[]"], "projection")
    assert max(res[1], res[2]) < 1e-10                   # velocity and acceleration level
    scale = np.abs(given).max()
    assert np.abs(rigid - given).max() < 1e-10 * scale   # 1e-15 measured
    assert np.abs(proj - given).max() > 1e-2 * scale     # not rigid


def test_rigid_start_keeps_consistent_velocities_and_the_pin():
    """A pendulum released at rest (consistent: nothing to add) and one given an
    inconsistent velocity: the rigid completion turns it about the pin."""
    v, res = start(PENDULUM, [], "rigid")
    assert not v.any() and res[1] == 0.0
    v, res = start(PENDULUM, ["initial_velocities=[{body=\"bar\", velocity=[0.0, -1.0]}]"],
                   "rigid")
    assert res[1] < 1e-12
    r = v.reshape(-1, 6)[:, :2]                          # ṙ of each node
    x = np.linspace(0.0, 0.4, r.shape[0])
    omega = r[-1, 1] / 0.4
    np.testing.assert_allclose(r[:, 1], omega * x, atol=1e-12)   # ṙ = ω e_z × r, pin at 0
    np.testing.assert_allclose(r[:, 0], 0.0, atol=1e-12)
    # the rigid rotation closest to v0 in kinetic energy: ω = −(L/2) / (L²/3 + h²/12)
    assert omega == pytest.approx(-0.2 / (0.4**2 / 3 + 0.04**2 / 12), rel=1e-9)
