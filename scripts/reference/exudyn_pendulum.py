#!/usr/bin/env python
"""The §8.4 planar pendulum in Exudyn (a peer code), for a side-by-side CPU comparison.

Not part of ancf_petsc: it needs Exudyn in its own environment, e.g.
``python3 -m venv /tmp/exu && /tmp/exu/bin/pip install exudyn==1.13.6``; then
``/tmp/exu/bin/python scripts/reference/exudyn_pendulum.py [--young 2e11] [--t-end 1] [--dt 1e-4]``.

Model: 8 ANCF Cable2D elements (Euler–Bernoulli, 36 coordinates), L = 0.4 m, 0.04 × 0.04 m,
ρ = 7800, pinned at one end (position fixed, slope free), released horizontal under
g = 9.81; generalized-α with ρ∞ = 0.9 at a fixed step, modified Newton (Jacobian kept while
it converges). The last line is JSON: cpu_s (process CPU time of the solve), wall_s, steps,
tip (x, y at t_end), and the setting.
"""

import argparse
import json
import time

import numpy as np


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--young", type=float, default=2e11)
    ap.add_argument("--t-end", type=float, default=1.0)
    ap.add_argument("--dt", type=float, default=1e-4)
    ap.add_argument("--rho-infinity", type=float, default=0.9)
    ap.add_argument("--newton-rtol", type=float, default=1e-6,
                    help="Exudyn's Newton relativeTolerance (its default 1e-8 is below the "
                         "round-off floor of the residual at E = 2e11: Newton then fails and the "
                         "step is cut, measured)")
    a = ap.parse_args()

    import exudyn as exu
    from exudyn.beams import GenerateStraightLineANCFCable2D
    from exudyn.itemInterface import Cable2D

    L, h, rho, E, n_el = 0.4, 0.04, 7800.0, a.young, 8
    A, I = h * h, h**4 / 12.0
    SC = exu.SystemContainer()
    mbs = SC.AddSystem()
    cable = Cable2D(physicsMassPerLength=rho * A, physicsBendingStiffness=E * I,
                    physicsAxialStiffness=E * A, useReducedOrderIntegration=0)
    nodes = GenerateStraightLineANCFCable2D(mbs, [0, 0, 0], [L, 0, 0], n_el, cable,
                                               massProportionalLoad=[0, -9.81, 0],
                                               fixedConstraintsNode0=[1, 1, 0, 0])[0]
    mbs.Assemble()
    s = exu.SimulationSettings()
    s.timeIntegration.numberOfSteps = int(round(a.t_end / a.dt))
    s.timeIntegration.endTime = a.t_end
    s.timeIntegration.generalizedAlpha.spectralRadius = a.rho_infinity
    s.timeIntegration.newton.useModifiedNewton = True
    s.timeIntegration.newton.relativeTolerance = a.newton_rtol
    s.timeIntegration.verboseMode = int(__import__("os").environ.get("EXU_VERBOSE", "0"))
    s.solutionSettings.writeSolutionToFile = False
    s.solutionSettings.sensorsWritePeriod = a.t_end
    s.displayComputationTime = False
    c0, w0 = time.process_time(), time.perf_counter()
    mbs.SolveDynamic(s, solverType=exu.DynamicSolverType.GeneralizedAlpha)
    cpu, wall = time.process_time() - c0, time.perf_counter() - w0
    pos = mbs.GetNodeOutput(nodes[-1], exu.OutputVariableType.Position)
    print(json.dumps({"code": f"exudyn {exu.config.Version()}", "young": E, "t_end": a.t_end,
                      "dt": a.dt, "rho_infinity": a.rho_infinity, "newton_rtol": a.newton_rtol,
                      "cpu_s": cpu, "wall_s": wall,
                      "steps": s.timeIntegration.numberOfSteps,
                      "tip": [float(pos[0]), float(pos[1])]}))


if __name__ == "__main__":
    main()
