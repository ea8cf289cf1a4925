#!/usr/bin/env python3
"""Times `analysis design` end to end (`vib run`, start to report) beside what a user does
without it: one `vib run --set` per trial value, in the same run.

1. A 200-point one-parameter design on a 3-DOF damped chain under a harmonic force (the
   stiffest middle spring that keeps m3 under 1 mm): goal under 20 ms for the design.
2. A two-parameter 50 x 50 design on a 200-DOF chain with an FRF requirement (the peak of
   |H| from the tip force to the tip under a limit), `goal = solve` style grid of 2,500
   trials: goal under 5 s. Each trial re-runs the FRF from the session's parse.

NOT part of CI. Needs the release binary: `cargo build --release`, then
`python3 benches/design.py` (from the repository root). Figures: benches/README.md.
"""

import os
import subprocess
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
VIB = os.path.join(HERE, "..", "target", "release", "vib")

THREE = """let k = 1000 N/m
mass m1 = 1 kg
mass m2 = 1 kg
mass m3 = 1 kg
spring s1 = 1000 N/m between ground and m1
spring s2 = k between m1 and m2
spring s3 = 1000 N/m between m2 and m3
damper c1 = 2 N*s/m between ground and m1
force F = harmonic(amplitude = 1 N, frequency = 20 rad/s) on m1
analysis harmonic
"""
THREE_DESIGN = ("analysis design { vary = k, from = 100 N/m, to = 10000 N/m, points = 200, "
                "require = [harmonic.amplitude[m3] <= 1 mm], goal = all }\n")


def chain(n):
    lines = ["let kt = 1000 N/m\nlet ct = 0.5 N*s/m\n"]
    for i in range(1, n + 1):
        frm = "ground" if i == 1 else f"m{i - 1}"
        k = "kt" if i == n else "1000 N/m"
        c = "ct" if i == n else "0.5 N*s/m"
        lines.append(f"mass m{i} = 1 kg\nspring k{i} = {k} between {frm} and m{i}\n"
                     f"damper c{i} = {c} between {frm} and m{i}\n")
    lines.append(f"force F = harmonic(amplitude = 1 N, frequency = 1 rad/s) on m{n}\n")
    lines.append(f"analysis frf {{ input = F, output = m{n}, from = 0.1 rad/s, to = 2 rad/s, "
                 "points = 50 }\n")
    return "".join(lines)


FRF_DESIGN = ("analysis design { vary = [kt, ct], from = [500 N/m, 0.1 N*s/m], "
              "to = [2000 N/m, 5 N*s/m], points = 50, "
              "require = [frf.max <= 0.05 m/N], goal = minimize }\n")


def timed(args, repeat=5):
    best = None
    for _ in range(repeat):
        t0 = time.perf_counter()
        subprocess.run(args, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        dt = time.perf_counter() - t0
        best = dt if best is None else min(best, dt)
    return best


def main():
    with tempfile.TemporaryDirectory() as d:
        plain = os.path.join(d, "three.vib")
        with open(plain, "w") as f:
            f.write(THREE)
        with_design = os.path.join(d, "three-design.vib")
        with open(with_design, "w") as f:
            f.write(THREE + THREE_DESIGN)
        t_plain = timed([VIB, "run", plain], 20)
        t_design = timed([VIB, "run", with_design], 20)
        t0 = time.perf_counter()
        for i in range(200):
            k = 100 * (100 ** (i / 199))
            subprocess.run([VIB, "run", plain, "--set", f"k={k} N/m"],
                           stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        t_sets = time.perf_counter() - t0
        print(f"3-DOF harmonic, 200-point design: vib run {t_design * 1e3:.1f} ms "
              f"(the file without the design {t_plain * 1e3:.1f} ms, so the design "
              f"{(t_design - t_plain) * 1e3:.1f} ms); 200 x `vib run --set` {t_sets:.2f} s")

        src = chain(200)
        frf_plain = os.path.join(d, "chain.vib")
        with open(frf_plain, "w") as f:
            f.write(src)
        frf_design = os.path.join(d, "chain-design.vib")
        with open(frf_design, "w") as f:
            f.write(src + FRF_DESIGN)
        t_one = timed([VIB, "run", frf_plain], 3)
        t_two = timed([VIB, "run", frf_design], 1)
        out = subprocess.run([VIB, "run", frf_design], capture_output=True, text=True).stdout
        trials = [l for l in out.splitlines() if "trial runs" in l]
        print(f"200-DOF FRF, 2-parameter 50-point design: vib run {t_two:.2f} s "
              f"({trials[0].strip() if trials else '?'}); one run of the file "
              f"{t_one * 1e3:.1f} ms, so {t_one * 2500:.1f} s for 2,500 `vib run --set` calls")


if __name__ == "__main__":
    main()
