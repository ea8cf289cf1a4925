#!/usr/bin/env python3
"""Nonlinear time integration, end to end, beside scipy in the same run (issue 13's goals).

1. A forced Duffing oscillator x'' + 0.1 x' + x + x^3 = 0.5 cos(1.2 t) over 1,000 forcing
   periods from rest, at relative tolerance 1e-9: `vib run` (whole process) against
   scipy `solve_ivp` with DOP853 and RK45 at rtol 1e-9 on the same equations. The accuracy
   is compared at the end time against a DOP853 run at rtol 1e-13.
2. A chain of 1,000 unit masses joined by cubic springs (k = 1000 N/m, k3 = 1e7 N/m^3,
   fixed at one end), every mass displaced 1 mm, over 10 s: `vib run` against scipy RK45
   and DOP853 at rtol 1e-9 on the same equations (a vectorized right-hand side).

NOT part of CI. Needs the release binary: `cargo build --release`, then
`python3 benches/nonlinear.py` (from the repository root). VIB_BENCH_REPS (default 5)
repeats each timed run; the median is printed. Figures: benches/README.md.
"""

import json
import math
import os
import statistics
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
VIB = os.path.join(HERE, "..", "target", "release", "vib")
REPS = int(os.environ.get("VIB_BENCH_REPS", "5"))
W, PERIODS = 1.2, 1000
T_END = PERIODS * 2 * math.pi / W


def duffing_source(check=True):
    opt = "" if check else ", check = false"
    return (
        "mass m = 1 kg\n"
        "spring s between ground and m { law = 1 N/m * delta + 1 N/m^3 * delta^3 }\n"
        "damper d = 0.1 N*s/m between ground and m\n"
        "force F = harmonic(amplitude = 0.5 N, frequency = 1.2 rad/s, phase = 90 deg) on m\n"
        f"analysis transient {{ until = {T_END!r} s, times = [{T_END!r} s]{opt} }}\n"
    )


def chain_source(n):
    lines = []
    for i in range(1, n + 1):
        frm = "ground" if i == 1 else f"m{i - 1}"
        lines.append(f"mass m{i} = 1 kg\n")
        lines.append(f"spring k{i} = 1000 N/m between {frm} and m{i} {{ cubic = 1e7 N/m^3 }}\n")
        lines.append(f"initial m{i} {{ displacement = 1 mm }}\n")
    lines.append(f"analysis transient {{ until = 10 s, times = [10 s], check = false }}\n")
    return "".join(lines)


def time_vib(path):
    """Median wall time and peak memory of `vib run`, and the state at the last time."""
    secs, kbs = [], []
    for _ in range(REPS):
        p = subprocess.run(["/usr/bin/time", "-f", "%e %M", VIB, "run", path],
                           capture_output=True, text=True)
        s, kb = p.stderr.strip().split("\n")[-1].split()
        secs.append(float(s))
        kbs.append(int(kb))
    j = subprocess.run([VIB, "run", "--format", "json", path], capture_output=True, text=True)
    out = json.loads(j.stdout)
    q = out["analyses"][0]["quantities"]
    return statistics.median(secs), max(kbs) / 1024, q


def main():
    if not os.path.exists(VIB):
        sys.exit("build the release binary first: cargo build --release")
    try:
        import numpy as np
        from scipy.integrate import solve_ivp
    except ImportError:
        np = None
    with tempfile.TemporaryDirectory() as tmp:
        # 1. Duffing
        path = os.path.join(tmp, "duffing.vib")
        with open(path, "w") as f:
            f.write(duffing_source())
        secs, mb, q = time_vib(path)
        x_vib = q["displacement"][-1]["m"]["value"]
        print(f"Duffing, {PERIODS} forcing periods (t = {T_END:.1f} s), rtol 1e-9:")
        print(f"  vib run (whole process)   {secs * 1e3:8.1f} ms  {mb:6.0f} MB"
              f"  (with its self-check at 1e-11: {q['self_check']['value']:.1e})")
        path2 = os.path.join(tmp, "duffing-nocheck.vib")
        with open(path2, "w") as f:
            f.write(duffing_source(check=False))
        secs2, mb2, _ = time_vib(path2)
        print(f"  vib run, check = false    {secs2 * 1e3:8.1f} ms  {mb2:6.0f} MB")
        if np is not None:
            def rhs(t, y):
                return [y[1], 0.5 * math.cos(W * t) - 0.1 * y[1] - y[0] - y[0] ** 3]
            ref = solve_ivp(rhs, [0, T_END], [0.0, 0.0], method="DOP853", rtol=1e-13,
                            atol=1e-15).y[:, -1]
            for method in ("DOP853", "RK45"):
                ts = []
                for _ in range(max(1, REPS // 2)):
                    t0 = time.perf_counter()
                    sol = solve_ivp(rhs, [0, T_END], [0.0, 0.0], method=method, rtol=1e-9,
                                    atol=1e-12)
                    ts.append(time.perf_counter() - t0)
                err = abs(sol.y[0, -1] - ref[0])
                print(f"  scipy {method:<7} (solve)   {statistics.median(ts) * 1e3:8.1f} ms"
                      f"  |x(T) - ref| = {err:.1e}  ({sol.t.size} steps)")
            print(f"  vib |x(T) - ref| = {abs(x_vib - ref[0]):.1e}")
        # 2. Cubic chain
        n = 1000
        path = os.path.join(tmp, "chain.vib")
        with open(path, "w") as f:
            f.write(chain_source(n))
        secs, mb, q = time_vib(path)
        print(f"chain of {n} masses with cubic springs, 10 s:")
        print(f"  vib run (whole process)   {secs:8.2f} s   {mb:6.0f} MB")
        if np is not None:
            def chain_rhs(t, y):
                x, v = y[:n], y[n:]
                d = np.diff(np.concatenate(([0.0], x)))  # deflection of spring i
                f = 1000 * d + 1e7 * d ** 3
                a = -f.copy()
                a[:-1] += f[1:]
                return np.concatenate((v, a))
            y0 = np.concatenate((np.full(n, 1e-3), np.zeros(n)))
            for method in ("RK45", "DOP853"):
                t0 = time.perf_counter()
                sol = solve_ivp(chain_rhs, [0, 10], y0, method=method, rtol=1e-9, atol=1e-12)
                dt = time.perf_counter() - t0
                print(f"  scipy {method:<7} (solve)   {dt:8.2f} s   ({sol.t.size} steps)")
            last = q["displacement"][-1]
            xs = [last[f"m{i}"]["value"] for i in range(1, n + 1)]
            print(f"  vib vs scipy DOP853 at 10 s: max |dx| = "
                  f"{max(abs(a - b) for a, b in zip(xs, sol.y[:n, -1])):.1e} m")


if __name__ == "__main__":
    main()
