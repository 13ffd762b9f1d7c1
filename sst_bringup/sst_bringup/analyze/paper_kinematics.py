"""``sst-analyze paper`` section: workspace and conditioning of the isotropic SST (section 5).

Reproduces the kinematic numbers of Enferadi & Akbarzadeh, "Accuracy and stiffness analysis of
a 3-RRP spherical parallel manipulator": the workspace area on the unit sphere per psi (Fig. 12,
1.57 sr at psi = 0), the KCI range (Figs. 14-15: max 1, min 0.412) and the GCI (Eq. 23, 0.67).

Keys: ``workspace_area`` {"-60", "-30", "0", "30", "60": sr}, ``kci_min``, ``kci_max``,
``gci_psi0`` (slice psi = 0, measure sin(phi) dtheta dphi), ``gci_volume`` (theta-phi-psi volume,
sin(phi) dtheta dphi dpsi), and ``kinematics_grid`` (resolutions in deg and where the extremes lie).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

AREA_RESOLUTION_DEG = 0.25
"""theta/phi step of the per-psi area slices."""
GRID_DEG = 1.0
"""theta/phi/psi step of the KCI range and GCI grids (the paper used a 1-2 deg grid)."""
PSI_KEYS = (-60, -30, 0, 30, 60)
PAPER = {"area_psi0": 1.57, "kci_max": 1.0, "kci_min": 0.412, "gci": 0.67}


def compute(progress: bool = True) -> dict[str, Any]:
    """All section-5 numbers for the isotropic design (about 3 s)."""
    from sst_kinematics import (
        SSTDesign,
        home_pose,
        kci,
        workspace_profile,
        workspace_slice,
        workspace_volume,
    )

    design = SSTDesign.isotropic()
    areas = workspace_profile(design, np.radians(PSI_KEYS), resolution=math.radians(AREA_RESOLUTION_DEG),
                              progress=progress)
    # KCI range over the slices psi = -90 .. 90 deg in 1 deg steps (includes psi = +-60 exactly)
    psi_deg = np.arange(-90.0, 90.0 + 0.5, 1.0)
    prof = workspace_profile(design, np.radians(psi_deg), resolution=math.radians(GRID_DEG), progress=progress)
    i_min = int(np.nanargmin(prof.kci_min))
    kci_home = float(kci(design, home_pose(design)))
    grid_max = float(np.nanmax(prof.kci_max))
    slice0 = workspace_slice(design, 0.0, resolution=math.radians(GRID_DEG))
    vol = workspace_volume(design, resolution=math.radians(GRID_DEG), progress=progress)
    feasible_psi = psi_deg[prof.area > 0]
    th, ph, _ = design.home_orientation_zyz
    return {
        "workspace_area": {str(k): float(a) for k, a in zip(PSI_KEYS, areas.area)},
        "kci_min": float(prof.kci_min[i_min]),
        "kci_max": max(kci_home, grid_max),
        "gci_psi0": float(slice0.gci),
        "gci_volume": float(vol.gci),
        "kinematics_grid": {
            "area_resolution_deg": AREA_RESOLUTION_DEG,
            "grid_deg": GRID_DEG,
            "kci_min_psi_deg": float(psi_deg[i_min]),
            "kci_min_at_psi_60": float(prof.kci_min[int(np.argmin(np.abs(psi_deg - 60.0)))]),
            "kci_max_pose_deg": [math.degrees(th), math.degrees(ph), 0.0],
            "kci_max_grid": grid_max,
            "kci_min_volume_midpoints": float(vol.kci_min_all),
            "feasible_psi_deg": [float(feasible_psi.min()), float(feasible_psi.max())] if len(feasible_psi) else None,
            "workspace_volume_sr_rad": float(vol.volume),
            "gci_psi0_resolution_0p25deg": float(workspace_slice(
                design, 0.0, resolution=math.radians(AREA_RESOLUTION_DEG)).gci),
        },
    }


def _row(name: str, paper: float | None, ours: float | None, note: str = "") -> str:
    p = "-" if paper is None else f"{paper:.4g}"
    o = "null" if ours is None else f"{ours:.4f}"
    err = "" if paper is None or ours is None or paper == 0 else f"{(ours - paper) / paper:+.2%}"
    return f"  {name:<30} {p:>8} {o:>10} {err:>9}  {note}"


def render(results: dict[str, Any]) -> str:
    """The section-5 table: published value, ours, relative error."""
    area = results.get("workspace_area") or {}
    grid = results.get("kinematics_grid") or {}
    lines = ["Kinematics (section 5, isotropic design; Figs. 12-15, Eq. 23)",
             f"  {'quantity':<30} {'paper':>8} {'ours':>10} {'rel.err':>9}  note",
             _row("workspace area psi=0 [sr]", PAPER["area_psi0"], area.get("0"), "analytic pi/2 = 1.5708")]
    for k in ("-60", "-30", "30", "60"):
        note = "analytic pi/6 = 0.5236" if k in ("-60", "60") else "Fig. 12 (no number printed)"
        lines.append(_row(f"workspace area psi={k} [sr]", None, area.get(k), note))
    lines += [
        _row("max KCI", PAPER["kci_max"], results.get("kci_max"), "at home (45, 54.7356, 0) deg"),
        _row("min KCI", PAPER["kci_min"], results.get("kci_min"),
             f"at psi = {grid.get('kci_min_psi_deg')} deg ({grid.get('kci_min_at_psi_60', float('nan')):.5f}"
             f" at psi = 60 deg), {grid.get('grid_deg')} deg grid"),
        _row("GCI, psi = 0 slice", PAPER["gci"], results.get("gci_psi0"), "measure sin(phi) dtheta dphi"),
        _row("GCI, theta-phi-psi volume", PAPER["gci"], results.get("gci_volume"),
             "measure sin(phi) dtheta dphi dpsi"),
    ]
    fp = grid.get("feasible_psi_deg")
    if fp:
        lines.append(f"  feasible psi range: {fp[0]:.0f} .. {fp[1]:.0f} deg (paper Fig. 9: -60 .. 60 deg)")
    return "\n".join(lines)
