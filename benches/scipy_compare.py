#!/usr/bin/env python3
"""Reference timings of scipy.linalg.eigh(K, M) (parts b, c) and of a 200-DOF FRF (part d)
for the vib core benchmark.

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

Part d reads frf_K.txt, frf_M.txt, frf_C.txt (same format; C = alpha M + beta K),
frf_w.txt (the 2,000 user frequencies, rad/s, one a line) and frf_vib.txt (vib's |H| of
the last mass's displacement to a unit force on the last mass, at those frequencies), and
times the FRF H(w) = x_n of Z(w) x = e_n, Z(w) = K - w^2 M + i w C, at every frequency,
(a) with scipy.linalg.solve_banded on Z in banded (1, 1) form and (b) with the dense
numpy.linalg.solve; it checks the two against each other and against vib, and adds the
key "frf200" to scipy.json.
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
FRF_RUNS = {"banded": 7, "dense": 3}


def load_diagonals(path):
    """(diagonal, sub-diagonal) of a tridiagonal matrix file."""
    with open(path) as f:
        lines = f.read().split("\n")
    n = int(lines[0])
    d = np.array(lines[1].split(), dtype=float)
    e = np.array(lines[2].split(), dtype=float) if n > 1 else np.zeros(0)
    assert d.shape == (n,) and e.shape == (n - 1,), path
    return d, e


def load_tridiagonal(path):
    d, e = load_diagonals(path)
    return np.diag(d) + np.diag(e, -1) + np.diag(e, 1)


def frf_banded(K, M, C, ws):
    """H(w) = x_n, Z(w) x = e_n, by scipy.linalg.solve_banded at each frequency."""
    (kd, ke), (md, me), (cd, ce) = K, M, C
    n = kd.size
    b = np.zeros(n, dtype=complex)
    b[-1] = 1.0
    ab = np.zeros((3, n), dtype=complex)
    h = np.empty(ws.size, dtype=complex)
    for i, w in enumerate(ws):
        d = kd - w * w * md + 1j * w * cd
        e = ke - w * w * me + 1j * w * ce
        ab[0, 1:] = e  # super-diagonal
        ab[1, :] = d
        ab[2, :-1] = e  # sub-diagonal
        h[i] = scipy.linalg.solve_banded((1, 1), ab, b)[-1]
    return h


def frf_dense(K, M, C, ws):
    """H(w) = x_n, Z(w) x = e_n, by the dense numpy.linalg.solve at each frequency."""
    n = K.shape[0]
    b = np.zeros(n, dtype=complex)
    b[-1] = 1.0
    h = np.empty(ws.size, dtype=complex)
    for i, w in enumerate(ws):
        Z = K - (w * w) * M + (1j * w) * C
        h[i] = np.linalg.solve(Z, b)[-1]
    return h


def part_d(out):
    names = ["frf_K.txt", "frf_M.txt", "frf_C.txt", "frf_w.txt"]
    paths = [os.path.join(RESULTS, x) for x in names]
    if not all(os.path.exists(p) for p in paths):
        sys.exit("benches/results/frf_*.txt missing: run `cargo bench --bench core` first")
    Kt, Mt, Ct = (load_diagonals(p) for p in paths[:3])
    Kd, Md, Cd = (load_tridiagonal(p) for p in paths[:3])
    ws = np.loadtxt(paths[3])
    n = Kt[0].size
    print(f"\nd. FRF, n = {n}, {ws.size} frequencies over [{ws[0]}, {ws[-1]}] rad/s, "
          f"H = x_n / F_n")
    print(f"{'route':>28} {'runs':>5} {'median s':>10} {'min s':>10} {'max s':>10} "
          f"{'us per freq':>12}")
    entry = {"n": int(n), "frequencies": int(ws.size)}
    res = {}
    for route, fn, args in (("banded", frf_banded, (Kt, Mt, Ct)),
                            ("dense", frf_dense, (Kd, Md, Cd))):
        fn(*args, ws[:50])  # warm-up
        times = []
        for _ in range(FRF_RUNS[route]):
            t0 = time.perf_counter()
            h = fn(*args, ws)
            times.append(time.perf_counter() - t0)
        res[route] = h
        med = statistics.median(times)
        entry[route] = {"runs_s": times, "median_s": med, "min_s": min(times),
                        "per_frequency_s": med / ws.size}
        label = {"banded": "scipy.linalg.solve_banded", "dense": "numpy.linalg.solve"}[route]
        print(f"{label:>28} {len(times):>5} {med:>10.4f} {min(times):>10.4f} "
              f"{max(times):>10.4f} {med / ws.size * 1e6:>12.1f}")
    hb, hd = res["banded"], res["dense"]
    entry["max_rel_diff_banded_vs_dense"] = float(np.max(np.abs(hb - hd) / np.abs(hd)))
    vp = os.path.join(RESULTS, "frf_vib.txt")
    if os.path.exists(vp):
        hv = np.loadtxt(vp)
        assert hv.shape == ws.shape, vp
        entry["max_rel_diff_banded_vs_vib"] = float(np.max(np.abs(np.abs(hb) - hv) / hv))
        entry["max_rel_diff_dense_vs_vib"] = float(np.max(np.abs(np.abs(hd) - hv) / hv))
    print("max rel diff: banded vs dense (complex H) "
          f"{entry['max_rel_diff_banded_vs_dense']:.1e}; |H| vs vib: banded "
          f"{entry.get('max_rel_diff_banded_vs_vib', float('nan')):.1e}, dense "
          f"{entry.get('max_rel_diff_dense_vs_vib', float('nan')):.1e}")
    out["frf200"] = entry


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
    part_d(out)
    path = os.path.join(RESULTS, "scipy.json")
    with open(path, "w") as f:
        json.dump(out, f, indent=2)
        f.write("\n")
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
