#!/usr/bin/env bash
# Reproduce every figure and CPU table of the paper's examples (Grossi & Shabana 2019,
# §5.2, §8.1-8.5) into results/paper/ (index.md lists them; docs/paper_results.md is the
# ledger of every claim). Usage:
#   bash scripts/reproduce_paper.sh [--quick] [--out-dir DIR] [--only 8.2 8.3 ...] [--span KEY=S ...]
# --quick: short time spans (docs/paper_results.md gives the measured durations of both).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VPY="${ANCF_VENV:-$ROOT/.venv}/bin/python"
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
export NUMBA_NUM_THREADS=1 OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1
exec "$VPY" "$ROOT/scripts/reproduce_paper.py" "$@"
