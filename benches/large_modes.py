#!/usr/bin/env python3
"""Times `vib run` of `analysis modes { count = 10 }` on uniform fixed-free chains of
2,000, 20,000 and 100,000 masses (1 kg, 1000 N/m), with wall time and peak memory from
/usr/bin/time, checks the frequencies against the closed form
w_j = 2 sqrt(k/m) sin((2j - 1) pi / (2 (2n + 1))), and, when scipy is importable, times
scipy.sparse.linalg.eigsh(K, 10, M, sigma=0) on the same K and M in the same run.

NOT part of CI. Needs the release binary: `cargo build --release`, then
`python3 benches/large_modes.py` (from the repository root). Figures: benches/README.md.
"""

import math
import os
import re
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
VIB = os.path.join(HERE, "..", "target", "release", "vib")
SIZES = (2000, 20000, 100000)
M, K = 1.0, 1000.0


def source(n):
    lines = []
    for i in range(1, n + 1):
        frm = "ground" if i == 1 else f"m{i - 1}"
        lines.append(f"mass m{i} = {M:g} kg\nspring k{i} = {K:g} N/m between {frm} and m{i}\n")
    lines.append("analysis modes { count = 10 }\n")
    return "".join(lines)


def exact(n):
    return [2 * math.sqrt(K / M) * math.sin((2 * j - 1) * math.pi / (2 * (2 * n + 1)))
            for j in range(1, 11)]


def vib(n, tmp):
    path = os.path.join(tmp, f"chain{n}.vib")
    with open(path, "w") as f:
        f.write(source(n))
    # Timed: the text report (what a user runs). Untimed: the JSON, for the full-precision
    # frequencies (it also writes every shape, which is not what is measured).
    p = subprocess.run(["/usr/bin/time", "-f", "%e %M", VIB, "run", path],
                       capture_output=True, text=True)
    secs, kb = p.stderr.strip().split("\n")[-1].split()
    j = subprocess.run([VIB, "run", "--format", "json", path], capture_output=True, text=True)
    import json
    out = json.loads(j.stdout)
    w = [x["value"] for x in out["analyses"][0]["quantities"]["frequency"]]
    return float(secs), int(kb), w


def scipy_time(n):
    try:
        import numpy as np
        import scipy.sparse as sp
        import scipy.sparse.linalg as sla
    except ImportError:
        return None
    d = np.full(n, 2 * K)
    d[-1] = K
    k = sp.diags([np.full(n - 1, -K), d, np.full(n - 1, -K)], [-1, 0, 1], format="csc")
    m = sp.identity(n, format="csc") * M
    t = time.perf_counter()
    vals = sla.eigsh(k, 10, m, sigma=0, which="LM", return_eigenvectors=True)[0]
    dt = time.perf_counter() - t
    w = sorted(math.sqrt(v) for v in vals)
    err = max(abs(a - b) / b for a, b in zip(w, exact(n)))
    return dt, err


def main():
    if not os.path.exists(VIB):
        sys.exit("build the release binary first: cargo build --release")
    with tempfile.TemporaryDirectory() as tmp:
        print(f"{'n':>8} {'vib run s':>10} {'peak MB':>8} {'max rel err':>12} "
              f"{'scipy eigsh s':>14} {'scipy err':>10}")
        for n in SIZES:
            secs, kb, w = vib(n, tmp)
            err = "-"
            if w:
                err = f"{max(abs(a - b) / b for a, b in zip(w, exact(n))):.1e}"
            s = scipy_time(n)
            st, se = (f"{s[0]:.3f}", f"{s[1]:.1e}") if s else ("-", "-")
            print(f"{n:>8} {secs:>10.2f} {kb / 1024:>8.0f} {err:>12} {st:>14} {se:>10}")


if __name__ == "__main__":
    main()
