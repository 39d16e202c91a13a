#!/usr/bin/env bash
# Run the whole test suite: serially, then under `mpirun -n 2` (every rank runs every test;
# the tests are written to be collective-safe). Extra arguments go to pytest, e.g.
#   bash scripts/test.sh -m slow        # the long tests
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
VPY="${ANCF_VENV:-$ROOT/.venv}/bin/python"
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
export OMPI_MCA_rmaps_base_oversubscribe=1 OMPI_MCA_btl_vader_single_copy_mechanism=none
export NUMBA_NUM_THREADS=1 OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1

echo "== serial =="
"$VPY" -m pytest -q --durations=25 "$@"
echo "== mpirun -n 2 =="
mpirun -n 2 "$VPY" scripts/mpi_pytest.py -q --durations=25 "$@"
