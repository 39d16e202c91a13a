#!/usr/bin/env bash
# Every published work-precision study (scripts/work_precision_studies.py), one after the
# other, each published to docs/work_precision/<name>.{png,json}; the wall time of each and
# of the whole set is printed (and in results/work_precision/all.log).
#
#   bash scripts/work_precision_all.sh                 # all studies
#   bash scripts/work_precision_all.sh rod tire        # some
#   JOBS=2 bash scripts/work_precision_all.sh          # two runs at a time (an idle machine)
#
# Resumable: the runs of a study are ancf-petsc sweeps, a rerun skips the complete ones.
set -u
cd "$(dirname "$0")/.."
PY=${PYTHON:-python}
JOBS=${JOBS:-1}
studies=("$@")
if [ ${#studies[@]} -eq 0 ]; then
    mapfile -t studies < <("$PY" scripts/work_precision.py --list-studies)
fi
mkdir -p results/work_precision
log=results/work_precision/all.log
start=$(date +%s)
status=0
for s in "${studies[@]}"; do
    t0=$(date +%s)
    "$PY" scripts/work_precision.py --study "$s" --jobs "$JOBS" \
        > "results/work_precision/$s.out" 2> "results/work_precision/$s.err"
    rc=$?
    [ $rc -eq 0 ] || status=1
    echo "$s: $(( $(date +%s) - t0 )) s wall, exit $rc ($(uptime | sed 's/.*load/load/'))" \
        | tee -a "$log"
done
echo "all ${#studies[@]} studies: $(( $(date +%s) - start )) s wall" | tee -a "$log"
exit $status
