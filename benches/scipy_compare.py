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
import signal
import statistics
import sys
import time

import numpy as np
import scipy
import scipy.integrate
import scipy.linalg
import scipy.signal
import scipy.sparse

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


# ---- part e: time integration ------------------------------------------------------------

CAP_S = float(os.environ.get("VIB_SCIPY_CAP", "600"))


class OverCap(Exception):
    pass


def capped(fn, cap=CAP_S):
    """(seconds, result, over_cap): runs fn() under a SIGALRM timer of `cap` seconds. The
    alarm is checked between Python bytecodes, so a long LAPACK call finishes first."""
    def handler(signum, frame):
        raise OverCap()
    old = signal.signal(signal.SIGALRM, handler)
    signal.setitimer(signal.ITIMER_REAL, cap)
    t0 = time.perf_counter()
    try:
        res, over = fn(), False
    except OverCap:
        res, over = None, True
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)
    return time.perf_counter() - t0, res, over


def state_space(M, C, K, b):
    """z = [x, v]: A = [[0, I], [-M^-1 K, -M^-1 C]], B = [0; M^-1 b]."""
    n = M.shape[0]
    Minv = np.linalg.inv(M)
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-Minv @ K, -Minv @ C]])
    B = np.concatenate([np.zeros(n), Minv @ b]).reshape(-1, 1)
    return A, B


def vec_rel(a, b):
    """max over the sample times of ||a(t) - b(t)|| / ||b(t)||."""
    a, b = np.atleast_2d(a), np.atleast_2d(b)
    return float(max(np.linalg.norm(x - y) / np.linalg.norm(y) for x, y in zip(a, b)))


def part_e3(out):
    path = os.path.join(RESULTS, "transient3.json")
    if not os.path.exists(path):
        sys.exit(f"{path} missing: run `cargo bench --bench core` first")
    with open(path) as f:
        d = json.load(f)
    M, C, K = (np.array(d[k], dtype=float) for k in ("M", "C", "K"))
    n = M.shape[0]
    b = np.zeros(n)
    b[d["force_on"]] = 1.0
    amp, om, h, until = d["amplitude"], d["omega"], d["step"], d["until"]
    times = np.array(d["times"])
    z0 = np.concatenate([d["x0"], d["v0"]])
    A, B = state_space(M, C, K, b)
    sys_ss = (A, B, np.hstack([np.eye(n), np.zeros((n, n))]), np.zeros((n, 1)))
    steps = int(round(until / h))
    T = np.arange(steps + 1) * h
    U = amp * np.sin(om * T)
    idx = np.rint(times / h).astype(int)
    print(f"\ne. transient, 3-DOF chain: {steps} steps of {h} s to {until} s; x at {list(times)} s")
    entry = {"steps": steps}
    # lsim, first-order hold (interp=True): exact for an input linear between samples.
    signal_lsim(sys_ss, U[:1001], T[:1001], z0)  # warm-up
    runs = []
    for _ in range(3):
        t, res, over = capped(lambda: signal_lsim(sys_ss, U, T, z0))
        runs.append(t)
        if over:
            break
    x_lsim = None if over else res[1][idx]
    entry["lsim"] = {"runs_s": runs, "time_s": statistics.median(runs), "over_cap": over,
                     "steps_per_s": steps / statistics.median(runs)}
    # solve_ivp RK45 with tight tolerances, output every 0.1 s.
    t_eval = np.arange(int(round(until / 0.1)) + 1) * 0.1
    fun = lambda t, z: A @ z + B[:, 0] * (amp * np.sin(om * t))
    ivp = lambda: scipy.integrate.solve_ivp(fun, (0.0, until), z0, method="RK45", rtol=1e-8,
                                            atol=1e-12, t_eval=t_eval)
    scipy.integrate.solve_ivp(fun, (0.0, 1.0), z0, method="RK45", rtol=1e-8, atol=1e-12)
    runs = []
    for _ in range(3):
        t, sol, over = capped(ivp)
        runs.append(t)
        if over:
            break
    entry["rk45"] = {"runs_s": runs, "time_s": statistics.median(runs), "over_cap": over,
                     "rtol": 1e-8, "atol": 1e-12,
                     "nfev": None if over else int(sol.nfev)}
    x_rk = None
    if not over:
        ie = np.rint(times / 0.1).astype(int)
        x_rk = sol.y[:n, ie].T
    vx = d["vib_x"]
    if x_lsim is not None:
        entry["x_lsim"] = x_lsim.tolist()
        for m in ("exact", "newmark"):
            if m in vx:
                entry[f"max_rel_diff_lsim_vs_vib_{m}"] = vec_rel(np.array(vx[m]), x_lsim)
    if x_rk is not None:
        entry["x_rk45"] = x_rk.tolist()
        if "exact" in vx:
            entry["max_rel_diff_rk45_vs_vib_exact"] = vec_rel(np.array(vx["exact"]), x_rk)
        if x_lsim is not None:
            entry["max_rel_diff_rk45_vs_lsim"] = vec_rel(x_rk, x_lsim)
    for r in ("lsim", "rk45"):
        e = entry[r]
        print(f"{r:>8}: median {e['time_s']:.3f} s of {len(e['runs_s'])}"
              f"{' (over the cap)' if e['over_cap'] else ''}"
              + (f", nfev {e['nfev']}" if e.get("nfev") else ""))
    for k, v in entry.items():
        if k.startswith("max_rel"):
            print(f"   {k}: {v:.2e}")
    out["transient3"] = entry


def signal_lsim(sys_ss, U, T, z0):
    return scipy.signal.lsim(sys_ss, U, T, X0=z0, interp=True)


def part_e2000(out):
    names = ["tr2000_K.txt", "tr2000_M.txt", "tr2000_C.txt"]
    paths = [os.path.join(RESULTS, x) for x in names]
    if not all(os.path.exists(p) for p in paths):
        print("\ne. 2,000-DOF: benches/results/tr2000_*.txt missing (VIB_BENCH_E_BIG=skip?)")
        return
    (kd, ke), (md, me), (cd, ce) = (load_diagonals(p) for p in paths)
    n = kd.size
    assert not me.any(), "M is not diagonal"
    h, until = 1e-3, 10.0
    steps = int(round(until / h))
    print(f"\ne. transient, {n}-DOF chain: 1 N step on the last mass, {steps} steps of {h} s "
          f"to {until} s, cap {CAP_S:.0f} s per route")
    K = scipy.sparse.diags([ke, kd, ke], [-1, 0, 1], format="csr")
    Cm = scipy.sparse.diags([ce, cd, ce], [-1, 0, 1], format="csr")
    Minv = scipy.sparse.diags(1.0 / md)
    I = scipy.sparse.identity(n, format="csr")
    A_sp = scipy.sparse.bmat([[None, I], [-Minv @ K, -Minv @ Cm]], format="csr")
    B = np.zeros(2 * n)
    B[-1] = 1.0 / md[-1]
    entry = {"n": int(n), "steps": steps, "cap_s": CAP_S}
    # lsim (first-order hold) on the dense state space, output x_n only.
    A = A_sp.toarray()
    Cout = np.zeros((1, 2 * n))
    Cout[0, n - 1] = 1.0
    sys_ss = (A, B.reshape(-1, 1), Cout, np.zeros((1, 1)))
    T = np.arange(steps + 1) * h
    U = np.ones(T.size)
    t, res, over = capped(lambda: signal_lsim(sys_ss, U, T, np.zeros(2 * n)))
    entry["lsim"] = {"time_s": t, "over_cap": over}
    if not over:
        entry["x_last_at_until"] = float(res[1][-1])
    print(f"    lsim: {t:.1f} s{' (over the cap)' if over else ''}")
    del A, sys_ss, res
    fun = lambda t, z: A_sp @ z + B
    for route, kw in (("rk45", {"method": "RK45"}), ("bdf", {"method": "BDF", "jac": A_sp})):
        t, sol, over = capped(lambda: scipy.integrate.solve_ivp(
            fun, (0.0, until), np.zeros(2 * n), rtol=1e-8, atol=1e-12, t_eval=[until], **kw))
        e = {"time_s": t, "over_cap": over, "rtol": 1e-8, "atol": 1e-12}
        if not over:
            e["nfev"] = int(sol.nfev)
            e["x_last_at_until"] = float(sol.y[n - 1, -1])
            if "x_last_at_until" in entry:
                e["rel_diff_vs_lsim"] = abs(e["x_last_at_until"] / entry["x_last_at_until"] - 1)
        entry[route] = e
        print(f"{route:>8}: {t:.1f} s{' (over the cap)' if over else ''}"
              + (f", nfev {e['nfev']}, x_n(10 s) rel diff vs lsim "
                 f"{e.get('rel_diff_vs_lsim', float('nan')):.1e}" if not over else ""))
    vp = os.path.join(RESULTS, "vib_transient2000.json")
    if os.path.exists(vp) and "x_last_at_until" in entry:
        with open(vp) as f:
            vj = json.load(f)
        for m, v in vj.items():
            if v.get("x_last_at_until") is not None:
                entry[f"rel_diff_lsim_vs_vib_{m}"] = abs(v["x_last_at_until"]
                                                         / entry["x_last_at_until"] - 1)
                print(f"   x_n(10 s) lsim vs vib {m}: {entry[f'rel_diff_lsim_vs_vib_{m}']:.1e}")
    out["transient2000"] = entry


def main():
    # `--only e` (or b, d, or a comma list like `d,e`) runs those parts only; the keys of
    # the other parts already in scipy.json are kept.
    only = None
    if "--only" in sys.argv:
        only = set(sys.argv[sys.argv.index("--only") + 1].split(","))
    path = os.path.join(RESULTS, "scipy.json")
    out = {}
    if os.path.exists(path):
        with open(path) as f:
            out = json.load(f)
    out.update({
        "versions": {
            "python": platform.python_version(),
            "numpy": np.__version__,
            "scipy": scipy.__version__,
        },
    })
    try:
        blas = np.show_config(mode="dicts")["Build Dependencies"]["blas"]["name"]
        out["versions"]["blas"] = blas
    except Exception:
        pass
    print(f"scipy {scipy.__version__}, numpy {np.__version__}, "
          f"BLAS {out['versions'].get('blas', '?')}, {os.cpu_count()} CPUs")
    if only is None or "b" in only:
        part_b(out)
    if only is None or "d" in only:
        part_d(out)
    if only is None or "e" in only:
        part_e3(out)
        part_e2000(out)
    with open(path, "w") as f:
        json.dump(out, f, indent=2)
        f.write("\n")
    print(f"wrote {path}")


def part_b(out):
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


if __name__ == "__main__":
    main()
