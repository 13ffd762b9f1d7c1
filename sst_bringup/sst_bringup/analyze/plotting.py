"""The figures of ``sst-analyze``: matplotlib on the Agg backend (files, no display), one resolution.

matplotlib is imported on first use, so the subcommands that draw nothing start without it.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

DPI = 110
"""Dots per inch of every ``sst-analyze`` PNG."""


def pyplot() -> Any:
    """``matplotlib.pyplot`` with the Agg backend selected."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save(fig: Any, path: str | Path, **savefig: Any) -> None:
    """Write ``fig`` to ``path`` (PNG at :data:`DPI`; extra ``savefig`` keywords passed on) and close it."""
    fig.savefig(path, dpi=DPI, **savefig)
    pyplot().close(fig)


def theta_phi_axes(ax: Any, phi_label: bool = True) -> None:
    """Axes of a map over the ZYZ angles (theta, phi) in deg (Eq. 3): labels and equal aspect."""
    ax.set_xlabel("theta [deg]")
    if phi_label:
        ax.set_ylabel("phi [deg]")
    ax.set_aspect("equal")
