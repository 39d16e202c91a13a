"""Variable-order, variable-step Adams PECE in modified-divided-difference form (pure numpy).

The algorithm is the one of Shampine & Gordon's STEP, the stepping core of their code DE
(L. F. Shampine and M. K. Gordon, *Computer Solution of Ordinary Differential Equations:
the Initial Value Problem*, Freeman, 1975, chs. 4–5 and 10), written anew here from the
formulas; it is the explicit predictor–corrector Adams method that paper §6.1 names as the
classical MBS integrator, with the error measured as in paper §7. Nothing here knows about
PETSc or MPI: the caller supplies the evaluation ``f`` and the (possibly collective) norm.

Notation (1-based indices as in the book; the code stores index i in row/entry i − 1).
Accepted points t_n, t_{n−1}, …; the step h = t_{n+1} − t_n; order k (1 ≤ k ≤ max_order).

* ψ_i(n+1) = t_{n+1} − t_{n+1−i} = h + ψ_{i−1}(n),   α_i(n+1) = h / ψ_i(n+1),
  β_1 = 1, β_i(n+1) = Π_{j<i} ψ_j(n+1) / ψ_j(n),
  σ_1 = 1, σ_{i+1}(n+1) = i α_i(n+1) σ_i(n+1)   (σ ≡ 1 and β ≡ 1 for constant steps).
* Modified divided differences of the derivative: φ_1(n) = f_n,
  φ_{i+1}(n) = φ_i(n) − β_i(n) φ_i(n−1); φ*_i(n) = β_i(n+1) φ_i(n).
* Integration coefficients g_i = g_{i,1} from g_{1,q} = 1/q,
  g_{i,q} = g_{i−1,q} − α_{i−1}(n+1) g_{i−1,q+1}  (constant steps: the Adams–Bashforth
  coefficients 1, 1/2, 5/12, 3/8, …).

One step (PECE with local extrapolation):

1. **P** (Adams–Bashforth, order k): p = y_n + h Σ_{i≤k} g_i φ*_i(n); predicted differences
   φ^p_i(n+1) = Σ_{j=i..k} φ*_j(n).
2. **E**: (y_p, f_p) = f(t_{n+1}, p). ``f`` may return a *corrected* y (the TLISMNI inner
   loop recomputes the dependent coordinates from the constraints); f_p is the derivative
   there. e = f_p − φ^p_1(n+1) is the (k+1)-th modified difference φ_{k+1}(n+1).
3. **Error estimates** (weighted norm ‖·‖ supplied by the caller, weights from y_p):
   err = h |g_k − g_{k+1}| ‖e‖ (local error of the step), and as if the steps had been
   constant, ERK(j) = h σ_{j+1} γ*_j ‖φ_{j+1}(n+1)‖ for j = k−2, k−1, k, with
   φ_i(n+1) = φ^p_i(n+1) + e and γ*_j the constant-step Adams–Moulton error constants
   (|γ*_j| = 1/2, 1/12, 1/24, 19/720, …; γ*_0 = 1, Σ_{i=0..j} γ*_i / (j + 1 − i) = 0).
   The order is to be lowered (knew = k − 1) if k = 2 and ERK(1) ≤ ERK(2)/2, or k > 2
   and max(ERK(k−1), ERK(k−2)) ≤ ERK(k).
4. **Test**: the step succeeds if err ≤ tol. Otherwise it is rejected (nothing of the
   accepted state changes): the step is halved and k = knew; from the third consecutive
   failure on, k = 1, and from the fourth on the step is multiplied by
   min(1/2, sqrt(tol/2 / ERK(1))).
5. **C** (Adams–Moulton, order k + 1, i.e. local extrapolation): y = p + h g_{k+1} e, then
   **E**: (y_c, f_c) = f(t_{n+1}, y); the accepted state is the returned y_c, and the
   differences are updated with f_c: φ_{k+1}(n+1) = f_c − φ^p_1(n+1),
   φ_i(n+1) = φ^p_i(n+1) + φ_{k+1}(n+1) (i ≤ k), φ_{k+2}(n+1) = φ_{k+1}(n+1) − φ_{k+1}(n).
6. **Order for the next step.** If the order was to be lowered, k − 1. Else, if the last
   k + 1 steps had the same size, ERK(k+1) = h γ*_{k+1} ‖φ_{k+2}(n+1)‖ is formed and
   k = 1 is raised when ERK(2) < ERK(1)/2; k > 1 is lowered when ERK(k−1) ≤ min(ERK(k),
   ERK(k+1)), raised when ERK(k+1) < ERK(k).
7. **Step for the next step** from the estimate ERK at the new order k: doubled if
   2^{k+1} ERK ≤ tol/2, kept if ERK ≤ tol/2, else multiplied by
   r = (tol/2 / ERK)^{1/(k+1)} bounded to [0.5, 0.9].

**Start phase.** The integration starts at order 1 with the caller's first step. As long
as no step has failed and no order reduction was indicated, every accepted step raises the
order by one and doubles the step (the step size quickly finds its scale while the
differences needed by the higher orders accumulate).

**Stiffness indicator** (DE): a problem that keeps the order at 4 or below for 50
consecutive accepted steps is probably stiff (an explicit method is then limited by
stability, not accuracy, and prefers low orders). :attr:`DEAdams.stiff` is set when the
counter reaches 50 and cleared by the next step of higher order.

Left out of DE: the round-off control of tolerances near machine precision (DE's NORND
branch) and the output interpolation (INTRP); instead a step can be clipped to end exactly
at ``t_stop``, and the step is capped by ``h_max``.

State is kept in numpy arrays, the differences as a (max_order + 2, n) array ``phi``;
all component work is vectorized.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

MAX_ORDER = 12
STIFF_ORDER = 4          # DE: orders ≤ 4 …
STIFF_STEPS = 50         # … for 50 consecutive steps indicate stiffness
FOURU = 4.0 * np.finfo(float).eps / 2.0    # 4 × unit round-off (smallest relative step)


class DEAdamsError(RuntimeError):
    """The step cannot proceed (step too small for the arithmetic, non-finite estimates)."""


@dataclass(frozen=True)
class StepResult:
    """Outcome of one attempted step."""

    accepted: bool
    t: float                # time after the attempt (t_{n+1} if accepted, else t_n)
    h: float                # the step size attempted
    order: int              # the order k of the attempt (predictor k, corrector k + 1)
    error: float            # err, the local error estimate tested against tol
    h_next: float           # the step proposed for the next attempt
    order_next: int
    evaluations: int        # evaluations of f in this attempt (1 if rejected, 2 if accepted)
    stiff: bool             # the stiffness indicator after this attempt


@dataclass(frozen=True)
class Coefficients:
    """Variable-step coefficients of one step of order k (entry i − 1 holds index i)."""

    psi: np.ndarray         # ψ_1..ψ_k (n+1)
    alpha: np.ndarray       # α_1..α_k
    beta: np.ndarray        # β_1..β_k
    sigma: np.ndarray       # σ_1..σ_{k+1}
    g: np.ndarray           # g_1..g_{k+1}


def error_constants(m: int) -> np.ndarray:
    """|γ*_j|, j = 0..m: the constant-step Adams–Moulton error constants, from γ*_0 = 1 and
    Σ_{i=0..j} γ*_i / (j + 1 − i) = 0 (j ≥ 1)."""
    gs = np.zeros(m + 1)
    gs[0] = 1.0
    for j in range(1, m + 1):
        gs[j] = -np.dot(gs[:j], 1.0 / np.arange(j + 1, 1, -1))
    return np.abs(gs)


def coefficients(h: float, psi_old: np.ndarray, k: int) -> Coefficients:
    """The coefficients of a step h of order k from ψ_i(n) (``psi_old``, i = 1..k − 1 used)."""
    psi = np.empty(k)
    psi[0] = h
    psi[1:] = h + psi_old[:k - 1]
    alpha = h / psi
    beta = np.ones(k)
    beta[1:] = np.cumprod(psi[:k - 1] / psi_old[:k - 1])
    sigma = np.ones(k + 1)
    sigma[1:] = np.cumprod(np.arange(1, k + 1) * alpha)
    g = np.empty(k + 1)
    w = 1.0 / np.arange(1, k + 2)                      # g_{1,q}, q = 1..k+1
    g[0] = w[0]
    for i in range(1, k + 1):                          # g_{i+1,q} from g_{i,q}
        w = w[:-1] - alpha[i - 1] * w[1:]
        g[i] = w[0]
    return Coefficients(psi, alpha, beta, sigma, g)


def weighted_rms(rows: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Default norm (paper §7 on every component): sqrt(Σ_i [row_i / max(1, |y_i|)]²)."""
    w = rows / np.maximum(1.0, np.abs(y))
    return np.sqrt(np.einsum("ij,ij->i", w, w))


class DEAdams:
    """One integration with the variable-order, variable-step Adams PECE method.

    Parameters
    ----------
    n : number of (local) components of y.
    tol : tolerance on the local error estimate in the norm ``norm``.
    norm : ``norm(rows, y) -> array`` of the norms of the rows of the (m, n) array
        ``rows``, weighted with y (default :func:`weighted_rms`). In MPI use it is
        collective and must return the same values on every rank: all step decisions
        derive from it, so every rank then takes the same steps.
    max_order : highest order k (1..12).
    h_max : largest step attempted.
    """

    def __init__(self, n: int, tol: float, norm=None, max_order: int = MAX_ORDER,
                 h_max: float = np.inf):
        if not tol > 0.0:
            raise ValueError(f"tol must be positive (got {tol})")
        if not 1 <= int(max_order) <= MAX_ORDER:
            raise ValueError(f"max_order must be in 1..{MAX_ORDER} (got {max_order})")
        if not h_max > 0.0:
            raise ValueError(f"h_max must be positive (got {h_max})")
        self.n, self.tol, self.max_order, self.h_max = int(n), float(tol), int(max_order), h_max
        self.norm = weighted_rms if norm is None else norm
        self.gstar = error_constants(self.max_order + 1)
        self.phi = None
        self.n_accepted = self.n_rejected = self.n_evaluations = self.n_corrections = 0
        self.max_order_used = 0

    # ------------------------------------------------------------------ set-up
    def start(self, t0: float, y0: np.ndarray, f0: np.ndarray, h0: float):
        """Begin at (t0, y0) with f0 = ẏ(t0) (y0 consistent) and the first step h0 > 0."""
        y0, f0 = np.asarray(y0, dtype=float), np.asarray(f0, dtype=float)
        if y0.shape != (self.n,) or f0.shape != (self.n,):
            raise ValueError(f"y0 and f0 must have shape ({self.n},)")
        if not h0 > 0.0:
            raise ValueError(f"the first step must be positive (got {h0})")
        self.t, self.y = float(t0), y0.copy()
        self.phi = np.zeros((self.max_order + 2, self.n))
        self.phi[0] = f0                                # φ_1 = f_0, φ_2 = 0
        self.psi = np.zeros(self.max_order + 1)         # ψ_i(n) of the accepted points
        self.h, self.k = float(h0), 1
        self.hold, self.kold, self.ns = 0.0, 0, 0
        self.phase1, self.ifail = True, 0
        self.kle4, self.stiff = 0, False

    # ------------------------------------------------------------------ checkpoints
    SCALARS = ("t", "h", "k", "hold", "kold", "ns", "phase1", "ifail", "kle4", "stiff",
               "n_accepted", "n_rejected", "n_evaluations", "n_corrections", "max_order_used")

    def state(self, gather=lambda a: a) -> dict:
        """Everything the next step depends on: the differences φ, ψ, order, step, the
        counters (``gather``: component arrays -> layout-independent ones)."""
        d = {k: getattr(self, k) for k in self.SCALARS}
        d.update(y=gather(self.y), phi=gather(self.phi), psi=self.psi.copy())
        return d

    def restore(self, state: dict, scatter=lambda a: a) -> None:
        for k in self.SCALARS:
            setattr(self, k, type(getattr(self, k, state[k]))(state[k]))
        self.y, self.phi = scatter(state["y"]), scatter(state["phi"])
        self.psi = np.asarray(state["psi"], dtype=float).copy()

    # ------------------------------------------------------------------ one step
    def step(self, f, t_stop: float | None = None) -> StepResult:
        """Attempt one step with the current order and step (capped by h_max and clipped to
        end exactly at ``t_stop`` if it would reach it). ``f(t, y_guess) -> (y, ẏ)``."""
        if self.phi is None:
            raise RuntimeError("DEAdams.step() before start()")
        h, t_new = self._step_size(t_stop)
        k = self.k
        ns = 0 if h != self.hold else self.ns
        ns = ns + 1 if ns <= self.kold else ns
        c = coefficients(h, self.psi, k)
        phistar = c.beta[:, None] * self.phi[:k]
        phip = np.cumsum(phistar[::-1], axis=0)[::-1]   # φ^p_i(n+1) = Σ_{j≥i} φ*_j(n)
        p = self.y + h * (c.g[:k] @ phistar)
        y_p, f_p = self._evaluate(f, t_new, p)
        e = f_p - phip[0]
        err, erk, erkm1, erkm2 = self._estimates(h, c, phip, e, y_p)
        knew = self._lowered_order(k, erk, erkm1, erkm2)
        if err > self.tol:
            self._reject(h, erk, knew)
            return StepResult(False, self.t, h, k, err, self.h, self.k, 1, self.stiff)
        y_c, f_c = self._evaluate(f, t_new, p + h * c.g[k] * e)
        self.n_corrections += 1
        self._accept(t_new, h, c, phip, f_c, y_c, ns)
        self._select_order_and_step(h, k, knew, erk, erkm1, y_c)
        self._count_stiffness(k)
        return StepResult(True, self.t, h, k, err, self.h, self.k, 2, self.stiff)

    def _step_size(self, t_stop):
        h = float(min(self.h, self.h_max))
        if h <= FOURU * abs(self.t):
            raise DEAdamsError(f"step {h:.3e} too small for the arithmetic at t = {self.t:.6g}")
        if t_stop is None:
            return h, self.t + h
        if not t_stop > self.t:
            raise ValueError(f"t_stop = {t_stop} is not after t = {self.t}")
        if self.t + h >= t_stop - FOURU * abs(t_stop):
            return t_stop - self.t, float(t_stop)
        return h, self.t + h

    def _evaluate(self, f, t, y_guess):
        y, yd = f(t, y_guess)
        y, yd = np.asarray(y, dtype=float), np.asarray(yd, dtype=float)
        if y.shape != (self.n,) or yd.shape != (self.n,):
            raise ValueError(f"f must return (y, ydot) of shape ({self.n},)")
        self.n_evaluations += 1
        return y, yd

    def _estimates(self, h, c, phip, e, y):
        """err and ERK(k), ERK(k−1), ERK(k−2) (0 where the order does not exist)."""
        k, gs, sg = len(c.alpha), self.gstar, c.sigma
        rows = [e] + [phip[k - j] + e for j in (1, 2) if k > j]    # φ_{k+1}, φ_k, φ_{k−1}
        nrm = np.asarray(self.norm(np.stack(rows), y), dtype=float)
        if not np.all(np.isfinite(nrm)):
            raise DEAdamsError(f"non-finite error estimate at t = {self.t:.6g} (step {h:.3e})")
        err = h * abs(c.g[k - 1] - c.g[k]) * nrm[0]
        erk = h * sg[k] * gs[k] * nrm[0]
        erkm1 = h * sg[k - 1] * gs[k - 1] * nrm[1] if k > 1 else 0.0
        erkm2 = h * sg[k - 2] * gs[k - 2] * nrm[2] if k > 2 else 0.0
        return float(err), float(erk), float(erkm1), float(erkm2)

    @staticmethod
    def _lowered_order(k, erk, erkm1, erkm2):
        if k == 2 and erkm1 <= 0.5 * erk:
            return 1
        if k > 2 and max(erkm1, erkm2) <= erk:
            return k - 1
        return k

    def _reject(self, h, erk, knew):
        """Nothing accepted changes; a smaller step (and maybe order) for the retry."""
        self.phase1 = False
        self.ifail += 1
        factor = 0.5
        if self.ifail >= 3:
            knew = 1
        if self.ifail > 3 and 0.5 * self.tol < 0.25 * erk:
            factor = np.sqrt(0.5 * self.tol / erk)
        self.h, self.k, self.ns = float(factor * h), knew, 0
        self.n_rejected += 1

    def _accept(self, t_new, h, c, phip, f_c, y_c, ns):
        k = len(c.alpha)
        ec = f_c - phip[0]                                 # φ_{k+1}(n+1)
        self.phi[k + 1] = ec - self.phi[k]                 # φ_{k+2}(n+1) (constant steps)
        self.phi[k] = ec
        self.phi[:k] = phip + ec
        self.psi[:k] = c.psi
        self.t, self.y = t_new, y_c
        self.hold, self.kold, self.ns, self.ifail = h, k, ns, 0
        self.n_accepted += 1
        self.max_order_used = max(self.max_order_used, k)

    def _select_order_and_step(self, h, k, knew, erk, erkm1, y_c):
        if knew == k - 1 or k == self.max_order:
            self.phase1 = False
        if self.phase1:
            self.k, self.h = k + 1, float(min(2.0 * h, self.h_max))
            return
        if knew == k - 1:
            k_next, erk_next = k - 1, erkm1
        elif k + 1 <= self.ns:
            erkp1 = h * self.gstar[k + 1] * float(self.norm(self.phi[k + 1][None, :], y_c)[0])
            k_next, erk_next = self._order_from_erkp1(k, erk, erkm1, erkp1)
        else:
            k_next, erk_next = k, erk
        self.k, self.h = k_next, float(min(h * self._step_factor(k_next, erk_next), self.h_max))

    def _order_from_erkp1(self, k, erk, erkm1, erkp1):
        if k == 1:
            raise_ = erkp1 < 0.5 * erk
        else:
            if erkm1 <= min(erk, erkp1):
                return k - 1, erkm1
            raise_ = erkp1 < erk
        if raise_ and k < self.max_order:
            return k + 1, erkp1
        return k, erk

    def _step_factor(self, k, erk):
        half = 0.5 * self.tol
        if half >= erk * 2.0 ** (k + 1):
            return 2.0
        if half >= erk:
            return 1.0
        return max(0.5, min(0.9, float(half / erk) ** (1.0 / (k + 1))))

    def _count_stiffness(self, k):
        if k > STIFF_ORDER:
            self.kle4, self.stiff = 0, False
            return
        self.kle4 += 1
        if self.kle4 >= STIFF_STEPS:
            self.stiff = True
