"""The static solver on constrained scenes (issue 12): joints and rigid bodies in equilibrium,
R(q) + C_qᵀλ = 0 and C(q) = 0 with the exact augmented tangent. Against beam theory: a simply
supported beam (pin + slider) under a mid-span load, and a cantilever carrying a rigid tip
mass (attachment) under gravity. Collective-safe."""

import numpy as np
import pytest
from petsc4py import PETSc

from ancf_petsc.integrators import make_integrator
from ancf_petsc.scene import parse_scene
from ancf_petsc.scene.builder import build_model

E, L, H, W = 2.0e11, 1.0, 0.02, 0.02
I2 = W * H**3 / 12.0

BEAM = f"""
[scene]
name = "static_joints"
[materials.steel]
law = "hooke"
density = 7800.0
young = {E}
poisson = 0.0
[bodies.beam]
element = "beam2d"
material = "steel"
length = {L}
height = {H}
width = {W}
elements = 8
plane = "stress"
{{extra}}
[integrator]
method = "static"
t_end = 1.0
dt = 0.5
[[probes]]
name = "mid"
body = "beam"
node = 4
[[probes]]
name = "tip"
body = "beam"
node = "last"
"""

SIMPLY_SUPPORTED = """
[[constraints]]
type = "pin"
body = "beam"
node = "first"
[[constraints]]
type = "slider"
body = "beam"
node = "last"
direction = [1.0, 0.0]
[[loads]]
type = "point_force"
body = "beam"
node = 4
force = [0.0, -{P}]
"""

TIP_MASS = """
[bodies.tip]
element = "rigid"
mass = {m}
inertia = 1e-4
position = [{L}, 0.0]
[[constraints]]
type = "clamp"
body = "beam"
node = "first"
[[constraints]]
type = "attachment"
body = "tip"
target = "beam"
node = "last"
[gravity]
g = [0.0, -9.81]
"""


def solve(text):
    scene = parse_scene(text)
    model = build_model(scene, PETSc.COMM_WORLD)
    last = {}
    stats = make_integrator(model, scene.data["integrator"]).run(
        lambda t, x, v=None: last.update(p=model.probe_values(x)))
    return model, stats, last["p"]


def test_simply_supported_beam_matches_euler_bernoulli():
    P = 100.0
    model, stats, p = solve(BEAM.format(extra=SIMPLY_SUPPORTED.format(P=P)))
    assert len(model.constraints) == 2 and stats.steps_accepted == 2
    w = -p[0][1]
    assert w == pytest.approx(P * L**3 / (48 * E * I2), rel=2e-2)     # measured: -1.5 %
    assert abs(p[1][1]) < 1e-12                       # the slider keeps the end on the line


def test_cantilever_with_rigid_tip_mass_under_gravity():
    m = 2.0
    model, stats, p = solve(BEAM.format(extra=TIP_MASS.format(m=m, L=L)))
    assert [c.name for c in model.constraints] == ["orthonormality", "attachment"]
    q = 7800.0 * H * W * 9.81                          # own weight per length
    w = -p[1][1]
    assert w == pytest.approx(m * 9.81 * L**3 / (3 * E * I2) + q * L**4 / (8 * E * I2), rel=1e-2)
