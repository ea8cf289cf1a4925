#!/usr/bin/env python3
"""Times `vib run` of `analysis static`, `analysis harmonic { frequency }` and a 1,000-step
`analysis transient { method = newmark }` on a damped fixed-free chain of 100,000 masses
(1 kg, 1000 N/m, a 0.5 N*s/m damper beside every spring, a 1 N tip force), with wall time and
peak memory from /usr/bin/time; `vib check` of the same file (parse, evaluate, build,
assemble, no solve) is timed too, so the solve's share is the difference. Beside it, in the
same run, scipy on the same K, C, M: `spsolve` for the static and the complex harmonic
solve, and a Newmark average-acceleration loop with one `splu` of K_eff; the answers are
compared (max relative difference over the coordinates).

NOT part of CI. Needs the release binary: `cargo build --release`, then
`python3 benches/sparse_routes.py [n]` (from the repository root). Figures: benches/README.md.
"""

import json
import os
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
VIB = os.path.join(HERE, "..", "target", "release", "vib")
M, K, C = 1.0, 1000.0, 0.5
W = 3.0
UNTIL, STEP = 1.0, 1e-3


def source(n, analysis, force):
    lines = []
    for i in range(1, n + 1):
        frm = "ground" if i == 1 else f"m{i - 1}"
        lines.append(f"mass m{i} = {M:g} kg\nspring k{i} = {K:g} N/m between {frm} and m{i}\n"
                     f"damper c{i} = {C:g} N*s/m between {frm} and m{i}\n")
    lines.append(f"force F = {force} on m{n}\n")
    lines.append(analysis + "\n")
    return "".join(lines)


CASES = [
    ("static (banded route)", "analysis static", "1 N"),
    ("static { solver = sparse }", "analysis static { solver = sparse }", "1 N"),
    ("harmonic { frequency = 3 rad/s }", f"analysis harmonic {{ frequency = {W:g} rad/s }}",
     f"harmonic(amplitude = 1 N, frequency = {W:g} rad/s)"),
    ("transient newmark, 1,000 steps + self-check",
     f"analysis transient {{ until = {UNTIL:g} s, step = {STEP:g} s, method = newmark, times = [{UNTIL:g} s] }}",
     "step(amplitude = 1 N, start = 0 s)"),
    ("transient newmark, 1,000 steps, check = false",
     f"analysis transient {{ until = {UNTIL:g} s, step = {STEP:g} s, method = newmark, check = false, times = [{UNTIL:g} s] }}",
     "step(amplitude = 1 N, start = 0 s)"),
]


def timed(args):
    # Wall time, and user + system CPU time: on a shared machine the CPU time is the
    # steadier figure (the wall time counts the other builds' share of the cores).
    p = subprocess.run(["/usr/bin/time", "-f", "%e %U %S %M"] + args, capture_output=True,
                       text=True)
    secs, user, system, kb = p.stderr.strip().split("\n")[-1].split()
    return (float(secs), float(user) + float(system)), int(kb), p.stdout, p.returncode


def vib_case(n, tmp, name, analysis, force):
    path = os.path.join(tmp, "case.vib")
    with open(path, "w") as f:
        f.write(source(n, analysis, force))
    check_s, _, _, _ = timed([VIB, "check", path])
    run_s, kb, out, rc = timed([VIB, "run", "--format", "json", path])
    return check_s, run_s, kb, json.loads(out)["analyses"][0]["quantities"], rc


def scipy_matrices(n):
    import numpy as np
    import scipy.sparse as sp
    d = np.full(n, 2 * K)
    d[-1] = K
    k = sp.diags([np.full(n - 1, -K), d, np.full(n - 1, -K)], [-1, 0, 1], format="csc")
    dc = np.full(n, 2 * C)
    dc[-1] = C
    c = sp.diags([np.full(n - 1, -C), dc, np.full(n - 1, -C)], [-1, 0, 1], format="csc")
    m = sp.identity(n, format="csc") * M
    return k, c, m


def clock():
    return time.perf_counter(), time.process_time()


def elapsed(t):
    """(wall, CPU) seconds since `clock()`."""
    return time.perf_counter() - t[0], time.process_time() - t[1]


def scipy_static(n, k):
    import numpy as np
    import scipy.sparse.linalg as sla
    f = np.zeros(n)
    f[-1] = 1.0
    t = clock()
    x = sla.spsolve(k, f)
    return elapsed(t), x


def scipy_harmonic(n, k, c, m):
    import numpy as np
    import scipy.sparse.linalg as sla
    f = np.zeros(n, dtype=complex)
    f[-1] = 1.0
    t = clock()
    z = (k - W * W * m + 1j * W * c).tocsc()
    x = sla.spsolve(z, f)
    return elapsed(t), x


def scipy_newmark(n, k, c, m, steps, h):
    """Average acceleration (gamma = 1/2, beta = 1/4) from rest under a unit step on the tip:
    the recurrence vib runs (Chopra, table 5.4.2)."""
    import numpy as np
    import scipy.sparse.linalg as sla
    t = clock()
    gamma, beta = 0.5, 0.25
    f = np.zeros(n)
    f[-1] = 1.0
    x = np.zeros(n)
    v = np.zeros(n)
    mlu = sla.splu(m.tocsc())
    a = mlu.solve(f - c @ v - k @ x)
    keff = (k + (gamma / (beta * h)) * c + (1 / (beta * h * h)) * m).tocsc()
    lu = sla.splu(keff)
    c1, c2, c3 = 1 / (beta * h * h), 1 / (beta * h), 0.5 / beta - 1
    d1, d2, d3 = gamma / (beta * h), gamma / beta - 1, h * (gamma / (2 * beta) - 1)
    for _ in range(steps):
        r = f + m @ (c1 * x + c2 * v + c3 * a) + c @ (d1 * x + d2 * v + d3 * a)
        xn = lu.solve(r)
        an = c1 * (xn - x) - c2 * v - c3 * a
        v = v + h * (1 - gamma) * a + h * gamma * an
        x, a = xn, an
    return elapsed(t), x


def values(q, name, row=None):
    node = q[name]
    if row is not None:
        node = node[row]
    return node


def main():
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 100000
    if not os.path.exists(VIB):
        sys.exit("build the release binary first: cargo build --release")
    try:
        import numpy as np  # noqa: F401
        k, c, m = scipy_matrices(n)
        have_scipy = True
    except ImportError:
        have_scipy = False
    print(f"n = {n}")
    print("times: wall / CPU seconds; solve = run - check (the solve and the report)")
    print(f"{'case':<48} {'vib check':>11} {'vib run':>11} {'solve':>11} {'peak MB':>8} "
          f"{'scipy':>11} {'max rel diff':>12}")
    with tempfile.TemporaryDirectory() as tmp:
        for name, analysis, force in CASES:
            chk, run_s, kb, q, rc = vib_case(n, tmp, name, analysis, force)
            sc, diff = None, None
            if have_scipy:
                import numpy as np
                labels = [f"m{i}" for i in range(1, n + 1)]
                if name.startswith("static"):
                    sc, x = scipy_static(n, k)
                    got = np.array([q["displacement"][l]["value"] for l in labels])
                elif name.startswith("harmonic"):
                    sc, x = scipy_harmonic(n, k, c, m)
                    # vib: x(t) = Im(X e^{iwt}) for a force sin(wt): the same X.
                    got = np.array([q["in_phase"][l]["value"] + 1j * q["quadrature"][l]["value"]
                                    for l in labels])
                else:
                    sc, x = scipy_newmark(n, k, c, m, int(round(UNTIL / STEP)), STEP)
                    row = q["displacement"][0] if isinstance(q["displacement"], list) else q["displacement"]
                    got = np.array([row[l]["value"] for l in labels])
                diff = float(np.max(np.abs(got - x)) / np.max(np.abs(x)))
                if name.startswith("static"):
                    # The closed form of the uniform chain under a unit tip load: x_i = i / k.
                    exact = np.arange(1, n + 1) / K
                    err = lambda y: float(np.max(np.abs(y - exact)) / np.max(exact))
                    print(f"    closed form x_i = i/k: vib error {err(got):.1e}, scipy error {err(x):.1e}")
            pair = lambda t: f"{t[0]:.2f}/{t[1]:.2f}"
            solve = (run_s[0] - chk[0], run_s[1] - chk[1])
            print(f"{name:<48} {pair(chk):>11} {pair(run_s):>11} {pair(solve):>11} "
                  f"{kb / 1024:>8.0f} {'' if sc is None else pair(sc):>11} "
                  f"{'' if diff is None else f'{diff:.1e}':>12}   (exit {rc})")


if __name__ == "__main__":
    main()
