"""``[integrator]``: the solution method and its keys (one variant per method)."""

from __future__ import annotations

from ..checks import POSITIVE, at_least, between, in_range, not_greater_than, one_of
from ..kinds import BOOL, FLOAT, INT, OPTIONS, STRING
from ..spec import OPTIONAL, Field, Table, Variant

ADAPTIVE_STEP_FIELDS = (
    Field("dt_max", FLOAT, "Largest step (default t_end).", unit="s", default=OPTIONAL,
          check=POSITIVE),
    Field("dt_min", FLOAT, "Smallest step before the run fails.", unit="s", default=1e-14,
          check=POSITIVE),
    Field("max_steps", INT, "Step budget (accepted and rejected).", default=10_000_000,
          check=at_least(1)),
    Field("cond_max", FLOAT, "Re-select the independent coordinates when the 1-norm "
          "condition estimate of the dependent constraint Jacobian block exceeds it.",
          default=5.0, check=at_least(1.0)),
)
"""Step control and partitioning keys of the variable-step TLISMNI-based methods."""

INTEGRATOR = Table(
    fields=(
        Field("method", STRING, "Solution method (selects the keys below)."),
        Field("t_end", FLOAT, "Final time (for static: end of the load-stepping ramp time).",
              unit="s", check=POSITIVE),
        Field("dt", FLOAT, "Time step (initial step for adaptive methods; load step for "
                           "static).", unit="s", check=POSITIVE),
        Field("newton_rtol", FLOAT, "Relative residual tolerance of Newton iterations.",
              default=1e-10, check=POSITIVE),
        Field("newton_atol", FLOAT, "Absolute residual tolerance of Newton iterations.",
              unit="N", default=1e-8, check=POSITIVE),
        Field("newton_stol", FLOAT, "Newton step tolerance: converged when the update is "
                                    "below newton_stol times the norm of the coordinates "
                                    "(reaches the round-off floor of stiff models).",
              default=1e-12, check=POSITIVE),
        Field("newton_max_it", INT, "Maximum Newton iterations per solve.", default=25,
              check=at_least(1)),
        Field("petsc_options", OPTIONS, "PETSc options (name without '-' -> value), set "
                                        "under the integrator's options prefix.",
              default={}),
    ),
    discriminator="method",
    variants={
        "static": Variant("Static equilibrium with PETSc SNES, stepping the loads along "
                          "their ramps at t = dt, 2 dt, ..., t_end."),
        "kinematic": Variant(
            "Kinematic analysis of a fully constrained, driven mechanism (0 degrees of "
            "freedom: as many independent constraint equations as free coordinates): at "
            "t = k dt positions (Newton on the constraints, paper eq. 18, tolerance "
            "newton_rtol max(1, |q|)), velocities (eq. 19) and accelerations (eq. 17) with "
            "the TLISMNI core. Fails before stepping if the mechanism has degrees of freedom."),
        "tlismni_hht": Variant(
            "TLISMNI/HHT (paper section 6, DESIGN section 5) for constrained systems (joints, "
            "rigid bodies), nominal step dt on the grid t_k = k dt (a rejected step is retried "
            "with halved steps that end on the grid): HHT-alpha with beta = (1 - alpha)^2/4, "
            "gamma = (1 - 2 alpha)/2 advances the independent coordinates (Newmark formulas); "
            "the equilibrium is alpha-weighted on the whole generalized force, "
            "M a_{n+1} = (1 + alpha) F_{n+1} - alpha F_n (F = Q - C_q^T lambda), iterated on "
            "the accelerations (outer loop, at most n_it times) with the constant mass matrix "
            "of eq. 17 as iteration matrix, no force differentiation; the inner loop gives "
            "the dependent coordinates (Newton on eq. 18, tolerance newton_rtol max(1, |q|)), "
            "velocities (eq. 19) and accelerations (eq. 17).",
            fields=(Field("alpha", FLOAT, "HHT alpha (0: trapezoidal rule, no numerical "
                          "damping; more negative: more damping of high frequencies).",
                          default=-0.3, check=between(-1.0 / 3.0, 0.0)),
                    Field("n_it", INT, "Maximum outer-loop iterations per step (paper: 5).",
                          default=5, check=at_least(1)),
                    Field("outer_tol", FLOAT, "Outer-loop tolerance on the change of the "
                          "independent accelerations, relative to max(1, |a_i|).",
                          default=1e-8, check=POSITIVE),
                    Field("cond_max", FLOAT, "Re-select the independent coordinates when the "
                          "1-norm condition estimate of the dependent constraint Jacobian "
                          "block exceeds it (keeps the outer loop contractive).",
                          default=5.0, check=at_least(1.0)),
                    Field("max_halvings", INT, "Halvings of dt allowed when a step is rejected "
                          "(outer loop not converged in n_it, inner-loop failure, NaN); the "
                          "smallest step is dt/2^max_halvings. 0: no retries.", default=10,
                          check=at_least(0)),
                    Field("max_steps", INT, "Step budget (accepted and rejected).",
                          default=10_000_000, check=at_least(1)))),
        "tlismni_adams": Variant(
            "TLISMNI/Adams (paper sections 6.3 and 7): constant third order, variable step. "
            "Adams-Bashforth predictor and Adams-Moulton corrector (variable-step "
            "coefficients) on the state y = (q, q'), the corrector iterated at most n_it "
            "times (outer loop, functional iteration: no force differentiation), the inner "
            "loop (eqs. 18, 19, 17) at every evaluation. Error |e| = sqrt(sum((y_cr - "
            "y_pr)_i / max(1, |y_cr,i|))^2) over the independent components; with stiffness "
            "detection (eqs. 20, 21) the stiff components are left out of it (eq. 22). `dt` "
            "is the first step.",
            fields=(Field("tol", FLOAT, "Error tolerance on |e| (paper section 7).",
                          default=1e-6, check=POSITIVE),
                    Field("n_it", INT, "Maximum outer-loop (corrector) iterations per step "
                          "(paper: 5).", default=5, check=at_least(1)),
                    Field("outer_tol", FLOAT, "The corrector iteration has converged when "
                          "the weighted norm of its last change is below outer_tol "
                          "(default tol / 10).", default=OPTIONAL, check=POSITIVE),
                    Field("fixed_step", BOOL, "Constant step dt, no error control (for "
                          "convergence studies; |e| is still computed and logged).",
                          default=False),
                    Field("error_components", STRING, "Components of y in the error |e| "
                          "and the outer-loop test: 'state' (positions and velocities of the "
                          "independent coordinates, 2N) or 'coordinates' (their positions "
                          "only: the sum i = 1..N of section 7 read literally).",
                          default="state", check=one_of("state", "coordinates")),
                    Field("convergence_test", STRING, "Components in the outer-loop "
                          "convergence test once the stiffness flag is set: 'non_stiff' (the "
                          "components of eq. 22) or 'all' (every independent component).",
                          default="all", check=one_of("non_stiff", "all")),
                    Field("stiffness_detection", BOOL, "Detect stiff components (eqs. 20, "
                          "21) and leave them out of the error (eq. 22).", default=True),
                    Field("eta", FLOAT, "Stiffness threshold on w (eq. 21).", default=10.0,
                          check=POSITIVE),
                    Field("stiff_steps", INT, "Consecutive steps with max(w) > eta that set "
                          "the stiffness flag (and without, that clear it).", default=50,
                          check=at_least(1)),
                    Field("stiff_repeats", INT, "A component is stiff when it jumped "
                          "(w > eta) at least this often within the last stiff_steps to "
                          "2 stiff_steps steps.", default=3, check=at_least(1)),
                    Field("s_guard", FLOAT, "Guard of eq. 20: a component whose earlier "
                          "derivative is below s_guard times the largest of its kind "
                          "(coordinate rates or accelerations) is not tested.",
                          default=1e-6, check=between(0.0, 1.0)),
                    ) + ADAPTIVE_STEP_FIELDS),
        "explicit_adams": Variant(
            "Explicit variable-order (1 to max_order), variable-step Adams PECE in divided-"
            "difference form, in the style of Shampine and Gordon's DE: Adams-Bashforth "
            "predictor of order k, evaluation (inner loop), Adams-Moulton corrector of order "
            "k + 1, evaluation (inner loop); error estimate and order selection from the "
            "modified divided differences, error norm as in paper section 7 over the "
            "independent components. `dt` is the first step.",
            fields=(Field("tol", FLOAT, "Local error tolerance (weights max(1, |y|)).",
                          default=1e-6, check=POSITIVE),
                    Field("max_order", INT, "Highest Adams order.", default=12,
                          check=in_range(1, 12)),
                    ) + ADAPTIVE_STEP_FIELDS),
        "ts_alpha": Variant(
            "PETSc TS ALPHA2 (generalized-alpha for second-order systems) with Newton "
            "and the analytic tangent.",
            fields=(Field("rho_infinity", FLOAT, "Spectral radius at infinite frequency "
                          "(1: no numerical damping).", default=1.0, check=between(0, 1)),)),
    },
    rules=(not_greater_than("dt", "t_end"),),
)

CONSTRAINED_METHODS = ("kinematic", "tlismni_hht", "tlismni_adams", "explicit_adams", "ts_alpha")
"""Integrator methods that solve joint constraints (and thus accept rigid bodies)."""
