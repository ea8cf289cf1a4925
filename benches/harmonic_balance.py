#!/usr/bin/env python3
"""Harmonic balance, end to end, beside scipy in the same run (issue 14's goals).

1. The Duffing curve x'' + 0.1 x' + x + 0.5 x^3 = 0.3 sin(w t), w from 0.5 to 3 rad/s, with
   5 harmonics: `vib run` (whole process; `check = false`, and with its time-integration
   checks) against a harmonic balance written here with scipy: the same unknowns (constant,
   5 cosine-sine pairs), residual by the alternating frequency-time method (numpy FFT),
   `scipy.optimize.fsolve` from the previous point at 400 equally spaced frequencies (a
   natural-parameter sweep: it follows one branch and cannot turn at a fold, so it traces
   fewer points than the arclength continuation, and is the cheaper of the two).
   Both curves are compared at w = 1 rad/s, where the response is single-valued.
2. A chain of 100 unit masses (k = 1000 N/m, light damping c = 0.05 N*s/m to ground on each)
   with one cubic spring (k3 = 1e9 N/m^3) at its fixed end, a 1 N harmonic force on the
   last mass, 3 harmonics, over the first two resonances: `vib run` and its point count.

NOT part of CI. Needs the release binary: `cargo build --release`, then
`python3 benches/harmonic_balance.py` (from the repository root). VIB_BENCH_REPS (default
5) repeats each timed run; the median is printed. Figures: benches/README.md.
"""

import os
import subprocess
import sys
import tempfile
import time

# The timing of `vib run` (median wall time, peak memory, the first analysis's
# quantities) is nonlinear.py's, beside this file.
from nonlinear import VIB, time_vib  # noqa: E402


def duffing_source(check):
    opt = "" if check else ", check = false"
    return (
        "mass m = 1 kg\n"
        "spring s = 1 N/m between ground and m { cubic = 0.5 N/m^3 }\n"
        "damper c = 0.1 N*s/m between ground and m\n"
        "force F = harmonic(amplitude = 0.3 N, frequency = 1 rad/s) on m\n"
        "analysis harmonic_balance { input = F, output = m, from = 0.5 rad/s, to = 3 rad/s, "
        f"harmonics = 5{opt} }}\n"
    )


def at_one_source():
    # The same curve ending at 1 rad/s: its last point is the comparison value.
    return duffing_source(False).replace("to = 3 rad/s", "to = 1 rad/s")


def chain_source(n):
    lines = []
    for i in range(1, n + 1):
        frm = "ground" if i == 1 else f"m{i - 1}"
        extra = " { cubic = 1e9 N/m^3 }" if i == 1 else ""
        lines.append(f"mass m{i} = 1 kg\n")
        lines.append(f"spring k{i} = 1000 N/m between {frm} and m{i}{extra}\n")
        lines.append(f"damper c{i} = 0.05 N*s/m between ground and m{i}\n")
    lines.append(f"force F = harmonic(amplitude = 1 N, frequency = 1 rad/s) on m{n}\n")
    lines.append(
        f"analysis harmonic_balance {{ input = F, output = m{n}, from = 0.2 rad/s, "
        "to = 1.2 rad/s, harmonics = 3, check = false }\n"
    )
    return "".join(lines)


def scipy_curve(np, fsolve, H=5, points=400):
    nt = 128
    th = 2 * np.pi * np.arange(nt) / nt
    hs = np.arange(1, H + 1)
    C = np.cos(np.outer(th, hs))
    S = np.sin(np.outer(th, hs))

    def resid(z, w):
        a0, a, b = z[0], z[1:H + 1], z[H + 1:]
        x = a0 + C @ a + S @ b
        fnl = 0.5 * x ** 3
        r0 = a0 + np.mean(fnl)
        ra = (1 - (hs * w) ** 2) * a + 0.1 * hs * w * b + 2 * (C.T @ fnl) / nt
        rb = (1 - (hs * w) ** 2) * b - 0.1 * hs * w * a + 2 * (S.T @ fnl) / nt
        rb[0] -= 0.3
        return np.concatenate([[r0], ra, rb])

    z = np.zeros(2 * H + 1)
    amps = []
    for w in np.linspace(0.5, 3.0, points):
        z = fsolve(resid, z, args=(w,), xtol=1e-12)
        amps.append(np.hypot(z[1], z[H + 1]))
    z1 = fsolve(resid, np.zeros(2 * H + 1), args=(1.0,), xtol=1e-13)
    return amps, np.hypot(z1[1], z1[H + 1])


def main():
    if not os.path.exists(VIB):
        sys.exit("build the release binary first: cargo build --release")
    with tempfile.TemporaryDirectory() as tmp:
        def write(name, text):
            path = os.path.join(tmp, name)
            with open(path, "w") as f:
                f.write(text)
            return path

        print("Duffing curve, 5 harmonics, 0.5 to 3 rad/s:")
        for check in (False, True):
            secs, mb, q = time_vib(write(f"d{check}.vib", duffing_source(check)))
            label = "with checks" if check else "check = false"
            print(f"  vib run ({label:13}) {secs * 1e3:8.1f} ms {mb:6.0f} MB  "
                  f"{int(q['points']['value'])} points, folds at "
                  + ", ".join(f"{f['value']:.6f}" for f in q["fold_frequency"]) + " rad/s")
        try:
            import numpy as np
            from scipy.optimize import fsolve
        except ImportError:
            print("  scipy: not installed")
            return
        t0 = time.perf_counter()
        amps, a1 = scipy_curve(np, fsolve)
        t1 = time.perf_counter()
        print(f"  scipy fsolve sweep        {(t1 - t0) * 1e3:8.1f} ms          "
              f"400 points (one branch, no turning)")
        # vib's value at 1 rad/s: the last point of the curve ending there, by --out CSV.
        d = os.path.join(tmp, "out")
        subprocess.run([VIB, "run", write("one2.vib", at_one_source()), "--out", d],
                       capture_output=True, text=True)
        with open(os.path.join(d, "harmonic_balance.csv")) as f:
            last = f.read().strip().split("\n")[-1].split(",")
        print(f"  amplitude at 1 rad/s: vib {float(last[1]):.12f}, scipy {a1:.12f} "
              f"(rel {abs(float(last[1]) - a1) / a1:.1e})")

        print("Chain of 100 masses, one cubic spring, 3 harmonics, 0.2 to 1.2 rad/s:")
        secs, mb, q = time_vib(write("chain.vib", chain_source(100)))
        print(f"  vib run (check = false)   {secs:8.2f} s  {mb:6.0f} MB  "
              f"{int(q['points']['value'])} points")


if __name__ == "__main__":
    main()
