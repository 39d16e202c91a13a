"""St. Venant–Kirchhoff (generalized Hooke) law, Grossi & Shabana (2019) eq. 15, DESIGN §3.

    S = λ tr(ε) I + 2μ ε,        Ψ = λ/2 tr(ε)² + μ ε:ε,

with ε = ½(JᵀJ − I) the Green–Lagrange strain and S the second Piola–Kirchhoff stress.

Pointwise kernels work on symmetric tensors in Voigt order (11, 22, 33, 12, 13, 23), passed as
6-tuples of *tensor* components (ε12, not the engineering 2ε12), so they stay in registers.
The Voigt tangent D maps engineering strain increments {δε11, δε22, δε33, 2δε12, 2δε13, 2δε23}
to stress increments {δS}: D = diag-block[λ 1⊗1 + 2μ I₃, μ I₃] (the matrix E_m of eq. 15,
with A_d absorbed into the engineering convention).
"""

from numba import njit

from .. import jit  # noqa: F401  (package cache key: before any @njit)

__all__ = ["lame", "pk2_stress", "energy_density", "voigt_tangent", "point"]


def lame(young, poisson):
    """Lamé constants (λ, μ) from Young's modulus and Poisson's ratio; μ = G = E / (2(1+ν))."""
    young = float(young)
    poisson = float(poisson)
    if not (-1.0 < poisson < 0.5):
        raise ValueError(f"Poisson's ratio must lie in (-1, 0.5), got {poisson}")
    lam = young * poisson / ((1.0 + poisson) * (1.0 - 2.0 * poisson))
    mu = young / (2.0 * (1.0 + poisson))
    return lam, mu


@njit(cache=True, inline="always")
def pk2_stress(eps, lam, mu):
    """S = λ tr(ε) I + 2μ ε; eps and the result are Voigt 6-tuples of tensor components."""
    e11, e22, e33, e12, e13, e23 = eps
    ltr = lam * (e11 + e22 + e33)
    m2 = 2.0 * mu
    return (ltr + m2 * e11, ltr + m2 * e22, ltr + m2 * e33, m2 * e12, m2 * e13, m2 * e23)


@njit(cache=True, inline="always")
def energy_density(eps, lam, mu):
    """Ψ = λ/2 tr(ε)² + μ ε:ε (strain energy per unit reference volume)."""
    e11, e22, e33, e12, e13, e23 = eps
    tr = e11 + e22 + e33
    eps_eps = e11 * e11 + e22 * e22 + e33 * e33 + 2.0 * (e12 * e12 + e13 * e13 + e23 * e23)
    return 0.5 * lam * tr * tr + mu * eps_eps


@njit(cache=True)
def voigt_tangent(lam, mu, D):
    """Fill D (6, 6) with ∂{S}/∂{ε}_eng (engineering shear strains), constant for Hooke."""
    for i in range(6):
        for j in range(6):
            D[i, j] = 0.0
    for i in range(3):
        for j in range(3):
            D[i, j] = lam
        D[i, i] = lam + 2.0 * mu
        D[3 + i, 3 + i] = mu


@njit(cache=True, inline="always")
def point(params, C, detJ):
    """(Ψ, S, (a₁, …, a₆)) at C for params = [λ, μ] (the law-table entry, `materials.laws`;
    ε = ½(C − I), ℂ = λ I⊗I + 2μ 𝕀; detJ is not used)."""
    lam = params[0]
    mu = params[1]
    eps = (0.5 * (C[0] - 1.0), 0.5 * (C[1] - 1.0), 0.5 * (C[2] - 1.0), 0.5 * C[3], 0.5 * C[4],
           0.5 * C[5])
    return (energy_density(eps, lam, mu), pk2_stress(eps, lam, mu),
            (lam, 2.0 * mu, 0.0, 0.0, 0.0, 0.0))
