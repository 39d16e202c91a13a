"""A distance joint in a scene: a small rigid bob (mass at its origin) hung from a ground point
by a `distance` joint of length L = I_O/(m c) swings like the pinned bar of `rigid_pendulum`
(θ'' = −(g/L) cos θ, the same θ(t)), with ts_alpha and tlismni_hht: against the independent
Radau reference, against the pin/rigid-bar run of the same method, and with the joint held at
every step. Collective-safe (mpirun -n 2)."""

import numpy as np
import pytest
from petsc4py import PETSc

from ancf_petsc.integrators import make_integrator
from ancf_petsc.scene import parse_scene
from ancf_petsc.scene.builder import build_model
from rigid_pendulum import C_P, G, I_O, M_P, PENDULUM_BODY, angle, natural, reference_angle

T_END = 1.0
L_EQ = I_O / (M_P * C_P)          # the bar's equivalent simple-pendulum length, 2/3 m

BOB = f"""
[scene]
name = "distance_pendulum"

[bodies.bob]
element = "rigid"
mass = {M_P}
inertia = 1e-3
position = [{L_EQ}, 0.0]

[[constraints]]
type = "distance"
body = "bob"
ground = [0.0, 0.0]

[gravity]
g = [0.0, {-G}]
"""

# settings and allowed max angle error over 1 s, as in test_methods_agree (dt = 2 ms)
METHODS = {
    "tlismni_hht": ({"dt": 2e-3, "alpha": -0.3, "n_it": 30, "outer_tol": 1e-10}, 2e-4),
    "ts_alpha": ({"dt": 2e-3, "rho_infinity": 0.8}, 1e-4),
}


def run(body_text, method, settings, observe):
    text = body_text + f"""
[integrator]
method = "{method}"
t_end = {T_END}
newton_rtol = 1e-12
""" + "".join(f"{k} = {v}\n" for k, v in settings.items())
    scene = parse_scene(text)
    model = build_model(scene, PETSc.COMM_WORLD)
    ts, out = [], []

    def observer(t, x, v=None):
        ts.append(t)
        out.append(observe(natural(model, x)))

    integ = make_integrator(model, scene.data["integrator"])
    integ.run(observer)
    return model, np.array(ts), np.array(out)


@pytest.mark.parametrize("method", list(METHODS))
def test_distance_pendulum_swings_like_the_pinned_bar(method):
    settings, allowed = METHODS[method]
    model, t, q = run(BOB, method, settings, lambda q: q.copy())
    assert [type(c).__name__ for c in model.constraints] == ["Orthonormality", "Distance"]
    r = q[:, :2]                                   # the bob's position (its node)
    assert np.abs(np.linalg.norm(r, axis=1) - L_EQ).max() < 1e-9      # the joint holds
    assert np.abs(q[:, 2:4] - [1.0, 0.0]).max() < 1e-6                # no torque: no spin
    theta = np.unwrap(np.arctan2(r[:, 1], r[:, 0]))
    assert theta[-1] < -1.0                                           # swung well down
    ref = reference_angle(T_END)
    assert np.abs(theta - ref(t)[0]).max() < allowed
    _, t_bar, theta_bar = run(PENDULUM_BODY, method, settings, angle)
    assert np.array_equal(t_bar, t)
    tip_bar = L_EQ * np.stack([np.cos(theta_bar), np.sin(theta_bar)], axis=1)
    assert np.abs(r - tip_bar).max() < L_EQ * allowed                 # the same tip
