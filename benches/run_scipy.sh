#!/usr/bin/env bash
# Reference timings of scipy.linalg.eigh(K, M) (parts b, c) and of the part-d FRF
# (scipy.linalg.solve_banded and numpy.linalg.solve per frequency) and of the part-e
# transients (scipy.signal.lsim, scipy.integrate.solve_ivp RK45/BDF) on the matrices
# `cargo bench --bench core` writes to benches/results/ (run that first). NOT part of
# CI: it creates its own virtualenv under benches/.venv and needs network access to PyPI
# to install numpy and scipy the first time. Writes benches/results/scipy.json, which
# the Rust bench reads on its next run to print the vib/scipy ratios.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
venv="$here/.venv"
if [ ! -x "$venv/bin/python" ]; then
    python3 -m venv "$venv"
fi
if ! "$venv/bin/python" -c 'import numpy, scipy' 2>/dev/null; then
    "$venv/bin/python" -m pip install --quiet --upgrade pip
    "$venv/bin/python" -m pip install --quiet numpy scipy
fi
exec "$venv/bin/python" "$here/scipy_compare.py" "$@"
