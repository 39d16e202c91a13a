"""The test harness's time limit (tests/conftest.py per test, scripts/mpi_pytest.py around the
closing collective): at ``limit`` seconds every thread's Python stack is printed, ``grace``
seconds later the process ends (SIGALRM, default action: mpirun then ends the other ranks).

Both parts run outside the interpreter's main loop, so they fire while the main thread is
blocked inside MPI or PETSc holding the GIL: the dump is faulthandler's C thread, the end is
the kernel's interval timer. Under mpirun every rank arms its own watchdog when it starts a
test, so in a collective mismatch (one rank waits in a call the others never make) *every*
rank prints its stacks before the first one ends: the grace covers the ranks' skew. A stack
says which rank printed it through the frame ``rank_<r>_of_<n>`` (scripts/mpi_pytest.py).
"""

import faulthandler
import signal


def grace(limit: float) -> float:
    """Seconds between the stacks and the end: 10 % of the limit, within [2, 60] s."""
    return min(60.0, max(2.0, 0.1 * limit))


def arm(limit: float, file) -> None:
    """Print every thread's stack to ``file`` after ``limit`` s, end the process after
    ``limit + grace(limit)`` s, unless :func:`disarm` comes first."""
    faulthandler.dump_traceback_later(limit, exit=False, file=file)
    signal.signal(signal.SIGALRM, signal.SIG_DFL)
    signal.setitimer(signal.ITIMER_REAL, limit + grace(limit))


def disarm() -> None:
    faulthandler.cancel_dump_traceback_later()
    signal.setitimer(signal.ITIMER_REAL, 0.0)
