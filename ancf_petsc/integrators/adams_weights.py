"""Variable-step Adams integration weights (Adams–Bashforth predictors, Adams–Moulton correctors).

An Adams formula advances y' = f by integrating the polynomial that interpolates f at the
nodes t_j over one step:

    y(t_n + h) = y(t_n) + Σ_j w_j f(t_j),   w_j = ∫_{t_n}^{t_n + h} L_j(t) dt,

L_j the Lagrange basis on the nodes. Nodes t_n, t_{n−1}, …, t_{n−k+1} give the k-step
Adams–Bashforth predictor (order k); nodes t_{n+1}, t_n, …, t_{n−k+2} the Adams–Moulton
corrector of order k. The weights are exact for any step sequence (the Lagrange basis is
evaluated in product form at ⌈k/2⌉ + 1 Gauss–Legendre points, exact for its degree k − 1).
With constant steps they are the textbook coefficients, e.g. AB3 h(23, −16, 5)/12 and
AM3 h(5, 8, −1)/12.

The weights depend only on the ratios of the step sizes (invariant under a shift of time and
proportional to h for fixed ratios), so :func:`bashforth` and :func:`moulton` keep the
weights of a unit step in a small cache keyed by the node offsets (t_j − t_n)/h rounded to
13 digits: a run whose step ratios repeat (constant steps) computes them once; the rounding
changes a weight by at most ~1e-13 relative.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np


@lru_cache(maxsize=None)
def _gauss(npts: int):
    x, w = np.polynomial.legendre.leggauss(npts)
    x.setflags(write=False)
    w.setflags(write=False)
    return x, w


def adams_weights(nodes, t0: float, h: float) -> np.ndarray:
    """w_j = ∫_{t0}^{t0+h} L_j(t) dt for the Lagrange basis on ``nodes`` (distinct times)."""
    nodes = np.asarray(nodes, dtype=float)
    k = nodes.size
    x, wq = _gauss(k // 2 + 1)
    tq = t0 + 0.5 * h * (x + 1.0)
    L = np.ones((k, tq.size))
    for j in range(k):
        for i in range(k):
            if i != j:
                L[j] *= (tq - nodes[i]) / (nodes[j] - nodes[i])
    return L @ (0.5 * h * wq)


@lru_cache(maxsize=4096)
def _unit_bashforth(ratios: tuple) -> np.ndarray:
    return adams_weights(np.asarray(ratios), 0.0, 1.0)


@lru_cache(maxsize=4096)
def _unit_moulton(ratios: tuple) -> np.ndarray:
    return adams_weights(np.append(np.asarray(ratios), 1.0), 0.0, 1.0)


def _ratios(times, count: int, h: float) -> tuple:
    """The last ``count`` nodes relative to times[-1], in units of h (oldest first)."""
    tn = float(times[-1])
    return tuple(round((float(t) - tn) / h, 13) for t in list(times)[len(times) - count:]) \
        if count else ()


def bashforth(times, h: float, order: int) -> np.ndarray:
    """Adams–Bashforth weights of ``order`` for the last ``order`` entries of ``times``
    (oldest first; the step starts at times[-1]). Weights in the same order."""
    h = float(h)
    return h * _unit_bashforth(_ratios(times, order, h))


def moulton(times, h: float, order: int) -> np.ndarray:
    """Adams–Moulton weights of ``order``: nodes times[-(order−1):] and t_new = times[-1] + h
    (oldest first, t_new last)."""
    h = float(h)
    return h * _unit_moulton(_ratios(times, order - 1, h))
