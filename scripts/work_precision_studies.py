"""The published work–precision studies (``python scripts/work_precision.py --study NAME``).

Each study names its scene, horizon, methods and one ladder per method (the labels of
``work_precision.LADDERS``), the reference step, the probes of its error quantities and a
step budget; ``bash scripts/work_precision_all.sh`` runs them all and publishes
``docs/work_precision/<name>.{png,json}``. The ladders are sized from measured step costs
on this machine so that the whole set runs in about an hour on one core:

- fixed-step implicit methods (TS alpha, TLISMNI/HHT Newton): steps halved (÷4 in error at
  order 2) from a few steps per period of the lowest resolved vibration down to where the
  error approaches the reference's;
- the functional (paper) TLISMNI methods and explicit Adams are bounded by h ω_max ≲ 1, so
  their cost hardly depends on the setting: TLISMNI/HHT's ladder is the largest stable steps
  (dt ≈ 0.5/ω_max and below), TLISMNI/Adams' and explicit Adams' the tolerances, the
  paper's TLISMNI/Adams point (η = 10, n_it = 5, tol 1e-6) always included;
- the reference step ``ref_dt`` is below every ladder step, so that the reference (checked
  by Richardson over ref_dt, 2 ref_dt, 4 ref_dt and against ``ref2``, a second method) is
  more accurate than the errors the study reports as measured.

``omitted`` says, per method left out, why (the text goes into the JSON and the README).
"""

from __future__ import annotations

E_PENDULUM = "materials.steel.young"

STUDIES = {
    # --------------------------------------------------------------- §8.4 pendulum, E = 2e11
    # omega_max = 2 pi 162 kHz = 1.02e6 rad/s (scripts/bench_pendulum.py, `ancf-petsc modes`)
    "pendulum_2e11": {
        "section": "8.4", "scene": "examples/planar_pendulum.toml",
        "sets": [f"{E_PENDULUM}=2e11"], "t_end": 0.02,
        "ladders": {
            "ts_alpha": [1e-4, 2.5e-5, 6.25e-6, 3.125e-6],
            "ts_alpha_rho1": [2.5e-5, 6.25e-6, 2.5e-6, 1.25e-6],
            "ts_alpha_rho1_lag": [6.25e-6, 2.5e-6, 1.25e-6, 5e-7, 2.5e-7],
            "ts_alpha_adaptive": [1e-6, 1e-8, 1e-10, 1e-11],
            "tlismni_hht_newton": [1e-4, 2.5e-5, 6.25e-6, 3.125e-6],
            "tlismni_hht_newton_trapezoidal": [6.25e-6, 2.5e-6, 1.25e-6],
            "tlismni_adams_newton": [1e-6, 1e-8, 1e-10],
            "explicit_adams": [1e-4, 1e-6, 1e-8],
            "tlismni_adams": [1e-6],
            "tlismni_hht": [4.9e-7],
        },
        # 9.8e-8 s: at 4.9e-8 s (409 600 steps) the solution moved 8.5e-11 m away from both
        # 9.8e-8 and explicit Adams (accumulated round-off and Newton tolerance)
        "ref_dt": 6.25e-6 / 64,
        "ref2": {"method": "explicit_adams", "tol": 1e-9, "dt": 1e-5},
        "omitted": {
            "tlismni_adams": "one point (tol 1e-6, the paper's): bounded by h omega_max, "
                             "it costs about the same at every tolerance (67 s here)",
            "tlismni_hht": "one point (dt = 0.5/omega_max = 4.9e-7 s): the functional outer "
                           "loop does not converge above ~1/omega_max; smaller steps only cost "
                           "more at errors below the reference's"},
    },
    # --------------------------------------------------------------- §8.4 pendulum, E = 2e9
    # omega_max = 1.02e5 rad/s: the functional methods need h <~ 1e-5
    "pendulum_2e9": {
        "section": "8.4", "scene": "examples/planar_pendulum.toml",
        "sets": [f"{E_PENDULUM}=2e9"], "t_end": 0.05,
        "ladders": {
            "ts_alpha": [4e-4, 1e-4, 2.5e-5, 6.25e-6],
            "ts_alpha_adaptive": [1e-6, 1e-8, 1e-10],
            "tlismni_hht_newton": [4e-4, 1e-4, 2.5e-5, 6.25e-6],
            "tlismni_adams_newton": [1e-6, 1e-8, 1e-10],
            "explicit_adams": [1e-4, 1e-6, 1e-8],
            "tlismni_adams": [1e-4, 1e-6, 1e-8],
            "tlismni_hht": [4.9e-6, 2.5e-6, 1.25e-6],
        },
        # 3.1e-7 s: at 1.56e-7 s (320 000 steps) TS alpha ends 3.8e-10 m away from explicit
        # Adams (tol 1e-8, 1e-10), TLISMNI/Adams (tol 1e-8) and itself at 3.1e-7 s, which
        # agree to 1e-11 m
        "ref_dt": 3.125e-7,
        "ref2": {"method": "explicit_adams", "tol": 1e-10, "dt": 1e-5},
    },
    # --------------------------------------------------------------- §8.4 pendulum, E = 2e7
    # omega_max = 1.02e4 rad/s
    "pendulum_2e7": {
        "section": "8.4", "scene": "examples/planar_pendulum.toml",
        "sets": [f"{E_PENDULUM}=2e7"], "t_end": 0.5,
        "ladders": {
            "ts_alpha": [4e-3, 1e-3, 2.5e-4, 6.25e-5],
            "ts_alpha_adaptive": [1e-5, 1e-7, 1e-9],
            "tlismni_hht_newton": [4e-3, 1e-3, 2.5e-4, 6.25e-5],
            "tlismni_adams_newton": [1e-5, 1e-7, 1e-9],
            "explicit_adams": [1e-4, 1e-6, 1e-8],
            "tlismni_adams": [1e-4, 1e-6, 1e-8],
            "tlismni_hht": [4.9e-5, 2.5e-5],
        },
        # TS alpha at 6.25e-6 s (80 000 steps) is still 2.4e-9 m from explicit Adams (tol
        # 1e-8 and 1e-10) and TLISMNI/Adams (tol 1e-8), which agree to 2e-11 m, and it
        # cannot take many more steps (the 2e9 and 2e11 studies): explicit Adams is the
        # reference, TLISMNI/Adams its check
        "ref_dt": 6.25e-6,
        "ref2": {"method": "explicit_adams", "tol": 1e-10, "dt": 1e-5},
        "ref3": {"method": "tlismni_adams", "tol": 1e-8, "dt": 1e-5}, "ref_use": "ref2",
    },
    # --------------------------------------------------------------- §8.1 cantilever
    # 10 beam3d elements, tip force ramped over 0.01 s; explicit Adams' step ~2.2e-6 s
    "cantilever_undamped": {
        "section": "8.1", "scene": "examples/cantilever_dynamic.toml", "sets": [],
        "t_end": 0.02,
        "ladders": {
            "ts_alpha": [4e-4, 2e-4, 1e-4, 5e-5, 2.5e-5],
            "ts_alpha_rho1": [4e-4, 2e-4, 1e-4, 5e-5, 2.5e-5],
            "ts_alpha_adaptive": [1e-5, 1e-7, 1e-9],
            "tlismni_hht_newton": [4e-4, 2e-4, 1e-4, 5e-5, 2.5e-5],
            "tlismni_adams_newton": [1e-5, 1e-7, 1e-9],
            "explicit_adams": [1e-4, 1e-6, 1e-8],
            "tlismni_adams": [1e-4, 1e-6, 1e-8],
            "tlismni_hht": [5e-7],
        },
        # TS alpha at 1e-6 s converges at order 2.0 to explicit Adams (1.3e-8, 3.2e-9,
        # 8.1e-10 m at 4, 2, 1 us): explicit Adams is the reference, TLISMNI/Adams the check
        "ref_dt": 1e-6, "max_steps": 200000,
        "ref2": {"method": "explicit_adams", "tol": 1e-10, "dt": 1e-6},
        "ref3": {"method": "tlismni_adams", "tol": 1e-8, "dt": 1e-5}, "ref_use": "ref2",
    },
    "cantilever_damped": {
        "section": "8.1", "scene": "examples/cantilever_damped.toml", "sets": [],
        "t_end": 0.02,
        "ladders": {
            "ts_alpha": [4e-4, 2e-4, 1e-4, 5e-5, 2.5e-5],
            "ts_alpha_rho1": [4e-4, 2e-4, 1e-4, 5e-5, 2.5e-5],
            "ts_alpha_adaptive": [1e-5, 1e-7, 1e-9],
            "tlismni_hht_newton": [4e-4, 2e-4, 1e-4, 5e-5, 2.5e-5],
            "tlismni_adams_newton": [1e-5, 1e-7, 1e-9],
            "explicit_adams": [1e-4, 1e-6, 1e-8],
            "tlismni_adams": [1e-4, 1e-6, 1e-8],
        },
        "omitted": {
            "tlismni_hht": "refused: at dt = 2.5e-7 s the step budget (200 000 attempts) ran "
                           "out at t = 0.0197 s of 0.02 (139 373 accepted, 60 627 rejected by "
                           "the functional outer loop; 348 s wall here): the damped model's "
                           "step bound is ~3x lower (explicit Adams' step ~7.5e-7 s against "
                           "~2.2e-6 s undamped)"},
        # TS alpha at 1e-6 s converges at order 2.0 to explicit Adams (1.3e-8, 3.2e-9,
        # 8.1e-10 m at 4, 2, 1 us): explicit Adams is the reference, TLISMNI/Adams the check
        "ref_dt": 1e-6, "max_steps": 200000,
        "ref2": {"method": "explicit_adams", "tol": 1e-10, "dt": 1e-6},
        "ref3": {"method": "tlismni_adams", "tol": 1e-8, "dt": 1e-5}, "ref_use": "ref2",
    },
    # --------------------------------------------------------------- §5.2 rod
    # one beam3d element (E = 5e6) and a 1 kg mass: omega = 70.7 rad/s, period 0.089 s
    "rod": {
        "section": "5.2", "scene": "examples/rod_verification.toml", "sets": [],
        "t_end": 0.2, "tip": "mass",
        "ladders": {
            "ts_alpha": [4e-3, 2e-3, 1e-3, 5e-4, 2.5e-4],
            "ts_alpha_rho1": [4e-3, 2e-3, 1e-3, 5e-4, 2.5e-4],
            "ts_alpha_adaptive": [1e-6, 1e-8, 1e-10],
            "tlismni_hht_newton": [4e-3, 2e-3, 1e-3, 5e-4, 2.5e-4],
            "tlismni_adams_newton": [1e-6, 1e-8, 1e-10],
            "explicit_adams": [1e-4, 1e-6, 1e-8],
            "tlismni_adams": [1e-4, 1e-6, 1e-8],
            "tlismni_hht": [4e-6, 2e-6],
        },
        "ref_dt": 2.5e-4 / 32,
        "ref2": {"method": "explicit_adams", "tol": 1e-10, "dt": 1e-6},
    },
    # --------------------------------------------------------------- §8.2 moving-base pendulum
    # 4 beam3d elements of rubber (neo-Hookean, paper form, k = 1e9), prescribed base motion;
    # the det J oscillation is at 14.6 kHz; explicit Adams' step ~2.2e-6 s, TLISMNI/Adams'
    # (tol 1e-6) ~2.8e-7 s
    "pendulum_moving_base": {
        "section": "8.2", "scene": "examples/pendulum_moving_base.toml", "sets": [],
        "t_end": 0.01, "pin": None, "deform": ["r_y", "det_J"],
        "ladders": {
            "ts_alpha": [2e-5, 1e-5, 5e-6, 2.5e-6],
            "ts_alpha_rho1": [2e-5, 1e-5, 5e-6, 2.5e-6],
            "ts_alpha_adaptive": [1e-5, 1e-7, 1e-9],
            "tlismni_hht_newton": [2e-5, 1e-5, 5e-6, 2.5e-6],
            "tlismni_adams_newton": [1e-5, 1e-7, 1e-9],
            "explicit_adams": [1e-4, 1e-6, 1e-8],
            "tlismni_adams": [1e-6],
            "tlismni_hht": [2e-7],
        },
        # TS alpha at 6.25e-7 s is not in its asymptotic range (observed order 0.7; the
        # paper form's volumetric vibration): explicit Adams is the reference, the paper's
        # TLISMNI/Adams (tol 1e-6) its check
        "ref_dt": 2.5e-6 / 4,
        "ref2": {"method": "explicit_adams", "tol": 1e-10, "dt": 1e-6},
        "ref3": {"method": "tlismni_adams", "tol": 1e-6, "dt": 1e-5}, "ref_use": "ref2",
        "omitted": {
            "tlismni_adams": "one point (tol 1e-6, the paper's): 35 000 steps in 0.01 s, "
                             "bounded by h omega_max at every tolerance",
            "tlismni_hht": "one point (dt = 2e-7 s, a stable functional step)"},
    },
    # --------------------------------------------------------------- §8.5 slider crank
    # 8 beam2d elements (E = 2e8), rigid crank and slider, driven crank
    "slider_crank": {
        "section": "8.5", "scene": "examples/slider_crank_flexible.toml", "sets": [],
        "t_end": 0.1, "tip": "slider", "pin": "slider", "pin_columns": [1],
        "ladders": {
            "ts_alpha": [1e-3, 5e-4, 2.5e-4, 1.25e-4, 6.25e-5],
            "ts_alpha_rho1": [1e-3, 5e-4, 2.5e-4, 1.25e-4, 6.25e-5],
            "ts_alpha_adaptive": [1e-5, 1e-7, 1e-9],
            "tlismni_hht_newton": [1e-3, 5e-4, 2.5e-4, 1.25e-4, 6.25e-5],
            "tlismni_adams_newton": [1e-5, 1e-7, 1e-9],
            "explicit_adams": [1e-4, 1e-6, 1e-8],
            "tlismni_adams": [1e-4, 1e-6, 1e-8],
            "tlismni_hht": [4e-5, 2e-5, 1e-5],
        },
        "ref_dt": 6.25e-5 / 16,
        "ref2": {"method": "explicit_adams", "tol": 1e-10, "dt": 1e-6},
    },
    # --------------------------------------------------------------- §8.3 tire
    # 24 plate elements, ~0.08 s per implicit step here; explicit Adams' step ~5e-6 s
    "tire": {
        "section": "8.3", "scene": "examples/tire_pressurization.toml", "sets": [],
        "t_end": 0.004, "tip": "crown", "pin": None,
        "ladders": {
            "ts_alpha": [4e-4, 2e-4, 1e-4, 5e-5],
            "ts_alpha_rho1": [4e-4, 2e-4, 1e-4, 5e-5],
            "ts_alpha_adaptive": [1e-5, 1e-6, 1e-7],
            "tlismni_hht_newton": [4e-4, 2e-4, 1e-4],
            "explicit_adams": [1e-4, 1e-6],
            "tlismni_adams": [1e-6],
        },
        "ref_dt": 5e-5 / 8,
        "omitted": {
            "tlismni_adams": "one point (tol 1e-6, the paper's): ~0.15 s per step here and "
                             "a step ~4e-6 s bounded by h omega_max",
            "explicit_adams": "two tolerances: its step is bounded by h omega_max (~5e-6 s), "
                              "so each costs ~1 min here",
            "tlismni_adams_newton": "not run: ~0.2 s per step (the tangent of 24 plates and "
                                    "the 288 attachment equations) at order 2 steps",
            "tlismni_hht": "not run: at dt = 2.5e-6 s the functional outer loop fails on 336 "
                           "of 690 attempts (34 s CPU for 1e-4 s here); 0.004 s would take "
                           "20+ min at the stable step"},
    },
}


def study_names() -> list[str]:
    return list(STUDIES)
