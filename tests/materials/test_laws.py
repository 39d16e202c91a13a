"""The law table (`materials.laws`) row by row: for every (law, form) its pointwise energy,
stress and tangent agree (S = ∂W/∂E, ℂ = ∂S/∂E by central differences), the declared tangent
terms cover the nonzero coefficients, isochoric forms are stress-free at C = I, the kernels'
dispatch reaches it under its code, and the scene schema offers it with its keys."""

import numpy as np
import pytest

from ancf_petsc.kernels import dispatch, elastic2d, elastic3d
from ancf_petsc.materials import laws
from ancf_petsc.materials.invariants import fill_tangent, inverse
from ancf_petsc.scene.schema.materials import MATERIAL

CODES = list(range(len(laws.FORMS)))
IDS = [f"{law.name}:{form.name or '-'}" for law, form in laws.FORMS]
VOIGT = [(0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2)]


def material(law):
    """A valid material table of ``law``: every constant nonzero, moduli of order 1e6 Pa and
    the penalty k = 5e7 Pa (Hooke: E = 2e6 Pa, ν = 0.3)."""
    m = {"law": law.name, "density": 1000.0}
    for p in law.params:
        m[p.key] = 5.0e7 if p.key == "k" else 0.3e6
    if law.name == "hooke":
        m.update(young=2.0e6, poisson=0.3)
    return m


def params_of(c):
    law, form = laws.FORMS[c]
    m = material(law)
    if law.form_names:
        m["form"] = form.name
    code, params = laws.kernel_law(m)
    assert code == c
    return params


def voigt(T):
    return tuple(T[i, j] for i, j in VOIGT)


def full(v):
    T = np.empty((3, 3))
    for k, (i, j) in enumerate(VOIGT):
        T[i, j] = T[j, i] = v[k]
    return T


def point(c, params, C):
    W, S, a = laws.FORMS[c][1].point(params, voigt(C), np.sqrt(np.linalg.det(C)))
    return W, full(S), a


def random_C(rng):
    F = np.eye(3) + 0.25 * rng.standard_normal((3, 3))
    while np.linalg.det(F) < 0.3:
        F = np.eye(3) + 0.25 * rng.standard_normal((3, 3))
    return F.T @ F


@pytest.mark.parametrize("c", CODES, ids=IDS)
def test_stress_is_energy_gradient_and_tangent_is_stress_gradient(c):
    """S_IJ = ∂W/∂E_IJ and ℂ_IJKL = ∂S_IJ/∂E_KL (E = (C − I)/2) by central differences."""
    params = params_of(c)
    rng = np.random.default_rng(100 + c)
    h = 1e-6
    for _ in range(5):
        C = random_C(rng)
        W, S, a = point(c, params, C)
        D = np.empty((6, 6))
        fill_tangent(D, voigt(C), inverse(voigt(C), np.linalg.det(C)), *a)
        scale = np.abs(S).max() + np.abs(D).max()
        for k, (i, j) in enumerate(VOIGT):
            dE = np.zeros((3, 3))
            dE[i, j] = dE[j, i] = h
            Wp, Sp, _ = point(c, params, C + 2 * dE)
            Wm, Sm, _ = point(c, params, C - 2 * dE)
            dW = (Wp - Wm) / (2 * h) / (1 if i == j else 2)
            assert abs(dW - S[i, j]) < 1e-6 * scale, (k, dW, S[i, j])
            # D[:, k] = ℂ_··ij; moving E_ij and E_ji together (i ≠ j) changes S by 2 ℂ_··ij h
            col = np.asarray(voigt((Sp - Sm) / (2 * h))) / (1 if i == j else 2)
            assert np.abs(col - D[:, k]).max() < 1e-6 * scale, k


@pytest.mark.parametrize("c", CODES, ids=IDS)
def test_declared_tangent_terms_cover_the_coefficients(c):
    law, form = laws.FORMS[c]
    params = params_of(c)
    rng = np.random.default_rng(7)
    for _ in range(5):
        _, _, a = point(c, params, random_C(rng))
        for k in range(1, 7):
            if k not in form.tangent:
                assert a[k - 1] == 0.0, f"a{k} = {a[k - 1]} is not declared"
    level = laws.tangent_level(c)
    assert dispatch.TANGENT_LEVEL[c] == level
    needs = set(form.tangent)
    assert level >= (3 if 6 in needs else 2 if 2 in needs else 1 if needs & {1, 5} else 0)


@pytest.mark.parametrize("c", CODES, ids=IDS)
def test_reference_state(c):
    """W(I) = 0; S(I) = 0 except for the `paper` forms of eq. 16 (S = const I at C = I)."""
    law, form = laws.FORMS[c]
    W, S, _ = point(c, params_of(c), np.eye(3))
    assert abs(W) < 1e-9 * np.abs(params_of(c)).max()
    if form.name != "paper":
        assert np.abs(S).max() < 1e-9 * np.abs(params_of(c)).max()
    else:
        assert np.allclose(S, S[0, 0] * np.eye(3), rtol=1e-12) and S[0, 0] > 0


@pytest.mark.parametrize("c", CODES, ids=IDS)
def test_kernel_dispatch_reaches_the_row(c):
    """The kernels' pointwise wrappers (3D and the planar embedding) give the row's values."""
    params = params_of(c)
    rng = np.random.default_rng(3 + c)
    F = np.eye(3) + 0.2 * rng.standard_normal((3, 3))
    F *= np.sign(np.linalg.det(F))
    C = F.T @ F
    W, S, a = point(c, params, C)
    J9 = tuple(F.ravel())
    assert np.isclose(elastic3d.energy_density(c, params, J9), W, rtol=1e-12, atol=1e-12)
    assert np.allclose(elastic3d.pk2_stress(c, params, J9), voigt(S), rtol=1e-12,
                       atol=1e-9 * np.abs(S).max())
    assert np.allclose(elastic3d.tangent_coefficients(c, params, J9), a, rtol=1e-12)
    F2 = np.eye(2) + 0.2 * rng.standard_normal((2, 2))
    C2 = np.eye(3)
    C2[:2, :2] = F2.T @ F2
    if np.linalg.det(F2) > 0:
        W2, S2, _ = point(c, params, C2)
        J4 = tuple(F2.ravel())
        assert np.isclose(elastic2d.energy_density(c, params, J4), W2, rtol=1e-12, atol=1e-12)
        assert np.allclose(elastic2d.pk2_stress(c, params, J4), [S2[0, 0], S2[1, 1], S2[0, 1]],
                           rtol=1e-12, atol=1e-9 * np.abs(S2).max())


def test_codes_dispatch_slots_and_schema():
    assert len(laws.FORMS) < dispatch.SLOTS, "raise dispatch.SLOTS before the table is full"
    assert laws.HOOKE == laws.code("hooke") == 0
    with pytest.raises(ValueError):
        laws.code("hooke", "paper")
    assert list(MATERIAL.variants) == list(laws.LAWS)
    for name, law in laws.LAWS.items():
        keys = [f.key for f in MATERIAL.variants[name].fields]
        assert keys == ([p.key for p in law.params] + ["stretch_range"]
                        + (["form"] if law.form_names else []))
        for form in law.forms:
            assert laws.code(name, form.name) == laws.FORMS.index((law, form))


def test_plane_stress_only_where_allowed():
    hooke = material(laws.LAWS["hooke"])
    lam, mu = laws.kernel_law(hooke)[1]
    assert np.allclose(laws.kernel_law(hooke, "stress")[1], [2 * lam * mu / (lam + 2 * mu), mu])
    assert np.allclose(laws.kernel_law(hooke, "strain")[1], [lam, mu])
    for law in laws.LAWS.values():
        if not law.plane_stress:
            m = material(law)
            m["form"] = law.default_form
            with pytest.raises(ValueError):
                laws.kernel_law(m, "stress")
            assert np.array_equal(laws.kernel_law(m, "strain")[1], laws.kernel_law(m)[1])
