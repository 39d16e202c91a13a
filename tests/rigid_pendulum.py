"""The planar rigid pendulum shared by the integrator tests: a bar (mass 1 kg, length 1 m,
centre of mass at 0.5 m, I_C = m L²/12) pinned at the origin, released horizontally under
gravity, and its independent reference θ'' = −(m g c / I_O) cos θ solved by scipy's Radau
(no code of this package involved). Append an ``[integrator]`` table to PENDULUM_BODY."""

import numpy as np
from petsc4py import PETSc
from scipy.integrate import solve_ivp

M_P, L_P, G = 1.0, 1.0, 9.81
C_P, I_C = 0.5 * L_P, M_P * L_P**2 / 12.0
I_O = I_C + M_P * C_P**2

PENDULUM_BODY = f"""
[scene]
name = "rigid_pendulum"

[bodies.bar]
element = "rigid"
mass = {M_P}
inertia = {I_C}
center_of_mass = [{C_P}, 0.0]
position = [0.0, 0.0]

[[constraints]]
type = "pin"
body = "bar"
ground = [0.0, 0.0]

[gravity]
g = [0.0, {-G}]
"""


def natural(model, x):
    """All free coordinates in global coordinate order, on every rank (collective)."""
    sc, full = PETSc.Scatter.toAll(x)
    sc.scatter(x, full, PETSc.InsertMode.INSERT, PETSc.ScatterMode.FORWARD)
    out = full.getArray(readonly=True)[model.dofmap.global_eq()].copy()
    sc.destroy()
    full.destroy()
    return out


def reference_angle(t_end, rtol=1e-12, atol=1e-13):
    """Dense Radau solution (θ, θ̇)(t) of the pendulum from rest at θ = 0."""
    k = M_P * G * C_P / I_O
    return solve_ivp(lambda t, y: [y[1], -k * np.cos(y[0])], (0.0, t_end), [0.0, 0.0],
                     method="Radau", rtol=rtol, atol=atol, dense_output=True).sol


def angle(q):
    """θ from the planar reference node's first gradient a1 = (cos θ, sin θ)."""
    q = np.asarray(q)
    return np.arctan2(q[..., 3], q[..., 2])
