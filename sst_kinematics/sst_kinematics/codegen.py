"""Source-code helpers for the per-design specialised scalar kernels (kinematics and stiffness)."""

from __future__ import annotations

from collections.abc import Iterable


def linear_source(terms: Iterable[tuple[float, str]]) -> str:
    """Python source of sum_k c_k * name_k, skipping exact zeros and folding +-1 (exact float reprs).

    Returns ``"0.0"`` when every coefficient is zero.
    """
    out = []
    for c, name in terms:
        c = float(c)
        if c == 0.0:
            continue
        if c == 1.0:
            out.append(f"+ {name}")
        elif c == -1.0:
            out.append(f"- {name}")
        elif c < 0.0:
            out.append(f"- {-c!r} * {name}")
        else:
            out.append(f"+ {c!r} * {name}")
    if not out:
        return "0.0"
    expr = " ".join(out)
    return expr[2:] if expr.startswith("+ ") else "-" + expr[2:]
