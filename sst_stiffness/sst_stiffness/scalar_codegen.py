"""Generate the scalar compliance kernel specialised to one design and material (constants folded).

The straight-line function built here computes exactly what :func:`.kernel._scalar_entries`
computes, with the per-leg loops unrolled and the design's zero and unit coefficients folded
away (the isotropic design's v_i, u_i, w_i are coordinate axes), which roughly halves the
float operations of the per-message path. The source is kept on the function
(``__source__``) for inspection; the generic function remains the reference in the tests.
"""

from __future__ import annotations

import math
from collections.abc import Callable

from sst_kinematics.codegen import linear_source

from .forces import SINGULAR_DET_TOL
from .kernel import KernelConstants


def _num(c: float) -> str:
    return repr(float(c))


def build_scalar_kernel(k: KernelConstants) -> Callable:
    """f(R) -> ((c11, c22, c33, c12, c13, c23), (det N, det[r])) or (None, dets) when singular."""
    L = ["def entries(R):",
         "    (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = R"]
    ex = ("r00", "r10", "r20")
    ey = ("r01", "r11", "r21")
    ez = ("r02", "r12", "r22")
    for i, (a, b, v, u, w) in enumerate(k.legs):
        for c in range(3):
            L.append(f"    t{i}{c} = {linear_source([(a, ey[c]), (-b, ex[c])])}")
        t = [f"t{i}{c}" for c in range(3)]
        L.append(f"    vt = {linear_source([(v[c], t[c]) for c in range(3)])}")
        L.append(f"    ut = {linear_source([(u[c], t[c]) for c in range(3)])}")
        L.append("    h = sqrt(ut * ut + vt * vt)")
        L.append("    if h == 0.0:")
        L.append("        return None, (0.0, 0.0)")
        L.append("    cg = ut / h")
        L.append("    sg = -vt / h")
        for c in range(3):
            L.append(f"    q{i}{c} = {linear_source([(v[c], 'cg'), (u[c], 'sg')])}")
        q = [f"q{i}{c}" for c in range(3)]
        L.append(f"    n{i}0 = {q[1]} * {t[2]} - {q[2]} * {t[1]}")
        L.append(f"    n{i}1 = {q[2]} * {t[0]} - {q[0]} * {t[2]}")
        L.append(f"    n{i}2 = {q[0]} * {t[1]} - {q[1]} * {t[0]}")
        n = [f"n{i}{c}" for c in range(3)]
        L.append(f"    c{i} = {linear_source([(w[c], n[c]) for c in range(3)])}")
        L.append(f"    cb = {q[0]} * r02 + {q[1]} * r12 + {q[2]} * r22")
        L.append(f"    beta{i} = acos(1.0 if cb > 1.0 else (-1.0 if cb < -1.0 else cb))")
    del ez

    def cross(x: str, y: str, out: str) -> None:
        L.append(f"    {out}0 = {x}1 * {y}2 - {x}2 * {y}1")
        L.append(f"    {out}1 = {x}2 * {y}0 - {x}0 * {y}2")
        L.append(f"    {out}2 = {x}0 * {y}1 - {x}1 * {y}0")

    cross("n1", "n2", "m0")
    cross("n2", "n0", "m1")
    cross("n0", "n1", "m2")
    L.append("    detn = n00 * m00 + n01 * m01 + n02 * m02")
    cross("q1", "q2", "p0")
    cross("q2", "q0", "p1")
    cross("q0", "q1", "p2")
    L.append("    detr = q00 * p00 + q01 * p01 + q02 * p02")
    L.append(f"    if abs(detn) < {SINGULAR_DET_TOL!r} or abs(detr) < {SINGULAR_DET_TOL!r}:")
    L.append("        return None, (detn, detr)")
    for i in range(3):
        L.append(f"    b = beta{i}")
        L.append("    if b < 0.1:")
        L.append("        b2 = b * b")
        L.append("        s4 = b ** 5 * (0.0125 - b2 * (1.0 / 672.0 - b2 / 11520.0))")
        L.append("        s2 = (b ** 3 * (1.0 / 3.0 - b2 * (1.0 / 15.0 - 2.0 * b2 / 315.0)) if b < 0.01 "
                 "else 0.5 * b - 0.25 * sin(2.0 * b))")
        L.append("    else:")
        L.append("        s2b = sin(2.0 * b)")
        L.append("        s2 = 0.5 * b - 0.25 * s2b")
        L.append("        s4 = 0.375 * b - 0.5 * sin(b) + 0.0625 * s2b")
        mot = k.motor[i]
        motor = f" + {_num(mot)} * c{i} * c{i}" if mot != 0.0 else ""
        L.append(f"    ka{i} = {_num(k.bend)} * s2 + {_num(k.tors)} * s4 + {_num(k.link_bend)}{motor}")
        L.append(f"    kb{i} = {_num(k.bend)} * s2 + {_num(k.link_axial)}")
    L.append("    g = -1.0 / detr")
    L += ["    h11 = ka0", "    h22 = ka1", "    h33 = ka2", "    h12 = h13 = h23 = 0.0"]
    for i in range(3):
        for j in range(3):
            L.append(f"    g{j} = g * (p{i}0 * t{j}0 + p{i}1 * t{j}1 + p{i}2 * t{j}2)")
        L += [f"    k1 = kb{i} * g0", f"    k2 = kb{i} * g1", "    h11 += k1 * g0", "    h22 += k2 * g1",
              f"    h33 += kb{i} * g2 * g2", "    h12 += k1 * g1", "    h13 += k1 * g2", "    h23 += k2 * g2"]
    H = {(1, 1): "h11", (2, 2): "h22", (3, 3): "h33", (1, 2): "h12", (2, 1): "h12", (1, 3): "h13",
         (3, 1): "h13", (2, 3): "h23", (3, 2): "h23"}
    for r in range(3):
        for c in range(3):
            L.append(f"    u{r}{c} = {H[(r + 1, 1)]} * m0{c} + {H[(r + 1, 2)]} * m1{c} + {H[(r + 1, 3)]} * m2{c}")
    L.append(f"    f2 = 1.0 / ({_num(k.radius)} * detn) ** 2")

    def entry(a: int, b: int) -> str:
        return f"f2 * (m0{a} * u0{b} + m1{a} * u1{b} + m2{a} * u2{b})"

    L.append(f"    return (({entry(0, 0)}, {entry(1, 1)}, {entry(2, 2)},")
    L.append(f"             {entry(0, 1)}, {entry(0, 2)}, {entry(1, 2)}), (detn, detr))")
    src = "\n".join(L) + "\n"
    ns: dict = {"sqrt": math.sqrt, "acos": math.acos, "sin": math.sin}
    # the source is built from this module's templates and float constants only
    exec(compile(src, "<sst_stiffness scalar kernel>", "exec"), ns)
    fn = ns["entries"]
    fn.__source__ = src
    return fn
