#!/usr/bin/env bash
# Set up ancf_petsc on a Debian machine with Python 3.11, then run an example.
#
#   bash scripts/setup.sh            # system packages (if missing), .venv, PETSc, the package, example
#   ANCF_SKIP_EXAMPLE=1 bash scripts/setup.sh   # same, without running the example at the end
#
# PETSc is built from PyPI's source distribution with the configure options below. The built wheels
# (petsc and petsc4py) are cached under $ANCF_WHEEL_CACHE (default ~/.cache/ancf_petsc/wheels), keyed by
# a hash of the configure options, the PETSc version, the MPI and MUMPS versions and the Python
# version; pip's own wheel cache, which does not see configure options, is bypassed (--no-cache-dir). A machine without a matching cached wheel
# always builds it. An existing PETSc is honoured: PETSC_DIR (+ PETSC_ARCH) set in the environment,
# or a petsc4py importable by $PYTHON, is used instead of building.
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
PYTHON="${PYTHON:-python3.11}"
command -v "$PYTHON" >/dev/null 2>&1 || PYTHON=python3
VENV="${ANCF_VENV:-$ROOT/.venv}"
PETSC_VERSION="${ANCF_PETSC_VERSION:-3.26.1}"
CACHE="${ANCF_WHEEL_CACHE:-$HOME/.cache/ancf_petsc/wheels}"
MULTIARCH="$(gcc -print-multiarch 2>/dev/null || echo x86_64-linux-gnu)"
LIBDIR="/usr/lib/$MULTIARCH"

say() { printf '[setup] %s\n' "$*"; }

# ---------------------------------------------------------------- 1. system packages (apt)
APT_PKGS=(openmpi-bin libopenmpi-dev gfortran libopenblas-dev liblapack-dev
          libmumps-dev libscalapack-openmpi-dev libptscotch-dev pkg-config make)
missing=()
for p in "${APT_PKGS[@]}"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ "${#missing[@]}" -gt 0 ] && [ -z "${PETSC_DIR:-}" ]; then
    say "installing system packages: ${missing[*]}"
    SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
    $SUDO apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq "${missing[@]}" >/dev/null
fi

# ---------------------------------------------------------------- 2. virtual environment
if [ ! -x "$VENV/bin/python" ]; then
    say "creating virtual environment $VENV"
    "$PYTHON" -m venv "$VENV"
fi
VPY="$VENV/bin/python"
"$VPY" -m pip install -q --upgrade pip setuptools wheel
"$VPY" -m pip install -q "numpy>=1.26,<3" "cython>=3" "mpi4py>=4" numba h5py pytest scipy matplotlib "meshio==5.3.5" threadpoolctl

# ---------------------------------------------------------------- 3. PETSc + petsc4py
have_petsc4py() { "$1" -c "import petsc4py; petsc4py.init(); from petsc4py import PETSc" >/dev/null 2>&1; }

if have_petsc4py "$VPY"; then
    say "petsc4py already importable in $VENV: $("$VPY" -c 'import petsc4py; print(petsc4py.__version__)')"
elif [ -n "${PETSC_DIR:-}" ]; then
    say "using the existing PETSc at PETSC_DIR=$PETSC_DIR PETSC_ARCH=${PETSC_ARCH:-}"
    "$VPY" -m pip install -q --no-build-isolation "petsc4py==$PETSC_VERSION"
elif [ "$VPY" != "$PYTHON" ] && have_petsc4py "$PYTHON" && [ -z "${ANCF_BUILD_PETSC:-}" ]; then
    pdir="$("$PYTHON" -c 'import petsc4py; print(petsc4py.get_config()["PETSC_DIR"])')"
    say "using the petsc4py importable by $PYTHON (PETSC_DIR=$pdir)"
    PETSC_DIR="$pdir" "$VPY" -m pip install -q --no-build-isolation "petsc4py==$PETSC_VERSION"
else
    # Lean, optimized PETSc with Debian's MUMPS + ScaLAPACK (parallel sparse direct solver) and
    # PT-Scotch (the graph partitioner behind MatPartitioning, ancf_petsc/assembly/partition.py).
    PETSC_CONFIGURE_OPTIONS="--with-debugging=0 --with-fortran-bindings=0 --with-x=0 --with-cuda=0 \
--with-hip=0 --with-sycl=0 --with-ssl=0 --with-hwloc=0 \
COPTFLAGS=-O3 CXXOPTFLAGS=-O3 FOPTFLAGS=-O3 \
--with-scalapack-lib=$LIBDIR/libscalapack-openmpi.so \
--with-mumps-include=/usr/include \
--with-mumps-lib=[$LIBDIR/libdmumps.so,$LIBDIR/libmumps_common.so,$LIBDIR/libpord.so] \
--with-ptscotch-include=/usr/include/scotch \
--with-ptscotch-lib=[$LIBDIR/libptscotch.so,$LIBDIR/libptscotcherr.so,$LIBDIR/libscotch.so,$LIBDIR/libscotcherr.so]"
    export PETSC_CONFIGURE_OPTIONS
    mpiv="$(dpkg-query -W -f='${Version}' libopenmpi-dev 2>/dev/null || mpirun --version | head -1)"
    mumpsv="$(dpkg-query -W -f='${Version}' libmumps-dev 2>/dev/null || echo none)"
    pyv="$("$VPY" -c 'import sys; print(sys.version.split()[0])')"
    npv="$("$VPY" -c 'import numpy; print(numpy.__version__)')"
    key="$(printf '%s\n' "$PETSC_VERSION" "$PETSC_CONFIGURE_OPTIONS" "$mpiv" "$mumpsv" "$pyv" "$npv" "$(uname -m)" \
           | sha256sum | cut -c1-16)"
    dir="$CACHE/petsc-$PETSC_VERSION-$key"
    if ls "$dir"/petsc-*.whl >/dev/null 2>&1 && ls "$dir"/petsc4py-*.whl >/dev/null 2>&1; then
        say "PETSc $PETSC_VERSION from the wheel cache $dir"
    else
        say "building PETSc $PETSC_VERSION from source (about 8 minutes on 2 cores); configure options:"
        say "  $PETSC_CONFIGURE_OPTIONS"
        tmp="$(mktemp -d)"
        MAKEFLAGS="-j$(nproc)" "$VPY" -m pip wheel -q --no-cache-dir --no-deps --no-binary petsc -w "$tmp" "petsc==$PETSC_VERSION"
        "$VPY" -m pip install -q --no-deps "$tmp"/petsc-*.whl
        "$VPY" -m pip wheel -q --no-cache-dir --no-deps --no-build-isolation --no-binary petsc4py -w "$tmp" "petsc4py==$PETSC_VERSION"
        mkdir -p "$dir"
        printf '%s\n' "petsc $PETSC_VERSION" "options: $PETSC_CONFIGURE_OPTIONS" "mpi: $mpiv" \
            "mumps: $mumpsv" "python: $pyv" "numpy: $npv" > "$tmp/KEY.txt"
        cp "$tmp"/*.whl "$tmp/KEY.txt" "$dir"/
        rm -rf "$tmp"
    fi
    "$VPY" -m pip install -q --no-deps --force-reinstall "$dir"/petsc-*.whl "$dir"/petsc4py-*.whl
fi
have_petsc4py "$VPY" || { echo "[setup] error: petsc4py does not import in $VENV" >&2; exit 1; }

# ---------------------------------------------------------------- 4. the package itself (editable)
"$VPY" -m pip install -q --no-deps --no-build-isolation -e "$ROOT"
"$VPY" - <<'PY'
from petsc4py import PETSc
from mpi4py import MPI
import ancf_petsc
print("[setup] ancf_petsc", ancf_petsc.__version__, "| PETSc", ".".join(map(str, PETSc.Sys.getVersion())),
      "| MPI", MPI.Get_library_version().splitlines()[0].strip())
PY

# ---------------------------------------------------------------- 5. an example
if [ -z "${ANCF_SKIP_EXAMPLE:-}" ]; then
    mkdir -p "$ROOT/results"
    say "running examples/cantilever_static.toml"
    "$VENV/bin/ancf-petsc" run examples/cantilever_static.toml --out results/cantilever_static.h5
fi
say "done. Activate with: source $VENV/bin/activate"
