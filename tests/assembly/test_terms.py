"""The force-term base (`assembly.term`): every model term declares what it needs and gives,
the model reads only the declarations, and the residual and tangent contributions of a term
are those of its own kernels (internal and damping forces, follower pressure, point force,
gravity)."""

import numpy as np
from petsc4py import PETSc

from ancf_petsc.assembly.term import ElementTerm, ForceTerm, NodalForce
from ancf_petsc.scene import load_scene
from ancf_petsc.scene.builder import build_model
from conftest import example

DECLARED = {          # name prefix -> (family, kind, needs_velocity, needs_time, has_tangent)
    "internal": (ElementTerm, "internal", False, False, True),
    "damping": (ElementTerm, "internal", True, False, True),
    "pressure": (ElementTerm, "external", False, True, True),
    "point_force": (NodalForce, "external", False, True, False),
    "gravity": (NodalForce, "external", False, False, False),
}


def models():
    yield build_model(load_scene(example("cantilever_damped.toml"), ["gravity.g=[0, 0, -9.81]"]),
                      PETSc.COMM_WORLD)
    yield build_model(load_scene(example("pressurized_cylinder.toml")), PETSc.COMM_WORLD)


def test_every_term_declares_itself():
    seen = set()
    for m in models():
        for t in m.terms:
            family, kind, vel, time, tangent = DECLARED[t.name.split(":")[0]]
            seen.add(t.name.split(":")[0])
            assert isinstance(t, ForceTerm) and isinstance(t, family)
            assert (t.kind, t.needs_velocity, t.needs_time, t.has_tangent) == (kind, vel, time,
                                                                                tangent)
            assert t.sign == (1.0 if kind == "internal" else -1.0)
        assert m.needs_velocity == any(t.needs_velocity for t in m.terms)
    assert seen == set(DECLARED)


def test_counters_and_reset():
    m = next(models())
    x, v = m.initial_state()
    f, J = m.create_vec(), m.create_mat()
    m.residual(0.1, x, v, f)
    m.residual(0.2, x, v, f)
    m.jacobian(0.2, x, v, 1.0, 0.0, J)
    for t in m.terms:
        assert t.calls == 2 and t.tangent_calls == (1 if t.has_tangent else 0)
    m.warm_up()
    assert all(t.calls == t.tangent_calls == 0 for t in m.terms)


def test_residual_is_the_sum_of_the_terms():
    """R with every term = Σ R with one term each (each term adds only its own part)."""
    m = next(models())
    x, v = m.initial_state()
    rng = np.random.default_rng(0)
    x.setArray(x.getArray() + 1e-4 * rng.standard_normal(x.getLocalSize()))
    v.setArray(rng.standard_normal(v.getLocalSize()))
    f, parts, g = m.create_vec(), m.create_vec(), m.create_vec()
    m.residual(0.3, x, v, f)
    terms = m.terms
    parts.set(0.0)
    for t in terms:
        m.terms = [t]
        m.residual(0.3, x, v, g)
        parts.axpy(1.0, g)
    m.terms = terms
    parts.axpy(-1.0, f)
    assert parts.norm() < 1e-12 * f.norm()
