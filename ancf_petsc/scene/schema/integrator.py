"""``[integrator]``: the solution method and its keys (one variant per method)."""

from __future__ import annotations

from ..checks import POSITIVE, Rule, at_least, between, in_range, not_greater_than, one_of
from ..errors import SceneError
from ..kinds import BOOL, FLOAT, INT, OPTIONS, STRING
from ..spec import OPTIONAL, Field, Table, Variant

def _fixed_step(table: dict) -> bool:
    m = table["method"]
    return (m in ("static", "kinematic", "tlismni_hht")
            or (m == "tlismni_adams" and table.get("fixed_step"))
            or (m == "ts_alpha" and table.get("tol") is None))


def _dt_required(table: dict, path: str) -> None:
    if table["dt"] is None and _fixed_step(table):
        raise SceneError(f"{path}.dt", "missing required key (the step of a fixed-step method"
                         + (": give `tol` for variable steps" if table["method"] == "ts_alpha"
                            else "") + ")")


STEP_LIMIT_FIELDS = (
    Field("dt_max", FLOAT, "Largest step (default t_end).", unit="s", default=OPTIONAL,
          check=POSITIVE),
    Field("dt_min", FLOAT, "Smallest step before the run fails.", unit="s", default=1e-14,
          check=POSITIVE),
)
"""Step limits of the variable-step methods."""

ADAPTIVE_STEP_FIELDS = STEP_LIMIT_FIELDS + (
    Field("cond_max", FLOAT, "Re-select the independent coordinates when the 1-norm "
          "condition estimate of the dependent constraint Jacobian block exceeds it.",
          default=5.0, check=at_least(1.0)),
)
"""Step control and partitioning keys of the variable-step TLISMNI-based methods."""


def max_halvings_field(default: int = 10) -> Field:
    return Field("max_halvings", INT, "Halvings of dt allowed when a step is rejected "
                 "(outer loop or Newton not converged, inner-loop failure, NaN); the "
                 "smallest step is dt/2^max_halvings, and every accepted sub-step doubles the "
                 "step back toward dt. 0: no retries.", default=default, check=at_least(0))


OUTER_FIELD = Field(
    "outer", STRING, "Outer-loop iteration: 'functional' (the paper's: fixed-point iteration "
    "with the constant mass matrix, no force differentiation; it converges only for steps "
    "h below about 1/omega_max) or 'newton' (Newton with the analytic tangent on the "
    "independent coordinates, constraints eliminated by the augmented system "
    "[[M_hat, C_q^T], [C_q, 0]]; not bounded by omega_max).", default="functional",
    check=one_of("functional", "newton"))

INTEGRATOR = Table(
    fields=(
        Field("method", STRING, "Solution method (selects the keys below)."),
        Field("t_end", FLOAT, "Final time (for static: end of the load-stepping ramp time).",
              unit="s", check=POSITIVE),
        Field("dt", FLOAT, "Time step (load step for static; the first step of the "
                           "variable-step methods, which estimate it from the initial "
                           "accelerations when it is not given: h = min(t_end/10, dt_max, "
                           "0.5 sqrt(2 tol max(1, |x_i|) / |a_i|)) over the positions x_i and "
                           "their accelerations a_i).", unit="s", default=OPTIONAL,
              check=POSITIVE),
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
        Field("initial_velocity", STRING, "How the initial velocities are made consistent "
              "with the velocity-level constraints C_q q' = -C_t at t = 0 (constrained scenes): "
              "'rigid' (the given velocities v0 completed by the least-kinetic-energy rigid "
              "motion of the bodies that satisfies the constraints, q' = v0 + R theta, R the "
              "rigid velocity fields of each group of bodies, then projected as 'projection' "
              "does: a driven mechanism starts moving as a rigid whole, without a deformation "
              "rate), 'projection' (the consistent velocities closest to v0 in kinetic energy, "
              "q' = v0 - M^-1 C_q^T (C_q M^-1 C_q^T)^-1 (C_q v0 + C_t): flexible bodies may "
              "start with a deformation rate) or 'independent' (eq. 19: the given velocities "
              "of the independent coordinates are kept, the dependent ones follow). Consistent "
              "given velocities are kept by all three. The residuals at t = 0 are reported "
              "(`initial_residuals`).",
              default="rigid", check=one_of("rigid", "projection", "independent")),
        Field("max_steps", INT, "Step budget: accepted plus rejected steps (load steps for "
              "static); a run that would need more stops with an error naming it.",
              default=10_000_000, check=at_least(1)),
        Field("petsc_options", OPTIONS, "PETSc options (name without '-' -> value), set "
                                        "under the integrator's options prefix for the whole "
                                        "run (every solver reads them).",
              default={}),
    ),
    discriminator="method",
    variants={
        "static": Variant("Static equilibrium with PETSc SNES, stepping the loads along "
                          "their ramps at t = dt, 2 dt, ..., t_end (a load step whose Newton "
                          "iteration fails is retried with halved increments).",
                          fields=(max_halvings_field(10),)),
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
                    max_halvings_field(10),
                    OUTER_FIELD)),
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
                    OUTER_FIELD,
                    Field("order", INT, "Order of the Adams formulas: 3 (the paper's AB3 "
                          "predictor / AM3 corrector) or 2 (AB2 / AM2, the trapezoidal "
                          "corrector). AM3 is not A-stable (Dahlquist: no multistep method "
                          "of order > 2 is): its amplification factor tends to 1.72 for "
                          "h omega -> infinity, so with outer = 'newton' the step of a stiff "
                          "undamped model stays bounded by stability (h omega_max below ~1); "
                          "AM2 is A-stable and is not.", default=3, check=in_range(2, 3)),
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
            "and the analytic tangent; constraints as an index-3 DAE enforced at the end of "
            "each step. Fixed step dt without `tol` (a step whose Newton iteration fails is "
            "retried with halved steps on the grid), error-controlled with `tol` (dt is then "
            "the first step).",
            fields=(Field("rho_infinity", FLOAT, "Spectral radius at infinite frequency "
                          "(1: no numerical damping).", default=1.0, check=between(0, 1)),
                    Field("tol", FLOAT, "Local error tolerance: variable steps when given. "
                          "The error estimate is ALPHA2's (second backward difference of the "
                          "solution over the last three steps, TSEvaluateWLTE_Alpha), measured "
                          "as max_i |e_i| / (tol max(1, |x_i|)) over the entries chosen by "
                          "`error_norm`; a step is accepted when this is at most 1 and the next "
                          "step is h 0.9 (1/err)^(1/2), within [0.2 h, 2 h].", unit="m",
                          default=OPTIONAL, check=POSITIVE),
                    Field("error_norm", STRING, "Entries in the error estimate (with `tol`): "
                          "'positions' (the position vectors r of the ANCF nodes, in m, and every "
                          "coordinate of a rigid body's reference node) or 'petsc' "
                          "(PETSc's TSAdapt 'basic' on every coordinate and its velocity, "
                          "atol = rtol = tol; the -ts_adapt_* options apply).",
                          default="positions", check=one_of("positions", "petsc")),
                    ) + STEP_LIMIT_FIELDS + (
                    Field("max_rejections", INT, "Consecutive rejected attempts of one step "
                          "before the run fails (PETSc's -ts_max_step_rejections); after a "
                          "Newton failure the step is retried 4 times shorter "
                          "(-ts_adapt_scale_solve_failed) and grows back afterwards.",
                          default=10, check=at_least(0)),
                    Field("jacobian_lag", INT, "Newton's Jacobian is rebuilt every "
                          "jacobian_lag-th iteration, counted across steps (PETSc's "
                          "-snes_lag_jacobian with -snes_lag_jacobian_persists): 1 is full "
                          "Newton, larger values are modified Newton (fewer tangents and "
                          "factorizations, more iterations).", default=1, check=at_least(1)),
                    )),
    },
    rules=(not_greater_than("dt", "t_end"), Rule("`dt` is required by the fixed-step methods "
           "(static, kinematic, tlismni_hht, tlismni_adams with fixed_step, ts_alpha without "
           "tol)", _dt_required)),
)

CONSTRAINED_METHODS = ("static", "kinematic", "tlismni_hht", "tlismni_adams", "explicit_adams",
                       "ts_alpha")
"""Integrator methods that solve joint constraints (and thus accept rigid bodies)."""
