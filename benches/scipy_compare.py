#!/usr/bin/env python3
"""Reference timings of scipy.linalg.eigh(K, M) for the vib core benchmark.

NOT part of CI. Run through benches/run_scipy.sh, which makes a virtualenv under
benches/.venv and installs numpy and scipy from PyPI (so it needs network access the
first time). Needs the matrices written by `cargo bench --bench core` in
benches/results/:

  K_N.txt, M_N.txt   line 1: n; line 2: the n diagonal entries; line 3: the n-1
                     sub-diagonal (= super-diagonal) entries, shortest round-trip decimals
  vib_eigs_N.txt     vib's eigenvalues lambda = w^2, ascending, one a line

For each N it times the dense generalized problem scipy.linalg.eigh(K, M) (all
eigenpairs, the same problem vib's generalized_symmetric solves), median of several runs;
checks scipy's solution against itself (eigen-residual and M-orthonormality); compares
the lowest 5 eigenvalues with vib's as a correctness cross-check; and writes
benches/results/scipy.json with the timings.
"""

import json
import os
import platform
import statistics
import sys
import time

import numpy as np
import scipy
import scipy.linalg

HERE = os.path.dirname(os.path.abspath(__file__))
RESULTS = os.path.join(HERE, "results")
SIZES = (1000, 2000)
RUNS = {1000: 7, 2000: 5}


def load_tridiagonal(path):
    with open(path) as f:
        lines = f.read().split("\n")
    n = int(lines[0])
    d = np.array(lines[1].split(), dtype=float)
    e = np.array(lines[2].split(), dtype=float) if n > 1 else np.zeros(0)
    assert d.shape == (n,) and e.shape == (n - 1,), path
    return np.diag(d) + np.diag(e, -1) + np.diag(e, 1)


def main():
    out = {
        "versions": {
            "python": platform.python_version(),
            "numpy": np.__version__,
            "scipy": scipy.__version__,
        },
    }
    try:
        blas = np.show_config(mode="dicts")["Build Dependencies"]["blas"]["name"]
        out["versions"]["blas"] = blas
    except Exception:
        pass
    print(f"scipy {scipy.__version__}, numpy {np.__version__}, "
          f"BLAS {out['versions'].get('blas', '?')}, {os.cpu_count()} CPUs")
    print(f"{'n':>6} {'runs':>5} {'median s':>10} {'min s':>10} {'max s':>10} "
          f"{'residual':>10} {'orth err':>10} {'low-5 max rel diff vs vib':>26}")
    for n in SIZES:
        kp = os.path.join(RESULTS, f"K_{n}.txt")
        mp = os.path.join(RESULTS, f"M_{n}.txt")
        if not (os.path.exists(kp) and os.path.exists(mp)):
            sys.exit(f"{kp} / {mp} missing: run `cargo bench --bench core` first")
        K = load_tridiagonal(kp)
        M = load_tridiagonal(mp)
        scipy.linalg.eigh(K, M)  # warm-up
        times = []
        for _ in range(RUNS[n]):
            t0 = time.perf_counter()
            w, v = scipy.linalg.eigh(K, M)
            times.append(time.perf_counter() - t0)
        # Self-check: K v = M v diag(w), v^T M v = I.
        r = K @ v - (M @ v) * w
        resid = np.linalg.norm(r) / ((np.linalg.norm(K) + np.abs(w).max() * np.linalg.norm(M))
                                     * np.linalg.norm(v))
        orth = np.abs(v.T @ M @ v - np.eye(n)).max()
        assert np.all(np.diff(w) >= 0), "eigenvalues not ascending"
        assert resid < 1e-10 and orth < 1e-8, (resid, orth)
        # Cross-check with vib.
        vp = os.path.join(RESULTS, f"vib_eigs_{n}.txt")
        low = None
        if os.path.exists(vp):
            vib = np.loadtxt(vp)
            assert vib.shape == (n,), vp
            low = float(np.max(np.abs(vib[:5] - w[:5]) / np.abs(w[:5])))
            all_rel = float(np.max(np.abs(vib - w) / np.abs(w)))
        out[f"n{n}"] = {
            "n": n,
            "runs_s": times,
            "median_s": statistics.median(times),
            "min_s": min(times),
            "residual": float(resid),
            "orthonormality_error": float(orth),
            "lowest5_scipy": [float(x) for x in w[:5]],
            "lowest5_max_rel_diff_vs_vib": low,
            "all_max_rel_diff_vs_vib": all_rel if low is not None else None,
        }
        lows = f"{low:.2e} (all: {all_rel:.1e})" if low is not None else "no vib_eigs file"
        print(f"{n:>6} {len(times):>5} {statistics.median(times):>10.4f} {min(times):>10.4f} "
              f"{max(times):>10.4f} {resid:>10.1e} {orth:>10.1e} {lows:>26}")
    path = os.path.join(RESULTS, "scipy.json")
    with open(path, "w") as f:
        json.dump(out, f, indent=2)
        f.write("\n")
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
