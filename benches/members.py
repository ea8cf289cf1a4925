#!/usr/bin/env python3
"""Times `vib run` on a continuous beam over equal spans (steel, 20 x 50 mm... see SPAN),
meshed by `method = fem` (500 Hermite elements per span: 100 spans are 100,000 DOF) and
solved `method = exact` (no mesh error), with wall time and peak memory from
/usr/bin/time. Checks the lowest frequency against the closed form (equal spans on pinned
supports: the first mode is one span's pinned-pinned, w1 = pi^2 / l^2 sqrt(EI / mu)), and,
when scipy is importable, times scipy.sparse.linalg.eigsh(K, 10, M, sigma=0) on the same
FE matrices assembled here (independently of vib) in the same run.

Second part (issue 11, item 6): the lowest 10 modes of a clamped-free steel cantilever
(1 m, 20 x 20 mm, E = 210 GPa, 7850 kg/m^3; f1 = 16.7103 Hz) meshed with 10,000 and
50,000 Hermite elements (20,000 and 100,000 DOF), the first frequency against the closed
form (beta L = 1.875104068711961; the mesh error is below 1e-15 there), beside scipy's
eigsh(K, 10, M, sigma=0) on the same matrices, which inverts the assembled K and so drifts.

Third part, when CalculiX's `ccx` is on the PATH (Debian `calculix-ccx`): the same
cantilever as 100 B32R elements (quadratic, shear-deformable beams, expanded to bricks by
CalculiX), its first five bending frequencies beside vib's (Euler-Bernoulli, exact and
100 Hermite elements) and beside a Timoshenko beam (shear and rotary inertia, Cowper's
shear factor) computed here with numpy by 8,000 shear-flexible elements.

Every time is the median (and the least) of VIB_BENCH_REPS runs (default 5), vib's and
scipy's alike, since the 2-core machine's timings drift by 20 % within minutes.

NOT part of CI. Needs the release binary: `cargo build --release`, then
`python3 benches/members.py` (from the repository root). Figures: benches/README.md.
"""

import math
import os
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

REPS = int(os.environ.get("VIB_BENCH_REPS", "5"))


def timed_vib(path):
    """(median s, least s, peak MB, stdout) of REPS runs of `vib run path`."""
    secs, mbs, out = [], [], ""
    for _ in range(REPS):
        p = subprocess.run(["/usr/bin/time", "-f", "%e %M", VIB, "run", path],
                           capture_output=True, text=True)
        t, kb = p.stderr.strip().split("\n")[-1].split()
        secs.append(float(t))
        mbs.append(int(kb) / 1024)
        out = p.stdout
    return statistics.median(secs), min(secs), max(mbs), out


def timed(f):
    """(median s, least s, last result) of REPS calls of f, which returns (s, result)."""
    runs = [f() for _ in range(REPS)]
    ts = [r[0] for r in runs]
    return statistics.median(ts), min(ts), runs[-1][1]

HERE = os.path.dirname(os.path.abspath(__file__))
VIB = os.path.join(HERE, "..", "target", "release", "vib")
E, RHO, B, H, SPAN = 200e9, 7800.0, 0.05, 0.01, 1.0
EI = E * B * H**3 / 12
MU = RHO * B * H
PER = 500
SPANS = (10, 100)


def source(spans, method):
    lines = [f"beam B{i} {{ E = 200 GPa, density = 7800 kg/m^3, section = rect(b = 5 cm, h = 1 cm), length = {SPAN} m }}"
             for i in range(1, spans + 1)]
    lines += [f"weld w{i} between B{i}.end and B{i + 1}.start" for i in range(1, spans)]
    lines += [f"pin s{i} between ground and B{i}.start" for i in range(1, spans + 1)]
    lines.append(f"pin s{spans + 1} between ground and B{spans}.end")
    opts = f"method = fem, elements = {PER}" if method == "fem" else "method = exact"
    lines.append(f"analysis modes {{ {opts}, count = 10 }}")
    return "\n".join(lines) + "\n"


def vib(spans, method, tmp):
    path = os.path.join(tmp, f"spans{spans}-{method}.vib")
    with open(path, "w") as f:
        f.write(source(spans, method))
    med, best, mb, out = timed_vib(path)
    coords = re.search(r"^(\d+) coordinates", out, re.M)
    # Untimed: the JSON, for the full-precision frequency (the text prints 4 figures).
    import json
    j = subprocess.run([VIB, "run", "--format", "json", path], capture_output=True, text=True)
    q = json.loads(j.stdout)["analyses"][0]["quantities"]["frequency"]
    return (med, best), mb, q[0]["value"], int(coords.group(1)) if coords else 0


def scipy_fe(spans):
    try:
        import numpy as np
        import scipy.sparse as sp
        import scipy.sparse.linalg as sla
    except ImportError:
        return None
    ne = spans * PER
    h = spans * SPAN / ne
    ke = EI / h**3 * np.array([[12, 6*h, -12, 6*h], [6*h, 4*h*h, -6*h, 2*h*h],
                               [-12, -6*h, 12, -6*h], [6*h, 2*h*h, -6*h, 4*h*h]])
    me = MU * h / 420 * np.array([[156, 22*h, 54, -13*h], [22*h, 4*h*h, 13*h, -3*h*h],
                                  [54, 13*h, 156, -22*h], [-13*h, -3*h*h, -22*h, 4*h*h]])
    rows, cols, kv, mv = [], [], [], []
    for e in range(ne):
        idx = [2*e, 2*e+1, 2*e+2, 2*e+3]
        for a in range(4):
            for b in range(4):
                rows.append(idx[a]); cols.append(idx[b]); kv.append(ke[a, b]); mv.append(me[a, b])
    n = 2 * (ne + 1)
    K = sp.csc_matrix((kv, (rows, cols)), shape=(n, n))
    M = sp.csc_matrix((mv, (rows, cols)), shape=(n, n))
    fixed = {2 * (s * PER) for s in range(spans + 1)}  # w = 0 at every support
    keep = np.array([i for i in range(n) if i not in fixed])
    K, M = K[keep][:, keep].tocsc(), M[keep][:, keep].tocsc()

    def once():
        t = time.perf_counter()
        w2 = sla.eigsh(K, 10, M, sigma=0, which="LM", return_eigenvectors=False)
        return time.perf_counter() - t, math.sqrt(min(w2))
    med, best, w1 = timed(once)
    return (med, best), w1, len(keep)


CANT_E, CANT_RHO, CANT_B, CANT_H = 210e9, 7850.0, 0.02, 0.02
CANT_ELEMENTS = (10_000, 50_000)


def cantilever_source(elements):
    return ("beam B { E = 210 GPa, density = 7850 kg/m^3, section = rect(b = 20 mm, h = 20 mm),\n"
            "         length = 1 m, ends = [fixed, free] }\n"
            f"analysis modes {{ method = fem, elements = {elements}, count = 10 }}\n")


def clamped_free(ke, me, ne):
    """K and M of ne equal 2-node elements (w, theta at each node) in a row, clamped at the
    first node: the element matrices repeated, assembled, the first two rows dropped."""
    import numpy as np
    import scipy.sparse as sp
    idx = 2 * np.arange(ne)[:, None] + np.arange(4)[None, :]
    rows = np.repeat(idx, 4, axis=1).ravel()
    cols = np.tile(idx, (1, 4)).ravel()
    n = 2 * (ne + 1)
    K = sp.csc_matrix((np.tile(ke.ravel(), ne), (rows, cols)), shape=(n, n))[2:, 2:].tocsc()
    M = sp.csc_matrix((np.tile(me.ravel(), ne), (rows, cols)), shape=(n, n))[2:, 2:].tocsc()
    return K, M


def cantilever_scipy(ne):
    try:
        import numpy as np
        import scipy.sparse.linalg as sla
    except ImportError:
        return None
    ei = CANT_E * CANT_B * CANT_H**3 / 12
    mu = CANT_RHO * CANT_B * CANT_H
    h = 1.0 / ne
    ke = ei / h**3 * np.array([[12, 6*h, -12, 6*h], [6*h, 4*h*h, -6*h, 2*h*h],
                               [-12, -6*h, 12, -6*h], [6*h, 2*h*h, -6*h, 4*h*h]])
    me = mu * h / 420 * np.array([[156, 22*h, 54, -13*h], [22*h, 4*h*h, 13*h, -3*h*h],
                                  [54, 13*h, 156, -22*h], [-13*h, -3*h*h, -22*h, 4*h*h]])
    K, M = clamped_free(ke, me, ne)
    n = 2 * (ne + 1)

    def once():
        t = time.perf_counter()
        try:
            w2 = sla.eigsh(K, 10, M, sigma=0, which="LM", return_eigenvectors=False)
            f1 = math.sqrt(min(abs(w2))) / (2 * math.pi)
        except Exception as e:  # an indefinite K may stop ARPACK
            f1 = float("nan")
            print(f"  scipy: {e}")
        return time.perf_counter() - t, f1
    med, best, f1 = timed(once)
    return (med, best), f1, n - 2


def cantilever(tmp):
    ei = CANT_E * CANT_B * CANT_H**3 / 12
    mu = CANT_RHO * CANT_B * CANT_H
    f1 = 1.875104068711961**2 / (2 * math.pi) * math.sqrt(ei / mu)
    print(f"cantilever: closed form f1 = {f1:.9g} Hz")
    import json
    for ne in CANT_ELEMENTS:
        path = os.path.join(tmp, f"cantilever{ne}.vib")
        with open(path, "w") as f:
            f.write(cantilever_source(ne))
        med, best, mb, out = timed_vib(path)
        route = next((l.strip() for l in out.splitlines() if "finite elements:" in l), "")
        j = subprocess.run([VIB, "run", "--format", "json", path], capture_output=True, text=True)
        w = json.loads(j.stdout)["analyses"][0]["quantities"]["frequency"][0]["value"]
        f = w / (2 * math.pi)
        print(f"{ne:6d} elements, vib: {med:6.2f} s (least {best:.2f}), {mb:7.1f} MB, "
              f"f1 = {f:.12g} Hz ({abs(f - f1) / f1:.1e} from the closed form)")
        print(f"    {route}")
        s = cantilever_scipy(ne)
        if s:
            print(f"{ne:6d} elements, scipy eigsh: {s[2]:7d} DOF, {s[0][0]:6.2f} s "
                  f"(least {s[0][1]:.2f}), f1 = {s[1]:.9g} Hz "
                  f"({abs(s[1] - f1) / f1:.1e} from the closed form)")


def calculix(tmp):
    """The 100-element cantilever by CalculiX B32R beside vib and a Timoshenko beam."""
    if shutil.which("ccx") is None:
        print("calculix: `ccx` not found (Debian: apt-get install calculix-ccx); skipped")
        return
    ne, nn = 100, 201
    deck = ["*HEADING", "cantilever 1 m steel 20 x 20 mm, 100 B32R", "*NODE,NSET=NALL"]
    deck += [f"{i + 1},{i / (nn - 1):.12f},0,0" for i in range(nn)]
    deck += ["*ELEMENT,TYPE=B32R,ELSET=EALL"]
    deck += [f"{e + 1},{2 * e + 1},{2 * e + 2},{2 * e + 3}" for e in range(ne)]
    deck += ["*MATERIAL,NAME=STEEL", "*ELASTIC", f"{CANT_E:.6g},0.3", "*DENSITY", f"{CANT_RHO:g}",
             "*BEAM SECTION,ELSET=EALL,MATERIAL=STEEL,SECTION=RECT", f"{CANT_B},{CANT_H}",
             "0.,0.,1.", "*BOUNDARY", "1,1,6", "*STEP", "*FREQUENCY", "16", "*END STEP"]
    base = os.path.join(tmp, "b32r")
    with open(base + ".inp", "w") as f:
        f.write("\n".join(deck) + "\n")
    t = time.perf_counter()
    subprocess.run(["ccx", base], capture_output=True, text=True, cwd=tmp)
    secs = time.perf_counter() - t
    text = open(base + ".dat").read()
    block = text.split("E I G E N V A L U E   O U T P U T")[1].split("P A R T I C I P")[0]
    hz = [float(l.split()[3]) for l in block.splitlines()
          if re.match(r"\s+\d+\s+[-0-9.E+]+\s+[-0-9.E+]+\s+[-0-9.E+]+", l)]
    # A square section bends alike in both planes: each bending frequency comes twice.
    bending = []
    for a, b in zip(hz, hz[1:]):
        if abs(a - b) <= 1e-6 * a and (not bending or abs(bending[-1] - a) > 1e-6 * a):
            bending.append(a)
    bending = bending[:5]
    path = os.path.join(tmp, "cant100.vib")
    with open(path, "w") as f:
        f.write("beam B { E = 210 GPa, density = 7850 kg/m^3, section = rect(b = 20 mm, "
                "h = 20 mm),\n         length = 1 m, ends = [fixed, free] }\n"
                "analysis modes { method = exact, count = 5 }\n"
                "analysis modes { method = fem, elements = 100, count = 5 }\n")
    import json
    j = json.loads(subprocess.run([VIB, "run", "--format", "json", path],
                                  capture_output=True, text=True).stdout)
    exact, fem = ([q["value"] for q in a["quantities"]["frequency_hz"]] for a in j["analyses"])
    timo = timoshenko(8000)
    print(f"calculix B32R, 100 elements ({secs:.2f} s): first five bending frequencies (Hz)")
    print("  mode  vib exact   vib fem 100  CalculiX B32R  Timoshenko  B32R/EB-1  Timo/EB-1")
    for i, c in enumerate(bending):
        print(f"  {i + 1:4d} {exact[i]:10.4f} {fem[i]:12.4f} {c:14.4f} {timo[i]:11.4f} "
              f"{c / exact[i] - 1:10.2e} {timo[i] / exact[i] - 1:10.2e}")


def timoshenko(ne):
    """The clamped-free Timoshenko beam's first five frequencies (Hz): 2-node elements with
    one-point shear integration (free of locking), consistent translational and rotary
    mass, Cowper's shear factor for a rectangle, nu = 0.3."""
    import numpy as np
    import scipy.sparse.linalg as sla
    nu = 0.3
    g = CANT_E / (2 * (1 + nu))
    area, inertia = CANT_B * CANT_H, CANT_B * CANT_H**3 / 12
    kappa = 10 * (1 + nu) / (12 + 11 * nu)
    h = 1.0 / ne
    bend = np.array([0, -1, 0, 1]) / h
    shear = np.array([-1 / h, -0.5, 1 / h, -0.5])
    ke = CANT_E * inertia * h * np.outer(bend, bend) + kappa * g * area * h * np.outer(shear, shear)
    lin = h / 6 * np.array([[2, 1], [1, 2]])
    me = np.zeros((4, 4))
    me[np.ix_([0, 2], [0, 2])] = CANT_RHO * area * lin
    me[np.ix_([1, 3], [1, 3])] = CANT_RHO * inertia * lin
    K, M = clamped_free(ke, me, ne)
    w2 = sla.eigsh(K, 5, M, sigma=0, which="LM", return_eigenvectors=False)
    return sorted(math.sqrt(w) / (2 * math.pi) for w in w2)


def main():
    if not os.path.exists(VIB):
        sys.exit("build first: cargo build --release")
    w1 = math.pi**2 / SPAN**2 * math.sqrt(EI / MU)
    print(f"closed form w1 = {w1:.6g} rad/s")
    with tempfile.TemporaryDirectory() as tmp:
        for spans in SPANS:
            for method in ("fem", "exact"):
                (med, best), mb, w, n = vib(spans, method, tmp)
                print(f"{spans:4d} spans, {method:5s}: {n:7d} coordinates, {med:7.2f} s "
                      f"(least {best:.2f}), {mb:7.1f} MB, w1 = {w:.6g} "
                      f"({abs(w - w1) / w1:.1e} from the closed form)")
            s = scipy_fe(spans)
            if s:
                print(f"{spans:4d} spans, scipy eigsh: {s[2]:7d} DOF, {s[0][0]:7.2f} s "
                      f"(least {s[0][1]:.2f}), w1 = {s[1]:.6g}")
        cantilever(tmp)
        calculix(tmp)


if __name__ == "__main__":
    main()
