"""Under mpirun the ranks must stay in step from one test to the next (tests/conftest.py).

A test whose ranks part ways (it fails or is skipped on some ranks only, or one rank makes a
collective call the others do not) leaves unmatched messages behind. A broadcast that rank 0
made alone returns at once (an eager send) and waits in rank 1's queue: rank 1's *next*
broadcast, in whatever later test makes one, receives it instead of its own. That test then
fails on rank 1 alone, which shifts the stream further, or deadlocks: rank 1 raises and goes
to its closing collectives while rank 0 goes on to the next call. Seen: rank 1 checked the
files of a sweep in tests/cli/test_sweep.py after rank 0 had rewritten them, failed alone,
and the 2-rank suite deadlocked ~300 tests later in test_distance_pendulum, whose coordinate
partitioning received a stale sweep summary on rank 1 (and every failure on the way was
rank 1's, never reported because the run never ended).

So after every test the ranks compare their outcomes (on a communicator of their own) and
check that the broadcast stream of COMM_WORLD is in step (rank 0 broadcasts the test's id);
on a difference the run stops at once, naming the test (pytest's ``shouldstop``: every rank
stops after it, mpi_pytest.py then prints the report of every rank that failed).

And an unexpected exception in an integrator's run (a bug, or an error of one rank) is
printed with its traceback on the real standard error by the rank that raised it, at once:
pytest shows a test's captured output only when the test ends, which it never does when the
other ranks wait for this one.
"""

import traceback

from mpi4py import MPI


class Lockstep:
    """The per-test rank comparison of one pytest session (nothing to do on one rank)."""

    def __init__(self, stream):
        self.stream = stream                   # the real standard error
        world = MPI.COMM_WORLD
        self.rank, self.size = world.rank, world.size
        self.comm = world.Dup() if world.size > 1 else None   # the harness's own messages
        self.outcomes = {}
        self._named = False

    def record(self, report):
        """Note a phase's report (pytest_runtest_logreport): failed > skipped > passed."""
        was = self.outcomes.get(report.nodeid, "passed")
        now = "failed" if report.failed else "skipped" if report.skipped else "passed"
        order = ("passed", "skipped", "failed")
        self.outcomes[report.nodeid] = max(was, now, key=order.index)

    def check(self, item):
        """After a test (every phase reported): stop the session if the ranks parted ways.
        Collective."""
        outcome = self.outcomes.pop(item.nodeid, "passed")
        if self.comm is None:
            return
        outcomes = self.comm.allgather(outcome)
        try:
            token = MPI.COMM_WORLD.bcast(item.nodeid if self.rank == 0 else None, root=0)
            mine = token == item.nodeid
        except Exception:                        # noqa: BLE001 - a stale message of another size
            mine = False
        in_step = self.comm.allgather(mine)
        if len(set(outcomes)) == 1 and all(in_step):
            return
        what = ", ".join(f"rank {r} {o}" for r, o in enumerate(outcomes))
        if not all(in_step):
            stale = [r for r, ok in enumerate(in_step) if not ok]
            what += (f"; rank(s) {stale} received a broadcast left unmatched by this or an "
                     "earlier test")
        reason = (f"mpi harness: the ranks parted ways in {item.nodeid} ({what}): calls made "
                  "by some ranks only are left unmatched, so a later test would receive the "
                  "wrong messages or deadlock. The run stops here.")
        if self.rank == 0:
            self.stream.write(f"\n{reason}\n")
            self.stream.flush()
        item.session.shouldstop = reason

    def name_errors_at_once(self):
        """Under MPI, once the package is imported: an unexpected exception in
        ``Integrator.run`` is also printed with its traceback on the real stderr."""
        import sys

        base = sys.modules.get("ancf_petsc.integrators.base")
        if self.comm is None or self._named or base is None:
            return
        named = base.Integrator._name_unexpected
        stream, rank = self.stream, self.rank

        def name(integ, exc):
            named(integ, exc)
            if base.unexpected(exc):
                stream.write(f"mpi harness: rank {rank}: unexpected {type(exc).__name__} in "
                             f"{integ.method} (ranks that did not raise it wait for this one)\n"
                             + "".join(traceback.format_exception(exc)))
                stream.flush()

        base.Integrator._name_unexpected = name
        self._named = True
